"""The FMUs' sources: the slave scripts (thin wrappers over the libraries), the FMI 2.0 runtime
(``fmi2_instance``, ``fmu_support``, ``fmu_state_codec``), the binary's C (``fmi2_functions.c``,
``python_embedding.c``) with the FMI 2.0.1 standard's headers, and the model-description writer.

Installed as the data package ``vehicle_fmus.fmu_src``; ``vehicle_fmus.build`` reads it. Nothing
here is imported from this package: the build copies each file into the FMU it makes."""

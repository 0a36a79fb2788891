"""The project's FMUs: their sources (``sources/``: slave scripts, FMI runtime, C binary) and the
build that packs the estimator and plant libraries into FMI 2.0 co-simulation FMUs
(``vehicle_fmus.build``)."""

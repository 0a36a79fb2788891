"""What the estimator, the plant and every FMU's runtime share: units and display units
(``units``) and parameter range checks (``checks``). Standard library only.

``vehicle_fmus.build`` packs a private copy of this package into each FMU, beside the library the FMU
wraps, and points that library's imports of it at the copy: no two FMUs loaded in one process
share a module.
"""

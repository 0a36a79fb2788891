"""Build every FMU into ``plant_fmus/`` (or ``--out DIR``): ``vehicle_fmus.build`` from a checkout.

    python build_fmu.py [--out DIR] [NAME ...]
"""

from vehicle_fmus.build import main

if __name__ == "__main__":
    raise SystemExit(main())

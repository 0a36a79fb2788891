"""Build every FMU of the project into ``plant_fmus/`` (or ``--out DIR``).

Each FMU is self-contained: its slave script from ``fmu_src/`` plus a private copy of the library
it needs, packed under a name no other FMU uses (pythonfmu FMUs in one process share one
interpreter and module cache, so two FMUs packing a package of the same name would clash). The
libraries use only relative imports, which makes the renaming safe. The host needs only Python
with numpy.

    python build_fmu.py [--out DIR]
"""

from __future__ import annotations

import argparse
import hashlib
import shutil
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent
SRC = ROOT / "src"
FMU_SRC = ROOT / "fmu_src"
UNITS = SRC / "vehicle_estimator" / "units.py"  # unit table shared by every FMU's fmu_support

# FMU file stem → (slave script, library package, packed package name)
FMUS = {
    "VehiclePlant": ("vehicle_plant_fmu.py", "vehicle_plant", "vehicle_plant_fmu_lib"),
    "ManeuverDriverFmu": ("maneuver_driver_fmu.py", "vehicle_plant", "maneuver_driver_fmu_lib"),
    "IntegratedEstimatorFmu": ("integrated_estimator_fmu.py", "vehicle_estimator", "vehicle_estimator_fmu_lib"),
}


def build(out_dir: Path, names: list[str] | None = None) -> list[Path]:
    """Build the FMUs named in ``names`` (default all) into ``out_dir``; return their paths."""
    from pythonfmu.builder import FmuBuilder

    out_dir.mkdir(parents=True, exist_ok=True)
    built = []
    for model, (script, library, packed) in FMUS.items():
        if names and model not in names:
            continue
        with tempfile.TemporaryDirectory(prefix=f"build_{model}_") as tmp:
            # The packed package is named after the FMU *and* a digest of its sources: two builds
            # of the same FMU loaded in one process (an old .ssp beside a fresh one) must not share
            # a module either.
            sources = sorted((SRC / library).rglob("*.py")) + [FMU_SRC / "fmu_support.py", FMU_SRC / script, UNITS]
            digest = hashlib.sha1(b"".join(f.read_bytes() for f in sources)).hexdigest()[:10]
            unique = f"{packed}_{digest}"
            package = Path(tmp) / unique
            shutil.copytree(SRC / library, package, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
            shutil.copy2(FMU_SRC / "fmu_support.py", package / "fmu_support.py")
            shutil.copy2(UNITS, package / "units.py")  # fmu_support's unit table (the estimator's already has it)
            # pythonfmu imports the script from its own folder, so build from a copy next to the
            # packed library (its imports renamed to the unique package); the folder is removed
            # from sys.path again afterwards.
            staged = Path(tmp) / script
            staged.write_text((FMU_SRC / script).read_text().replace(f"{packed}.", f"{unique}."))
            try:
                path = FmuBuilder.build_FMU(staged, dest=out_dir / f"{model}.fmu", project_files=[package])
            finally:
                while tmp in sys.path:
                    sys.path.remove(tmp)
            sys.modules.pop(Path(script).stem, None)  # a rebuild in this process must re-import
            for key in [k for k in sys.modules if k == unique or k.startswith(unique + ".")]:
                del sys.modules[key]
        built.append(Path(path))
    return built


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "plant_fmus", help="output folder")
    parser.add_argument("names", nargs="*", help=f"FMUs to build (default all: {', '.join(FMUS)})")
    args = parser.parse_args(argv)
    for path in build(args.out, args.names):
        print(f"built {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

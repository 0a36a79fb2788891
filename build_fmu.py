"""Build every FMU of the project into ``plant_fmus/`` (or ``--out DIR``).

Each FMU is self-contained: its slave script from ``fmu_src/`` plus a private copy of the library
it needs, packed under a name no other FMU uses (pythonfmu FMUs in one process share one
interpreter and module cache, so two FMUs packing a package of the same name would clash). The
libraries use only relative imports, which makes the renaming safe. The plant FMU needs Python with
numpy and numba (its equations are compiled; the machine code is built here and shipped inside the
FMU as numba's cache, so a host on a machine of the same CPU type loads it without compiling); the
driver needs numpy; the estimator only the standard library.

    python build_fmu.py [--out DIR]
"""

from __future__ import annotations

import argparse
import hashlib
import importlib
import shutil
import sys
import tempfile
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent
SRC = ROOT / "src"
FMU_SRC = ROOT / "fmu_src"
UNITS = SRC / "vehicle_estimator" / "units.py"  # unit table shared by every FMU's fmu_support

# FMUs whose packed library has compiled kernels: module → its warm-up function (ships numba's cache)
COMPILED = {"VehiclePlant": ("dynamics", "warm_up")}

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
                if model in COMPILED:
                    _ship_compiled_cache(Path(path), package, *COMPILED[model])
            finally:
                while tmp in sys.path:
                    sys.path.remove(tmp)
            sys.modules.pop(Path(script).stem, None)  # a rebuild in this process must re-import
            for key in [k for k in sys.modules if k == unique or k.startswith(unique + ".")]:
                del sys.modules[key]
        built.append(Path(path))
    return built


def _ship_compiled_cache(fmu: Path, package: Path, module: str, warm_up: str) -> None:
    """Compile the packed library's kernels (``module.warm_up()``) and add numba's cache files to
    the FMU beside the sources they belong to (pythonfmu's builder leaves ``__pycache__`` out).

    numba keys a cache entry by the source file's content digest, the signature and the CPU, not by
    the path: the extracted FMU finds it wherever it is unpacked. On another CPU type numba compiles
    once and caches beside the extracted sources."""
    cache = package / "__pycache__"
    shutil.rmtree(cache, ignore_errors=True)
    getattr(importlib.import_module(f"{package.name}.{module}"), warm_up)()
    files = sorted(f for f in cache.glob("*") if f.suffix in (".nbi", ".nbc"))
    if not files:
        return  # numba not installed (or disabled): the FMU compiles nothing and runs interpreted
    with zipfile.ZipFile(fmu, "a", compression=zipfile.ZIP_DEFLATED) as archive:
        for f in files:
            archive.write(f, arcname=f"resources/{package.name}/__pycache__/{f.name}")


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

"""Build every FMU of the project into ``./plant_fmus/`` (or ``--out DIR``).

Each FMU is self-contained and made of:

- ``binaries/linux64/<model>.so``: ``fmu_src/fmi2_functions.c`` and ``fmu_src/python_embedding.c``
  compiled with the system C compiler against the FMI 2.0.1 standard's headers (the same code for
  every FMU). It links no Python: it uses the host's Python when the host has
  one (fmpy, libcosimpy) and otherwise (a C or C++ tool) embeds one it finds: the executable named
  by ``VEHICLE_FMU_PYTHON``, the Python recorded in ``resources/fmu_entry.txt``, or ``python3`` on
  PATH. It never finalizes the interpreter.
- ``resources/<package>/``: a private copy of the library the slave needs, its slave script, the
  runtime (``fmu_support``, ``fmi2_instance``) and the shared units and checks (``vehicle_common``,
  as the subpackage ``<package>.vehicle_common``), packed under a name made of the FMU and a digest
  of its sources. All Python FMUs in one process share one interpreter and module cache, so neither
  two FMUs nor two builds of one FMU may share a module; the libraries import each other's modules
  relatively, and their imports of ``vehicle_common`` are pointed at the packed copy, which makes
  the renaming safe.
- ``resources/fmu_entry.txt``: the package and slave class, the third-party modules the FMU needs,
  and the Python the FMU was built with (libpython, home, version, and for the plant and driver the
  site-packages holding numpy and numba).
- ``modelDescription.xml`` and ``documentation/`` (``index.html`` from the interface,
  ``externalDependencies.txt``), written by ``fmu_src/model_description.py``.

The plant FMU needs Python with numpy and numba (its equations are compiled; the machine code is
built here and shipped inside the FMU as numba's cache, so a host on a machine of the same CPU
type loads it without compiling); the driver needs numpy; the estimator only the standard library.

    python -m vehicle_fmus.build [--out DIR] [NAME ...]     (or: vehicle-rigs build)

The FMU sources (the checkout's top-level ``fmu_src/``: slave scripts, the FMI runtime, the C
binary's sources and the standard's headers) are installed as the data package
``vehicle_fmus.fmu_src``; the libraries an FMU packs are found where Python imports them from, so
an installed package builds the same FMUs as a checkout.
"""

from __future__ import annotations

import argparse
import hashlib
import importlib
import importlib.metadata
import platform
import re
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import uuid
import zipfile
from pathlib import Path

from vehicle_common.paths import data_folder
from vehicle_common.units import SAMPLE_TIME_S


def _fmu_sources() -> Path:
    """The FMU sources' folder: ``fmu_src/`` beside ``src/`` when this module is a checkout's (an
    editable install, or another tree's ``src`` on ``sys.path``), else the installed data package
    ``vehicle_fmus.fmu_src``."""
    return data_folder(__file__, "fmu_src", "vehicle_fmus.fmu_src")


SOURCES = _fmu_sources()  # slave scripts, runtime, the binary's C and the FMI headers
RUNTIME = [SOURCES / "fmu_support.py", SOURCES / "fmi2_instance.py", SOURCES / "fmu_state_codec.py"]
# The binary: the FMI functions (thin, checked against the standard's fmi2Functions.h) and the
# code that finds and starts a CPython for them
C_SOURCES = [SOURCES / "fmi2_functions.c", SOURCES / "python_embedding.c"]
C_HEADERS = [SOURCES / "python_embedding.h", SOURCES / "fmi2Functions.h", SOURCES / "fmi2FunctionTypes.h",
             SOURCES / "fmi2TypesPlatform.h"]
# The report set's accuracy (written by `vehicle-rigs results-page`), shown in the documentation of
# the FMUs it measures
ACCURACY = SOURCES / "expected_accuracy.md"
ACCURACY_DOCUMENTED = ("IntegratedEstimatorFmu",)
COMMON = "vehicle_common"  # units and checks: every FMU's library and runtime import them
PLATFORM = "linux64"
COPYRIGHT = "Copyright (c) 2026 the vehicle-estimator project"

# FMUs whose packed library has compiled kernels: module → its warm-up function (ships numba's cache)
COMPILED = {"VehiclePlant": ("vehicle", "warm_up")}

# FMU model identifier → (slave script, library package, packed package name, third-party modules)
FMUS = {
    "VehiclePlant": ("vehicle_plant_fmu.py", "vehicle_plant", "vehicle_plant_fmu_lib", ("numpy", "numba")),
    "ManeuverDriverFmu": ("maneuver_driver_fmu.py", "vehicle_plant", "maneuver_driver_fmu_lib", ("numpy",)),
    "IntegratedEstimatorFmu": ("integrated_estimator_fmu.py", "vehicle_estimator", "vehicle_estimator_fmu_lib", ()),
}
# Imported when present: the plant's equations run interpreted without numba (about ten times slower)
OPTIONAL_MODULES = ("numba",)
DISTRIBUTION = "vehicle-estimator"
GUID_NAMESPACE = uuid.UUID("6f1c3a52-93d4-4c1e-9a57-0a4e2c9b7d11")


def package_folder(name: str) -> Path:
    """The folder of the installed package ``name`` (the libraries an FMU packs)."""
    return Path(importlib.import_module(name).__file__).resolve().parent


def project_metadata() -> dict[str, str]:
    """Version and license of every FMU: the installed distribution's metadata."""
    meta = importlib.metadata.metadata(DISTRIBUTION)
    return {"version": meta["Version"], "license": meta.get("License-Expression") or meta.get("License") or ""}


def compile_binary(folder: Path) -> Path:
    """The FMU binary (``C_SOURCES``) as a shared library in ``folder`` (the system compiler,
    ``cc``). Every warning is an error; only the fmi2 functions are exported (their declarations in
    ``fmi2Functions.h`` carry the visibility)."""
    target = folder / "fmi2_python.so"
    compiler = shutil.which("cc") or shutil.which("gcc")
    if compiler is None:
        raise RuntimeError("building the FMUs needs a C compiler (cc or gcc) on PATH")
    command = [compiler, "-shared", "-fPIC", "-O2", "-fvisibility=hidden", "-Wall", "-Wextra", "-Werror",
               "-Wno-unused-parameter", "-Wno-format-truncation", f"-I{SOURCES}", "-o", str(target),
               *map(str, C_SOURCES), "-ldl", "-lpthread"]
    done = subprocess.run(command, capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"compiling the FMU binary failed:\n{done.stderr}")
    return target


def python_runtime(modules: tuple[str, ...]) -> dict[str, object]:
    """The Python this build runs on, as a C host must find it: libpython, home, and the folders
    holding the third-party ``modules`` an FMU imports."""
    library = Path(sysconfig.get_config_var("LIBDIR") or "") / (sysconfig.get_config_var("INSTSONAME") or "")
    paths = []
    for name in modules:
        folder = str(Path(importlib.import_module(name).__file__).resolve().parents[1])
        if folder not in paths:
            paths.append(folder)
    return {
        "libpython": str(library) if library.is_file() else "",
        "python_home": sys.base_prefix,
        "python_path": paths,
        "version": platform.python_version(),
        "major_minor": f"{sys.version_info[0]}.{sys.version_info[1]}",
        "requires": [name for name in modules if name not in OPTIONAL_MODULES],
        "packages": {name: importlib.import_module(name).__version__ for name in modules},
    }


def external_dependencies(model: str, runtime: dict[str, object]) -> str:
    """``documentation/externalDependencies.txt``: what a host machine must have, and how the FMU
    finds its Python (the rule ``python_embedding.c`` implements)."""
    packages = runtime["packages"]
    needs = ", ".join(f"{k} {v}" for k, v in packages.items()) if packages else "nothing beyond the standard library"
    modules = " and ".join(runtime["requires"]) or "no third-party module"
    optional = [name for name in runtime["packages"] if name not in runtime["requires"]]
    lines = [
        f"{model}: external dependencies",
        "",
        f"Platform: {PLATFORM} (x86_64 Linux, glibc). Other platforms are not built.",
        "Python: CPython 3.10 or newer, built with a shared libpython (--enable-shared; pyenv builds with",
        "    PYTHON_CONFIGURE_OPTS=--enable-shared, Debian's and Ubuntu's python3 with libpython3.x,",
        "    python.org and conda builds are).",
        f"Python packages: {needs} (the versions it was built and tested with; the FMU imports {modules}).",
        "",
        "Which Python runs the FMU",
        "",
        "In a Python host (fmpy, libcosimpy, a Python-based tool) the FMU runs on the host's own",
        "interpreter and imports the packages it needs from the host's environment.",
        "",
        "In a C or C++ host (FMI Library, Simulink, Dymola, OpenModelica, a HIL tool) the FMU embeds a",
        "CPython, chosen once per process, at the first fmi2Instantiate, in this order:",
        "  1. the Python executable named by the environment variable VEHICLE_FMU_PYTHON (a path, or a",
        "     name looked up on PATH). If it is not usable, instantiation fails and says why; the FMU",
        "     does not fall back to another Python. A virtual environment's python works: its",
        "     site-packages are added to the embedded interpreter's sys.path.",
        "  2. the Python the FMU was built with, if it is still at the recorded place:",
        f"         libpython:   {runtime['libpython'] or '(none: the building Python has no shared libpython)'}",
        f"         Python home: {runtime['python_home']}",
    ]
    for path in runtime["python_path"]:
        lines.append(f"         packages:    {path}")
    lines += [
        "  3. python3, then python3.14, python3.13, python3.12, python3.11, python3.10, found on PATH.",
        f"A Python is usable when it is CPython 3.10 or newer, has a shared libpython and imports {modules}.",
    ]
    if optional:
        lines.append(f"{' and '.join(optional)}: used when that Python has it (without numba the plant's equations "
                     "run interpreted, about ten times slower).")
    lines += [
        "A candidate executable is asked (with -I, in a child process stopped after 20 s) for its",
        "libpython, its home and its sys.path. The recorded package folders above are added only when",
        f"the running Python is {runtime['major_minor']}, the version they were installed for.",
        "",
        "With logging on, fmi2Instantiate logs (category logAll) which Python it embedded and why.",
        "When none is usable, fmi2Instantiate returns NULL and logs every candidate it tried and why it",
        "was refused. An FMU parameter cannot choose the Python: parameters are set after",
        "fmi2Instantiate, and the interpreter must run before the FMU's variables exist.",
        "The interpreter is never finalized by the FMU. All of the project's FMUs in one process share",
        "one interpreter: set VEHICLE_FMU_PYTHON to a Python that has every FMU's packages.",
    ]
    return "\n".join(lines) + "\n"


def build(out_dir: Path, names: list[str] | None = None) -> list[Path]:
    """Build the FMUs named in ``names`` (default all) into ``out_dir``; return their paths."""
    out_dir.mkdir(parents=True, exist_ok=True)
    built = []
    project = project_metadata()
    with tempfile.TemporaryDirectory(prefix="build_fmus_") as work:
        binary = compile_binary(Path(work))
        for model, (script, library, packed, modules) in FMUS.items():
            if names and model not in names:
                continue
            built.append(_build_one(model, script, library, packed, modules, binary, out_dir, project))
    return built


def _build_one(model: str, script: str, library: str, packed: str, modules: tuple[str, ...], binary: Path,
               out_dir: Path, project: dict) -> Path:
    version = project["version"]
    sys.path.insert(0, str(SOURCES))
    try:
        from model_description import FmuInfo, documentation_html, markdown_html, model_description_xml
    finally:
        sys.path.remove(str(SOURCES))
    with tempfile.TemporaryDirectory(prefix=f"build_{model}_") as tmp:
        # The packed package is named after the FMU *and* a digest of its sources: two builds of
        # the same FMU loaded in one process (an old .ssp beside a fresh one) must not share a
        # module either. The GUID follows from the same digest (a rebuild of the same sources is
        # the same FMU).
        library_folder, common_folder = package_folder(library), package_folder(COMMON)
        sources = (sorted(library_folder.rglob("*.py")) + sorted(common_folder.rglob("*.py")) + RUNTIME
                   + [SOURCES / script, *C_SOURCES, *C_HEADERS])
        digest = hashlib.sha1(version.encode() + b"".join(f.read_bytes() for f in sources)).hexdigest()
        unique = f"{packed}_{digest[:10]}"
        guid = "{" + str(uuid.uuid5(GUID_NAMESPACE, f"{model}:{digest}")) + "}"
        resources = Path(tmp) / "resources"
        package = resources / unique
        shutil.copytree(library_folder, package, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
        for f in RUNTIME:
            shutil.copy2(f, package / f.name)
        shutil.copytree(common_folder, package / COMMON, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
        _use_packed_common(package, f"{unique}.{COMMON}")
        (package / "_fmu_build.py").write_text(
            f'"""Written by vehicle_fmus.build."""\nGUID = {guid!r}\nMODEL = {model!r}\nVERSION = {version!r}\n')
        slave_module = Path(script).stem
        (package / script).write_text((SOURCES / script).read_text().replace(f"{packed}.", f"{unique}."))
        runtime = python_runtime(modules)
        entry = [f"package={unique}", f"slave={unique}.{slave_module}:{model}",
                 f"libpython={runtime['libpython']}", f"python_home={runtime['python_home']}",
                 f"python_version={runtime['major_minor']}", f"requires={','.join(runtime['requires'])}"]
        entry += [f"python_path={p}" for p in runtime["python_path"]]
        (resources / "fmu_entry.txt").write_text("\n".join(entry) + "\n")

        sys.path.insert(0, str(resources))
        try:
            module = importlib.import_module(f"{unique}.{slave_module}")
            slave_class = getattr(module, model)
            slave = slave_class(instance_name="build")
            support = importlib.import_module(f"{unique}.fmu_support")
            info = FmuInfo(
                model_name=model, model_identifier=model, guid=guid, description=slave_class.description,
                author=slave_class.author, version=version, copyright=COPYRIGHT, license=project["license"],
                default_experiment=(0.0, 30.0, SAMPLE_TIME_S),
                log_categories=list(support.LOG_CATEGORIES.items()))
            xml = model_description_xml(info, slave.variables, support.UNITS, support.DISPLAY_UNITS)
            dependencies = external_dependencies(model, runtime)
            sections = slave.documentation_sections() if hasattr(slave, "documentation_sections") else []
            if model in ACCURACY_DOCUMENTED and ACCURACY.is_file():
                sections.append(("Expected accuracy", markdown_html(ACCURACY.read_text())))
            page = documentation_html(info, slave.variables, sections, dependencies)
            if model in COMPILED:
                _compile_cache(package, *COMPILED[model])
        finally:
            sys.path.remove(str(resources))
            for key in [k for k in sys.modules if k == unique or k.startswith(unique + ".")]:
                del sys.modules[key]

        target = out_dir / f"{model}.fmu"
        with zipfile.ZipFile(target, "w", compression=zipfile.ZIP_DEFLATED) as archive:
            archive.writestr("modelDescription.xml", xml)
            archive.write(binary, f"binaries/{PLATFORM}/{model}.so")
            archive.writestr("documentation/index.html", page)
            archive.writestr("documentation/externalDependencies.txt", dependencies)
            for f in sorted(resources.rglob("*")):
                if f.is_dir() or (f.parent.name == "__pycache__" and f.suffix not in (".nbi", ".nbc")):
                    continue  # bytecode is left out; numba's cache of the compiled kernels is shipped
                archive.write(f, "resources/" + f.relative_to(resources).as_posix())
    return target


def _use_packed_common(package: Path, packed_name: str) -> None:
    """Point every import of ``vehicle_common`` in the packed ``package`` at its packed copy
    ``packed_name`` (an absolute import of a name no other FMU uses)."""
    pattern = re.compile(rf"^(\s*)(from|import) {COMMON}\b", re.MULTILINE)
    for path in package.rglob("*.py"):
        text = path.read_text(encoding="utf-8")
        packed = pattern.sub(rf"\1\2 {packed_name}", text)
        if packed != text:
            path.write_text(packed, encoding="utf-8")


def _compile_cache(package: Path, module: str, warm_up: str) -> None:
    """Compile the packed library's kernels (``module.warm_up()``) so that numba's cache files lie
    beside the sources they belong to (shipped by ``_build_one``).

    numba keys a cache entry by the source file's content digest, the signature and the CPU, not by
    the path: the extracted FMU finds it wherever it is unpacked. On another CPU type numba compiles
    once and caches beside the extracted sources."""
    cache = package / "__pycache__"
    shutil.rmtree(cache, ignore_errors=True)
    getattr(importlib.import_module(f"{package.name}.{module}"), warm_up)()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("plant_fmus"), help="output folder (default ./plant_fmus)")
    parser.add_argument("names", nargs="*", help=f"FMUs to build (default all: {', '.join(FMUS)})")
    args = parser.parse_args(argv)
    for path in build(args.out, args.names):
        print(f"built {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

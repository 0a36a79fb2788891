"""A fixed-step co-simulation master on fmpy for the SSP rigs (SSP 1.0 SSD + SSV).

``load_rig`` reads a rig folder or ``.ssp`` archive: it validates ``SystemStructure.ssd`` and
every bound ``.ssv`` against the SSP 1.0 schemas (the ones fmpy ships), checks that every
component's FMU exists and every connection joins declared connectors, and raises ``RigError``
naming the file and the element at fault. ``run_rig`` instantiates the FMUs, applies each
component's ParameterBindings (fmpy's own ``simulate_ssp`` ignores them), and steps the components
at the rig's step size in the order the rig declares (Gauss-Seidel: each component reads its
inputs from the outputs its sources have at that moment). Every output connector is recorded;
``write_csv`` and ``write_mat`` store the result.
"""

from __future__ import annotations

import csv
import ctypes
import math
import tempfile
import time
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from fmpy import read_model_description
from fmpy.fmi2 import (
    fmi2Boolean,
    fmi2Integer,
    fmi2Real,
    fmi2ValueReference,
)
from lxml import etree

from vehicle_common.units import SAMPLE_TIME_S

from .fmu_runner import FmuInstance
from .input_checks import InputError, check_fmu

__all__ = ["RigError", "Rig", "ComponentSpec", "load_rig", "pack_rig", "run_rig", "write_csv", "read_csv",
           "write_mat", "STEP_TIMING_KEY"]

NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
      "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
      "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues"}
STEP_ANNOTATION = "org.vehicle-estimator.fixed-step"
STEP_TIMING_KEY = "communication step"  # run_rig's step_timing entry for the whole step


class RigError(ValueError):
    """A rig that cannot be run; the message names the file and the element."""


@dataclass
class ComponentSpec:
    name: str
    fmu: Path
    parameters: dict = field(default_factory=dict)
    inputs: dict[str, str] = field(default_factory=dict)  # connector → type
    outputs: dict[str, str] = field(default_factory=dict)


@dataclass
class Rig:
    name: str
    root: Path
    components: list[ComponentSpec]
    connections: list[tuple[str, str, str, str]]  # (start element, connector, end element, connector)
    start_time: float
    stop_time: float
    step_size: float
    description: str = ""
    _tempdir: tempfile.TemporaryDirectory | None = None

    def component(self, name: str) -> ComponentSpec:
        return next(c for c in self.components if c.name == name)


def _validate(root, schema: str, path: Path) -> None:
    """``root`` against the SSP 1.0 schema ``schema``, by fmpy's own validation (fmpy ships the
    standard's schemas); a RigError names the file and the first problems."""
    from fmpy.ssp.ssd import validate_tree

    try:
        validate_tree(root, schema)
    except Exception as error:  # noqa: BLE001 - fmpy raises a bare Exception listing the problems
        problems = [line.strip() for line in str(error).splitlines()[1:4]]
        raise RigError(f"{path}: not a valid SSP 1.0 document ({schema}): {'; '.join(problems)}") from None


def _parse(path: Path):
    try:
        return etree.parse(str(path)).getroot()
    except (OSError, etree.XMLSyntaxError) as error:
        raise RigError(f"{path}: cannot read XML: {error}") from None


def read_ssv(path: Path) -> dict:
    """Parameter name → value (float, int, bool or str) of an SSV file."""
    if not path.is_file():
        raise RigError(f"{path}: parameter set not found")
    root = _parse(path)
    _validate(root, "SystemStructureParameterValues.xsd", path)
    values = {}
    for p in root.findall("ssv:Parameters/ssv:Parameter", NS):
        typed = p[0]
        kind = etree.QName(typed).localname
        raw = typed.get("value")
        try:
            if kind == "Real":
                values[p.get("name")] = float(raw)
            elif kind == "Integer":
                values[p.get("name")] = int(raw)
            elif kind == "Boolean":
                if raw not in ("true", "false"):
                    raise ValueError(raw)
                values[p.get("name")] = raw == "true"
            else:
                values[p.get("name")] = raw
        except (TypeError, ValueError):
            raise RigError(f"{path}: parameter {p.get('name')}: {raw!r} is not an SSV {kind} value") from None
    return values


def load_rig(path: str | Path) -> Rig:
    """Read and check a rig folder (with ``SystemStructure.ssd``) or ``.ssp`` archive."""
    path = Path(path)
    tempdir = None
    if path.suffix == ".ssp":
        if not path.is_file():
            raise RigError(f"{path}: rig archive not found")
        tempdir = tempfile.TemporaryDirectory(prefix=f"rig_{path.stem}_")
        try:
            with zipfile.ZipFile(path) as zf:
                zf.extractall(tempdir.name)
        except zipfile.BadZipFile as error:
            raise RigError(f"{path}: not a zip archive: {error}") from None
        root_dir = Path(tempdir.name)
    else:
        root_dir = path
    ssd_path = root_dir / "SystemStructure.ssd"
    if not ssd_path.is_file():
        raise RigError(f"{ssd_path}: SystemStructure.ssd not found")
    root = _parse(ssd_path)
    _validate(root, "SystemStructureDescription.xsd", ssd_path)
    system = root.find("ssd:System", NS)
    components = []
    for c in system.findall("ssd:Elements/ssd:Component", NS):
        name, source = c.get("name"), c.get("source")
        fmu = root_dir / source
        if not fmu.is_file():
            raise RigError(f"{ssd_path}: Component '{name}': source '{source}' not found "
                           f"(run `python -m vehicle_rigs build`)")
        spec = ComponentSpec(name, fmu)
        sources: dict[str, Path] = {}
        for conn in c.findall("ssd:Connectors/ssd:Connector", NS):
            kind = etree.QName(conn[0]).localname if len(conn) else "Real"
            (spec.inputs if conn.get("kind") == "input" else spec.outputs)[conn.get("name")] = kind
        for binding in c.findall("ssd:ParameterBindings/ssd:ParameterBinding", NS):
            ssv = binding.get("source")
            if ssv is None:
                raise RigError(f"{ssd_path}: Component '{name}': ParameterBinding without a source")
            prefix = binding.get("prefix") or ""
            values = read_ssv(root_dir / ssv)
            spec.parameters.update({prefix + k: v for k, v in values.items()})
            sources.update({prefix + k: root_dir / ssv for k in values})
        _check_parameters(spec, sources, ssd_path)
        components.append(spec)
    by_name = {c.name: c for c in components}
    connections = []
    for conn in system.findall("ssd:Connections/ssd:Connection", NS):
        a, b, c, d = (conn.get(k) for k in ("startElement", "startConnector", "endElement", "endConnector"))
        where = f"{ssd_path}: Connection {a}.{b} -> {c}.{d}"
        if a not in by_name or c not in by_name:
            raise RigError(f"{where}: unknown element '{a if a not in by_name else c}'")
        if b not in by_name[a].outputs:
            raise RigError(f"{where}: '{b}' is not an output connector of '{a}'")
        if d not in by_name[c].inputs:
            raise RigError(f"{where}: '{d}' is not an input connector of '{c}'")
        if by_name[a].outputs[b] != by_name[c].inputs[d]:
            raise RigError(f"{where}: joins a {by_name[a].outputs[b]} output to a {by_name[c].inputs[d]} input")
        connections.append((a, b, c, d))
    experiment = root.find("ssd:DefaultExperiment", NS)
    start = float(experiment.get("startTime", 0.0)) if experiment is not None else 0.0
    stop = float(experiment.get("stopTime", 10.0)) if experiment is not None else 10.0
    step, order = SAMPLE_TIME_S, None
    if experiment is not None:
        for a in experiment.findall("ssd:Annotations/ssc:Annotation", NS):
            if a.get("type") == STEP_ANNOTATION and len(a):
                step = float(a[0].get("stepSize", step))
                order = (a[0].get("order") or "").split() or None
    if order:
        unknown = [n for n in order if n not in by_name]
        if unknown:
            raise RigError(f"{ssd_path}: Annotation {STEP_ANNOTATION}: unknown component '{unknown[0]}' in order")
        components = [by_name[n] for n in order] + [c for c in components if c.name not in order]
    return Rig(root.get("name"), root_dir, components, connections, start, stop, step,
               root.get("description", ""), tempdir)


def _check_parameters(spec: ComponentSpec, sources: dict[str, Path], ssd_path: Path) -> None:
    """Before anything runs: the component's FMU is readable and every value of its parameter set
    names one of its parameters, has its type and lies within its declared min/max."""
    try:
        check_fmu(spec.fmu)
        description = read_model_description(str(spec.fmu), validate=False)
    except InputError as error:
        raise RigError(f"{ssd_path}: Component '{spec.name}': {error}") from None
    except Exception as error:  # noqa: BLE001 - fmpy raises several kinds for a broken description
        raise RigError(f"{ssd_path}: Component '{spec.name}': {spec.fmu} has no readable modelDescription.xml: "
                       f"{error}") from None
    variables = {v.name: v for v in description.modelVariables}
    for name, value in spec.parameters.items():
        where = f"{sources.get(name, ssd_path)}: parameter set of '{spec.name}': {name}"
        variable = variables.get(name)
        if variable is None:
            raise RigError(f"{where}: '{name}' is not a variable of {spec.fmu.name}")
        if variable.causality not in ("parameter", "input") or variable.variability == "constant":
            raise RigError(f"{where}: a {variable.causality} of {spec.fmu.name}, not a parameter")
        expected = {"Real": (int, float), "Integer": (int,), "Boolean": (bool,), "String": (str,)}[variable.type]
        if isinstance(value, bool) != (variable.type == "Boolean") or not isinstance(value, expected):
            raise RigError(f"{where}: {value!r} given, {spec.fmu.name} declares a {variable.type}")
        if variable.type in ("Real", "Integer"):
            if not math.isfinite(value):
                raise RigError(f"{where}: {value!r} is not a finite number")
            low = -math.inf if variable.min is None else float(variable.min)
            high = math.inf if variable.max is None else float(variable.max)
            if not low <= value <= high:
                raise RigError(f"{where} = {value:g} is outside its allowed range [{low:g}, {high:g}]")


def pack_rig(folder: Path, fmu_dir: Path, out: Path) -> Path:
    """Zip a rig folder and the FMUs its components name into ``out`` (a ``.ssp``)."""
    folder, fmu_dir, out = Path(folder), Path(fmu_dir), Path(out)
    root = _parse(folder / "SystemStructure.ssd")
    out.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as zf:
        for file in sorted(folder.rglob("*")):
            if file.is_file():
                zf.write(file, file.relative_to(folder).as_posix())
        for c in root.findall("ssd:System/ssd:Elements/ssd:Component", NS):
            source = c.get("source")
            fmu = fmu_dir / Path(source).name
            if not fmu.is_file():
                raise RigError(f"{folder / 'SystemStructure.ssd'}: Component '{c.get('name')}': FMU {fmu} not built")
            zf.write(fmu, source)
    return out


_CTYPES = {"Real": fmi2Real, "Integer": fmi2Integer, "Boolean": fmi2Boolean}


class _Outputs:
    """One component's output connectors of one FMI type, read into a C buffer (``read``) after each
    of its steps; ``view`` is that buffer as a numpy array (what the recording and the feeds copy)."""

    def __init__(self, slave, names: list[str], vrs: list[int], kind: str) -> None:
        n = len(vrs)
        self.names, self.kind = names, kind
        self.buffer = (_CTYPES[kind] * n)()
        self.view = np.ctypeslib.as_array(self.buffer)
        self._slave, self._n, self._vrs = slave, n, (fmi2ValueReference * n)(*vrs)
        self._getter = getattr(slave, f"fmi2Get{kind}")  # fmpy raises FMICallException on an error status

    def read(self) -> None:
        self._getter(self._slave.component, self._vrs, self._n, self.buffer)


class _Feed:
    """The connections from one source's outputs of one type to one component's inputs: the values
    the source's ``_Outputs`` read after its last step, written to the inputs in one set call."""

    def __init__(self, source: _Outputs, positions: list[int], target, target_vrs: list[int]) -> None:
        n = len(positions)
        self._source, self._positions = source, np.asarray(positions, dtype=np.intp)
        self._buffer = (_CTYPES[source.kind] * n)()
        self._view = np.ctypeslib.as_array(self._buffer)
        self._target, self._n, self._vrs = target, n, (fmi2ValueReference * n)(*target_vrs)
        self._setter = getattr(target, f"fmi2Set{source.kind}")

    def write(self) -> None:
        self._view[:] = self._source.view[self._positions]
        self._setter(self._target.component, self._vrs, self._n, self._buffer)


class _Injection:
    """A feed that rewrites one component's Real inputs through a fault injector (after the
    connections' feeds have written them; ``time`` is set by the master each step)."""

    def __init__(self, rig: Rig, spec, fmu, outputs: dict, injector) -> None:
        self.time = 0.0
        self.injector = injector
        self.names = list(injector.channels)
        sources = {d: (a, b) for a, b, c, d in rig.connections if c == spec.name}
        missing = [name for name in self.names if name not in sources]
        if missing:
            raise RigError(f"{rig.root}: fault on {spec.name}.{missing[0]}, which no connection feeds")
        self.sources = [(outputs[sources[name][0], "Real"], outputs[sources[name][0], "Real"].names.index(
            sources[name][1])) for name in self.names]
        self.slave = fmu.slave
        self.vrs = (fmi2ValueReference * len(self.names))(*(fmu.variables[name].valueReference for name in self.names))
        self.buffer = (ctypes.c_double * len(self.names))()

    def write(self) -> None:
        clean = [float(source.view[index]) for source, index in self.sources]
        faulty = self.injector.apply_channels(self.time, clean)
        for j, value in enumerate(faulty):
            self.buffer[j] = value
        self.slave.fmi2SetReal(self.slave.component, self.vrs, len(self.names), self.buffer)


def _instantiate(rig: Rig, instances: dict[str, FmuInstance]) -> None:
    """Instantiate and initialise every component into ``instances`` (a dict the caller closes
    whatever happens), with the parameters of its parameter set."""
    for spec in rig.components:
        fmu = FmuInstance(spec.fmu, f"{rig.name}.{spec.name}")
        instances[spec.name] = fmu
        unknown = [k for k in spec.parameters if k not in fmu.variables]
        if unknown:
            raise RigError(f"{rig.root}: parameter set of '{spec.name}': '{unknown[0]}' is not a variable of "
                           f"{spec.fmu.name}")
        try:
            fmu.initialize(spec.parameters, rig.start_time)
        except ValueError as error:  # the FMU refused a value (its message names it)
            raise RigError(f"{rig.root}: {error}") from None


def _output_readers(rig: Rig, instances: dict[str, FmuInstance]) -> dict[tuple[str, str], _Outputs]:
    """Each component's output connectors, one reading per FMI type: (component, type) → reader."""
    outputs: dict[tuple[str, str], _Outputs] = {}
    for spec in rig.components:
        fmu = instances[spec.name]
        for kind in ("Real", "Integer", "Boolean"):
            names = [n for n, t in spec.outputs.items() if t == kind]
            if names:
                outputs[spec.name, kind] = _Outputs(fmu.slave, names, fmu.vr(names), kind)
    return outputs


def _exchange_plans(rig: Rig, instances: dict[str, FmuInstance], outputs: dict[tuple[str, str], _Outputs],
                    injector, injected_component: str) -> tuple[list, _Injection | None]:
    """Per component, in the rig's order: (its doStep, the feeds of its inputs — one per source
    component and connector type, checked against both FMUs' declarations —, its output readers);
    and the fault injector's feed, if any."""
    plans = []
    injection = None
    for spec in rig.components:
        fmu = instances[spec.name]
        by_source: dict[tuple[str, str], tuple[list[int], list[int]]] = {}
        for a, b, c, d in rig.connections:
            if c != spec.name:
                continue
            kind = spec.inputs[d]
            for owner, connector in ((instances[a], b), (fmu, d)):
                declared = owner.variables[connector].type
                if declared != kind:
                    raise RigError(f"{rig.root}: connector {owner.name}.{connector} is a {kind} in the SSD but a "
                                   f"{declared} in {owner.path.name}")
            source = outputs.get((a, kind))
            if source is None or b not in source.names:
                raise RigError(f"{rig.root}: connection {a}.{b} -> {c}.{d}: {a}.{b} is not an output connector")
            src, dst = by_source.setdefault((a, kind), ([], []))
            src.append(source.names.index(b))
            dst.append(fmu.variables[d].valueReference)
        feeds = [_Feed(outputs[a, kind], src, fmu.slave, dst) for (a, kind), (src, dst) in by_source.items()]
        readers = [outputs[key] for key in outputs if key[0] == spec.name]
        if injector is not None and spec.name == injected_component:
            injection = _Injection(rig, spec, fmu, outputs, injector)
            feeds.append(injection)
        plans.append((fmu.slave.doStep, feeds, readers))
    return plans, injection


def run_rig(rig: Rig, progress=None, timeout_s: float | None = None,
            step_timing: dict[str, list[float]] | None = None, injector=None,
            injected_component: str = "estimator", pacer=None) -> dict[str, np.ndarray]:
    """Simulate ``rig``; return ``time`` and every output connector as ``component.connector``.

    ``injector``, if given (a ``fault_injection.FaultInjector``), corrupts the Real inputs of
    ``injected_component`` named by its faults' channels after the connections have set them, as
    a fault between a sensor and the estimator would (the sources run as in the clean rig).

    ``progress``, if given, is called with the fraction done (0…1) about every 2 % of the run;
    ``timeout_s``, if given, bounds the run's wall time (a ``TimeoutError`` when exceeded);
    ``step_timing``, if given, receives each component's doStep wall times [s] under its name and
    each whole communication step's (exchange, doSteps, recording) under ``STEP_TIMING_KEY``;
    ``pacer``, if given (a ``realtime.RealtimePacer`` with the rig's step as its period), releases
    each communication step at its wall-clock time and records its latency (HIL-style runs).

    Each component's outputs are read once, right after its doStep (and after initialisation); its
    connections and the recording copy from that reading. This is the Gauss-Seidel exchange exactly,
    direct feedthrough included: a component's outputs can change only when its inputs are set,
    which happens just before its own doStep, after which they are read again."""
    started = time.perf_counter()
    instances: dict[str, FmuInstance] = {}
    try:
        _instantiate(rig, instances)
        outputs = _output_readers(rig, instances)
        plans, injection = _exchange_plans(rig, instances, outputs, injector, injected_component)
        recorded = list(outputs.items())
        n = int(round((rig.stop_time - rig.start_time) / rig.step_size))
        buffers = [np.empty((n + 1, len(reader.names))) for _, reader in recorded]
        for buf, (_, reader) in zip(buffers, recorded):
            reader.read()
            buf[0] = reader.view
        dt = rig.step_size
        every = max(1, n // 50)
        clock = time.perf_counter
        timings = whole = None
        if step_timing is not None:
            timings = [step_timing.setdefault(spec.name, []) for spec in rig.components]
            whole = step_timing.setdefault(STEP_TIMING_KEY, [])
        if pacer is not None:
            pacer.prepare()
        for k in range(n):
            if pacer is not None:
                pacer.wait(k)
            step_start = clock()
            t = rig.start_time + k * dt
            if injection is not None:
                injection.time = t + dt  # the inputs of this step are the sources' state at t + dt
            for c, (do_step, feeds, readers) in enumerate(plans):
                for feed in feeds:
                    feed.write()
                if timings is None:
                    do_step(t, dt)
                else:
                    begin = clock()
                    do_step(t, dt)
                    timings[c].append(clock() - begin)
                for reader in readers:
                    reader.read()
            for buf, (_, reader) in zip(buffers, recorded):
                buf[k + 1] = reader.view
            if whole is not None:
                whole.append(clock() - step_start)
            if pacer is not None:
                pacer.done(k)
            if (k + 1) % every == 0:
                if progress is not None:
                    progress((k + 1) / n)
                if timeout_s is not None and time.perf_counter() - started > timeout_s:
                    raise TimeoutError(f"{rig.name}: run exceeded its {timeout_s:g} s timeout at t = {t + dt:.2f} s")
        if pacer is not None:
            pacer.finish()
        columns: dict[str, np.ndarray] = {}
        for buf, ((component, _), reader) in zip(buffers, recorded):
            for j, name in enumerate(reader.names):
                columns[f"{component}.{name}"] = buf[:, j]
        columns["time"] = rig.start_time + np.arange(n + 1) * dt
        return columns
    finally:
        for fmu in instances.values():
            fmu.close()
        if rig._tempdir is not None:
            rig._tempdir.cleanup()
            rig._tempdir = None


def write_csv(result: dict[str, np.ndarray], path: Path) -> Path:
    names = ["time"] + sorted(k for k in result if k != "time")
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(names)
        for row in zip(*(result[n] for n in names)):
            writer.writerow(f"{v:.10g}" for v in row)
    return path


def read_csv(path: Path) -> dict[str, np.ndarray]:
    """A result written by ``write_csv``, column name → array; a RigError names the line of a
    truncated or damaged file."""
    path = Path(path)
    if not path.is_file():
        raise RigError(f"{path}: result file not found")
    try:
        with open(path, newline="") as f:
            reader = csv.reader(f)
            header = next(reader, None)
            if not header or header[0] != "time" or len(set(header)) != len(header):
                raise RigError(f"{path}: not a result table (the first row must name the columns, 'time' first)")
            rows = []
            for line, row in enumerate(reader, start=2):
                if len(row) != len(header):
                    raise RigError(f"{path}: line {line} has {len(row)} values for {len(header)} columns "
                                   "(a truncated or damaged file)")
                try:
                    rows.append([float(v) for v in row])
                except ValueError:
                    raise RigError(f"{path}: line {line} holds a value that is not a number") from None
    except (OSError, UnicodeDecodeError, csv.Error) as error:
        raise RigError(f"{path}: cannot be read as a result table: {error}") from None
    if len(rows) < 2:
        raise RigError(f"{path}: a result table needs at least two samples, it has {len(rows)}")
    data = np.array(rows)
    return {name: data[:, k] for k, name in enumerate(header)}


def write_mat(result: dict[str, np.ndarray], path: Path) -> Path:
    """MATLAB-readable: one variable per signal, ``component.connector`` → ``component__connector``."""
    from scipy.io import savemat

    path.parent.mkdir(parents=True, exist_ok=True)
    savemat(str(path), {k.replace(".", "__"): np.asarray(v, dtype=float) for k, v in result.items()},
            do_compression=True)
    return path


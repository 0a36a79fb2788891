"""The FMI 2.0 co-simulation runtime every FMU of this project runs: what the C binary calls.

``fmi2_python.c`` forwards each ``fmi2*`` call of the host to a method of ``Fmi2Instance`` and
returns the status it gets. This module enforces what FMI 2.0 (section 4.2.4, the co-simulation
state machine) asks of a slave, so that no host can make the FMU misbehave:

- **Call sequence.** Modes ``instantiated → initialization → stepComplete ⇄ stepFailed →
  terminated``, plus ``error``. A call not allowed in the current mode returns ``fmi2Error`` with a
  message naming the call and the mode; after any ``fmi2Error`` the instance is in ``error`` mode,
  where FMI 2.0 allows only the getters, ``fmi2SetFMUstate`` (a state saved earlier restores the
  instance), ``fmi2Reset`` and ``fmi2FreeInstance``. ``fmi2Fatal`` is never returned.
- **Value references and types.** Every get/set checks each value reference against the variable
  table (unknown → error; a Real's reference to ``fmi2SetString`` → error naming both types); a set
  checks causality and mode: parameters and inputs until initialisation ends, then inputs only;
  outputs never. Each list of references is checked once and then served from a cache keyed by the
  raw bytes the C layer passes (a master asks for the same lists every step).
- **Initialisation.** ``fmi2ExitInitializationMode`` checks each Real parameter against its
  declared min/max and then builds the model (``Slave.initialize``); an invalid parameter returns
  ``fmi2Error`` naming it and its range.
- **Sample time.** A slave with a ``sample_time_parameter`` (the estimator: ``sample_time_s``,
  5 ms) steps only in whole multiples of it: a communication step of n samples runs n internal
  steps on the held inputs; any other step size is refused with ``fmi2Discard`` and a message
  (the instance is then in ``stepFailed``: restore a saved FMU state, or terminate).
- **FMU state.** ``fmi2GetFMUstate`` deep-copies the slave's whole ``__dict__`` (every block's
  internal state, the variable values) and the runtime's mode and time; restoring it and
  re-running reproduces the run bit for bit. Serialised: a header (magic, format version, the
  FMU's GUID, SHA-256 of the payload) and the state as JSON of numbers and names
  (``fmu_state_codec``): corrupted or foreign bytes are refused, and no bytes a host is given can
  make deserialisation run code (the hash guards against accidents, not against a forger).
- **Logging.** Messages are queued (``take_log``) and the status returned with ``LOG_PENDING`` set
  so the C layer forwards them to the host's logger. Warnings and errors are always forwarded;
  ``fmi2OK``-level messages only with logging on.

Standard library only (packed into every FMU).
"""

from __future__ import annotations

import copy
import hashlib
import importlib
import math
import operator
import struct
from enum import IntEnum
from typing import Any

from ._fmu_build import GUID
from .fmu_state_codec import StateFormatError, decode_state, encode_state
from .fmu_support import CASTS, LOG_CATEGORIES, Boolean, Integer, Real, Slave, Status, String, log_category

__all__ = ["Fmi2Instance", "Mode", "instantiate", "LOG_PENDING"]

LOG_PENDING = 0x100  # status flag: messages are queued for the host's logger
_STATE_MAGIC = b"VEFMU-STATE"
_STATE_FORMAT = 2  # 2: JSON of numbers and names (1 was a pickle, never read)
_RELATIVE_STEP_TOLERANCE = 1e-9  # a step is a multiple of the sample time to this relative error
OK, WARNING, DISCARD, ERROR = (int(s) for s in (Status.OK, Status.WARNING, Status.DISCARD, Status.ERROR))


class Mode(IntEnum):
    INSTANTIATED = 0
    INITIALIZATION = 1
    STEP_COMPLETE = 2
    STEP_FAILED = 3
    TERMINATED = 4
    ERROR = 5


_M = Mode
_GET_MODES = frozenset((_M.INITIALIZATION, _M.STEP_COMPLETE, _M.STEP_FAILED, _M.TERMINATED, _M.ERROR))
_ANY_MODE = frozenset(Mode)
_MODE_NAMES = {_M.INSTANTIATED: "instantiated", _M.INITIALIZATION: "initialization mode",
               _M.STEP_COMPLETE: "stepComplete", _M.STEP_FAILED: "stepFailed", _M.TERMINATED: "terminated",
               _M.ERROR: "error"}
_PACK = {Real: "d", Integer: "i", Boolean: "i"}


def instantiate(slave_spec: str, instance_name: str, guid: str, resource_uri: str, visible: bool,
                logging_on: bool) -> Fmi2Instance:
    """Called by ``fmi2Instantiate``: ``slave_spec`` is ``module:Class`` of the FMU's slave."""
    module_name, class_name = slave_spec.split(":")
    slave_class = getattr(importlib.import_module(module_name), class_name)
    return Fmi2Instance(slave_class, instance_name, guid, resource_uri, logging_on)


class _State:
    """An FMU state: the slave's attributes and the runtime's mode and clock, deep copies."""

    __slots__ = ("guid", "slave", "mode", "time", "start_time", "last_successful_time", "parameters_set")

    def __init__(self, instance: Fmi2Instance) -> None:
        self.guid = GUID
        self.slave = copy.deepcopy(instance.slave_state())
        self.mode = int(instance.mode)
        self.time = instance.time
        self.start_time = instance.start_time
        self.last_successful_time = instance.last_successful_time
        self.parameters_set = instance.parameters_set


def _state_fields_valid(fields: Any) -> bool:
    """Whether decoded fields have the shape ``_State`` gives them (a forged state is refused
    before it touches the instance)."""
    if type(fields) is not dict or set(fields) != set(_State.__slots__) or type(fields["slave"]) is not dict:
        return False
    if any(type(k) is not str or not k.isidentifier() or k in Fmi2Instance._NOT_STATE for k in fields["slave"]):
        return False
    if fields["guid"] != GUID:
        return False
    if type(fields["mode"]) is not int or fields["mode"] not in set(int(m) for m in Mode):
        return False
    return all(type(fields[k]) in (int, float) for k in ("time", "start_time", "last_successful_time",
                                                         "parameters_set"))


class Fmi2Instance:
    """One FMU instance: the FMI 2.0 co-simulation state machine around a ``Slave``."""

    def __init__(self, slave_class: type[Slave], instance_name: str, guid: str, resource_uri: str = "",
                 logging_on: bool = False) -> None:
        self.slave_class = slave_class
        self.instance_name = instance_name
        self.guid_given = guid
        self.resource_uri = resource_uri
        self.logging_on = bool(logging_on)
        self.categories = set(LOG_CATEGORIES)
        self.messages: list[tuple[int, str, str]] = []
        self._new_slave()
        self.variables = self.slave.variables
        self._getters: dict[tuple[str, bytes], Any] = {}
        self._setters: dict[tuple[str, bytes, bool], Any] = {}

    def _new_slave(self) -> None:
        self.slave = self.slave_class(instance_name=self.instance_name)
        self.mode = Mode.INSTANTIATED
        self.start_time = 0.0
        self.time = 0.0
        self.last_successful_time = 0.0
        self.parameters_set = 0  # counts parameter sets (outputs in initialization mode follow them)
        self._provisional_at = -1

    # -- status and log plumbing -------------------------------------------------------------
    def _collect(self) -> None:
        """Move the slave's queued messages to the instance's queue."""
        if self.slave.messages:
            self.messages.extend(self.slave.messages)
            self.slave.messages.clear()

    def _status(self, status: int) -> int:
        self._collect()
        return status | LOG_PENDING if self.messages else status

    def _log(self, status: int, text: str) -> None:
        self.messages.append((status, log_category(status), f"{self.instance_name}: {text}"))

    def _error(self, text: str) -> int:
        """Log ``text`` as an error, enter error mode (FMI 2.0), return fmi2Error."""
        self._log(ERROR, text)
        self.mode = Mode.ERROR
        return self._status(ERROR)

    def _internal(self, call: str, error: BaseException) -> int:
        return self._error(f"{call}: internal error {type(error).__name__}: {error}")

    def _wrong_mode(self, call: str) -> int:
        return self._error(f"{call} is not allowed in {_MODE_NAMES[self.mode]}")

    def take_log(self) -> tuple[tuple[int, str, str], ...]:
        """The queued messages the host's logger should get (cleared)."""
        self._collect()
        messages = tuple(m for m in self.messages
                         if m[0] >= WARNING or (self.logging_on and (m[1] in self.categories)))
        self.messages.clear()
        return messages

    def refuse(self, text: str) -> int:
        """A call the C layer already found wrong (null arrays, foreign state pointers)."""
        return self._error(text)

    def instantiation_problem(self) -> int:
        if self.guid_given != GUID:
            self._log(ERROR, f"fmi2Instantiate: GUID {self.guid_given!r} is not this FMU's ({GUID!r})")
            return self._status(ERROR)
        return OK

    def free_instance(self) -> int:
        self.messages.clear()
        return OK

    def set_debug_logging(self, logging_on: bool, categories: tuple[str, ...]) -> int:
        unknown = [c for c in categories if c not in LOG_CATEGORIES]
        self.logging_on = bool(logging_on)
        known = [c for c in categories if c in LOG_CATEGORIES]
        self.categories = set(known) if known else set(LOG_CATEGORIES)
        if unknown:
            self._log(WARNING, f"fmi2SetDebugLogging: unknown log categories {unknown} ignored "
                               f"(this FMU has {list(LOG_CATEGORIES)})")
            return self._status(WARNING)
        return self._status(OK)

    # -- the call sequence ---------------------------------------------------------------------
    def setup_experiment(self, tolerance_defined: bool, tolerance: float, start_time: float,
                         stop_time_defined: bool, stop_time: float) -> int:
        if self.mode is not Mode.INSTANTIATED:
            return self._wrong_mode("fmi2SetupExperiment")
        if not math.isfinite(start_time) or (stop_time_defined and not stop_time >= start_time):
            return self._error(f"fmi2SetupExperiment: start time {start_time!r} and stop time {stop_time!r} "
                               "are not a finite interval")
        self.start_time = self.time = self.last_successful_time = float(start_time)
        return self._status(OK)

    def enter_initialization_mode(self) -> int:
        if self.mode is not Mode.INSTANTIATED:
            return self._wrong_mode("fmi2EnterInitializationMode")
        self.mode = Mode.INITIALIZATION
        return self._status(OK)

    def exit_initialization_mode(self) -> int:
        if self.mode is not Mode.INITIALIZATION:
            return self._wrong_mode("fmi2ExitInitializationMode")
        problem = self._parameter_problem()
        if problem is None:
            try:
                self.slave.initialize()
            except (ValueError, TypeError, ArithmeticError, KeyError) as error:
                problem = f"invalid parameter: {error}"
            except Exception as error:  # noqa: BLE001 - a defect: still an fmi2Error, never a crash
                return self._internal("fmi2ExitInitializationMode", error)
        if problem is not None:
            return self._error(f"fmi2ExitInitializationMode: {problem}")
        self.mode = Mode.STEP_COMPLETE
        self.time = self.last_successful_time = self.start_time
        return self._status(OK)

    def _parameter_problem(self) -> str | None:
        """The first Real parameter outside its declared [min, max] (or not finite), if any."""
        values = self.slave.values
        for v in self.variables:
            if v.causality != "parameter" or v.type != Real:
                continue
            x = values[v.name]
            low = -math.inf if v.min is None else v.min
            high = math.inf if v.max is None else v.max
            if not math.isfinite(x) or not low <= x <= high:
                return f"invalid parameter: {v.name}={x!r} outside allowed range [{v.min}, {v.max}]"
        return None

    def terminate(self) -> int:
        if self.mode not in (Mode.STEP_COMPLETE, Mode.STEP_FAILED):
            return self._wrong_mode("fmi2Terminate")
        self.mode = Mode.TERMINATED
        return self._status(OK)

    def reset(self) -> int:
        try:
            self._new_slave()
        except Exception as error:  # noqa: BLE001
            return self._internal("fmi2Reset", error)
        return self._status(OK)

    def cancel_step(self) -> int:
        return self._error("fmi2CancelStep: no step is in progress (this FMU steps synchronously, "
                           "canRunAsynchronuously=false)")

    # -- stepping -----------------------------------------------------------------------------
    def do_step(self, current_time: float, step_size: float, no_set_state_prior: bool) -> int:
        if self.mode is not Mode.STEP_COMPLETE:
            return self._wrong_mode("fmi2DoStep")
        if not (math.isfinite(current_time) and math.isfinite(step_size)) or step_size <= 0.0:
            return self._error(f"fmi2DoStep: communication point {current_time!r} and step size {step_size!r} "
                               "must be finite and the step size positive")
        slave = self.slave
        sample = slave.sample_time_parameter
        try:
            if sample is None:
                steps, h = 1, step_size
            else:
                h = slave.values[sample]
                steps = round(step_size / h)
                if steps < 1 or abs(steps * h - step_size) > _RELATIVE_STEP_TOLERANCE * step_size:
                    self.mode = Mode.STEP_FAILED
                    self.last_successful_time = current_time
                    self._log(DISCARD, f"fmi2DoStep: step size {step_size!r} s is not a whole multiple of "
                                       f"{sample}={h!r} s: step refused, nothing computed (use a multiple of the "
                                       f"sample time, or set {sample})")
                    return self._status(DISCARD)
            for i in range(steps):
                t = current_time + i * h
                if not slave.do_step(t, h):
                    self.mode = Mode.STEP_FAILED
                    self.last_successful_time = t
                    return self._status(DISCARD)
        except Exception as error:  # noqa: BLE001 - a defect inside a slave: fmi2Error, never fmi2Fatal
            return self._internal("fmi2DoStep", error)
        self.time = self.last_successful_time = current_time + step_size
        return self._status(OK) if slave.messages or self.messages else OK

    def get_status(self, kind_type: str, kind: int) -> tuple[int, Any]:
        call = f"fmi2Get{kind_type.removeprefix('fmi2').replace('Status', '')}Status"
        if self.mode not in (Mode.STEP_COMPLETE, Mode.STEP_FAILED, Mode.TERMINATED):
            return self._wrong_mode(call), None
        if kind_type == "fmi2Real" and kind == 2:  # fmi2LastSuccessfulTime
            return self._status(OK), float(self.last_successful_time)
        if kind_type == "fmi2Boolean" and kind == 3:  # fmi2Terminated
            return self._status(OK), 0
        self._log(DISCARD, f"{call}: status kind {kind} is not available (this FMU steps synchronously)")
        return self._status(DISCARD), None

    # -- get and set -----------------------------------------------------------------------------
    def _checked(self, call: str, kind: str, key: bytes) -> list[Any] | str:
        """The variables ``key`` (packed value references) names, or why not."""
        vrs = struct.unpack(f"={len(key) // 4}I", key)
        found = []
        for vr in vrs:
            if vr >= len(self.variables):
                return f"{call}: unknown value reference {vr}"
            v = self.variables[vr]
            if v.type != kind:
                def a(kind: str) -> str:
                    return f"an {kind}" if kind == Integer else f"a {kind}"
                return f"{call}: value reference {vr} ({v.name}) is {a(v.type)}, not {a(kind)}"
            found.append(v)
        return found

    def _getter(self, kind: str, key: bytes):
        getter = self._getters.get((kind, key))
        if getter is None:
            call = f"fmi2Get{kind}"
            found = self._checked(call, kind, key)
            if isinstance(found, str):
                return found
            names = [v.name for v in found]
            if kind == String:
                pick = operator.itemgetter(*names) if len(names) > 1 else (lambda values, n=names[0]: (values[n],))
                getter = (lambda values: tuple(pick(values))) if names else (lambda values: ())
            else:
                pack = struct.Struct(f"={len(names)}{_PACK[kind]}").pack
                if not names:
                    getter = lambda values: b""  # noqa: E731
                elif len(names) == 1:
                    name = names[0]
                    getter = lambda values: pack(values[name])  # noqa: E731
                else:
                    pick = operator.itemgetter(*names)
                    getter = lambda values: pack(*pick(values))  # noqa: E731
            self._getters[(kind, key)] = getter
        return getter

    def _get(self, kind: str, key: bytes) -> tuple[int, Any]:
        try:
            if self.mode not in _GET_MODES:
                return self._wrong_mode(f"fmi2Get{kind}"), None
            getter = self._getter(kind, key)
            if isinstance(getter, str):
                return self._error(getter), None
            if self.mode is Mode.INITIALIZATION and self._provisional_at != self.parameters_set:
                self._provisional_outputs()
            return (self._status(OK) if self.messages or self.slave.messages else OK), getter(self.slave.values)
        except Exception as error:  # noqa: BLE001
            return self._internal(f"fmi2Get{kind}", error), None

    def _provisional_outputs(self) -> None:
        """Outputs are ``initial="calculated"``: in initialization mode they are the model's at the
        current parameters (a parameter set since the last get recomputes them)."""
        self._provisional_at = self.parameters_set
        if self._parameter_problem() is not None:
            return
        try:
            self.slave.initialize()
        except (ValueError, TypeError, ArithmeticError, KeyError) as error:
            self._log(WARNING, f"outputs in initialization mode keep their start values: {error}")

    def get_real(self, key: bytes) -> tuple[int, Any]:
        return self._get(Real, key)

    def get_integer(self, key: bytes) -> tuple[int, Any]:
        return self._get(Integer, key)

    def get_boolean(self, key: bytes) -> tuple[int, Any]:
        return self._get(Boolean, key)

    def get_string(self, key: bytes) -> tuple[int, Any]:
        return self._get(String, key)

    def _setter(self, kind: str, key: bytes):
        before_start = self.mode in (Mode.INSTANTIATED, Mode.INITIALIZATION)
        setter = self._setters.get((kind, key, before_start))
        if setter is None:
            call = f"fmi2Set{kind}"
            found = self._checked(call, kind, key)
            if isinstance(found, str):
                return found
            for v in found:
                if v.causality == "output":
                    return f"{call}: {v.name} is an output; outputs cannot be set"
                if v.causality == "parameter" and not before_start:
                    return (f"{call}: {v.name} is a fixed parameter; it can be set only before "
                            "fmi2ExitInitializationMode (reset the instance to change it)")
            names = tuple(v.name for v in found)
            parameters = sum(v.causality == "parameter" for v in found)
            cast = CASTS[kind]
            unpack = None if kind == String else struct.Struct(f"={len(names)}{_PACK[kind]}").unpack
            setter = (names, parameters, cast, unpack)
            self._setters[(kind, key, before_start)] = setter
        return setter

    def _set(self, kind: str, key: bytes, data: Any) -> int:
        try:
            if self.mode not in (Mode.INSTANTIATED, Mode.INITIALIZATION, Mode.STEP_COMPLETE):
                return self._wrong_mode(f"fmi2Set{kind}")
            setter = self._setter(kind, key)
            if isinstance(setter, str):
                return self._error(setter)
            names, parameters, cast, unpack = setter
            values = data if unpack is None else unpack(data)
            store = self.slave.values
            if kind == Real:
                for name, value in zip(names, values):
                    store[name] = value
            else:
                for name, value in zip(names, values):
                    store[name] = cast(value)
            if parameters:
                self.parameters_set += 1
            return self._status(OK) if self.messages or self.slave.messages else OK
        except Exception as error:  # noqa: BLE001
            return self._internal(f"fmi2Set{kind}", error)

    def set_real(self, key: bytes, data: bytes) -> int:
        return self._set(Real, key, data)

    def set_integer(self, key: bytes, data: bytes) -> int:
        return self._set(Integer, key, data)

    def set_boolean(self, key: bytes, data: bytes) -> int:
        return self._set(Boolean, key, data)

    def set_string(self, key: bytes, texts: tuple[str, ...]) -> int:
        return self._set(String, key, texts)

    # -- FMU state -----------------------------------------------------------------------------
    _NOT_STATE = frozenset(("variables", "messages", "instance_name"))

    def slave_state(self) -> dict[str, Any]:
        """The slave's attributes that make up its state (the variable table is static)."""
        return {k: v for k, v in vars(self.slave).items() if k not in self._NOT_STATE}

    def get_fmu_state(self) -> tuple[int, Any]:
        try:
            return self._status(OK), _State(self)
        except Exception as error:  # noqa: BLE001
            return self._internal("fmi2GetFMUstate", error), None

    def set_fmu_state(self, state: Any) -> int:
        try:
            if not isinstance(state, _State) or state.guid != GUID:
                return self._error("fmi2SetFMUstate: not a state of this FMU")
            vars(self.slave).update(copy.deepcopy(state.slave))
            self.mode = Mode(state.mode)
            self.time, self.start_time = state.time, state.start_time
            self.last_successful_time, self.parameters_set = state.last_successful_time, state.parameters_set
            self._provisional_at = -1
            return self._status(OK)
        except Exception as error:  # noqa: BLE001
            return self._internal("fmi2SetFMUstate", error)

    def serialize_fmu_state(self, state: Any) -> tuple[int, Any]:
        try:
            if not isinstance(state, _State):
                return self._error("fmi2SerializeFMUstate: not a state of this FMU"), None
            payload = encode_state({name: getattr(state, name) for name in _State.__slots__},
                                   self._own_packages())
            header = _STATE_MAGIC + struct.pack("=H", _STATE_FORMAT) + GUID.encode("ascii").ljust(64, b" ")
            return self._status(OK), header + hashlib.sha256(payload).digest() + payload
        except Exception as error:  # noqa: BLE001
            return self._internal("fmi2SerializeFMUstate", error), None

    def _own_packages(self) -> frozenset[str]:
        """The top-level modules whose classes a state may hold: the packed library this runtime
        is part of and the slave's module."""
        return frozenset((__name__.split(".")[0], self.slave_class.__module__.split(".")[0]))

    def deserialize_fmu_state(self, data: bytes) -> tuple[int, Any]:
        call = "fmi2DeSerializeFMUstate"
        try:
            n = len(_STATE_MAGIC)
            if len(data) < n + 2 + 64 + 32 or data[:n] != _STATE_MAGIC:
                return self._error(f"{call}: not a serialised state of this project's FMUs"), None
            (version,) = struct.unpack("=H", data[n:n + 2])
            guid = data[n + 2:n + 66].decode("ascii", "replace").strip()
            digest, payload = data[n + 66:n + 98], data[n + 98:]
            if version != _STATE_FORMAT or guid != GUID:
                return self._error(f"{call}: the state is of FMU {guid!r} (format {version}), "
                                   f"not of this FMU ({GUID!r}, format {_STATE_FORMAT})"), None
            if hashlib.sha256(payload).digest() != digest:
                return self._error(f"{call}: the state's checksum does not match (corrupted bytes)"), None
            try:
                fields = decode_state(payload, self._own_packages())
            except StateFormatError as error:
                return self._error(f"{call}: refused: {error}"), None
            if not _state_fields_valid(fields):
                return self._error(f"{call}: refused: the state's fields are not those of an FMU state"), None
            state = _State.__new__(_State)
            for name in _State.__slots__:
                setattr(state, name, fields[name])
            return self._status(OK), state
        except Exception as error:  # noqa: BLE001
            return self._internal(call, error), None

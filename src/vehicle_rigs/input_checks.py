"""Checks every command runs on its inputs before it simulates anything.

Each check raises ``InputError`` with one line naming the file, key or value at fault and what is
allowed; the command line prints it and exits with status 2 (bad input). Nothing here runs a rig:
a command that would fail after ten minutes of simulation fails in a second instead.
"""

from __future__ import annotations

import difflib
import json
import math
import tempfile
import zipfile
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

__all__ = ["InputError", "known", "check_writable_folder", "check_fmu", "check_fmu_folder", "read_json",
           "check_keys", "check_type", "load_thresholds"]


class InputError(ValueError):
    """Bad input to a command: the message is one line naming the problem and what is allowed."""


def known(kind: str, value: Any, allowed: Iterable[str], where: str = "") -> str:
    """``value`` if it is one of ``allowed``; else an InputError listing them."""
    allowed = list(allowed)
    if isinstance(value, str) and value in allowed:
        return value
    prefix = f"{where}: " if where else ""
    close = [a for a in allowed if a.lower() == str(value).lower()] or difflib.get_close_matches(
        str(value), allowed, n=3, cutoff=0.6)
    hint = f"; did you mean {' or '.join(close)}? Known:" if close else "; known:"
    listed = ", ".join(allowed[:24]) + (f", … ({len(allowed)} in all)" if len(allowed) > 24 else "")
    raise InputError(f"{prefix}unknown {kind} {value!r}{hint} {listed}")


def check_type(where: str, value: Any, expected: type | tuple[type, ...], what: str) -> Any:
    """``value`` if it is of ``expected`` type (a bool is not a number); else an InputError."""
    types = expected if isinstance(expected, tuple) else (expected,)
    is_number = float in types or int in types
    if isinstance(value, bool) and bool not in types or not isinstance(value, types) or (
            is_number and isinstance(value, float) and not math.isfinite(value)):
        raise InputError(f"{where}: {value!r} is not {what}")
    return value


def read_toml(path: Path, what: str) -> dict:
    """The TOML file at ``path`` (a ``what``: a channel map, a vehicle file); an InputError naming
    the file when it is missing or not TOML."""
    import tomllib

    path = Path(path)
    try:
        return tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise InputError(f"{path}: no such {what}") from None
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as error:
        raise InputError(f"{path}: {error}") from None


def check_keys(where: str, table: Mapping, allowed: Iterable[str]) -> None:
    """Every key of ``table`` is one of ``allowed`` (a misspelt key is not silently ignored)."""
    allowed = list(allowed)
    for key in table:
        if key not in allowed:
            raise InputError(f"{where}: unknown key {key!r}; allowed: {', '.join(allowed)}")


def check_writable_folder(folder: Path, what: str = "output folder") -> Path:
    """``folder`` exists or can be made, and a file can be written in it."""
    folder = Path(folder)
    existing = folder
    while not existing.exists():
        if existing.parent == existing:
            break
        existing = existing.parent
    if existing.exists() and not existing.is_dir():
        raise InputError(f"{what} {folder}: {existing} is a file, not a folder")
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=folder, prefix=".write_check_"):
            pass
    except OSError as error:
        raise InputError(f"{what} {folder} is not writable: {error.strerror or error}") from None
    return folder


def check_fmu(path: Path) -> Path:
    """``path`` is a readable FMU: a zip archive holding a modelDescription.xml."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"FMU {path} not found (run `python -m vehicle_rigs build`)")
    try:
        with zipfile.ZipFile(path) as archive:
            names = set(archive.namelist())
            if "modelDescription.xml" not in names:
                raise InputError(f"FMU {path} holds no modelDescription.xml (not an FMU)")
            broken = archive.testzip()
    except (zipfile.BadZipFile, OSError, EOFError) as error:
        raise InputError(f"FMU {path} is not a readable zip archive ({error}); rebuild it with "
                         "`python -m vehicle_rigs build`") from None
    if broken is not None:
        raise InputError(f"FMU {path}: member {broken} is corrupt; rebuild it with `python -m vehicle_rigs build`")
    return path


def check_fmu_folder(folder: Path, names: Iterable[str]) -> Path:
    """``folder`` exists and holds each FMU of ``names``, readable."""
    folder = Path(folder)
    if not folder.is_dir():
        raise InputError(f"FMU folder {folder} does not exist (build the FMUs into it with "
                         f"`python -m vehicle_rigs build --fmu-dir {folder}`)")
    for name in names:
        check_fmu(folder / name)
    return folder


def read_json(path: Path, what: str) -> Any:
    """The JSON content of ``path``; an InputError if it is missing or malformed."""
    path = Path(path)
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise InputError(f"{what} {path} not found") from None
    except (OSError, UnicodeDecodeError) as error:
        raise InputError(f"{what} {path} cannot be read: {error}") from None
    try:
        return json.loads(text)
    except json.JSONDecodeError as error:
        raise InputError(f"{what} {path} is not valid JSON: {error.msg} at line {error.lineno} "
                         f"column {error.colno}") from None


def load_thresholds(path: Path, rigs: list[str], rig_names: Iterable[str],
                    metric_names: Iterable[str]) -> dict[str, dict[str, float]]:
    """A regression thresholds file ``{rig: {metric: largest allowed value}}``, checked entirely:
    rig IDs known, each metric one a rig's score has (``metric_names``), each limit a finite
    number; ``rigs`` (the command line's selection, empty: all of the file) each in the file. A
    file or selection that checks nothing is bad input, not a pass."""
    data = read_json(path, "thresholds file")
    if not isinstance(data, dict):
        raise InputError(f"thresholds file {path}: expected an object {{rig: {{metric: limit}}}}, "
                         f"found a {type(data).__name__}")
    if not data:
        raise InputError(f"thresholds file {path} names no rig: a gate that checks nothing is not a pass")
    rig_names = list(rig_names)
    for rig, limits in data.items():
        known("rig", rig, rig_names, f"thresholds file {path}")
        if not isinstance(limits, dict) or not limits:
            raise InputError(f"thresholds file {path}: {rig}: expected a non-empty object {{metric: limit}}")
        for metric, limit in limits.items():
            known("metric", metric, metric_names, f"thresholds file {path}: {rig}")
            check_type(f"thresholds file {path}: {rig} {metric}", limit, (int, float), "a finite number")
    for rig in rigs:
        if rig not in data:
            raise InputError(f"rig {rig!r} has no thresholds in {path} (it has: {', '.join(data)})")
    selected = {rig: data[rig] for rig in (rigs or list(data))}
    return selected


"""Recorded logs as channels: CSV, Parquet and ASAM MDF 4 (``.mf4``) files read into one
``(timestamps, values)`` pair per column, for ``replay``.

- **CSV and Parquet** hold one time column and any number of value columns; rows may be sparse
  (a column is empty where its source had no sample then), as a logger's export of several
  sources at their own rates is. Each column keeps the rows where it has a value.
- **MDF 4** (what vehicle measurement and logging tools write) holds channel groups, each with its
  own time master; a channel is read with its own group's timestamps, one channel at a time, so an
  hour-long file is never held in memory more than once (asammdf reads the file lazily).

Every reader checks what a user can get wrong and raises ``InputError`` naming the file and the
column: an empty or truncated file, a column the map names but the log lacks, timestamps that are
not finite or go backwards.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .input_checks import InputError

__all__ = ["Channel", "read_channels", "LOG_FORMATS"]

LOG_FORMATS = {".csv": "CSV", ".parquet": "Parquet", ".mf4": "ASAM MDF 4"}


@dataclass(frozen=True)
class Channel:
    """One column of a log: its samples' timestamps [s] (non-decreasing) and values."""

    name: str
    time_s: np.ndarray
    values: np.ndarray


def read_channels(path: Path, columns: list[str], time_column: str | None) -> dict[str, Channel]:
    """The ``columns`` of the log at ``path`` (CSV, Parquet or .mf4), each with the rows where it
    has a value; ``time_column`` names the time column of a CSV or Parquet file."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: no such log file")
    if path.stat().st_size == 0:
        raise InputError(f"{path}: the file is empty")
    kind = path.suffix.lower()
    if kind == ".mf4":
        channels = _read_mdf(path, columns)
    elif kind in (".csv", ".parquet"):
        if not time_column:
            raise InputError(f"{path}: a {LOG_FORMATS[kind]} log needs its time column ([log] time)")
        channels = _read_table(path, columns, time_column, kind)
    else:
        raise InputError(f"{path}: unknown log format {path.suffix!r}; known: {', '.join(LOG_FORMATS)}")
    for channel in channels.values():
        _check_time(path, channel)
    return channels


def _read_table(path: Path, columns: list[str], time_column: str, kind: str) -> dict[str, Channel]:
    import pyarrow as pa
    import pyarrow.csv as pa_csv
    import pyarrow.parquet as pq

    try:
        if kind == ".csv":
            table = pa_csv.read_csv(path, convert_options=pa_csv.ConvertOptions(strings_can_be_null=True))
        else:
            table = pq.read_table(path)
    except (pa.ArrowInvalid, OSError) as error:
        text = str(error).splitlines()[0] if str(error) else type(error).__name__
        raise InputError(f"{path}: not a readable {LOG_FORMATS[kind]} file ({text})") from None
    if table.num_rows == 0:
        raise InputError(f"{path}: the log has no rows")
    names = table.column_names
    for name in [time_column, *columns]:
        if name not in names:
            raise InputError(f"{path}: no column {name!r} (the log has {', '.join(names[:12])}"
                             f"{', …' if len(names) > 12 else ''})")
    time = _numeric(path, time_column, table.column(time_column))
    if np.isnan(time).any():
        raise InputError(f"{path}: column {time_column!r} has empty or non-numeric times "
                         f"(row {int(np.argmax(np.isnan(time))) + 2})")
    _check_time(path, Channel(time_column, time, time))
    out = {}
    for name in columns:
        values = _numeric(path, name, table.column(name))
        keep = ~np.isnan(values)
        out[name] = Channel(name, time[keep], values[keep])
    return out


def _numeric(path: Path, name: str, column) -> np.ndarray:
    """A column as float64, empty cells as NaN; an InputError for text that is not a number."""
    import pyarrow as pa
    import pyarrow.compute as pc

    try:
        if pa.types.is_string(column.type) or pa.types.is_large_string(column.type):
            column = pc.cast(column, pa.float64())
        return column.to_numpy(zero_copy_only=False).astype(np.float64)
    except (pa.ArrowInvalid, TypeError, ValueError):
        raise InputError(f"{path}: column {name!r} holds values that are not numbers") from None


def _read_mdf(path: Path, columns: list[str]) -> dict[str, Channel]:
    try:
        from asammdf import MDF
    except ImportError:  # pragma: no cover - a dependency of the package
        raise InputError("reading .mf4 logs needs asammdf (pip install asammdf)") from None
    mdf, failure = _open_mdf(MDF, path)
    if mdf is None:
        raise InputError(f"{path}: not a readable ASAM MDF 4 file ({failure})")
    try:
        present = set(mdf.channels_db)
        out = {}
        for name in columns:
            if name not in present:
                shown = sorted(n for n in present if not n.startswith("time") and n != "t")
                raise InputError(f"{path}: no channel {name!r} (the file has {', '.join(shown[:12])}"
                                 f"{', …' if len(shown) > 12 else ''})")
            try:
                signal = mdf.get(name)
            except Exception as error:  # noqa: BLE001 - a truncated data block
                raise InputError(f"{path}: channel {name!r} cannot be read ({str(error).splitlines()[0][:120]})") \
                    from None
            values = np.asarray(signal.samples, dtype=np.float64)
            time = np.asarray(signal.timestamps, dtype=np.float64)
            keep = ~np.isnan(values)
            out[name] = Channel(name, time[keep], values[keep])
        return out
    finally:
        mdf.close()


def _open_mdf(mdf_class, path: Path):
    """(the opened file, None) or (None, why not). asammdf's reader of a file it could not open
    fails again in its finaliser as it is freed; that second failure is not the user's business,
    so finalisers' exceptions are ignored until it is gone."""
    import gc
    import sys

    hook = sys.unraisablehook
    sys.unraisablehook = lambda unraisable: None
    try:
        try:
            return mdf_class(str(path)), None
        except Exception as error:  # noqa: BLE001 - asammdf raises many kinds for a damaged file
            failure = str(error).splitlines()[0][:120] if str(error) else type(error).__name__
            if "is not a valid MDF file" in failure:
                failure = "no MDF header, or a damaged one"
        gc.collect()
        return None, failure
    finally:
        sys.unraisablehook = hook


def _check_time(path: Path, channel: Channel) -> None:
    t = channel.time_s
    if not np.isfinite(t).all():
        raise InputError(f"{path}: column {channel.name!r} has timestamps that are not finite")
    if len(t) > 1:
        steps = np.diff(t)
        if (steps < 0.0).any():
            k = int(np.argmax(steps < 0.0))
            raise InputError(f"{path}: column {channel.name!r}: time goes backwards at sample {k + 1} "
                             f"({t[k]:.6f} s, then {t[k + 1]:.6f} s); a log's time must not decrease")

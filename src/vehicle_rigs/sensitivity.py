"""One-at-a-time sensitivity studies in a campaign file: thesis Tables 4.3–4.15 and the like.

A ``[[sensitivity]]`` table of a campaign file describes one table of results: the car as driven
(a catalogue rig with a payload case), the data the estimator is given for it (``data_sheet``: the
inertial data of a payload case — mass, COG position, yaw inertia — as the car's loaded values),
one or more estimator parameters varied over the table's cases, and the signals whose NRMS error
forms the rows, each with the thesis's figures beside it::

    [[sensitivity]]
    table = "4.3"
    title = "vertical and lateral forces vs the vehicle mass"
    rig = "M3"                         # slalom, driven with the driver and one passenger
    payload = "case2_driver_1"
    data_sheet = "case2_driver_1"      # the estimator knows the car as driven ...
    vary = ["mass_kg"]                 # ... except this, taken from each case in turn:
    cases = ["case1_driver", "case2_driver_1", "case3_driver_2", "case4_driver_3", "case5_driver_3_bags"]
    estimator = { mass_id_enabled = false }
    rows = [{ signal = "fz_fl", thesis = [7.02, 6.91, 7.47, 8.56, 9.62] }, ...]

A case is a payload case (the varied parameters get that loaded car's values), or, with
``offsets`` instead of ``cases``, a value added to the data-sheet value, or with ``factors`` one
it is multiplied by. A row may override ``rig``, ``payload``, ``data_sheet``, ``vary`` and
``window_s`` (score only that time window, e.g. the double lane change without the run-up) and
give a ``label``. Each case runs on the evaluation set's sensor-noise seeds; the table shows the
mean NRMS over them beside the thesis's figure, and the spread over the cases (the sensitivity).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

from vehicle_estimator.estimator_parameters import EstimatorParameters
from vehicle_estimator.parameter_names import flat_parameters
from vehicle_plant.maneuvers import MANEUVERS
from vehicle_plant.parameters import PAYLOAD_CASES, payload_case

from .campaign_runs import RunSpec
from .scoring import PAIRS

__all__ = ["SensitivityRow", "SensitivityTable", "parse_tables", "format_tables", "INERTIAL_DATA"]

# The estimator's inertial data that a data sheet of a loaded car gives (names as in both libraries).
INERTIAL_DATA = ("mass_kg", "cog_to_front_axle_m", "cog_to_rear_axle_m", "cog_height_m", "yaw_inertia_kg_m2")


@dataclass(frozen=True)
class SensitivityRow:
    """One row: a signal's NRMS on a rig over the table's cases, and the thesis's figures."""

    label: str
    signal: str
    rig: str
    payload: str
    data_sheet: str
    vary: tuple[str, ...]
    thesis: tuple[float, ...]
    window_s: tuple[float, float] | None = None


@dataclass(frozen=True)
class SensitivityTable:
    table: str
    title: str
    case_labels: tuple[str, ...]
    rows: tuple[SensitivityRow, ...]
    seeds: tuple[int, ...]
    estimator: tuple[tuple[str, object], ...] = ()
    cases: tuple[str, ...] = ()  # payload cases, or
    offsets: tuple[float, ...] = ()  # values added to the data sheet's, or
    factors: tuple[float, ...] = ()  # factors on the data sheet's
    note: str = ""
    specs: dict = field(default_factory=dict, compare=False, repr=False)

    def n_cases(self) -> int:
        return len(self.cases or self.offsets or self.factors)

    def overrides(self, row: SensitivityRow, case: int) -> dict[str, object]:
        """The estimator parameters of ``row`` in case ``case`` (0-based)."""
        vehicle = MANEUVERS[row.rig].vehicle_parameters()
        sheet = vehicle.with_payload(payload_case(row.data_sheet))
        values: dict[str, object] = {name: getattr(sheet, name) for name in INERTIAL_DATA}
        values.update(dict(self.estimator))
        nominal = flat_parameters(EstimatorParameters())
        for name in row.vary:
            base = values.get(name, nominal[name])
            if self.cases:
                values[name] = getattr(vehicle.with_payload(payload_case(self.cases[case])), name)
            elif self.offsets:
                values[name] = base + self.offsets[case]
            else:
                values[name] = base * self.factors[case]
        return values

    def run_specs(self, row: SensitivityRow, case: int) -> list[RunSpec]:
        key = (row, case)
        if key not in self.specs:
            overrides = tuple(sorted(self.overrides(row, case).items()))
            self.specs[key] = [RunSpec(row.rig, noise_seed=seed, payload=row.payload, estimator_overrides=overrides,
                                       score_window_s=row.window_s) for seed in self.seeds]
        return self.specs[key]

    def runs(self) -> list[RunSpec]:
        return [spec for row in self.rows for case in range(self.n_cases()) for spec in self.run_specs(row, case)]


def parse_tables(entries: list[dict], chosen, path: Path) -> tuple[SensitivityTable, ...]:
    """The ``[[sensitivity]]`` tables of campaign file ``path`` on evaluation set ``chosen``; a
    ValueError names the table and the entry at fault."""
    tables = []
    nominal = flat_parameters(EstimatorParameters())
    for entry in entries:
        name = str(entry.get("table", "?"))
        where = f"{path}: [[sensitivity]] table {name}"
        kinds = [k for k in ("cases", "offsets", "factors") if k in entry]
        if len(kinds) != 1:
            raise ValueError(f"{where}: give exactly one of cases, offsets, factors")
        values = tuple(entry[kinds[0]])
        for case in values if kinds[0] == "cases" else ():
            if case not in PAYLOAD_CASES:
                raise ValueError(f"{where}: unknown payload case {case!r}; known: {', '.join(PAYLOAD_CASES)}")
        estimator = tuple(sorted(entry.get("estimator", {}).items()))
        for key, _ in estimator:
            if key not in nominal:
                raise ValueError(f"{where}: estimator: unknown estimator parameter {key!r}")
        rows = []
        for raw in entry.get("rows", []):
            merged = {**{k: entry[k] for k in ("rig", "payload", "data_sheet", "vary", "window_s") if k in entry},
                      **raw}
            signal = merged.get("signal")
            if signal not in PAIRS:
                raise ValueError(f"{where}: row signal {signal!r} is not a scored signal ({', '.join(PAIRS)})")
            rig = merged.get("rig")
            if rig not in MANEUVERS:
                raise ValueError(f"{where}: row {signal}: unknown rig {rig!r}")
            payload = merged.get("payload", MANEUVERS[rig].payload)
            sheet = merged.get("data_sheet", payload)
            for case in (payload, sheet):
                if case not in PAYLOAD_CASES:
                    raise ValueError(f"{where}: row {signal}: unknown payload case {case!r}")
            vary = tuple(merged.get("vary", ()))
            for key in vary:
                if key not in nominal:
                    raise ValueError(f"{where}: row {signal}: vary: unknown estimator parameter {key!r}")
                if kinds[0] == "cases" and key not in INERTIAL_DATA:
                    raise ValueError(f"{where}: row {signal}: {key!r} is not data a payload case gives "
                                     f"({', '.join(INERTIAL_DATA)}); use offsets or factors")
            thesis = tuple(float(x) for x in merged.get("thesis", ()))
            if thesis and len(thesis) != len(values):
                raise ValueError(f"{where}: row {signal}: {len(thesis)} thesis figures for {len(values)} cases")
            window = merged.get("window_s")
            rows.append(SensitivityRow(str(merged.get("label", signal)), signal, rig, payload, sheet, vary, thesis,
                                       None if window is None else (float(window[0]), float(window[1]))))
        if not rows:
            raise ValueError(f"{where}: no rows")
        labels = tuple(entry.get("case_labels", [f"Case {k + 1}" for k in range(len(values))]))
        tables.append(SensitivityTable(
            name, str(entry.get("title", "")), labels, tuple(rows), tuple(chosen.sensor_seeds), estimator,
            **{kinds[0]: tuple(values)}, note=str(entry.get("note", ""))))
    return tuple(tables)


def format_tables(tables: tuple[SensitivityTable, ...], rows: list[dict]) -> str:
    """Each table: per row and case our mean NRMS [%] over the noise seeds | the thesis's, and the
    spread (max − min over the cases) of both."""
    by_run = {row["run"]: row for row in rows if row.get("error") is None}
    lines = []
    for table in tables:
        seeds = ", ".join(str(s) for s in table.seeds)
        lines.append("")
        lines.append(f"Table {table.table}: {table.title}")
        lines.append(f"  NRMS % — ours (mean of noise seeds {seeds}) | thesis")
        if table.note:
            lines.append(f"  {table.note}")
        width = 16
        header = f"  {'':<10}" + "".join(f"{c:>{width}}" for c in table.case_labels) + f"{'spread':>{width}}"
        lines.append(header)
        for row in table.rows:
            ours = []
            for case in range(table.n_cases()):
                values = []
                for spec in table.run_specs(row, case):
                    run = by_run.get(spec.label())
                    sig = None if run is None else next((s for s in run["signals"] if s["signal"] == row.signal), None)
                    if sig is not None and sig["nrms_percent"] is not None and math.isfinite(sig["nrms_percent"]):
                        values.append(sig["nrms_percent"])
                ours.append(sum(values) / len(values) if len(values) == len(table.seeds) else None)
            cells = []
            for case, value in enumerate(ours):
                thesis = f"{row.thesis[case]:.2f}" if row.thesis else "—"
                cells.append(f"{'—' if value is None else f'{value:.2f}'} | {thesis}")
            known = [v for v in ours if v is not None]
            spread = f"{max(known) - min(known):.2f}" if len(known) == len(ours) else "—"
            spread += f" | {max(row.thesis) - min(row.thesis):.2f}" if row.thesis else " | —"
            lines.append(f"  {row.label:<10}" + "".join(f"{c:>{width}}" for c in cells) + f"{spread:>{width}}")
    return "\n".join(lines)


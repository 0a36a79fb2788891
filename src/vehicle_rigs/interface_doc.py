"""The estimator FMU's interface as Markdown, rendered from ``vehicle_estimator.interface`` and the
parameter dataclasses (``python -m vehicle_rigs interface``): inputs with their fault bits and
limits, outputs with their units, display units and truth, and every parameter with its default,
unit and range. Nothing here is typed out by hand: it is the table the FMU is built from.
"""

from __future__ import annotations

from vehicle_common.units import unit_from_name
from vehicle_estimator.estimator_parameters import EstimatorParameters
from vehicle_estimator.interface import FROZEN_SHIFT, GNSS_FAULT_BIT, GNSS_INPUTS, INPUTS, OUTPUTS
from vehicle_estimator.parameter_names import flat_parameter_groups, flat_parameters

__all__ = ["interface_markdown", "parameter_rows"]


def parameter_rows() -> list[tuple[str, object, str, str]]:
    """(flat name, default, unit, range) for every estimator parameter."""
    defaults = EstimatorParameters()
    values = flat_parameters(defaults)
    rows = []
    for flat, (group, field_name) in flat_parameter_groups().items():
        owner = getattr(defaults, group)
        ranges = {n: (lo, hi) for n, lo, hi in getattr(type(owner), "RANGES", ())}
        span = ranges.get(field_name)
        value = values[flat]
        unit = "" if isinstance(value, (bool, str)) else unit_from_name(field_name)
        rows.append((flat, value, unit, f"[{span[0]:g}, {span[1]:g}]" if span else ""))
    return rows


def interface_markdown() -> str:
    lines = ["# IntegratedEstimatorFmu interface", "",
             "ISO 8855 axes, SI units. `input_fault` bit i: input i not finite or out of range; "
             f"bit i+{FROZEN_SHIFT}: input i frozen.", "", "## Inputs", "",
             "| name | unit | display | fault bit | bounded by | description |", "|---|---|---|---|---|---|"]
    for s in INPUTS:
        lines.append(f"| `{s.name}` | {s.unit} | {s.display_unit or ''} | {s.fault_bit} / {s.fault_bit + FROZEN_SHIFT} "
                     f"| `guard_{s.limit}` | {s.description} |")
    lines += ["", "### GNSS receiver (optional)", "",
              f"`input_fault` bit {GNSS_FAULT_BIT}: the solution holds a value not finite or out of range (ignored). "
              "`input_implausible` bit shown: that input frozen while the counter advances, or a jump.", "",
              "| name | type | unit | display | implausible bit | description |", "|---|---|---|---|---|---|"]
    for s in GNSS_INPUTS:
        lines.append(f"| `{s.name}` | {s.type} | {s.unit} | {s.display_unit or ''} | {s.fault_bit} | {s.description} |")
    lines += ["", "## Outputs", "", "| name | type | unit | display | scored against | description |",
              "|---|---|---|---|---|---|"]
    for s in OUTPUTS:
        truth = f"`{s.truth}`" if s.scored_as else ""
        lines.append(f"| `{s.name}` | {s.type} | {s.unit} | {s.display_unit or ''} | {truth} | {s.description} |")
    lines += ["", "## Parameters", "", "| name | default | unit | range |", "|---|---|---|---|"]
    lines += [f"| `{name}` | {value!r} | {unit} | {span} |" for name, value, unit, span in parameter_rows()]
    return "\n".join(lines) + "\n"



"""modelDescription.xml and documentation/index.html of an FMU, from its slave's declarations.

Build-time only (``vehicle_fmus.build``): the FMU itself never reads these. What FMI tools expect of a
complete modelDescription is written here: ``DefaultExperiment``, version, copyright, license,
units with their SI base-unit exponents and display units (deg, deg/s, km/h), min/max on
parameters, log categories, the capability flags the runtime (``fmi2_instance``) honours, and the
model structure — outputs with ``dependencies=""`` (every output is computed in ``fmi2DoStep``
from the state: no direct feedthrough of an input) and the ``calculated`` outputs as initial
unknowns.
"""

from __future__ import annotations

import html
import math
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from xml.etree.ElementTree import Element, SubElement, indent, tostring

__all__ = ["FmuInfo", "model_description_xml", "documentation_html"]


@dataclass(frozen=True)
class FmuInfo:
    """What the modelDescription says about the FMU as a whole."""

    model_name: str
    model_identifier: str
    guid: str
    description: str
    author: str
    version: str
    copyright: str
    license: str
    default_experiment: tuple[float, float, float]  # start, stop, step [s]
    log_categories: Sequence[tuple[str, str]]


def _number(x: float) -> str:
    return repr(float(x)) if math.isfinite(x) else ("INF" if x > 0 else "-INF")


def model_description_xml(info: FmuInfo, variables: Sequence, units: dict, display_units: dict) -> bytes:
    """The modelDescription of an FMU whose slave declared ``variables`` (``fmu_support.Variable``).

    ``units`` maps a unit to its SI base-unit exponents (None: no base unit), ``display_units`` a
    unit to (display unit, factor)."""
    root = Element("fmiModelDescription", {
        "fmiVersion": "2.0", "modelName": info.model_name, "guid": info.guid, "description": info.description,
        "author": info.author, "version": info.version, "copyright": info.copyright, "license": info.license,
        "generationTool": "vehicle-estimator vehicle_fmus.build", "variableNamingConvention": "flat",
        "numberOfEventIndicators": "0",
    })
    SubElement(root, "CoSimulation", {
        "modelIdentifier": info.model_identifier, "needsExecutionTool": "false",
        "canHandleVariableCommunicationStepSize": "true", "canInterpolateInputs": "false",
        "maxOutputDerivativeOrder": "0", "canRunAsynchronuously": "false",
        "canBeInstantiatedOnlyOncePerProcess": "false", "canNotUseMemoryManagementFunctions": "true",
        "canGetAndSetFMUstate": "true", "canSerializeFMUstate": "true", "providesDirectionalDerivative": "false",
    })
    used = sorted({v.unit for v in variables if v.type == "Real"})
    definitions = SubElement(root, "UnitDefinitions")
    for unit in used:
        node = SubElement(definitions, "Unit", {"name": unit})
        exponents = units[unit]
        if exponents:
            SubElement(node, "BaseUnit", {k: str(v) for k, v in exponents.items()})
        if unit in display_units:
            name, factor = display_units[unit]
            SubElement(node, "DisplayUnit", {"name": name, "factor": _number(factor)})
    categories = SubElement(root, "LogCategories")
    for name, text in info.log_categories:
        SubElement(categories, "Category", {"name": name, "description": text})
    start, stop, step = info.default_experiment
    SubElement(root, "DefaultExperiment", {"startTime": _number(start), "stopTime": _number(stop),
                                           "stepSize": _number(step)})
    model_variables = SubElement(root, "ModelVariables")
    for v in variables:
        attributes = {"name": v.name, "valueReference": str(v.value_reference), "description": v.description,
                      "causality": v.causality, "variability": v.variability}
        if v.initial is not None:
            attributes["initial"] = v.initial
        node = SubElement(model_variables, "ScalarVariable", attributes)
        typed: dict[str, str] = {}
        if v.initial != "calculated":  # FMI 2.0: no start on a calculated variable
            typed["start"] = _start_text(v)
        if v.type == "Real":
            typed["unit"] = v.unit
            if v.display_unit:
                typed["displayUnit"] = v.display_unit
            if v.min is not None:
                typed["min"] = _number(v.min)
            if v.max is not None:
                typed["max"] = _number(v.max)
        SubElement(node, v.type, typed)
    structure = SubElement(root, "ModelStructure")
    outputs = [i for i, v in enumerate(variables, start=1) if v.causality == "output"]
    if outputs:
        node = SubElement(structure, "Outputs")
        for index in outputs:
            SubElement(node, "Unknown", {"index": str(index), "dependencies": ""})
        node = SubElement(structure, "InitialUnknowns")
        for index in outputs:  # calculated from the parameters when initialisation ends
            SubElement(node, "Unknown", {"index": str(index)})
    indent(root)
    return tostring(root, encoding="UTF-8", xml_declaration=True)


def _start_text(v) -> str:
    if v.type == "Real":
        return _number(v.start)
    if v.type == "Boolean":
        return "true" if v.start else "false"
    return str(v.start) if v.type == "String" else str(int(v.start))


def _table(headers: Iterable[str], rows: Iterable[Iterable[object]]) -> str:
    head = "".join(f"<th>{html.escape(str(h))}</th>" for h in headers)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in row) + "</tr>" for row in rows)
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def documentation_html(info: FmuInfo, variables: Sequence, sections: Sequence[tuple[str, str]] = (),
                       dependencies: str = "") -> str:
    """``documentation/index.html``: the interface (inputs, outputs, parameters with units,
    defaults and ranges) and the slave's own sections (conventions, fault bits) as (title, HTML)."""
    def unit_of(v) -> str:
        if v.type != "Real":
            return v.type
        return v.unit + (f" (shown in {v.display_unit})" if v.display_unit else "")

    def range_of(v) -> str:
        if v.min is None and v.max is None:
            return ""
        return f"[{'' if v.min is None else v.min}, {'' if v.max is None else v.max}]"

    groups = {c: [v for v in variables if v.causality == c] for c in ("input", "output", "parameter")}
    start, stop, step = info.default_experiment
    parts = [
        "<!DOCTYPE html>", "<html lang='en'><head><meta charset='utf-8'>",
        f"<title>{html.escape(info.model_name)} {html.escape(info.version)}</title>",
        "<style>body{font-family:sans-serif;max-width:72em;margin:2em auto;padding:0 1em}"
        "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #bbb;padding:2px 6px;"
        "text-align:left;vertical-align:top}th{background:#eee}code{background:#f4f4f4}</style></head><body>",
        f"<h1>{html.escape(info.model_name)}</h1>",
        f"<p>{html.escape(info.description)}</p>",
        f"<p>Version {html.escape(info.version)} · {html.escape(info.copyright)} · license "
        f"{html.escape(info.license)} · FMI 2.0 co-simulation, model identifier "
        f"<code>{html.escape(info.model_identifier)}</code>, GUID <code>{html.escape(info.guid)}</code>.</p>",
        f"<p>Default experiment: {start} s to {stop} s, communication step {step} s. The FMU can get, set and "
        "serialise its complete state; it never returns fmi2Fatal: a call with wrong types, unknown value "
        "references or in the wrong state of the FMI 2.0 call sequence returns fmi2Error with a message.</p>",
    ]
    for title, body in sections:
        parts.append(f"<h2>{html.escape(title)}</h2>{body}")
    parts.append(f"<h2>Inputs ({len(groups['input'])})</h2>")
    parts.append(_table(("name", "type / unit", "start", "description"),
                        ((v.name, unit_of(v), _start_text(v), v.description) for v in groups["input"])))
    parts.append(f"<h2>Outputs ({len(groups['output'])})</h2>")
    parts.append(_table(("name", "type / unit", "description"),
                        ((v.name, unit_of(v), v.description) for v in groups["output"])))
    parts.append(f"<h2>Parameters ({len(groups['parameter'])})</h2><p>Checked when initialisation ends "
                 "(fmi2ExitInitializationMode returns fmi2Error naming an invalid one); fixed afterwards.</p>")
    parts.append(_table(("name", "type / unit", "default", "range", "description"),
                        ((v.name, unit_of(v), _start_text(v), range_of(v), v.description)
                         for v in groups["parameter"])))
    if dependencies:
        parts.append(f"<h2>What the FMU needs</h2><pre>{html.escape(dependencies)}</pre>")
    parts.append("</body></html>")
    return "\n".join(parts)


def markdown_html(text: str) -> str:
    """HTML of the small Markdown the results page writes: paragraphs, pipe tables, ``code``,
    **bold** and [links](target) (shown as their text)."""
    def inline(line: str) -> str:
        out = html.escape(line)
        out = re.sub(r"\*\*(.+?)\*\*", r"<b>\1</b>", out)
        out = re.sub(r"`(.+?)`", r"<code>\1</code>", out)
        return re.sub(r"\[(.+?)\]\((.+?)\)", r"\1", out)

    parts, paragraph, rows = [], [], []

    def flush() -> None:
        if paragraph:
            parts.append(f"<p>{inline(' '.join(paragraph))}</p>")
            paragraph.clear()
        if rows:
            cells = [[c.strip() for c in r.strip().strip("|").split("|")] for r in rows
                     if not set(r.replace("|", "").strip()) <= set("-: ")]
            head, body = cells[0], cells[1:]
            parts.append("<table><thead><tr>" + "".join(f"<th>{inline(c)}</th>" for c in head) + "</tr></thead><tbody>"
                         + "".join("<tr>" + "".join(f"<td>{inline(c)}</td>" for c in r) + "</tr>" for r in body)
                         + "</tbody></table>")
            rows.clear()

    for line in text.splitlines():
        if line.startswith("<!--"):
            continue
        if line.lstrip().startswith("|"):
            if paragraph:
                flush()
            rows.append(line)
        elif not line.strip():
            flush()
        else:
            if rows:
                flush()
            paragraph.append(line.strip())
    flush()
    return "".join(parts)

"""Write the SSP 1.0 sources of the catalogue rigs (``ssp/<ID>/``) from the maneuver catalogue.

Each rig is a folder with ``SystemStructure.ssd`` (the driver, plant and estimator components,
their connectors and connections) and one ``.ssv`` parameter set per component in ``resources/``
(bound by ``ParameterBinding``). The plant's ground-truth outputs are connectors of the plant, so a
master records them next to the estimates. The FMUs themselves are not sources: ``pack`` copies
them into the ``.ssp`` archive next to the parameter sets.

    vehicle-rigs ssp-sources      # rewrites ssp/<ID>/ from vehicle_plant.maneuvers

The sources are the checkout's top-level ``ssp/`` folder, installed as the data package
``vehicle_rigs.ssp`` (``RIG_SOURCES``); in an editable install that is the checkout's folder itself.
"""

from __future__ import annotations

from pathlib import Path
from xml.sax.saxutils import quoteattr

from vehicle_common.paths import data_folder
from vehicle_common.units import SAMPLE_TIME_S
from vehicle_estimator.estimator_parameters import EstimatorParameters
from vehicle_estimator.interface import ALL_INPUTS, OUTPUTS
from vehicle_estimator.parameter_names import flat_parameters
from vehicle_plant.interface import DRIVER_COMMANDS, DRIVER_FEEDBACK, TRUTH
from vehicle_plant.maneuvers import MANEUVERS, Maneuver

__all__ = ["COMPONENTS", "write_rig", "write_rig_sources", "write_all", "rig_files", "RIG_SOURCES", "ssp_folder"]



def ssp_folder() -> Path:
    """The SSP sources' folder: ``ssp/`` beside ``src/`` when this module is a checkout's (an
    editable install, or another tree's ``src`` on ``sys.path``), else the installed data package
    ``vehicle_rigs.ssp``."""
    return data_folder(__file__, "ssp", "vehicle_rigs.ssp")


# The catalogue rigs' sources: one folder per rig, SystemStructure.ssd and resources/*.ssv
RIG_SOURCES = ssp_folder()
NS = ('xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" '
      'xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" '
      'xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"')

# Component name → FMU file. The order is the stepping order of the master (Gauss-Seidel).
COMPONENTS = {"driver": "ManeuverDriverFmu.fmu", "plant": "VehiclePlant.fmu", "estimator": "IntegratedEstimatorFmu.fmu"}

# Connectors, from the interface tables (vehicle_plant.interface, vehicle_estimator.interface).
# (the GNSS receiver's among them: a world without one publishes a solution count of 0)
ESTIMATOR_INPUTS = [s.name for s in ALL_INPUTS]
_INPUT_TYPES = {s.name: s.type for s in ALL_INPUTS}
DRIVER_OUTPUTS = [c.name for c in DRIVER_COMMANDS]
# The plant's truth a rig exposes: what the driver needs and what scoring and the reports compare.
TRUTH_CONNECTORS = (["true_vx", "true_vy", "true_yaw_rate", "true_roll", "true_pitch", "true_mass", "true_road_bank",
                     "true_road_grade", "true_heading", "true_position_y", "true_peak_friction",
                     "true_cornering_stiffness_front", "true_cornering_stiffness_rear"]
                    + [c.name for c in TRUTH if c.source in ("fx", "fy", "fz", "mu", "omega", "long_slip")])


def _connector(name: str, kind: str, type_: str = "Real") -> str:
    return f'        <ssd:Connector name="{name}" kind="{kind}"><ssc:{type_}/></ssd:Connector>'


def _component(name: str, connectors: list[str]) -> str:
    return "\n".join([
        f'    <ssd:Component name="{name}" type="application/x-fmu-sharedlibrary"'
        f' source="resources/{COMPONENTS[name]}">',
        "      <ssd:Connectors>", *connectors, "      </ssd:Connectors>",
        "      <ssd:ParameterBindings>",
        f'        <ssd:ParameterBinding type="application/x-ssp-parameter-set" source="resources/{name}.ssv"/>',
        "      </ssd:ParameterBindings>",
        "    </ssd:Component>",
    ])


def ssd_text(m: Maneuver) -> str:
    driver = ([_connector(c.name, "input") for c, _ in DRIVER_FEEDBACK]
              + [_connector(n, "output") for n in DRIVER_OUTPUTS])
    plant = ([_connector(n, "input") for n in DRIVER_OUTPUTS]
             + [_connector(f"meas_{n}", "output", _INPUT_TYPES[n]) for n in ESTIMATOR_INPUTS]
             + [_connector(n, "output") for n in TRUTH_CONNECTORS])
    estimator = ([_connector(n, "input", _INPUT_TYPES[n]) for n in ESTIMATOR_INPUTS]
                 + [_connector(s.name, "output", s.type) for s in OUTPUTS])
    connections = [("plant", truth, "driver", c.name) for c, truth in DRIVER_FEEDBACK]
    connections += [("driver", n, "plant", n) for n in DRIVER_OUTPUTS]
    connections += [("plant", f"meas_{n}", "estimator", n) for n in ESTIMATOR_INPUTS]
    lines = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        f'<ssd:SystemStructureDescription {NS} version="1.0" name="{m.id}"'
        f' description={quoteattr(m.title)} generationTool="vehicle_rigs.ssp_sources">',
        f'  <ssd:System name="rig" description={quoteattr(m.thesis)}>',
        "    <ssd:Elements>",
        _component("driver", driver), _component("plant", plant), _component("estimator", estimator),
        "    </ssd:Elements>",
        "    <ssd:Connections>",
        *[f'      <ssd:Connection startElement="{a}" startConnector="{b}" endElement="{c}" endConnector="{d}"/>'
          for a, b, c, d in connections],
        "    </ssd:Connections>",
        "  </ssd:System>",
        f'  <ssd:DefaultExperiment startTime="0" stopTime="{m.duration_s:g}">',
        "    <ssd:Annotations>",
        '      <ssc:Annotation type="org.vehicle-estimator.fixed-step">',
        f'        <FixedStep xmlns="" stepSize="{SAMPLE_TIME_S:g}" order="{" ".join(COMPONENTS)}"/>',
        "      </ssc:Annotation>",
        "    </ssd:Annotations>",
        "  </ssd:DefaultExperiment>",
        "</ssd:SystemStructureDescription>",
    ]
    return "\n".join(lines) + "\n"


def _value(value) -> tuple[str, str]:
    if isinstance(value, bool):
        return "Boolean", "true" if value else "false"
    if isinstance(value, int):
        return "Integer", str(value)
    if isinstance(value, float):
        return "Real", repr(value)
    return "String", str(value)


def ssv_text(name: str, parameters: dict) -> str:
    lines = ['<?xml version="1.0" encoding="UTF-8"?>',
             f'<ssv:ParameterSet {NS} version="1.0" name="{name}">', "  <ssv:Parameters>"]
    for key in sorted(parameters):
        kind, text = _value(parameters[key])
        lines.append(f'    <ssv:Parameter name="{key}"><ssv:{kind} value={quoteattr(text)}/></ssv:Parameter>')
    lines += ["  </ssv:Parameters>", "</ssv:ParameterSet>"]
    return "\n".join(lines) + "\n"


def catalogue_estimator_parameters() -> dict:
    """The estimator's flat parameters for a catalogue rig: the defaults, with the spreads its
    exact data sheet leaves (``worlds.CATALOGUE_SPREAD``)."""
    from .worlds import CATALOGUE_SPREAD

    return {**flat_parameters(EstimatorParameters()), **CATALOGUE_SPREAD}


def rig_files(m: Maneuver, estimator_parameters: dict | None = None) -> dict[str, str]:
    """Relative path → text of every source file of the rig for ``m``; the estimator's set holds
    every vehicle parameter and gain (defaults unless ``estimator_parameters`` is given)."""
    return {
        "SystemStructure.ssd": ssd_text(m),
        "resources/driver.ssv": ssv_text("driver", m.driver_parameters()),
        "resources/plant.ssv": ssv_text("plant", m.plant_parameters()),
        "resources/estimator.ssv": ssv_text("estimator", estimator_parameters or catalogue_estimator_parameters()),
    }


def write_rig(m: Maneuver, folder: Path, estimator_parameters: dict | None = None) -> Path:
    """Write the rig sources of ``m`` (``rig_files``) into ``folder``; return it."""
    for rel, text in rig_files(m, estimator_parameters).items():
        path = folder / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
    return folder


def write_rig_sources(m: Maneuver, root: Path = RIG_SOURCES) -> Path:
    return write_rig(m, root / m.id)


def write_all(root: Path = RIG_SOURCES) -> list[Path]:
    return [write_rig_sources(m, root) for m in MANEUVERS.values()]

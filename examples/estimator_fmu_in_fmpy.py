"""Example: the estimator FMU in your own fmpy script, fed with your own sensor data.

Here the sensor data come from the plant library (rig M3's recording); replace ``samples`` with
your logger's channels (SI units, ISO 8855 axes: see docs/conventions.md). Prints v_x and v_y with
their 1σ every second.

    python -m vehicle_rigs build && python examples/estimator_fmu_in_fmpy.py [PATH/TO/IntegratedEstimatorFmu.fmu]
"""

from __future__ import annotations

import sys
from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from vehicle_estimator.interface import INPUT_NAMES
from vehicle_plant.maneuvers import maneuver
from vehicle_plant.simulation import run_maneuver

FMU = Path("plant_fmus") / "IntegratedEstimatorFmu.fmu"  # where `vehicle-rigs build` puts it, in the working folder
STEP = 0.005  # the estimator's sample time (parameter sample_time_s); a step may be any multiple


def main(argv: list[str]) -> int:
    fmu = Path(argv[0]) if argv else FMU
    if not fmu.is_file():
        print(f"error: {fmu} not found (run `python -m vehicle_rigs build`)", file=sys.stderr)
        return 2
    recording = run_maneuver(maneuver("M3"))
    samples = [[float(recording[f"meas_{name}"][k]) for name in INPUT_NAMES] for k in range(len(recording["time"]))]

    description = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in description.modelVariables}
    slave = FMU2Slave(guid=description.guid, unzipDirectory=extract(str(fmu)),
                      modelIdentifier=description.coSimulation.modelIdentifier, instanceName="estimator")
    slave.instantiate()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    # The data sheet of your car (SI units); every other parameter has a default.
    slave.setReal([vr["mass_kg"], vr["cog_height_m"]], [1900.0, 0.647])
    slave.exitInitializationMode()

    inputs = [vr[name] for name in INPUT_NAMES]
    outputs = [vr[name] for name in ("vx", "vx_std", "vy", "vy_std", "mass", "mass_std")]
    for k, row in enumerate(samples):
        slave.setReal(inputs, row)
        slave.doStep(currentCommunicationPoint=k * STEP, communicationStepSize=STEP)
        if k % 200 == 199:
            vx, vx_std, vy, vy_std, mass, mass_std = slave.getReal(outputs)
            converged = slave.getBoolean([vr["mass_converged"]])[0]
            print(f"t = {(k + 1) * STEP:5.1f} s  vx {vx:6.2f} ± {vx_std:.2f} m/s  vy {vy:6.3f} ± {vy_std:.3f} m/s  "
                  f"mass {mass:6.0f} ± {mass_std:3.0f} kg{' (converged)' if converged else ''}")
    slave.terminate()
    slave.freeInstance()
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))

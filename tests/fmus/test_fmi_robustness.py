"""A hostile FMI caller: wrong types, unknown value references, calls in the wrong state of the FMI
2.0 call sequence, null and foreign pointers, odd step sizes — each in its own host process, in
the plain C host and in fmpy. The host must exit 0 every time; the FMU answers fmi2Error (3) or
fmi2Discard (2) with a message, never fmi2Fatal, and stays usable where FMI 2.0 says it should.
"""

from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest
from test_c_host import extract, statuses

OK, DISCARD, ERROR = 0, 2, 3


def vrs(fmu, text: str) -> str:
    """``text`` with every ``{name}`` replaced by that variable's value reference."""
    return text.format(**{name: v.valueReference for name, v in fmu.variables.items()})


INIT = "instantiate probe\nsetup 0\nenter\nexit\n"

# probe → (script, {command: expected statuses in order}, text the log must contain)
ESTIMATOR_PROBES = {
    "set_string_on_a_real": (INIT + "sets {ax} hello\ngetr {vx}\ndostep 0 0.005\nfree\n",
                             {"sets": [ERROR], "getr": [OK], "dostep": [ERROR]}, "is a Real, not a String"),
    "set_boolean_on_a_real": (INIT + "setb {ax} 1\nfree\n", {"setb": [ERROR]}, "is a Real, not a Boolean"),
    "set_real_on_a_boolean": (INIT + "setr {mass_converged} 1\nfree\n", {"setr": [ERROR]},
                              "is a Boolean, not a Real"),
    "unknown_reference_set": (INIT + "setr 99999 1\nfree\n", {"setr": [ERROR]}, "unknown value reference 99999"),
    "unknown_reference_get": (INIT + "getr 99999\nfree\n", {"getr": [ERROR]}, "unknown value reference 99999"),
    "set_a_boolean_output": (INIT + "setb {mass_converged} 1\nfree\n", {"setb": [ERROR]}, "is an output"),
    "set_an_integer_output": (INIT + "seti {input_fault} 5\nfree\n", {"seti": [ERROR]}, "is an output"),
    "set_a_real_output": (INIT + "setr {vx} 3\nfree\n", {"setr": [ERROR]}, "is an output"),
    "calls_after_an_error": (INIT + "setr 99999 1\ndostep 0 0.005\nterminate\nenter\nexit\ngetr {vx}\n"
                                    "reset\nsetup 0\nenter\nexit\ndostep 0 0.005\nterminate\nfree\n",
                             {"dostep": [ERROR, OK], "terminate": [ERROR, OK], "enter": [OK, ERROR, OK],
                              "exit": [OK, ERROR, OK], "getr": [OK], "reset": [OK]}, "not allowed in error"),
    "invalid_parameter_at_exit_initialization": (
        "instantiate probe\nsetup 0\nenter\nsetr {mass_kg} -5\nexit\ndostep 0 0.005\nfree\n",
        {"exit": [ERROR], "dostep": [ERROR]}, "mass_kg=-5.0 outside allowed range [100.0, 20000.0]"),
    "parameter_after_initialization": (INIT + "setr {mass_kg} 1500\nfree\n", {"setr": [ERROR]},
                                       "mass_kg is a fixed parameter"),
    "terminate_twice": (INIT + "terminate\nterminate\nfree\n", {"terminate": [OK, ERROR]},
                        "fmi2Terminate is not allowed in terminated"),
    "do_step_after_terminate": (INIT + "terminate\ndostep 0 0.005\nfree\n", {"dostep": [ERROR]},
                                "fmi2DoStep is not allowed in terminated"),
    "enter_initialization_twice": ("instantiate probe\nsetup 0\nenter\nenter\nfree\n", {"enter": [OK, ERROR]},
                                   "fmi2EnterInitializationMode is not allowed in initialization mode"),
    "do_step_before_initialization": ("instantiate probe\ndostep 0 0.005\nfree\n", {"dostep": [ERROR]},
                                      "fmi2DoStep is not allowed in instantiated"),
    "get_before_initialization": ("instantiate probe\ngetr {vx}\nfree\n", {"getr": [ERROR]},
                                  "fmi2GetReal is not allowed in instantiated"),
    "odd_step_is_refused": (INIT + "savestate\ndostep 0 0.0037\ndostep 0 0.005\nrestorestate\n"
                                   "dostep 0 0.005\ndostep 0.005 0.01\ndostep 0.015 1.0\nfree\n",
                            {"dostep": [DISCARD, ERROR, OK, OK, OK], "restorestate": [OK]},
                            "step size 0.0037 s is not a whole multiple of sample_time_s=0.005 s"),
    "negative_step": (INIT + "dostep 0 -0.005\nfree\n", {"dostep": [ERROR]}, "step size positive"),
    "nan_step": (INIT + "dostep 0 nan\nfree\n", {"dostep": [ERROR]}, "must be finite"),
    "null_value_reference_array": (INIT + "null_vr_get\nfree\n", {"null_vr_get": [ERROR]}, "null array"),
    "null_value_array": (INIT + "null_value_set\nfree\n", {"null_value_set": [ERROR]}, "null array"),
    "a_component_it_never_made": (INIT + "garbage_component\ngetr {vx}\nfree\n",
                                  {"garbage_component": [ERROR], "getr": [OK]}, ""),
    "a_state_it_never_made": (INIT + "garbage_state\nfree\n", {"garbage_state": [ERROR]},
                              "not a state of this instance"),
    "too_many_value_references": (INIT + "huge_nvr\nfree\n", {"huge_nvr": [ERROR]}, "too many value references"),
    "free_twice": (INIT + "free\nfree_again\n", {"free": [OK]}, ""),
    "unsupported_capability": (INIT + "unsupported\nfree\n", {"unsupported": [ERROR]},
                               "providesDirectionalDerivative=false"),
    "corrupted_serialized_state": (INIT + "savestate\nserialize\ncorrupt\ndeserialize\nfree\n",
                                   {"serialize": [OK], "deserialize": [ERROR]}, "checksum does not match"),
    # compliance-checker-style sequences
    "instantiate_and_free": ("instantiate probe\nfree\n", {}, ""),
    "free_without_terminate": (INIT + "dostep 0 0.005\nfree\n", {"dostep": [OK]}, ""),
    "reset_in_every_mode": ("instantiate probe\nreset\nsetup 0\nenter\nreset\nsetup 0\nenter\nexit\nreset\n"
                            "setup 0\nenter\nexit\ndostep 0 0.005\nterminate\nreset\nfree\n",
                            {"reset": [OK, OK, OK, OK], "dostep": [OK]}, ""),
    "setup_after_initialization": (INIT + "setup 0\nfree\n", {"setup": [OK, ERROR]},
                                   "fmi2SetupExperiment is not allowed in stepComplete"),
}


PLANT_PROBES = {
    "set_real_on_a_string": (INIT.replace("exit\n", "") + "setr {road_bank_profile} 1\nfree\n", {"setr": [ERROR]},
                             "is a String, not a Real"),
    "set_string_on_a_real": (INIT + "sets {drive_torque_fl} x\nfree\n", {"sets": [ERROR]}, "is a Real"),
    "malformed_profile_at_exit_initialization": (
        "instantiate probe\nsetup 0\nenter\nsets {road_bank_profile} 0:x\nexit\nfree\n", {"exit": [ERROR]},
        "road_bank_profile"),
    "nan_command_refuses_the_step": (INIT + "setr {drive_torque_fl} nan\ndostep 0 0.005\ngetr {true_vx}\nfree\n",
                                     {"dostep": [DISCARD], "getr": [OK]}, "drive_torque_fl is nan"),
    "state_round_trip": (INIT + "dostep 0 0.005\nsavestate\nserialize\ndeserialize\ndostep 0.005 0.005\nfree\n",
                         {"deserialize": [OK], "dostep": [OK, OK]}, ""),
}


def _probe(fmu_dir, host, folder, model: str, probe: tuple) -> None:
    """Run one probe (script, expected statuses per command, message) in its own C-host process."""
    fmu = extract(fmu_dir, model, folder)
    script, expected, message = probe
    done = fmu.run(host, vrs(fmu, script))
    assert done.returncode == 0, f"host crashed ({done.returncode}): {done.stderr[-2000:]}"
    assert done.stdout.rstrip().endswith("done")
    found = statuses(done.stdout)
    for command, codes in expected.items():
        assert found.get(command, [])[:len(codes)] == codes, (command, found, done.stderr[-1500:])
    assert all(code != 4 for codes in found.values() for code in codes)  # never fmi2Fatal
    assert message in done.stderr, done.stderr[-1500:]


@pytest.mark.parametrize("probe", list(ESTIMATOR_PROBES))
def test_estimator_probe_in_the_c_host(fmu_dir, c_host, tmp_path_factory, probe):  # noqa: F811
    _probe(fmu_dir, c_host, tmp_path_factory.getbasetemp() / "probe_fmus", "IntegratedEstimatorFmu",
           ESTIMATOR_PROBES[probe])


@pytest.mark.parametrize("probe", list(PLANT_PROBES))
def test_plant_probe_in_the_c_host(fmu_dir, c_host, tmp_path_factory, probe):  # noqa: F811
    _probe(fmu_dir, c_host, tmp_path_factory.getbasetemp() / "probe_fmus", "VehiclePlant", PLANT_PROBES[probe])


def test_wrong_guid_is_refused(fmu_dir, c_host, tmp_path):  # noqa: F811
    fmu = extract(fmu_dir, "IntegratedEstimatorFmu", tmp_path)
    fmu.guid = "{00000000-0000-0000-0000-000000000000}"
    done = fmu.run(c_host, "instantiate probe\nfree\n")
    assert done.returncode == 0 and "instantiate null" in done.stdout
    assert "is not this FMU's" in done.stderr


PYTHON_HOST_PROBES = textwrap.dedent("""
    import ctypes, sys
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    path = sys.argv[1]
    md = read_model_description(path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    folder = extract(path)
    statuses = []

    def fresh(name):
        s = FMU2Slave(guid=md.guid, unzipDirectory=folder, modelIdentifier=md.coSimulation.modelIdentifier,
                      instanceName=name)
        s.instantiate(loggingOn=False)
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        s.exitInitializationMode()
        return s

    def status(call):
        try:
            call()
            return 0
        except Exception as error:
            return int(getattr(error, "status", -1))

    probes = {
        "setString on a Real": lambda s: s.fmi2SetString(s.component, (ctypes.c_uint * 1)(vr["ax"]), 1,
                                                          (ctypes.c_char_p * 1)(b"x")),
        "setBoolean on a Real": lambda s: s.setBoolean([vr["ax"]], [True]),
        "unknown reference set": lambda s: s.setReal([99999], [1.0]),
        "unknown reference get": lambda s: s.getReal([99999]),
        "set a Boolean output": lambda s: s.setBoolean([vr["mass_converged"]], [True]),
        "set an Integer output": lambda s: s.setInteger([vr["input_fault"]], [3]),
        "odd step": lambda s: s.doStep(0.0, 0.0037),
        "terminate twice": lambda s: (s.terminate(), s.terminate()),
        "doStep after terminate": lambda s: (s.terminate(), s.doStep(0.0, 0.005)),
    }
    for name, probe in probes.items():
        s = fresh(name)
        first = status(lambda: probe(s))
        after = status(lambda: s.doStep(0.0, 0.005))  # any call after the failure
        statuses.append((name, first, after))
        s.freeInstance()
    print(statuses)
    """)


def test_probes_in_a_python_host(fmu_dir):
    """The same hostile calls through fmpy (each FMU call raises on fmi2Error; the process lives)."""
    done = subprocess.run([sys.executable, "-c", PYTHON_HOST_PROBES, str(fmu_dir / "IntegratedEstimatorFmu.fmu")],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    results = eval(done.stdout.strip().splitlines()[-1])  # noqa: S307 - our own subprocess's repr
    by_name = {name: (first, after) for name, first, after in results}
    assert by_name["odd step"] == (DISCARD, ERROR)  # stepFailed until a state is restored
    for name, (first, after) in by_name.items():
        if name != "odd step":
            assert first == ERROR and after == ERROR, name


def test_a_state_handle_overwritten_serialises_its_new_state(fmu_dir, c_host, tmp_path):  # noqa: F811
    """fmi2GetFMUstate into an existing handle replaces its state, and what the handle serialises
    (the bytes are kept between fmi2SerializedFMUstateSize and fmi2SerializeFMUstate) follows."""
    fmu = extract(fmu_dir, "VehiclePlant", tmp_path)
    steps = "".join(f"dostep {k * 0.005!r} 0.005\n" for k in range(40))
    later = "".join(f"dostep {(40 + k) * 0.005!r} 0.005\n" for k in range(40))
    script = vrs(fmu, INIT + "setr {drive_torque_fl} 800\nsetr {drive_torque_fr} 800\n" + steps
                 + "savestate\nserialize\n" + later + "savestate\nserialize\ngetr {true_vx}\n"
                 + "".join(f"dostep {(80 + k) * 0.005!r} 0.005\n" for k in range(40))
                 + "deserialize\ngetr {true_vx}\nfree\n")
    done = fmu.run(c_host, script)
    assert done.returncode == 0, done.stderr[-2000:]
    readings = [line.split()[1] for line in done.stdout.splitlines() if line.startswith("getr ")]
    assert len(readings) == 2 and readings[0] == readings[1] and float(readings[0]) > 0.1, readings

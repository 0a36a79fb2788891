"""SSP rigs: sources match the catalogue and validate, the master runs every rig, errors name
the file and element, scoring and regression behave."""

from __future__ import annotations

import json
import math
import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest
from lxml import etree

from vehicle_estimator.vehicle_data_sheet import WHEELS
from vehicle_plant.maneuvers import MANEUVERS
from vehicle_rigs.cli import main as cli_main
from vehicle_rigs.scoring import check_thresholds, score
from vehicle_rigs.ssp_master import (
    RigError,
    _validate,
    load_rig,
    pack_rig,
    read_csv,
    read_ssv,
    run_rig,
    write_csv,
    write_mat,
)
from vehicle_rigs.ssp_sources import RIG_SOURCES, rig_files

RIGS = list(MANEUVERS)
# Run end to end on the default test run (together they exercise every block: a launch and a brake,
# the slalom, a ramp, a load change); every other rig runs in the slow run (-m slow).
CORE_RIGS = ("M1", "M3", "M9", "M12")
RIG_PARAMS = [rig if rig in CORE_RIGS else pytest.param(rig, marks=pytest.mark.slow) for rig in RIGS]


class _OnDemand(dict):
    """rig → its value, made the first time a test asks for it (a test run selects its rigs)."""

    def __init__(self, make) -> None:
        super().__init__()
        self.make = make

    def __missing__(self, rig: str):
        self[rig] = value = self.make(rig)
        return value


@pytest.mark.parametrize("rig", RIGS)
def test_committed_sources_match_the_catalogue_and_validate(rig):
    folder = RIG_SOURCES / rig
    for rel, text in rig_files(MANEUVERS[rig]).items():
        path = folder / rel
        assert path.read_text(encoding="utf-8") == text, f"{path} is stale: run `python -m vehicle_rigs ssp-sources`"
        schema = "SystemStructureDescription.xsd" if rel.endswith(".ssd") else "SystemStructureParameterValues.xsd"
        _validate(etree.parse(str(path)).getroot(), schema, path)


@pytest.fixture(scope="module")
def packed(fmu_dir, tmp_path_factory):
    out = tmp_path_factory.mktemp("ssp")
    return _OnDemand(lambda rig: pack_rig(RIG_SOURCES / rig, fmu_dir, out / f"{rig}.ssp"))


@pytest.fixture(scope="module")
def results(packed):
    return _OnDemand(lambda rig: run_rig(load_rig(packed[rig])))


def test_archive_holds_sources_and_fmus(packed):
    names = set(zipfile.ZipFile(packed["M3"]).namelist())
    assert {"SystemStructure.ssd", "resources/driver.ssv", "resources/plant.ssv", "resources/estimator.ssv",
            "resources/ManeuverDriverFmu.fmu", "resources/VehiclePlant.fmu",
            "resources/IntegratedEstimatorFmu.fmu"} <= names


def test_parameter_bindings_are_applied(packed):
    rig = load_rig(packed["M4"])
    assert rig.component("plant").parameters["road_mu_profile"] == "0.4"
    assert rig.component("plant").parameters["payload_mass_kg"] == pytest.approx(280.0)
    assert [c.name for c in rig.components] == ["driver", "plant", "estimator"]
    result = run_rig(rig)
    assert result["plant.true_mu_fl"][-1] == pytest.approx(0.4)  # the SSV reached the FMU
    assert result["plant.true_mass"][-1] == pytest.approx(1900.0 + 280.0)


# Regression bounds of the end-to-end rig run (rig seed 1, the tuning seed): about twice the worst
# error measured on the library at the commit that set them, so a defect anywhere in the chain
# (interface order, bindings, units, a block) fails here; the accuracy targets are bench_accuracy's.
# Body angles are looser where the road turns the car (M8's bank transition, M8/M9's ramps), the
# loads where the payload's position is unknown (M2, M4), the mass on ice (M7: every wheel spins).
# M10 (a circle entered at speed: no straight driving to anchor v_y, no launch for the mass) and
# M11 (a hill on a 3-minute drive) carry the misses the drawn worlds were added to expose.
ROLL_BOUND_DEG = {"M8": 6.0}
# M12's load change tilts the parked body 0.8 deg nose-up; at rest that is indistinguishable from
# a grade to the accelerometers, and the estimator splits it between the two (0.63 deg pitch error).
PITCH_BOUND_DEG = {"M8": 2.0, "M9": 2.0, "M11": 2.5, "M12": 1.0}
LOAD_BOUND = {"M2": 0.25, "M4": 0.25}
MASS_BOUND = {"M7": 0.08, "M10": 0.08}
VY_BOUND = {"M10": 2.0}
# M7: every wheel spins on ice for 6 s and v̂_x integrates the accelerometer meanwhile (library at
# the commit that set this: 1.12 m/s just before the wheels grip again, 8.2 s; 1.17 before it).
VX_BOUND = {"M7": 2.0}


@pytest.mark.parametrize("rig", RIG_PARAMS)
def test_every_rig_runs_and_estimates_are_bounded(results, rig):
    r = results[rig]
    assert all(np.all(np.isfinite(v)) for v in r.values())
    moving = np.abs(r["plant.true_vx"]) > 1.0
    # t = 0: nothing estimated yet
    assert np.max(np.abs(r["estimator.vx"] - r["plant.true_vx"])[1:]) < VX_BOUND.get(rig, 1.0)
    assert np.max(np.abs(r["estimator.roll"] - r["plant.true_roll"])) < math.radians(ROLL_BOUND_DEG.get(rig, 0.5))
    assert np.max(np.abs(r["estimator.pitch"] - r["plant.true_pitch"])) < math.radians(PITCH_BOUND_DEG.get(rig, 0.5))
    total_true = sum(r[f"plant.true_fz_{w}"] for w in WHEELS)
    total_est = sum(r[f"estimator.fz_{w}"] for w in WHEELS)
    assert np.max(np.abs(total_est - total_true) / total_true) < LOAD_BOUND.get(rig, 0.18)
    mass_true = r["plant.true_mass"][-1]
    assert abs(r["estimator.mass"][-1] - mass_true) / mass_true < MASS_BOUND.get(rig, 0.03)
    if moving.any():
        assert np.max(np.abs(r["estimator.vy"] - r["plant.true_vy"])[moving]) < VY_BOUND.get(rig, 1.0)
    s = score(rig, r)
    assert all(math.isfinite(sig.rms) for sig in s.signals)


def test_load_change_reaches_the_plant_fmu_and_the_mass_is_identified_again(results):
    """M12: the SSV's load change reaches the plant FMU at 11 s; the estimator's mass, identified
    on the first load, follows the new one after driving off at 14 s."""
    from vehicle_plant.parameters import payload_case

    r = results["M12"]
    t, mass_true, mass = r["time"], r["plant.true_mass"], r["estimator.mass"]
    first = 1900.0 + payload_case("case1_driver").mass_kg
    second = 1900.0 + payload_case("case5_driver_3_bags").mass_kg
    assert mass_true[t < 10.99] == pytest.approx(first) and mass_true[t > 11.01] == pytest.approx(second)
    at_stop = (t > 9.0) & (t < 14.0)
    assert np.max(np.abs(mass[at_stop] / first - 1.0)) < 0.03  # the first load, kept while standing
    after = t > 19.0  # 5 s after driving off
    assert np.max(np.abs(mass[after] / second - 1.0)) < 0.025


def test_results_are_written_as_csv_and_mat(results, tmp_path):
    from scipy.io import loadmat

    r = results["M9"]
    csv_path = write_csv(r, tmp_path / "M9.csv")
    header = csv_path.read_text().splitlines()[0].split(",")
    assert header[0] == "time" and "estimator.road_grade" in header and "plant.true_road_grade" in header
    mat = loadmat(write_mat(r, tmp_path / "M9.mat"))
    assert np.allclose(mat["estimator__road_grade"].ravel(), r["estimator.road_grade"])
    again = read_csv(csv_path)  # `python -m vehicle_rigs score` re-scores a saved result
    assert score("M9", again).mass_final_kg == pytest.approx(score("M9", r).mass_final_kg, rel=1e-8)


def test_missing_fmu_is_named(tmp_path):
    folder = shutil.copytree(RIG_SOURCES / "M1", tmp_path / "M1")
    message = r"SystemStructure.ssd: Component 'driver': source 'resources/ManeuverDriverFmu.fmu' not found"
    with pytest.raises(RigError, match=message):
        load_rig(folder)


def test_malformed_ssd_is_named(tmp_path, fmu_dir):
    folder = shutil.copytree(RIG_SOURCES / "M1", tmp_path / "M1")
    ssd = folder / "SystemStructure.ssd"
    text = ssd.read_text()
    ssd.write_text(text.replace("<ssd:Elements>", "<ssd:Elementz>", 1).replace("</ssd:Elements>", "</ssd:Elementz>", 1))
    with pytest.raises(RigError, match=r"SystemStructure.ssd: not a valid SSP 1.0 document"):
        load_rig(folder)
    ssd.write_text("<ssd:SystemStructureDescription")
    with pytest.raises(RigError, match="SystemStructure.ssd: cannot read XML"):
        load_rig(folder)


def runnable_copy(tmp_path: Path, fmu_dir: Path) -> Path:
    """A copy of rig M1's sources with the FMUs beside them, to break on purpose."""
    folder = shutil.copytree(RIG_SOURCES / "M1", tmp_path / "M1")
    for name in ("ManeuverDriverFmu.fmu", "VehiclePlant.fmu", "IntegratedEstimatorFmu.fmu"):
        shutil.copy(fmu_dir / name, folder / "resources" / name)
    return folder


def test_bad_connection_and_bad_ssv_are_named(tmp_path, fmu_dir):
    folder = runnable_copy(tmp_path, fmu_dir)
    ssd = folder / "SystemStructure.ssd"
    original = ssd.read_text()
    ssd.write_text(original.replace('endElement="driver" endConnector="vx"', 'endElement="driver" endConnector="vz"'))
    with pytest.raises(RigError, match=r"Connection plant.true_vx -> driver.vz: 'vz' is not an input connector"):
        load_rig(folder)
    ssd.write_text(original)
    ssv = folder / "resources" / "plant.ssv"
    ssv.write_text(ssv.read_text().replace("<ssv:Real", "<ssv:Reel", 1))
    with pytest.raises(RigError, match=r"plant.ssv: not a valid SSP 1.0 document"):
        load_rig(folder)
    with pytest.raises(RigError, match="plant.ssv"):
        read_ssv(ssv)


def test_connections_are_typed(tmp_path, fmu_dir):
    folder = runnable_copy(tmp_path, fmu_dir)
    ssd = folder / "SystemStructure.ssd"
    original = ssd.read_text()
    # A Boolean output joined to a Real input is refused when the rig is read.
    locked = '<ssd:Connector name="true_wheel_locked_fl" kind="output"><ssc:Boolean/></ssd:Connector>'
    broken = original.replace('<ssd:Connector name="true_vx" kind="output"><ssc:Real/></ssd:Connector>',
                              '<ssd:Connector name="true_vx" kind="output"><ssc:Real/></ssd:Connector>\n' + locked)
    broken = broken.replace('startConnector="true_vx" endElement="driver"', 'startConnector="true_wheel_locked_fl" '
                            'endElement="driver"')
    ssd.write_text(broken)
    with pytest.raises(RigError, match=r"plant.true_wheel_locked_fl -> driver.vx: joins a Boolean output to a Real"):
        load_rig(folder)
    # An SSD whose connector types disagree with the FMU's variables is refused when it runs.
    for name in ('"true_vx" kind="output"', '"vx" kind="input"'):
        real, integer = f"<ssd:Connector name={name}><ssc:Real/>", f"<ssd:Connector name={name}><ssc:Integer/>"
        original = original.replace(real, integer)
    ssd.write_text(original)
    with pytest.raises(RigError, match=r"connector .*true_vx is a Integer in the SSD but a Real in VehiclePlant.fmu"):
        run_rig(load_rig(folder))


def test_unknown_parameter_in_a_set_is_named(tmp_path, fmu_dir):
    folder = runnable_copy(tmp_path, fmu_dir)
    ssv = folder / "resources" / "estimator.ssv"
    ssv.write_text(ssv.read_text().replace('name="mass_kg"', 'name="mass_kilograms"'))  # a typo in a set
    with pytest.raises(RigError, match="estimator.*'mass_kilograms' is not a variable of IntegratedEstimatorFmu.fmu"):
        run_rig(load_rig(folder))


def test_thresholds_catch_a_regression(results):
    s = score("M3", results["M3"])
    assert check_thresholds([s], {"M3": {"vx.nrms_percent": 100.0, "mass_error_percent": 50.0}}) == (2, [])
    checked, misses = check_thresholds([s], {"M3": {"vx.nrms_percent": 1e-6}})
    assert checked == 1 and len(misses) == 1 and "vx.nrms_percent" in misses[0]


def test_cli_regress_exits_non_zero_on_a_miss(packed, tmp_path, monkeypatch, capsys):
    monkeypatch.setattr("vehicle_rigs.cli.RIG_DIR", Path(packed["M9"]).parent)
    good = tmp_path / "good.json"
    good.write_text(json.dumps({"M9": {"vx.nrms_percent": 50.0}}))
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"M9": {"vx.nrms_percent": 1e-6}}))
    assert cli_main(["regress", str(good), "--out", str(tmp_path / "out")]) == 0
    assert cli_main(["regress", str(bad), "--out", str(tmp_path / "out")]) == 1
    out = capsys.readouterr().out
    assert "0 passed, 1 failed" in out and (tmp_path / "out" / "M9" / "M9_score.json").is_file()

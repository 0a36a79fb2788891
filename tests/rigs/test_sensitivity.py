"""One-at-a-time sensitivity tables in campaign files (vehicle_rigs.sensitivity)."""

from __future__ import annotations

import pytest

from vehicle_estimator.estimator_parameters import EstimatorParameters
from vehicle_estimator.parameter_names import flat_parameters
from vehicle_plant.maneuvers import MANEUVERS
from vehicle_plant.parameters import payload_case
from vehicle_rigs.campaign import SHIPPED_CAMPAIGNS, RunSpec, load_campaign
from vehicle_rigs.evaluation_sets import VALIDATION
from vehicle_rigs.sensitivity import INERTIAL_DATA, format_tables

SHIPPED = SHIPPED_CAMPAIGNS / "thesis_sensitivity.toml"
CASES = ["case1_driver", "case2_driver_1", "case3_driver_2", "case4_driver_3", "case5_driver_3_bags"]


def test_the_thesis_study_varies_one_parameter_at_a_time():
    campaign = load_campaign(SHIPPED)
    tables = {t.table: t for t in campaign.sensitivity}
    assert set(tables) == {"4.3 / 4.8", "4.4 / 4.9", "4.5", "4.7 / 4.11", "4.12", "4.13", "4.14", "4.15"}
    assert len({r.digest("f") for r in campaign.runs}) == len(campaign.runs)  # shared runs appear once
    assert len({r.label() for r in campaign.runs}) == len(campaign.runs)
    suv = MANEUVERS["M3"].vehicle_parameters()
    driven = suv.with_payload(payload_case("case2_driver_1"))
    mass = tables["4.3 / 4.8"]
    for k, case in enumerate(CASES):
        values = mass.overrides(mass.rows[0], k)
        assert values["mass_kg"] == pytest.approx(suv.with_payload(payload_case(case)).mass_kg)
        for name in INERTIAL_DATA[1:]:  # every other datum is the car as driven
            assert values[name] == pytest.approx(getattr(driven, name))
        assert values["mass_id_enabled"] is False
    cog = tables["4.4 / 4.9"].overrides(tables["4.4 / 4.9"].rows[0], 4)
    assert cog["cog_to_front_axle_m"] + cog["cog_to_rear_axle_m"] == pytest.approx(suv.wheelbase_m)
    assert cog["cog_to_front_axle_m"] > driven.cog_to_front_axle_m + 0.05  # case 5 moves the COG back
    radius = tables["4.14"]
    for k in range(5):
        assert radius.overrides(radius.rows[0], k)["effective_radius_m"] == pytest.approx(0.351 + 0.001 * (k + 1))
    lugre = tables["4.15"]
    sigma0 = lugre.overrides(lugre.rows[0], 0)
    nominal = flat_parameters(EstimatorParameters())
    assert sigma0["lugre_sigma0_per_m"] == pytest.approx(0.2 * nominal["lugre_sigma0_per_m"])
    assert "lugre_sigma0_per_m" not in lugre.overrides(lugre.rows[1], 0)  # the σ1 row leaves σ0 alone
    roll = tables["4.12"].rows[0]
    assert (roll.rig, roll.payload, roll.window_s) == ("M2", "case3_driver_2", (6.0, 11.5))
    assert all(spec.noise_seed in VALIDATION.sensor_seeds for spec in campaign.runs)


@pytest.mark.parametrize("edit, message", [
    ('cases = ["case1_driver", "case9"]', "unknown payload case 'case9'"),
    ('cases = ["case1_driver"]\nvary = ["lugre_k_per_m"]', "not data a payload case gives"),
    ('offsets = [0.1]\nvary = ["no_such_parameter"]', "unknown estimator parameter 'no_such_parameter'"),
    ('cases = ["case1_driver"]\noffsets = [0.1]', "exactly one of cases, offsets, factors"),
])
def test_a_bad_table_is_named(tmp_path, edit, message):
    path = tmp_path / "bad.toml"
    path.write_text(f'[campaign]\nname = "bad"\n\n[[sensitivity]]\ntable = "T1"\nrig = "M3"\n{edit}\n'
                    'rows = [{ signal = "vy", thesis = [1.0] }]\n')
    with pytest.raises(ValueError, match=rf"bad.toml: \[\[sensitivity\]\] table T1: .*{message}"):
        load_campaign(path)


def test_tables_print_ours_beside_the_thesis(tmp_path):
    path = tmp_path / "one.toml"
    path.write_text('[campaign]\nname = "one"\n\n[[sensitivity]]\ntable = "T1"\ntitle = "vy vs mass"\nrig = "M3"\n'
                    'vary = ["mass_kg"]\ncases = ["case1_driver", "case5_driver_3_bags"]\n'
                    'rows = [{ signal = "vy", thesis = [8.30, 8.46] }]\n')
    table = load_campaign(path).sensitivity[0]
    rows = []
    for case, nrms in ((0, (4.0, 6.0, 5.0)), (1, (7.0, 7.0, 7.0))):
        for spec, value in zip(table.run_specs(table.rows[0], case), nrms):
            rows.append({"run": spec.label(), "error": None,
                         "signals": [{"signal": "vy", "nrms_percent": value}]})
    text = format_tables((table,), rows)
    line = next(t for t in text.splitlines() if t.strip().startswith("vy"))
    assert "5.00 | 8.30" in line and "7.00 | 8.46" in line and line.rstrip().endswith("2.00 | 0.16")
    # A missing seed leaves the case blank rather than a mean of fewer runs.
    assert "— | 8.30" in format_tables((table,), rows[1:])


def test_a_score_window_scores_only_that_window(fmu_dir):
    from vehicle_rigs.campaign import FMU_FILES, execute_run, fmu_digest

    fmus = {name: (fmu_dir / name).read_bytes() for name in FMU_FILES}
    digest = fmu_digest(fmu_dir)
    whole = execute_run(RunSpec("M9", noise_seed=2, duration_s=6.0), fmus, digest)
    window = execute_run(RunSpec("M9", noise_seed=2, duration_s=6.0, score_window_s=(4.0, 6.0)), fmus, digest)
    assert whole["error"] is None and window["error"] is None
    rms = {r["run"]: {s["signal"]: s["rms"] for s in r["signals"]} for r in (whole, window)}
    assert rms[whole["run"]]["vx"] != rms[window["run"]]["vx"] and window["run"].endswith("_t4-6")

"""The Monte-Carlo consistency statistics, and the velocity filter's consistency on the tuning set."""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pytest
from scipy.stats import chi2

from vehicle_rigs import consistency


def test_the_interval_of_an_average_over_fifty_runs():
    low, high = consistency.chi2_interval(50, 50)
    assert low == pytest.approx(chi2.ppf(0.025, 50) / 50)
    assert high == pytest.approx(chi2.ppf(0.975, 50) / 50)
    assert 0.6 < low < 0.7 and 1.4 < high < 1.45


def test_a_consistent_statistic_stays_within_and_a_too_confident_one_does_not():
    rng = np.random.default_rng(2)
    runs, steps = 50, 2000
    errors = rng.normal(0.0, 1.0, (runs, steps))
    dofs = np.ones((runs, steps))
    honest = consistency.ensemble_statistic("honest", errors ** 2, dofs)
    assert honest.within_share > 0.9
    assert honest.mean == pytest.approx(1.0, abs=0.05)
    overconfident = consistency.ensemble_statistic("overconfident", (1.3 * errors) ** 2, dofs)
    assert overconfident.within_share < 0.5
    # runs with different numbers of innovations per step (NIS): judged per degree of freedom
    counts = rng.integers(0, 5, (runs, steps))
    sums = np.array([[rng.chisquare(c) if c else 0.0 for c in row] for row in counts])
    assert consistency.ensemble_statistic("nis", sums, counts).within_share > 0.9


def test_monte_carlo_seeds_are_the_sets_own_and_never_the_report_sets():
    assert consistency.monte_carlo_seeds("tuning", 50) == tuple(range(100, 150))
    assert consistency.monte_carlo_seeds("validation", 3) == (200, 201, 202)
    with pytest.raises(ValueError):
        consistency.monte_carlo_seeds("report", 50)


def test_the_velocity_filter_on_the_grade_is_consistent_over_twenty_world_draws():
    """Uphill at 16 %: every wheel grips, the grade and the offsets are what the filter's noise
    and consider parameters say."""
    nees, nis = consistency.velocity_filter_statistics("M9", consistency.monte_carlo_seeds("tuning", 20))
    assert 0.8 < nees.mean < 1.3
    assert nees.within_share > 0.9
    assert 0.8 < nis.mean < 1.3


@pytest.mark.slow
@pytest.mark.parametrize("rig", ["M4", "M8", "M9", "M10"])
def test_the_velocity_filter_is_consistent_where_its_wheels_grip(rig):
    """Fifty world draws of the tuning set each: the averaged NEES of v_x within its 95 % χ²
    interval for at least 90 % of the time steps. (Where every wheel slips at once — an ice launch,
    locked wheels, hard braking to a stop — the filter integrates an input whose error no Gaussian
    model holds, and ``vx_std`` carries its named model term instead.)"""
    with ProcessPoolExecutor(2) as pool:
        nees, nis = consistency.velocity_filter_statistics(rig, consistency.monte_carlo_seeds("tuning", 50), pool.map)
    assert nees.within_share >= 0.9, nees.line()
    assert 0.7 < nis.mean < 1.5, nis.line()


def test_every_block_has_a_probe_that_runs():
    """One short world draw per block: finite statistics with their degrees of freedom."""
    for block in consistency.BLOCKS:
        rig = "M2" if block == "cornering" else "M9"  # the identification needs a tire in its linear range
        nees, nis = consistency.filter_statistics(block, rig, (100, 101))
        assert len(nees.average) > 1000 and np.all(np.isfinite(nees.average)), block

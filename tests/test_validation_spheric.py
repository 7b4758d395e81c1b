"""SPHERIC Benchmark 2 at the default resolution against the MARIN experiment: the goals of
issue 21 (slow: 50 min measured on 2 cores shared with three other runs; the dynamic-wall case
took 7 min on 2 quiet cores, and mDBC's rate evaluation costs 1.15x; see docs/spheric.md).

    python -m pytest -m slow tests/test_validation_spheric.py

Arrivals are judged with the time origin taken from each run's H4 draw-down (docs/spheric.md,
"The time origin"); the raw arrivals are held to the earlier 0.05 s. Two goals are not met at this
resolution, and their tests are expected failures, strict, so that they report when a change makes
them pass: the P1 peak within 40 % of the measured 10.94 kPa (2 ms average; 16.4 kPa, the water
hammer of a front two particles thick; within it at 180 particles per depth in the 2D analog) and
the first water at H1 within 0.03 s (0.39 s early: the impact's jet, held over the box's top by
the fluid's tension where the experiment's separates, lands on the H1 line; docs/spheric.md).
"""

import numpy as np

import pytest

from pysphysics.io.casefile import load_case
from pysphysics.post.validate_spheric import compare
from pysphysics.runner import run_case


@pytest.fixture(scope="module")
def spheric(repo, tmp_path_factory):
    out = tmp_path_factory.mktemp("spheric_test2")
    run_case(load_case(repo / "cases" / "spheric_test2.toml"), out=out, end_time=2.0)
    return {**compare(out, t_end=2.0), "run_dir": out}


@pytest.mark.slow
def test_levels_follow_the_experiment(spheric):
    assert spheric["rms_over_depth"]["H4"] < 0.10 and spheric["rms_over_depth"]["H2"] < 0.10


@pytest.mark.slow
def test_arrivals_within_30_ms_from_the_reservoirs_origin(spheric):
    for gauge in ("H3", "H2"):
        a = spheric["arrival"][gauge]
        assert abs(a["simulation_origin_from_H4"] - a["experiment"]) <= 0.03, gauge
        assert abs(a["simulation"] - a["experiment"]) <= 0.05, gauge
    p1 = spheric["P1"]
    assert abs(p1["arrival_simulation_origin_from_H4"] - p1["arrival_experiment"]) <= 0.03
    assert 0.0 < spheric["lag_H4"]["lag_s"] < 0.05


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="0.39 s early at 18 particles per depth, the jet held over "
                   "the box by the fluid's tension: issue 21 open")
def test_h1_arrival_within_30_ms(spheric):
    a = spheric["arrival"]["H1"]
    assert abs(a["simulation_origin_from_H4"] - a["experiment"]) <= 0.03


@pytest.mark.slow
def test_face_pressures_carry_the_load_after_the_impact(spheric, repo):
    """P1-P3 over 0.6-1.2 s, after the impact, within 40 % of the experiment's mean (3-4 kPa):
    the sensors see the water on the faces (dynamic walls' gap made them read a tenth)."""
    from pysphysics.post.validate_spheric import experiment, simulation

    te, exp = experiment()
    _, pressures = simulation(spheric["run_dir"])
    for name in ("P1", "P2", "P3"):
        t, p = pressures[name]
        sim = np.mean(p[(t > 0.6) & (t < 1.2)])
        ref = np.mean(exp[name][(te > 0.6) & (te < 1.2)])
        assert sim == pytest.approx(ref, rel=0.40), name


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="16.2 kPa at 18 particles per depth: issue 21 open")
def test_p1_peak_within_40_percent(spheric):
    assert spheric["P1"]["peak_simulation_2ms"] == pytest.approx(10940.0, rel=0.40)

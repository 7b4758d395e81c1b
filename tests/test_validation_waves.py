"""Regular waves from a piston and a flap against linear wavemaker theory (slow).

Each case runs the validation flume of ``pysphysics.post.validate_waves`` with the settings of
docs/waves.md (``DOCUMENTED_RUNS``: 40 particles per depth at kh = 2 and 1, 30 at kh = 0.5 for the
piston, 45 and second order for the flap; 10 per wave height; a damping zone one wavelength long,
starting one wavelength after the last gauge, 2.5 for the flap at kh = 0.5): the mean height
between 3 h and one wavelength (or more) before the damping zone, over 4 periods after the ramp,
within 10 % of the Biesel target, the period within 2 %. Each run takes 30-80 min of one core, the
flap at kh = 0.5 about 2 h (see docs/waves.md).

    python -m pytest -m slow tests/test_validation_waves.py
"""

import pytest

from pysphysics.post.validate_waves import (CASE_PHYSICS_RUNS, DOCUMENTED_RUNS,
                                            EARLIER_WAVE_PHYSICS, run_validation)


@pytest.mark.slow
@pytest.mark.parametrize("paddle,kh", list(DOCUMENTED_RUNS))
def test_regular_waves_match_linear_wavemaker_theory(tmp_path, paddle, kh):
    depth_particles, overrides, gap = DOCUMENTED_RUNS[(paddle, kh)]
    r = run_validation(paddle, kh, out_root=tmp_path, depth_particles=depth_particles,
                       extra_overrides=overrides, threads=1, gap=gap)
    assert r["waves_per_gauge"] >= 4
    assert r["first_harmonic_ratio"] == pytest.approx(1.0, abs=0.15)  # recorded: 0.87-0.98
    assert r["height_ratio"] == pytest.approx(1.0, abs=0.10)
    assert r["period_ratio"] == pytest.approx(1.0, abs=0.02)


@pytest.mark.slow
@pytest.mark.parametrize("paddle,kh", list(CASE_PHYSICS_RUNS))
def test_the_cases_physics_makes_the_height_within_5_percent(tmp_path, paddle, kh):
    """Issue 21's goal, with the wave cases' own physics (water's viscosity, Antuono's diffusion,
    h = 2.5 dx) in the shortened flume; about 8 min a run on one core."""
    depth_particles, overrides, gap, periods, recorded = CASE_PHYSICS_RUNS[(paddle, kh)]
    r = run_validation(paddle, kh, out_root=tmp_path, depth_particles=depth_particles,
                       extra_overrides=overrides, threads=1, gap=gap, measure_periods=periods)
    assert r["waves_per_gauge"] >= periods
    assert r["height_ratio"] == pytest.approx(1.0, abs=0.05)
    assert r["height_ratio"] == pytest.approx(recorded, abs=0.01)
    assert r["period_ratio"] == pytest.approx(1.0, abs=0.02)


def test_height_decay_reads_the_loss_per_wavelength():
    """Fast: the exponential fit behind the propagation table (benchmarks/wave_propagation.py)."""
    import numpy as np

    from pysphysics.post.wave_analysis import height_decay

    wavelength = 1.5
    x = wavelength * np.arange(1, 6)
    loss, h0, resid = height_decay(x, 0.05 * 0.98 ** (x / wavelength), wavelength)
    assert loss == pytest.approx(0.02, rel=1e-9)
    assert h0 == pytest.approx(0.05, rel=1e-9) and resid < 1e-12
    growth, _, _ = height_decay(x, 0.05 * 1.01 ** (x / wavelength), wavelength)
    assert growth == pytest.approx(-0.01, rel=1e-9)


@pytest.mark.slow
def test_mdbc_on_the_piston_makes_the_height_of_dynamic_boundaries_at_kh2(tmp_path):
    """docs/waves.md, "The deficit of the piston at kh = 2": the shortened flume (gap 0.5 L, 2
    waves a gauge, Verlet float32) with the physics the cases had then, about 22 min a run on
    one core. Recorded: 0.914 dynamic, 0.911 mDBC."""
    fast = EARLIER_WAVE_PHYSICS + ("time.integrator=verlet", "physics.precision=float32")
    r = {model: run_validation("piston", 2.0, out_root=tmp_path / model, threads=1,
                               extra_overrides=fast + (f"boundaries.model={model}",), gap=0.5,
                               measure_periods=2)
         for model in ("dynamic", "mdbc")}
    for result in r.values():
        assert result["waves_per_gauge"] >= 2
        assert result["height_ratio"] == pytest.approx(1.0, abs=0.10)
        assert result["period_ratio"] == pytest.approx(1.0, abs=0.02)
    assert r["mdbc"]["height_ratio"] == pytest.approx(r["dynamic"]["height_ratio"], abs=0.02)


@pytest.mark.slow
def test_the_shipped_piston_case_loses_under_1_percent_per_wavelength_at_kh1(tmp_path):
    """Issue 21's decay goal (docs/waves.md, "The decay at kh = 1, filtered"): the shipped
    piston case at its own resolution in the flat flume of benchmarks/wave_propagation.py,
    gauges 1, 2 and 3 wavelengths from the paddle, 2 waves a gauge, the damping zone 2.5
    wavelengths past them; about 9 min on one core. Held to on the height filtered at 5 f and
    on the first harmonic (recorded -0.17 % and 0.31 %); the raw zero up-crossing height of 2
    waves scatters by 1-2 % a gauge (recorded 1.17 %), so it is only bounded."""
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    sys.path.insert(0, str(root / "benchmarks"))
    from wave_propagation import run_variant

    fast = ["time.integrator=verlet", "physics.precision=float32"]
    r = run_variant(root / "cases" / "wavetank_piston.toml", "case", fast, [1, 2, 3], 2,
                    tmp_path, threads=1, gap=2.5)
    assert r["kh"] == pytest.approx(1.0, abs=0.02)
    assert abs(r["filtered_loss_per_wavelength"]) < 0.01
    assert abs(r["first_harmonic_loss_per_wavelength"]) < 0.01
    assert r["loss_per_wavelength"] < 0.025
    assert min(r["filtered_over_target"]) > 0.93

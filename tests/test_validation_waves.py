"""Regular waves from a piston and a flap against linear wavemaker theory (slow).

Each case runs the validation flume of ``pysphysics.post.validate_waves`` with the settings of
docs/waves.md (``DOCUMENTED_RUNS``: 40 particles per depth at kh = 2 and 1, 30 at kh = 0.5; 10 per
wave height; a damping zone one wavelength long): the mean height between 3 h and one wavelength
before the damping zone, over 4 periods after the ramp, within 10 % of the Biesel target, the
period within 2 %. Each run takes 30-60 min of one core (see docs/waves.md).

    python -m pytest -m slow tests/test_validation_waves.py
"""

import pytest

from pysphysics.post.validate_waves import DOCUMENTED_RUNS, run_validation


@pytest.mark.slow
@pytest.mark.parametrize("kh", [2.0, 1.0, 0.5])
@pytest.mark.parametrize("paddle", ["piston", "flap"])
def test_regular_waves_match_linear_wavemaker_theory(tmp_path, paddle, kh):
    depth_particles, overrides = DOCUMENTED_RUNS[kh]
    r = run_validation(paddle, kh, out_root=tmp_path, depth_particles=depth_particles,
                       extra_overrides=overrides, threads=1)
    assert r["waves_per_gauge"] >= 4
    assert r["height_ratio"] == pytest.approx(1.0, abs=0.10)
    assert r["period_ratio"] == pytest.approx(1.0, abs=0.02)

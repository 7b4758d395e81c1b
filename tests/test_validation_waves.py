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


# Measured 1.159 (docs/waves.md): at 10 particles per height and 30 per depth, H/h = 0.33 and the
# wave is far outside first-order theory (a2/a1 = 0.59, Ursell number 53); the heights grow along
# the flume. Its first harmonic, what linear theory predicts, is 0.923 of the target; second-order
# generation removes the growth but the crest-to-trough height is then 1.27 (higher harmonics).
FLAP_KH05 = pytest.mark.xfail(strict=True, reason="kh = 0.5 flap: H/H_target 1.159 at Ursell "
                              "number 53, where the crest-to-trough height is not linear theory's")


@pytest.mark.slow
@pytest.mark.parametrize("paddle,kh", [("piston", 2.0), ("flap", 2.0), ("piston", 1.0),
                                       ("flap", 1.0), ("piston", 0.5),
                                       pytest.param("flap", 0.5, marks=FLAP_KH05)])
def test_regular_waves_match_linear_wavemaker_theory(tmp_path, paddle, kh):
    depth_particles, overrides = DOCUMENTED_RUNS[kh]
    r = run_validation(paddle, kh, out_root=tmp_path, depth_particles=depth_particles,
                       extra_overrides=overrides, threads=1)
    assert r["waves_per_gauge"] >= 4
    assert r["first_harmonic_ratio"] == pytest.approx(1.0, abs=0.15)  # recorded: 0.87-0.98
    assert r["height_ratio"] == pytest.approx(1.0, abs=0.10)
    assert r["period_ratio"] == pytest.approx(1.0, abs=0.02)

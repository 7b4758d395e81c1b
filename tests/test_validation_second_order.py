"""Second-order wave generation in the flume (slow, about 10 min of one core per run).

At kh = 0.5 and H/h = 0.15 (Ursell number 23.7, inside second-order theory) a first-order paddle
radiates the free second harmonic that second_order_paddle predicts, and wavemaker.order = 2
removes most of it (docs/waves.md: free a2 2.51 -> 0.43 mm for the piston against 2.60 mm
predicted, 1.35 -> 0.29 mm for the flap against 1.48 mm).

    python -m pytest -m slow tests/test_validation_second_order.py
"""

import pytest

from pysphysics.post.validate_second_order import run

FAST = ("time.integrator=verlet", "physics.precision=float32")


@pytest.mark.slow
@pytest.mark.parametrize("paddle", ["piston", "flap"])
def test_second_order_generation_removes_the_free_second_harmonic(tmp_path, paddle):
    first = run(paddle, 1, tmp_path, threads=1, extra=FAST)
    second = run(paddle, 2, tmp_path, threads=1, extra=FAST)
    for r in (first, second):
        assert r["a1_over_target"] == pytest.approx(1.0, abs=0.15)
        assert r["bound_a2"] == pytest.approx(r["bound_a2_stokes"], rel=0.25)
    assert first["free_a2"] == pytest.approx(first["free_a2_first_order_theory"], rel=0.25)
    assert second["free_a2"] < 0.35 * second["free_a2_first_order_theory"]

"""Dam-break surge front against Martin & Moyce (1952) Table 2 at dx = a/50 (slow: ~1-2 min)."""

import pytest

from pysphysics.post.validate_dambreak import validate


@pytest.mark.slow
def test_front_matches_martin_moyce(tmp_path):
    results, summary = validate(out=tmp_path / "run")
    assert summary.outside_tank == 0
    mean_fit, max_fit = results["mean"], results["max"]
    for r in (mean_fit, max_fit):
        assert abs(r.shift) <= 0.3 and not r.shift_at_bound
        assert r.shift < 0  # SPH runs ahead of the experiment (instant release vs a gate)
    # The shift that minimises the mean error: mean well under 3 %.
    assert mean_fit.mean_rel_error < 0.03
    # One shift meeting both bounds (mean < 3 %, every point < 6 %): the minimax fit. The
    # mean-optimal shift leaves ~7 % at the first point (T = 0.41, the front 6 mm from the
    # column in the experiment), see docs/validation.md.
    assert max_fit.max_rel_error < 0.06
    assert max_fit.mean_rel_error < 0.03
    # Without a shift the front is ahead by ~10 % on average: the shift is doing real work.
    assert mean_fit.mean_rel_error_unshifted > 0.05

"""Martin & Moyce (1952) surge-front comparison tooling (pysphysics/post/martin_moyce.py)."""

import math

import numpy as np
import pytest

from pysphysics.io.vtk_output import ParticleSeriesWriter
from pysphysics.post.martin_moyce import (
    compare_front,
    front_series_from_run,
    load_front_table,
    plot_front_comparison,
    surge_front,
)

A = 1.0  # column width (m): classic 1 m x 2 m column
G = 9.81
SCALE = math.sqrt(2.0 * G / A)  # T = t * sqrt(2 g / a)


def _synthetic_series(delta_T, x_wall=0.0, t_end=1.0, dt=1e-3):
    """(t, x_front) whose non-dimensional front is the table curve delayed by delta_T:
    Z_sim(T) = Z_exp(T - delta_T), hence Z_sim(T + delta_T) = Z_exp(T): expected shift = delta_T."""
    T_tab, Z_tab = load_front_table()
    T_curve = np.concatenate([[0.0], T_tab])
    Z_curve = np.concatenate([[1.0], Z_tab])
    # sample times include the table's kinks, so linear re-interpolation reproduces the curve exactly
    t = np.arange(0.0, t_end + 0.5 * dt, dt)
    t_kinks = (T_curve + delta_T) / SCALE
    t = np.union1d(t, t_kinks[(t_kinks >= 0) & (t_kinks <= t_end)])
    Z = np.interp(t * SCALE - delta_T, T_curve, Z_curve)
    return t, x_wall + A * Z


def test_table_loads():
    T, Z = load_front_table()
    assert T.shape == Z.shape == (15,)
    assert np.all(np.diff(T) > 0) and np.all(np.diff(Z) > 0)
    assert T[0] == pytest.approx(0.41) and Z[0] == pytest.approx(1.11)
    assert T[-1] == pytest.approx(3.33) and Z[-1] == pytest.approx(4.11)
    Td, Zd = load_front_table("dualsphysics")
    assert np.max(np.abs(Td - T)) <= 0.021  # independent digitisation, header says |dT| <= 0.02


def test_series_from_table_gives_zero_shift_and_error():
    t, x = _synthetic_series(0.0)
    r = compare_front(t, x, a=A)
    assert abs(r.shift) < 1e-6
    assert r.mean_rel_error < 1e-6 and r.max_rel_error < 1e-6
    assert r.mean_rel_error_unshifted < 1e-6
    assert r.T_table.size == 13 and np.all(r.T_table <= 3.0)  # points used: T <= T_max
    assert r.rel_error.shape == r.T_table.shape
    assert not r.shift_at_bound


@pytest.mark.parametrize("delta_T", [0.2, -0.2])
def test_known_shift_is_recovered(delta_T):
    x_wall = 0.3
    t, x = _synthetic_series(delta_T, x_wall=x_wall)
    r = compare_front(t, x, a=A, x_wall=x_wall)
    assert r.shift == pytest.approx(delta_T, abs=0.01)
    assert r.shift_seconds == pytest.approx(r.shift / SCALE)
    assert r.mean_rel_error < 2e-3 and r.max_rel_error < 5e-3
    assert r.mean_rel_error_unshifted > 0.03  # the raw comparison sees the offset
    assert r.max_rel_error_unshifted > 5 * r.max_rel_error


def test_simulation_ahead_gives_negative_shift():
    # a front that arrives everywhere earlier (runs ahead) must give dT < 0 (documented convention)
    t, x = _synthetic_series(-0.1)
    T_tab, Z_tab = load_front_table()
    assert np.interp(T_tab[3] * 1.0 / SCALE, t, x) > Z_tab[3] * A  # ahead: larger x at the table time
    assert compare_front(t, x, a=A).shift == pytest.approx(-0.1, abs=0.01)


def test_other_column_scaling():
    # dimensional series for a = 0.05715 m (the experiment's 2.25 in) is handled by the scaling
    a = 0.05715
    t, x = _synthetic_series(0.0)
    t_dim = t * SCALE / math.sqrt(2 * G / a)
    r = compare_front(t_dim, x / A * a, a=a)
    assert abs(r.shift) < 1e-6 and r.mean_rel_error < 1e-6


def test_too_short_series_raises():
    t, x = _synthetic_series(0.0, t_end=0.5)  # T_end = 2.2 < 2.98 + 0.3
    with pytest.raises(ValueError, match="does not cover"):
        compare_front(t, x, a=A)
    # late start is also refused
    t, x = _synthetic_series(0.0)
    keep = t >= 0.1
    with pytest.raises(ValueError, match="does not cover"):
        compare_front(t[keep], x[keep], a=A)
    # but a shorter comparison window is fine
    t, x = _synthetic_series(0.0, t_end=0.5)
    r = compare_front(t, x, a=A, T_max=1.7, max_shift=0.1)
    assert r.T_table.size == 5


def test_shift_at_bound_is_flagged():
    t, x = _synthetic_series(0.25)
    r = compare_front(t, x, a=A, max_shift=0.1)
    assert r.shift == pytest.approx(0.1) and r.shift_at_bound


def test_plot_writes_png(tmp_path):
    t, x = _synthetic_series(-0.15)
    r = compare_front(t, x, a=A)
    out = plot_front_comparison(r, tmp_path / "plots" / "front.png", title="synthetic")
    data = out.read_bytes()
    assert len(data) > 5000 and data[:8] == b"\x89PNG\r\n\x1a\n"
    assert "shift" in r.summary() or "dT" in r.summary()


def test_surge_front_ignores_boundary():
    pts = np.array([[0.1, 0.0], [0.5, 0.2], [3.9, 0.0], [4.0, 1.0], [0.7, 0.1]])
    types = np.array([0, 0, 1, 1, 0])
    assert surge_front(pts, types) == pytest.approx(0.7)
    assert surge_front(np.column_stack([pts[:, 0], np.zeros(5), pts[:, 1]]), types) == pytest.approx(0.7)
    with pytest.raises(ValueError, match="no particles"):
        surge_front(pts, np.ones(5, int))


def test_front_series_from_run(tmp_path):
    w = ParticleSeriesWriter(tmp_path)
    times = [0.0, 0.1, 0.2]
    for k, t in enumerate(times):
        fluid = np.array([[0.2, 0.1], [1.0 + k, 0.05]])
        wall = np.array([[4.0, 0.0], [4.0, 1.0]])
        pts = np.vstack([fluid, wall])
        n = len(pts)
        w.write(t, pts, {"Velocity": np.zeros((n, 2)), "Type": np.array([0, 0, 1, 1]), "Id": np.arange(n)})
    t, xf = front_series_from_run(tmp_path)
    np.testing.assert_allclose(t, times)
    np.testing.assert_allclose(xf, [1.0, 2.0, 3.0], rtol=1e-6)

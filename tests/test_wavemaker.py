"""Wavemaker motions, the wave-tank generator and the damping zone."""

import math

import numpy as np
import pytest

from pysphysics.boundaries.damping import DampingZone
from pysphysics.boundaries.motion import (Flap, MotionFileError, MovingBoundaries, Piston,
                                          RegularSignal, TabulatedSignal, smooth_ramp)
from pysphysics.cases.wavetank import beach_profile, obstacle_profile, wavetank
from pysphysics.particles import ParticleSet


def test_ramp_is_smooth_and_its_rate_is_its_derivative():
    tr = 2.0
    ts = np.linspace(-0.5, 3.0, 701)
    r = np.array([smooth_ramp(t, tr)[0] for t in ts])
    dr = np.array([smooth_ramp(t, tr)[1] for t in ts])
    assert r[0] == 0.0 and r[-1] == 1.0 and np.all(np.diff(r) >= 0)
    np.testing.assert_allclose(np.gradient(r, ts), dr, atol=5e-3)
    # continuous value and rate at both ends of the ramp
    for t in (0.0, tr):
        a, b = smooth_ramp(t - 1e-9, tr), smooth_ramp(t + 1e-9, tr)
        assert abs(a[0] - b[0]) < 1e-8 and abs(a[1] - b[1]) < 1e-8


def test_piston_follows_x_equals_half_stroke_sin_omega_t():
    stroke, period = 0.1, 1.3
    piston = Piston(RegularSignal(0.5 * stroke, period, ramp_time=0.0))
    ref = np.array([[-0.005, -0.015], [0.1, 0.2]])
    for t in (0.0, 0.2, 0.77, 3.1):
        pos, vel = piston.place(ref, t)
        x = 0.5 * stroke * math.sin(2 * math.pi * t / period)
        np.testing.assert_allclose(pos[0], ref[0] + x, atol=1e-15)
        np.testing.assert_array_equal(pos[1], ref[1])
        np.testing.assert_allclose(vel[0], 0.5 * stroke * 2 * math.pi / period
                                   * math.cos(2 * math.pi * t / period), atol=1e-14)
        assert np.all(vel[1] == 0)
        assert piston.face_line(t) == pytest.approx((x, 0.0, 0.0))


def test_second_order_piston_adds_the_second_harmonic():
    sig = RegularSignal(0.05, 2.0, 0.0, second_harmonic=0.004)
    t = 0.3
    w = math.pi
    assert sig(t)[0] == pytest.approx(0.05 * math.sin(w * t) + 0.004 * math.sin(2 * w * t))
    assert sig.extent == pytest.approx((-0.054, 0.054))
    # the in-quadrature part of the full theory, and the rate by finite differences
    sig = RegularSignal(0.05, 2.0, 1.0, second_harmonic=0.004, second_harmonic_cos=-0.003)
    for t in (0.4, 1.7):
        r = 1.0 if t >= 1.0 else 0.5 * (1 - math.cos(math.pi * t))
        assert sig(t)[0] == pytest.approx(r * (0.05 * math.sin(w * t) + 0.004 * math.sin(2 * w * t)
                                               - 0.003 * math.cos(2 * w * t)))
        d = 1e-6
        assert sig(t)[1] == pytest.approx((sig(t + d)[0] - sig(t - d)[0]) / (2 * d), rel=1e-7)
    assert sig.extent == pytest.approx((-0.055, 0.055))


@pytest.mark.parametrize("hinge_depth", [0.0, 0.1])
def test_flap_rotates_rigidly_about_its_hinge(hinge_depth):
    depth, stroke, period = 0.3, 0.08, 1.0
    theta0 = math.atan(0.5 * stroke / (depth + hinge_depth))
    flap = Flap(RegularSignal(theta0, period), hinge_x=0.0, hinge_z=-hinge_depth)
    zs = np.linspace(-0.02, 0.5, 30)
    ref = np.stack([np.full_like(zs, -0.005), zs])
    t = 0.25  # theta = theta0, the top leans furthest towards the water
    pos, vel = flap.place(ref, t)
    hinge = np.array([[0.0], [-hinge_depth]])
    np.testing.assert_allclose(np.linalg.norm(pos - hinge, axis=0),
                               np.linalg.norm(ref - hinge, axis=0), rtol=1e-14)
    # the face line x = (z - z_h) tan(theta) passes S/2 at the still-water level
    x0, slope, z0 = flap.face_line(t)
    assert x0 + slope * (depth - z0) == pytest.approx(0.5 * stroke)
    # velocities are the time derivative of the positions
    d = 1e-6
    fd = (flap.place(ref, t + d)[0] - flap.place(ref, t - d)[0]) / (2 * d)
    np.testing.assert_allclose(vel, fd, atol=1e-7)


def test_moving_boundaries_follow_their_particles_through_a_sort():
    from pysphysics.neighbours import CellList

    fluid = np.array([[0.05, 0.05], [0.15, 0.05]])
    wall = np.array([[-0.005, 0.05], [0.3, 0.0], [-0.005, 0.15], [0.2, 0.0]])
    p = ParticleSet.from_blocks(fluid, wall, 1000.0, 1000.0, 0.1)
    MovingBoundaries.tag(p, np.array([0, -1, 0, -1]))
    motions = MovingBoundaries([Piston(RegularSignal(0.01, 1.0))])
    cells = CellList([-0.1, -0.1], [0.5, 0.3], 0.04)
    cells.sort(p, fluid=True, boundary=True)
    motions.apply(p, 0.25)
    moved = p.pid[p.extras["motion_id"] == 0]
    assert sorted(moved) == [2, 4]
    for i in np.flatnonzero(p.extras["motion_id"] == 0):
        assert p.pos[0, i] == pytest.approx(-0.005 + 0.01)
        assert p.vel[0, i] == pytest.approx(0.0, abs=1e-12)
    fixed = np.flatnonzero(p.extras["motion_id"] == -1)[2:]  # after the two fluid particles
    assert np.all(p.vel[:, fixed] == 0)


def test_motion_file_is_read_and_interpolated(tmp_path):
    f = tmp_path / "paddle.txt"
    f.write_text("# piston displacement\ntime displacement\n0 0\n0.5, 0.01\n1.0 0.0\n")
    sig = TabulatedSignal.read(f)
    assert sig(0.25)[0] == pytest.approx(0.005)
    assert sig(0.5)[1] == pytest.approx(0.0)  # central difference at the peak
    assert sig(2.0) == (0.0, 0.0)  # the paddle stops after the last time
    deg = TabulatedSignal.read(f, scale=math.pi / 180)
    assert deg(0.5)[0] == pytest.approx(0.01 * math.pi / 180)


@pytest.mark.parametrize("text, words", [
    ("0 0\n0 1\n", "times must increase"),
    ("0 0\n1 x\n", "line 2"),
    ("0 0\n", "at least two rows"),
    ("0 0\n1 nan\n", "finite"),
])
def test_bad_motion_files_name_the_file_and_line(tmp_path, text, words):
    f = tmp_path / "bad.txt"
    f.write_text(text)
    with pytest.raises(MotionFileError, match=words) as e:
        TabulatedSignal.read(f)
    assert "bad.txt" in str(e.value)


def test_profiles():
    x = np.array([0.5, 1.0, 1.05, 1.15, 1.25, 1.4])
    np.testing.assert_allclose(obstacle_profile(x, (1.0, 1.1, 1.2, 1.3), 0.1),
                               [0, 0, 0.05, 0.1, 0.05, 0])
    np.testing.assert_allclose(beach_profile(x, 1.0, 0.1), [0, 0, 0.005, 0.015, 0.025, 0.04])
    rect = obstacle_profile(np.array([0.99, 1.0, 1.2, 1.21]), (1.0, 1.0, 1.2, 1.2), 0.1)
    np.testing.assert_allclose(rect, [0, 0.1, 0.1, 0])


def test_wave_tank_particles_leave_no_overlap_and_no_fluid_inside_solids():
    dx, layers = 0.01, 4
    s = wavetank(2, dx, layers, length=3.0, depth=0.3, tank_height=0.6, beach_toe=2.0,
                 beach_slope=0.1, obstacle=(1.0, 1.1, 1.2, 1.3), obstacle_height=0.1,
                 paddle_retreat=0.05)
    f, b = s.fluid, s.boundary
    # one lattice for water and solids: no fluid particle nearer a wall particle than dx
    assert _min_distance(f, b, 2 * dx) == pytest.approx(dx, rel=1e-9)
    floor = np.maximum(beach_profile(f[:, 0], 2.0, 0.1),
                       obstacle_profile(f[:, 0], (1.0, 1.1, 1.2, 1.3), 0.1))
    assert np.all(f[:, 1] > floor) and np.all(f[:, 1] < 0.3) and np.all(f[:, 0] > 0)
    # water fills the space above the solids: nothing missing at the beach or over the obstacle
    above = (f[:, 0] > 1.05) & (f[:, 0] < 1.06)
    assert f[above, 1].min() < 0.05 + 1.5 * dx
    # the paddle: `layers` columns behind x = 0, tagged with motion 0, from the bed's bottom up
    paddle = b[s.boundary_motion == 0]
    assert len(np.unique(np.round(paddle[:, 0] / dx, 6))) == layers
    assert paddle[:, 0].max() == pytest.approx(-0.5 * dx)
    assert paddle[:, 1].min() < -(layers - 1) * dx and paddle[:, 1].max() > 0.59
    # the bed reaches behind the paddle's furthest retreat
    bed = b[(s.boundary_motion < 0) & (b[:, 1] < 0)]
    assert bed[:, 0].min() < -0.05 - layers * dx
    # the guard's floor follows the beach
    assert np.interp(2.5, *s.floor) == pytest.approx(0.05)


def test_damping_zone_relaxes_velocities_progressively():
    pos = np.array([[1.0, 2.0, 2.5, 3.0], [0.1, 0.1, 0.1, 0.1]])
    p = ParticleSet.from_blocks(pos.T, np.zeros((0, 2)), 1000.0, 1000.0, 0.1)
    p.vel[:] = 1.0
    zone = DampingZone(2.0, 3.0, rate=4.0)
    assert zone.apply(p, 0.1) == 3
    np.testing.assert_allclose(p.vel[0], [1.0, 1.0, math.exp(-4.0 * 0.25 * 0.1),
                                          math.exp(-0.4)])


def _min_distance(a, b, cell):
    """Smallest distance between a point of a and one of b (grid hashing; no scipy here)."""
    keys = {}
    for j, q in enumerate(np.floor(b / cell).astype(int)):
        keys.setdefault(tuple(q), []).append(j)
    best = np.inf
    for i, q in enumerate(np.floor(a / cell).astype(int)):
        for ox in (-1, 0, 1):
            for oz in (-1, 0, 1):
                for j in keys.get((q[0] + ox, q[1] + oz), ()):
                    best = min(best, float(np.hypot(*(a[i] - b[j]))))
    return best

"""mDBC on moving paddles and sloping beds (pysphysics.boundaries.mdbc): ghosts that move with
the paddle, the wall density fitted at them, the gap between a pushing piston and the water, and
hydrostatics over a beach. Small flumes (10 particles per depth), a second of run each."""

import math

import numpy as np
import pytest

from pysphysics.assemble import build
from pysphysics.boundaries.mdbc import (
    MIN_FIT_RATIO,
    MIN_KERNEL_SUM,
    hadamard_ratio,
    profile_ghost_points,
    rigid_transform,
)
from pysphysics.boundaries.motion import MOTION_ID, MOTION_REF
from pysphysics.io import checkpoint as ckpt
from pysphysics.io.casefile import load_case
from pysphysics.kernels import kernel_value
from pysphysics.post.validate_waves import EARLIER_WAVE_PHYSICS
from pysphysics.runner import run_case

DX = 0.01
DEPTH = 0.1


def _flume(repo, paddle, model, *extra):
    # the physics these were measured with (the wave cases' until docs/waves.md's standing-wave
    # study): with water's viscosity and h = 2.5 dx, mDBC lets the shoreline wedge of a beach
    # leak at the start (measured on the shipped piston case, docs/waves.md)
    case = load_case(repo / "cases" / f"wavetank_{paddle}.toml", [
        *EARLIER_WAVE_PHYSICS,
        f"boundaries.model={model}", f"resolution.dx={DX}", "wavetank.length=0.6",
        f"wavetank.depth={DEPTH}", "wavetank.tank_height=0.2", "wavetank.beach_slope=0.0",
        "wavetank.beach_toe=0.0", "gauges.surface_x=[]", "gauges.probe_x=[]",
        "gauges.probe_z=[]", *extra])
    return case, build(case)


def _motion_file(tmp_path, speed, ramp=0.05, end=1.0):
    """A piston that accelerates uniformly to ``speed`` (m/s) over ``ramp`` s, then keeps it."""
    t = np.arange(0.0, end + 1e-9, 0.0025)
    x = np.where(t < ramp, 0.5 * speed * t**2 / ramp, speed * (t - 0.5 * ramp))
    path = tmp_path / "piston.txt"
    np.savetxt(path, np.c_[t, x], header="time_s displacement_m")
    return path


def _paddle(p):
    return np.flatnonzero(p.extras[MOTION_ID] == 0)


def _reference_wall_density(p, ghost, b, h, kernel_id, kernel_alpha, rho0):
    """The mDBC density of wall particle b, by numpy: the kernel-weighted linear fit of the
    fluid at the ghost, evaluated at b (Shepard where the fit is not trusted)."""
    nf = p.n_fluid
    r = (p.pos[:, :nf] - ghost[:, None]) / h
    w = np.array([kernel_value(kernel_id, q, kernel_alpha) for q in np.sqrt(np.sum(r**2, 0))])
    vw = p.mass[:nf] / p.rho[:nf] * w
    mw = p.mass[:nf] * w
    basis = np.vstack([np.ones(nf), r])
    a = (basis * vw) @ basis.T
    rhs = basis @ mw
    if vw.sum() <= 0:
        return rho0
    value = mw.sum() / vw.sum()
    if vw.sum() >= MIN_KERNEL_SUM and np.linalg.det(a) / np.prod(np.diag(a)) >= MIN_FIT_RATIO:
        coef = np.linalg.solve(a, rhs)
        value = coef[0] + coef[1:] @ ((p.pos[:, b] - ghost) / h)
    return max(value, rho0)


def test_rigid_transform_recovers_a_rotation_and_a_shift():
    rng = np.random.default_rng(1)
    rest = rng.normal(size=(2, 30))
    th = 0.3
    rot = np.array([[math.cos(th), math.sin(th)], [-math.sin(th), math.cos(th)]])
    now = rot @ rest + np.array([[0.2], [-0.1]])
    r, t = rigid_transform(rest, now)
    np.testing.assert_allclose(r, rot, atol=1e-12)
    np.testing.assert_allclose(t, [0.2, -0.1], atol=1e-12)
    # in 3D (the SVD path), a turn about the y axis as a flap's
    rest3 = rng.normal(size=(3, 30))
    rot3 = np.array([[math.cos(th), 0, math.sin(th)], [0, 1, 0], [-math.sin(th), 0, math.cos(th)]])
    r3, t3 = rigid_transform(rest3, rot3 @ rest3 + np.array([[0.1], [0.0], [0.3]]))
    np.testing.assert_allclose(r3, rot3, atol=1e-12)
    np.testing.assert_allclose(t3, [0.1, 0.0, 0.3], atol=1e-12)


@pytest.mark.parametrize("m", [3, 4])
def test_hadamard_ratio_of_the_fit_matrix(m):
    rng = np.random.default_rng(m)
    b = rng.normal(size=(m, m))
    a = b @ b.T + 0.1 * np.eye(m)
    assert hadamard_ratio(a, m) == pytest.approx(np.linalg.det(a) / np.prod(np.diag(a)),
                                                 rel=1e-10)
    a[:, -1] = a[:, 0]  # dependent moments: a row of particles
    a[-1, :] = a[0, :]
    assert abs(hadamard_ratio(a, m)) < 1e-12


def test_ghosts_of_a_sloping_bed_lie_along_its_normal():
    slope = 0.2
    surface = np.array([[-1.0, 0.0], [1.0, 0.0], [3.0, 2 * slope], [3.0, 1.0]])
    pts = np.array([[0.5, -0.05], [2.0, 0.2 - 0.1], [3.05, 0.6], [3.05, 0.35]])
    g = profile_ghost_points(pts, surface)
    np.testing.assert_allclose(g[0], [0.5, 0.05])  # flat bed: the mirror in z
    n = np.array([-slope, 1.0]) / math.hypot(slope, 1.0)
    depth = 0.1 / math.hypot(slope, 1.0)  # 0.1 below the slope, measured vertically
    np.testing.assert_allclose(g[1], pts[1] + 2 * depth * n)  # along the slope's normal
    np.testing.assert_allclose(g[2], [2.95, 0.6])  # end wall: the mirror in x
    # beyond the end wall, below the top of the slope: mirrored through the corner
    corner = np.array([3.0, 2 * slope])
    np.testing.assert_allclose(g[3], 2 * corner - pts[3])
    assert np.isnan(profile_ghost_points(pts[:1], surface, support=0.04)[0, 0])


def test_flap_ghosts_rotate_with_it(repo):
    case, setup = _flume(repo, "flap", "mdbc")
    sim, p = setup.simulation, setup.particles
    walls = sim.walls
    paddle = _paddle(p)
    pids = p.pid[paddle]
    rest = walls.ghost[:, pids].copy()
    t = case.wavemaker.ramp_periods * case.wavemaker.period + 0.25 * case.wavemaker.period
    th = sim.motions.motions[0].signal(t)[0]
    assert abs(th) > 0.02
    sim.move_boundaries(t)
    walls.apply(p, sim.cells)
    hinge = np.array([[0.0], [-case.wavemaker.hinge_depth]])
    c, s = math.cos(th), math.sin(th)
    rot = np.array([[c, s], [-s, c]])  # the flap's rotation (pysphysics.boundaries.motion.Flap)
    now = walls.ghost[:, pids]
    ok = np.isfinite(rest[0])
    assert ok.sum() > 20
    np.testing.assert_allclose(now[:, ok], hinge + rot @ (rest[:, ok] - hinge), atol=1e-12)
    # the face particles' ghosts are their mirror images across the tilted face
    x0, slope, z0 = sim.motions.motions[0].face_line(t)
    above = p.extras[MOTION_REF][1, paddle] > 0  # mirrored across the face alone (not the bed)

    def signed(q):  # distance from the face line x = x0 + slope (z - z0), + on the water's side
        return (q[0] - x0 - slope * (q[1] - z0)) / math.hypot(1.0, slope)

    sel = ok & above
    np.testing.assert_allclose(signed(now[:, sel]), -signed(p.pos[:, paddle][:, sel]), atol=1e-12)


def test_piston_pushing_still_water_keeps_the_fitted_density_and_no_gap(repo, tmp_path):
    motion = _motion_file(tmp_path, speed=0.1)
    gaps = {}
    for model in ("dynamic", "mdbc"):
        case, setup = _flume(repo, "piston", model, "wavemaker.motion=file",
                             f"wavemaker.file={motion}", "wavemaker.wave_height=0.0",
                             "case.end_time=0.3")
        sim, p = setup.simulation, setup.particles
        sim.run(case.case.end_time)
        nf = p.n_fluid
        face = sim.motions.motions[0].face_line(sim.time)[0]
        assert face == pytest.approx(0.1 * (0.3 - 0.025))
        # the gap: the distance from the face to the nearest fluid particle of each lattice row
        # of the water column, the median over the rows (dx/2 for water resting on the face)
        x, z = p.pos[0, :nf], p.pos[1, :nf]
        rows = [x[(z >= k * DX) & (z < (k + 1) * DX)].min() - face for k in range(7)]
        gaps[model] = float(np.median(rows))
        assert setup.fluid_outside_tank() == 0
        if model == "mdbc":
            walls = sim.walls
            walls.apply(p, sim.cells)
            paddle = _paddle(p)
            ghost = walls.ghost[:, p.pid[paddle]]
            wet = np.flatnonzero(np.isfinite(ghost[0]) & (p.pos[1, paddle] > 0)
                                 & (p.pos[1, paddle] < DEPTH - 3 * DX))
            # the ghosts are the paddle particles' mirror images across the present face
            np.testing.assert_allclose(ghost[0, wet], 2 * face - p.pos[0, paddle[wet]],
                                       atol=1e-12)
            for k in wet:
                expect = _reference_wall_density(p, ghost[:, k], paddle[k], walls.h,
                                                 walls.kernel_id, walls.kernel_alpha,
                                                 case.fluid.rho0)
                assert p.rho[paddle[k]] == pytest.approx(expect, rel=1e-10)
            # the water in front carries the push: the wall is denser than the still water
            assert np.median(p.rho[paddle[wet]]) > case.fluid.rho0
    # no gap opens: mDBC holds the water at the lattice's half spacing from the moving face, as
    # the dynamic boundaries (started hydrostatic) do here (0.44 and 0.44 dx measured at 0.3 s)
    assert 0.3 * DX < gaps["mdbc"] < 0.7 * DX
    assert abs(gaps["mdbc"] - gaps["dynamic"]) < 0.15 * DX


def test_still_water_over_a_beach_under_mdbc_is_hydrostatic(repo, tmp_path):
    """A 1:3.3 beach that meets the surface inside the flume, shoreline wedge included."""
    rest = tmp_path / "rest.txt"
    rest.write_text("0 0\n1 0\n")
    case, setup = _flume(repo, "piston", "mdbc", "wavemaker.motion=file",
                         f"wavemaker.file={rest}", "wavemaker.wave_height=0.0",
                         "wavetank.beach_toe=0.2", "wavetank.beach_slope=0.3",
                         "case.end_time=0.5")
    sim, p = setup.simulation, setup.particles
    sim.run(case.case.end_time)
    sim.update_pressure()
    nf, h = p.n_fluid, setup.scheme.h
    rho0, g = case.fluid.rho0, case.fluid.gravity
    x, z = p.pos[0, :nf], p.pos[1, :nf]
    beach = np.maximum(0.3 * (x - 0.2), 0.0)
    interior = (z < DEPTH - 2 * h) & (z > beach + 2 * h) & (x > 2 * h)
    slope, p0 = np.polyfit(z[interior], sim.pressure[:nf][interior], 1)
    assert -slope == pytest.approx(rho0 * g, rel=0.05)
    assert p0 == pytest.approx(rho0 * g * DEPTH, rel=0.05)
    speed = np.sqrt(np.sum(p.vel[:, :nf] ** 2, axis=0))
    assert speed.max() < 0.03 * math.sqrt(g * DEPTH)
    assert setup.fluid_outside_tank() == 0
    assert np.all(z > beach - 0.5 * DX)  # no water under the beach
    # the wet beach wall carries the pressure of the water above it
    xb, zb = p.pos[0, nf:], p.pos[1, nf:]
    surface = 0.3 * (xb - 0.2)
    on_slope = (xb > 0.25) & (zb > 0) & (zb < surface) & (zb > surface - 1.5 * DX) & (
        zb < DEPTH - 3 * DX)
    assert on_slope.sum() >= 5
    expect = rho0 * g * (DEPTH - zb[on_slope])
    np.testing.assert_allclose(sim.pressure[nf:][on_slope], expect, rtol=0.15)


def test_restart_with_a_moving_flap_under_mdbc_is_identical(repo, tmp_path):
    """The ghosts follow the paddle's particles, not a time the checkpoint would have to carry:
    a run stopped and restarted gives the uninterrupted run's arrays bit for bit."""
    case, _ = _flume(repo, "flap", "mdbc", "case.end_time=0.3", "output.interval=0.1")
    whole, part = tmp_path / "whole", tmp_path / "part"
    run_case(case, out=whole, end_time=0.3)
    run_case(case, out=part, end_time=0.2)
    run_case(case, end_time=0.3, restart=part)
    ref, ref_meta = ckpt.read_checkpoint(whole)
    got, meta = ckpt.read_checkpoint(part)
    assert meta["step"] == ref_meta["step"]
    o1, o2 = np.argsort(ref["pid"]), np.argsort(got["pid"])
    for k in ("pos", "vel", "rho"):
        np.testing.assert_array_equal(got[k][..., o2], ref[k][..., o1], err_msg=k)

"""Modified dynamic boundaries (mDBC): ghost points, the wall density fit, and a still tank."""

import numpy as np
import pytest

from pysphysics.assemble import build
from pysphysics.boundaries.mdbc import ghost_points
from pysphysics.cases.dambreak import dambreak
from pysphysics.cases.geometry import tank_walls
from pysphysics.io.casefile import load_case

DX = 0.1


def test_ghosts_of_tank_walls_mirror_faces_edges_and_corners():
    lo, hi = np.zeros(3), np.array([1.0, 0.6, 0.5])
    walls = tank_walls(lo, hi, DX, layers=3)
    g = ghost_points(walls, lo, hi)
    # every ghost is inside the tank (the fluid's side), at the wall particle's mirror distance
    assert np.all((g > lo) & (g < hi))
    floor = np.flatnonzero(np.isclose(walls[:, 2], -0.25) & (walls[:, 0] > 0) & (walls[:, 0] < 1)
                           & (walls[:, 1] > 0) & (walls[:, 1] < 0.6))
    np.testing.assert_allclose(g[floor, 2], 0.25)
    np.testing.assert_allclose(g[floor, :2], walls[floor, :2])
    corner = np.flatnonzero(np.all(np.isclose(walls, [-0.05, 0.65, -0.15]), axis=1))
    np.testing.assert_allclose(g[corner[0]], [0.05, 0.55, 0.15])  # through the corner point


def test_ghosts_of_an_obstacle_use_its_open_faces_only():
    scene = dambreak(2, DX, 3, tank_length=3.0, tank_height=1.0, column_width=1.0,
                     column_height=0.5, obstacles=[2.0, 2.4, 0.0, 0.3])
    nb_tank = len(tank_walls(scene.tank_lower, scene.tank_upper, DX, 3))
    box = scene.boundary[nb_tank:]
    g = ghost_points(scene.boundary, scene.tank_lower, scene.tank_upper, scene.solids,
                     support=0.25)[nb_tank:]
    ok = np.isfinite(g[:, 0])
    lo, hi = np.array([2.0, 0.0]), np.array([2.4, 0.3])
    # mirrored out of the box, never through its bottom (which stands on the floor)
    assert np.all(np.any((g[ok] < lo) | (g[ok] > hi), axis=1))
    assert np.all(g[ok, 1] > 0)
    top = box[:, 1] == pytest.approx(0.25)
    inner = top & (box[:, 0] > 2.15) & (box[:, 0] < 2.25)
    np.testing.assert_allclose(g[inner, 1], 0.35)
    # particles deeper than the support inside the box can meet no fluid
    depth = np.minimum.reduce([box[:, 0] - 2.0, 2.4 - box[:, 0], 0.3 - box[:, 1]])
    assert np.all(np.isnan(g[depth > 0.25, 0]))
    assert np.all(np.isfinite(g[depth <= 0.25, 0]))


def _still(repo, model, *extra):
    case = load_case(repo / "cases" / "still_water_2d.toml",
                     [f"boundaries.model={model}", "resolution.dx=0.02", *extra])
    return case, build(case)


def test_wall_density_continues_a_linear_fluid_density(repo):
    case, setup = _still(repo, "mdbc")
    sim, p = setup.simulation, setup.particles
    nf, dx = p.n_fluid, case.resolution.dx
    H, L = setup.scene.water_height, setup.scene.tank_upper[0]
    p.rho[:nf] = 1000.0 + 3.0 * (H - p.pos[-1, :nf]) + 0.5 * p.pos[0, :nf]
    sim.walls.apply(p, sim.cells)
    x, z = p.pos[0, nf:], p.pos[-1, nf:]
    # floor particles away from the side walls: the fitted linear field, to round-off; the layer
    # deeper than the support (no fluid ever has it in its support) stays at rho0
    floor = (z < 0) & (z > -setup.scheme.support) & (x > 3 * dx) & (x < L - 3 * dx)
    deep = z < -setup.scheme.support
    assert deep.any() and np.all(p.rho[nf:][deep] == case.fluid.rho0)
    expect = 1000.0 + 3.0 * (H - z[floor]) + 0.5 * x[floor]
    np.testing.assert_allclose(p.rho[nf:][floor], expect, rtol=1e-12)
    # walls above the water see no fluid: rho0
    dry = z > H + 3 * setup.scheme.h
    assert np.all(p.rho[nf:][dry] == case.fluid.rho0)


def test_wall_density_never_below_rho0(repo):
    case, setup = _still(repo, "mdbc")
    sim, p = setup.simulation, setup.particles
    p.rho[: p.n_fluid] = 990.0  # a fluid in tension
    sim.walls.apply(p, sim.cells)
    assert p.rho[p.n_fluid:].min() == case.fluid.rho0


def test_a_still_tank_with_mdbc_carries_its_weight(repo):
    case, setup = _still(repo, "mdbc", "case.end_time=0.5")
    sim, p = setup.simulation, setup.particles
    sim.run(case.case.end_time)
    sim.update_pressure()
    nf, h = p.n_fluid, setup.scheme.h
    H, L = setup.scene.water_height, setup.scene.tank_upper[0]
    rho0, g = case.fluid.rho0, case.fluid.gravity
    x, z = p.pos[0, :nf], p.pos[-1, :nf]
    interior = (z < H - 2 * h) & (x > 2 * h) & (x < L - 2 * h)
    slope, p_bed = np.polyfit(z[interior], sim.pressure[:nf][interior], 1)
    assert p_bed == pytest.approx(rho0 * g * H, rel=0.02)
    assert -slope == pytest.approx(rho0 * g, rel=0.03)
    speed = np.sqrt(np.sum(p.vel[:, :nf] ** 2, axis=0))
    assert speed.max() < 0.02 * np.sqrt(g * H)
    assert setup.fluid_outside_tank() == 0
    # the walls carry the hydrostatic pressure: the first floor layer near rho0 g (H + dx/2)
    xb, zb = p.pos[0, nf:], p.pos[-1, nf:]
    first = np.isclose(zb, -case.resolution.dx / 2) & (xb > 2 * h) & (xb < L - 2 * h)
    p_wall = sim.pressure[nf:][first]
    assert np.median(p_wall) == pytest.approx(rho0 * g * (H + case.resolution.dx / 2), rel=0.03)


def test_mdbc_walls_skip_the_pair_loop_gather(repo):
    _, dyn = _still(repo, "dynamic")
    _, mdbc = _still(repo, "mdbc")
    assert dyn.scheme.wall_continuity and not mdbc.scheme.wall_continuity
    nf = dyn.particles.n_fluid
    rng = np.random.default_rng(3)
    vel = rng.normal(0.0, 0.1, (2, nf))
    for setup in (dyn, mdbc):
        setup.particles.vel[:, :nf] = vel
    mdbc.simulation.evaluate_rates()
    # the same wall densities in both: the fluid's rates agree bit for bit, the walls' do not
    dyn.particles.rho[:] = mdbc.particles.rho
    dyn.simulation.evaluate_rates()
    assert np.all(mdbc.simulation.drho[nf:] == 0.0)
    assert np.any(dyn.simulation.drho[nf:] != 0.0)
    np.testing.assert_array_equal(dyn.simulation.drho[:nf], mdbc.simulation.drho[:nf])
    np.testing.assert_array_equal(dyn.simulation.acc[:, :nf], mdbc.simulation.acc[:, :nf])


def test_a_wave_tank_takes_mdbc_with_ghosts_in_its_water(repo):
    """The shipped flume with mDBC: the paddle's ghosts move with it (motion 0), the beach's
    lie above the beach along its normal (pysphysics.boundaries.mdbc.profile_ghost_points)."""
    case = load_case(repo / "cases" / "wavetank_piston.toml", ["boundaries.model=mdbc"])
    setup = build(case)
    walls, p, tank = setup.simulation.walls, setup.particles, case.wavetank
    assert walls.moving == (0,) and not setup.scheme.wall_continuity
    nf = p.n_fluid
    b, g = p.pos[:, nf:], walls.ghost[:, p.pid[nf:]]
    ok = np.isfinite(g[0])
    surface = tank.beach_slope * (b[0] - tank.beach_toe)
    beach = (ok & (b[0] > tank.beach_toe + 0.1) & (b[0] < tank.length - 0.1) & (b[1] > 0)
             & (b[1] < surface))  # clear of the toe and of the corner with the end wall
    assert beach.sum() > 20
    ghost_surface = tank.beach_slope * (g[0, beach] - tank.beach_toe)
    assert np.all(g[1, beach] > ghost_surface)  # on the water's side
    step = g[:, beach] - b[:, beach]
    normal = np.array([-tank.beach_slope, 1.0]) / np.hypot(tank.beach_slope, 1.0)
    np.testing.assert_allclose(step / np.linalg.norm(step, axis=0), normal[:, None] + 0 * step,
                               atol=1e-12)

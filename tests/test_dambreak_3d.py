"""3D: the dam-break generator with box obstacles (SPHERIC Benchmark 2), its case-file checks,
and a 3D still tank that carries its weight."""

import numpy as np
import pytest

from pysphysics.cases.dambreak import dambreak, obstacle_boxes
from pysphysics.io.casefile import CaseError, load_case
from pysphysics.assemble import build

BOX = (0.6635, 0.8245, 0.2985, 0.7015, 0.0, 0.161)


def test_obstacle_generator_leaves_no_particle_inside_the_box_or_on_the_water():
    dx, layers = 0.0305556, 4
    s = dambreak(3, dx, layers, tank_length=3.22, tank_height=1.0, column_width=1.228,
                 column_height=0.55, tank_width=1.0, column_depth=1.0, column_x=1.992,
                 obstacles=BOX)
    (lo, hi), = obstacle_boxes(BOX, 3)
    f, b = s.fluid, s.boundary
    # no fluid particle in the box, all box particles inside it
    assert not np.any(np.all((f > lo) & (f < hi), axis=1))
    in_box = np.all((b >= lo) & (b <= hi), axis=1)
    assert in_box.sum() == 5 * 13 * 5  # the lattice points (k + 1/2) dx inside 0.161 x 0.403 x 0.161
    # water and solids do not overlap: every fluid particle at least dx from every wall particle
    for axis_cut in (f[:, 0] < 2.2, f[:, 0] > 3.0):
        ff = f[axis_cut]
        d2 = ((ff[:, None, :] - b[None, ::7, :]) ** 2).sum(-1)
        assert d2.min() >= (dx * (1 - 1e-9)) ** 2
    # the water column spans the door to the right wall, 0.55 m deep
    assert f[:, 0].min() == pytest.approx(1.986 + dx / 2, abs=1e-3)
    assert f[:, 2].max() + dx / 2 == pytest.approx(18 * dx, abs=1e-12)
    assert s.solids.shape == (1, 2, 3)


@pytest.mark.parametrize("obstacles, words", [
    ("[0.6, 0.8, 0.3, 0.7, 0.0]", "each box takes 6"),
    ("[0.8, 0.6, 0.3, 0.7, 0.0, 0.16]", "must be less than"),
    ("[3.0, 3.3, 0.3, 0.7, 0.0, 0.16]", "outside the tank"),
    ("[2.0, 2.2, 0.3, 0.7, 0.0, 0.16]", "overlaps the water column"),
    ("[0.6, 0.65, 0.3, 0.7, 0.0, 0.16]", "thinner than the wall layers"),
])
def test_bad_obstacles_are_refused_with_the_reason(repo, obstacles, words):
    with pytest.raises(CaseError, match=words):
        load_case(repo / "cases" / "spheric_test2.toml", [f"dambreak.obstacles={obstacles}"])


def test_column_must_fit_after_its_offset(repo):
    with pytest.raises(CaseError, match="starts at dambreak.column_x"):
        load_case(repo / "cases" / "spheric_test2.toml", ["dambreak.column_x=2.5"])


def test_shipped_3d_cases_load_and_build(repo):
    for name in ("spheric_test2", "dambreak_3d"):
        case = load_case(repo / "cases" / f"{name}.toml")
        assert case.case.dimensions == 3 and case.warnings == ()
    case = load_case(repo / "cases" / "spheric_test2.toml", ["resolution.dx=0.04"])
    setup = build(case)
    assert setup.scene.solids is not None
    assert setup.simulation.guards.bounds.solids.shape == (1, 2, 3)


@pytest.fixture(scope="module")
def settled_3d(repo):
    # 12 spacings deep, 0.2 s (a few hundred steps) after a hydrostatic start
    case = load_case(repo / "cases" / "still_water_2d.toml", [
        "case.dimensions=3", "still_water.tank_length=0.3", "still_water.tank_width=0.2",
        "still_water.water_depth=0.3", "still_water.tank_height=0.4", "resolution.dx=0.025",
        "fluid.c0_coefficient=10.0"])
    setup = build(case)
    setup.simulation.run(0.2)
    setup.simulation.update_pressure()
    return case, setup


def test_3d_still_tank_keeps_hydrostatic_pressure_at_the_bed(settled_3d):
    case, setup = settled_3d
    p, sim = setup.particles, setup.simulation
    nf = p.n_fluid
    H, h = setup.scene.water_height, setup.scheme.h
    x, y, z = p.pos[0, :nf], p.pos[1, :nf], p.pos[2, :nf]
    up = setup.scene.tank_upper
    # below the surface's truncated kernels; a smoothing length from the walls
    interior = (z < H - 2 * h) & (x > h) & (x < up[0] - h) & (y > h) & (y < up[1] - h)
    assert interior.sum() > 50
    slope, p_bed = np.polyfit(z[interior], sim.pressure[:nf][interior], 1)
    rho_g = case.fluid.rho0 * case.fluid.gravity
    assert p_bed == pytest.approx(rho_g * H, rel=0.02)
    speed = np.sqrt(np.sum(p.vel[:, :nf] ** 2, axis=0))
    assert speed.max() < 0.05 * np.sqrt(case.fluid.gravity * H)

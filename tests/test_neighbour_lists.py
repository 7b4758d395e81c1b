"""Verlet neighbour lists (run.neighbour_search = "verlet_list"): the lists hold exactly the pairs
within 2h + skin, the rates over them are the rows' to round-off (also after the particles moved,
before a rebuild), the rebuild rule, and the refusals."""

from types import SimpleNamespace

import numpy as np
import pytest

from pysphysics.assemble import build
from pysphysics.io.casefile import CaseError, load_case
from pysphysics.neighbour_lists import VerletCells, largest_displacement
from pysphysics.neighbours import CellList
from pysphysics.particles import ParticleSet

LISTS = "run.neighbour_search=verlet_list"


def random_set(dim, nf=300, nb=120, seed=3):
    rng = np.random.default_rng(seed)
    fluid = rng.uniform(0.0, 1.0, (nf, dim))
    walls = rng.uniform(-0.1, 1.1, (nb, dim))
    return ParticleSet.from_blocks(fluid, walls, np.full(nf, 1000.0), np.full(nb, 1000.0), 1.0)


@pytest.mark.parametrize("dim", [2, 3])
def test_lists_hold_exactly_the_pairs_within_the_list_radius(dim):
    p = random_set(dim)
    support, skin = 0.12, 0.03
    cells = VerletCells(np.full(dim, -0.2), np.full(dim, 1.2), support, skin)
    cells.sort(p, boundary=True)
    first, split, last, index = cells.lists()
    nf = p.n_fluid
    r2 = np.sum((p.pos[:, :nf, None] - p.pos[:, None, :]) ** 2, axis=0)
    np.fill_diagonal(r2[:, :nf], np.inf)
    for i in range(nf):
        near = np.flatnonzero(r2[i] < (support + skin) ** 2)
        assert sorted(index[first[i]:split[i]]) == [j for j in near if j < nf]
        assert sorted(index[split[i]:last[i]]) == [j for j in near if j >= nf]
    assert cells.listed_pairs() == int(np.sum(r2 < (support + skin) ** 2))
    assert cells.cell_size == pytest.approx((support + skin) / 2)


def test_a_region_that_overflows_is_counted_and_built_again():
    p = random_set(2, nf=400)
    cells = VerletCells(np.full(2, -0.2), np.full(2, 1.2), 0.12, 0.03)
    cells.sort(p, boundary=True)
    before = cells.listed_pairs()
    p.pos[:, :p.n_fluid] = 0.5 + 0.2 * (p.pos[:, :p.n_fluid] - 0.5)  # five times denser
    cells.invalidate()
    cells.sort(p)
    r2 = np.sum((p.pos[:, :p.n_fluid, None] - p.pos[:, None, :]) ** 2, axis=0)
    assert cells.listed_pairs() == int(np.sum(r2 < 0.15 ** 2)) - p.n_fluid > 5 * before


def test_rebuilt_when_a_particle_has_moved_half_the_skin():
    p = random_set(3)
    cells = VerletCells(np.full(3, -0.2), np.full(3, 1.2), 0.12, 0.04)
    cells.sort(p, boundary=True)
    order = p.pid.copy()
    p.pos[0, 5] += 0.0199
    cells.sort(p)
    assert cells.rebuilds == 1 and np.array_equal(p.pid, order)  # not re-sorted
    cells.lookahead = 0.0002
    cells.sort(p)
    assert cells.rebuilds == 2 and cells.checks == 3
    p.pos[2, 7] -= 0.0199
    cells.lookahead = 0.0
    cells.sort(p)
    assert cells.rebuilds == 2
    p.pos[2, 9] -= 0.0201
    cells.sort(p)
    assert cells.rebuilds == 3


def rates_by_id(sim):
    p = sim.particles
    out = {}
    for name, a in (("acc", sim.acc), ("drho", sim.drho), ("visc_max", sim.visc_max)):
        b = np.zeros(a.shape[:-1] + (p.n,))
        b[..., p.pid] = a
        out[name] = b
    return out


def rows_rates_of(sim):
    """The rates of ``sim``'s state from a copy sorted into fresh rows of cells of side h."""
    import copy

    rows = copy.copy(sim)
    rows.particles = copy.deepcopy(sim.particles)
    c = sim.cells
    rows.cells = CellList(c.origin, c.origin + c.ncell * c.cell_size, c.support)
    rows.walls = copy.deepcopy(sim.walls)
    rows.acc, rows.drho, rows.visc_max = (np.zeros_like(a) for a in (sim.acc, sim.drho,
                                                                     sim.visc_max))
    rows.pressure, rows.p_over_rho2, rows.sound = (np.zeros_like(a) for a in (
        sim.pressure, sim.p_over_rho2, sim.sound))
    rows.cells.sort(rows.particles, boundary=True)
    rows.evaluate_rates()
    return rates_by_id(rows)


def assert_same_rates(a, b):
    for k in a:
        scale = np.abs(a[k]).max()
        np.testing.assert_allclose(b[k], a[k], rtol=0, atol=1e-12 * scale, err_msg=k)


@pytest.mark.parametrize("walls", ["dynamic", "mdbc"])
def test_rates_over_the_lists_are_the_rows_rates_before_and_after_moving(repo, walls):
    """At the build, and in the collapse with lists made steps ago (the water moved a quarter
    of the skin since), the lists' rates equal those of fresh rows of cells sorted for the
    present state."""
    case = load_case(repo / "cases" / "dambreak_2d.toml",
                     ["resolution.dx=0.05", f"boundaries.model={walls}", LISTS])
    sim = build(case).simulation
    sim.evaluate_rates()
    assert_same_rates(rows_rates_of(sim), rates_by_id(sim))
    sim.run(0.15)  # the front runs at about 2 m/s
    cells, moved = sim.cells, 0.0
    for _ in range(50):  # until the lists are well into their life: a quarter skin moved
        sim.advance(1.0)
        sim.sort()
        moved = largest_displacement(sim.particles.pos, cells.reference)
        if moved > 0.25 * cells.skin:
            break
    assert 0.25 * cells.skin < moved < 0.5 * cells.skin and cells.rebuilds > 3
    sim.evaluate_rates()
    assert_same_rates(rows_rates_of(sim), rates_by_id(sim))


def test_3d_rates_over_the_lists_are_the_rows_rates(repo):
    # in float64 (the case runs float32): the two gathers add the same pairs in another order,
    # which float64 resolves to the tolerance of assert_same_rates
    case = load_case(repo / "cases" / "spheric_test2.toml",
                     ["resolution.dx=0.04", LISTS, "physics.precision=float64"])
    sim = build(case).simulation
    for _ in range(3):
        sim.advance(1.0)
    sim.evaluate_rates()
    assert_same_rates(rows_rates_of(sim), rates_by_id(sim))


def test_the_dam_break_front_is_that_of_the_rows(repo):
    """The physics of a run is unchanged: the front after 0.2 s of collapse within a hundredth
    of a particle spacing of the rows' run (the sums add the same pairs in another order)."""
    fronts = {}
    for search in ("cell_rows", "verlet_list"):
        case = load_case(repo / "cases" / "dambreak_2d.toml",
                         ["resolution.dx=0.05", f"run.neighbour_search={search}"])
        sim = build(case).simulation
        sim.run(0.2)
        fronts[search] = sim.particles.pos[0, :sim.particles.n_fluid].max()
    assert fronts["verlet_list"] == pytest.approx(fronts["cell_rows"], abs=0.0005)
    assert fronts["cell_rows"] > 1.05  # it moved (the column is 1 m wide)


def mdbc_rows_densities(sim):
    """The walls' mDBC densities from the rows of ``sim``'s cells (no lists)."""
    from numba import get_num_threads

    from pysphysics.boundaries import mdbc

    p, c, w = sim.particles, sim.cells, sim.walls
    rho = p.rho.copy()
    volume = p.mass[:p.n_fluid] / p.rho[:p.n_fluid]
    mdbc.Specialised(mdbc.mdbc_wall_density, w.kernel_id, p.dim)(
        p.pos, rho, volume, p.mass, p.pid, w.ghost, p.n_fluid, get_num_threads(), c.ncell,
        c.reach, c.origin, c.inv_cell, c.fluid_start, w.h, w.kernel_alpha, w.rho0,
        mdbc.MIN_KERNEL_SUM, mdbc.MIN_FIT_RATIO, mdbc._NO_PASSIVE)
    return rho[p.n_fluid:]


def test_mdbc_ghosts_lists_hold_the_fluid_near_each_ghost_and_give_the_rows_densities(repo):
    """The static walls' ghosts get lists of the fluid within 2h + skin of the positions at the
    cells' last rebuild, made again at each rebuild; the wall densities over them are those of
    the rows of the same cells, at the build and when the water has moved since."""
    case = load_case(repo / "cases" / "dambreak_2d.toml",
                     ["resolution.dx=0.05", "boundaries.model=mdbc", LISTS])
    sim = build(case).simulation
    p, cells, gl = sim.particles, sim.cells, sim.walls.ghost_lists
    assert gl is not None and gl.entries() > 0  # made at the first sort
    from pysphysics.memory import run_bytes

    counted = run_bytes(sim)
    sim.walls.ghost_lists = None
    assert counted - run_bytes(sim) >= gl.index.nbytes + gl.first.nbytes + gl.last.nbytes
    sim.walls.ghost_lists = gl

    def check_lists():
        nf = p.n_fluid
        ghosts = sim.walls.ghost[:, p.pid[nf:]]
        r2 = np.sum((ghosts[:, :, None] - cells.reference[:, None, :nf]) ** 2, axis=0)
        r2[np.isnan(r2)] = np.inf
        for w in range(p.n - nf):
            near = np.flatnonzero(r2[w] < cells.radius ** 2)
            assert sorted(gl.index[gl.first[w]:gl.last[w]]) == list(near)

    check_lists()
    sim.run(0.15)
    rebuilds = cells.rebuilds
    while cells.rebuilds == rebuilds:
        sim.advance(1.0)
    check_lists()  # made again for the rebuild
    sim.advance(1.0)
    moved = largest_displacement(p.pos, cells.reference)
    assert moved > 0.0 and cells.rebuilds == rebuilds + 1
    rows = mdbc_rows_densities(sim)
    sim.walls.apply(p, cells)
    wet = rows > sim.walls.rho0
    assert wet.sum() > 20
    np.testing.assert_allclose(p.rho[p.n_fluid:], rows, rtol=1e-13, atol=0)


def test_moving_ghosts_keep_the_rows_of_cells():
    from pysphysics.boundaries.mdbc import ModifiedDynamicBoundary

    p = random_set(2)
    cells = VerletCells(np.full(2, -0.2), np.full(2, 1.2), 0.12, 0.03)
    cells.sort(p, boundary=True)
    ghost = np.zeros((2, p.n))
    kwargs = dict(kernel_id=0, h=0.06, kernel_alpha=1.0, rho0=1000.0, n_fluid=p.n_fluid)
    assert ModifiedDynamicBoundary(ghost, **kwargs).follow_lists(p, cells)
    assert not ModifiedDynamicBoundary(ghost, moving=(0,), **kwargs).follow_lists(p, cells)
    assert not ModifiedDynamicBoundary(ghost, **kwargs).follow_lists(
        p, CellList(np.full(2, -0.2), np.full(2, 1.2), 0.12))


def test_lists_are_refused_on_a_gpu_and_on_several_ranks(repo):
    with pytest.raises(CaseError, match=r"run.neighbour_search.*cpu backend only.*run.backend"):
        load_case(repo / "cases" / "dambreak_2d.toml", [LISTS, "run.backend=cuda"])
    from pysphysics.parallel.run import ParallelCaseError, check_backend

    case = load_case(repo / "cases" / "dambreak_2d.toml", [LISTS])
    with pytest.raises(ParallelCaseError, match=r"run.neighbour_search.*rows of cells"):
        check_backend(case, SimpleNamespace(size=2))


def test_the_lists_memory_is_in_what_a_run_reports(repo):
    from pysphysics.memory import run_bytes

    case = load_case(repo / "cases" / "dambreak_2d.toml", ["resolution.dx=0.05", LISTS])
    setup = build(case)
    sim = setup.simulation
    cells = sim.cells
    lists = sum(a.nbytes for a in (cells.first, cells.split, cells.last, cells.index,
                                   cells.reference))
    assert lists > 4 * cells.listed_pairs()
    rows = build(load_case(repo / "cases" / "dambreak_2d.toml", ["resolution.dx=0.05"]))
    grid = rows.simulation.cells  # of side h, more cells than the lists' grid
    grid_bytes = sum(a.nbytes for a in (grid.fluid_start, grid.boundary_start, grid._count))
    assert run_bytes(sim) - run_bytes(rows.simulation) >= lists - grid_bytes


def test_a_restart_may_change_the_neighbour_search(repo, tmp_path):
    """How the neighbours are found is free on a restart, as the backend is: the same physics."""
    from pysphysics.io.checkpoint import check_same_case

    rows = load_case(repo / "cases" / "dambreak_2d.toml", ["resolution.dx=0.05"]).to_dict()
    lists = load_case(repo / "cases" / "dambreak_2d.toml",
                      ["resolution.dx=0.05", LISTS, "run.verlet_list.skin=0.3"]).to_dict()
    check_same_case(lists, rows, tmp_path)
    check_same_case(rows, lists, tmp_path)

"""The cell-linked list against brute force, and the random particle sets the pair-loop and filter
tests share."""

import numpy as np
import pytest

from pysphysics.eos import tait_b, update_pressure_terms
from pysphysics.jit import Specialised
from pysphysics.neighbours import CellList, count_neighbours, counting_sort_block
from pysphysics.particles import ParticleSet



def pressure_state(ps, rho0=1000.0, c0=20.0, gamma=7.0):
    """(p, p/rho^2, c) of every particle from the Tait law."""
    n = ps.n
    p, pr2, c = np.zeros(n), np.zeros(n), np.zeros(n)
    update_pressure_terms(ps.rho, rho0, tait_b(rho0, c0, gamma), gamma, c0, p, pr2, c)
    return p, pr2, c


def random_set(dim, nf, nb, seed, box=1.0):
    rng = np.random.default_rng(seed)
    fluid = rng.uniform(0, box, size=(nf, dim))
    wall = rng.uniform(-0.1, box + 0.1, size=(nb, dim))
    ps = ParticleSet.from_blocks(fluid, wall, 1000.0 + rng.normal(0, 5, nf),
                                 1000.0 + np.abs(rng.normal(0, 5, nb)), 0.01)
    ps.vel[:] = rng.normal(0, 0.5, size=ps.vel.shape)
    ps.vel[:, nf:] = 0.0
    return ps


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("cells_per_support", [1, 2])
def test_cell_search_equals_brute_force(dim, cells_per_support):
    ps = random_set(dim, 400, 150, seed=dim)
    radius = 0.13
    # The grid is smaller than the particle cloud: clamped particles must still be found.
    cells = CellList(np.full(dim, 0.05), np.full(dim, 0.9), radius, cells_per_support)
    before = {int(pid): ps.pos[:, k].copy() for k, pid in enumerate(ps.pid)}
    cells.sort(ps, fluid=True, boundary=True)
    for k, pid in enumerate(ps.pid):  # the permutation moved every array together
        np.testing.assert_array_equal(ps.pos[:, k], before[int(pid)])
    assert np.all(ps.kind[: ps.n_fluid] == 0) and np.all(ps.kind[ps.n_fluid:] == 1)
    counts = np.zeros(ps.n, dtype=np.int64)
    Specialised(count_neighbours, dim)(ps.pos, cells.cell, cells.ncell, cells.reach,
                                       cells.fluid_start, cells.boundary_start, ps.n_fluid, radius,
                                       True, counts)
    d2 = np.sum((ps.pos[:, :, None] - ps.pos[:, None, :]) ** 2, axis=0)
    brute = (d2 < radius**2).sum(axis=1) - 1
    np.testing.assert_array_equal(counts, brute)
    assert brute.mean() > 3  # the test exercises real neighbourhoods


def _sort_block(ps, cells, lo, hi):
    order = np.empty(hi - lo, dtype=np.int64)
    start = np.zeros(cells.ncells + 1, dtype=np.int64)
    cell = np.zeros(ps.n, dtype=np.int64)
    identity = counting_sort_block(ps.pos, lo, hi, cells.origin, cells.inv_cell, cells.ncell,
                                   cell, start, order, np.zeros(cells.ncells, dtype=np.int64))
    return identity, order


def test_a_block_sorted_already_is_left_as_it_is():
    """The sort skips the permutation of a block in cell order (static walls, a fluid block
    that only lost particles), and only then."""
    ps = random_set(3, 300, 120, seed=5)
    cells = CellList(np.zeros(3), np.ones(3), 0.13, 2)
    cells.sort(ps, fluid=True, boundary=True)
    for lo, hi in ((0, ps.n_fluid), (ps.n_fluid, ps.n)):
        identity, order = _sort_block(ps, cells, lo, hi)
        assert identity and np.array_equal(order, np.arange(hi - lo))
    before = {k: a.copy() for k, a in ps.state_arrays().items()}
    cells.sort(ps, fluid=True, boundary=True)
    for k, a in ps.state_arrays().items():
        np.testing.assert_array_equal(a, before[k])
    # one fluid particle moved into another cell: the block is permuted again
    ps.pos[:, 0] = ps.pos[:, ps.n_fluid - 1]
    identity, order = _sort_block(ps, cells, 0, ps.n_fluid)
    assert not identity and not np.array_equal(order, np.arange(ps.n_fluid))
    pid0 = ps.pid[0]
    cells.sort(ps, fluid=True)
    assert ps.pid[0] != pid0

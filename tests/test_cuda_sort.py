"""The device cell sort (:mod:`pysphysics.backends.cuda_sort`) against the CPU's ``CellList.sort``:
the same cells, the same start arrays and the same permutation of every array, exactly. Runs in
numba's CUDA simulator (``conftest.py``), or on a GPU with ``PYSPHYSICS_TEST_DEVICE=1``."""

import itertools

import numpy as np
import pytest
from numba import cuda

from pysphysics.backends import cuda_sort
from pysphysics.backends.cuda_sort import DeviceCellSort
from pysphysics.neighbours import CellList
from pysphysics.particles import ParticleSet


def particle_set(dim, nf, nb, seed, box=1.0):
    """A fluid and a wall block, some particles outside the box (clamped into the border cells),
    a few exactly on cell faces, and extras of every dtype the sort permutes."""
    rng = np.random.default_rng(seed)
    fluid = rng.uniform(-0.15 * box, 1.15 * box, size=(nf, dim))
    fluid[:10] = np.round(fluid[:10] * 10) / 10  # on the faces of cells of side 0.1 and 0.2
    wall = rng.uniform(-0.25 * box, 1.25 * box, size=(nb, dim))
    ps = ParticleSet.from_blocks(fluid, wall, 1000.0 + rng.normal(0, 5, nf),
                                 1000.0 + np.abs(rng.normal(0, 5, nb)), 0.01)
    n = ps.n
    ps.vel[:] = rng.normal(0, 0.5, size=ps.vel.shape)
    ps.mass[:] = rng.uniform(0.9, 1.1, n)
    ps.pid[:] = rng.permutation(n)  # ids that are not the slots
    ps.extras["vel_prev"] = rng.normal(size=(dim, n))
    ps.extras["rho_32"] = rng.normal(size=n).astype(np.float32)
    ps.extras["motion_id"] = rng.integers(-1, 1000, n)
    ps.extras["tag_32"] = rng.integers(-(2**31), 2**31 - 1, n, dtype=np.int32)
    ps.extras["flag"] = rng.integers(0, 256, n, dtype=np.uint8)
    return ps


class Twin:
    """Device arrays of a particle set, in the order of ``vector_arrays() + scalar_arrays()``
    (``pos`` first), as a device backend holds them."""

    def __init__(self, ps):
        self.ps = ps
        self.vectors = [cuda.to_device(a) for a in ps.vector_arrays()]
        self.scalars = [cuda.to_device(a) for a in ps.scalar_arrays()]

    def sort(self, dev, **blocks):
        dev.sort(self.vectors[0], self.vectors, self.scalars, self.ps.n_fluid, **blocks)

    def to_host(self):
        host = self.ps.vector_arrays() + self.ps.scalar_arrays()
        for d, h in zip(self.vectors + self.scalars, host):
            d.copy_to_host(h)


def assert_same(cpu, cells, twin, dev):
    host = cpu.vector_arrays() + cpu.scalar_arrays()
    device = twin.vectors + twin.scalars
    assert len(host) == len(device) == 10
    for h, d in zip(host, device):
        got = d.copy_to_host()
        assert got.dtype == h.dtype
        np.testing.assert_array_equal(got, h)
    np.testing.assert_array_equal(dev.cell.copy_to_host(), cells.cell)
    np.testing.assert_array_equal(dev.fluid_start.copy_to_host(), cells.fluid_start)
    np.testing.assert_array_equal(dev.boundary_start.copy_to_host(), cells.boundary_start)


def copy_set(ps):
    out = ParticleSet(ps.pos.copy(), ps.vel.copy(), ps.rho.copy(), ps.mass.copy(), ps.kind.copy(),
                      ps.pid.copy(), ps.n_fluid, {k: v.copy() for k, v in ps.extras.items()})
    return out


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("reach", [1, 2])
def test_device_sort_equals_cpu_sort(dim, reach):
    support = 0.2 if dim == 2 else 0.4
    cpu = particle_set(dim, 240, 120, seed=10 * dim + reach)
    cells = CellList(np.zeros(dim), np.ones(dim), support, reach)
    dev = DeviceCellSort(cells)
    twin = Twin(copy_set(cpu))

    cells.sort(cpu, fluid=True, boundary=True)
    twin.sort(dev, fluid=True, boundary=True)
    assert_same(cpu, cells, twin, dev)
    counts = np.diff(cells.fluid_start)
    assert counts.max() >= 4 and np.sum(counts > 1) > 5  # several particles per cell: order matters

    # The fluid moves, the walls stay: a fluid-only sort leaves the wall block as it was.
    rng = np.random.default_rng(dim)
    twin.to_host()
    step = rng.normal(0, 0.05, size=(dim, cpu.n_fluid))
    cpu.pos[:, : cpu.n_fluid] += step
    twin.ps.pos[:, : cpu.n_fluid] += step
    twin.vectors[0].copy_to_device(twin.ps.pos)
    cells.sort(cpu, fluid=True, boundary=False)
    twin.sort(dev, fluid=True, boundary=False)
    assert_same(cpu, cells, twin, dev)

    # The walls move too, then fluid particles are dropped: the count changes, so both sorts also
    # sort the (now unsorted) wall block though only the fluid is asked for.
    twin.to_host()
    step = rng.normal(0, 0.1, size=(dim, cpu.n))
    dropped = np.arange(0, cpu.n_fluid, 7)
    for ps in (cpu, twin.ps):
        ps.pos += step
        ps.drop_fluid(dropped)
    twin = Twin(twin.ps)  # new device arrays, as after the backend's to_device
    wall_start = cells.boundary_start.copy()
    cells.sort(cpu, fluid=True, boundary=False)
    twin.sort(dev, fluid=True, boundary=False)
    assert not np.array_equal(cells.boundary_start, wall_start)
    assert dev.cell.shape == (cpu.n,)
    assert_same(cpu, cells, twin, dev)


def test_many_cells_and_far_particles():
    """A grid of 1600 cells (several scan tiles in the simulator), and positions whose cell index
    does not fit an int64 (NaN, inf, 1e300), which both sorts put in cell 0 of that axis."""
    cpu = particle_set(2, 200, 100, seed=5)
    cpu.pos[0, 3], cpu.pos[1, 4], cpu.pos[0, 5], cpu.pos[1, 6] = np.nan, np.inf, -np.inf, 1e300
    cpu.pos[:, 250] = [-1e300, np.nan]
    cells = CellList(np.zeros(2), np.ones(2), 0.05, 2)
    assert cells.ncells == 1600
    dev = DeviceCellSort(cells)
    twin = Twin(copy_set(cpu))
    cells.sort(cpu, fluid=True, boundary=True)
    twin.sort(dev, fluid=True, boundary=True)
    assert_same(cpu, cells, twin, dev)


def test_empty_blocks():
    """All fluid, then all walls: the empty block's starts are all its end."""
    for n_fluid in (150, 0):
        cpu = particle_set(3, 150, 0, seed=3)
        cpu.n_fluid = n_fluid
        cells = CellList(np.zeros(3), np.ones(3), 0.4, 1)
        dev = DeviceCellSort(cells)
        twin = Twin(copy_set(cpu))
        cells.sort(cpu, fluid=True, boundary=True)
        twin.sort(dev, fluid=True, boundary=True)
        assert_same(cpu, cells, twin, dev)
        empty = cells.boundary_start if n_fluid else cells.fluid_start
        assert np.all(empty == n_fluid)


@pytest.mark.skipif(not cuda_sort.SIMULATED, reason="the simulator's atomics arrive out of order")
def test_order_of_the_atomics_is_repaired(monkeypatch):
    """Without the per-cell ordering the sort differs from the CPU's: the tests above see it."""
    cpu = particle_set(2, 240, 0, seed=1)
    cells = CellList(np.zeros(2), np.ones(2), 0.2, 1)
    dev = DeviceCellSort(cells)
    twin = Twin(copy_set(cpu))

    class Skipped:
        def __getitem__(self, launch):
            return lambda *args: None

    monkeypatch.setattr(cuda_sort, "_order_cells", Skipped())
    twin.sort(dev, fluid=True)
    cells.sort(cpu, fluid=True)
    np.testing.assert_array_equal(dev.cell.copy_to_host(), cells.cell)
    assert not np.array_equal(twin.scalars[2].copy_to_host(), cpu.pid)


@pytest.mark.parametrize("n", [1, 2, cuda_sort.SCAN_TILE - 1, cuda_sort.SCAN_TILE,
                               cuda_sort.SCAN_TILE + 1, 5 * cuda_sort.SCAN_TILE + 3])
def test_exclusive_scan(n):
    rng = np.random.default_rng(n)
    counts = rng.integers(0, 9, n)
    src = cuda.to_device(counts)
    dst = cuda.device_array(n, dtype=np.int64)
    dev = DeviceCellSort.__new__(DeviceCellSort)  # only the scan's scratch
    dev.stream = 0
    dev._tile_sums = [cuda.device_array(t, dtype=np.int64) for t in cuda_sort._scan_levels(n)]
    dev._exclusive_scan(src, n, 17, dst)
    np.testing.assert_array_equal(dst.copy_to_host(), 17 + np.cumsum(counts) - counts)
    dev._exclusive_scan(src, n, 0, src)  # in place
    np.testing.assert_array_equal(src.copy_to_host(), np.cumsum(counts) - counts)


def test_order_cells_sorts_each_segment():
    rng = np.random.default_rng(0)
    sizes = rng.integers(0, 12, 40)
    start = np.concatenate([[0], np.cumsum(sizes)])
    order = rng.permutation(start[-1])  # segments of arbitrary source indices, in no order
    expected = np.concatenate([np.sort(order[a:b]) for a, b in itertools.pairwise(start)])
    d_order = cuda.to_device(order)
    cuda_sort._order_cells[cuda_sort.launch(40)](cuda.to_device(start), 40, d_order)
    np.testing.assert_array_equal(d_order.copy_to_host(), expected)


def test_no_particle_data_through_the_host(monkeypatch):
    cpu = particle_set(2, 100, 50, seed=2)
    cells = CellList(np.zeros(2), np.ones(2), 0.2, 2)
    dev = DeviceCellSort(cells)
    twin = Twin(copy_set(cpu))

    def refuse(*args, **kwargs):
        raise AssertionError("host transfer during the sort")

    monkeypatch.setattr(type(twin.scalars[0]), "copy_to_host", refuse)
    monkeypatch.setattr(cuda, "to_device", refuse)
    twin.sort(dev, fluid=True, boundary=True)
    monkeypatch.undo()
    cells.sort(cpu, fluid=True, boundary=True)
    assert_same(cpu, cells, twin, dev)


def test_shapes_are_checked():
    cells = CellList(np.zeros(2), np.ones(2), 0.2, 2)
    dev = DeviceCellSort(cells)
    pos = cuda.to_device(np.zeros((2, 10)))
    with pytest.raises(ValueError, match="scalar"):
        dev.sort(pos, [pos], [cuda.to_device(np.zeros(9))], 5)
    with pytest.raises(ValueError, match="vector"):
        dev.sort(pos, [pos, cuda.to_device(np.zeros((2, 9)))], [], 5)
    with pytest.raises(ValueError, match="components"):
        dev.sort(cuda.to_device(np.zeros((3, 10))), [], [], 5)
    with pytest.raises(ValueError, match="n_fluid"):
        dev.sort(pos, [pos], [], 11)


def test_ptx_signatures_list_every_kernel():
    """Each kernel of the module has its PTX signature (device functions are compiled with the
    kernels that call them); the types are those of the arrays the sort launches them with."""
    kernels = {name for name, obj in vars(cuda_sort).items()
               if hasattr(obj, "py_func") and obj.py_func.__module__ == cuda_sort.__name__}
    for dim in (2, 3):
        sigs = cuda_sort.ptx_signatures(dim)
        assert {fn.__name__ for fn, _ in sigs} == kernels
        gathered = {(fn.__name__, str(args[0].dtype)) for fn, args in sigs
                    if fn.__name__.startswith("_gather")}
        assert {("_gather_scalar", np.dtype(t).name) for t in cuda_sort.SCALAR_DTYPES} <= gathered

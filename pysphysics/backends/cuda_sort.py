"""The cell sort of :mod:`pysphysics.neighbours` on the device (numba-cuda), for the CUDA backend.

:class:`DeviceCellSort` gives the same result as :meth:`pysphysics.neighbours.CellList.sort`, slot
for slot: the same cell per sorted slot, the same ``fluid_start``/``boundary_start`` and the same
permutation of every array. The CPU counting sort is stable (the particles of one cell keep their
previous relative order), so the device sort is stable and deterministic too. Per block, in one
stream and with no particle data on the host:

1. ``_count_cells``: the cell of each particle (the CPU's ``neighbours._cell_of``, compiled for
   the device), kept in ``key``, and the histogram of the cells
   (atomic adds: integer sums, so their order does not matter);
2. ``_scan_tiles`` / ``_add_tile_offsets``: the exclusive scan of the histogram into ``start``
   (plus the block's first index), a tiled multi-block scan: each block scans a tile of
   ``SCAN_TILE`` counts in shared memory, the tiles' totals are scanned the same way (recursively:
   three levels cover 1e9 cells) and added back. The histogram has ``ncells + 1`` entries, the
   last always 0, so the scan also writes ``start[ncells]`` = block end;
3. ``_scatter``: each particle takes a slot of its cell's segment by an atomic decrement of the
   cell's count and records its source index there (``order``) and the cell (``cell``). The slots
   of one cell are then in the order the atomics arrived, which is arbitrary;
4. ``_order_cells``: one thread per cell sorts its segment of ``order`` by source index, which
   restores the CPU's order (increasing source index within a cell). The atomics arrive mostly in
   thread order, so the segments are nearly sorted and the insertion sort is nearly linear;
5. ``_gather_scalar`` / ``_gather_vector``: every array, through ``order``, into a scratch buffer
   of its dtype and shape, then copied back into the block by a device-to-device copy (the
   backend's twins keep their identity, so no swap). Writes are coalesced; the reads follow the
   permutation, which is mostly local after the first sort (particles move little between sorts).

All kernels are generic over the arrays' dtypes (numba-cuda compiles one version per signature);
:func:`ptx_signatures` lists the signatures the backend uses, for the PTX check. Their loops stride
over the grid, so the simulator (one Python thread per GPU thread) runs them on a few threads and
smaller scan tiles: the same code, another launch configuration (:data:`SIMULATED`).

Cost: per block about 6 + (number of arrays) launches and one device-to-device copy per array row;
the device work is a few passes over the particles and the cells. A cell that holds many particles
(the border cells when many escaped and are clamped) is ordered by one thread, in time linear in
its size when the atomics arrived nearly in order and quadratic at worst.
"""

from __future__ import annotations

import numba
import numpy as np
from numba import cuda, types

from ..neighbours import CellGrid, _cell_of
from .cuda_kernels import SIMULATED, native
from .cuda_kernels import launch as _launch

#: threads per block of the kernels over particles or cells; their loops stride over the grid, so
#: a grid smaller than the work is correct, which lets the simulator run two blocks of 4 threads
#: (:data:`pysphysics.backends.cuda_kernels.MAX_BLOCKS`)
THREADS = 4 if SIMULATED else 256
#: threads per block of the scan, and the entries each scans serially (in the simulator few
#: threads with long serial runs, whose barriers cost the most)
SCAN_THREADS = 4 if SIMULATED else 256
SCAN_ITEMS = 64 if SIMULATED else 4
#: entries of the histogram one block scans per pass (1024 on a device; 256 in the simulator)
SCAN_TILE = SCAN_THREADS * SCAN_ITEMS
#: dtypes of the per-particle scalars the sort permutes (and :func:`ptx_signatures` lists)
SCALAR_DTYPES = (np.float64, np.float32, np.int64, np.int32, np.uint8)
#: dtypes of the per-particle vectors (dim, n)
VECTOR_DTYPES = (np.float64, np.float32)


def launch(count: int, threads: int = THREADS) -> tuple[int, int]:
    """:func:`pysphysics.backends.cuda_kernels.launch` with this module's threads per block."""
    return _launch(count, threads)


# --- kernels -------------------------------------------------------------------------------------
# Every kernel strides over its entries (grid-stride loops): on a device the grid covers them and
# each thread does one, in the simulator a small grid does them all.


@cuda.jit
def _fill(a, value):
    """``a[:] = value``."""
    for i in range(cuda.grid(1), a.size, cuda.gridsize(1)):
        a[i] = value


@cuda.jit
def _count_cells(pos, lo, hi, origin, inv_cell, ncell, key, count):
    """Cell of each particle ``lo <= k < hi`` into ``key[k]`` (the CPU's cells, see
    :func:`pysphysics.neighbours._cell_of`, the same function), and ``count[c] += 1`` per
    particle of cell ``c``."""
    pos, origin, ncell = native(pos), native(origin), native(ncell)
    for k in range(lo + cuda.grid(1), hi, cuda.gridsize(1)):
        c = _cell_of(pos, k, origin, inv_cell, ncell, pos.shape[0])
        key[k] = c
        cuda.atomic.add(count, c, 1)


@cuda.jit
def _scan_tiles(src, n, base, dst, tile_sums):
    """Exclusive scan, plus ``base``, of each tile of ``SCAN_TILE`` consecutive entries of
    ``src[:n]`` into ``dst`` (which may be ``src``: a tile is read whole before it is written), and
    the total of tile ``b`` into ``tile_sums[b]``. Block ``k`` scans tiles ``k, k + blocks, ...``.

    Loads and stores go through shared memory so that the global accesses are coalesced; each
    thread scans ``SCAN_ITEMS`` consecutive entries serially, then the threads' totals are scanned
    by Hillis-Steele steps (log2 ``SCAN_THREADS`` barriers instead of one per entry)."""
    tile = cuda.shared.array(SCAN_TILE, types.int64)
    part = cuda.shared.array(SCAN_THREADS, types.int64)
    t = cuda.threadIdx.x
    ntiles = (n + SCAN_TILE - 1) // SCAN_TILE
    for b in range(cuda.blockIdx.x, ntiles, cuda.gridDim.x):  # the same trips for the whole block
        first = b * SCAN_TILE
        for r in range(SCAN_ITEMS):
            i = first + r * SCAN_THREADS + t
            v = 0
            if i < n:
                v = src[i]
            tile[r * SCAN_THREADS + t] = v
        cuda.syncthreads()
        acc = 0
        for r in range(SCAN_ITEMS):
            v = tile[t * SCAN_ITEMS + r]
            tile[t * SCAN_ITEMS + r] = acc
            acc += v
        part[t] = acc
        cuda.syncthreads()
        step = 1
        while step < SCAN_THREADS:
            v = 0
            if t >= step:
                v = part[t - step]
            cuda.syncthreads()  # every read of this step before any write
            part[t] += v
            cuda.syncthreads()
            step *= 2
        offset = part[t] - acc + base
        for r in range(SCAN_ITEMS):
            tile[t * SCAN_ITEMS + r] += offset
        cuda.syncthreads()
        for r in range(SCAN_ITEMS):
            i = first + r * SCAN_THREADS + t
            if i < n:
                dst[i] = tile[r * SCAN_THREADS + t]
        if t == SCAN_THREADS - 1:
            tile_sums[b] = part[t]
        # no barrier before the next tile: until its first barrier a thread writes only the
        # entries it alone has read since the last one


@cuda.jit
def _add_tile_offsets(dst, n, offsets):
    """``dst[i] += offsets[b]`` for the entries ``i < n`` of tile ``b`` (the scanned totals of the
    tiles before it), the tiles dealt to the blocks as in :func:`_scan_tiles`."""
    ntiles = (n + SCAN_TILE - 1) // SCAN_TILE
    for b in range(cuda.blockIdx.x, ntiles, cuda.gridDim.x):
        add = offsets[b]
        for r in range(SCAN_ITEMS):
            i = b * SCAN_TILE + r * SCAN_THREADS + cuda.threadIdx.x
            if i < n:
                dst[i] += add


@cuda.jit
def _scatter(key, lo, hi, start, count, order, cell):
    """Slot of each particle ``lo <= k < hi`` in its cell's segment: ``order[slot] = k``,
    ``cell[slot] = c``.

    The atomic decrement returns ``count[c]`` before it, from the cell's size down to 1, so
    ``start[c+1] - old`` hands out the segment's slots upwards in the order the atomics arrive
    (mostly thread order, which keeps :func:`_order_cells` cheap), and leaves ``count`` zero."""
    for k in range(lo + cuda.grid(1), hi, cuda.gridsize(1)):
        c = key[k]
        slot = start[c + 1] - cuda.atomic.sub(count, c, 1)
        order[slot] = k
        cell[slot] = c


@cuda.jit
def _order_cells(start, ncells, order):
    """Insertion sort of each cell's segment ``order[start[c]:start[c+1]]`` by source index, one
    thread per cell: the order of the atomics of :func:`_scatter` is arbitrary, the CPU's counting
    sort keeps increasing source indices within a cell (it is stable)."""
    for c in range(cuda.grid(1), ncells, cuda.gridsize(1)):
        s0 = start[c]
        s1 = start[c + 1]
        for s in range(s0 + 1, s1):
            v = order[s]
            j = s - 1
            while j >= s0 and order[j] > v:
                order[j + 1] = order[j]
                j -= 1
            order[j + 1] = v


@cuda.jit
def _gather_scalar(a, order, lo, hi, buf):
    """``buf[s] = a[order[s]]`` for the slots ``lo <= s < hi`` (coalesced writes)."""
    for s in range(lo + cuda.grid(1), hi, cuda.gridsize(1)):
        buf[s] = a[order[s]]


@cuda.jit
def _gather_vector(a, order, lo, hi, buf):
    """``buf[:, s] = a[:, order[s]]`` for ``lo <= s < hi``: all components in one thread (the
    source index read once), each component's writes coalesced."""
    for s in range(lo + cuda.grid(1), hi, cuda.gridsize(1)):
        j = order[s]
        for d in range(a.shape[0]):
            buf[d, s] = a[d, j]


def ptx_signatures(dim: int) -> list:
    """``(python_function, argument_types)`` of every kernel of this module, with the types the
    sort launches them with (C-contiguous device arrays; ``dim`` is a run-time size, so the types
    are the same in 2D and 3D), for ``numba.cuda.compile_ptx(fn, argtypes, cc=(9, 0))``."""
    if dim not in (2, 3):
        raise ValueError(f"dim must be 2 or 3, not {dim}")
    i64, f64 = types.int64, types.float64
    i64v = types.Array(i64, 1, "C")
    f64m = types.Array(f64, 2, "C")
    sigs = [
        (_fill, (i64v, i64)),
        (_count_cells, (f64m, i64, i64, types.Array(f64, 1, "C"), f64, i64v, i64v, i64v)),
        (_scan_tiles, (i64v, i64, i64, i64v, i64v)),
        (_add_tile_offsets, (i64v, i64, i64v)),
        (_scatter, (i64v, i64, i64, i64v, i64v, i64v, i64v)),
        (_order_cells, (i64v, i64, i64v)),
    ]
    for dt in SCALAR_DTYPES:
        a = types.Array(numba.from_dtype(np.dtype(dt)), 1, "C")
        sigs.append((_gather_scalar, (a, i64v, i64, i64, a)))
    for dt in VECTOR_DTYPES:
        a = types.Array(numba.from_dtype(np.dtype(dt)), 2, "C")
        sigs.append((_gather_vector, (a, i64v, i64, i64, a)))
    return [(kernel.py_func, sig) for kernel, sig in sigs]


# --- the sort ------------------------------------------------------------------------------------


def _scan_levels(count: int) -> list[int]:
    """Tiles of each level of the scan of ``count`` entries (the last level is one tile)."""
    levels = []
    while True:
        tiles = (count + SCAN_TILE - 1) // SCAN_TILE
        levels.append(tiles)
        if tiles == 1:
            return levels
        count = tiles


class DeviceCellSort:
    """The device twin of a :class:`pysphysics.neighbours.CellList`'s sort (module docstring).

    Takes the grid of ``cells`` (origin, cell size, cells per axis, reach), uploaded once. Holds
    the sort's results as device arrays with the CPU's meaning: ``cell`` (n,) int64, the cell of
    each sorted slot; ``fluid_start``, ``boundary_start`` (ncells + 1,) int64, the global index of
    the first particle of each cell in each block, ``start[ncells]`` = the block's end.
    """

    def __init__(self, cells, stream=0):
        self.stream = stream  # every launch and copy of a sort, in order (0: the default stream)
        self.dim = int(cells.dim)
        self.reach = int(cells.reach)
        self.ncells = int(cells.ncells)
        self.inv_cell = float(cells.inv_cell)
        self.origin = cuda.to_device(np.ascontiguousarray(cells.origin, dtype=np.float64))
        self.ncell = cuda.to_device(np.ascontiguousarray(cells.ncell, dtype=np.int64))
        self.fluid_start = cuda.to_device(np.zeros(self.ncells + 1, dtype=np.int64))
        self.boundary_start = cuda.to_device(np.zeros(self.ncells + 1, dtype=np.int64))
        # ncells + 1 entries, the last never counted: its exclusive scan is the block's end
        self._count = cuda.to_device(np.zeros(self.ncells + 1, dtype=np.int64))
        self._tile_sums = [cuda.device_array(t, dtype=np.int64)
                           for t in _scan_levels(self.ncells + 1)]
        self.cell = cuda.device_array(0, dtype=np.int64)
        self._key = self._order = self.cell
        self._buffers = {}  # (dtype, shape) -> scratch of the gathers

    @property
    def n(self) -> int:
        """Particles of the present sort (the size of ``cell``)."""
        return self.cell.shape[0]

    def grid(self) -> CellGrid:
        """The device arrays a gather reads (as :meth:`CellList.grid`; ``cell`` is replaced when
        the particle count changes, so take this after :meth:`sort`)."""
        return CellGrid(self.cell, self.ncell, self.reach, self.fluid_start, self.boundary_start)

    def _buffer(self, a):
        key = (a.dtype.str, a.shape)
        buf = self._buffers.get(key)
        if buf is None:
            buf = self._buffers[key] = cuda.device_array(a.shape, dtype=a.dtype)
        return buf

    def _resize(self, n: int) -> None:
        self.cell = cuda.device_array(n, dtype=np.int64)
        self._key = cuda.device_array(n, dtype=np.int64)
        self._order = cuda.device_array(n, dtype=np.int64)
        self._buffers = {}

    def _exclusive_scan(self, src, n: int, base: int, dst, level: int = 0) -> None:
        """``dst[i] = base + sum(src[:i])`` for ``i < n`` (``dst`` may be ``src``)."""
        sums = self._tile_sums[level]
        blocks, _ = launch(n, SCAN_TILE)
        _scan_tiles[blocks, SCAN_THREADS, self.stream](src, n, base, dst, sums)
        tiles = (n + SCAN_TILE - 1) // SCAN_TILE
        if tiles > 1:
            self._exclusive_scan(sums, tiles, 0, sums, level + 1)
            _add_tile_offsets[blocks, SCAN_THREADS, self.stream](dst, n, sums)

    def sort(self, pos, vectors, scalars, n_fluid: int, fluid: bool = True,
             boundary: bool = False) -> None:
        """Sort the fluid block ``[0, n_fluid)`` and/or the boundary block ``[n_fluid, n)`` by
        cell, permuting every array of ``vectors`` ((dim, n) device arrays, ``pos`` among them)
        and ``scalars`` ((n,) device arrays) within its block, on the device. When ``n`` differs
        from the previous sort's, the boundary block is sorted too (as on the CPU).

        The arrays must be C-contiguous (the backend's twins are). Returns once the work is queued
        on :attr:`stream`: later work on that stream sees the sorted arrays."""
        dim, n = pos.shape
        if dim != self.dim:
            raise ValueError(f"pos has {dim} components, the grid {self.dim}")
        for a in vectors:
            if a.shape != (dim, n):
                raise ValueError(f"a vector array has shape {a.shape}, expected {(dim, n)}")
        for a in scalars:
            if a.shape != (n,):
                raise ValueError(f"a scalar array has shape {a.shape}, expected {(n,)}")
        n_fluid = int(n_fluid)
        if not 0 <= n_fluid <= n:
            raise ValueError(f"n_fluid = {n_fluid} outside 0..{n}")
        if self.n != n:
            self._resize(n)
            boundary = True
        blocks = []
        if fluid:
            blocks.append((0, n_fluid, self.fluid_start))
        if boundary:
            blocks.append((n_fluid, n, self.boundary_start))
        count, order, st = self._count, self._order, self.stream
        for lo, hi, start in blocks:
            m = hi - lo
            # zero again although the scatter leaves it zero: an interrupted sort must not poison
            # the next one, and it is one short launch
            _fill[launch(count.size) + (st,)](count, 0)
            if m:
                _count_cells[launch(m) + (st,)](pos, lo, hi, self.origin, self.inv_cell,
                                                self.ncell, self._key, count)
            self._exclusive_scan(count, count.size, lo, start)
            if not m:
                continue
            _scatter[launch(m) + (st,)](self._key, lo, hi, start, count, order, self.cell)
            _order_cells[launch(self.ncells) + (st,)](start, self.ncells, order)
            for a in vectors:
                buf = self._buffer(a)
                _gather_vector[launch(m) + (st,)](a, order, lo, hi, buf)
                for d in range(dim):  # rows of a C-contiguous (dim, n) array are contiguous
                    a[d, lo:hi].copy_to_device(buf[d, lo:hi], stream=st)
            for a in scalars:
                buf = self._buffer(a)
                _gather_scalar[launch(m) + (st,)](a, order, lo, hi, buf)
                a[lo:hi].copy_to_device(buf[lo:hi], stream=st)

"""Cell-linked list with particles sorted by cell (counting sort), as in DualSPHysics.

The domain is cut into cubic cells of side 2h/k (the kernel support over k = ``cells_per_support``,
1 or 2), numbered x fastest: ``c = cx + ncx (cy + ncy cz)`` (2D: ``c = cx + ncx cz``). Particles of
each block (fluid, boundary) are stored in cell order, so the neighbours of a particle in one row of
2k+1 adjacent cells (``cx-k..cx+k`` at fixed y, z) form ONE contiguous index range
``start[c_lo] .. start[c_hi + 1]``. The pair loop then runs 2k+1 (2D) or (2k+1)^2 (3D) long
streaming loops per particle, with no pair list and no atomics.

Particles outside the grid are clamped into the border cells. Clamping is monotone and never
increases the cell distance between two particles, so no neighbour is lost, only a little work is
wasted on far particles (which the guards of the solver report anyway).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import literally, njit, prange

from .jit import INLINE, PARALLEL, SERIAL


#: the magnitude from which a float's floor no longer fits an int64 (2^63)
_INT64_LIMIT = 2.0**63


@njit(**SERIAL)
def _cell_of(pos, i, origin, inv_cell, ncell, dim):
    """The cell of particle ``i`` (the module docstring's numbering), for every backend (the
    CUDA backend's sort calls it per particle). A coordinate whose cell index does not fit an
    int64 (NaN, inf, far away) goes to cell 0 of its axis: the float-to-int conversion is
    undefined there (x86 gives INT64_MIN, which the clamp took to 0; a GPU saturates)."""
    c = 0
    stride = 1
    for d in range(dim):
        t = (pos[d, i] - origin[d]) * inv_cell
        k = 0
        if abs(t) < _INT64_LIMIT:  # False for NaN
            k = int(math.floor(t))  # math.floor: np.floor has no CUDA lowering
        k = min(max(k, 0), ncell[d] - 1)
        c += k * stride
        stride *= ncell[d]
    return c


@njit(**INLINE)
def cell_coords(c, ncell, dim):
    """Integer coordinates ``(cx, cy, cz)`` of cell ``c`` (``cy = 0`` in 2D).

    Take them once per particle and pass them to :func:`row_range`: the integer divisions by the
    grid's run-time sizes cost tens of cycles each, and done per row they were measured to take
    40 % of the 3D pair loop (``benchmarks/NOTES.md``).
    """
    ncx = ncell[0]
    cx = c % ncx
    rest = c // ncx
    if dim == 2:
        return cx, 0, rest
    return cx, rest % ncell[1], rest // ncell[1]


@njit(**INLINE)
def row_range(cc, row, ncell, dim, start, reach):
    """Index range ``(j0, j1)`` of the particles in row ``row`` of the cells around the cell at
    coordinates ``cc`` (from :func:`cell_coords`).

    With ``w = 2 reach + 1`` cells per side (reach = cells per kernel support), a row is the cells
    ``cx-reach..cx+reach`` at one (y, z) offset: ``row`` runs over 0..w-1 in 2D (z offset
    ``row - reach``) and 0..w^2-1 in 3D (y offset ``row % w - reach``, z offset
    ``row // w - reach``). Rows outside the grid give an empty range.
    """
    cx, cy, cz = cc
    ncx = ncell[0]
    if dim == 2:
        oz = cz + row - reach
        if oz < 0 or oz >= ncell[1]:
            return 0, 0
        base = oz * ncx
    else:
        w = 2 * reach + 1
        oy = cy + row % w - reach
        oz = cz + row // w - reach
        if oy < 0 or oy >= ncell[1] or oz < 0 or oz >= ncell[2]:
            return 0, 0
        base = (oz * ncell[1] + oy) * ncx
    lo = base + max(cx - reach, 0)
    hi = base + min(cx + reach, ncx - 1)
    return start[lo], start[hi + 1]


@njit(**INLINE)
def fill_row_ranges(c, ncell, dim, start, reach, nrows, ranges):
    """The index ranges of one block (its first index per cell ``start``) in the ``nrows`` rows
    of cells around cell ``c`` into ``ranges`` (nrows or more, 2): what the particles of a cell
    share in a gather (:func:`row_range`)."""
    cc = cell_coords(c, ncell, dim)
    for row in range(nrows):
        ranges[row, 0], ranges[row, 1] = row_range(cc, row, ncell, dim, start, reach)


@njit(**INLINE)
def separation(pos, xi, yi, zi, j, dim):
    """r_ij = r_i - r_j and r_ij^2 in float64 for the passes over neighbours that read float64
    positions (``dy`` = 0 in 2D; ``yi`` is not read there): ``(dx, dy, dz, r2)``."""
    dx = xi - pos[0, j]
    dz = zi - pos[dim - 1, j]
    r2 = dx * dx + dz * dz
    dy = 0.0
    if dim == 3:
        dy = yi - pos[1, j]
        r2 += dy * dy
    return dx, dy, dz, r2


@njit(**INLINE)
def block_row_range(cc, row, nrows, ncell, dim, fluid_start, boundary_start, reach):
    """Index range ``(j0, j1)`` of row ``row`` of a gather over both blocks: rows ``0..nrows-1``
    are the fluid block's rows of cells around ``cc`` (:func:`row_range` with ``fluid_start``),
    rows ``nrows..2 nrows-1`` the wall block's, in the same order;
    ``nrows = (2 reach + 1)^(dim-1)``.

    The gather of a pass over particles is then one loop, and visits the neighbours in the order
    of the blocks-then-rows loops it replaces (so its sums round the same)::

        cc = cell_coords(cell[i], ncell, dim)
        for row in range(2 * nrows):  # nrows: the fluid block only
            j0, j1 = block_row_range(cc, row, nrows, ncell, dim, fluid_start, boundary_start, reach)
            for j in range(np.uint64(j0), np.uint64(j1)):
                ...

    For the cold passes (density filters, SPS velocity gradient, neighbour counting); the pair
    loop finds its ranges with it once per cell (the particles of a cell share them) and keeps
    two loops over them: its density diffusion differs between the blocks.
    """
    if row < nrows:
        return row_range(cc, row, ncell, dim, fluid_start, reach)
    return row_range(cc, row - nrows, ncell, dim, boundary_start, reach)


@njit(**SERIAL)
def _cells_of_block(pos, lo, m, origin, inv_cell, ncell, dim, out):
    """``out[k]`` = the cell of particle ``lo + k``, k < m (:func:`_cell_of`)."""
    for k in range(m):
        out[k] = _cell_of(pos, lo + k, origin, inv_cell, ncell, dim)


@njit(**SERIAL)
def counting_sort_block(pos, lo, hi, origin, inv_cell, ncell, cell, start, order, count):
    """Counting sort of particles ``lo..hi-1`` by cell.

    Writes ``order`` (block-relative source index for each sorted slot), ``start`` (global index of
    the first particle of each cell; ``start[ncells]`` = hi) and ``cell`` for the sorted slots;
    returns True when ``order`` is the identity (the block was sorted already: a static wall
    block, or a fluid block that only lost particles), so that the caller can skip the
    permutation.
    """
    dim = pos.shape[0]
    ncells = count.size
    count[:] = 0
    m = hi - lo
    tmp = np.empty(m, dtype=np.int64)
    # the cells first, in a loop of their own with the dimension a constant, then the counts:
    # the sort ran x2.2 faster so (SPHERIC 2's fluid block 0.36 -> 0.16 ms, the 2D dam break's
    # 0.115 -> 0.050 ms; which of the two gives it was not separated; benchmarks/NOTES.md)
    if dim == 3:
        _cells_of_block(pos, lo, m, origin, inv_cell, ncell, 3, tmp)
    else:
        _cells_of_block(pos, lo, m, origin, inv_cell, ncell, 2, tmp)
    for k in range(m):
        count[tmp[k]] += 1
    acc = lo
    for c in range(ncells):
        start[c] = acc
        acc += count[c]
        count[c] = start[c] - lo  # reuse as the insertion cursor (block-relative)
    start[ncells] = hi
    identity = True
    for k in range(m):
        c = tmp[k]
        slot = count[c]
        order[slot] = k
        cell[lo + slot] = c
        count[c] = slot + 1
        identity = identity and slot == k
    return identity


@njit(**SERIAL)
def permute_scalar(a, lo, order, buf):
    m = order.size
    for k in range(m):
        buf[k] = a[lo + order[k]]
    for k in range(m):
        a[lo + k] = buf[k]


@njit(**SERIAL)
def permute_vector(a, lo, order, buf):
    for d in range(a.shape[0]):
        permute_scalar(a[d], lo, order, buf)


class CellGrid(NamedTuple):
    """The arrays a gather reads to find neighbours (:meth:`CellList.grid`), one argument of the
    pair loop. ``reach`` cells per kernel support; ``fluid_start``/``boundary_start`` have
    ``ncells + 1`` entries, the first sorted index of each cell in each block."""

    cell: np.ndarray  # (n,) cell of each sorted particle
    ncell: np.ndarray  # (dim,) cells per axis
    reach: int
    fluid_start: np.ndarray
    boundary_start: np.ndarray


class CellList:
    """Cell grid over a fixed box and the per-block cell ranges of the sorted particles.

    Parameters
    ----------
    lower, upper : bounds of the box the particles are expected in (m); cells outside it are
        clamped, see module docstring.
    support : the search radius (m), the kernel support 2h.
    cells_per_support : 1 gives cells of side 2h searched 3 wide; 2 gives cells of side h searched
        5 wide, which visits (5h)^2 instead of (6h)^2 of candidates in 2D (x1.44 fewer; 3D x1.73).
    """

    def __init__(self, lower, upper, support: float, cells_per_support: int = 2):
        lower = np.asarray(lower, dtype=np.float64)
        upper = np.asarray(upper, dtype=np.float64)
        if support <= 0:
            raise ValueError("support must be positive")
        if cells_per_support not in (1, 2):
            raise ValueError("cells_per_support must be 1 or 2")
        self.dim = lower.size
        self.reach = int(cells_per_support)
        cell_size = support / self.reach
        self.cell_size = float(cell_size)
        self.origin = lower.copy()
        self.ncell = np.maximum(np.ceil((upper - lower) / cell_size).astype(np.int64), 1)
        self.ncells = int(np.prod(self.ncell))
        self.inv_cell = 1.0 / self.cell_size
        #: (dim,) the grid's centre (m): a float32 pair loop rounds positions relative to it
        self.centre = self.origin + 0.5 * self.ncell * self.cell_size
        self.fluid_start = np.zeros(self.ncells + 1, dtype=np.int64)
        self.boundary_start = np.zeros(self.ncells + 1, dtype=np.int64)
        self._count = np.zeros(self.ncells, dtype=np.int64)
        self.cell = np.zeros(0, dtype=np.int64)

    def grid(self) -> CellGrid:
        """The arrays of the present sort (``cell`` is replaced when the particle count changes,
        so take this after :meth:`sort`)."""
        return CellGrid(self.cell, self.ncell, self.reach, self.fluid_start, self.boundary_start)

    #: how far the step to come may move particles before its last rate evaluation (m), set by
    #: the simulation before each sort: the rows, sorted every step, do not read it
    lookahead = 0.0

    def invalidate(self):
        """The state was replaced (restore, dropped particles): nothing to forget, the rows are
        sorted every step (:class:`pysphysics.neighbour_lists.VerletCells` rebuilds)."""

    def lists(self):
        """The fluid particles' neighbour lists: None, the pair loop searches the rows of cells
        (:class:`pysphysics.neighbour_lists.VerletCells` keeps lists)."""
        return None

    def sort(self, particles, fluid=True, boundary=False):
        """Sort the fluid and/or boundary block of ``particles`` by cell, permuting every array."""
        n, nf = particles.n, particles.n_fluid
        if self.cell.size != n:
            self.cell = np.zeros(n, dtype=np.int64)
            boundary = True
        blocks = []
        if fluid:
            blocks.append((0, nf, self.fluid_start))
        if boundary:
            blocks.append((nf, n, self.boundary_start))
        for lo, hi, start in blocks:
            order = np.empty(hi - lo, dtype=np.int64)
            if counting_sort_block(particles.pos, lo, hi, self.origin, self.inv_cell, self.ncell,
                                   self.cell, start, order, self._count):
                continue  # sorted already: every array stays as it is
            buf = np.empty(hi - lo)
            ibuf = np.empty(hi - lo, dtype=np.int64)
            for a in particles.vector_arrays():
                permute_vector(a, lo, order, buf)
            for a in particles.scalar_arrays():
                permute_scalar(a, lo, order, ibuf if a.dtype == np.int64 else buf)


@njit(**PARALLEL)
def count_neighbours(dim, pos, cell, ncell, reach, fluid_start, boundary_start, n_fluid, radius,
                     walls_from_walls, counts):
    """Number of particles within ``radius`` found through the cell ranges (tests the search;
    counts the pairs a benchmark's rates evaluate). With ``walls_from_walls`` False, boundary
    particles look only at the fluid block, as in the pair loop."""
    dim = literally(dim)
    r2max = radius * radius
    nrows = (2 * reach + 1) ** (dim - 1)
    for i in prange(pos.shape[1]):
        k = 0
        nblocks = 2 if (i < n_fluid or walls_from_walls) else 1
        cc = cell_coords(cell[i], ncell, dim)
        for row in range(nblocks * nrows):
            j0, j1 = block_row_range(cc, row, nrows, ncell, dim, fluid_start, boundary_start, reach)
            for j in range(j0, j1):
                r2 = 0.0
                for d in range(dim):
                    r2 += (pos[d, i] - pos[d, j]) ** 2
                if r2 < r2max and j != i:
                    k += 1
        counts[i] = k

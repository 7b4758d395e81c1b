"""Verlet neighbour lists with a skin, made from the cell list (:mod:`pysphysics.neighbours`).

The pair loop over rows of cells visits every particle of the rows around a fluid particle; in 3D
with cells of side h about 27 % of those candidates are inside the kernel support 2h (in 2D about
half). A list of each fluid particle's candidates within the list radius ``r_l = 2h + s`` (the
skin ``s``), made from the rows at a rebuild and read until a pair may have come within 2h unseen,
holds 1.2-1.6x the pairs in support: the gather then runs over a short list of indices (Verlet
1967, Phys. Rev. 159, 98; the neighbour lists of LAMMPS and GROMACS, and of SPH codes such as
GPUSPH).

Between rebuilds the particles are **not re-sorted** (the lists hold indices), so the cell grid
is sized to the list radius: cells of side ``r_l / 2`` searched 5 wide. Two particles approach by
at most the sum of their displacements, so while

    max_i |r_i - r_i^build| + lookahead < s / 2

every pair within 2h is in the lists, and every other pass that searches the stale rows of cells
(the walls' continuity equation, the density filters, the SPS and gradient passes, the bodies'
loads, moving walls' mDBC ghosts) still finds all its neighbours within 2h. The static walls'
mDBC ghosts, which do not move, get lists of their own made from the same reference positions
(:class:`pysphysics.boundaries.mdbc.GhostLists`). ``lookahead`` is the distance
the step to come may add before its last rate evaluation (the simulation sets it: zero for the
integrators that evaluate at the positions just checked, the fastest particle's move over a step,
twice, for those that evaluate again after a half step). Walls count their displacement too
(paddles, moving tanks, floating bodies).

Lists are kept for the fluid particles only, in CSR form with one region per chunk of
:data:`pysphysics.jit.CHUNK` particles (each thread fills its chunks in one pass): fluid particle
``i``'s fluid neighbours are ``index[first[i]:split[i]]``, its wall neighbours
``index[split[i]:last[i]]``, each in the rows' order (the gather adds its pairs in the order the
rows would). A chunk's region is sized from its count at the previous build plus a margin; one that
overflows is counted exactly and the build made again.
"""

from __future__ import annotations

import math

import numpy as np
from numba import get_num_threads, literally, njit, prange

from .jit import CHUNK, PARALLEL, SERIAL, Specialised
from .neighbours import CellList, cell_coords, row_range
from .registry import Method, Parameter, Registry

#: spare room per chunk region beyond its last count: a fraction, and entries per particle
REGION_SLACK = 0.15
REGION_SPARE_PER_PARTICLE = 4


@njit(**PARALLEL)
def _fill_lists(dim, pos, n_fluid, cell, ncell, reach, fluid_start, boundary_start, radius2,
                region_start, first, split, last, index, needed, nthreads):
    """One pass over the fluid particles' rows of cells (both blocks): the candidates j with
    |r_ij|^2 < ``radius2`` (j != i) into chunk c's region ``index[region_start[c]:region_start[c
    + 1]]``, ``first/split/last`` per particle (module docstring). ``needed[c]``: the entries
    chunk c found (more than its region when it overflowed: its lists are then incomplete)."""
    dim = literally(dim)
    nrows = (2 * reach + 1) ** (dim - 1)
    nchunks = (n_fluid + CHUNK - 1) // CHUNK
    x = pos[0]
    y = pos[1]
    z = pos[dim - 1]
    for t in prange(nthreads):
        ranges = np.empty((2 * nrows, 2), dtype=np.int64)
        for chunk in range(t, nchunks, nthreads):
            lo = chunk * CHUNK
            hi = min(lo + CHUNK, n_fluid)
            k = region_start[chunk]
            end = region_start[chunk + 1]
            found = 0
            ranged_cell = -1
            for i in range(lo, hi):
                if cell[i] != ranged_cell:
                    ranged_cell = cell[i]
                    cc = cell_coords(ranged_cell, ncell, dim)
                    for r in range(nrows):
                        ranges[r, 0], ranges[r, 1] = row_range(cc, r, ncell, dim, fluid_start,
                                                                reach)
                        ranges[nrows + r, 0], ranges[nrows + r, 1] = row_range(
                            cc, r, ncell, dim, boundary_start, reach)
                xi = x[i]
                yi = y[i]
                zi = z[i]
                first[i] = k
                for r in range(2 * nrows):
                    if r == nrows:
                        split[i] = k
                    for j in range(ranges[r, 0], ranges[r, 1]):
                        dx = xi - x[j]
                        dz = zi - z[j]
                        r2 = dx * dx + dz * dz
                        if dim == 3:
                            dy = yi - y[j]
                            r2 += dy * dy
                        if r2 < radius2 and j != i:
                            if k < end:
                                index[k] = j
                            k += 1
                            found += 1
                last[i] = k
            needed[chunk] = found


@njit(**PARALLEL)
def largest_displacement(pos, ref):
    """max_i |r_i - ref_i| (m); 0 for no particles."""
    dim = pos.shape[0]
    largest = 0.0
    for i in prange(pos.shape[1]):
        d2 = 0.0
        for d in range(dim):
            e = pos[d, i] - ref[d, i]
            d2 += e * e
        largest = max(largest, d2)
    return math.sqrt(largest)


@njit(**SERIAL)
def _region_starts(needed, slack, spare, out):
    """``out[c]``: the first entry of chunk c's region, each sized ``needed[c] (1 + slack) +
    spare``; returns the total."""
    acc = 0
    for c in range(needed.size):
        out[c] = acc
        acc += int(needed[c] * (1.0 + slack)) + spare
    out[needed.size] = acc
    return acc


def fill_regions(fill, needed, region_start, index):
    """Fill lists kept in per-chunk regions of one index array: size the regions from
    ``needed`` (each chunk's entries at the last fill, see :func:`_region_starts`) into
    ``region_start``, grow ``index`` (int32) to hold them, call ``fill(index)`` (which writes
    ``needed`` anew), and fill once more, with regions sized from the exact counts, if a chunk
    overflowed. Returns the index array (the same one, or a larger one)."""
    for _ in range(2):
        total = _region_starts(needed, REGION_SLACK, REGION_SPARE_PER_PARTICLE * CHUNK,
                               region_start)
        if index.size < total:
            index = np.zeros(total, dtype=np.int32)
        fill(index)
        if np.all(needed <= np.diff(region_start)):
            return index
    raise RuntimeError("neighbour lists: a region overflowed twice")  # counts just made


class VerletCells(CellList):
    """A :class:`~pysphysics.neighbours.CellList` whose cells are sized to ``support + skin`` and
    sorted only when the fluid particles' neighbour lists are rebuilt (module docstring).

    :meth:`sort` is the simulation's per-step sort: it rebuilds (sorts both blocks that the call
    names, remembers the positions, builds the lists) when a particle may have moved half the skin
    since the last rebuild, when :meth:`invalidate` was called, or when the particle count
    changed; otherwise it leaves the order and the lists as they are. ``lookahead`` (m) is set by
    the simulation before each sort. Counts: ``rebuilds``, ``checks``.
    """

    def __init__(self, lower, upper, support: float, skin: float):
        if not skin > 0:
            raise ValueError("the neighbour lists' skin must be positive")
        super().__init__(lower, upper, support + skin, cells_per_support=2)
        self.support = float(support)
        self.skin = float(skin)
        self.radius = float(support + skin)
        self.lookahead = 0.0
        self.rebuilds = 0
        self.checks = 0
        self._stale = True
        self.reference = np.zeros((self.dim, 0))
        self.first = np.zeros(0, dtype=np.int64)
        self.split = np.zeros(0, dtype=np.int64)
        self.last = np.zeros(0, dtype=np.int64)
        self.index = np.zeros(0, dtype=np.int32)
        self._needed = np.zeros(0, dtype=np.int64)
        self._region_start = np.zeros(1, dtype=np.int64)
        # specialised once: through the dispatcher, literally() re-types every call (~0.15 s)
        self._fill_pass = Specialised(_fill_lists, self.dim)

    def invalidate(self):
        """Rebuild at the next :meth:`sort` (a checkpoint, a restored or changed state)."""
        self._stale = True

    def rebuild_due(self, particles) -> bool:
        """Whether the next sort must rebuild: a particle's displacement since the last rebuild
        plus ``lookahead`` reaches half the skin (module docstring)."""
        if self._stale or self.reference.shape != particles.pos.shape:
            return True
        moved = largest_displacement(particles.pos, self.reference)
        return moved + self.lookahead >= 0.5 * self.skin

    def sort(self, particles, fluid=True, boundary=False):
        """Rebuild when due (see the class docstring), sorting the fluid block and, when
        ``boundary``, the wall block (both when the particle count changed)."""
        self.checks += 1
        if not self.rebuild_due(particles):
            return
        super().sort(particles, fluid=fluid, boundary=boundary)  # both blocks on a new count
        if self.reference.shape != particles.pos.shape:
            self.reference = np.empty_like(particles.pos)
        np.copyto(self.reference, particles.pos)
        self._build(particles)
        self._stale = False
        self.rebuilds += 1

    def _build(self, particles):
        nf = particles.n_fluid
        nchunks = (nf + CHUNK - 1) // CHUNK
        if self.first.size != nf:
            self.first = np.zeros(nf, dtype=np.int64)
            self.split = np.zeros(nf, dtype=np.int64)
            self.last = np.zeros(nf, dtype=np.int64)
        if self._needed.size != nchunks:  # no counts yet: the first fill overflows and counts
            self._needed = np.zeros(nchunks, dtype=np.int64)
            self._region_start = np.zeros(nchunks + 1, dtype=np.int64)
        self.index = fill_regions(
            lambda index: self._fill_pass(
                particles.pos, nf, self.cell, self.ncell, self.reach, self.fluid_start,
                self.boundary_start, self.radius ** 2, self._region_start, self.first, self.split,
                self.last, index, self._needed, get_num_threads()),
            self._needed, self._region_start, self.index)

    def lists(self) -> tuple:
        """``(first, split, last, index)`` of the present build (module docstring)."""
        return self.first, self.split, self.last, self.index

    def listed_pairs(self) -> int:
        """Entries in the lists now (fluid-fluid and fluid-wall)."""
        return int(np.sum(self.last - self.first))


#: How the pair loop finds a fluid particle's neighbours (``run.neighbour_search``).
NEIGHBOUR_SEARCHES = Registry(
    "run.neighbour_search", "how the pair loop finds each fluid particle's neighbours",
    "cell_rows", [
        Method("cell_rows", "rows of cells of side h, searched every evaluation, the particles "
               "sorted by cell every step"),
        Method("verlet_list", "a list of each fluid particle's neighbours within 2h + skin, "
               "made from the rows of cells and kept while no pair can have come within 2h "
               "unseen (the cells sized 2h + skin, the particles sorted only at the lists' "
               "rebuilds; the static walls' mDBC ghosts get lists too); the cpu backend on one "
               "rank. It pays while the flow is slow and loses once it is fast: SPHERIC 2 on AMD "
               "Zen 4, whole steps x1.22-1.34 on 1 thread over t = 0-0.05 s, x0.88-0.95 at t = "
               "0.5-1.3 s, where the lists are rebuilt every 4 steps; 767 against 363 B per "
               "particle (docs/performance.md)",
               parameters=(Parameter("skin", float, 0.2, "-", "the skin s in units of h: the "
                                     "lists hold the neighbours within 2h + s h and are rebuilt "
                                     "when a particle has moved s h / 2",
                                     {"gt": 0.0, "le": 2.0}),),
               table_doc="Parameters of neighbour_search = \"verlet_list\"."),
    ])

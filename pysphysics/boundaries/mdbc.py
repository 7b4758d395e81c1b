"""Modified dynamic boundary conditions, mDBC (English, Dominguez, Vacondio, Crespo, Stansby,
Lind, Chiapponi & Gomez-Gesteira 2022, Comp. Part. Mech. 9, 1-15; the wall model of DualSPHysics
since v5.0).

Plain dynamic boundaries (:mod:`.dynamic`) give a wall particle the density its own continuity
equation builds up as fluid comes near, which holds the fluid about a smoothing length off the wall
and makes wall pressures noisy. mDBC instead takes each wall particle's density from the fluid:

- every wall particle b has a ghost point g, its mirror image across the wall surface (the plane
  dx/2 outside the first wall layer; for a particle outside two or three faces of the tank, the
  mirror through the edge or corner);
- at g the fluid density and its gradient come from a first-order consistent (linear) kernel
  interpolation of the fluid particles j around g, the kernel-weighted least-squares fit

      sum_j V_j W_gj [1, r_j][1, r_j]^T (rho_g, grad rho_g) = sum_j m_j W_gj [1, r_j],
      r_j = x_j - x_g,  V_j = m_j / rho_j;

- the wall particle takes the fitted field at its own position:
  rho_b = rho_g + (x_b - x_g) . grad rho_g, so a hydrostatic fluid continues into the wall.

Where the fit is not trustworthy (few fluid particles near g: kernel sum below
``MIN_KERNEL_SUM``, or a singular system) the zero-order Shepard value sum m_j W / sum V_j W is
used; a ghost with no fluid near it leaves the wall at rho0. The wall density is kept at or above
rho0, so a wall never pulls fluid towards it (suction at a wall has no physical meaning for a fluid
that can detach). Velocities of wall particles stay the wall's (zero), as in the original mDBC.

This implementation covers static walls made of axis-aligned boxes: the tank and the box
obstacles of the dam-break and still-water generators. Moving paddles and sloping beaches (wave
tanks) keep the dynamic boundary particles; the case-file check says so.
"""

from __future__ import annotations

import numpy as np
from numba import get_num_threads, literally, njit, prange

from ..jit import CHUNK, INLINE, PARALLEL, Specialised
from ..kernels import kernel_value
from ..linalg import solve_small
from ..neighbours import _cell_of, cell_coords, row_range

#: Below this kernel sum sum_j V_j W_gj at the ghost (1 for a ghost deep in the fluid, about 0.5 on
#: a flat wall's surface), the linear fit is replaced by the Shepard value.
MIN_KERNEL_SUM = 0.3


def ghost_points(boundary, tank_lower, tank_upper, solids=None, support=np.inf) -> np.ndarray:
    """Mirror image of every wall particle across the nearest wall surface: ``(n, dim)``, NaN for
    particles deeper than ``support`` behind the surface (no fluid particle can have them within
    its support, so their density does not matter).

    ``boundary``: ``(n, dim)`` wall particle centres. Particles outside the inner tank box
    ``tank_lower..tank_upper`` are mirrored in every coordinate in which they are outside it (a
    face, an edge or a corner). Particles inside one of the ``solids`` boxes ``(k, 2, dim)`` are
    mirrored across its nearest face that is open to the fluid (a face flush with a tank wall, e.g.
    a box standing on the floor, is not).
    """
    pts = np.asarray(boundary, dtype=float)
    lo = np.asarray(tank_lower, dtype=float)
    hi = np.asarray(tank_upper, dtype=float)
    ghost = pts.copy()
    below = pts < lo
    above = pts > hi
    ghost[below] = (2.0 * lo - pts)[below]
    ghost[above] = (2.0 * hi - pts)[above]
    # a wall particle more than the support behind the surface (the last layer of a tank wall)
    # never has fluid within its support: no density to set
    depth = 0.5 * np.sqrt(np.sum((ghost - pts) ** 2, axis=1))
    ghost[depth > support] = np.nan
    if solids is None:
        return ghost
    eps = 1e-9 * max(1.0, float(np.max(np.abs(hi - lo))))
    for box_lo, box_hi in np.asarray(solids, dtype=float):
        inside = np.all((pts > box_lo) & (pts < box_hi), axis=1)
        if not inside.any():
            continue
        p = pts[inside]
        # distance to each face (lower faces then upper faces), inf for faces against the tank
        dist = np.concatenate([p - box_lo, box_hi - p], axis=1)
        open_face = np.concatenate([box_lo > lo + eps, box_hi < hi - eps])
        dist[:, ~open_face] = np.inf
        face = np.argmin(dist, axis=1)
        depth = dist[np.arange(len(p)), face]
        g = p.copy()
        dim = p.shape[1]
        rows = np.arange(len(p))
        axis = face % dim
        plane = np.where(face < dim, box_lo[axis], box_hi[axis])
        g[rows, axis] = 2.0 * plane - p[rows, axis]
        g[~np.isfinite(depth) | (depth > support)] = np.nan
        ghost[inside] = g
    return ghost


@njit(**INLINE)
def _fitted_wall_density(kernel_id, dim, b, pos, rho, mass, pid, ghost, ncell, reach, origin,
                         inv_cell, fluid_start, inv_h, kernel_alpha, rho0, min_kernel_sum, a, v):
    """The mDBC density of wall particle ``b`` (see :func:`mdbc_wall_density`); ``a`` and ``v``
    are (dim + 1)^2 and dim + 1 work arrays, overwritten.

    The moments are summed here, not shared with the MLS filter's
    (:func:`pysphysics.filters.mls_density`): this fit sums x_j - x_g in units of h over the
    fluid block into scalars, one triangle, mirrored; the filter sums x_i - x_j in metres over
    both blocks into every entry. A shared accumulation would change one of them's rounding.
    Only the solve (:func:`pysphysics.linalg.solve_small`) is shared.
    """
    nrows = (2 * reach + 1) ** (dim - 1)
    k = pid[b]
    gx = ghost[0, k]
    if gx != gx:  # NaN: out of the fluid's reach
        return rho0
    gy = ghost[1, k]
    gz = ghost[dim - 1, k]
    cc = cell_coords(_cell_of(ghost, k, origin, inv_cell, ncell, dim), ncell, dim)
    # moments of the kernel-weighted linear fit, positions in units of h
    s0 = 0.0
    sx = 0.0
    sy = 0.0
    sz = 0.0
    sxx = 0.0
    sxy = 0.0
    sxz = 0.0
    syy = 0.0
    syz = 0.0
    szz = 0.0
    m0 = 0.0
    mx = 0.0
    my = 0.0
    mz = 0.0
    for row in range(nrows):
        j0, j1 = row_range(cc, row, ncell, dim, fluid_start, reach)
        for j in range(np.uint64(j0), np.uint64(j1)):
            rx = (pos[0, j] - gx) * inv_h
            rz = (pos[dim - 1, j] - gz) * inv_h
            q2 = rx * rx + rz * rz
            ry = 0.0
            if dim == 3:
                ry = (pos[1, j] - gy) * inv_h
                q2 += ry * ry
            w = kernel_value(kernel_id, np.sqrt(q2), kernel_alpha)
            mw = mass[j] * w
            vw = mw / rho[j]
            s0 += vw
            sx += vw * rx
            sz += vw * rz
            sxx += vw * rx * rx
            sxz += vw * rx * rz
            szz += vw * rz * rz
            m0 += mw
            mx += mw * rx
            mz += mw * rz
            if dim == 3:
                sy += vw * ry
                sxy += vw * rx * ry
                syy += vw * ry * ry
                syz += vw * ry * rz
                my += mw * ry
    if s0 <= 0.0:
        return rho0
    value = m0 / s0
    if s0 >= min_kernel_sum:
        m = dim + 1
        a[0, 0] = s0
        a[0, 1] = sx
        a[0, m - 1] = sz
        a[1, 1] = sxx
        a[1, m - 1] = sxz
        a[m - 1, m - 1] = szz
        v[0] = m0
        v[1] = mx
        v[m - 1] = mz
        if dim == 3:
            a[0, 2] = sy
            a[1, 2] = sxy
            a[2, 2] = syy
            a[2, 3] = syz
            v[2] = my
        for r in range(m):
            for c in range(r):
                a[r, c] = a[c, r]
        if solve_small(a, v):
            # v = (rho_g, h grad rho_g); evaluate the fit at the wall particle
            value = (v[0] + v[1] * (pos[0, b] - gx) * inv_h
                     + v[m - 1] * (pos[dim - 1, b] - gz) * inv_h)
            if dim == 3:
                value += v[2] * (pos[1, b] - gy) * inv_h
    return max(value, rho0)


@njit(**PARALLEL)
def mdbc_wall_density(kernel_id, dim, pos, rho, mass, pid, ghost, n_fluid, nthreads, ncell, reach,
                      origin, inv_cell, fluid_start, h, kernel_alpha, rho0, min_kernel_sum):
    """Set ``rho[b]`` of every wall particle ``b >= n_fluid`` from the fluid around its ghost point
    ``ghost[:, pid[b]]`` (module docstring). Reads the fluid block only.

    Chunks of walls dealt round-robin to the ``nthreads`` threads, as in the pair loop: the wet
    walls are a few regions of the wall block, which halves would give to one thread.
    """
    kernel_id = literally(kernel_id)
    dim = literally(dim)
    n = rho.size
    inv_h = 1.0 / h
    nchunks = (n - n_fluid + CHUNK - 1) // CHUNK
    for t in prange(nthreads):
        a = np.empty((dim + 1, dim + 1))  # the fit's system, per thread
        v = np.empty(dim + 1)
        for chunk in range(t, nchunks, nthreads):
            lo = n_fluid + chunk * CHUNK
            for b in range(lo, min(lo + CHUNK, n)):
                rho[b] = _fitted_wall_density(kernel_id, dim, b, pos, rho, mass, pid, ghost, ncell,
                                              reach, origin, inv_cell, fluid_start, inv_h,
                                              kernel_alpha, rho0, min_kernel_sum, a, v)


class ModifiedDynamicBoundary:
    """The mDBC wall model of a case: ghost points by particle id, and the per-evaluation update."""

    def __init__(self, ghost_by_pid, kernel_id: int, h: float, kernel_alpha: float, rho0: float):
        self.ghost = np.ascontiguousarray(ghost_by_pid, dtype=np.float64)  # (dim, n ids)
        self.kernel_id = int(kernel_id)
        self.h = float(h)
        self.kernel_alpha = float(kernel_alpha)
        self.rho0 = float(rho0)
        self._pass = None  # the compiled pass, specialised on (kernel, dim) at the first call

    @classmethod
    def for_scene(cls, scene, n_fluid: int, kernel_id: int, h: float, kernel_alpha: float,
                  rho0: float, support: float):
        """Ghosts of the scene's walls, indexed by the particle ids of
        :meth:`ParticleSet.from_blocks` (fluid first, then the walls in the scene's order)."""
        g = ghost_points(scene.boundary, scene.tank_lower, scene.tank_upper, scene.solids,
                         support)
        ghost = np.full((scene.dim, n_fluid + len(g)), np.nan)
        ghost[:, n_fluid:] = g.T
        return cls(ghost, kernel_id, h, kernel_alpha, rho0)

    def apply(self, particles, cells) -> None:
        """Overwrite the wall particles' density from the fluid (before the equation of state)."""
        if self._pass is None:
            self._pass = Specialised(mdbc_wall_density, self.kernel_id, particles.dim)
        self._pass(particles.pos, particles.rho, particles.mass, particles.pid, self.ghost,
                   particles.n_fluid, get_num_threads(), cells.ncell, cells.reach, cells.origin,
                   cells.inv_cell, cells.fluid_start, self.h, self.kernel_alpha, self.rho0,
                   MIN_KERNEL_SUM)

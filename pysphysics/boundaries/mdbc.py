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
``MIN_KERNEL_SUM``; fluid nearly in one row: the moment matrix's Hadamard ratio below
``MIN_FIT_RATIO``; or a singular system) the zero-order Shepard value sum m_j W / sum V_j W is
used; a ghost with no fluid near it leaves the wall at rho0. The wall density is kept at or above
rho0, so a wall never pulls fluid towards it (suction at a wall has no physical meaning for a fluid
that can detach). Velocities of wall particles stay the wall's, as in the original mDBC.

Ghost points (:meth:`ModifiedDynamicBoundary.for_scene`):

- static walls made of axis-aligned boxes (the tank and the box obstacles of the dam-break and
  still-water generators): the mirror across the nearest face, edge or corner
  (:func:`ghost_points`);
- a scene with a bed profile (``Scene.floor``: the wave tank's flat bed, sloping beach and
  obstacle, then its end wall): the mirror through the nearest point of that polyline
  (:func:`profile_ghost_points`), so a sloping bed's ghosts lie along its normal;
- moving bodies (wave paddles and moving tanks, ``Scene.boundary_motion``): the ghosts of the
  body at rest (a paddle's across its face, a tank's by the box rule above), fixed in the body's
  frame. Before each evaluation the body's rigid motion is fitted to its particles'
  present and rest positions (:func:`rigid_transform`, exact for the piston's translation and the
  flap's rotation) and the ghosts are moved with it: a moving boundary's ghost nodes move with
  it (English et al. 2022). The fit needs no time, so a restart from a
  checkpoint finds the ghosts where the paddle is.

With Verlet neighbour lists (``run.neighbour_search = "verlet_list"``) the static walls' ghosts
get lists of their own (:class:`GhostLists`), made again at each rebuild of the fluid's lists.

The wall velocity in the pair terms (continuity, viscosity) is the wall particles' own: zero for
static walls, the imposed motion's for a paddle (:mod:`.motion` sets it at every sub-step time).
"""

from __future__ import annotations

import math

import numpy as np
from numba import get_num_threads, literally, njit, prange

from ..jit import CHUNK, INLINE, PARALLEL, Specialised
from ..kernels import kernel_value, support_q2
from ..linalg import solve_small
from ..neighbour_lists import fill_regions
from ..neighbours import _cell_of, fill_row_ranges
from .motion import MOTION_ID, MOTION_REF

#: Below this kernel sum sum_j V_j W_gj at the ghost (1 for a ghost deep in the fluid, about 0.5 on
#: a flat wall's surface), the linear fit is replaced by the Shepard value.
MIN_KERNEL_SUM = 0.3
#: Below this Hadamard ratio det(A) / prod(diag A) of the fit's moment matrix (1 for independent
#: moments; 0.64-0.95 beside a flat bed in still water), the linear fit is replaced by the Shepard
#: value: the fluid around the ghost is nearly one row of particles (the thin wedge where a beach
#: meets the surface), whose gradient across the row is undetermined. Measured in a wave tank on
#: a 1:5 beach: such ghosts read 1e-4 to 1e-2, and their linear fit extrapolated the wall to
#: 1.6 rho0 within 6 steps and blew the shoreline apart.
MIN_FIT_RATIO = 0.1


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


def profile_ghost_points(boundary, vertices, support=np.inf, chunk=512) -> np.ndarray:
    """Mirror image of every 2D wall particle through its nearest point on the polyline
    ``vertices`` ``(m, 2)`` (the wall surface): g = 2 q - x_b, q the nearest point, so the ghost
    lies along the surface's normal at the particle's distance on the fluid's side (through a
    vertex where the nearest point is a corner). NaN for particles deeper than ``support``.
    ``chunk``: particles per vectorised block (memory chunk x m)."""
    pts = np.asarray(boundary, dtype=float)
    v = np.asarray(vertices, dtype=float)
    a, seg = v[:-1], np.diff(v, axis=0)  # segments a + s seg, 0 <= s <= 1
    seg2 = np.maximum(np.sum(seg * seg, axis=1), 1e-300)
    ghost = np.empty_like(pts)
    for lo in range(0, len(pts), chunk):
        p = pts[lo:lo + chunk]
        rel = p[:, None, :] - a[None, :, :]
        s = np.clip(np.einsum("nmd,md->nm", rel, seg) / seg2, 0.0, 1.0)
        q = a[None, :, :] + s[:, :, None] * seg[None, :, :]
        d2 = np.sum((p[:, None, :] - q) ** 2, axis=2)
        best = np.argmin(d2, axis=1)
        near = q[np.arange(len(p)), best]
        g = 2.0 * near - p
        g[np.sqrt(d2[np.arange(len(p)), best]) > support] = np.nan
        ghost[lo:lo + chunk] = g
    return ghost


def bed_profile_surface(scene) -> np.ndarray:
    """The fixed walls' surface of a scene with a bed profile (``scene.floor``): the bed flat
    from behind every wall particle to the profile's start, the profile (beach, obstacle), then
    the end wall up to the top of the tank, as ``(m, 2)`` vertices."""
    fx, fz = (np.asarray(c, dtype=float) for c in scene.floor)
    back = min(float(scene.boundary[:, 0].min()), float(fx[0])) - 1.0
    return np.concatenate([[[back, fz[0]]], np.stack([fx, fz], axis=1),
                           [[scene.tank_upper[0], scene.tank_upper[-1]]]])


def rigid_transform(rest, now) -> tuple[np.ndarray, np.ndarray]:
    """(R, t) of the rigid motion that takes the points ``rest`` ``(dim, m)`` to ``now``, in the
    least-squares sense: now ~ R rest + t (Kabsch 1976, Acta Cryst. A32, 922: R from the SVD of
    the centred cross-covariance, det R = +1; in 2D its closed form, the angle
    atan2(sum a x b, sum a . b) of the centred points a, b). Exact, to round-off, for a rigid
    body."""
    c_rest = rest.mean(axis=1)
    c_now = now.mean(axis=1)
    a = rest - c_rest[:, None]
    b = now - c_now[:, None]
    if len(c_rest) == 2:
        # no SVD in a plane: numpy's call cost 0.8 ms, a quarter of the wall pass in the kh = 2
        # flume
        angle = math.atan2(float(np.sum(a[0] * b[1] - a[1] * b[0])), float(np.sum(a * b)))
        c, s = math.cos(angle), math.sin(angle)
        rot = np.array([[c, -s], [s, c]])
    else:
        u, _, vt = np.linalg.svd(b @ a.T)
        fix = np.ones(len(c_rest))
        fix[-1] = np.sign(np.linalg.det(u @ vt))
        rot = (u * fix) @ vt
    return rot, c_now - rot @ c_rest


@njit(**INLINE)
def _det3(a, i, j, k, r0):
    """Determinant of the 3 x 3 block of ``a`` in rows r0..r0+2 and columns i, j, k."""
    return (a[r0, i] * (a[r0 + 1, j] * a[r0 + 2, k] - a[r0 + 1, k] * a[r0 + 2, j])
            - a[r0, j] * (a[r0 + 1, i] * a[r0 + 2, k] - a[r0 + 1, k] * a[r0 + 2, i])
            + a[r0, k] * (a[r0 + 1, i] * a[r0 + 2, j] - a[r0 + 1, j] * a[r0 + 2, i]))


@njit(**INLINE)
def hadamard_ratio(a, m):
    """det(A) / prod_i A_ii of the symmetric positive semi-definite m x m (3 or 4) matrix ``a``:
    1 when the rows are orthogonal, 0 when they are dependent (Hadamard's inequality); 0 for a
    zero diagonal."""
    diag = 1.0
    for i in range(m):
        diag *= a[i, i]
    if diag <= 0.0:
        return 0.0
    if m == 3:
        det = _det3(a, 0, 1, 2, 0)
    else:  # cofactor expansion along row 0
        det = (a[0, 0] * _det3(a, 1, 2, 3, 1) - a[0, 1] * _det3(a, 0, 2, 3, 1)
               + a[0, 2] * _det3(a, 0, 1, 3, 1) - a[0, 3] * _det3(a, 0, 1, 2, 1))
    return det / diag


@njit(**INLINE)
def ghost_cell_of(ghost, k, origin, inv_cell, ncell, dim):
    """The cell of ghost point ``k`` (:func:`pysphysics.neighbours._cell_of`), -1 for a NaN ghost
    (out of the fluid's reach), for every backend."""
    if ghost[0, k] != ghost[0, k]:
        return -1
    return _cell_of(ghost, k, origin, inv_cell, ncell, dim)


@njit(**INLINE)
def _fitted_wall_density(kernel_id, dim, b, pos, volume, mass, pid, ghost, ranges, nrows, inv_h,
                         kernel_alpha, rho0, min_kernel_sum, min_fit_ratio, a, v):
    """The mDBC density of wall particle ``b`` (see :func:`mdbc_wall_density`) and whether any
    fluid particle is in the rows of cells around its ghost (False: the density is ``rho0``);
    ``ranges``: the fluid block's index ranges of the ``nrows`` rows of cells around the ghost's
    cell (:func:`pysphysics.neighbours.fill_row_ranges` of :func:`ghost_cell_of`, a cell >= 0:
    the caller gives a NaN ghost ``rho0``); ``volume``: m_j/rho_j of the fluid, so that a
    candidate costs one square root and no division; ``a`` and ``v`` are (dim + 1)^2 and
    dim + 1 work arrays, overwritten.

    The moments (:func:`_add_moments`) are not shared with the MLS filter's
    (:func:`pysphysics.filters.mls_density`): this fit sums x_j - x_g in units of h over the
    fluid block into scalars, one triangle, mirrored; the filter sums x_i - x_j in metres over
    both blocks into every entry. A shared accumulation would change one of them's rounding.
    Only the solve (:func:`pysphysics.linalg.solve_small`) is shared.
    """
    k = pid[b]
    gx = ghost[0, k]
    gy = ghost[1, k]
    gz = ghost[dim - 1, k]
    moments = NO_MOMENTS
    wet = False
    for row in range(nrows):
        j0 = ranges[row, 0]
        j1 = ranges[row, 1]
        wet = wet or j1 > j0
        for j in range(np.uint64(j0), np.uint64(j1)):
            moments = _add_moments(kernel_id, dim, j, pos, volume, mass, gx, gy, gz, inv_h,
                                   kernel_alpha, moments, dim == 3)
    return _density_from_moments(dim, b, pos, gx, gy, gz, inv_h, moments, rho0, min_kernel_sum,
                                 min_fit_ratio, a, v), wet


#: the fit's sums before any candidate: s0, sx, sy, sz, sxx, sxy, sxz, syy, syz, szz, m0, mx, my, mz
NO_MOMENTS = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


@njit(**INLINE)
def _add_moments(kernel_id, dim, j, pos, volume, mass, gx, gy, gz, inv_h, kernel_alpha, moments,
                 skip_outside):
    """The moments of the kernel-weighted linear fit (:func:`_fitted_wall_density`) with fluid
    particle j added, positions relative to the ghost (gx, gy, gz) in units of h: the volume
    sums V W [1, r, r r^T] (one triangle) and the mass sums m W [1, r], in the order of
    :data:`NO_MOMENTS` (the y entries stay 0 in 2D).

    ``skip_outside`` (a constant of the caller): a candidate outside the kernel's support
    returns at once, without the square root, the kernel and the sums it adds nothing to. The
    rows' pass in 3D gains by that branch, unlike the pair loop, whose branch-free body was
    faster (benchmarks/NOTES.md): 64 % of the pass's candidates are outside the support in
    SPHERIC 2 at the impact (254 candidates per wet ghost), and the pass runs x1.10-1.21 faster
    on 1 thread, x1.03-1.20 on 2 (`benchmarks/mdbc_pass_ab.py`, five processes), the same
    densities to the bit. In 2D, 42 % are outside (its 2D analog at 90 particles per depth) and
    the branch made the pass x0.90: the rows' pass keeps the branch-free sums there, as the
    lists do (their candidates lie within 2h + skin, 3/4 of them within the support by
    volume in 3D)."""
    rx = (pos[0, j] - gx) * inv_h
    rz = (pos[dim - 1, j] - gz) * inv_h
    q2 = rx * rx + rz * rz
    ry = 0.0
    if dim == 3:
        ry = (pos[1, j] - gy) * inv_h
        q2 += ry * ry
    if skip_outside and q2 >= support_q2(kernel_id):
        return moments
    s0, sx, sy, sz, sxx, sxy, sxz, syy, syz, szz, m0, mx, my, mz = moments
    w = kernel_value(kernel_id, math.sqrt(q2), kernel_alpha)  # np.sqrt: no CUDA lowering
    mw = mass[j] * w
    vw = volume[j] * w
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
    return (s0, sx, sy, sz, sxx, sxy, sxz, syy, syz, szz, m0, mx, my, mz)


@njit(**INLINE)
def _density_from_moments(dim, b, pos, gx, gy, gz, inv_h, moments, rho0, min_kernel_sum,
                          min_fit_ratio, a, v):
    """Wall particle b's density from the moments about its ghost (gx, gy, gz) that
    :func:`_add_moments` sums: the linear fit's value at the wall particle where the fit is
    trustworthy, else Shepard's m0 / s0, ``rho0`` with no fluid; at least ``rho0``."""
    s0, sx, sy, sz, sxx, sxy, sxz, syy, syz, szz, m0, mx, my, mz = moments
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
        if hadamard_ratio(a, m) >= min_fit_ratio and solve_small(a, v):
            # v = (rho_g, h grad rho_g); evaluate the fit at the wall particle
            value = (v[0] + v[1] * (pos[0, b] - gx) * inv_h
                     + v[m - 1] * (pos[dim - 1, b] - gz) * inv_h)
            if dim == 3:
                value += v[2] * (pos[1, b] - gy) * inv_h
    return max(value, rho0)


@njit(**INLINE)
def _listed_wall_density(kernel_id, dim, b, pos, volume, mass, pid, ghost, index, e0, e1, inv_h,
                         kernel_alpha, rho0, min_kernel_sum, min_fit_ratio, a, v):
    """:func:`_fitted_wall_density` over a ghost's neighbour list ``index[e0:e1]`` (the fluid
    candidates of its rows within the list radius, in the rows' order, see
    :class:`GhostLists`): the same sums over the same candidates in the same order, less those
    whose kernel value is zero."""
    k = pid[b]
    gx = ghost[0, k]
    gy = ghost[1, k]
    gz = ghost[dim - 1, k]
    moments = NO_MOMENTS
    for e in range(e0, e1):
        moments = _add_moments(kernel_id, dim, index[e], pos, volume, mass, gx, gy, gz, inv_h,
                               kernel_alpha, moments, False)
    return _density_from_moments(dim, b, pos, gx, gy, gz, inv_h, moments, rho0, min_kernel_sum,
                                 min_fit_ratio, a, v)


@njit(**PARALLEL)
def mdbc_wall_density(kernel_id, dim, pos, rho, volume, mass, pid, ghost, n_fluid, nthreads,
                      ncell, reach, origin, inv_cell, fluid_start, h, kernel_alpha, rho0,
                      min_kernel_sum, min_fit_ratio, passive):
    """Set ``rho[b]`` of every wall particle ``b >= n_fluid`` from the fluid around its ghost point
    ``ghost[:, pid[b]]`` (module docstring). Reads the fluid block only: its positions, masses
    and ``volume`` m/rho (n_fluid or more). A wall with
    ``passive[b]`` 1 (``passive`` of size 0: none) keeps its density: a parallel run's halo
    copy, which takes its owner's.

    Chunks of walls dealt round-robin to the ``nthreads`` threads, as in the pair loop: the wet
    walls are a few regions of the wall block, which halves would give to one thread. The walls
    of a cell are consecutive and their ghosts mostly share a cell: once a ghost's rows of cells
    hold no fluid, the next walls whose ghosts are in that cell get ``rho0`` (what the search
    gives them) without searching; the others reuse its rows' index ranges.
    """
    kernel_id = literally(kernel_id)
    dim = literally(dim)
    n = rho.size
    inv_h = 1.0 / h
    masked = passive.size > 0
    nrows = (2 * reach + 1) ** (dim - 1)
    nchunks = (n - n_fluid + CHUNK - 1) // CHUNK
    for t in prange(nthreads):
        a = np.empty((dim + 1, dim + 1))  # the fit's system, per thread
        v = np.empty(dim + 1)
        ranges = np.empty((nrows, 2), dtype=np.int64)  # of the last ghost cell searched
        for chunk in range(t, nchunks, nthreads):
            lo = n_fluid + chunk * CHUNK
            dry_cell = -1
            ranged_cell = -1
            for b in range(lo, min(lo + CHUNK, n)):
                if masked and passive[b]:
                    continue
                ghost_cell = ghost_cell_of(ghost, pid[b], origin, inv_cell, ncell, dim)
                if ghost_cell == dry_cell or ghost_cell < 0:  # no fluid near, or a NaN ghost
                    rho[b] = rho0
                    continue
                if ghost_cell != ranged_cell:
                    ranged_cell = ghost_cell
                    fill_row_ranges(ghost_cell, ncell, dim, fluid_start, reach, nrows, ranges)
                rho[b], wet = _fitted_wall_density(
                    kernel_id, dim, b, pos, volume, mass, pid, ghost, ranges, nrows, inv_h,
                    kernel_alpha, rho0, min_kernel_sum, min_fit_ratio, a, v)
                if not wet:
                    dry_cell = ghost_cell


@njit(**PARALLEL)
def mdbc_wall_density_listed(kernel_id, dim, pos, rho, volume, mass, pid, ghost, n_fluid,
                             nthreads, first, last, index, h, kernel_alpha, rho0, min_kernel_sum,
                             min_fit_ratio, passive):
    """:func:`mdbc_wall_density` over the ghosts' neighbour lists (:class:`GhostLists`): wall
    particle b's fluid candidates ``index[first[b - n_fluid]:last[b - n_fluid]]``; an empty
    list (a dry or NaN ghost) gives ``rho0``. The densities of the rows of the cells the lists
    were made from, to round-off (fastmath lets the compiler order the two loops' sums
    differently: 1e-14 of rho0 in SPHERIC 2)."""
    kernel_id = literally(kernel_id)
    dim = literally(dim)
    n = rho.size
    inv_h = 1.0 / h
    masked = passive.size > 0
    nchunks = (n - n_fluid + CHUNK - 1) // CHUNK
    for t in prange(nthreads):  # chunks dealt round-robin, as in mdbc_wall_density
        a = np.empty((dim + 1, dim + 1))
        v = np.empty(dim + 1)
        for chunk in range(t, nchunks, nthreads):
            lo = n_fluid + chunk * CHUNK
            for b in range(lo, min(lo + CHUNK, n)):
                if masked and passive[b]:
                    continue
                e0 = first[b - n_fluid]
                e1 = last[b - n_fluid]
                if e1 == e0:
                    rho[b] = rho0
                    continue
                rho[b] = _listed_wall_density(kernel_id, dim, b, pos, volume, mass, pid, ghost,
                                              index, e0, e1, inv_h, kernel_alpha, rho0,
                                              min_kernel_sum, min_fit_ratio, a, v)


@njit(**PARALLEL)
def _fill_ghost_lists(dim, pos, pid, ghost, n_fluid, ncell, reach, origin, inv_cell, fluid_start,
                      radius2, region_start, first, last, index, needed, nthreads):
    """Each wall particle b's ghost's fluid candidates j with |x_j - x_g|^2 < ``radius2`` from
    the rows of cells around the ghost's cell, in the rows' order, into chunk c's region of
    ``index`` (as :func:`pysphysics.neighbour_lists._fill_lists`); ``first/last`` indexed by
    b - n_fluid; ``needed[c]``: the entries chunk c found."""
    dim = literally(dim)
    n = pid.size
    nrows = (2 * reach + 1) ** (dim - 1)
    nchunks = (n - n_fluid + CHUNK - 1) // CHUNK
    x = pos[0]
    y = pos[1]
    z = pos[dim - 1]
    for t in prange(nthreads):
        ranges = np.empty((nrows, 2), dtype=np.int64)
        for chunk in range(t, nchunks, nthreads):
            lo = n_fluid + chunk * CHUNK
            k = region_start[chunk]
            end = region_start[chunk + 1]
            ranged_cell = -1
            for b in range(lo, min(lo + CHUNK, n)):
                first[b - n_fluid] = k
                g = pid[b]
                ghost_cell = ghost_cell_of(ghost, g, origin, inv_cell, ncell, dim)
                if ghost_cell >= 0:
                    if ghost_cell != ranged_cell:
                        ranged_cell = ghost_cell
                        fill_row_ranges(ghost_cell, ncell, dim, fluid_start, reach, nrows,
                                        ranges)
                    gx = ghost[0, g]
                    gy = ghost[1, g]
                    gz = ghost[dim - 1, g]
                    for row in range(nrows):
                        for j in range(ranges[row, 0], ranges[row, 1]):
                            dx = x[j] - gx
                            dz = z[j] - gz
                            r2 = dx * dx + dz * dz
                            if dim == 3:
                                dy = y[j] - gy
                                r2 += dy * dy
                            if r2 < radius2:
                                if k < end:
                                    index[k] = j
                                k += 1
                last[b - n_fluid] = k
            needed[chunk] = k - region_start[chunk]


class GhostLists:
    """Neighbour lists of the static walls' ghost points, kept with the fluid's lists of a
    :class:`pysphysics.neighbour_lists.VerletCells` and made again at each of its rebuilds.

    A ghost point of a static wall does not move, and between the cells' rebuilds no particle
    moves half the skin s from where it was at the rebuild (``VerletCells.reference``). A list
    of the fluid within 2h + s of the ghost, made from the reference positions, therefore holds
    every fluid particle within 2h of it until the next rebuild, as the rows of those cells do.
    By volume it holds about 1/4 of the rows' candidates in 3D: a sphere of 2.2 h, 44.6 h^3,
    against 125 cells of 1.1 h, 166 h^3 (SPHERIC 2: 128 entries per wet ghost). The
    lists are made from the reference positions, so whenever they are made after a rebuild they
    are the same. Moving ghosts (paddles, moving tanks, floating bodies) keep the rows: a ghost
    moved with a body's rotation may move farther than any of the body's particles.

    On SPHERIC 2 (AMD Zen 4, one process) the pass over the lists took 10.4 ms against the
    rows' 19.5 ms on 1 thread, 5.3 against 9.7 ms on 2; a build costs 13.8 and 6.9 ms, one per
    rebuild of the cells (benchmarks/NOTES.md)."""

    def __init__(self, dim: int):
        self.first = np.zeros(0, dtype=np.int64)
        self.last = np.zeros(0, dtype=np.int64)
        self.index = np.zeros(0, dtype=np.int32)
        self._needed = np.zeros(0, dtype=np.int64)
        self._region_start = np.zeros(1, dtype=np.int64)
        self._made_for = None  # (the cells, their rebuild count) of the present lists
        self._fill_pass = Specialised(_fill_ghost_lists, dim)

    def update(self, cells, particles, ghost) -> None:
        """Make the lists again if ``cells`` rebuilt its lists since they were made."""
        if self._made_for == (id(cells), cells.rebuilds):
            return
        nf, n = particles.n_fluid, particles.n
        nwalls = n - nf
        nchunks = (nwalls + CHUNK - 1) // CHUNK
        if self.first.size != nwalls:
            self.first = np.zeros(nwalls, dtype=np.int64)
            self.last = np.zeros(nwalls, dtype=np.int64)
        if self._needed.size != nchunks:
            self._needed = np.zeros(nchunks, dtype=np.int64)
            self._region_start = np.zeros(nchunks + 1, dtype=np.int64)
        self.index = fill_regions(
            lambda index: self._fill_pass(
                cells.reference, particles.pid, ghost, nf, cells.ncell, cells.reach,
                cells.origin, cells.inv_cell, cells.fluid_start, cells.radius ** 2,
                self._region_start, self.first, self.last, index, self._needed,
                get_num_threads()),
            self._needed, self._region_start, self.index)
        self._made_for = (id(cells), cells.rebuilds)

    def entries(self) -> int:
        """Entries in the lists now."""
        return int(np.sum(self.last - self.first))


_NO_PASSIVE = np.zeros(0, dtype=np.uint8)


class ModifiedDynamicBoundary:
    """The mDBC wall model of a case: ghost points by particle id, and the per-evaluation update.

    ``moving``: the motion ids (``motion_id`` of :mod:`.motion`) whose particles' ghosts move with
    them; their ghosts in ``ghost_by_pid`` are given at the body's rest position."""

    def __init__(self, ghost_by_pid, kernel_id: int, h: float, kernel_alpha: float, rho0: float,
                 moving=(), n_fluid: int = 0):
        self.ghost = np.ascontiguousarray(ghost_by_pid, dtype=np.float64)  # (dim, n ids)
        self.ghost_rest = self.ghost.copy()  # moving bodies' ghosts in their rest frame
        self.moving = tuple(int(k) for k in moving)
        self.kernel_id = int(kernel_id)
        self.h = float(h)
        self.kernel_alpha = float(kernel_alpha)
        self.rho0 = float(rho0)
        self._pass = None  # the compiled pass, specialised on (kernel, dim) at the first call
        # the ghosts' lists and their pass, made at the first call with Verlet neighbour lists
        self.ghost_lists = None
        self._listed_pass = None
        # the fluid's m/rho, made anew at each pass; sized now, so that the memory a case
        # reports before its first step holds it
        self._volume = np.empty(int(n_fluid))

    @classmethod
    def for_scene(cls, scene, n_fluid: int, kernel_id: int, h: float, kernel_alpha: float,
                  rho0: float, support: float):
        """Ghosts of the scene's walls (module docstring), indexed by the particle ids of
        :meth:`ParticleSet.from_blocks` (fluid first, then the walls in the scene's order)."""
        motion = scene.boundary_motion
        moving = np.zeros(len(scene.boundary), bool) if motion is None else motion >= 0
        # a wave flume's moving walls are its paddle; a moving tank's walls keep the ghosts of
        # the tank at rest (the rules below), carried with it by the rigid fit
        paddle = moving if "paddle_x" in scene.info else np.zeros_like(moving)
        sill = int(scene.info.get("sill_particles", 0))
        if sill:  # the fixed wall under a flap's hinge is the paddle's face too: mirrored across it
            first = int(np.argmax(~moving))  # the scene lists it right after the moving paddle
            paddle = paddle.copy()
            paddle[first:first + sill] = True
        if scene.floor is None:
            g = ghost_points(scene.boundary, scene.tank_lower, scene.tank_upper, scene.solids,
                             support)
        else:
            g = np.full_like(scene.boundary, np.nan, dtype=float)
            fixed = ~paddle
            g[fixed] = profile_ghost_points(scene.boundary[fixed], bed_profile_surface(scene),
                                            support)
        if paddle.any():
            # a paddle at rest: its face at x = paddle_x, standing on the bed at z = tank_lower
            face = np.full(scene.dim, -np.inf)
            face[0] = scene.info.get("paddle_x", scene.tank_lower[0])
            face[-1] = scene.tank_lower[-1]
            g[paddle] = ghost_points(scene.boundary[paddle], face, np.full(scene.dim, np.inf),
                                     None, support)
        ghost = np.full((scene.dim, n_fluid + len(g)), np.nan)
        ghost[:, n_fluid:] = g.T
        ids = () if motion is None else np.unique(motion[moving])
        return cls(ghost, kernel_id, h, kernel_alpha, rho0, moving=ids, n_fluid=n_fluid)

    def add_body(self, pids, ghosts, motion_id: int) -> None:
        """Give the particles ``pids`` of a floating body their ghosts at rest (m, dim), moved
        with the body's rigid motion (motion ``motion_id``)."""
        self.ghost[:, pids] = np.asarray(ghosts, dtype=np.float64).T
        self.ghost_rest[:, pids] = self.ghost[:, pids]
        if int(motion_id) not in self.moving:
            self.moving = self.moving + (int(motion_id),)

    def follow_motions(self, particles) -> None:
        """Move the moving bodies' ghosts with the bodies' present rigid motion."""
        ids = particles.extras[MOTION_ID]
        rest = particles.extras[MOTION_REF]
        for k in self.moving:
            idx = np.flatnonzero(ids == k)
            rot, shift = rigid_transform(rest[:, idx], particles.pos[:, idx])
            cols = particles.pid[idx]
            self.ghost[:, cols] = rot @ self.ghost_rest[:, cols] + shift[:, None]

    def follow_lists(self, particles, cells) -> bool:
        """With the fluid's neighbour lists (:class:`pysphysics.neighbour_lists.VerletCells`)
        and no moving ghosts: make the ghosts' lists (:class:`GhostLists`) again if the cells
        rebuilt theirs, and return True (the pass reads the lists); else False (it searches the
        rows of cells). Called after each sort and before each pass."""
        if cells.lists() is None or self.moving:
            return False
        if self.ghost_lists is None:
            self.ghost_lists = GhostLists(particles.dim)
            self._listed_pass = Specialised(mdbc_wall_density_listed, self.kernel_id,
                                            particles.dim)
        self.ghost_lists.update(cells, particles, self.ghost)
        return True

    def apply(self, particles, cells, passive=None) -> None:
        """Overwrite the wall particles' density from the fluid (before the equation of state);
        ``passive``: see :func:`mdbc_wall_density` (None: every wall)."""
        if self.moving:
            self.follow_motions(particles)
        nf = particles.n_fluid
        if self._volume.shape != (nf,):
            self._volume = np.empty(nf)
        np.divide(particles.mass[:nf], particles.rho[:nf], out=self._volume)
        passive = _NO_PASSIVE if passive is None else passive
        if self.follow_lists(particles, cells):
            gl = self.ghost_lists
            self._listed_pass(particles.pos, particles.rho, self._volume, particles.mass,
                              particles.pid, self.ghost, nf, get_num_threads(), gl.first,
                              gl.last, gl.index, self.h, self.kernel_alpha, self.rho0,
                              MIN_KERNEL_SUM, MIN_FIT_RATIO, passive)
            return
        if self._pass is None:
            self._pass = Specialised(mdbc_wall_density, self.kernel_id, particles.dim)
        self._pass(particles.pos, particles.rho, self._volume, particles.mass, particles.pid,
                   self.ghost,
                   particles.n_fluid, get_num_threads(), cells.ncell, cells.reach, cells.origin,
                   cells.inv_cell, cells.fluid_start, self.h, self.kernel_alpha, self.rho0,
                   MIN_KERNEL_SUM, MIN_FIT_RATIO, passive)

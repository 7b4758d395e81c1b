"""Density filters: a pass over the fluid every ``filter_every`` steps that replaces each fluid
particle's density by a kernel-weighted reconstruction of its neighbours' (SPHysics'
``ishepard``/MLS re-initialisation; Colagrossi & Landrini 2003, J. Comput. Phys. 191, 448).

Chosen by name (``physics.density_filter``, :data:`DENSITY_FILTERS`) and applied by
:meth:`pysphysics.scheme.Scheme.filter_density`. Each filter reads the fluid and wall blocks and
writes the fluid's new densities into ``out`` (the caller copies them back, so every particle
sees the old densities).
"""

from __future__ import annotations

import math

import numpy as np
from numba import literally, njit, prange

from .jit import INLINE, PARALLEL
from .kernels import kernel_value
from .linalg import solve_small
from .neighbours import block_row_range, cell_coords
from .registry import Method, Parameter, Registry



@njit(**INLINE)
def shepard_particle(kernel_id, dim, i, pos, rho, mass, cell, ncell, reach, fluid_start,
                     boundary_start, inv_h, kernel_alpha):
    """The Shepard density of fluid particle ``i`` (:func:`shepard_density`), for every backend
    (the CUDA backend's kernel calls it per particle)."""
    nrows = (2 * reach + 1) ** (dim - 1)
    num = 0.0
    den = 0.0
    cc = cell_coords(cell[i], ncell, dim)
    for row in range(2 * nrows):
        j0, j1 = block_row_range(cc, row, nrows, ncell, dim, fluid_start, boundary_start, reach)
        for j in range(np.uint64(j0), np.uint64(j1)):
            r2 = 0.0
            for d in range(dim):
                r2 += (pos[d, i] - pos[d, j]) ** 2
            w = mass[j] * kernel_value(kernel_id, math.sqrt(r2) * inv_h, kernel_alpha)
            num += w
            den += w / rho[j]
    return num / den


@njit(**PARALLEL)
def shepard_density(kernel_id, dim, pos, rho, mass, n_fluid, cell, ncell, reach, fluid_start,
                    boundary_start, h, kernel_alpha, out):
    """Shepard (zeroth-order) density filter for fluid particles (Colagrossi & Landrini 2003,
    J. Comput. Phys. 191, 448; as in SPHysics):

        rho_i = sum_j m_j W_ij / sum_j (m_j / rho_j) W_ij,  j over fluid and wall particles, i included.
    """
    kernel_id = literally(kernel_id)
    dim = literally(dim)
    inv_h = 1.0 / h
    for i in prange(n_fluid):
        out[i] = shepard_particle(kernel_id, dim, i, pos, rho, mass, cell, ncell, reach,
                                  fluid_start, boundary_start, inv_h, kernel_alpha)


@njit(**INLINE)
def mls_particle(kernel_id, dim, i, pos, rho, mass, cell, ncell, reach, fluid_start,
                 boundary_start, inv_h, kernel_alpha, a, beta, vec):
    """The MLS density of fluid particle ``i`` (:func:`mls_density`), for every backend; ``a``,
    ``beta``, ``vec`` are (dim + 1)^2, dim + 1 and dim + 1 work arrays, overwritten."""
    nrows = (2 * reach + 1) ** (dim - 1)
    m = dim + 1
    # zeroed by hand: numba's parfor pass dropped the per-particle zeroing of np.zeros
    # here once row_range took cell coordinates (every particle's moments accumulated)
    for r in range(m):
        beta[r] = 0.0
        for col in range(m):
            a[r, col] = 0.0
    num = 0.0
    den = 0.0
    cc = cell_coords(cell[i], ncell, dim)
    for row in range(2 * nrows):
        j0, j1 = block_row_range(cc, row, nrows, ncell, dim, fluid_start, boundary_start, reach)
        for j in range(np.uint64(j0), np.uint64(j1)):
            r2 = 0.0
            vec[0] = 1.0
            for d in range(dim):
                dd = pos[d, i] - pos[d, j]
                vec[d + 1] = dd
                r2 += dd * dd
            w = kernel_value(kernel_id, math.sqrt(r2) * inv_h, kernel_alpha)
            vw = w * mass[j] / rho[j]
            num += w * mass[j]
            den += vw
            for r in range(m):
                for col in range(m):
                    a[r, col] += vw * vec[r] * vec[col]
    beta[0] = 1.0
    if not solve_small(a, beta):
        return num / den
    acc = 0.0
    for row in range(2 * nrows):
        j0, j1 = block_row_range(cc, row, nrows, ncell, dim, fluid_start, boundary_start, reach)
        for j in range(np.uint64(j0), np.uint64(j1)):
            r2 = 0.0
            lin = beta[0]
            for d in range(dim):
                dd = pos[d, i] - pos[d, j]
                lin += beta[d + 1] * dd
                r2 += dd * dd
            acc += mass[j] * lin * kernel_value(kernel_id, math.sqrt(r2) * inv_h, kernel_alpha)
    return acc


@njit(**PARALLEL)
def mls_density(kernel_id, dim, pos, rho, mass, n_fluid, cell, ncell, reach, fluid_start,
                boundary_start, h, kernel_alpha, out):
    """First-order moving-least-squares density filter (Colagrossi & Landrini 2003, J. Comput.
    Phys. 191, 448; Dilts 1999; as in SPHysics):

        rho_i = sum_j m_j W^MLS_ij,  W^MLS_ij = (beta_0 + beta . (x_i - x_j)) W_ij,
        beta = A^-1 e_0,  A = sum_j W_ij (m_j/rho_j) [1, x_ij][1, x_ij]^T,

    which reproduces a linear density field exactly (Shepard only a constant one). A particle with a
    singular A (too few neighbours, e.g. a lone droplet) falls back to Shepard.

    The moment matrix is the same kind of fit as the mDBC wall density's
    (:func:`pysphysics.boundaries.mdbc._fitted_wall_density`), but the two are not one shared
    function: this one sums x_i - x_j in metres over both blocks into every entry of A (the upper
    and lower triangle each from its own products), that one sums x_j - x_g in units of h over the
    fluid only into one triangle and mirrors it. One accumulation for both would change the
    rounding of one of them.
    """
    kernel_id = literally(kernel_id)
    dim = literally(dim)
    inv_h = 1.0 / h
    m = dim + 1
    for i in prange(n_fluid):
        a = np.empty((m, m))
        beta = np.empty(m)
        vec = np.empty(m)
        out[i] = mls_particle(kernel_id, dim, i, pos, rho, mass, cell, ncell, reach, fluid_start,
                              boundary_start, inv_h, kernel_alpha, a, beta, vec)


_EVERY = Parameter("every", int, 30, None, "steps between filter passes", {"ge": 1})

#: The density filters (``physics.density_filter``): ``data["pass"]`` is the compiled pass.
DENSITY_FILTERS = Registry(
    "physics.density_filter", "density re-initialisation every few steps (SPHysics), an "
    "alternative or complement to density diffusion", "none", [
        Method("none", "no filter"),
        Method("shepard", "Shepard (zeroth-order) filter, see [physics.shepard]",
               parameters=(_EVERY,), table_doc='Parameters of density_filter = "shepard".',
               data={"pass": shepard_density}),
        Method("mls", "moving-least-squares (first-order) filter, see [physics.mls]",
               parameters=(_EVERY,), table_doc='Parameters of density_filter = "mls" (Colagrossi '
               "& Landrini 2003).", data={"pass": mls_density}),
    ])

"""Renormalised density gradients: the pass before the pair loop that the delta-SPH diffusion of
Antuono et al. (2010) reads (``physics.density_diffusion = "antuono"``, :mod:`pysphysics.terms`).

For each fluid particle i, over its fluid neighbours j (V_j = m_j/rho_j, grad_i W_ij = F r_ij):

    <grad rho>^L_i = L_i sum_j (rho_j - rho_i) grad_i W_ij V_j,
    L_i = [sum_j (r_j - r_i) (x) grad_i W_ij V_j]^-1

(Randles & Libersky 1996; Antuono, Colagrossi, Marrone & Molteni 2010, Comput. Phys. Commun.
181, 532, eq. 8). The renormalisation makes the gradient exact for a linear field wherever the
particles span the space around i, at a free surface too, where the kernel's support is cut
and the plain sum is not. A particle whose moment matrix is nearly singular (a droplet, a line of
spray: Hadamard ratio det(M)/prod(M_dd) below :data:`MIN_GRADIENT_RATIO`) gets a zero gradient,
where the diffusion falls back to Molteni & Colagrossi's. Walls get zero (the diffusion acts
between fluid particles only).
"""

from __future__ import annotations

import math

import numpy as np
from numba import literally, njit, prange

from .jit import CHUNK, INLINE, PARALLEL
from .kernels import kernel_gradient
from .neighbours import fill_row_ranges, separation

#: below this det(M)/prod(M_dd) the particles around i do not span the space (0.6-1 in the
#: bulk and at a flat free surface on a lattice; 0 for a row of particles)
MIN_GRADIENT_RATIO = 0.05


@njit(**INLINE)
def density_gradient_particle(kernel_id, dim, i, pos, rho, volume, nrows, inv_h, h,
                              kernel_alpha, ranges):
    """The renormalised density gradient of fluid particle ``i``, for every backend: a tuple
    (g_x, g_y, g_z) (g_y = 0 in 2D), zero where the moment matrix is nearly singular.
    ``volume`` = m/rho per particle; ``ranges`` (nrows, 2) the index ranges of the fluid in
    the ``nrows`` rows of cells around i (:func:`pysphysics.neighbours.fill_row_ranges`). The
    moment matrix is symmetric: six (3D) or three (2D) sums, solved by Cramer's rule."""
    mxx = 0.0
    mxy = 0.0
    mxz = 0.0
    myy = 0.0
    myz = 0.0
    mzz = 0.0
    gx = 0.0
    gy = 0.0
    gz = 0.0
    xi = pos[0, i]
    yi = pos[1, i]
    zi = pos[dim - 1, i]
    rho_i = rho[i]
    for row in range(nrows):
        for j in range(np.uint64(ranges[row, 0]), np.uint64(ranges[row, 1])):
            dx, dy, dz, r2 = separation(pos, xi, yi, zi, j, dim)
            fv = kernel_gradient(kernel_id, math.sqrt(r2) * inv_h, kernel_alpha, h) * volume[j]
            a = (rho[j] - rho_i) * fv
            gx += a * dx
            gz += a * dz
            # M = sum_j (r_j - r_i) (x) grad_i W_ij V_j = -sum_j F V_j r_ij (x) r_ij
            mxx -= fv * dx * dx
            mxz -= fv * dx * dz
            mzz -= fv * dz * dz
            if dim == 3:
                gy += a * dy
                mxy -= fv * dx * dy
                myy -= fv * dy * dy
                myz -= fv * dy * dz
    if dim == 2:
        diag = mxx * mzz
        det = diag - mxz * mxz
        if not (diag > 0.0 and det >= MIN_GRADIENT_RATIO * diag):
            return 0.0, 0.0, 0.0
        return (gx * mzz - gz * mxz) / det, 0.0, (gz * mxx - gx * mxz) / det
    # 3D: the cofactors of the symmetric matrix
    cxx = myy * mzz - myz * myz
    cxy = mxz * myz - mxy * mzz
    cxz = mxy * myz - mxz * myy
    diag = mxx * myy * mzz
    det = mxx * cxx + mxy * cxy + mxz * cxz
    if not (diag > 0.0 and det >= MIN_GRADIENT_RATIO * diag):
        return 0.0, 0.0, 0.0
    cyy = mxx * mzz - mxz * mxz
    cyz = mxy * mxz - mxx * myz
    czz = mxx * myy - mxy * mxy
    return ((cxx * gx + cxy * gy + cxz * gz) / det, (cxy * gx + cyy * gy + cyz * gz) / det,
            (cxz * gx + cyz * gy + czz * gz) / det)


@njit(**PARALLEL)
def renormalised_density_gradients(kernel_id, dim, pos, rho, volume, n_fluid, cell, ncell,
                                   reach, fluid_start, h, kernel_alpha, out, nthreads):
    """<grad rho>^L of every fluid particle into ``out`` (dim, n), zero for walls (the module
    docstring); ``volume`` = m/rho. Chunks of consecutive particles dealt round-robin to the
    ``nthreads`` threads, as the pair loop does; a cell's particles share its rows' index
    ranges."""
    kernel_id = literally(kernel_id)
    dim = literally(dim)
    inv_h = 1.0 / h
    n = rho.size
    nrows = (2 * reach + 1) ** (dim - 1)
    out[:, n_fluid:] = 0.0
    nchunks = (n_fluid + CHUNK - 1) // CHUNK
    for t in prange(nthreads):
        ranges = np.empty((nrows, 2), dtype=np.int64)
        for chunk in range(t, nchunks, nthreads):
            ranged_cell = -1
            for i in range(chunk * CHUNK, min(chunk * CHUNK + CHUNK, n_fluid)):
                if cell[i] != ranged_cell:
                    ranged_cell = cell[i]
                    fill_row_ranges(ranged_cell, ncell, dim, fluid_start, reach, nrows, ranges)
                gx, gy, gz = density_gradient_particle(kernel_id, dim, i, pos, rho, volume,
                                                       nrows, inv_h, h, kernel_alpha, ranges)
                out[0, i] = gx
                if dim == 3:
                    out[1, i] = gy
                out[dim - 1, i] = gz

"""The SPS (sub-particle scale) turbulence stress pass of the ``laminar_sps`` viscosity
(Dalrymple & Rogers 2006, Coastal Eng. 53, 141; as in DualSPHysics).

The stress of particle i needs its velocity gradient, a sum over its neighbours, and the pair loop
needs the stress of both particles of a pair: so the stress is a separate gather before the pair
loop, run by :meth:`pysphysics.scheme.Scheme.sps_stress`. The stress itself is the pure function
:func:`pysphysics.terms.sps_stress_over_rho`; its divergence is summed in
:func:`pysphysics.scheme.pair_rates`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import literally, njit, prange

from .jit import INLINE, PARALLEL
from .kernels import kernel_gradient
from .neighbours import block_row_range, cell_coords, separation
from .terms import sps_stress_over_rho


@njit(**INLINE)
def sps_particle(kernel_id, dim, i, pos, vel, rho, mass, cell, ncell, reach, fluid_start,
                 boundary_start, h, inv_h, kernel_alpha, delta, cs, ci):
    """The SPS stress tau/rho^2 of fluid particle ``i`` (:func:`sps_stress_pass`): six
    components (xx, xz, zz, xy, yy, yz), for every backend (the CUDA backend's kernel calls it
    per particle)."""
    nrows = (2 * reach + 1) ** (dim - 1)
    # g_ab = d u_a / d x_b as scalars (a heap array per particle would serialise the threads)
    gxx = gxy = gxz = gyx = gyy = gyz = gzx = gzy = gzz = 0.0
    xi = pos[0, i]
    yi = pos[1, i]
    zi = pos[dim - 1, i]
    cc = cell_coords(cell[i], ncell, dim)
    for row in range(2 * nrows):
        j0, j1 = block_row_range(cc, row, nrows, ncell, dim, fluid_start, boundary_start, reach)
        for j in range(np.uint64(j0), np.uint64(j1)):
            dx, dy, dz, r2 = separation(pos, xi, yi, zi, j, dim)
            f = kernel_gradient(kernel_id, math.sqrt(r2) * inv_h, kernel_alpha, h)
            vf = mass[j] / rho[j] * f
            dux = vf * (vel[0, j] - vel[0, i])
            duz = vf * (vel[dim - 1, j] - vel[dim - 1, i])
            gxx += dux * dx
            gxz += dux * dz
            gzx += duz * dx
            gzz += duz * dz
            if dim == 3:
                duy = vf * (vel[1, j] - vel[1, i])
                gxy += dux * dy
                gyx += duy * dx
                gyy += duy * dy
                gyz += duy * dz
                gzy += duz * dy
    t = sps_stress_over_rho(gxx, gxz, gzx, gzz, gxy, gyx, gyy, gyz, gzy, dim, delta, cs, ci)
    inv_rho = 1.0 / rho[i]
    return (t[0] * inv_rho, t[1] * inv_rho, t[2] * inv_rho, t[3] * inv_rho, t[4] * inv_rho,
            t[5] * inv_rho)


@njit(**PARALLEL)
def sps_stress_pass(kernel_id, dim, pos, vel, rho, mass, n_fluid, cell, ncell, reach, fluid_start,
                    boundary_start, h, kernel_alpha, delta, cs, ci, out):
    """Velocity gradient of each fluid particle, grad v_i = sum_j (m_j/rho_j) (v_j - v_i) (x)
    grad_i W_ij (fluid and wall neighbours), then its SPS stress tau/rho^2 into ``out`` (6, n);
    wall particles get zero stress."""
    kernel_id = literally(kernel_id)
    dim = literally(dim)
    inv_h = 1.0 / h
    for i in prange(n_fluid):
        t = sps_particle(kernel_id, dim, i, pos, vel, rho, mass, cell, ncell, reach, fluid_start,
                         boundary_start, h, inv_h, kernel_alpha, delta, cs, ci)
        for k in range(6):
            out[k, i] = t[k]
    for i in range(n_fluid, rho.size):
        for k in range(6):
            out[k, i] = 0.0

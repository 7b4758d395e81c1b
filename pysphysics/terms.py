"""Pair terms of the WCSPH equations, one small pure function each.

All take pair quantities (``r_ij = r_i - r_j``, ``v_ij = v_i - v_j``, the kernel gradient factor F
with ``grad_i W_ij = F r_ij``) and are inlined into the fused pair loop of :mod:`pysphysics.scheme`.
"""

from __future__ import annotations

from numba import njit

from .jit import INLINE, fmin

NO_VISCOSITY = 0
ARTIFICIAL_VISCOSITY = 1

#: Readable names used in case files -> internal code used to specialise the pair loop.
VISCOSITIES = {"none": NO_VISCOSITY, "artificial": ARTIFICIAL_VISCOSITY}


@njit(**INLINE)
def continuity_term(m_j, vdotr, f):
    """Contribution to d rho_i/dt = sum_j m_j v_ij . grad_i W_ij (Monaghan 1992, ARA&A 30, 543)."""
    return m_j * vdotr * f


@njit(**INLINE)
def pressure_term(p_over_rho2_i, p_over_rho2_j):
    """Symmetric pressure gradient factor P_i/rho_i^2 + P_j/rho_j^2 (Monaghan 1992, eq. 3.3)."""
    return p_over_rho2_i + p_over_rho2_j


@njit(**INLINE)
def artificial_viscosity(vdotr, r2, h, eta2, c_i, c_j, rho_i, rho_j, alpha, beta):
    """Monaghan artificial viscosity Pi_ij (Monaghan 1992, eq. 4.1; Monaghan & Gingold 1983).

    mu_ij = h v_ij.r_ij / (r_ij^2 + eta^2), Pi_ij = (-alpha c_ij mu_ij + beta mu_ij^2) / rho_ij for
    approaching pairs (v_ij.r_ij < 0), else 0; c_ij, rho_ij are pair means and eta^2 = 0.01 h^2.
    Written branch-free (mu clamped to <= 0) so the pair loop vectorises.
    """
    mu = fmin(h * vdotr / (r2 + eta2), 0.0)
    return (-alpha * 0.5 * (c_i + c_j) * mu + beta * mu * mu) * 2.0 / (rho_i + rho_j)

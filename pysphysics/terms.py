"""Pair terms of the WCSPH equations, one small pure function each.

All take pair quantities (``r_ij = r_i - r_j``, ``v_ij = v_i - v_j``, the kernel gradient factor F
with ``grad_i W_ij = F r_ij``) and are inlined into the fused pair loop of :mod:`pysphysics.scheme`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .jit import INLINE, fmin, real
from .registry import Method, Parameter, Registry

NO_VISCOSITY = 0
ARTIFICIAL_VISCOSITY = 1
LAMINAR_VISCOSITY = 2
LAMINAR_SPS = 3

#: plausible kinematic viscosity (m^2/s): from liquid metals (1e-7) to very viscous oils, honey and
#: glycerine mixtures (water: 1e-6; 1 m^2/s is a million times water)
PLAUSIBLE_VISCOSITY = (1e-8, 1.0)
#: plausible artificial viscosity coefficients: usual 0.01-0.1 (alpha), 0 (beta); 1 and 2 are
#: Monaghan's (1992) values for shocks; beyond 10 the "viscosity" is alpha h c0 / 8, over a million
#: times water
PLAUSIBLE_ARTIFICIAL = (None, 10.0)
_NU0 = Parameter("kinematic_viscosity", float, 1e-6, "m^2/s",
                 "kinematic viscosity nu0 (water at 20 C: 1e-6)",
                 {"gt": 0.0, "plausible": PLAUSIBLE_VISCOSITY})

#: The viscosity models (``physics.viscosity``): ``code`` specialises the pair loop.
VISCOSITIES = Registry("physics.viscosity", "viscosity model", "artificial", [
    Method("artificial", "Monaghan (1992) artificial viscosity, see [physics.artificial]",
           code=ARTIFICIAL_VISCOSITY, table_doc='Parameters of viscosity = "artificial" '
           "(Monaghan 1992).", parameters=(
               Parameter("alpha", float, 0.05, "-", "linear artificial viscosity coefficient",
                         {"ge": 0.0, "plausible": PLAUSIBLE_ARTIFICIAL}),
               Parameter("beta", float, 0.0, "-", "quadratic artificial viscosity coefficient",
                         {"ge": 0.0, "plausible": PLAUSIBLE_ARTIFICIAL}),
               Parameter("wall_factor", float, 1.0, "-", "factor on the artificial viscosity "
                         "between fluid and wall particles (DualSPHysics' ViscoBoundFactor): "
                         "1 = as between fluid particles, a friction of viscosity ~ alpha h c0 / 8 "
                         "on every wall; 0 = none, walls free-slip (the peers' pressure-"
                         "extrapolation walls carry no viscosity)", {"ge": 0.0, "le": 1.0}))),
    Method("laminar", "laminar viscosity of Lo & Shao (2002) / Morris (1997), see "
           "[physics.laminar]", code=LAMINAR_VISCOSITY,
           table_doc='Parameters of viscosity = "laminar" (Lo & Shao 2002).', parameters=(_NU0,)),
    Method("laminar_sps", "laminar viscosity plus sub-particle-scale turbulence (Dalrymple & "
           "Rogers 2006), see [physics.laminar_sps]", code=LAMINAR_SPS,
           table_doc='Parameters of viscosity = "laminar_sps" (Dalrymple & Rogers 2006; the SPS '
           "filter width is the particle spacing dx).", parameters=(
               _NU0,
               Parameter("smagorinsky", float, 0.12, "-", "Smagorinsky constant Cs",
                         {"gt": 0.0, "le": 1.0}),
               Parameter("blin", float, 0.0066, "-", "constant C_I of the isotropic SPS stress",
                         {"ge": 0.0, "le": 1.0}))),
    Method("none", "inviscid", code=NO_VISCOSITY),
])


@njit(**INLINE)
def continuity_term(mf_j, vdotr):
    """Contribution to d rho_i/dt = sum_j m_j v_ij . grad_i W_ij (Monaghan 1992, ARA&A 30, 543).

    With grad_i W_ij = F r_ij this is (m_j F) v_ij . r_ij; ``mf_j`` = m_j F is shared with the
    pressure term, so the pair loop multiplies by m_j once.
    """
    return mf_j * vdotr


@njit(**INLINE)
def pressure_term(p_over_rho2_i, p_over_rho2_j):
    """Symmetric pressure gradient factor P_i/rho_i^2 + P_j/rho_j^2 (Monaghan 1992, eq. 3.3)."""
    return p_over_rho2_i + p_over_rho2_j


@njit(**INLINE)
def artificial_viscosity(w, inv_rho_sum, two_h, c_i, c_j, half_alpha, half_beta):
    """Monaghan artificial viscosity Pi_ij (Monaghan 1992, eq. 4.1; Monaghan & Gingold 1983).

    mu_ij = h v_ij.r_ij / (r_ij^2 + eta^2), Pi_ij = (-alpha c_ij mu_ij + beta mu_ij^2) / rho_ij for
    approaching pairs (v_ij.r_ij < 0), else 0; c_ij, rho_ij are pair means and eta^2 = 0.01 h^2.
    With the means written out and m = 2 mu_ij:

        Pi_ij = m (beta/2 m - alpha/2 (c_i + c_j)) / (rho_i + rho_j),

    which takes ``w`` = v_ij.r_ij / (r^2 + eta^2) (the viscous time-step condition uses |w| too),
    ``inv_rho_sum`` = 1/(rho_i + rho_j) (from ``pair_reciprocals``' one division) and the constants
    2h, alpha/2, beta/2: fewer multiplications per pair, the pair loop's bound on AVX2 machines.
    Written branch-free (m clamped to <= 0) so the pair loop vectorises.
    """
    m = fmin(two_h * w, real(w, 0.0))
    return m * (half_beta * m - half_alpha * (c_i + c_j)) * inv_rho_sum


@njit(**INLINE)
def pair_reciprocals(r2e, rho_sum):
    """1/(r^2 + eta^2), 1/(rho_i + rho_j) and 1/((r^2 + eta^2)(rho_i + rho_j)) from one division.

    The viscous terms need both reciprocals, and 1/(a b) times b or a gives each of them for the
    price of one division (divisions were 3 of the 4 divide/sqrt instructions per pair before).
    """
    both = real(r2e, 1.0) / (r2e * rho_sum)
    return both * rho_sum, both * r2e, both


@njit(**INLINE)
def laminar_viscosity(mf_j, r2, inv_both, nu0):
    """Laminar viscous term of Lo & Shao (2002, Appl. Ocean Res. 24, 275), after Morris et al.
    (1997, J. Comput. Phys. 136, 214): the factor L_ij with

        (d v_i/dt)_visc = sum_j m_j 4 nu0 (r_ij . grad_i W_ij) / ((rho_i + rho_j)(r_ij^2 + eta^2)) v_ij
                        = sum_j L_ij v_ij,   L_ij = 4 nu0 m_j F r^2 / ((rho_i + rho_j)(r^2 + eta^2)),

    (grad_i W = F r_ij, F <= 0: the term opposes the relative velocity); ``mf_j`` = m_j F and
    ``inv_both`` = 1/((rho_i + rho_j)(r^2 + eta^2)).
    """
    return real(r2, 4.0) * nu0 * mf_j * r2 * inv_both


@njit(**INLINE)
def sps_stress_over_rho(gxx, gxz, gzx, gzz, gxy, gyx, gyy, gyz, gzy, dim, delta, cs, ci):
    """Sub-particle-scale stress tau/rho of Dalrymple & Rogers (2006, Coastal Eng. 53, 141), from
    the velocity gradient g_ab = d u_a / d x_b (Smagorinsky closure, as in SPHysics/DualSPHysics):

        S = (g + g^T)/2,  |S| = sqrt(2 S:S),  nu_t = (Cs Delta)^2 |S|,
        tau/rho = 2 nu_t (S - tr(S)/3 I) - (2/3) C_I Delta^2 |S|^2 I.

    Returns the components (xx, xz, zz, xy, yy, yz) (the y ones are 0 in 2D).
    """
    sxx = gxx
    szz = gzz
    sxz = 0.5 * (gxz + gzx)
    syy = 0.0
    sxy = 0.0
    syz = 0.0
    if dim == 3:
        syy = gyy
        sxy = 0.5 * (gxy + gyx)
        syz = 0.5 * (gyz + gzy)
    ss = sxx * sxx + syy * syy + szz * szz + 2.0 * (sxy * sxy + sxz * sxz + syz * syz)
    s_norm = math.sqrt(2.0 * ss)  # np.sqrt: no CUDA lowering
    nu_t = (cs * delta) ** 2 * s_norm
    iso = (sxx + syy + szz) / 3.0
    k_iso = (2.0 / 3.0) * ci * delta * delta * s_norm * s_norm
    return (2.0 * nu_t * (sxx - iso) - k_iso, 2.0 * nu_t * sxz, 2.0 * nu_t * (szz - iso) - k_iso,
            2.0 * nu_t * sxy, 2.0 * nu_t * (syy - iso) - k_iso, 2.0 * nu_t * syz)


NO_DIFFUSION = 0
MOLTENI_COLAGROSSI = 1
FOURTAKAS = 2
ANTUONO = 3

_DELTA = Parameter("delta", float, 0.1, "-", "diffusion coefficient delta", {"ge": 0.0, "le": 1.0})

#: The density diffusion terms (``physics.density_diffusion``): ``code`` specialises the pair loop.
DENSITY_DIFFUSIONS = Registry(
    "physics.density_diffusion", "density diffusion term in the continuity equation (smooths the "
    "pressure noise of weakly-compressible SPH)", "fourtakas", [
        Method("fourtakas", "Fourtakas et al. (2019) delta-SPH with the hydrostatic part removed, "
               "see [physics.fourtakas]", code=FOURTAKAS, parameters=(_DELTA,),
               table_doc='Parameters of density_diffusion = "fourtakas" (Fourtakas et al. 2019).'),
        Method("molteni_colagrossi", "Molteni & Colagrossi (2009) delta-SPH, see "
               "[physics.molteni_colagrossi]", code=MOLTENI_COLAGROSSI, parameters=(_DELTA,),
               table_doc='Parameters of density_diffusion = "molteni_colagrossi" (Molteni & '
               "Colagrossi 2009)."),
        Method("antuono", "Antuono et al. (2010) delta-SPH: the linear part of the density "
               "field (renormalised gradients, one more pass over the fluid's neighbours) taken "
               "out, so the term is second order everywhere, at a free surface too, where the "
               "other two act on a wave's pressure field at first order; see [physics.antuono]",
               code=ANTUONO, parameters=(_DELTA,),
               table_doc='Parameters of density_diffusion = "antuono" (Antuono et al. 2010).'),
        Method("none", "no diffusion", code=NO_DIFFUSION),
    ])


@njit(**INLINE)
def density_diffusion(rho_i, rho_j, v_j, f, r2, inv_r2e, dz, minus_two_delta_h_c0, hydrostatic_coef,
                      fourtakas, antuono, linear_part):
    """delta-SPH density diffusion, fluid-fluid pairs: the term added to d rho_i/dt.

    Molteni & Colagrossi (2009, CPC 180, 861):
        D_i = delta h c0 sum_j psi_ij . grad_i W_ij m_j/rho_j,
        psi_ij = 2 (rho_j - rho_i) r_ji / (r_ij^2 + eta^2);
    with grad_i W = F r_ij, psi_ij . grad_i W_ij = -2 (rho_j - rho_i) F r^2 / (r^2 + eta^2).
    Fourtakas et al. (2019, Comput. Fluids 190, 346) diffuse only the dynamic part,
    rho_j - rho_i - rho^H_ji, with the hydrostatic difference
    rho^H_ji = rho0 [(1 + x)^(1/gamma) - 1],  x = rho0 g z_ij / B  (z_ij = z_i - z_j),
    so still water is not pushed away from its hydrostatic state. The power is replaced by its
    expansion to second order in x, rho0 (x/gamma)(1 + (1/gamma - 1) x/2) (relative error
    ~1.4 x^2, x <= 2h/H * gamma/coef^2; 1e-5 at the default resolution): a pow per pair would keep
    the loop from vectorising. In z_ij the expansion is z_ij (a + b z_ij), ``hydrostatic_coef``
    = (a, b) = (rho0^2 g/(gamma B), rho0^3 g^2 (1/gamma - 1)/(2 gamma B^2)) (see
    ``Scheme.hydrostatic_coefficients``); ``v_j`` = m_j/rho_j (precomputed per particle: a load
    instead of a division per pair), ``inv_r2e`` = 1/(r^2 + eta^2) and ``minus_two_delta_h_c0``
    = -2 delta h c0 (0 for pairs the term skips).

    Antuono et al. (2010, CPC 181, 532) take the linear part of the field out of psi instead:
        psi_ij = 2 (rho_j - rho_i) r_ji / r_ij^2 - (<grad rho>^L_i + <grad rho>^L_j),
    <grad rho>^L the renormalised gradients (:mod:`pysphysics.gradients`), so psi vanishes for
    a linear field even where the kernel's support is cut by a free surface. There Molteni &
    Colagrossi's term is first order, delta c0 d rho/dn whatever h (the sum of r_ji (r_ji . grad
    W)/r^2 no longer cancels), and it damps a wave's dynamic pressure at every resolution
    (docs/waves.md, "The standing wave"). With ``antuono``, ``linear_part`` =
    (<grad rho>_i + <grad rho>_j) . r_ij / 2: psi_ij . grad_i W_ij = -2 F (drho + linear_part).
    """
    drho = rho_j - rho_i
    if fourtakas:
        drho -= dz * (hydrostatic_coef[0] + hydrostatic_coef[1] * dz)
    if antuono:  # both parts under the same r^2/(r^2 + eta^2): a linear field gives 0
        return minus_two_delta_h_c0 * (drho + linear_part) * (f * v_j) * (r2 * inv_r2e)
    return minus_two_delta_h_c0 * drho * (f * v_j) * (r2 * inv_r2e)

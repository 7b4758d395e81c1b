"""Smoothing kernels W(r, h) with support 2h, in 2D and 3D.

Each kernel provides its normalisation constant ``alpha_D`` (so that the integral of W over space is
one), its value as a function of ``q = r/h`` and a *gradient factor* F with
``grad_i W(r_ij) = F(r_ij) * r_ij`` (``r_ij = r_i - r_j``), which avoids dividing by r in the pair loop.

References
----------
- Wendland (1995), Adv. Comput. Math. 4, 389-396; normalisation as in Dehnen & Aly (2012),
  MNRAS 425, 1068: 2D ``7/(4 pi h^2)``, 3D ``21/(16 pi h^3)`` for W = alpha (1 - q/2)^4 (2q + 1).
- Monaghan & Lattanzio (1985), A&A 149, 135 (cubic B-spline): 2D ``10/(7 pi h^2)``, 3D ``1/(pi h^3)``.
- Morris, Fox & Zhu (1997), J. Comput. Phys. 136, 214 (quintic spline, support 3h): 2D
  ``7/(478 pi h^2)``, 3D ``1/(120 pi h^3)``.
"""

from __future__ import annotations

import math

from numba import njit

from .jit import INLINE, fmax, real
from .registry import Method, Registry

WENDLAND_C2 = 0
CUBIC_SPLINE = 1
QUINTIC_SPLINE = 2

#: The kernels (``physics.kernel``): ``code`` specialises the compiled loops, ``data["support"]``
#: is the support radius in units of h (it also sets the automatic number of wall layers).
KERNELS = Registry("physics.kernel", "smoothing kernel", "wendland_c2", [
    Method("wendland_c2", "Wendland (1995) C2 kernel, support 2h", code=WENDLAND_C2,
           data={"support": 2.0}),
    Method("cubic_spline", "Monaghan & Lattanzio (1985) cubic B-spline, support 2h",
           code=CUBIC_SPLINE, data={"support": 2.0}),
    Method("quintic_spline", "Morris et al. (1997) quintic spline, support 3h (wider, ~2.2x the "
           "neighbours)", code=QUINTIC_SPLINE, data={"support": 3.0}),
])


def support_radius(kernel: str) -> float:
    """Support radius of ``kernel`` in units of h (W = 0 beyond it)."""
    return KERNELS[kernel].data["support"]


def kernel_normalisation(kernel: str, h: float, dim: int) -> float:
    """alpha_D such that the integral of W over R^dim is 1."""
    if dim not in (2, 3):
        raise ValueError(f"dim must be 2 or 3, got {dim}")
    if kernel == "wendland_c2":
        return 7.0 / (4.0 * math.pi * h**2) if dim == 2 else 21.0 / (16.0 * math.pi * h**3)
    if kernel == "cubic_spline":
        return 10.0 / (7.0 * math.pi * h**2) if dim == 2 else 1.0 / (math.pi * h**3)
    if kernel == "quintic_spline":
        return 7.0 / (478.0 * math.pi * h**2) if dim == 2 else 1.0 / (120.0 * math.pi * h**3)
    raise ValueError(f"unknown kernel {kernel!r}; expected one of {', '.join(KERNELS.names)}")


@njit(**INLINE)
def wendland_c2(q, alpha):
    """Wendland C2: W = alpha (1 - q/2)^4 (2q + 1) for q < 2, else 0."""
    t = fmax(real(q, 1.0) - real(q, 0.5) * q, real(q, 0.0))
    return alpha * t * t * t * t * (real(q, 2.0) * q + real(q, 1.0))


@njit(**INLINE)
def wendland_c2_gradient(q, alpha, h):
    """Gradient factor F of Wendland C2: dW/dr = -5 alpha q (1 - q/2)^3 / h, so F = -5 alpha (1-q/2)^3 / h^2."""
    # clamped, not branched: the pair loop stays vectorised
    t = fmax(real(q, 1.0) - real(q, 0.5) * q, real(q, 0.0))
    return -real(q, 5.0) * alpha * t * t * t / (h * h)


@njit(**INLINE)
def cubic_spline(q, alpha):
    """Cubic B-spline: alpha (1 - 3q^2/2 + 3q^3/4) for q < 1, alpha (2 - q)^3 / 4 for 1 <= q < 2."""
    if q < real(q, 1.0):
        return alpha * (real(q, 1.0) - real(q, 1.5) * q * q + real(q, 0.75) * q * q * q)
    t = fmax(real(q, 2.0) - q, real(q, 0.0))
    return alpha * real(q, 0.25) * t * t * t


@njit(**INLINE)
def cubic_spline_gradient(q, alpha, h):
    """Gradient factor F = (dW/dq) / (h^2 q): alpha(-3 + 9q/4)/h^2 for q < 1, -3 alpha (2-q)^2/(4 q h^2) after."""
    if q < real(q, 1.0):
        return alpha * (-real(q, 3.0) + real(q, 2.25) * q) / (h * h)
    t = fmax(real(q, 2.0) - q, real(q, 0.0))
    return -real(q, 0.75) * alpha * t * t / (q * h * h)


@njit(**INLINE)
def quintic_spline(q, alpha):
    """Quintic spline: alpha [(3-q)^5 - 6 (2-q)^5 + 15 (1-q)^5], each bracket taken as 0 when
    negative (support 3h)."""
    a = fmax(real(q, 3.0) - q, real(q, 0.0))
    b = fmax(real(q, 2.0) - q, real(q, 0.0))
    c = fmax(real(q, 1.0) - q, real(q, 0.0))
    a2, b2, c2 = a * a, b * b, c * c
    return alpha * (a2 * a2 * a - real(q, 6.0) * b2 * b2 * b + real(q, 15.0) * c2 * c2 * c)


@njit(**INLINE)
def quintic_spline_gradient(q, alpha, h):
    """Gradient factor F = (dW/dq)/(h^2 q), dW/dq = -5 alpha [(3-q)^4 - 6 (2-q)^4 + 15 (1-q)^4];
    dW/dq vanishes exactly at q = 0 (-405 + 480 - 75), so q is floored to keep F finite there."""
    a = fmax(real(q, 3.0) - q, real(q, 0.0))
    b = fmax(real(q, 2.0) - q, real(q, 0.0))
    c = fmax(real(q, 1.0) - q, real(q, 0.0))
    a2, b2, c2 = a * a, b * b, c * c
    dwdq = -real(q, 5.0) * alpha * (a2 * a2 - real(q, 6.0) * b2 * b2 + real(q, 15.0) * c2 * c2)
    return dwdq / (fmax(q, real(q, 1e-12)) * h * h)


@njit(**INLINE)
def kernel_value(kernel_id, q, alpha):
    """W for the kernel selected by ``kernel_id`` (a compile-time constant in the pair loop)."""
    if kernel_id == WENDLAND_C2:
        return wendland_c2(q, alpha)
    if kernel_id == QUINTIC_SPLINE:
        return quintic_spline(q, alpha)
    return cubic_spline(q, alpha)


@njit(**INLINE)
def support_q2(kernel_id):
    """(r / h)^2 at the edge of the support of the kernel selected by ``kernel_id`` (W = 0 at
    and beyond it), for the passes that skip a candidate outside it (compile-time constant)."""
    if kernel_id == QUINTIC_SPLINE:
        return 9.0
    return 4.0


@njit(**INLINE)
def kernel_gradient(kernel_id, q, alpha, h):
    """Gradient factor F (``grad W = F r_ij``) for the kernel selected by ``kernel_id``."""
    if kernel_id == WENDLAND_C2:
        return wendland_c2_gradient(q, alpha, h)
    if kernel_id == QUINTIC_SPLINE:
        return quintic_spline_gradient(q, alpha, h)
    return cubic_spline_gradient(q, alpha, h)

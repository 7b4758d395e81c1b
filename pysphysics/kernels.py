"""Smoothing kernels W(r, h) with support 2h, in 2D and 3D.

Each kernel provides its normalisation constant ``alpha_D`` (so that the integral of W over space is
one), its value as a function of ``q = r/h`` and a *gradient factor* F with
``grad_i W(r_ij) = F(r_ij) * r_ij`` (``r_ij = r_i - r_j``), which avoids dividing by r in the pair loop.

References
----------
- Wendland (1995), Adv. Comput. Math. 4, 389-396; normalisation as in Dehnen & Aly (2012),
  MNRAS 425, 1068: 2D ``7/(4 pi h^2)``, 3D ``21/(16 pi h^3)`` for W = alpha (1 - q/2)^4 (2q + 1).
- Monaghan & Lattanzio (1985), A&A 149, 135 (cubic B-spline): 2D ``10/(7 pi h^2)``, 3D ``1/(pi h^3)``.
"""

from __future__ import annotations

import math

from numba import njit

from .jit import INLINE, fmax

WENDLAND_C2 = 0
CUBIC_SPLINE = 1

#: Readable names used in case files -> internal code used to specialise the compiled pair loop.
KERNELS = {"wendland_c2": WENDLAND_C2, "cubic_spline": CUBIC_SPLINE}

SUPPORT_RADIUS = 2.0  # in units of h, for every kernel here


def kernel_normalisation(kernel: str, h: float, dim: int) -> float:
    """alpha_D such that the integral of W over R^dim is 1."""
    if dim not in (2, 3):
        raise ValueError(f"dim must be 2 or 3, got {dim}")
    if kernel == "wendland_c2":
        return 7.0 / (4.0 * math.pi * h**2) if dim == 2 else 21.0 / (16.0 * math.pi * h**3)
    if kernel == "cubic_spline":
        return 10.0 / (7.0 * math.pi * h**2) if dim == 2 else 1.0 / (math.pi * h**3)
    raise ValueError(f"unknown kernel {kernel!r}; expected one of {sorted(KERNELS)}")


@njit(**INLINE)
def wendland_c2(q, alpha):
    """Wendland C2: W = alpha (1 - q/2)^4 (2q + 1) for q < 2, else 0."""
    t = fmax(1.0 - 0.5 * q, 0.0)
    return alpha * t * t * t * t * (2.0 * q + 1.0)


@njit(**INLINE)
def wendland_c2_gradient(q, alpha, h):
    """Gradient factor F of Wendland C2: dW/dr = -5 alpha q (1 - q/2)^3 / h, so F = -5 alpha (1-q/2)^3 / h^2."""
    t = fmax(1.0 - 0.5 * q, 0.0)  # clamped, not branched: the pair loop stays vectorised
    return -5.0 * alpha * t * t * t / (h * h)


@njit(**INLINE)
def cubic_spline(q, alpha):
    """Cubic B-spline: alpha (1 - 3q^2/2 + 3q^3/4) for q < 1, alpha (2 - q)^3 / 4 for 1 <= q < 2."""
    if q < 1.0:
        return alpha * (1.0 - 1.5 * q * q + 0.75 * q * q * q)
    t = fmax(2.0 - q, 0.0)
    return alpha * 0.25 * t * t * t


@njit(**INLINE)
def cubic_spline_gradient(q, alpha, h):
    """Gradient factor F = (dW/dq) / (h^2 q): alpha(-3 + 9q/4)/h^2 for q < 1, -3 alpha (2-q)^2/(4 q h^2) after."""
    if q < 1.0:
        return alpha * (-3.0 + 2.25 * q) / (h * h)
    t = fmax(2.0 - q, 0.0)
    return -0.75 * alpha * t * t / (q * h * h)


@njit(**INLINE)
def kernel_value(kernel_id, q, alpha):
    """W for the kernel selected by ``kernel_id`` (a compile-time constant in the pair loop)."""
    if kernel_id == WENDLAND_C2:
        return wendland_c2(q, alpha)
    return cubic_spline(q, alpha)


@njit(**INLINE)
def kernel_gradient(kernel_id, q, alpha, h):
    """Gradient factor F (``grad W = F r_ij``) for the kernel selected by ``kernel_id``."""
    if kernel_id == WENDLAND_C2:
        return wendland_c2_gradient(q, alpha, h)
    return cubic_spline_gradient(q, alpha, h)

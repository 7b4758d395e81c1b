"""Tait equation of state for weakly-compressible SPH.

p = B [(rho/rho0)^gamma - 1],  B = c0^2 rho0 / gamma,  c(rho) = c0 (rho/rho0)^((gamma-1)/2)
(Batchelor 1967; Monaghan 1994, J. Comput. Phys. 110, 399). c0 is chosen about ten times the largest
flow speed, c0 = coefficient * sqrt(g H), which keeps density variations near 1 % (Mach 0.1).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .jit import INLINE, PARALLEL


def speed_of_sound(coefficient: float, g: float, height: float) -> float:
    """c0 = coefficient * sqrt(g H) (m/s)."""
    return coefficient * math.sqrt(g * height)


def tait_b(rho0: float, c0: float, gamma: float) -> float:
    """B = c0^2 rho0 / gamma (Pa)."""
    return c0 * c0 * rho0 / gamma


@njit(**INLINE)
def _power(x, gamma):
    """x^gamma; for the usual gamma = 7 as products, which vectorise (pow does not)."""
    if gamma == 7.0:
        x3 = x * x * x
        return x3 * x3 * x
    return x ** gamma


@njit(**INLINE)
def tait_pressure(rho, rho0, b, gamma):
    """p = B [(rho/rho0)^gamma - 1] (Pa)."""
    return b * (_power(rho / rho0, gamma) - 1.0)


@njit(**INLINE)
def tait_sound_speed(rho, rho0, c0, gamma):
    """c = c0 (rho/rho0)^((gamma - 1)/2) (m/s)."""
    x = rho / rho0
    if gamma == 7.0:
        return c0 * x * x * x
    return c0 * x ** (0.5 * (gamma - 1.0))


def tait_density(p, rho0: float, b: float, gamma: float):
    """Inverse of the Tait equation: rho = rho0 (1 + p/B)^(1/gamma)."""
    return rho0 * (1.0 + np.asarray(p) / b) ** (1.0 / gamma)


def hydrostatic_density(depth, rho0: float, b: float, gamma: float, g: float):
    """Density of the exact weakly-compressible hydrostatic equilibrium at ``depth`` below the surface.

    Integrating dp/dz = -rho g with the Tait law gives
    (rho/rho0)^(gamma-1) = 1 + (gamma-1) rho0 g d / (gamma B)  (see shared/refdata/hydrostatic_exact_profiles).
    Starting a run from it avoids the pressure wave an initially uniform density would launch.
    """
    depth = np.maximum(np.asarray(depth, dtype=float), 0.0)
    return rho0 * (1.0 + (gamma - 1.0) * rho0 * g * depth / (gamma * b)) ** (1.0 / (gamma - 1.0))


@njit(**INLINE)
def pressure_terms(r, rho0, b, gamma, c0):
    """What the pair loop reads of one particle's equation of state: ``(p, p/rho^2, c)``; for
    every backend (the CUDA backend's kernel calls it per particle)."""
    pi = tait_pressure(r, rho0, b, gamma)
    return pi, pi / (r * r), tait_sound_speed(r, rho0, c0, gamma)


@njit(**PARALLEL)
def update_pressure_terms(rho, rho0, b, gamma, c0, p, p_over_rho2, sound):
    """Per-particle EOS pass before the pair loop: p, p/rho^2 and the sound speed c."""
    for i in prange(rho.size):
        p[i], p_over_rho2[i], sound[i] = pressure_terms(rho[i], rho0, b, gamma, c0)

"""Quantities every part of a run derives from the case, computed here and only here.

The smoothing length, the particle mass, the speed of sound and the Tait constant, the wall layers
and the computational domain are read by the case assembly, the scheme, the observers and the
post-processing: each is one function of the case so that no two rooms can disagree about it.

- ``h = h_factor dx`` (m);
- ``m = rho0 dx^dim`` (kg; kg per metre of depth in 2D);
- ``c0 = coefficient sqrt(g H)`` (m/s), ``B = c0^2 rho0 / gamma`` (Pa) (Monaghan 1994;
  :mod:`pysphysics.eos`);
- the wall layers: enough to cover the kernel support, ``ceil(support / dx)``, unless the case
  gives ``boundaries.layers``;
- the domain: the tank and its walls, one support beyond, and :data:`HEADROOM` above for splashes.
"""

from __future__ import annotations

import math

from .kernels import support_radius

# Room above the tank walls for splashes before particles are clamped into the top cells (m, as a
# fraction of the tank height). Clamped particles are still handled correctly, only more slowly.
HEADROOM = 0.5


def smoothing_length(case) -> float:
    """h = h_factor dx (m)."""
    return case.resolution.h_factor * case.resolution.dx


def particle_mass(case) -> float:
    """m = rho0 dx^dim (kg; per metre of depth in 2D): a particle of the initial lattice."""
    return case.fluid.rho0 * case.resolution.dx ** case.case.dimensions


def min_wall_layers(h_factor: float, kernel: str = "wendland_c2") -> int:
    """Wall layers that cover the kernel support: ceil(support_radius * h_factor) (in dx)."""
    return max(1, math.ceil(support_radius(kernel) * h_factor - 1e-9))


def wall_layers(case) -> int:
    """``boundaries.layers``, or (0) the layers that cover the kernel support."""
    return case.boundaries.layers or min_wall_layers(case.resolution.h_factor, case.physics.kernel)

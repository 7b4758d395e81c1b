"""A damping (sponge) zone that absorbs waves near the far end of a tank.

Fluid velocities in the zone ``x0 <= x <= x1`` are relaxed after every step,

    v <- v exp(-sigma(x) dt),   sigma(x) = sigma_max ((x - x0) / (x1 - x0))^2,

a sponge layer in the sense of Israeli & Orszag (1981, J. Comput. Phys. 41, 115): the rate grows
smoothly from zero, so the zone's entrance reflects little, and the waves lose their energy over its
length (DualSPHysics offers the same kind of velocity-relaxation zone). With sigma_max of the order
of the wave's angular frequency and a zone one wavelength long, the amplitude of a wave that
crosses the zone and comes back is reduced by roughly exp(-2 sigma_max L / (3 c_g)), below 2 %.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..jit import INLINE, SERIAL

_EMPTY = np.zeros((1, 0))  # no n-1 velocity


@njit(**INLINE)
def relaxation(x, x0, inv_len, rate_max, dt):
    """The factor exp(-sigma(x) dt) on a velocity at ``x`` >= x0 (module docstring), for every
    backend."""
    xi = min((x - x0) * inv_len, 1.0)
    return math.exp(-rate_max * xi * xi * dt)


@njit(**SERIAL)
def relax_velocities(pos, vel, n_fluid, x0, x1, rate_max, dt, extra_vel):
    """Multiply the velocity (and the n-1 velocity of two-step schemes, when given) of the fluid
    particles in [x0, x1] by exp(-sigma(x) dt); returns how many were damped."""
    inv_len = 1.0 / (x1 - x0)
    dim = pos.shape[0]
    has_extra = extra_vel.shape[1] == pos.shape[1]
    count = 0
    for i in range(n_fluid):
        x = pos[0, i]
        if x < x0:
            continue
        f = relaxation(x, x0, inv_len, rate_max, dt)
        for d in range(dim):
            vel[d, i] *= f
            if has_extra:
                extra_vel[d, i] *= f
        count += 1
    return count


@dataclass(frozen=True)
class DampingZone:
    """Velocity relaxation over x0..x1 (m) at a peak rate ``rate`` (1/s)."""

    x0: float
    x1: float
    rate: float

    def __post_init__(self):
        if not self.x1 > self.x0:
            raise ValueError("damping zone needs x1 > x0")

    def apply(self, particles, dt: float):
        extra = particles.extras.get("vel_prev")
        if extra is None:
            extra = _EMPTY
        return relax_velocities(particles.pos, particles.vel, particles.n_fluid, self.x0, self.x1,
                                self.rate, dt, extra)


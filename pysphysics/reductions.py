"""The step's reductions over the particles: what the time step and the guards need from the rates.

Compiled without fastmath (``GUARD`` flags): fastmath lets LLVM assume that no value is NaN or Inf
and would delete the very checks these reductions make.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .jit import GUARD, INLINE_GUARD


@njit(**INLINE_GUARD)
def fluid_squares(acc, vel, rho, i):
    """``(|a_i|^2, |v_i|^2, finite)`` of fluid particle ``i``: finite is False when its
    acceleration, velocity or density is NaN or infinite. For every backend."""
    a2 = 0.0
    v2 = 0.0
    for d in range(acc.shape[0]):
        a2 += acc[d, i] * acc[d, i]
        v2 += vel[d, i] * vel[d, i]
    # math.isfinite: np.isfinite has no CUDA lowering
    return a2, v2, math.isfinite(a2) and math.isfinite(v2) and math.isfinite(rho[i])


@njit(**GUARD)
def step_maxima(acc, vel, rho, sound, visc_max, n_fluid):
    """Maxima for the time step and the guards: max |a|, |v|, c over fluid, max visc_max over all,
    and the number of particles with a non-finite acceleration, velocity or density.

    Compiled without fastmath: fastmath lets LLVM assume no NaN and would delete the check.
    """
    amax = 0.0
    vmax = 0.0
    cmax = 0.0
    nonfinite = 0
    for i in range(n_fluid):
        a2, v2, finite = fluid_squares(acc, vel, rho, i)
        if not finite:
            nonfinite += 1
            continue
        amax = max(amax, a2)
        vmax = max(vmax, v2)
        cmax = max(cmax, sound[i])
    mu = 0.0
    for i in range(visc_max.size):
        if np.isfinite(visc_max[i]):
            mu = max(mu, visc_max[i])
        else:
            nonfinite += 1
    return np.sqrt(amax), np.sqrt(vmax), cmax, mu, nonfinite

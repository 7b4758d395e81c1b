"""Dense linear algebra small enough to run per particle inside compiled loops.

The first-order (linear) kernel fits, the MLS density filter
(:func:`pysphysics.filters.mls_density`) and the mDBC wall density
(:mod:`pysphysics.boundaries.mdbc`), each solve one (dim + 1) x (dim + 1) moment system per
particle: too small for LAPACK's call overhead, and solved inside ``prange`` loops, where a call
into numpy.linalg would allocate per particle.
"""

from __future__ import annotations

from numba import njit

from .jit import SERIAL


@njit(**SERIAL)
def solve_small(a, b):
    """Solve a x = b in place for n <= 4 by Gaussian elimination with partial pivoting; returns
    False when a is singular (relative pivot below 1e-10)."""
    n = b.size
    scale = 0.0
    for r in range(n):
        for c in range(n):
            scale = max(scale, abs(a[r, c]))
    if scale == 0.0:
        return False
    for k in range(n):
        piv = k
        for r in range(k + 1, n):
            if abs(a[r, k]) > abs(a[piv, k]):
                piv = r
        if abs(a[piv, k]) < 1e-10 * scale:
            return False
        if piv != k:
            for c in range(n):
                a[k, c], a[piv, c] = a[piv, c], a[k, c]
            b[k], b[piv] = b[piv], b[k]
        for r in range(k + 1, n):
            fac = a[r, k] / a[k, k]
            for c in range(k, n):
                a[r, c] -= fac * a[k, c]
            b[r] -= fac * b[k]
    for k in range(n - 1, -1, -1):
        acc = b[k]
        for c in range(k + 1, n):
            acc -= a[k, c] * b[c]
        b[k] = acc / a[k, k]
    return True

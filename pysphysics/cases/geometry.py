"""Geometry primitives: particles on a Cartesian lattice of spacing dx.

Conventions: the vertical is the last coordinate; a solid surface lies half a spacing from the
centres of the particles on either side of it, so a fluid box ``[0, L]`` holds exactly ``L/dx``
particles per row and wall particles of a tank start at ``-dx/2`` outside it.
"""

from __future__ import annotations

import numpy as np


def lattice_count(length: float, dx: float) -> int:
    """Number of lattice spacings that fit in ``length`` (rounded to the nearest integer)."""
    return int(round(length / dx))


def fill_box(lower, upper, dx: float) -> np.ndarray:
    """Particle centres filling the box ``lower..upper``: ``(n, dim)``, at ``lower + (k + 1/2) dx``."""
    lower = np.asarray(lower, dtype=float)
    upper = np.asarray(upper, dtype=float)
    counts = [lattice_count(u - l, dx) for l, u in zip(lower, upper)]
    axes = [lower[d] + (np.arange(counts[d]) + 0.5) * dx for d in range(lower.size)]
    grid = np.meshgrid(*axes, indexing="ij")
    return np.stack([g.ravel() for g in grid], axis=1)


def tank_walls(lower, upper, dx: float, layers: int, open_top: bool = True) -> np.ndarray:
    """Wall particles around the inner box ``lower..upper``: ``layers`` rows outside every face
    (the top face too unless ``open_top``), corners filled. Returns ``(n, dim)`` centres."""
    lower = np.asarray(lower, dtype=float)
    upper = np.asarray(upper, dtype=float)
    dim = lower.size
    counts = [lattice_count(u - l, dx) for l, u in zip(lower, upper)]
    axes = []
    for d in range(dim):
        top = counts[d] + (0 if (open_top and d == dim - 1) else layers)
        axes.append(lower[d] + (np.arange(-layers, top) + 0.5) * dx)
    grid = np.meshgrid(*axes, indexing="ij")
    pts = np.stack([g.ravel() for g in grid], axis=1)
    inside = np.all((pts > lower) & (pts < upper), axis=1)
    return pts[~inside]


def distance_to_box(points, lower, upper) -> np.ndarray:
    """Euclidean distance of each point to the axis-aligned box (0 inside)."""
    points = np.asarray(points, dtype=float)
    gap = np.maximum(np.maximum(np.asarray(lower) - points, points - np.asarray(upper)), 0.0)
    return np.sqrt(np.sum(gap * gap, axis=1))

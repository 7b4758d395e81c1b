"""Floating bodies' particles and geometry (2D): boxes and cylinders made of boundary particles.

A body is ``layers`` particles deep under its surface (enough to fill the kernel's support, as
the walls), hollow inside: the fluid sees only its surface layers, and its mass and inertia come
from its nominal shape, not from its particles. The water the body displaces is removed: no fluid
particle is left within dx/2 of the body's surface or inside it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .geometry import lattice_count


@dataclass(frozen=True)
class BodyShape:
    """A body's nominal shape in the x-z plane: ``kind`` "box" (sides ``size``) or "cylinder"
    (diameter ``size[0]``), centred at ``centre`` (m)."""

    kind: str
    centre: tuple
    size: tuple

    @property
    def area(self) -> float:
        """Area (m^2; the volume per m of width)."""
        if self.kind == "box":
            return float(self.size[0] * self.size[1])
        return math.pi * 0.25 * self.size[0] ** 2

    def inertia(self, mass: float) -> float:
        """Moment of inertia (kg m^2 per m) about the centre of a uniform body of ``mass``:
        M (a^2 + b^2) / 12 for a box of sides a, b; M R^2 / 2 for a cylinder of radius R."""
        if self.kind == "box":
            return mass * (self.size[0] ** 2 + self.size[1] ** 2) / 12.0
        return 0.5 * mass * (0.5 * self.size[0]) ** 2

    def signed_distance(self, points) -> np.ndarray:
        """Distance (m) of ``points`` (m, 2) to the surface, negative inside."""
        rel = np.asarray(points, dtype=float) - np.asarray(self.centre, dtype=float)
        if self.kind == "cylinder":
            return np.hypot(rel[:, 0], rel[:, 1]) - 0.5 * self.size[0]
        q = np.abs(rel) - 0.5 * np.asarray(self.size, dtype=float)
        outside = np.hypot(np.maximum(q[:, 0], 0.0), np.maximum(q[:, 1], 0.0))
        return outside + np.minimum(np.maximum(q[:, 0], q[:, 1]), 0.0)

    def lower(self) -> np.ndarray:
        half = 0.5 * np.array(self.size if self.kind == "box" else (self.size[0],) * 2, float)
        return np.asarray(self.centre, dtype=float) - half

    def upper(self) -> np.ndarray:
        return 2 * np.asarray(self.centre, dtype=float) - self.lower()


def snapped(shape: BodyShape, dx: float) -> BodyShape:
    """The shape with its sides (or diameter) a whole number of particle spacings."""
    size = tuple(lattice_count(s, dx) * dx for s in shape.size)
    return BodyShape(shape.kind, tuple(float(c) for c in shape.centre), size)


def body_particles(shape: BodyShape, dx: float, layers: int) -> np.ndarray:
    """Particle centres (m, 2) of the body's ``layers`` surface layers.

    A box: the lattice points (i + 1/2) dx of its sides (measured from its corner) within
    ``layers`` dx of a face. A cylinder: rings at radii R - (k + 1/2) dx, k < layers, each with
    its circumference divided into spacings as near dx as a whole number allows."""
    c = np.asarray(shape.centre, dtype=float)
    if shape.kind == "box":
        nx, nz = (lattice_count(s, dx) for s in shape.size)
        i, k = np.meshgrid(np.arange(nx), np.arange(nz), indexing="ij")
        i, k = i.ravel(), k.ravel()
        shell = ((np.minimum(i, nx - 1 - i) < layers) | (np.minimum(k, nz - 1 - k) < layers))
        pts = np.stack([(i[shell] + 0.5) * dx, (k[shell] + 0.5) * dx], axis=1)
        return pts - 0.5 * np.array([nx * dx, nz * dx]) + c
    radius = 0.5 * shape.size[0]
    rings = []
    for k in range(layers):
        r = radius - (k + 0.5) * dx
        if r <= 0:
            rings.append(c[None, :])
            break
        n = max(1, int(round(2 * math.pi * r / dx)))
        a = (np.arange(n) + 0.5 * (k % 2)) * 2 * math.pi / n
        rings.append(c + r * np.stack([np.cos(a), np.sin(a)], axis=1))
    return np.concatenate(rings)


def ghost_points(shape: BodyShape, points) -> np.ndarray:
    """The mDBC ghost nodes (m, 2) of body particles: each particle mirrored through the
    body's surface into the fluid (through the nearest face of a box, or both faces in a corner
    region; radially for a cylinder)."""
    pts = np.asarray(points, dtype=float)
    c = np.asarray(shape.centre, dtype=float)
    rel = pts - c
    if shape.kind == "cylinder":
        r = np.hypot(rel[:, 0], rel[:, 1])
        safe = np.where(r > 0, r, 1.0)
        scale = np.where(r > 0, (shape.size[0] - r) / safe, 0.0)
        return c + rel * scale[:, None]
    half = 0.5 * np.asarray(shape.size, dtype=float)
    depth = half - np.abs(rel)  # how far inside each pair of faces
    near = depth < depth.min(axis=1, keepdims=True) + 1e-9 * half.max()
    # on a box's diagonal both faces are nearest: mirrored through the corner
    return c + np.where(near, np.sign(rel) * (2 * half - np.abs(rel)), rel)


def remove_displaced(fluid, shapes, dx: float) -> np.ndarray:
    """The fluid particles (n, 2) not inside any body nor within dx/2 of its surface."""
    keep = np.ones(len(fluid), dtype=bool)
    for s in shapes:
        keep &= s.signed_distance(fluid) >= 0.5 * dx - 1e-9 * dx
    return fluid[keep]

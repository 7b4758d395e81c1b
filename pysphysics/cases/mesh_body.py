"""A 3D floating body from a closed triangle surface mesh (STL, OBJ, PLY, VTK, ... read by meshio).

The mesh is translated so that its centre of mass (of a uniform solid) sits at the centre the case
gives. Its volume, centre and inertia tensor come from the mesh itself, exactly, as the sums over
the signed tetrahedra (origin, a, b, c) of its faces (the divergence theorem): each has volume
V = a . (b x c) / 6, centroid (a + b + c) / 4 and second moment

    C = V / 20 (a a^T + b b^T + c c^T + s s^T),   s = a + b + c,

so the solid's inertia about its centre of mass per unit density is tr(C) I - C - V (|x_c|^2 I -
x_c x_c^T) (Tonon 2004, J. Math. Stat. 1, 8). Its particles are the lattice points (spacing dx)
inside it (generalised winding number: the solid angle the surface subtends is 4 pi inside, 0
outside; Jacobson et al. 2013) and within ``layers`` dx of its surface; a particle's ghost is its
mirror through the nearest point of the surface (Ericson 2004, Real-Time Collision Detection,
5.1.5).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np


class MeshBodyError(ValueError):
    """A mesh file that cannot be a body; the message names the file and the problem."""


def read_surface(path, scale: float = 1.0) -> np.ndarray:
    """The triangles (m, 3, 3) of a closed surface mesh file, in m (``scale`` times the file's
    units), oriented outwards. Quads are split in two."""
    import meshio

    path = Path(path)
    try:
        mesh = meshio.read(path)
    except Exception as e:  # meshio raises many kinds; the user needs the file and the reason
        raise MeshBodyError(f"mesh file {path}: cannot be read ({type(e).__name__}: {e})") from None
    faces = []
    for block in mesh.cells:
        if block.type == "triangle":
            faces.append(block.data)
        elif block.type == "quad":
            q = block.data
            faces += [q[:, [0, 1, 2]], q[:, [0, 2, 3]]]
    if not faces:
        raise MeshBodyError(f"mesh file {path}: no triangles or quads (a body needs its closed "
                            f"surface)")
    tri = np.concatenate(faces).astype(np.int64)
    points = np.asarray(mesh.points, dtype=float)[:, :3] * scale
    if points.shape[1] != 3:
        raise MeshBodyError(f"mesh file {path}: its points are not 3D")
    _check_closed(tri, path)
    triangles = points[tri]
    volume = _signed_volume(triangles)
    if abs(volume) <= 0:
        raise MeshBodyError(f"mesh file {path}: the surface encloses no volume")
    return triangles if volume > 0 else triangles[:, ::-1]


def _check_closed(tri: np.ndarray, path) -> None:
    """Every edge of a closed surface is shared by exactly two faces."""
    edges = np.sort(np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]]), axis=1)
    _, counts = np.unique(edges, axis=0, return_counts=True)
    if np.any(counts != 2):
        raise MeshBodyError(f"mesh file {path}: the surface is not closed ({int(np.sum(counts != 2))} "
                            f"edge(s) not shared by exactly two faces): a floating body needs a "
                            f"watertight surface")


def _signed_volume(triangles) -> float:
    a, b, c = triangles[:, 0], triangles[:, 1], triangles[:, 2]
    return float(np.sum(np.einsum("ij,ij->i", a, np.cross(b, c))) / 6.0)


def mass_properties(triangles) -> tuple[float, np.ndarray, np.ndarray]:
    """(volume m^3, centre of mass (3,), inertia tensor (3, 3) about it per unit density) of the
    uniform solid a closed outward surface bounds (module docstring)."""
    a, b, c = triangles[:, 0], triangles[:, 1], triangles[:, 2]
    v = np.einsum("ij,ij->i", a, np.cross(b, c)) / 6.0
    volume = float(v.sum())
    s = a + b + c
    centre = (v[:, None] * s).sum(axis=0) / (4.0 * volume)
    outer = (np.einsum("ti,tj->tij", a, a) + np.einsum("ti,tj->tij", b, b)
             + np.einsum("ti,tj->tij", c, c) + np.einsum("ti,tj->tij", s, s))
    second = (v[:, None, None] * outer).sum(axis=0) / 20.0  # int x x^T dV about the origin
    second -= volume * np.outer(centre, centre)  # about the centre of mass
    inertia = np.trace(second) * np.eye(3) - second
    return volume, centre, inertia


def winding_number(triangles, points, chunk: int = 256) -> np.ndarray:
    """The generalised winding number of the surface at ``points`` (n, 3): 1 inside, 0 outside."""
    out = np.empty(len(points))
    for lo in range(0, len(points), chunk):
        p = points[lo:lo + chunk, None, :]
        a, b, c = triangles[None, :, 0] - p, triangles[None, :, 1] - p, triangles[None, :, 2] - p
        la, lb, lc = (np.linalg.norm(x, axis=2) for x in (a, b, c))
        det = np.einsum("ntk,ntk->nt", a, np.cross(b, c))
        den = (la * lb * lc + np.einsum("ntk,ntk->nt", a, b) * lc
               + np.einsum("ntk,ntk->nt", b, c) * la + np.einsum("ntk,ntk->nt", c, a) * lb)
        out[lo:lo + chunk] = np.sum(2.0 * np.arctan2(det, den), axis=1) / (4.0 * math.pi)
    return out


def closest_points(triangles, points, chunk: int = 128) -> np.ndarray:
    """The nearest point of the surface to each of ``points`` (n, 3): per triangle the closest
    point by its Voronoi regions (Ericson 2004, 5.1.5), the nearest over the triangles."""
    out = np.empty_like(points)
    A, B, C = triangles[:, 0], triangles[:, 1], triangles[:, 2]
    ab, ac = B - A, C - A
    for lo in range(0, len(points), chunk):
        p = points[lo:lo + chunk, None, :]
        ap, bp, cp = p - A, p - B, p - C
        d1, d2 = (ap * ab).sum(2), (ap * ac).sum(2)
        d3, d4 = (bp * ab).sum(2), (bp * ac).sum(2)
        d5, d6 = (cp * ab).sum(2), (cp * ac).sum(2)
        va = d3 * d6 - d5 * d4
        vb = d5 * d2 - d1 * d6
        vc = d1 * d4 - d3 * d2
        with np.errstate(divide="ignore", invalid="ignore"):
            denom = 1.0 / (va + vb + vc)
            v_in, w_in = vb * denom, vc * denom
            t_ab = d1 / (d1 - d3)
            t_ac = d2 / (d2 - d6)
            t_bc = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        # Ericson's tests in reverse, so that the first of his that holds is the last applied:
        # the interior, edge bc, edge ac, vertex c, edge ab, vertex b, vertex a
        q = A + v_in[..., None] * ab + w_in[..., None] * ac
        on_bc = (va <= 0) & ((d4 - d3) >= 0) & ((d5 - d6) >= 0)
        q = np.where(on_bc[..., None], B + t_bc[..., None] * (C - B), q)
        on_ac = (vb <= 0) & (d2 >= 0) & (d6 <= 0)
        q = np.where(on_ac[..., None], A + t_ac[..., None] * ac, q)
        q = np.where(((d6 >= 0) & (d5 <= d6))[..., None], C, q)
        on_ab = (vc <= 0) & (d1 >= 0) & (d3 <= 0)
        q = np.where(on_ab[..., None], A + t_ab[..., None] * ab, q)
        q = np.where(((d3 >= 0) & (d4 <= d3))[..., None], B, q)
        q = np.where(((d1 <= 0) & (d2 <= 0))[..., None], A, q)
        dist2 = ((q - p) ** 2).sum(2)
        best = np.argmin(dist2, axis=1)
        out[lo:lo + chunk] = q[np.arange(len(best)), best]
    return out


@dataclass(frozen=True, eq=False)
class MeshShape:
    """A body shaped by a closed surface mesh (the ``BodyShape`` interface of
    :mod:`pysphysics.cases.bodies`): ``triangles`` (m, 3, 3) placed with the centre of mass at
    ``centre``; ``source`` the file it came from."""

    triangles: np.ndarray
    centre: tuple
    source: str = ""
    kind: str = "mesh"

    @classmethod
    def from_file(cls, path, centre, scale: float = 1.0) -> "MeshShape":
        tri = read_surface(path, scale)
        _, c, _ = mass_properties(tri)
        placed = tri - c + np.asarray(centre, dtype=float)
        return cls(placed, tuple(float(v) for v in centre), str(path))

    dim = 3

    @property
    def volume(self) -> float:
        return mass_properties(self.triangles)[0]

    def inertia(self, mass: float) -> np.ndarray:
        """The inertia tensor (3, 3) about the centre of mass of the uniform solid of ``mass``."""
        volume, _, per_density = mass_properties(self.triangles)
        return per_density * (mass / volume)

    @property
    def size(self) -> tuple:
        return tuple(self.upper() - self.lower())

    def lower(self) -> np.ndarray:
        return self.triangles.reshape(-1, 3).min(axis=0)

    def upper(self) -> np.ndarray:
        return self.triangles.reshape(-1, 3).max(axis=0)

    def signed_distance(self, points) -> np.ndarray:
        pts = np.asarray(points, dtype=float)
        out = np.full(len(pts), np.inf)
        lo, hi = self.lower(), self.upper()
        # only points near the mesh's box need the exact distance
        span = float(np.max(hi - lo))
        near = np.all((pts > lo - span) & (pts < hi + span), axis=1)
        p = pts[near]
        d = np.linalg.norm(closest_points(self.triangles, p) - p, axis=1)
        inside = winding_number(self.triangles, p) > 0.5
        out[near] = np.where(inside, -d, d)
        return out

    def particles(self, dx: float, layers: int) -> np.ndarray:
        """The lattice points (spacing dx, from the box's corner + dx/2) inside the surface and
        within ``layers`` dx of it."""
        lo, hi = self.lower(), self.upper()
        axes = [np.arange(lo[d] + 0.5 * dx, hi[d], dx) for d in range(3)]
        grid = np.stack([g.ravel() for g in np.meshgrid(*axes, indexing="ij")], axis=1)
        d = self.signed_distance(grid)
        return grid[(d < 0) & (d > -layers * dx)]

    def ghosts(self, points) -> np.ndarray:
        """Each particle mirrored through the nearest point of the surface."""
        pts = np.asarray(points, dtype=float)
        return 2.0 * closest_points(self.triangles, pts) - pts

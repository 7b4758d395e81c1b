"""Particle storage: a structure of arrays.

Fluid particles come first (indices ``0 .. n_fluid-1``), boundary particles after them. Within each
block particles are kept in cell order by :mod:`pysphysics.neighbours`; ``pid`` keeps the original id
so output can be traced across the reordering (as DualSPHysics ``Idp``).

Vector quantities are stored coordinate-major, shape ``(dim, n)``: ``pos[0]`` is the contiguous array
of x. The pair loop then streams over contiguous j-ranges of each component and vectorises without
gathers (a row-major ``(n, dim)`` layout interleaves x and z). The vertical is the last coordinate.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

FLUID = 0
BOUNDARY = 1
#: particle extras of moving boundaries (paddles, moving tanks, floating bodies): the index of a
#: boundary particle's motion (-1 = fixed) and its position at rest; the cell sort permutes them
#: with the particles and checkpoints carry them
MOTION_ID = "motion_id"
MOTION_REF = "motion_ref"


@dataclass
class ParticleSet:
    """State of all particles. Arrays are float64 unless noted."""

    pos: np.ndarray  # (dim, n) m
    vel: np.ndarray  # (dim, n) m/s
    rho: np.ndarray  # (n,) kg/m^3
    mass: np.ndarray  # (n,) kg
    kind: np.ndarray  # (n,) int8: FLUID or BOUNDARY
    pid: np.ndarray  # (n,) int64 original id
    n_fluid: int
    extras: dict = field(default_factory=dict)  # integrator state permuted with the particles

    @property
    def dim(self) -> int:
        return self.pos.shape[0]

    @property
    def n(self) -> int:
        return self.rho.size

    @property
    def n_boundary(self) -> int:
        return self.n - self.n_fluid

    @classmethod
    def from_blocks(cls, fluid_pos, boundary_pos, fluid_rho, boundary_rho, particle_mass):
        """Build a set from (n, dim) position lists of the fluid and boundary blocks."""
        fluid_pos = np.atleast_2d(np.asarray(fluid_pos, dtype=np.float64))
        boundary_pos = np.asarray(boundary_pos, dtype=np.float64).reshape(-1, fluid_pos.shape[1])
        nf, nb = len(fluid_pos), len(boundary_pos)
        n = nf + nb
        pos = np.ascontiguousarray(np.concatenate([fluid_pos, boundary_pos]).T)
        rho = np.empty(n)
        rho[:nf] = fluid_rho
        rho[nf:] = boundary_rho
        kind = np.full(n, BOUNDARY, dtype=np.int8)
        kind[:nf] = FLUID
        return cls(
            pos=pos,
            vel=np.zeros_like(pos),
            rho=rho,
            mass=np.full(n, float(particle_mass)),
            kind=kind,
            pid=np.arange(n, dtype=np.int64),
            n_fluid=nf,
        )

    def vector_arrays(self):
        return [self.pos, self.vel] + [a for a in self.extras.values() if a.ndim == 2]

    def scalar_arrays(self):
        return [self.rho, self.mass, self.pid] + [a for a in self.extras.values() if a.ndim == 1]

    def nbytes(self) -> int:
        return sum(a.nbytes for a in self.vector_arrays() + self.scalar_arrays()) + self.kind.nbytes

    def drop_fluid(self, indices) -> None:
        """Remove the fluid particles at ``indices`` (every array, extras included)."""
        keep = np.ones(self.n, dtype=bool)
        keep[np.asarray(indices, dtype=np.int64)] = False
        keep[self.n_fluid:] = True
        self.n_fluid = int(keep[: self.n_fluid].sum())
        # np.take of the kept indices, not a boolean mask: along the last axis of a (dim, n)
        # array the mask took 5-6 ms for SPHERIC 2's 81 161 particles, take 0.26 ms
        kept = np.flatnonzero(keep)
        self.pos, self.vel, self.rho, self.mass, self.kind, self.pid = (
            np.take(a, kept, axis=-1)
            for a in (self.pos, self.vel, self.rho, self.mass, self.kind, self.pid))
        self.extras = {k: np.take(v, kept, axis=-1) for k, v in self.extras.items()}

    def state_arrays(self) -> dict:
        """Every per-particle array, by name (for snapshots and checkpoints)."""
        out = {"pos": self.pos, "vel": self.vel, "rho": self.rho, "mass": self.mass,
               "kind": self.kind, "pid": self.pid}
        out.update({f"extra_{k}": v for k, v in self.extras.items()})
        return out

"""The CPU backend: the solver's numba kernels, on the host's cores, working on the host arrays.

Each operation is the call the step loop made before the seam, with the same function, the same
arguments and in the same order, so every result is bit for bit what it was. The kernels stay
where their physics is (the integrators' updates in :mod:`pysphysics.integrators`, the guards'
classification in :mod:`pysphysics.guards`, the equation of state in :mod:`pysphysics.eos`, the
reductions in :mod:`pysphysics.reductions`, the pair loop and filters behind
:class:`pysphysics.scheme.Scheme`, the cell sort in :mod:`pysphysics.neighbours`, the boundary
passes in :mod:`pysphysics.boundaries`): this module is the only caller of them in the step loop,
and it holds its own references to the module-level kernels, taken when it is imported.
"""

from __future__ import annotations

import numpy as np

from ..eos import update_pressure_terms
from ..guards import classify_particles
from ..integrators import (
    _update_boundary_density,
    leapfrog_correct,
    leapfrog_predict,
    predictor_corrector_final,
    symplectic_corrector,
    symplectic_predictor,
    verlet_update,
)
from ..reductions import step_maxima
from . import Backend, IntegrationKernels

INTEGRATION_KERNELS = IntegrationKernels(
    symplectic_predictor=symplectic_predictor,
    symplectic_corrector=symplectic_corrector,
    predictor_corrector_final=predictor_corrector_final,
    leapfrog_predict=leapfrog_predict,
    leapfrog_correct=leapfrog_correct,
    verlet_update=verlet_update,
    update_boundary_density=_update_boundary_density,
)


#: the particle arrays whose wall block a step leaves as it is when the walls do not move
WALLS_STATIC = ("pos", "vel", "mass", "kind", "pid")


class CpuBackend(Backend):
    """numba on the host (see the module docstring). Holds no state: the arrays are the host's
    (but for what :meth:`snapshot` last copied whole)."""

    name = "cpu"
    integrate = INTEGRATION_KERNELS
    #: (the snapshot's arrays, the particle arrays of WALLS_STATIC) of the last whole copy
    _whole_copy = (None, ())

    def __repr__(self) -> str:
        return "CpuBackend()"

    # --- where the state lives: on the host already ----------------------------------------------
    def to_device(self, sim) -> None:
        pass

    def to_host(self, sim, names=None) -> None:
        pass

    def copy(self, dst, src) -> None:
        np.copyto(dst, src)

    # --- the operations of a step -----------------------------------------------------------------
    def snapshot(self, sim) -> None:
        arrays = sim.particles.state_arrays()
        good = sim.last_good
        if good is None or any(good[2][k].shape != a.shape
                               for k, a in arrays.items() if k in good[2]):
            sim.last_good = (sim.time, sim.step_count, {k: a.copy() for k, a in arrays.items()})
            self._whole_copy = (sim.last_good[2], [arrays[k] for k in WALLS_STATIC])
            return
        # Static walls keep their positions, velocities, masses, kinds and ids from step to step,
        # in arrays that stay the same objects (a drop or a restore replaces them): then only the
        # fluid block of those is copied, 44 % of SPHERIC 2's snapshot. Moving walls, floating
        # bodies and a parallel run's halos (its backend wraps this one) copy everything.
        nf = sim.particles.n_fluid
        into, of = self._whole_copy
        static = (sim.backend is self and sim.motions is None and sim.bodies is None
                  and into is good[2] and all(a is arrays[k] for a, k in zip(of, WALLS_STATIC)))
        for k, a in arrays.items():
            if static and k in WALLS_STATIC:
                np.copyto(good[2][k][..., :nf], a[..., :nf])
            else:
                np.copyto(good[2][k], a)
        if not static:
            self._whole_copy = (good[2], [arrays[k] for k in WALLS_STATIC])
        sim.last_good = (sim.time, sim.step_count, good[2])

    def sort(self, sim, boundary: bool) -> None:
        sim.cells.sort(sim.particles, fluid=True, boundary=boundary)
        if sim.walls is not None:  # mDBC's ghost lists follow the cells' neighbour lists
            sim.walls.follow_lists(sim.particles, sim.cells)

    def apply_walls(self, sim) -> None:
        sim.walls.apply(sim.particles, sim.cells, sim.passive)

    def update_pressure(self, sim) -> None:
        update_pressure_terms(sim.particles.rho, sim.rho0, sim.tait_b, sim.gamma, sim.c0,
                              sim.pressure, sim.p_over_rho2, sim.sound)

    def pair_rates(self, sim) -> None:
        sim.scheme.rates(sim.particles, sim.cells, sim.p_over_rho2, sim.sound, sim.drho, sim.acc,
                         sim.visc_max, sim.gravity, sim.passive)

    def body_loads(self, sim) -> None:
        sim.bodies.update_loads(sim)

    def step_maxima(self, sim) -> tuple:
        p = sim.particles
        return step_maxima(sim.acc, p.vel, p.rho, sim.sound, sim.visc_max, p.n_fluid)

    def apply_motions(self, sim, t: float) -> None:
        sim.motions.apply(sim.particles, t)

    def apply_damping(self, sim, dt: float) -> None:
        sim.damping.apply(sim.particles, dt)

    def filter_density(self, sim, step: int) -> bool:
        return sim.scheme.filter_density(sim.particles, sim.cells, step)

    def classify(self, sim, guards) -> tuple:
        p, b = sim.particles, guards.bounds
        return classify_particles(
            p.pos, p.rho, p.n_fluid, b.domain_lower, b.domain_upper, b.wall_lower, b.wall_upper,
            b.wall_top, b.tolerance, guards.rho_lo, guards.rho_hi, b.floor_x, b.floor_z,
            guards._face, b.solids, guards._flags)

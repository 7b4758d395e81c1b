"""Time integrators. Each advances the particles by one variable step ``dt``.

- :class:`Symplectic`: position-Verlet / Leimkuhler symplectic scheme as in DualSPHysics
  (Leimkuhler, Reich & Skeel 1996; Monaghan 2005), two rate evaluations per step, density updated
  with the ratio form ``rho^{n+1} = rho^n (2 - eps)/(2 + eps)``, ``eps = -(drho/rho)^{n+1/2} dt``.
- :class:`PredictorCorrector`: the predictor-corrector scheme of SPHysics (Monaghan 1989): a half
  step with the rates at n, the rates again at n+1/2, a corrected half step, then extrapolation
  ``phi^{n+1} = 2 phi^{n+1/2} - phi^n``; two rate evaluations per step.
- :class:`Leapfrog`: velocity-Verlet (kick-drift-kick) leapfrog (Swope et al. 1982, J. Chem. Phys.
  76, 637): ``x^{n+1} = x^n + dt v^n + dt^2/2 a^n``, the rates at ``x^{n+1}`` with the velocity and
  density predicted at n+1 (``v^n + dt a^n``, ``rho^n + dt drho^n``), then
  ``v^{n+1} = v^n + dt/2 (a^n + a^{n+1})`` and ``rho^{n+1} = rho^n + dt/2 (drho^n + drho^{n+1})``.
  Second order like :class:`Symplectic`, but one rate evaluation per step: the rates that end a
  step start the next one. (Evaluating at the half-kicked v and rho instead lags the pressure by
  half a step and created energy on the dam break.)
- :class:`Verlet`: the Verlet scheme of SPHysics (Verlet 1967; Gomez-Gesteira et al. 2012) with an
  Euler step every ``euler_every`` steps to keep the two interleaved solutions coupled; one rate
  evaluation per step.

Boundary particles (dynamic boundaries) evolve their density with the same scheme; they do not
move, except those with a prescribed motion, which the simulation places at each sub-step time
(``sim.move_boundaries``). Their density is kept at or above rho0 so walls never attract fluid
(Crespo et al. 2007).

The integrators decide the order of a step; the simulation's backend does each operation
(:mod:`pysphysics.backends`). The update kernels below are the CPU backend's implementation of
``backend.integrate`` (:class:`pysphysics.backends.IntegrationKernels`): a step calls them as
``sim.backend.integrate.<name>(...)``, never directly.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .jit import INLINE, SERIAL
from .registry import Method, Parameter, Registry

# The updates of one particle (one component of a vector), written once for every backend: the
# CPU kernels below loop over the particles and call them, the CUDA backend's kernels call them
# from one thread per particle (pysphysics.backends.cuda_kernels).


@njit(**INLINE)
def wall_density(r, rho0):
    """A wall particle's density kept at or above rho0, so walls never attract the fluid
    (Crespo et al. 2007)."""
    return max(r, rho0)


@njit(**INLINE)
def symplectic_half_step(x, v, a, half):
    """The predictor's half step of one component: ``x + dt/2 v``, ``v + dt/2 a``."""
    return x + half * v, v + half * a


@njit(**INLINE)
def symplectic_full_step(x0, v0, a, dt):
    """The corrector's step from state n with the rates at n+1/2: ``v = v0 + dt a``,
    ``x = x0 + dt/2 (v + v0)``."""
    v_new = v0 + dt * a
    return x0 + 0.5 * dt * (v_new + v0), v_new


@njit(**INLINE)
def symplectic_density(rho_n, drho, rho_half, dt):
    """The ratio form ``rho^{n+1} = rho^n (2 - eps)/(2 + eps)``, ``eps = -(drho/rho)^{n+1/2} dt``
    (DualSPHysics' symplectic density update)."""
    eps = -drho / rho_half * dt
    return rho_n * (2.0 - eps) / (2.0 + eps)


@njit(**INLINE)
def corrected_extrapolation(x0, v0, a, half):
    """The predictor-corrector's corrected half step from state n, then
    ``phi^{n+1} = 2 phi^{n+1/2} - phi^n``, of one component: ``(x, v)``."""
    v_half = v0 + half * a
    x_half = x0 + half * v_half
    return 2.0 * x_half - x0, 2.0 * v_half - v0


@njit(**INLINE)
def corrected_density(rho_n, drho, half):
    """The predictor-corrector's density: ``2 (rho^n + dt/2 drho) - rho^n``."""
    return 2.0 * (rho_n + half * drho) - rho_n


@njit(**INLINE)
def leapfrog_drift(x, v, a, dt, half):
    """``x^{n+1} = x^n + dt (v^n + dt/2 a^n)`` and the predicted ``v^n + dt a^n``."""
    return x + dt * (v + half * a), v + dt * a


@njit(**INLINE)
def leapfrog_kick(v, a, a_n, half):
    """``v^{n+1} = v^n + dt/2 (a^n + a^{n+1})`` written as a correction of the prediction
    ``v^n + dt a^n`` (the density alike)."""
    return v + half * (a - a_n)


@njit(**INLINE)
def verlet_step(x, v, v_prev, a, dt, dt2, euler):
    """One Verlet (``euler`` False) or Euler component update: ``(x, v)`` at n+1 from ``x, v``
    at n and ``v_prev`` at n-1."""
    x_new = x + dt * v + dt2 * a
    if euler:
        return x_new, v + dt * a
    return x_new, v_prev + 2.0 * dt * a


@njit(**INLINE)
def verlet_density(r, r_prev, drho, dt, euler):
    """The Verlet (or Euler) density at n+1."""
    if euler:
        return r + dt * drho
    return r_prev + 2.0 * dt * drho


@njit(**SERIAL)
def _update_boundary_density(rho, rho_base, drho, dt, n_fluid, rho0):
    for i in range(n_fluid, rho.size):
        rho[i] = wall_density(rho_base[i] + dt * drho[i], rho0)


@njit(**SERIAL)
def symplectic_predictor(pos, vel, rho, acc, drho, n_fluid, dt, rho0, pos0, vel0, rho_0):
    """Half step: keep state n in (pos0, vel0, rho_0), move (pos, vel, rho) to n+1/2."""
    dim = pos.shape[0]
    half = 0.5 * dt
    rho_0[:] = rho
    for d in range(dim):
        for i in range(n_fluid):
            pos0[d, i] = pos[d, i]
            vel0[d, i] = vel[d, i]
            pos[d, i], vel[d, i] = symplectic_half_step(pos[d, i], vel[d, i], acc[d, i], half)
    for i in range(n_fluid):
        rho[i] += half * drho[i]
    _update_boundary_density(rho, rho_0, drho, half, n_fluid, rho0)


@njit(**SERIAL)
def symplectic_corrector(pos, vel, rho, acc, drho, n_fluid, dt, rho0, pos0, vel0, rho_0):
    """Full step from state n with the rates at n+1/2."""
    dim = pos.shape[0]
    for d in range(dim):
        for i in range(n_fluid):
            pos[d, i], vel[d, i] = symplectic_full_step(pos0[d, i], vel0[d, i], acc[d, i], dt)
    for i in range(rho.size):
        r = symplectic_density(rho_0[i], drho[i], rho[i], dt)
        rho[i] = r if i < n_fluid else wall_density(r, rho0)


@njit(**SERIAL)
def verlet_update(pos, vel, rho, acc, drho, n_fluid, dt, rho0, vel_prev, rho_prev, euler):
    """One Verlet step (``euler`` False) or Euler step (True); (vel_prev, rho_prev) hold step n-1."""
    dim = pos.shape[0]
    dt2 = 0.5 * dt * dt
    for d in range(dim):
        for i in range(n_fluid):
            v = vel[d, i]
            pos[d, i], vel[d, i] = verlet_step(pos[d, i], v, vel_prev[d, i], acc[d, i], dt, dt2,
                                               euler)
            vel_prev[d, i] = v
    for i in range(rho.size):
        r = rho[i]
        rn = verlet_density(r, rho_prev[i], drho[i], dt, euler)
        rho[i] = rn if i < n_fluid else wall_density(rn, rho0)
        rho_prev[i] = r


class Symplectic:
    """Symplectic position-Verlet scheme (DualSPHysics default); 2 rate evaluations per step."""

    name = "symplectic"
    evaluations_per_step = 2
    #: the update kernel of the second half of the step (``backend.integrate.<corrector>``)
    corrector = "symplectic_corrector"

    def setup(self, particles):
        self._pos0 = np.empty_like(particles.pos)
        self._vel0 = np.empty_like(particles.vel)
        self._rho0 = np.empty_like(particles.rho)

    def resize(self, particles):
        self.setup(particles)

    def state(self) -> dict:
        return {}

    def restore(self, state: dict):
        pass

    def step(self, sim) -> float:
        p = sim.particles
        kernels = sim.backend.integrate
        sim.sort()
        sim.evaluate_rates()
        dt = sim.choose_dt()
        kernels.symplectic_predictor(p.pos, p.vel, p.rho, sim.acc, sim.drho, p.n_fluid, dt,
                                     sim.rho0, self._pos0, self._vel0, self._rho0)
        sim.move_boundaries(sim.time + 0.5 * dt)
        # Rates at n+1/2 reuse the cell order of step n: particles moved by < 0.01 h (CFL), so the
        # ranges still hold every pair inside the support except at its very edge, where W' ~ 0.
        sim.evaluate_rates()
        getattr(kernels, self.corrector)(p.pos, p.vel, p.rho, sim.acc, sim.drho, p.n_fluid, dt,
                                         sim.rho0, self._pos0, self._vel0, self._rho0)
        sim.move_boundaries(sim.time + dt)
        return dt


@njit(**SERIAL)
def predictor_corrector_final(pos, vel, rho, acc, drho, n_fluid, dt, rho0, pos0, vel0, rho_0):
    """Corrected half step from state n with the rates at n+1/2, then phi^{n+1} = 2 phi^{n+1/2} - phi^n."""
    dim = pos.shape[0]
    half = 0.5 * dt
    for d in range(dim):
        for i in range(n_fluid):
            pos[d, i], vel[d, i] = corrected_extrapolation(pos0[d, i], vel0[d, i], acc[d, i],
                                                           half)
    for i in range(rho.size):
        r = corrected_density(rho_0[i], drho[i], half)
        rho[i] = r if i < n_fluid else wall_density(r, rho0)


class PredictorCorrector(Symplectic):
    """SPHysics predictor-corrector; 2 rate evaluations per step."""

    name = "predictor_corrector"
    corrector = "predictor_corrector_final"


@njit(**SERIAL)
def leapfrog_predict(pos, vel, rho, acc, drho, n_fluid, dt, rho0):
    """``x^{n+1} = x^n + dt (v^n + dt/2 a^n)``; ``v`` and ``rho`` predicted at n+1 with the rates at n
    (``v^n + dt a^n``, ``rho^n + dt drho^n``; walls kept at or above rho0)."""
    dim = pos.shape[0]
    half = 0.5 * dt
    for d in range(dim):
        for i in range(n_fluid):
            pos[d, i], vel[d, i] = leapfrog_drift(pos[d, i], vel[d, i], acc[d, i], dt, half)
    for i in range(n_fluid):
        rho[i] += dt * drho[i]
    for i in range(n_fluid, rho.size):
        rho[i] = wall_density(rho[i] + dt * drho[i], rho0)


@njit(**SERIAL)
def leapfrog_correct(vel, rho, acc, drho, acc_n, drho_n, n_fluid, dt, rho0):
    """``v^{n+1} = v^n + dt/2 (a^n + a^{n+1})``, written as a correction of the prediction (density
    alike); the new rates then become the old ones of the next step."""
    dim = vel.shape[0]
    half = 0.5 * dt
    for d in range(dim):
        for i in range(n_fluid):
            vel[d, i] = leapfrog_kick(vel[d, i], acc[d, i], acc_n[d, i], half)
            acc_n[d, i] = acc[d, i]
    for i in range(rho.size):
        r = leapfrog_kick(rho[i], drho[i], drho_n[i], half)
        rho[i] = r if i < n_fluid else wall_density(r, rho0)
        drho_n[i] = drho[i]


class Leapfrog:
    """Velocity-Verlet leapfrog with predicted rates; 1 rate evaluation per step (see the module docstring).

    The rates that close a step open the next one, so they are kept in the particle extras (the cell
    sort permutes them, dropped particles take theirs along, checkpoints hold them: a restart
    continues bit for bit), and the next step's dt is chosen from them as the step ends.
    """

    name = "leapfrog"
    evaluations_per_step = 1

    def setup(self, particles):
        particles.extras["rate_acc"] = np.zeros_like(particles.vel)
        particles.extras["rate_drho"] = np.zeros_like(particles.rho)
        self._dt_next = None  # None: no rates for the current state yet

    def resize(self, particles):
        pass  # the rates live in the particle extras, which are resized with the particles

    def state(self) -> dict:
        return {"dt_next": self._dt_next}

    def restore(self, state: dict):
        self._dt_next = state["dt_next"]

    def step(self, sim) -> float:
        p = sim.particles
        ex = p.extras
        backend = sim.backend
        if self._dt_next is None:  # first step: the rates of state n
            sim.sort()
            sim.evaluate_rates()
            backend.copy(ex["rate_acc"], sim.acc)
            backend.copy(ex["rate_drho"], sim.drho)
            self._dt_next = sim.stable_dt()
        dt = sim.cap_dt(self._dt_next)
        backend.integrate.leapfrog_predict(p.pos, p.vel, p.rho, ex["rate_acc"], ex["rate_drho"],
                                           p.n_fluid, dt, sim.rho0)
        sim.move_boundaries(sim.time + dt)
        sim.sort()  # permutes the rates at n in the extras with the particles
        sim.evaluate_rates()
        backend.integrate.leapfrog_correct(p.vel, p.rho, sim.acc, sim.drho, ex["rate_acc"],
                                           ex["rate_drho"], p.n_fluid, dt, sim.rho0)
        self._dt_next = sim.stable_dt()
        return dt


class Verlet:
    """SPHysics Verlet scheme with an Euler step every ``euler_every`` steps; 1 evaluation per step."""

    name = "verlet"
    evaluations_per_step = 1

    def __init__(self, euler_every: int = 40):
        self.euler_every = int(euler_every)
        self._count = 0

    def setup(self, particles):
        # Held in the particle extras so the cell sort permutes them with the particles.
        particles.extras["vel_prev"] = particles.vel.copy()
        particles.extras["rho_prev"] = particles.rho.copy()
        self._count = 0

    def resize(self, particles):
        pass  # the n-1 state lives in the particle extras, which are resized with the particles

    def state(self) -> dict:
        return {"count": self._count}

    def restore(self, state: dict):
        self._count = int(state["count"])

    def step(self, sim) -> float:
        p = sim.particles
        sim.sort()
        sim.evaluate_rates()
        dt = sim.choose_dt()
        # The first step has no n-1 state: it is an Euler step.
        euler = self._count % self.euler_every == 0
        sim.backend.integrate.verlet_update(p.pos, p.vel, p.rho, sim.acc, sim.drho, p.n_fluid, dt,
                                            sim.rho0, p.extras["vel_prev"], p.extras["rho_prev"],
                                            euler)
        sim.move_boundaries(sim.time + dt)
        self._count += 1
        return dt


INTEGRATORS = Registry("time.integrator", "time integration scheme", "symplectic", [
    Method("symplectic", "symplectic position-Verlet (Leimkuhler 1996), 2nd order",
           data={"class": Symplectic}),
    Method("leapfrog", "kick-drift-kick leapfrog, 2nd order, 1 rate evaluation per step (about "
           "twice as fast as symplectic)", data={"class": Leapfrog}),
    Method("verlet", "Verlet with periodic Euler steps, see [time.verlet]",
           parameters=(Parameter("euler_every", int, 40, None,
                                 "steps between the Euler steps of the Verlet scheme",
                                 {"ge": 1}),),
           table_doc='Parameters of integrator = "verlet".', data={"class": Verlet}),
    Method("predictor_corrector", "predictor-corrector of SPHysics (Monaghan 1989)",
           data={"class": PredictorCorrector}),
])


def make_integrator(name: str, **parameters):
    """The integrator ``name`` of :data:`INTEGRATORS` with its parameters (the case's
    ``[time.<name>]`` table)."""
    return INTEGRATORS[name].data["class"](**parameters)

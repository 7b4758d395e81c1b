"""The simulation loop: sort by cell -> pair loop (rates) -> integrate -> choose dt -> guards.

The loop decides what a step does and in which order; its backend (``Simulation.backend``,
:mod:`pysphysics.backends`; the CPU's numba kernels by default) does each operation on the
particles. Observers (output writers, progress) are called after each step and only read the
state, made current on the host (``Backend.to_host``) before the output times.
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass, field

import numpy as np

from .backends.cpu import CpuBackend
from .guards import GuardFailure, dt_collapse_failure, nonfinite_failure

#: Relative closeness at which the time left before a target and a step are taken as equal. After
#: a step split in two halves the time left equals the last step, up to round-off: comparing them
#: exactly let the last bit decide between one step and two more halves (and two runs whose steps
#: differ in that bit, a parallel and a serial one, took different steps). A step longer than
#: the stable one by this fraction changes nothing of the stability.
TIME_TIE = 1e-6

#: Kept for callers that catch divergence by this name; every guard raises :class:`GuardFailure`.
SimulationDiverged = GuardFailure


@dataclass
class TimeStepControl:
    """Variable time step of Monaghan & Kos (1999, J. Waterway Port Coastal Ocean Eng. 125, 145):

    dt = CFL min( sqrt(h / max|a|),  h / (max c + h max_ij |v_ij.r_ij| / (r_ij^2 + eta^2)) ).
    """

    cfl: float
    h: float
    dt_min: float

    def __call__(self, amax: float, cmax: float, visc_max: float) -> float:
        dt_force = math.sqrt(self.h / amax) if amax > 0 else math.inf
        dt_cv = self.h / (cmax + self.h * visc_max)
        return self.cfl * min(dt_force, dt_cv)


@dataclass
class StepInfo:
    step: int
    time: float
    dt: float
    max_speed: float


@dataclass
class Simulation:
    particles: object
    scheme: object
    cells: object
    integrator: object
    control: TimeStepControl
    rho0: float
    tait_b: float
    gamma: float
    c0: float
    gravity: np.ndarray
    guards: object = None
    motions: object = None  # MovingBoundaries: prescribed boundary motion (wavemakers)
    damping: object = None  # DampingZone: velocity relaxation near the end of a wave tank
    #: wall model that sets the wall particles' density before each rate evaluation
    #: (ModifiedDynamicBoundary); None: dynamic boundary particles (their own continuity equation)
    walls: object = None
    #: floating rigid bodies (:class:`pysphysics.bodies.FloatingBodies`), moved by the fluid's
    #: force; their particles are among the moving boundaries (``motions``)
    bodies: object = None
    #: what does the operations of a step on the particles (:class:`pysphysics.backends.Backend`)
    backend: object = field(default_factory=CpuBackend)
    #: uint8 per particle, 1 where the pair loop need not evaluate the rates (a parallel run's
    #: halo copies, set by its backend at each sort); None: everywhere
    passive: object = None
    time: float = 0.0
    step_count: int = 0
    #: seconds spent so far: "sort" (cell lists), "rates" (pressure + pair loop), "pair_loop" (the
    #: pair loop alone, part of "rates"), "boundaries" (moving walls, damping zone, the mDBC wall
    #: pass), "step" (all)
    timings: dict = field(default_factory=lambda: {"sort": 0.0, "rates": 0.0, "pair_loop": 0.0,
                                                   "boundaries": 0.0, "step": 0.0})

    def __post_init__(self):
        self.gravity = np.asarray(self.gravity, dtype=np.float64)
        self._allocate()
        self._dt_cap = math.inf
        self.max_speed = 0.0
        self.integrator.setup(self.particles)
        self.backend.to_device(self)
        self.cells.invalidate()
        self.backend.sort(self, boundary=True)
        self.update_pressure()
        self._last_dt = math.inf
        self.last_good = None  # (time, step, {name: array}) before the step in progress

    def _allocate(self):
        n, dim = self.particles.n, self.particles.dim
        self.acc = np.zeros((dim, n))
        self.drho = np.zeros(n)
        self.pressure = np.zeros(n)
        self.p_over_rho2 = np.zeros(n)
        self.sound = np.zeros(n)
        self.visc_max = np.zeros(n)

    def resized(self):
        """The particle count changed on the host: the per-particle arrays and the integrator's
        work arrays made again (their contents are recomputed before they are read)."""
        self._allocate()
        self.integrator.resize(self.particles)

    def drop_fluid(self, indices):
        """Remove fluid particles (escaped ones, when the case asks to drop them); on the host."""
        self.backend.to_host(self)
        self.particles.drop_fluid(indices)
        self.resized()
        self.backend.to_device(self)
        self.cells.invalidate()
        self.backend.sort(self, boundary=True)
        self.update_pressure()

    def to_host(self, names=None):
        """Make the host arrays (``particles``, the rates, ``last_good``) current: call before
        reading them between steps (see :mod:`pysphysics.backends`); nothing to do on the CPU.
        ``names``: only those arrays of ``particles.state_arrays()``."""
        self.backend.to_host(self, names)

    # --- pieces the integrators call -------------------------------------------------------------
    def sort(self):
        t0 = _time.perf_counter()
        # Neighbour lists kept between sorts must hold the pairs of the rates at n+1/2 too,
        # evaluated after the predictor's move: twice the fastest particle's last step ahead.
        ahead = 0.0
        if self.integrator.evaluations_per_step > 1 and math.isfinite(self._last_dt):
            ahead = 2.0 * self.max_speed * self._last_dt
        self.cells.lookahead = ahead
        # Moving boundary particles change cells: their block is re-sorted too.
        self.backend.sort(self, boundary=self.motions is not None)
        self.timings["sort"] += _time.perf_counter() - t0

    def move_boundaries(self, t: float):
        """Place the moving boundary particles at time ``t`` (the integrators call this at each
        sub-step time, so the rates at n+1/2 see the paddle where it is at n+1/2)."""
        if self.motions is not None:
            t0 = _time.perf_counter()
            self.backend.apply_motions(self, t)
            self.timings["boundaries"] += _time.perf_counter() - t0

    def update_pressure(self):
        """p, p/rho^2 and c from the density (the equation of state)."""
        self.backend.update_pressure(self)

    def evaluate_rates(self):
        """The wall model's pass, the equation of state and the pair loop: ``acc``, ``drho``,
        ``visc_max`` of the present state."""
        backend = self.backend
        if self.walls is not None:  # timed as "boundaries", not as "rates"
            t0 = _time.perf_counter()
            backend.apply_walls(self)
            self.timings["boundaries"] += _time.perf_counter() - t0
        t0 = _time.perf_counter()
        backend.update_pressure(self)
        t1 = _time.perf_counter()
        backend.pair_rates(self)
        t2 = _time.perf_counter()
        self.timings["pair_loop"] += t2 - t1
        self.timings["rates"] += t2 - t0
        if self.bodies is not None:  # the fluid's force on each body, for its motion
            self.backend.body_loads(self)
            self.timings["boundaries"] += _time.perf_counter() - t2

    def choose_dt(self) -> float:
        """The time step from the rates just evaluated, shortened to end at the next target time."""
        return self.cap_dt(self.stable_dt())

    def cap_dt(self, dt: float) -> float:
        """``dt`` shortened so that the step in progress does not overshoot the target time; a
        ``dt`` within :data:`TIME_TIE` of the time left takes all of it (no sliver after it)."""
        if dt >= self._dt_cap * (1.0 - TIME_TIE):
            return self._dt_cap
        return dt

    def stable_dt(self) -> float:
        """The CFL time step of the rates just evaluated; raises GuardFailure on non-finite rates
        or a collapsed step."""
        amax, vmax, cmax, mu, nonfinite = self.backend.step_maxima(self)
        if nonfinite:
            self.backend.to_host(self)  # the diagnosis reads the state on the host
            p = self.particles
            bad = ~(np.isfinite(self.acc).all(axis=0) & np.isfinite(p.vel).all(axis=0)
                    & np.isfinite(p.rho) & np.isfinite(self.visc_max))
            raise nonfinite_failure(self, np.flatnonzero(bad))
        self.max_speed = vmax
        dt = self.control(amax, cmax, mu)
        if dt < self.control.dt_min:
            self.backend.to_host(self)
            a2 = np.sum(self.acc[:, : self.particles.n_fluid] ** 2, axis=0)
            raise dt_collapse_failure(self, dt, amax, vmax, cmax, mu, np.argsort(a2)[-10:])
        return dt

    # --- checkpoint and restore ------------------------------------------------------------------
    def checkpoint_state(self) -> tuple[dict, dict]:
        """``(arrays, meta)``: everything a restart needs to continue this run bit for bit (the
        particle arrays; time, step, last dt, the integrator's own state, dropped particles)."""
        if self.cells.lists() is not None:
            # A restart rebuilds the neighbour lists from the state it reads: rebuild them here
            # too (the saved order is then the rebuilt one), so both runs go on alike.
            self.cells.invalidate()
            self.sort()
        self.backend.to_host(self)
        p = self.particles
        meta = {"time": self.time, "step": self.step_count, "last_dt": self._last_dt,
                "max_speed": self.max_speed,
                "n_fluid": p.n_fluid, "integrator": self.integrator.name,
                "integrator_state": self.integrator.state(),
                "dropped": self.guards.dropped if self.guards else 0}
        if self.bodies is not None:
            meta["bodies"] = self.bodies.state()
        return p.state_arrays(), meta

    def restore(self, arrays: dict, meta: dict):
        """Put the state of :meth:`checkpoint_state` back (into a simulation built from the same
        case); raises ValueError if it was written by another integrator."""
        if meta["integrator"] != self.integrator.name:
            raise ValueError(f"it was written by the {meta['integrator']} integrator, this run "
                             f"uses {self.integrator.name}")
        p = self.particles
        p.pos, p.vel, p.rho, p.mass = (np.ascontiguousarray(arrays[k])
                                       for k in ("pos", "vel", "rho", "mass"))
        p.kind, p.pid, p.n_fluid = arrays["kind"], arrays["pid"], int(meta["n_fluid"])
        p.extras = {k[len("extra_"):]: np.ascontiguousarray(v) for k, v in arrays.items()
                    if k.startswith("extra_")}
        self.resized()
        self.integrator.restore(meta["integrator_state"])
        self.backend.to_device(self)
        self.max_speed = float(meta.get("max_speed", 0.0))  # the lists' lookahead reads it
        self.cells.invalidate()
        self.backend.sort(self, boundary=True)
        self.update_pressure()
        self.time, self.step_count = float(meta["time"]), int(meta["step"])
        self._last_dt = float(meta["last_dt"])
        if self.guards is not None:
            self.guards.dropped = int(meta.get("dropped", 0))
        if self.bodies is not None and "bodies" in meta:
            self.bodies.restore(meta["bodies"])

    # --- the loop --------------------------------------------------------------------------------
    def advance(self, until: float) -> StepInfo:
        """One step, shortened so that it ends exactly at ``until`` when that is near."""
        remaining = until - self.time
        # A step that would overshoot ends at `until`; one that would leave a sliver splits it.
        # The estimate is the last step, which may itself have been cut short (just after an
        # output time), so `until` always caps the step: the stable step can be the larger.
        self._dt_cap = remaining
        t0 = _time.perf_counter()
        self._snapshot()
        est = self._last_dt
        if remaining > est * (1.0 + TIME_TIE) and remaining < 2.0 * est:
            self._dt_cap = 0.5 * remaining
        if self.bodies is not None:
            self.bodies.begin_step(self.time)
        dt = self.integrator.step(self)
        if self.damping is not None:
            t1 = _time.perf_counter()
            self.backend.apply_damping(self, dt)
            self.timings["boundaries"] += _time.perf_counter() - t1
        self.backend.filter_density(self, self.step_count + 1)
        self._last_dt = dt
        self.time = until if dt == remaining else self.time + dt
        self.step_count += 1
        if self.guards is not None:
            self.guards.check(self)
        if self.bodies is not None:
            self.bodies.check(self)
        self.timings["step"] += _time.perf_counter() - t0
        return StepInfo(self.step_count, self.time, dt, self.max_speed)

    def _snapshot(self):
        """Keep the state before the step, so a failed guard can write the last good state."""
        self.backend.snapshot(self)

    def run(self, end_time: float, output_times=(), observers=(), stop=None):
        """Advance to ``end_time``; call each observer's ``on_output(sim)`` at the output times
        (the time itself is hit exactly) and ``on_step(sim, info)`` after every step. ``stop()``
        returning True ends the run after the step in progress."""
        outputs = sorted(t for t in output_times if self.time < t <= end_time + 1e-12)
        targets = outputs + ([end_time] if not outputs or outputs[-1] < end_time else [])
        for target in targets:
            while self.time < target - 1e-12 * max(1.0, target):
                info = self.advance(target)
                for ob in observers:
                    ob.on_step(self, info)
                if stop is not None and stop():
                    return self
            if target in outputs:
                self.backend.to_host(self)  # the observers read the state on the host
                for ob in observers:
                    ob.on_output(self)
        return self

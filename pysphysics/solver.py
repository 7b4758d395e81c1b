"""The simulation loop: sort by cell -> pair loop (rates) -> integrate -> choose dt -> guards.

Observers (output writers, progress) are called after each step and only read the state.
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass, field

import numpy as np

from .eos import update_pressure_terms
from .guards import EXIT_DIVERGED, GuardFailure
from .scheme import step_maxima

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
        self.cells.sort(self.particles, fluid=True, boundary=True)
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

    def drop_fluid(self, indices):
        """Remove fluid particles (escaped ones, when the case asks to drop them)."""
        self.particles.drop_fluid(indices)
        self._allocate()
        self.integrator.resize(self.particles)
        self.cells.sort(self.particles, fluid=True, boundary=True)
        self.update_pressure()

    # --- pieces the integrators call -------------------------------------------------------------
    def sort(self):
        t0 = _time.perf_counter()
        # Moving boundary particles change cells: their block is re-sorted too.
        self.cells.sort(self.particles, fluid=True, boundary=self.motions is not None)
        self.timings["sort"] += _time.perf_counter() - t0

    def move_boundaries(self, t: float):
        """Place the moving boundary particles at time ``t`` (the integrators call this at each
        sub-step time, so the rates at n+1/2 see the paddle where it is at n+1/2)."""
        if self.motions is not None:
            t0 = _time.perf_counter()
            self.motions.apply(self.particles, t)
            self.timings["boundaries"] += _time.perf_counter() - t0

    def update_pressure(self):
        update_pressure_terms(self.particles.rho, self.rho0, self.tait_b, self.gamma, self.c0,
                              self.pressure, self.p_over_rho2, self.sound)

    def evaluate_rates(self):
        if self.walls is not None:  # timed as "boundaries", not as "rates"
            t0 = _time.perf_counter()
            self.walls.apply(self.particles, self.cells)
            self.timings["boundaries"] += _time.perf_counter() - t0
        t0 = _time.perf_counter()
        self.update_pressure()
        t1 = _time.perf_counter()
        self.scheme.rates(self.particles, self.cells, self.p_over_rho2, self.sound, self.drho,
                          self.acc, self.visc_max, self.gravity)
        t2 = _time.perf_counter()
        self.timings["pair_loop"] += t2 - t1
        self.timings["rates"] += t2 - t0

    def choose_dt(self) -> float:
        """The time step from the rates just evaluated, shortened to end at the next target time."""
        return self.cap_dt(self.stable_dt())

    def cap_dt(self, dt: float) -> float:
        """``dt`` shortened so that the step in progress does not overshoot the target time."""
        return min(dt, self._dt_cap)

    def stable_dt(self) -> float:
        """The CFL time step of the rates just evaluated; raises GuardFailure on non-finite rates
        or a collapsed step."""
        amax, vmax, cmax, mu, nonfinite = step_maxima(self.acc, self.particles.vel,
                                                      self.particles.rho, self.sound,
                                                      self.visc_max, self.particles.n_fluid)
        if nonfinite:
            p = self.particles
            bad = ~(np.isfinite(self.acc).all(axis=0) & np.isfinite(p.vel).all(axis=0)
                    & np.isfinite(p.rho) & np.isfinite(self.visc_max))
            raise GuardFailure(
                "non-finite",
                f"non-finite acceleration, velocity or density in {nonfinite} particle(s) at "
                f"t = {self.time:.6g} s, step {self.step_count}.", EXIT_DIVERGED, np.flatnonzero(bad))
        self.max_speed = vmax
        dt = self.control(amax, cmax, mu)
        if dt < self.control.dt_min:
            a2 = np.sum(self.acc[:, : self.particles.n_fluid] ** 2, axis=0)
            raise GuardFailure(
                "dt collapse",
                f"the time step collapsed to {dt:.3g} s (< time.dt_min = {self.control.dt_min:g} s) "
                f"at t = {self.time:.6g} s, step {self.step_count}: max |a| = {amax:.3g} m/s^2, "
                f"max |v| = {vmax:.3g} m/s.", EXIT_DIVERGED, np.argsort(a2)[-10:])
        return dt

    # --- checkpoint and restore ------------------------------------------------------------------
    def checkpoint_state(self) -> tuple[dict, dict]:
        """``(arrays, meta)``: everything a restart needs to continue this run bit for bit (the
        particle arrays; time, step, last dt, the integrator's own state, dropped particles)."""
        p = self.particles
        meta = {"time": self.time, "step": self.step_count, "last_dt": self._last_dt,
                "n_fluid": p.n_fluid, "integrator": self.integrator.name,
                "integrator_state": self.integrator.state(),
                "dropped": self.guards.dropped if self.guards else 0}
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
        self._allocate()
        self.integrator.resize(p)
        self.integrator.restore(meta["integrator_state"])
        self.cells.sort(p, fluid=True, boundary=True)
        self.update_pressure()
        self.time, self.step_count = float(meta["time"]), int(meta["step"])
        self._last_dt = float(meta["last_dt"])
        if self.guards is not None:
            self.guards.dropped = int(meta.get("dropped", 0))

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
        if remaining > est and remaining < 2.0 * est:
            self._dt_cap = 0.5 * remaining
        dt = self.integrator.step(self)
        if self.damping is not None:
            t1 = _time.perf_counter()
            self.damping.apply(self.particles, dt)
            self.timings["boundaries"] += _time.perf_counter() - t1
        self.scheme.filter_density(self.particles, self.cells, self.step_count + 1)
        self._last_dt = dt
        self.time = until if dt == remaining else self.time + dt
        self.step_count += 1
        if self.guards is not None:
            self.guards.check(self)
        self.timings["step"] += _time.perf_counter() - t0
        return StepInfo(self.step_count, self.time, dt, self.max_speed)

    def _snapshot(self):
        """Keep the state before the step, so a failed guard can write the last good state."""
        arrays = self.particles.state_arrays()
        if self.last_good is None or any(self.last_good[2][k].shape != a.shape
                                         for k, a in arrays.items() if k in self.last_good[2]):
            self.last_good = (self.time, self.step_count, {k: a.copy() for k, a in arrays.items()})
            return
        for k, a in arrays.items():
            np.copyto(self.last_good[2][k], a)
        self.last_good = (self.time, self.step_count, self.last_good[2])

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
                for ob in observers:
                    ob.on_output(self)
        return self

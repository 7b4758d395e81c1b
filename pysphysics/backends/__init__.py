"""The backend seam: the one interface through which the step loop does its work on the particles.

:class:`pysphysics.solver.Simulation` and the integrators (:mod:`pysphysics.integrators`) decide
*what* a step does and in which order (sort, rates, time step, update, boundaries, filter, guards);
a :class:`Backend` does it, on the hardware it owns. Nothing of the step loop calls a compiled
kernel, a cell sort or a boundary pass but through ``sim.backend`` (``tests/test_backend.py``
checks that nothing bypasses it). The physics stays described once: the terms of
:mod:`pysphysics.terms`, the schemes' choices, the integrators' algorithms; a backend only
implements the operations below. :class:`pysphysics.backends.cpu.CpuBackend` is today's numba
code, called exactly as before the seam (bit for bit the same results); a CUDA backend (numba-cuda)
fits behind the same interface without touching cases, I/O, post-processing or the integrators.

Where the state lives
---------------------
Every array is named by its **host numpy array**, the one the step loop holds:
``sim.particles.pos, vel, rho, mass, kind, pid`` and the ``extras`` (the integrators' n-1 state
or rates, the wavemakers' motion tags), the simulation's per-particle arrays ``sim.acc, drho,
pressure, p_over_rho2, sound, visc_max``, the cell list's ``cells.cell, fluid_start,
boundary_start``, the integrators' work arrays (``Symplectic``'s state n) and the guards' flags.
The operations receive these host arrays (or the simulation that holds them) as *handles*:

- the CPU backend works on them in place: there is nothing to copy, :meth:`Backend.to_host` and
  :meth:`Backend.to_device` do nothing;
- a device backend keeps a device twin of each (allocated in :meth:`Backend.to_device`, or
  uploaded the first time a handle it does not know is passed, keyed by the host array, which it
  keeps referenced), works on the twins only, and leaves the host arrays stale until
  :meth:`Backend.to_host` copies the twins back. Scalars (time step maxima, guard counts) come
  back as Python numbers, which also ends each step's asynchronous work.

When the host copies are needed
-------------------------------
:meth:`Backend.to_host` must be called before anything reads the state on the host:

- the observers at an output time (``Simulation.run`` calls it before ``on_output``);
- a checkpoint (``Simulation.checkpoint_state`` calls it);
- a failure: the diagnosis of a failed time step (``Simulation.stable_dt`` calls it), of a failed
  guard (:meth:`Backend.classify` returns with the host state current when a count is not zero),
  and the failure files (the runner, before ``write_failure_files``);
- the observers that read the state between outputs (the gauges at their own interval), after
  their ``sim.update_pressure()`` when they read the pressure;
- the run's summary (``fluid_outside_tank``) and any test or script that reads ``sim.particles``
  after ``advance``/``run``.

:meth:`Backend.to_device` is called after the host state was changed or replaced on the host: at
construction, after ``Simulation.restore`` and after ``Simulation.drop_fluid`` (the particle count
changes: the device arrays are made again).

Adding a backend
----------------
Subclass :class:`Backend` (an abstract base class: a backend that misses an operation fails when
it is made, not in the middle of a run), give it an :class:`IntegrationKernels` of its own, and
register it in :data:`BACKENDS` by the dotted path of its class (imported only when chosen, so a
CUDA backend's imports cost nothing to a CPU run). ``tests/test_backend.py``'s recording backend
shows the sequence of operations of a step for every integrator.
"""

from __future__ import annotations

import importlib
from abc import ABC, abstractmethod
from collections.abc import Callable
from typing import NamedTuple

from ..registry import Method, Registry


class IntegrationKernels(NamedTuple):
    """The integrators' update kernels, ``backend.integrate.<name>(...)``: the arguments are the
    kernels' of :mod:`pysphysics.integrators` (the CPU implementation), arrays as handles (module
    docstring). Each writes in place and returns nothing. ``n_fluid`` particles are fluid, the
    rest walls, whose density is kept at or above ``rho0``."""

    #: ``(pos, vel, rho, acc, drho, n_fluid, dt, rho0, pos0, vel0, rho_0)``: keeps state n in
    #: ``pos0, vel0`` (fluid) and ``rho_0`` (all), moves ``pos, vel, rho`` to n+1/2 with the rates
    #: at n (the walls' density through ``update_boundary_density``).
    symplectic_predictor: Callable
    #: same arguments: the full step from state n (``pos0, vel0, rho_0``) with the rates at n+1/2
    #: into ``pos, vel`` (fluid) and ``rho`` (all, ratio form).
    symplectic_corrector: Callable
    #: same arguments: the predictor-corrector's corrected half step from state n, then
    #: ``phi^{n+1} = 2 phi^{n+1/2} - phi^n`` into ``pos, vel, rho``.
    predictor_corrector_final: Callable
    #: ``(pos, vel, rho, acc, drho, n_fluid, dt, rho0)``: the leapfrog's drift and predicted
    #: ``vel, rho`` at n+1 from the rates at n (``acc, drho``: the rates kept in the extras).
    leapfrog_predict: Callable
    #: ``(vel, rho, acc, drho, acc_n, drho_n, n_fluid, dt, rho0)``: corrects ``vel, rho`` with the
    #: rates at n+1 (``acc, drho``) and copies them into ``acc_n, drho_n`` for the next step.
    leapfrog_correct: Callable
    #: ``(pos, vel, rho, acc, drho, n_fluid, dt, rho0, vel_prev, rho_prev, euler)``: one Verlet
    #: (``euler`` False) or Euler step of ``pos, vel, rho``; ``vel_prev, rho_prev`` (state n-1,
    #: in the extras) become state n.
    verlet_update: Callable
    #: ``(rho, rho_base, drho, dt, n_fluid, rho0)``: ``rho[i] = max(rho_base[i] + dt drho[i],
    #: rho0)`` for the walls ``i >= n_fluid``. Part of the symplectic predictor (which calls it
    #: inside its compiled body); listed so a device backend knows it is one of the updates.
    update_boundary_density: Callable


class Backend(ABC):
    """What the step loop needs done on the particles (module docstring for where the state
    lives). Each operation returns when its results can be read by the next operation; the step
    loop times the calls (``sim.timings``), so an asynchronous device backend times its launches
    unless it synchronises. ``sim`` is the :class:`pysphysics.solver.Simulation`; "reads" and
    "writes" name its arrays (``p`` = ``sim.particles``, every array of ``p`` includes its
    ``extras``)."""

    #: the update kernels of the integrators (:class:`IntegrationKernels`)
    @property
    @abstractmethod
    def integrate(self) -> IntegrationKernels: ...

    # --- where the state lives ------------------------------------------------------------------
    @abstractmethod
    def to_device(self, sim) -> None:
        """The host state is the truth (construction, restore, dropped particles): (re)make the
        backend's arrays from every host array of ``sim`` (particles and extras, the simulation's
        per-particle arrays, the cell list's). CPU: nothing to do."""

    @abstractmethod
    def to_host(self, sim, names=None) -> None:
        """Make the host arrays current: the particles' (and extras), ``sim.acc, drho, pressure,
        p_over_rho2, sound, visc_max`` and ``sim.last_good``; with ``names``, only those arrays
        of ``sim.particles.state_arrays()`` (what a check after each step reads). CPU: nothing to
        do."""

    @abstractmethod
    def copy(self, dst, src) -> None:
        """``dst[...] = src`` for two state arrays of the same shape (the leapfrog keeps the rates
        that open its first step)."""

    # --- the operations of a step, in the order of a step ---------------------------------------
    @abstractmethod
    def snapshot(self, sim) -> None:
        """Keep the state before the step in ``sim.last_good = (time, step, {name: array})``
        (``p.state_arrays()``' names), so a failed guard can write the last good state. Reads
        ``p``, ``sim.time, step_count``; writes ``sim.last_good`` (its arrays reused while their
        shapes hold)."""

    @abstractmethod
    def sort(self, sim, boundary: bool) -> None:
        """Sort the fluid block by cell, and the wall block too when ``boundary`` (moving walls,
        the first sort, a changed particle count). Reads ``p.pos``; permutes every array of ``p``
        within its block; writes ``sim.cells.cell, fluid_start, boundary_start``."""

    @abstractmethod
    def apply_walls(self, sim) -> None:
        """The wall model's pass before the rates (``sim.walls``, mDBC; only called when it is
        not None). Reads ``p.pos, rho, mass, pid`` of the fluid, the cell list and the model's
        ghost points; writes ``p.rho`` of the walls (not of those flagged in ``sim.passive``)."""

    @abstractmethod
    def update_pressure(self, sim) -> None:
        """The equation of state. Reads ``p.rho``; writes ``sim.pressure, p_over_rho2, sound``."""

    @abstractmethod
    def pair_rates(self, sim) -> None:
        """The pair loop of ``sim.scheme`` (with its SPS stress pass). Reads ``p.pos, vel, rho,
        mass, n_fluid``, ``sim.p_over_rho2, sound, gravity`` and the cell list; writes
        ``sim.drho`` (all), ``sim.acc`` (fluid, gravity included) and ``sim.visc_max``; 0 for
        the particles flagged in ``sim.passive`` (uint8 per particle; None: none flagged)."""

    @abstractmethod
    def body_loads(self, sim) -> None:
        """The fluid's force and torque on each floating body (``sim.bodies``, only called when
        it is not None) from the rates' state, after the pair loop:
        :meth:`pysphysics.bodies.FloatingBodies.update_loads` sets each body's loads. Reads
        ``p.pos, vel, rho, mass``, ``p.extras["motion_id"]``, ``sim.p_over_rho2, sound`` and
        the cell list."""

    @abstractmethod
    def step_maxima(self, sim) -> tuple:
        """The reductions of the time step and the non-finite guard: ``(max |a|, max |v|,
        max c, max visc_max, nonfinite count)`` as Python numbers. Reads ``sim.acc, sound,
        visc_max``, ``p.vel, rho`` (``max |a|, |v|, c`` over the fluid)."""

    @abstractmethod
    def apply_motions(self, sim, t: float) -> None:
        """Put the moving walls where ``sim.motions`` has them at time ``t`` (only called when it
        is not None). Reads ``p.extras["motion_id"], ["motion_ref"]``; writes ``p.pos, vel`` of
        the moving walls."""

    @abstractmethod
    def apply_damping(self, sim, dt: float) -> None:
        """Relax the fluid velocities in ``sim.damping``'s zone over ``dt`` (only called when it is
        not None). Reads ``p.pos``; writes ``p.vel`` and ``p.extras["vel_prev"]`` (if any)."""

    @abstractmethod
    def filter_density(self, sim, step: int) -> bool:
        """``sim.scheme``'s density filter if ``step`` is one of its steps; True if it ran. Reads
        ``p.pos, rho, mass`` and the cell list; writes ``p.rho`` of the fluid."""

    @abstractmethod
    def classify(self, sim, guards) -> tuple:
        """The guards' per-step classification of the fluid particles (``guards.classify_particles``'
        flags 0 ok, 1 density out of band, 2 out of the domain, 3 behind a wall) into
        ``guards._flags`` and the counts ``(density, escaped, penetrated)`` as Python numbers.
        Reads ``p.pos, rho``, ``guards.bounds, rho_lo, rho_hi, _face``. When a count is not zero,
        returns with ``guards._flags`` and the host state current (the guard then diagnoses on
        the host)."""


class BackendUnavailable(RuntimeError):
    """A backend this machine cannot run; the message says what is missing and how to get it."""


BACKENDS = Registry("run.backend", "where the step loop runs: the implementation of the "
                    "operations of a step", "cpu", [
    Method("cpu", "numba on the host's cores (the solver's own kernels)",
           data={"class": "pysphysics.backends.cpu:CpuBackend", "precision": "float64"}),
    Method("cuda", "an NVIDIA GPU through numba-cuda (pip install \".[cuda]\"): the same term "
           "functions compiled for the device, the state on the device between outputs",
           data={"class": "pysphysics.backends.cuda:CudaBackend", "precision": "float32"}),
])


def default_precision(name: str = "cpu") -> str:
    """The pair loop's precision (``physics.precision``) a case on backend ``name`` gets when it
    does not choose one: float64 on the CPU, float32 on a GPU (whose float32 rate is twice or more
    its float64 rate)."""
    return BACKENDS[name].data["precision"]


def backend_problem(name: str = "cpu") -> str | None:
    """Why backend ``name`` cannot run on this machine (what is missing, how to install it), or
    None when it can. Imports the backend's module only (a CPU run imports no GPU package)."""
    return getattr(backend_class(name), "problem", lambda: None)()


def backend_class(name: str = "cpu") -> type:
    """The class of the backend ``name`` of :data:`BACKENDS`, imported on demand."""
    module, _, cls = BACKENDS[name].data["class"].partition(":")
    return getattr(importlib.import_module(module), cls)


def make_backend(name: str = "cpu", **parameters) -> Backend:
    """The backend ``name`` of :data:`BACKENDS` with its parameters; raises
    :class:`BackendUnavailable` when this machine cannot run it (:func:`backend_problem`)."""
    problem = backend_problem(name)
    if problem:
        raise BackendUnavailable(problem)
    return backend_class(name)(**parameters)

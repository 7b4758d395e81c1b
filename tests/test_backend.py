"""The backend seam (pysphysics.backends): the step loop does every operation on the particles
through ``sim.backend``, the CPU backend gives the results of the default, and nothing bypasses it.

The bypass check: a recording backend (a thin subclass of CpuBackend) logs every operation of the
interface and marks while one is running; every numba kernel that is a module attribute of the
step loop's modules (solver, integrators, guards, eos, reductions) is replaced by one that raises,
and the methods that do the work (the cell sort, the pair loop, the filter, the wall model, the
wavemakers, the damping zone) by ones that raise unless a backend operation is running. The CPU
backend holds its own references to the kernels, taken when it was imported, so only a call that
goes around the backend fails.
"""

import dataclasses

import numpy as np
import pytest
from numba.core.dispatcher import Dispatcher

from pysphysics import eos, guards, integrators, reductions, solver
from pysphysics.assemble import build
from pysphysics.backends import (
    BACKENDS,
    Backend,
    IntegrationKernels,
    backend_class,
    make_backend,
)
from pysphysics.backends.cpu import CpuBackend
from pysphysics.bodies import FloatingBodies
from pysphysics.boundaries.damping import DampingZone
from pysphysics.boundaries.mdbc import ModifiedDynamicBoundary
from pysphysics.boundaries.motion import MovingBoundaries
from pysphysics.io.casefile import load_case
from pysphysics.neighbours import CellList
from pysphysics.scheme import Scheme

DAMBREAK = ("dambreak_2d.toml", ["resolution.dx=0.05"])
#: a floating box (its loads summed after each rate evaluation, the body checked after each step)
FLOATING = ("floating_box_2d.toml", ["resolution.dx=0.05"])
#: a moving paddle, and a damping zone at the far end
WAVETANK = ("wavetank_piston.toml", ["resolution.dx=0.05", "wavetank.damping_length=1.5"])


def simulation(repo, case=DAMBREAK, sets=(), backend=None, then=None):
    """The case's simulation; with ``backend``, the same simulation built again with that backend
    passed explicitly (after calling ``then()``, if given, on the way)."""
    name, base = case
    setup = build(load_case(repo / "cases" / name, [*base, *sets]))
    if then is not None:
        then()
    if backend is None:
        return setup.simulation
    return dataclasses.replace(setup.simulation, backend=backend)


def steps(sim, n):
    for _ in range(n):
        sim.advance(1.0)
    return sim


def state(sim) -> dict:
    sim.to_host()
    out = {k: a.copy() for k, a in sim.particles.state_arrays().items()}
    out.update({k: getattr(sim, k).copy() for k in ("acc", "drho", "pressure", "sound",
                                                    "visc_max")})
    out["time, step, dt"] = np.array([sim.time, sim.step_count, sim._last_dt])
    return out


def assert_same(a: dict, b: dict):
    assert a.keys() == b.keys()
    for k, v in a.items():
        assert v.dtype == b[k].dtype and np.array_equal(v, b[k]), k


def differs(a: dict, b: dict) -> bool:
    return any(not np.array_equal(a[k], b[k]) for k in a)


# --------------------------------------------------------------------------------------------
# (a) an explicit CpuBackend gives the default's arrays
# --------------------------------------------------------------------------------------------
CONFIGS = {"symplectic": [], "leapfrog": ["time.integrator=leapfrog"],
           "verlet": ["time.integrator=verlet"],
           "predictor_corrector": ["time.integrator=predictor_corrector"],
           "mdbc": ["boundaries.model=mdbc"]}


def test_the_default_backend_is_the_cpu(repo):
    sim = simulation(repo)
    assert type(sim.backend) is CpuBackend
    assert BACKENDS.names == ("cpu", "cuda") and BACKENDS.default == "cpu"
    assert backend_class("cpu") is CpuBackend and type(make_backend()) is CpuBackend
    assert isinstance(CpuBackend.integrate, IntegrationKernels)


@pytest.mark.parametrize("config", CONFIGS)
def test_an_explicit_cpu_backend_gives_the_defaults_arrays(repo, config):
    default = steps(simulation(repo, sets=CONFIGS[config]), 6)
    explicit = steps(simulation(repo, sets=CONFIGS[config], backend=CpuBackend()), 6)
    assert type(explicit.backend) is CpuBackend and explicit.backend is not default.backend
    assert_same(state(explicit), state(default))
    assert explicit.timings.keys() == {"sort", "rates", "pair_loop", "boundaries", "step"}


class Perturbed(CpuBackend):
    """Reports a 0.1 % larger maximum sound speed: a shorter time step."""

    def step_maxima(self, sim):
        amax, vmax, cmax, mu, nonfinite = super().step_maxima(sim)
        return amax, vmax, cmax * 1.001, mu, nonfinite


def test_the_comparison_sees_a_backend_that_computes_otherwise(repo):
    """The comparison above can fail: a backend that differs in one reduction is caught."""
    default = steps(simulation(repo), 6)
    other = steps(simulation(repo, backend=Perturbed()), 6)
    assert differs(state(other), state(default))


def test_a_backend_missing_an_operation_cannot_be_made():
    class Incomplete(Backend):
        integrate = CpuBackend.integrate

        def sort(self, sim, boundary):
            pass

    with pytest.raises(TypeError, match="abstract"):
        Incomplete()


# --------------------------------------------------------------------------------------------
# (b) every operation of a step goes through the backend, for every integrator
# --------------------------------------------------------------------------------------------
class Bypass(AssertionError):
    """The step loop did work on the particles without its backend."""


#: the names of the operations now running (a stack: operations do not nest today)
_RUNNING: list[str] = []
#: the interface: its operations, and the update kernels of backend.integrate
OPERATIONS = sorted(Backend.__abstractmethods__ - {"integrate"})
KERNELS = [f"integrate.{k}" for k in IntegrationKernels._fields]


class Recording(CpuBackend):
    """The CPU backend, logging each operation (and each update kernel) it is asked for."""

    def __init__(self):
        self.calls = []
        for name in OPERATIONS:
            setattr(self, name, self._recorded(name, getattr(super(), name)))
        self.integrate = IntegrationKernels(*(
            self._recorded(f"integrate.{k}", fn) for k, fn in CpuBackend.integrate._asdict().items()))

    def _recorded(self, name, fn):
        def operation(*args, **kwargs):
            self.calls.append(name)
            _RUNNING.append(name)
            try:
                return fn(*args, **kwargs)
            finally:
                _RUNNING.pop()

        return operation


#: the methods that do work on the particles, allowed only inside a backend operation
WORKERS = [(CellList, "sort"), (Scheme, "rates"), (Scheme, "filter_density"),
           (ModifiedDynamicBoundary, "apply"), (MovingBoundaries, "apply"), (DampingZone, "apply"),
           (FloatingBodies, "update_loads")]
#: the modules of the step loop, whose numba kernels only the backend may call
LOOP_MODULES = [solver, integrators, guards, eos, reductions]


@pytest.fixture
def seam(monkeypatch):
    """Forbid every way around the backend (module docstring); returns the patched names."""
    patched = []

    def forbidden(where):
        def kernel(*args, **kwargs):
            raise Bypass(f"{where} was called directly, not through sim.backend")

        return kernel

    def only_in_an_operation(where, method):
        def worker(*args, **kwargs):
            if not _RUNNING:
                raise Bypass(f"{where} was called outside a backend operation")
            return method(*args, **kwargs)

        return worker

    def install():
        if patched:  # installed already
            return patched
        for module in LOOP_MODULES:
            for name, obj in vars(module).copy().items():
                if isinstance(obj, Dispatcher):
                    monkeypatch.setattr(module, name, forbidden(f"{module.__name__}.{name}"))
                    patched.append(f"{module.__name__}.{name}")
        for cls, name in WORKERS:
            monkeypatch.setattr(cls, name, only_in_an_operation(f"{cls.__name__}.{name}",
                                                                getattr(cls, name)))
            patched.append(f"{cls.__name__}.{name}")
        return patched

    return install


def one_step(integrator_step, walls=False, motions=False, damping=False, bodies=False):
    """The operations of one ``advance``: its snapshot, the integrator's step (each rate
    evaluation: the wall model, the equation of state, the pair loop, the bodies' loads), the
    damping zone, the filter and the guards (the bodies' check reads their particles' positions
    on the host)."""
    rates = ((["apply_walls"] if walls else []) + ["update_pressure", "pair_rates"]
             + (["body_loads"] if bodies else []))
    out = ["snapshot"]
    for op in integrator_step:
        if op == "rates":
            out += rates
        elif op != "apply_motions" or motions:
            out.append(op)
    return (out + (["apply_damping"] if damping else []) + ["filter_density", "classify"]
            + (["to_host"] if bodies else []))


SYMPLECTIC = ["sort", "rates", "step_maxima", "integrate.symplectic_predictor", "apply_motions",
              "rates", "integrate.symplectic_corrector", "apply_motions"]
PREDICTOR_CORRECTOR = [op.replace("integrate.symplectic_corrector",
                                  "integrate.predictor_corrector_final") for op in SYMPLECTIC]
LEAPFROG_FIRST = ["sort", "rates", "copy", "copy", "step_maxima"]
LEAPFROG = ["integrate.leapfrog_predict", "apply_motions", "sort", "rates",
            "integrate.leapfrog_correct", "step_maxima"]
VERLET = ["sort", "rates", "step_maxima", "integrate.verlet_update", "apply_motions"]

#: (case, settings, the first step's integrator operations, the next steps', the options)
STEPS = {
    "symplectic": (DAMBREAK, [], SYMPLECTIC, SYMPLECTIC, {}),
    "leapfrog": (DAMBREAK, ["time.integrator=leapfrog"], LEAPFROG_FIRST + LEAPFROG, LEAPFROG, {}),
    "verlet": (DAMBREAK, ["time.integrator=verlet"], VERLET, VERLET, {}),
    "predictor_corrector": (DAMBREAK, ["time.integrator=predictor_corrector"],
                            PREDICTOR_CORRECTOR, PREDICTOR_CORRECTOR, {}),
    "mdbc symplectic": (DAMBREAK, ["boundaries.model=mdbc"], SYMPLECTIC, SYMPLECTIC,
                        {"walls": True}),
    "mdbc leapfrog": (DAMBREAK, ["boundaries.model=mdbc", "time.integrator=leapfrog"],
                      LEAPFROG_FIRST + LEAPFROG, LEAPFROG, {"walls": True}),
    "wavetank symplectic": (WAVETANK, ["time.integrator=symplectic"], SYMPLECTIC, SYMPLECTIC,
                            {"motions": True, "damping": True}),
    "wavetank verlet": (WAVETANK, ["time.integrator=verlet"], VERLET, VERLET,
                        {"motions": True, "damping": True}),
    "filter shepard": (DAMBREAK, ["physics.density_filter=shepard", "physics.shepard.every=1"],
                       SYMPLECTIC, SYMPLECTIC, {}),
    "floating body": (FLOATING, [], SYMPLECTIC, SYMPLECTIC,
                      {"walls": True, "motions": True, "bodies": True}),
}


def record(repo, seam, config, n=3):
    case, sets, first, later, options = STEPS[config]
    steps(simulation(repo, case, sets), n)  # compiles every kernel before they are patched
    backend = Recording()
    sim = simulation(repo, case, sets, backend=backend, then=seam)  # built, then patched
    assert {"pysphysics.integrators.symplectic_predictor", "pysphysics.guards.classify_particles",
            "CellList.sort", "Scheme.rates"} <= set(seam())
    built = backend.calls[:]
    per_step = []
    for _ in range(n):
        backend.calls.clear()
        sim.advance(1.0)
        per_step.append(backend.calls[:])
    expected = [one_step(first, **options)] + [one_step(later, **options)] * (n - 1)
    return sim, backend, built, per_step, expected


@pytest.mark.parametrize("config", STEPS)
def test_every_operation_of_a_step_goes_through_the_backend(repo, seam, config):
    sim, backend, built, per_step, expected = record(repo, seam, config)
    assert built == ["to_device", "sort", "update_pressure"]
    assert per_step == expected
    assert sim.step_count == 3 and np.all(np.isfinite(sim.particles.pos))
    backend.calls.clear()
    sim.run(sim.time + 1e-4, output_times=[sim.time + 1e-4])
    assert "to_host" in backend.calls  # before the observers of an output time
    backend.calls.clear()
    sim.checkpoint_state()
    assert backend.calls == ["to_host"]


def test_the_steps_use_the_whole_interface():
    """Every operation of the interface is used by one of the steps above (the walls' density
    update of the symplectic predictor runs inside its compiled body)."""
    used = {"to_device", "to_host"}
    for _, _, first, later, options in STEPS.values():
        used.update(one_step(first, **options) + one_step(later, **options))
    assert set(OPERATIONS + KERNELS) - used == {"integrate.update_boundary_density"}


def test_dropping_particles_goes_through_the_backend(repo, seam):
    sim = steps(simulation(repo), 1)
    seam()
    backend = Recording()
    sim.backend = backend
    sim.drop_fluid([0, 1])
    assert backend.calls == ["to_host", "to_device", "sort", "update_pressure"]
    backend.calls.clear()
    steps(sim, 1)
    assert backend.calls == one_step(SYMPLECTIC)


# --------------------------------------------------------------------------------------------
# (c) the bypass check can fail
# --------------------------------------------------------------------------------------------
class BypassingVerlet(integrators.Verlet):
    """Verlet as it was before the seam: its update kernel called as a module function."""

    def step(self, sim):
        p = sim.particles
        sim.sort()
        sim.evaluate_rates()
        dt = sim.choose_dt()
        integrators.verlet_update(p.pos, p.vel, p.rho, sim.acc, sim.drho, p.n_fluid, dt, sim.rho0,
                                  p.extras["vel_prev"], p.extras["rho_prev"], True)
        return dt


def test_an_integrator_calling_its_kernel_directly_is_caught(repo, seam):
    steps(simulation(repo, sets=["time.integrator=verlet"]), 1)
    sim = simulation(repo, sets=["time.integrator=verlet"], backend=Recording(), then=seam)
    sim.integrator = BypassingVerlet()
    sim.integrator.setup(sim.particles)
    with pytest.raises(Bypass, match="integrators.verlet_update"):
        sim.advance(1.0)


def test_a_loop_sorting_without_its_backend_is_caught(repo, seam, monkeypatch):
    steps(simulation(repo), 1)
    sim = simulation(repo, backend=Recording(), then=seam)

    def sort_as_before_the_seam(self):
        self.cells.sort(self.particles, fluid=True, boundary=self.motions is not None)

    monkeypatch.setattr(solver.Simulation, "sort", sort_as_before_the_seam)
    with pytest.raises(Bypass, match="CellList.sort"):
        sim.advance(1.0)


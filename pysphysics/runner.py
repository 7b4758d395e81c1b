"""Running a case: the application layer between the command line and the core.

``run_case`` assembles the run from the case (:func:`build`), prepares the run directory
(:mod:`pysphysics.rundir`), attaches the observers (:mod:`pysphysics.observers`), restores a
checkpoint (``Simulation.restore``), runs to the end time, and records the outcome in
``summary.json`` whatever it was. No physics is decided here beyond reading the case.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import __version__
from .boundaries import initial_wall_density
from .boundaries.damping import DampingZone
from .boundaries.mdbc import ModifiedDynamicBoundary
from .boundaries.motion import MovingBoundaries
from .cases import GENERATORS
from .eos import hydrostatic_density, speed_of_sound, tait_b
from .integrators import INTEGRATORS
from .kernels import support_radius
from .memory import run_bytes
from .neighbours import CellList
from .particles import ParticleSet
from .scheme import Scheme
from .guards import Bounds, Guards, GuardFailure
from .boundaries.wavemakers import wavemaker
from .derived import HEADROOM, wall_layers
from .io.checkpoint import CheckpointError, check_same_case, read_checkpoint
from .io.files import atomic_write_text
from .observers import (Checkpointer, ParticleOutput, RunLog, StepClock, gauge_recorder,
                        write_failure_files)
from .rundir import (check_run_directory, environment_info, prepare_run_directory,
                     run_directory, write_json)
from .solver import Simulation, TimeStepControl


@dataclass
class Setup:
    """Everything a run needs, built once from the case."""

    case: object
    scene: object
    particles: ParticleSet
    scheme: Scheme
    simulation: Simulation
    derived: dict

    def fluid_outside_tank(self) -> int:
        """Fluid particles outside the tank's walls (above the walls counts as outside)."""
        p = self.particles
        nf = p.n_fluid
        wall = self.derived["wall_layers"] * self.case.resolution.dx
        lo = self.scene.tank_lower - wall
        hi = self.scene.tank_upper + wall
        pos = p.pos[:, :nf]
        inside = np.all((pos >= lo[:, None]) & (pos <= hi[:, None]), axis=0)
        return int(nf - inside.sum())


def fluid_outside_tank(setup: Setup) -> int:
    """Fluid particles outside the tank's walls (:meth:`Setup.fluid_outside_tank`)."""
    return setup.fluid_outside_tank()


def _generator_arguments(case, dim, dx, layers, paddle_retreat=0.0):
    name = case.case.generator
    table = getattr(case, name)
    args = {k: v for k, v in table.to_dict().items()}
    if dim == 2:
        args = {k: v for k, v in args.items() if k not in ("tank_width", "column_depth")}
    if name == "wavetank":
        args = {k: v for k, v in args.items() if k not in ("damping_length", "damping_rate")}
        args["paddle_retreat"] = paddle_retreat
    return name, dict(dim=dim, dx=dx, layers=layers, **args)


def build(case, offset=None, end_time: float | None = None) -> Setup:
    """Generate the particles and compose the scheme the case asks for (the whole scene translated
    by ``offset`` metres when given); ``end_time`` is the run's end when it is not
    ``case.end_time`` (``--end-time``): the run length is estimated and checked to it.
    Raises :class:`~pysphysics.io.casefile.CaseError` for a case refused once it is built
    (:mod:`pysphysics.plausibility`)."""
    end = case.case.end_time if end_time is None else end_time
    dim = case.case.dimensions
    dx = case.resolution.dx
    h = case.resolution.h_factor * dx
    layers = wall_layers(case)
    motion, wave = (wavemaker(case) if case.case.generator == "wavetank" else (None, {}))
    gen_name, gen_args = _generator_arguments(case, dim, dx, layers,
                                              wave.get("paddle_retreat", 0.0))
    scene = GENERATORS[gen_name](**gen_args)
    if offset is not None:
        if motion is not None:
            raise ValueError("a wave tank cannot be shifted")
        scene = scene.shifted(offset)

    fl = case.fluid
    c0 = speed_of_sound(fl.c0_coefficient, fl.gravity, scene.water_height)
    b = tait_b(fl.rho0, c0, fl.gamma)
    rho_fluid = hydrostatic_density(scene.water_level - scene.fluid[:, -1], fl.rho0, b, fl.gamma,
                                    fl.gravity)
    support = support_radius(case.physics.kernel) * h
    rho_wall = initial_wall_density(scene.boundary, scene, support, fl.rho0, b, fl.gamma, fl.gravity)
    particles = ParticleSet.from_blocks(scene.fluid, scene.boundary, rho_fluid, rho_wall,
                                        fl.rho0 * dx**dim)
    motions = None
    if motion is not None:
        motions = MovingBoundaries([motion])
        MovingBoundaries.tag(particles, scene.boundary_motion)

    ph = case.physics
    art = ph.artificial if ph.viscosity == "artificial" else None
    diffusion_table = getattr(ph, ph.density_diffusion, None) if ph.density_diffusion != "none" else None
    scheme = Scheme(dim=dim, kernel=ph.kernel, viscosity=ph.viscosity, h=h,
                    alpha=art.alpha if art else 0.0, beta=art.beta if art else 0.0,
                    nu=(getattr(ph, ph.viscosity).kinematic_viscosity
                        if ph.viscosity in ("laminar", "laminar_sps") else 0.0),
                    sps_delta=dx,
                    smagorinsky=ph.laminar_sps.smagorinsky if ph.viscosity == "laminar_sps" else 0.12,
                    blin=ph.laminar_sps.blin if ph.viscosity == "laminar_sps" else 0.0066,
                    precision=ph.precision,
                    density_filter=ph.density_filter,
                    filter_every=(getattr(ph, ph.density_filter).every
                                  if ph.density_filter != "none" else 30),
                    diffusion=ph.density_diffusion,
                    delta=diffusion_table.delta if diffusion_table else 0.0,
                    c0=c0, rho0=fl.rho0, g=fl.gravity, gamma=fl.gamma,
                    wall_continuity=case.boundaries.model == "dynamic")
    walls = None
    if case.boundaries.model == "mdbc":
        walls = ModifiedDynamicBoundary.for_scene(scene, particles.n_fluid, scheme.kernel_id, h,
                                                  scheme.kernel_alpha, fl.rho0, support)
    if case.time.integrator == "verlet":
        integrator = INTEGRATORS["verlet"](case.time.verlet.euler_every)
    else:
        integrator = INTEGRATORS[case.time.integrator]()

    wall = layers * dx
    lower = scene.tank_lower - wall - support
    upper = scene.tank_upper + wall + support
    upper[-1] += HEADROOM * (scene.tank_upper[-1] - scene.tank_lower[-1])
    lower = np.minimum(lower, scene.boundary.min(axis=0) - support)  # e.g. the bed behind a paddle
    cells = CellList(lower, upper, support)
    gravity = np.zeros(dim)
    gravity[-1] = -fl.gravity
    control = TimeStepControl(cfl=case.time.cfl, h=h, dt_min=case.time.dt_min)
    guards = build_guards(case, scene, lower, upper, dx, paddle=motion)
    damping = None
    if case.case.generator == "wavetank" and case.wavetank.damping_length > 0:
        tank = case.wavetank
        rate = tank.damping_rate or 2 * math.pi / case.wavemaker.period
        damping = DampingZone(scene.tank_upper[0] - tank.damping_length, scene.tank_upper[0], rate)
        wave["damping"] = {"x0": damping.x0, "x1": damping.x1, "rate": rate}
    sim = Simulation(particles, scheme, cells, integrator, control, rho0=fl.rho0, tait_b=b,
                     gamma=fl.gamma, c0=c0, gravity=gravity, guards=guards, motions=motions,
                     damping=damping, walls=walls)

    # At rest the acceleration is g and the sound speed c0: the first step's value.
    dt0 = control(fl.gravity, c0 * (rho_fluid.max() / fl.rho0) ** (0.5 * (fl.gamma - 1)), 0.0)
    derived = {
        "fluid_particles": particles.n_fluid,
        "boundary_particles": particles.n_boundary,
        "wall_layers": layers,
        "h": h,
        "c0": c0,
        "tait_B": b,
        "water_height_for_c0": scene.water_height,
        "particle_mass": float(fl.rho0 * dx**dim),
        "first_dt": dt0,
        "end_time": end,
        "steps_to_end_estimate": (int(math.ceil(end / dt0)) if math.isfinite(end / dt0)
                                  else math.inf),
        "rate_evaluations_per_step": integrator.evaluations_per_step,
        "memory_MiB": run_bytes(sim) / 2**20,
        "cells": [int(c) for c in cells.ncell],
        "pair_loop_terms": scheme.terms(),
    }
    if wave:
        derived["wavemaker"] = wave
    setup = Setup(case, scene, particles, scheme, sim, derived)
    # What needs the scene and the first step: run length, gauges inside the tank, a first step
    # above dt_min, a viscosity the step can carry. Raises CaseError (exit 2), before any step.
    from .plausibility import check_setup

    check_setup(case, setup, None if end == case.case.end_time else end)
    return setup


def build_guards(case, scene, lower, upper, dx, paddle=None) -> Guards:
    """Per-step checks: density band, domain box, walls (a fluid particle more than dx/2 behind a
    tank face, below the top of the walls, below the scene's floor profile or behind the paddle
    face, has penetrated)."""
    g = case.guards
    floor = {} if scene.floor is None else {"floor_x": np.asarray(scene.floor[0], float),
                                            "floor_z": np.asarray(scene.floor[1], float)}
    if scene.solids is not None:
        floor["solids"] = np.ascontiguousarray(scene.solids, dtype=float)
    bounds = Bounds(domain_lower=np.asarray(lower, float), domain_upper=np.asarray(upper, float),
                    wall_lower=scene.tank_lower.astype(float), wall_upper=scene.tank_upper.astype(float),
                    wall_top=float(scene.tank_upper[-1]), tolerance=0.5 * dx, **floor)
    return Guards(bounds, case.fluid.rho0, g.density_min, g.density_max, g.on_escape, paddle=paddle)


def describe(setup: Setup) -> str:
    """Human-readable derived values, as ``pysphysics check`` prints them."""
    from .io.rules import THROUGHPUT
    from .plausibility import duration_text, run_estimate

    d = setup.derived
    run = run_estimate(setup, d.get("end_time"))
    lines = [
        f"particles        {d['fluid_particles'] + d['boundary_particles']}  "
        f"(fluid {d['fluid_particles']}, boundary {d['boundary_particles']} in "
        f"{d['wall_layers']} wall layers)",
        f"h                {d['h']:.6g} m  (support 2h = {2 * d['h']:.6g} m)",
        f"c0               {d['c0']:.6g} m/s  (H = {d['water_height_for_c0']:.6g} m)",
        f"B (Tait)         {d['tait_B']:.6g} Pa",
        f"particle mass    {d['particle_mass']:.6g} kg" + (" per m" if len(d['cells']) == 2 else ""),
        f"first dt         {d['first_dt']:.4g} s  (at rest: CFL h / c0)",
        f"steps to end     ~{d['steps_to_end_estimate']}  (at the first dt; "
        f"{d['rate_evaluations_per_step']} rate evaluation(s) per step)",
        f"run length       ~{run['particle_steps']:.3g} particle-steps, about "
        f"{duration_text(run['seconds'])} at {THROUGHPUT:,.0f} particle-steps/s (limit "
        f"guards.max_particle_steps = {setup.case.guards.max_particle_steps:.3g})",
        f"memory           {d['memory_MiB']:.1f} MiB",
        f"cell grid        {' x '.join(map(str, d['cells']))}",
        "pair loop        " + "; ".join(d["pair_loop_terms"]),
    ]
    w = d.get("wavemaker")
    if w and w["motion"] == "regular":
        lines.append(
            f"wavemaker        {w['paddle']}: T = {w['period']:.4g} s, kh = {w['kh']:.4g}, "
            f"L = {w['wavelength']:.4g} m, stroke S = {w['stroke']:.4g} m -> H = "
            f"{w['target_height']:.4g} m (H/S = {w['transfer_function']:.4g}, Biesel)"
            + (f", 2nd-order amplitude {w['second_order_amplitude']:.3g} m"
               if w["second_order_amplitude"] else ""))
    elif w:
        lines.append(f"wavemaker        {w['paddle']} driven by a motion file")
    if w and "damping" in w:
        z = w["damping"]
        lines.append(f"damping zone     x = {z['x0']:.4g} .. {z['x1']:.4g} m, peak rate "
                     f"{z['rate']:.4g} 1/s")
    return "\n".join(lines)


def output_times(end_time: float, interval: float, start: float = 0.0):
    """The output times after ``start`` up to ``end_time`` (always included), every ``interval``.

    Each is rounded to 12 significant digits: ``3 * 0.05`` is 0.15000000000000002 in binary, and
    the frames' times (the PVD's ``timestep``, the log) should read 0.15 as the user wrote it."""
    n = int(math.floor((end_time - start) / interval + 1e-9))
    times = [float(f"{start + k * interval:.12g}") for k in range(1, n + 1)]
    if not times or times[-1] < end_time - 1e-9 * max(1.0, end_time):
        times.append(end_time)
    return times


@dataclass
class RunSummary:
    run_dir: Path
    particles: int
    steps: int
    simulated_time: float
    wall_time: float
    startup_time: float  # compile (or cache load) + first step
    particle_steps_per_second: float
    outside_tank: int
    outcome: str = "done"  # "done", "interrupted by SIGINT|SIGTERM" or "failed (<check>)"
    dropped: int = 0  # escaped fluid particles removed (guards.on_escape = "drop")
    # When the run did not finish: what stopped it, at which time and step ("check", "time",
    # "step", and for a failed write "file", "error", "errno"); the last checkpoint's time.
    failure: dict | None = None
    checkpoint_time: float | None = None

    def text(self) -> str:
        dropped = f"; {self.dropped} escaped particles dropped" if self.dropped else ""
        return (f"{self.outcome}: {self.particles} particles, {self.steps} steps to t = {self.simulated_time:.4g} s "
                f"in {self.wall_time:.1f} s wall ({self.startup_time:.1f} s compile/start-up); "
                f"{self.particle_steps_per_second / 1e6:.2f} M particle-steps/s after start-up; "
                f"output in {self.run_dir}{dropped}")


class OutputFailure(Exception):
    """A file of the run could not be written (disk full, file-system error): the run stopped.

    ``error`` is the ``OSError`` (its ``filename`` the file that could not be written), ``summary``
    the :class:`RunSummary` of the stopped run, ``summary_written`` whether ``summary.json`` could
    still be written."""

    def __init__(self, error: OSError, summary: "RunSummary", summary_written: bool):
        super().__init__(f"could not write {error.filename}: {error.strerror or error}")
        self.error, self.summary, self.summary_written = error, summary, summary_written


class StopRequest:
    """SIGINT / SIGTERM set a flag; the run stops at the end of the step in progress."""

    def __init__(self):
        self.signal = None
        self._old = {}

    def __enter__(self):
        import signal
        import threading

        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self._old[sig] = signal.signal(sig, self._handler)
        return self

    def _handler(self, signum, frame):
        self.signal = signum

    def __exit__(self, *exc):
        import signal

        for sig, old in self._old.items():
            signal.signal(sig, old)
        return False

    def __call__(self) -> bool:
        return self.signal is not None


def run_case(case, out=None, threads=None, observers=(), end_time=None, restart=None,
             overwrite=False, restart_hint: str | None = None, announce=None) -> RunSummary:
    """Run a validated case end to end, writing the self-describing run directory.

    ``restart``: a run directory to continue from its checkpoint; ``restart_hint``: the command
    that continues this run, written to the log when it stops early; ``announce()`` is called
    once the run directory and the checkpoint have been accepted, before the build. Raises
    :class:`RunDirectoryError`, :class:`CheckpointError` (bad input), :class:`GuardFailure`
    (after writing the failure files) or :class:`OutputFailure` (a file could not be written).
    ``summary.json`` records the outcome in every case, when the disk lets it be written.
    """
    from .jit import set_threads

    threads = set_threads(threads)
    end = case.case.end_time if end_time is None else end_time
    if restart is not None:
        run_dir = Path(restart)
        arrays, meta = read_checkpoint(run_dir)
        if end <= float(meta["time"]) * (1 + 1e-12):
            raise CheckpointError(
                f"the checkpoint in {run_dir} is at t = {meta['time']:.6g} s and the run is asked "
                f"to end at t = {end:g} s: nothing is left to run; pass --end-time with a time "
                f"after {meta['time']:.6g} s")
    else:
        run_dir = run_directory(case, out)
        check_run_directory(run_dir, overwrite)
    if announce is not None:
        announce()
    t_wall0 = time.perf_counter()
    setup = build(case, end_time=end)  # a refused case leaves the run directory as it was
    sim = setup.simulation
    if restart is None:
        prepare_run_directory(run_dir, overwrite)
    else:
        check_same_case(case.to_dict(), meta["case"], run_dir)
        try:
            sim.restore(arrays, meta)
        except ValueError as e:
            raise CheckpointError(f"the checkpoint in {run_dir} cannot continue this run: {e}") from None
    hint = restart_hint or f"--restart {run_dir}"
    log = gauges = None
    checkpoints = Checkpointer(run_dir, case.to_dict(), case.output.checkpoint_every,
                               last_time=sim.time if restart is not None else None)
    clock = None
    outcome, failure, write_error = "done", None, None
    try:
        try:
            atomic_write_text(run_dir / "case.toml", case.to_toml())
            log = RunLog(run_dir / "run.log", setup, append=restart is not None)
            if restart is not None:
                log.write(f"restart from the checkpoint at t = {sim.time:.6g} s, step {sim.step_count}")
            else:
                log.write(f"pysphysics {__version__} run of {case.source or '<case>'}")
            log.write(describe(setup))
            output = ParticleOutput(run_dir, restart_time=sim.time if restart is not None else None)
            last = output.writer.last_time
            if last is None or last < sim.time:
                # the initial state, t = 0; on a restart, the checkpoint's state when its frame is
                # missing (a checkpoint written when a frame could not be)
                output.frame(sim)
            gauges = gauge_recorder(setup, run_dir,
                                    restart_time=sim.time if restart is not None else None)
            extra = [gauges] if gauges is not None else []
            if gauges is not None and restart is None:
                gauges.on_step(sim, None)  # the initial state, t = 0
            times = output_times(end, case.output.interval)
            clock = StepClock(log, threads)
            with StopRequest() as stop:
                sim.run(end, times, [clock, output, log, checkpoints, *extra, *observers], stop=stop)
                if stop():
                    import signal as _signal

                    name = _signal.Signals(stop.signal).name
                    outcome = f"interrupted by {name}"
                    failure = {"check": name, "time": sim.time, "step": sim.step_count}
                    log.write(f"stopped by {name} at t = {sim.time:.6g} s, step "
                              f"{sim.step_count}; restart with: {hint}")
                    if not output.writer.frames or output.writer.frames[-1][0] < sim.time:
                        output.frame(sim)
                checkpoints.write(sim)
        except OSError as error:
            write_error = error
            outcome = "failed (output)"
            failure = {"check": "output", "time": sim.time, "step": sim.step_count,
                       "file": str(error.filename) if error.filename else None,
                       "error": error.strerror or str(error),
                       "errno": errno_name(error.errno)}
            # A checkpoint of the state reached, if the disk still takes one: a full disk is
            # often freed by the user, and the restart then writes the frame that failed.
            try:
                checkpoints.write(sim)
            except OSError as second:
                failure["checkpoint_error"] = second.strerror or str(second)
            if log is not None:
                log.try_write(f"could not write {failure['file']}: {failure['error']} at t = "
                              f"{sim.time:.6g} s, step {sim.step_count}")
            raise
    except GuardFailure as guard:
        outcome = f"failed ({guard.check})"
        failure = {"check": guard.check, "time": sim.time, "step": sim.step_count,
                   "particles": len(guard.offending)}
        try:
            t_good, step_good = write_failure_files(run_dir, sim, guard)
            log.try_write(f"guard failed: {guard}")
            log.try_write(f"wrote failure_last_good.vtu (t = {t_good:.6g} s, step {step_good}) "
                          f"and failure_offending.vtu ({len(guard.offending)} particles)")
        except OSError as error:
            failure["failure_files_error"] = f"{error.filename}: {error.strerror or error}"
        raise
    finally:
        wall = time.perf_counter() - t_wall0
        summary = RunSummary(run_dir, setup.particles.n, sim.step_count, sim.time, wall,
                             clock.startup if clock else 0.0, clock.rate(sim) if clock else 0.0,
                             setup.fluid_outside_tank(), outcome,
                             sim.guards.dropped if sim.guards else 0, failure,
                             checkpoints.last_time)
        timings = {k: round(v, 4) for k, v in sim.timings.items()}
        if log is not None:
            log.try_write(f"timings (s): {json.dumps(timings)}")
            log.try_write(summary.text())
            log.close()
        if gauges is not None:
            gauges.close()
        try:
            write_json(run_dir / "summary.json", {
                **{k: (str(v) if isinstance(v, Path) else v) for k, v in summary.__dict__.items()},
                "derived": setup.derived, "timings": timings,
                "environment": environment_info(threads),
            })
            summary_written = True
        except OSError:
            summary_written = False
        if outcome == "failed (output)":
            raise OutputFailure(write_error, summary, summary_written) from None
    return summary


def errno_name(number) -> str | None:
    """'ENOSPC' for 28: the symbolic name of an OS error number."""
    import errno

    return errno.errorcode.get(number) if number is not None else None

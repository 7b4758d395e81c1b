"""From a validated case to a running simulation, and the run directory it writes.

This is the glue between the layers: case (io) -> scene (cases) -> particles, scheme, integrator
(core) -> observers (io). No physics is decided here beyond reading the case.
"""

from __future__ import annotations

import json
import math
import os
import platform
import sys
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
from .io.schema import min_wall_layers
from .kernels import support_radius
from .memory import run_bytes
from .neighbours import CellList
from .particles import ParticleSet
from .scheme import Scheme
from .guards import Bounds, Guards, GuardFailure
from .io.checkpoint import CheckpointError, read_checkpoint, write_checkpoint
from .io.files import LineFile, atomic_write_text
from .solver import Simulation, TimeStepControl

# Room above the tank walls for splashes before particles are clamped into the top cells (m, as a
# fraction of the tank height). Clamped particles are still handled correctly, only more slowly.
HEADROOM = 0.5


@dataclass
class Setup:
    """Everything a run needs, built once from the case."""

    case: object
    scene: object
    particles: ParticleSet
    scheme: Scheme
    simulation: Simulation
    derived: dict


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


def wavemaker(case) -> tuple[object, dict]:
    """The paddle motion of a wave-tank case and the wave it aims at (linear theory)."""
    from .boundaries.motion import Flap, Piston, RegularSignal, TabulatedSignal
    from .waves import (flap_angle_amplitude, second_order_paddle, stroke_for_height,
                        transfer_function, wavenumber)

    wm, tank, g = case.wavemaker, case.wavetank, case.fluid.gravity
    depth, d = tank.depth, wm.hinge_depth
    info = {"paddle": wm.paddle, "motion": wm.motion}
    if wm.motion == "file":
        path = Path(wm.file).expanduser()
        if not path.is_absolute() and case.source:
            path = Path(case.source).parent / path
        signal = TabulatedSignal.read(path, 1.0 if wm.paddle == "piston" else math.pi / 180.0)
    else:
        k = float(wavenumber(wm.period, depth, g))
        kh = k * depth
        ratio = float(transfer_function(kh, wm.paddle, d / depth))
        stroke = wm.stroke if wm.stroke > 0 else float(
            stroke_for_height(wm.wave_height, wm.period, depth, wm.paddle, d, g))
        height = wm.wave_height if wm.wave_height > 0 else stroke * ratio
        second = 0j  # still-water-level X2 = Re{second e^(-2 i w t)}, m
        if wm.order == 2:
            second = second_order_paddle(height, wm.period, depth, wm.paddle, d, g).x2
        if wm.paddle == "piston":
            amplitude, second_angle = 0.5 * stroke, second
        else:  # a flap turns by X / (h + d); the O(theta^3) of tan is third order
            amplitude = float(flap_angle_amplitude(stroke, depth, d))
            second_angle = second / (depth + d)
        signal = RegularSignal(amplitude, wm.period, wm.ramp_periods * wm.period,
                               second_angle.imag, second_angle.real)
        info.update(period=wm.period, kh=kh, wavelength=2 * math.pi / k, stroke=stroke,
                    target_height=height, transfer_function=ratio,
                    second_order_amplitude=abs(second),
                    amplitude=amplitude)
    if wm.paddle == "piston":
        motion = Piston(signal)
        retreat = max(0.0, -signal.extent[0])
    else:
        motion = Flap(signal, hinge_x=0.0, hinge_z=-d)
        retreat = (tank.tank_height + d) * math.sin(max(abs(a) for a in signal.extent))
    info["paddle_retreat"] = retreat
    return motion, info


def build(case, offset=None) -> Setup:
    """Generate the particles and compose the scheme the case asks for (the whole scene translated
    by ``offset`` metres when given)."""
    dim = case.case.dimensions
    dx = case.resolution.dx
    h = case.resolution.h_factor * dx
    layers = case.boundaries.layers or min_wall_layers(case.resolution.h_factor, case.physics.kernel)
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
        "steps_to_end_estimate": int(math.ceil(case.case.end_time / dt0)),
        "rate_evaluations_per_step": integrator.evaluations_per_step,
        "memory_MiB": run_bytes(sim) / 2**20,
        "cells": [int(c) for c in cells.ncell],
        "pair_loop_terms": scheme.terms(),
    }
    if wave:
        derived["wavemaker"] = wave
    return Setup(case, scene, particles, scheme, sim, derived)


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
    d = setup.derived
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


def run_directory(case, out: str | os.PathLike | None = None) -> Path:
    if out:
        return Path(out)
    if case.output.directory:
        return Path(case.output.directory)
    return Path("runs") / case.case.name


def output_times(end_time: float, interval: float, start: float = 0.0):
    """The output times after ``start`` up to ``end_time`` (always included), every ``interval``.

    Each is rounded to 12 significant digits: ``3 * 0.05`` is 0.15000000000000002 in binary, and
    the frames' times (the PVD's ``timestep``, the log) should read 0.15 as the user wrote it."""
    n = int(math.floor((end_time - start) / interval + 1e-9))
    times = [float(f"{start + k * interval:.12g}") for k in range(1, n + 1)]
    if not times or times[-1] < end_time - 1e-9 * max(1.0, end_time):
        times.append(end_time)
    return times


def environment_info(threads: int) -> dict:
    import numba

    from .jit import threading_layer

    return {
        "pysphysics": __version__,
        "python": sys.version.split()[0],
        "numpy": np.__version__,
        "numba": numba.__version__,
        "platform": platform.platform(),
        "threads": threads,
        "threading_layer": threading_layer(),
        "omp_wait_policy": os.environ.get("OMP_WAIT_POLICY", ""),
    }


def write_json(path: Path, data: dict):
    atomic_write_text(path, json.dumps(data, indent=2, default=float) + "\n")


def fluid_outside_tank(setup: Setup) -> int:
    """Fluid particles outside the tank's walls (above the walls counts as outside)."""
    p = setup.particles
    nf = p.n_fluid
    wall = setup.derived["wall_layers"] * setup.case.resolution.dx
    lo = setup.scene.tank_lower - wall
    hi = setup.scene.tank_upper + wall
    pos = p.pos[:, :nf]
    inside = np.all((pos >= lo[:, None]) & (pos <= hi[:, None]), axis=0)
    return int(nf - inside.sum())




class ParticleOutput:
    """Observer: one VTU per output time plus the PVD collection (rewritten after each frame)."""

    def __init__(self, run_dir: Path, restart_time: float | None = None):
        from .io.vtk_output import ParticleSeriesWriter

        if restart_time is None:
            self.writer = ParticleSeriesWriter(run_dir)
        else:
            self.writer = ParticleSeriesWriter.reopen(run_dir, restart_time=restart_time)

    def frame(self, sim):
        p = sim.particles
        sim.update_pressure()  # the pressure of the state written, not of the last half step
        self.writer.write(sim.time, p.pos.T, {
            "Velocity": p.vel.T, "Pressure": sim.pressure, "Density": p.rho, "Mass": p.mass,
            "Type": p.kind, "Id": p.pid,
        })

    def on_output(self, sim):
        self.frame(sim)

    def on_step(self, sim, info):
        pass


class RunLog:
    """Observer: a plain-text log of the run, one line per output time."""

    def __init__(self, path: Path, setup: Setup, append: bool = False):
        self.path = path
        self.setup = setup
        self.t_start = time.perf_counter()
        self.file = LineFile(path, append=append)

    def write(self, text: str):
        self.file.write(text.rstrip("\n") + "\n")

    def try_write(self, text: str):
        """Write a line if the file system lets us; for the lines written while a run ends on a
        failed write (the log itself may be on the full disk)."""
        try:
            self.write(text)
        except OSError:
            pass

    def on_output(self, sim):
        wall = time.perf_counter() - self.t_start
        self.write(f"t = {sim.time:10.5f} s  step {sim.step_count:8d}  max|v| = {sim.max_speed:8.4f} "
                   f"m/s  wall {wall:9.2f} s  fluid outside tank {fluid_outside_tank(self.setup)}")

    def on_step(self, sim, info):
        pass

    def close(self):
        self.file.close()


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


class RunDirectoryError(ValueError):
    """The run directory cannot be used as asked (it holds a run, or is not writable)."""


class OutputFailure(Exception):
    """A file of the run could not be written (disk full, file-system error): the run stopped.

    ``error`` is the ``OSError`` (its ``filename`` the file that could not be written), ``summary``
    the :class:`RunSummary` of the stopped run, ``summary_written`` whether ``summary.json`` could
    still be written."""

    def __init__(self, error: OSError, summary: "RunSummary", summary_written: bool):
        super().__init__(f"could not write {error.filename}: {error.strerror or error}")
        self.error, self.summary, self.summary_written = error, summary, summary_written


RUN_MARKERS = ("particles.pvd", "checkpoint.npz", "summary.json")

# Everything a run and the post-processing commands write into a run directory: what
# ``--overwrite`` clears, so no stale frame, gauge record or post-processing output of the earlier
# run is shown with the new one.
RUN_FILES = RUN_MARKERS + ("case.toml", "run.log", "failure_last_good.vtu", "failure_offending.vtu")
RUN_FOLDERS = ("particles", "gauges", "post")

# Keys whose change does not invalidate a checkpoint: when to stop and what to write.
RESTART_FREE_KEYS = {("case", "end_time"), ("output", "interval"), ("output", "directory"),
                     ("output", "checkpoint_every"), ("case", "name")}


def prepare_run_directory(run_dir: Path, overwrite: bool):
    """Refuse to write over an earlier run unless ``overwrite``; then clear everything the earlier
    run and its post-processing wrote (:data:`RUN_FILES`, :data:`RUN_FOLDERS`, temporary files)."""
    import shutil

    held = [m for m in RUN_MARKERS if (run_dir / m).exists()]
    if held and not overwrite:
        raise RunDirectoryError(
            f"run directory {run_dir} already holds a run ({', '.join(held)}): pass --overwrite to "
            f"replace it, --restart {run_dir} to continue it, or --out DIR for a new one")
    try:
        run_dir.mkdir(parents=True, exist_ok=True)
        probe = run_dir / ".write_test"
        probe.write_text("")
        probe.unlink()
        if overwrite:
            for name in RUN_FOLDERS:
                if (run_dir / name).is_dir():
                    shutil.rmtree(run_dir / name)
            for f in [run_dir / m for m in RUN_FILES] + list(run_dir.glob(".*.tmp")):
                if f.is_file():
                    f.unlink()
    except OSError as e:
        raise RunDirectoryError(f"cannot write to run directory {run_dir}: "
                                f"{e.strerror or e}") from None


def checkpoint_state(sim) -> tuple[dict, dict]:
    p = sim.particles
    meta = {"time": sim.time, "step": sim.step_count, "last_dt": sim._last_dt,
            "n_fluid": p.n_fluid, "integrator": sim.integrator.name,
            "integrator_state": sim.integrator.state(),
            "dropped": sim.guards.dropped if sim.guards else 0}
    return p.state_arrays(), meta


def _physics_of(case_dict):
    return {(sec, k): v for sec, table in case_dict.items() if isinstance(table, dict)
            for k, v in table.items() if (sec, k) not in RESTART_FREE_KEYS}


def restore_state(setup: Setup, arrays: dict, meta: dict, saved_case: dict, run_dir: Path):
    """Put a checkpoint's state into a freshly built setup (same case, same particles)."""
    now = _physics_of(setup.case.to_dict())
    then = _physics_of(saved_case)
    changed = sorted(f"{a}.{b}" for a, b in set(now) | set(then) if now.get((a, b)) != then.get((a, b)))
    newer = sorted(f"{a}.{b}" for a, b in set(now) - set(then))
    if newer and len(newer) == len(changed):
        raise CheckpointError(
            f"the checkpoint in {run_dir} was written by an older pysphysics, before "
            f"{', '.join(newer)} existed: this version would not continue the same run; rerun the "
            f"case, or continue it with the version that wrote it")
    if changed:
        raise CheckpointError(
            f"the case differs from the one that wrote the checkpoint in {run_dir} in "
            f"{', '.join(changed)}: only case.end_time and the output keys may change on a restart")
    if meta["integrator"] != setup.simulation.integrator.name:
        raise CheckpointError(f"checkpoint in {run_dir} was written by the {meta['integrator']} "
                              "integrator")
    p, sim = setup.particles, setup.simulation
    p.pos, p.vel, p.rho, p.mass = (np.ascontiguousarray(arrays[k]) for k in ("pos", "vel", "rho", "mass"))
    p.kind, p.pid, p.n_fluid = arrays["kind"], arrays["pid"], int(meta["n_fluid"])
    p.extras = {k[len("extra_"):]: np.ascontiguousarray(v) for k, v in arrays.items()
                if k.startswith("extra_")}
    sim._allocate()
    sim.integrator.resize(p)
    sim.integrator.restore(meta["integrator_state"])
    sim.cells.sort(p, fluid=True, boundary=True)
    sim.update_pressure()
    sim.time, sim.step_count, sim._last_dt = float(meta["time"]), int(meta["step"]), float(meta["last_dt"])
    if sim.guards is not None:
        sim.guards.dropped = int(meta.get("dropped", 0))


class StepClock:
    """Observer: times the first step (numba compile or cache load) apart from the stepping rate
    of the steps after it."""

    def __init__(self, log: RunLog, threads: int):
        self.log, self.threads = log, threads
        self.t0 = time.perf_counter()
        self.startup = 0.0
        self.steps0 = None
        self.t_run0 = self.t0

    def on_step(self, sim, info):
        if self.steps0 is None:
            self.t_run0 = time.perf_counter()
            self.startup = self.t_run0 - self.t0
            self.steps0 = sim.step_count
            self.log.write(f"environment: {json.dumps(environment_info(self.threads))}")
            self.log.write(f"first step (compile or cache load + step): {self.startup:.2f} s")

    def on_output(self, sim):
        pass

    def rate(self, sim) -> float:
        """Particle-steps per second after the first step."""
        elapsed = time.perf_counter() - self.t_run0
        steps = sim.step_count - (self.steps0 if self.steps0 is not None else sim.step_count)
        return steps * sim.particles.n / elapsed if elapsed > 0 and steps else 0.0


class Checkpointer:
    """Observer: a checkpoint every ``every`` output frames (0: only at the end); ``last_time`` is
    the simulated time of the newest checkpoint on disk (None: there is none)."""

    def __init__(self, run_dir: Path, case_dict: dict, every: int, last_time: float | None = None):
        self.run_dir, self.case_dict, self.every, self.count = run_dir, case_dict, every, 0
        self.last_time = last_time

    def write(self, sim):
        arrays, meta = checkpoint_state(sim)
        write_checkpoint(self.run_dir, arrays, {**meta, "case": self.case_dict})
        self.last_time = sim.time

    def on_output(self, sim):
        self.count += 1
        if self.every and self.count % self.every == 0:
            self.write(sim)

    def on_step(self, sim, info):
        pass


def gauge_recorder(setup: Setup, run_dir: Path, restart_time=None):
    """The observer of the case's [gauges], or None when it names none."""
    from .io.gauges import GaugeRecorder

    g, case, scene = setup.case.gauges, setup.case, setup.scene
    dim = case.case.dimensions
    if not g.surface_x and not g.probe_x:
        return None
    surface = [g.surface_x] + ([g.surface_y] if dim == 3 else [])
    probes = [g.probe_x] + ([g.probe_y] if dim == 3 else []) + [g.probe_z]
    top = scene.tank_upper[-1] + HEADROOM * (scene.tank_upper[-1] - scene.tank_lower[-1])
    return GaugeRecorder(run_dir, kernel=case.physics.kernel, h=setup.scheme.h, dim=dim,
                         interval=g.interval, surface_points=surface, probe_points=probes,
                         z_range=(float(scene.tank_lower[-1]), float(top)),
                         still_level=float(scene.water_level), restart_time=restart_time,
                         surface_walls=g.surface_walls)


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


def write_failure_files(run_dir: Path, sim, failure: GuardFailure):
    """The last good state (before the failing step) and the offending particles, as VTU."""
    from .io.vtk_output import write_vtu

    t_good, step_good, good = sim.last_good
    write_vtu(run_dir / "failure_last_good.vtu", good["pos"].T,
              {"Velocity": good["vel"].T, "Density": good["rho"], "Mass": good["mass"],
               "Type": good["kind"], "Id": good["pid"]}, time=t_good)
    p = sim.particles
    bad = np.asarray(failure.offending, dtype=np.int64)
    bad = bad[bad < p.n]
    with np.errstate(all="ignore"):
        write_vtu(run_dir / "failure_offending.vtu", p.pos[:, bad].T,
                  {"Velocity": p.vel[:, bad].T, "Density": p.rho[bad], "Type": p.kind[bad],
                   "Id": p.pid[bad]}, time=sim.time)
    return t_good, step_good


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
        prepare_run_directory(run_dir, overwrite)
    if announce is not None:
        announce()
    t_wall0 = time.perf_counter()
    setup = build(case)
    sim = setup.simulation
    if restart is not None:
        restore_state(setup, arrays, meta, meta["case"], run_dir)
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
                             fluid_outside_tank(setup), outcome,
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

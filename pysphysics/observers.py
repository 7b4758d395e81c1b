"""Observers of a run: they are called after every step (``on_step(sim, info)``) and at every
output time (``on_output(sim)``), and only read the simulation's state.

- :class:`ParticleOutput`: the VTU frames and the PVD collection;
- :class:`RunLog`: ``run.log``, one line per output time;
- :class:`StepClock`: the first step's time (compile or cache load) apart from the stepping rate;
- :class:`Checkpointer`: ``checkpoint.npz`` every N frames;
- :func:`gauge_recorder`: the case's surface gauges and probes (CSV);
- :func:`write_failure_files`: the last good state and the offending particles when a guard fires;
- :class:`Progress`: the progress bar of ``pysphysics run`` on a terminal.
"""

from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from .derived import HEADROOM
from .io.checkpoint import write_checkpoint
from .io.files import LineFile
from .rundir import environment_info


class ParticleOutput:
    """Observer: one VTU per output time plus the PVD collection (rewritten after each frame);
    with floating bodies (``bodies``, :class:`pysphysics.bodies.FloatingBodies`) also their own
    series, ``bodies.pvd`` + ``bodies/bodies_NNNNN.vtu``: the bodies' particles with ``Body`` (1, 2,
    ... in the order of ``[floating]``), ``Velocity`` and ``Pressure``."""

    def __init__(self, run_dir: Path, restart_time: float | None = None, bodies=None,
                 piece: tuple[int, int] | None = None, select=None, barrier=None):
        """``piece``: ``(rank, ranks)`` of a parallel run, each rank writing its piece of every
        frame (a ``.pvtu`` per frame); ``select()``: the indices of the particles this rank
        writes (its own, not the halos), None for all; ``barrier()``: waits for every rank, so
        the PVD lists a frame only once all its pieces are on disk."""
        from .io.vtk_output import ParticleSeriesWriter

        extra = {"piece": piece} if piece is not None else {}

        def series(name, subdir):
            if restart_time is None:
                return ParticleSeriesWriter(run_dir, name, subdir=subdir, **extra)
            return ParticleSeriesWriter.reopen(run_dir, name, restart_time=restart_time,
                                               subdir=subdir, **extra)

        self.writer = series("particles", "particles")
        self.bodies = bodies
        self.body_writer = series("bodies", "bodies") if bodies is not None else None
        self.select = select
        self.barrier = barrier

    def frame(self, sim):
        p = sim.particles
        sim.update_pressure()  # the pressure of the state written, not of the last half step
        sim.to_host()  # the arrays a device backend holds, copied back
        arrays = {"Velocity": p.vel, "Pressure": sim.pressure, "Density": p.rho, "Mass": p.mass,
                  "Type": p.kind, "Id": p.pid}
        points = p.pos
        if self.select is not None:
            idx = self.select()
            points = points[:, idx]
            arrays = {k: v[..., idx] for k, v in arrays.items()}
        if self.barrier is None:
            self.writer.write(sim.time, points.T, {k: v.T for k, v in arrays.items()})
        else:
            self.writer.write(sim.time, points.T, {k: v.T for k, v in arrays.items()},
                              index=False)
            self.barrier()
            self.writer.write_index()
        if self.body_writer is not None:
            from .particles import MOTION_ID

            ids = p.extras[MOTION_ID]
            number = np.zeros(p.n, dtype=np.int32)
            for k, body in enumerate(self.bodies.bodies):
                number[ids == body.motion_id] = k + 1
            idx = np.flatnonzero(number)
            self.body_writer.write(sim.time, p.pos[:, idx].T, {
                "Velocity": p.vel[:, idx].T, "Pressure": sim.pressure[idx], "Body": number[idx],
                "Id": p.pid[idx]})

    def on_output(self, sim):
        self.frame(sim)

    def on_step(self, sim, info):
        pass


class RunLog:
    """Observer: a plain-text log of the run, one line per output time."""

    def __init__(self, path: Path, setup, append: bool = False):
        self.path = path
        self.setup = setup
        self.t_start = time.perf_counter()
        self.file = LineFile(path, append=append)
        #: the count of fluid outside the tank (a parallel run's, summed over the ranks)
        self.outside = setup.fluid_outside_tank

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
                   f"m/s  wall {wall:9.2f} s  fluid outside tank {self.outside()}")

    def on_step(self, sim, info):
        pass

    def close(self):
        self.file.close()


class StepClock:
    """Observer: times the first step (numba compile or cache load) apart from the stepping rate
    of the steps after it."""

    def __init__(self, log: RunLog | None, threads: int, count=None):
        """``count()``: the particles of the whole run (a parallel run's rank holds a part)."""
        self.log, self.threads, self.count = log, threads, count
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
        n = self.count() if self.count is not None else sim.particles.n
        return steps * n / elapsed if elapsed > 0 and steps else 0.0


class Checkpointer:
    """Observer: a checkpoint every ``every`` output frames (0: only at the end); ``last_time`` is
    the simulated time of the newest checkpoint on disk (None: there is none)."""

    def __init__(self, run_dir: Path, case_dict: dict, every: int, last_time: float | None = None,
                 world=None, select=None):
        """``world`` (:class:`pysphysics.parallel.comm.World`) and ``select()`` (the indices of
        the rank's own particles): a parallel run, one part per rank and a manifest."""
        self.run_dir, self.case_dict, self.every, self.count = run_dir, case_dict, every, 0
        self.last_time = last_time
        self.world, self.select = world, select

    def write(self, sim):
        arrays, meta = sim.checkpoint_state()
        meta = {**meta, "case": self.case_dict}
        if self.world is None:
            write_checkpoint(self.run_dir, arrays, meta)
        else:
            from .io.checkpoint import write_checkpoint_manifest, write_checkpoint_part
            from .parallel.distributed import OWN_EXTRAS

            idx = self.select()
            own = {k: v[..., idx] for k, v in arrays.items() if k not in OWN_EXTRAS}
            n_fluid = int(np.searchsorted(idx, sim.particles.n_fluid))
            name = write_checkpoint_part(self.run_dir, own, {**meta, "n_fluid": n_fluid},
                                         self.world.rank, self.world.size)
            parts = self.world.gather((name, n_fluid))
            if self.world.root:  # every part is on disk: the manifest points at them
                write_checkpoint_manifest(self.run_dir, {**meta, "n_fluid": sum(
                    nf for _, nf in parts)}, [n for n, _ in parts])
            self.world.barrier()
        self.last_time = sim.time

    def on_output(self, sim):
        self.count += 1
        if self.every and self.count % self.every == 0:
            self.write(sim)

    def on_step(self, sim, info):
        pass


def gauge_recorder(setup, run_dir: Path, restart_time=None, reducer=None):
    """The observer of the case's [gauges], or None when it names none."""
    from .io.gauges import GaugeRecorder, parse_normals, sensor_points

    g, case, scene = setup.case.gauges, setup.case, setup.scene
    dim = case.case.dimensions
    if not g.surface_x and not g.probe_x and not g.sensor_x:
        return None
    surface = [g.surface_x] + ([g.surface_y] if dim == 3 else [])
    probes = [g.probe_x] + ([g.probe_y] if dim == 3 else []) + [g.probe_z]
    centres = np.array([g.sensor_x] + ([g.sensor_y] if dim == 3 else []) + [g.sensor_z],
                       dtype=float).reshape(dim, -1)
    normals = parse_normals(g.sensor_normals, dim)
    # face points at most dx/2 apart: finer than the particles, so the average is the area's
    spacing = 0.5 * case.resolution.dx
    sensors = [sensor_points(c, n, g.sensor_diameter, spacing, dim)
               for c, n in zip(centres.T, normals)]
    axes = "xyz" if dim == 3 else "xz"
    names = [" ".join(f"{a}={v:.6g}" for a, v in zip(axes, c)) + f" {'+-'[s < 0]}{'xyz'[a]}"
             for c, (a, s) in zip(centres.T, normals)]
    top = scene.tank_upper[-1] + HEADROOM * (scene.tank_upper[-1] - scene.tank_lower[-1])
    return GaugeRecorder(run_dir, kernel=case.physics.kernel, h=setup.scheme.h, dim=dim,
                         interval=g.interval, surface_points=surface, probe_points=probes,
                         z_range=(float(scene.tank_lower[-1]), float(top)),
                         still_level=float(scene.water_level), restart_time=restart_time,
                         surface_walls=g.surface_walls, surface_reading=g.surface_reading,
                         sensor_faces=sensors, sensor_names=names,
                         gravity=setup.simulation.gravity, frame=setup.tank_motion,
                         reducer=reducer)


def body_recorder(setup, run_dir: Path, restart_time=None):
    """The observer of the floating bodies' record (gauges/bodies.csv), or None without bodies."""
    from .io.gauges import BodyRecorder

    if setup.bodies is None:
        return None
    return BodyRecorder(run_dir, setup.bodies.bodies, setup.case.gauges.interval,
                        restart_time=restart_time)


def failure_arrays(sim, failure):
    """``(t_good, step_good, good, offending)``: the last good state (before the failing step)
    and the offending particles' ``pos, vel, rho, kind, pid`` now."""
    t_good, step_good, good = sim.last_good
    p = sim.particles
    bad = np.asarray(failure.offending, dtype=np.int64)
    bad = bad[bad < p.n]
    offending = {"pos": p.pos[:, bad], "vel": p.vel[:, bad], "rho": p.rho[bad],
                 "kind": p.kind[bad], "pid": p.pid[bad]}
    return t_good, step_good, good, offending


def write_failure_files(run_dir: Path, sim, failure):
    """The last good state (before the failing step) and the offending particles, as VTU."""
    t_good, step_good, good, offending = failure_arrays(sim, failure)
    write_failure_vtus(run_dir, t_good, good, sim.time, offending)
    return t_good, step_good


def write_failure_vtus(run_dir: Path, t_good: float, good: dict, t_bad: float, offending: dict):
    """``failure_last_good.vtu`` (the state ``good`` at ``t_good``: ``pos, vel, rho, mass, kind,
    pid``) and ``failure_offending.vtu`` (``offending``'s ``pos, vel, rho, kind, pid`` at
    ``t_bad``)."""
    from .io.vtk_output import write_vtu

    write_vtu(run_dir / "failure_last_good.vtu", good["pos"].T,
              {"Velocity": good["vel"].T, "Density": good["rho"], "Mass": good["mass"],
               "Type": good["kind"], "Id": good["pid"]}, time=t_good)
    with np.errstate(all="ignore"):
        write_vtu(run_dir / "failure_offending.vtu", offending["pos"].T,
                  {"Velocity": offending["vel"].T, "Density": offending["rho"],
                   "Type": offending["kind"], "Id": offending["pid"]}, time=t_bad)


class Progress:
    """Observer: a one-line progress bar in simulated time (only when stderr is a terminal)."""

    def __init__(self, end_time: float, stream=None, every: float = 0.5):
        self.end = end_time
        self.n = 0  # the particle count, read from the simulation at each step
        self.stream = stream if stream is not None else sys.stderr
        self.every = every
        self.t0 = time.perf_counter()
        self.last = 0.0
        self.steps0 = None
        self.time0 = None

    def on_step(self, sim, info):
        self.n = sim.particles.n
        now = time.perf_counter()
        if self.steps0 is None:
            self.steps0, self.time0, self.t0 = info.step, info.time, now
            return
        if now - self.last < self.every:
            return
        self.last = now
        el = now - self.t0
        rate = (info.step - self.steps0) * self.n / el if el > 0 else 0.0
        frac = min(info.time / self.end, 1.0)
        speed = (info.time - self.time0) / el if el > 0 else 0.0
        eta = (self.end - info.time) / speed if speed > 0 else math.inf
        bar = "#" * int(30 * frac)
        self.stream.write(
            f"\r[{bar:<30}] t = {info.time:.4f}/{self.end:g} s  step {info.step}  "
            f"{rate / 1e6:.2f} M particle-steps/s  ETA {eta:6.0f} s "
        )
        self.stream.flush()

    def on_output(self, sim):
        pass

    def close(self):
        self.stream.write("\n")
        self.stream.flush()

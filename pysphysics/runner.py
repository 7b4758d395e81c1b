"""Running a case: the application layer between the command line and the core.

``run_case`` assembles the run from the case (:func:`build`), prepares the run directory
(:mod:`pysphysics.rundir`), attaches the observers (:mod:`pysphysics.observers`), restores a
checkpoint (``Simulation.restore``), runs to the end time, and records the outcome in
``summary.json`` whatever it was. No physics is decided here beyond reading the case.
"""

from __future__ import annotations

import json
import math
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import __version__
from .assemble import build, check_backend, describe
from .guards import GuardFailure
from .io.checkpoint import CheckpointError, check_same_case, read_checkpoint
from .io.files import atomic_write_text
from .observers import (Checkpointer, ParticleOutput, RunLog, StepClock, body_recorder,
                        gauge_recorder, write_failure_files)
from .rundir import (check_run_directory, environment_info, prepare_run_directory,
                     run_directory, write_json)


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
    #: where the steps ran (``run.backend``) and the pair loop's precision (``physics.precision``);
    #: the device of a non-cpu backend is ``derived.device`` of ``summary.json``
    backend: str = "cpu"
    precision: str = "float64"

    def text(self) -> str:
        dropped = f"; {self.dropped} escaped particles dropped" if self.dropped else ""
        return (f"{self.outcome}: {self.particles} particles, {self.steps} steps to t = {self.simulated_time:.4g} s "
                f"in {self.wall_time:.1f} s wall ({self.startup_time:.1f} s compile/start-up); "
                f"{self.particle_steps_per_second / 1e6:.2f} M particle-steps/s after start-up "
                f"({self.backend}, pair loop in {self.precision}); output in {self.run_dir}{dropped}")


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
    from .parallel.comm import world as mpi_world

    world = mpi_world()  # None: a serial run (no MPI imported)
    root = world is None or world.root
    if world is not None:
        from .parallel import run as parallel

        threads = parallel.default_threads(world, threads)
    threads = set_threads(threads)
    if world is not None:
        parallel.check_backend(case, world)  # before the build: the cpu's only, so far
    check_backend(case)  # a backend this machine lacks: refused before the run announces itself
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
    if announce is not None and root:
        announce()
    t_wall0 = time.perf_counter()
    setup = build(case, end_time=end)  # a refused case leaves the run directory as it was
    sim = setup.simulation
    if world is not None:
        parallel.check_case(setup, world)
    if restart is None:
        if world is not None:
            world.barrier()  # every rank has checked the run directory before it is replaced
        if root:
            prepare_run_directory(run_dir, overwrite)
    else:
        check_same_case(case.to_dict(), meta["case"], run_dir)
        try:
            sim.restore(arrays, meta)
        except ValueError as e:
            raise CheckpointError(f"the checkpoint in {run_dir} cannot continue this run: {e}") from None
        del arrays
    backend = None
    if world is not None:
        world.barrier()  # the run directory is ready
        backend = parallel.split(sim, world)
    hint = restart_hint or f"--restart {run_dir}"
    log = None
    records = []
    select = backend.owned if backend is not None else None
    checkpoints = Checkpointer(run_dir, case.to_dict(), case.output.checkpoint_every,
                               last_time=sim.time if restart is not None else None,
                               world=world, select=select)
    clock = None
    outcome, failure, write_error = "done", None, None
    try:
        try:
            if root:
                atomic_write_text(run_dir / "case.toml", case.to_toml())
            log = RunLog(run_dir / "run.log" if root else Path(os.devnull), setup,
                         append=restart is not None)
            if backend is not None:
                log.outside = lambda: parallel.owned_fluid_outside(setup, backend, world)
            if restart is not None:
                log.write(f"restart from the checkpoint at t = {sim.time:.6g} s, step {sim.step_count}"
                          + (f" (written by {meta['written_by_ranks']} ranks)"
                             if "written_by_ranks" in meta else ""))
            else:
                log.write(f"pysphysics {__version__} run of {case.source or '<case>'}")
            log.write(describe(setup))
            if backend is not None:
                log.write(parallel.describe(world, backend))
            output = ParticleOutput(run_dir, restart_time=sim.time if restart is not None else None,
                                    bodies=setup.bodies,
                                    piece=(world.rank, world.size) if world else None,
                                    select=select, barrier=world.barrier if world else None)
            if world is not None:
                world.barrier()  # every rank has read the PVD before rank 0 rewrites it
            last = output.writer.last_time
            if last is None or last < sim.time:
                # the initial state, t = 0; on a restart, the checkpoint's state when its frame is
                # missing (a checkpoint written when a frame could not be)
                output.frame(sim)
            restart_time = sim.time if restart is not None else None
            reducer = parallel.GaugeReducer(world, backend) if backend is not None else None
            records = [r for r in (gauge_recorder(setup, run_dir, restart_time=restart_time,
                                                  reducer=reducer),
                                   body_recorder(setup, run_dir, restart_time=restart_time))
                       if r is not None]
            if restart is None:
                for r in records:
                    r.on_step(sim, None)  # the initial state, t = 0
            times = output_times(end, case.output.interval)
            clock = StepClock(log, threads, count=(lambda: backend.global_count)
                              if backend is not None else None)
            with StopRequest() as request:
                stop = request if world is None else parallel.stop_together(world, request)
                sim.run(end, times, [clock, output, log, checkpoints, *records, *observers], stop=stop)
                if stop():
                    import signal as _signal

                    signum = request.signal or _signal.SIGTERM  # another rank's request
                    name = _signal.Signals(signum).name
                    outcome = f"interrupted by {name}"
                    failure = {"check": name, "time": sim.time, "step": sim.step_count}
                    log.write(f"stopped by {name} at t = {sim.time:.6g} s, step "
                              f"{sim.step_count}; restart with: {hint}")
                    if not output.writer.frames or output.writer.frames[-1][0] < sim.time:
                        output.frame(sim)
                checkpoints.write(sim)
        except OSError as error:
            if world is not None:  # the other ranks wait in a collective: stop them all
                print(f"error: rank {world.rank} could not write {error.filename}: "
                      f"{error.strerror or error}; stopping every rank", file=sys.stderr)
                world.comm.Abort(5)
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
        sim.to_host()  # the failure files read the state and the last good one
        if world is not None:
            guard = parallel.one_failure(world, guard)
        outcome = f"failed ({guard.check})"
        failure = {"check": guard.check, "time": sim.time, "step": sim.step_count,
                   "particles": len(guard.offending)}
        try:
            if world is None:
                t_good, step_good = write_failure_files(run_dir, sim, guard)
                n_bad = len(guard.offending)
            else:
                t_good, step_good, n_bad = parallel.write_failure_files(world, run_dir, sim, guard)
                failure.update(particles=n_bad, ranks=guard.ranks)
            log.try_write(f"guard failed: {guard}")
            log.try_write(f"wrote failure_last_good.vtu (t = {t_good:.6g} s, step {step_good}) "
                          f"and failure_offending.vtu ({n_bad} particles)")
        except OSError as error:
            failure["failure_files_error"] = f"{error.filename}: {error.strerror or error}"
        raise
    finally:
        sim.to_host()
        wall = time.perf_counter() - t_wall0
        dropped = sim.guards.dropped if sim.guards else 0
        if backend is None:
            n_particles, outside = setup.particles.n, setup.fluid_outside_tank()
        else:
            n_particles = backend.global_count
            outside = parallel.owned_fluid_outside(setup, backend, world)
            dropped = int(world.sum(np.array([dropped]))[0])
        summary = RunSummary(run_dir, n_particles, sim.step_count, sim.time, wall,
                             clock.startup if clock else 0.0, clock.rate(sim) if clock else 0.0,
                             outside, outcome, dropped, failure, checkpoints.last_time,
                             backend=case.run.backend, precision=case.physics.precision)
        timings = {k: round(v, 4) for k, v in sim.timings.items()}
        environment = environment_info(threads)
        if backend is not None:
            environment["mpi_ranks"] = world.size
            if log is not None:
                log.try_write(parallel.exchange_report(world, backend, sim))
        if log is not None:
            log.try_write(f"timings (s): {json.dumps(timings)}")
            log.try_write(summary.text())
            log.close()
        for r in records:
            r.close()
        try:
            if root:
                write_json(run_dir / "summary.json", {
                    **{k: (str(v) if isinstance(v, Path) else v)
                       for k, v in summary.__dict__.items()},
                    "derived": setup.derived, "timings": timings, "environment": environment,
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

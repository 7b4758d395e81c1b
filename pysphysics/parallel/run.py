"""A run spread over MPI ranks: what :func:`pysphysics.runner.run_case` does differently when
this process is one of several (:func:`pysphysics.parallel.comm.world`).

Every rank builds the case (or reads the checkpoint, whatever the number of ranks that wrote
it), keeps its slab (:func:`.distributed.distribute`) and steps it; rank 0 alone writes the run
log, the gauges, the PVD and ``summary.json``, every rank writes its piece of each frame and of
each checkpoint. Everything decided per step is the same on every rank (the time step, the
guards, the stop request), so all ranks stop together.
"""

from __future__ import annotations

import os

import numpy as np

from .decomposition import REBALANCE_IMBALANCE as REBALANCE
from .distributed import TAG, distribute


class ParallelCaseError(ValueError):
    """The case asks for what a parallel run does not do (yet)."""


def check_case(setup, world) -> None:
    """Refuse, naming the key, the scenes whose state is not per particle: a floating body's
    motion sums the fluid's force over all its particles, and a moving tank's guards and gauges
    work in the tank's frame; both run on one rank."""
    ranks = f"this run has {world.size} MPI ranks"
    if setup.bodies is not None:
        raise ParallelCaseError(f"[floating]: floating bodies run on one rank only ({ranks}); run "
                                "the case without mpiexec")
    if setup.tank_motion is not None:
        raise ParallelCaseError(f"[tank_motion]: a moving tank runs on one rank only ({ranks}); "
                                "run the case without mpiexec")


def check_backend(case, world) -> None:
    """Refuse, naming the key, a backend other than the cpu's before anything is built: the
    distributed backend (:mod:`.distributed`) wraps the cpu backend only so far, searching rows
    of cells (its halos move every step, in their cells)."""
    from ..io.casefile import value_ref

    if case.run.neighbour_search != "cell_rows":
        raise ParallelCaseError(f"{value_ref(case, 'run.neighbour_search')}: a run on several "
                                f"MPI ranks searches rows of cells (this run has {world.size} MPI "
                                "ranks, whose halos are refreshed every step); set "
                                "run.neighbour_search = \"cell_rows\", or run the case without "
                                "mpiexec")
    if case.run.backend != "cpu":
        raise ParallelCaseError(f"{value_ref(case, 'run.backend')}: a run on several MPI ranks "
                                f"runs on the cpu backend only so far (this run has {world.size} "
                                "MPI ranks); run the case without mpiexec, or on the cpu with "
                                "--backend cpu")


def default_threads(world, threads):
    """Threads per rank: the node's cores shared by its ranks, unless ``--threads`` says."""
    if threads is not None:
        return threads
    return max(1, (os.cpu_count() or 1) // world.local_size)


def split(sim, world):
    """Put ``sim`` on this rank's slab (see :func:`.distributed.distribute`)."""
    cells = sim.cells
    lower = cells.origin
    upper = cells.origin + cells.ncell * cells.cell_size
    return distribute(sim, world, lower, upper)


class GaugeReducer:
    """Gauges of a parallel run: a point is read by the rank whose slab holds it, and the
    readings are summed over the ranks (the others read 0)."""

    def __init__(self, world, backend):
        self.world, self.backend = world, backend

    @property
    def root(self) -> bool:
        return self.world.root

    def owns(self, points) -> np.ndarray:
        """Which of ``points`` (rows: the coordinates, the cut axis among the first, horizontal,
        ones; columns: the points) this rank reads."""
        points = np.atleast_2d(np.asarray(points, dtype=float))
        slabs = self.backend.slabs
        return slabs.owner(points[slabs.axis]) == self.world.rank

    def sum(self, values) -> np.ndarray:
        return self.world.sum(np.ascontiguousarray(values, dtype=np.float64))

    def refresh(self, sim) -> None:
        """The halos' state made their owners' (after a step they hold a drift of their own)."""
        self.backend.fresh_halos(sim)


def stop_together(world, stop):
    """The stop request (SIGINT/SIGTERM) of any rank, for every rank, at the same step."""
    def any_rank() -> bool:
        return bool(world.max([1.0 if stop() else 0.0])[0])
    return any_rank


def owned_fluid_outside(setup, backend, world) -> int:
    """``Setup.fluid_outside_tank`` over the ranks' own particles."""
    own = backend.owned()
    fluid = own[: np.searchsorted(own, setup.particles.n_fluid)]
    return int(world.sum(np.array([setup.fluid_outside_tank(fluid)]))[0])


def one_failure(world, guard):
    """The guard failure of the whole run, on every rank: the message of the rank with the most
    offending particles (ranks without any raised the same check, to stop at the same step),
    naming the ranks that had them."""
    mine = (world.rank, guard.check, str(guard), guard.exit_code, len(guard.offending))
    every = world.allgather(mine)
    with_particles = [r for r, *_, n in every if n]
    _, check, text, code, _ = max(every, key=lambda t: (t[4], -t[0]))
    where = (f" (MPI: on rank{'s' if len(with_particles) > 1 else ''} "
             f"{', '.join(map(str, with_particles))} of {world.size})" if with_particles else "")
    guard.args = (text + where,)
    guard.check, guard.exit_code = check, code
    guard.ranks = with_particles
    return guard


def write_failure_files(world, run_dir, sim, guard):
    """The serial run's two failure files, gathered on rank 0: the last good state of every
    rank's own particles and every rank's offending ones."""
    from ..observers import failure_arrays, write_failure_vtus

    t_good, step_good, good, offending = failure_arrays(sim, guard)
    tag = good.get("extra_" + TAG)
    own = slice(None) if tag is None else np.flatnonzero(tag >= 0)
    mine_good = {k: good[k][..., own] for k in ("pos", "vel", "rho", "mass", "kind", "pid")}
    parts = world.gather((mine_good, offending))
    if world.root:
        def join(dicts):
            return {k: np.concatenate([d[k] for d in dicts], axis=-1) for k in dicts[0]}
        write_failure_vtus(run_dir, t_good, join([g for g, _ in parts]), sim.time,
                           join([b for _, b in parts]))
    n_bad = world.sum(np.array([offending["rho"].size]))[0]
    return t_good, step_good, int(n_bad)


def describe(world, backend) -> str:
    """The run log's line on the decomposition."""
    s = backend.slabs
    cuts = ", ".join(f"{c:.4g}" for c in s.cuts)
    counts = world.allgather((backend.owned().size, backend.stats["halo"]))
    return (f"MPI: {world.size} ranks, slabs along {'xyz'[s.axis]} cut at {cuts} m, halo "
            f"{backend.halo_width:.4g} m wide, re-cut above {100 * REBALANCE:.0f} % imbalance; "
            f"particles per rank {[c[0] for c in counts]}, halos {[c[1] for c in counts]}")


def exchange_report(world, backend, sim) -> str:
    """The run log's line on the exchanges: migrations, re-cuts, halo sizes and time shares."""
    st = backend.stats
    per_rank = world.allgather((st["migrated"], st["halo"], st["exchange_s"], st["refresh_s"],
                                sim.timings["step"], backend.owned().size))
    migrated = sum(r[0] for r in per_rank)
    halo = [r[1] for r in per_rank]
    own = [r[5] for r in per_rank]

    def shares(k):
        return ", ".join(f"{100 * r[k] / r[4] if r[4] else 0.0:.1f} %" for r in per_rank)
    return (f"MPI: {migrated} migrations, {st['recuts']} re-cuts, {st['rebuilds']} halo rebuilds "
            f"in {sim.step_count - backend.first_step} steps; particles per rank now "
            f"{own}, halos {halo}; share of the step per rank: halo rebuild and migration "
            f"{shares(2)}, halo refreshes {shares(3)}")

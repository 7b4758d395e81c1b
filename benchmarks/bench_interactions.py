"""Neighbour evaluations per second of the pair loop, counted (not assumed), for 2D and 3D cases.

    python benchmarks/bench_interactions.py [--steps 40] [--repeat 3] [CASE ...]

For each case (default: the 2D dam break, SPHERIC Benchmark 2 and the 3D dam break) the flow is
advanced to a developed state, the in-support pairs the pair loop evaluates are counted (fluid
particles gather from fluid and walls, walls from fluid only; i != j, within the kernel support),
and ``--steps`` steps are timed with 1 and 2 threads. The cases are timed in turn, ``--repeat``
times round, so that a load change on a shared machine hits all of them alike; the medians are
printed: particle-steps per second, neighbour evaluations per second (evaluations per step x
pairs x steps / time), the same per thread, and the split of a step (``sim.timings``: cell sort,
pair loop, boundaries = moving walls + damping zone + mDBC wall pass, rest = pressure,
integration, guards and the last-good snapshot). ``wavetank_flap`` has what the dam breaks lack: a moving paddle, a beach
the guards check fluid against, and a damping zone.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np

from pysphysics.jit import Specialised
from pysphysics.neighbours import count_neighbours

REPO = Path(__file__).resolve().parents[1]
CASES = {
    "dambreak_2d": (REPO / "cases" / "dambreak_2d.toml", [], 0.2),
    "spheric_test2": (REPO / "cases" / "spheric_test2.toml", ["gauges.surface_x=[]",
                      "gauges.surface_y=[]", "gauges.probe_x=[]", "gauges.probe_y=[]",
                      "gauges.probe_z=[]"], 0.1),
    "dambreak_3d": (REPO / "cases" / "dambreak_3d.toml", [], 0.1),
    # a moving paddle, a beach (the guards' floor profile) and a damping zone: the parts of a
    # step the dam breaks do not have
    "wavetank_flap": (REPO / "cases" / "wavetank_flap.toml", [], 0.2),
}


def measure(name, steps, threads_list):
    import numba

    from pysphysics.io.casefile import load_case
    from pysphysics.assemble import build

    path, overrides, t_dev = CASES[name]
    setup = build(load_case(path, overrides))
    sim, p = setup.simulation, setup.particles
    sim.run(t_dev)
    c = sim.cells
    counts = np.zeros(p.n, dtype=np.int64)
    # the pairs the pair loop evaluates: fluid from fluid and walls, walls from fluid only
    Specialised(count_neighbours, p.dim)(p.pos, c.cell, c.ncell, c.reach, c.fluid_start,
                                         c.boundary_start, p.n_fluid, setup.scheme.support, False,
                                         counts)
    pairs = int(counts.sum())
    evals = sim.integrator.evaluations_per_step
    out = {}
    for threads in threads_list:
        numba.set_num_threads(threads)
        sim.advance(10.0)
        before = dict(sim.timings)
        t0 = time.perf_counter()
        for _ in range(steps):
            sim.advance(10.0)
        el = time.perf_counter() - t0
        spent = {k: sim.timings[k] - before[k] for k in before}
        split = {"sort": spent["sort"], "pair loop": spent["pair_loop"],
                 "boundaries": spent["boundaries"],
                 "rest": spent["step"] - spent["sort"] - spent["pair_loop"] - spent["boundaries"]}
        out[threads] = (p.n * steps / el, evals * pairs * steps / el,
                        {k: v / spent["step"] for k, v in split.items()})
    return p.n, pairs / p.n, out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("cases", nargs="*", default=list(CASES))
    ap.add_argument("--steps", type=int, default=40)
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()
    import numba

    threads_list = [t for t in (1, 2) if t <= numba.config.NUMBA_NUM_THREADS]
    runs = {name: [] for name in a.cases}
    info = {}
    for _ in range(a.repeat):
        for name in a.cases:
            n, per, out = measure(name, a.steps, threads_list)
            info[name] = (n, per)
            runs[name].append(out)
    parts = ("sort", "pair loop", "boundaries", "rest")
    print(f"{'case':>14} {'particles':>9} {'pairs/particle':>14} {'threads':>7} "
          f"{'particle-steps/s':>16} {'neighbour evals/s':>17} {'per thread':>11}  "
          + " ".join(f"{k + ' %':>12}" for k in parts))
    for name in a.cases:
        n, per = info[name]
        for t in threads_list:
            ps = statistics.median(r[t][0] for r in runs[name])
            ne = statistics.median(r[t][1] for r in runs[name])
            pct = " ".join(f"{100 * statistics.median(r[t][2][k] for r in runs[name]):>12.1f}"
                           for k in parts)
            print(f"{name:>14} {n:>9} {per:>14.1f} {t:>7} {ps:>16.3e} {ne:>17.3e} {ne / t:>11.3e}  "
                  + pct)


if __name__ == "__main__":
    main()

"""Rows of cells against Verlet neighbour lists (``run.neighbour_search``): whole steps of a case,
the two simulations side by side in one process.

    python benchmarks/neighbour_search_ab.py [--case spheric_test2.toml] [--rounds 5]
                                             [--steps 20] [--threads 1 2] [--set K=V ...]
                                             [--start T] [--skin S]

Both are built from the same case (the lists' side with ``run.neighbour_search=verlet_list``),
take 3 steps (compile), run on to the simulated time ``--start`` (s; the flow, and so the
lists' rebuild rate, changes as the dam breaks), then alternate slices of ``--steps`` steps,
``--rounds`` times per thread count; each slice's ms per step, the ratio rows/lists per round and the median are printed with
the CPU model, and the lists' rebuilds per step and listed pairs per fluid particle. The two runs
advance the same simulated time per slice to within their own time steps (the rates differ only
in round-off).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numba

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "benchmarks"))

from divider_floor import cpu_model  # noqa: E402

from pysphysics.assemble import build  # noqa: E402
from pysphysics.io.casefile import load_case  # noqa: E402

SIDES = ("cell_rows", "verlet_list")


def timed_steps(sim, steps: int) -> float:
    """Seconds per step over ``steps`` steps of ``sim``."""
    t0 = time.perf_counter()
    for _ in range(steps):
        sim.advance(1e9)
    return (time.perf_counter() - t0) / steps


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default="cases/spheric_test2.toml")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--steps", type=int, default=20)
    ap.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--set", action="append", default=[], metavar="K=V")
    ap.add_argument("--start", type=float, default=0.0, help="simulated time to measure from (s)")
    ap.add_argument("--skin", type=float, help="the lists' skin in units of h (the case's: 0.2)")
    args = ap.parse_args(argv)
    skin = [] if args.skin is None else [f"run.verlet_list.skin={args.skin}"]
    sims = {s: build(load_case(args.case, overrides=[*args.set, f"run.neighbour_search={s}",
                                                      *(skin if s == "verlet_list" else [])]))
            .simulation for s in SIDES}
    for sim in sims.values():
        for _ in range(3):
            sim.advance(1e9)
        if args.start > sim.time:
            sim.run(args.start)
    lists = sims["verlet_list"]
    print(f"CPU: {cpu_model()}; {args.case} {' '.join(args.set)}: {lists.particles.n} particles, "
          f"{lists.particles.n_fluid} fluid, {lists.integrator.name}; slices of {args.steps} steps")
    for n in args.threads:
        numba.set_num_threads(n)
        ratios = []
        for k in range(args.rounds):
            order = SIDES if k % 2 == 0 else SIDES[::-1]
            builds, checks = lists.cells.rebuilds, lists.cells.checks
            t = {s: timed_steps(sims[s], args.steps) for s in order}
            ratios.append(t["cell_rows"] / t["verlet_list"])
            print(f"{n} thr round {k + 1}: rows {t['cell_rows'] * 1e3:.1f} ms, lists "
                  f"{t['verlet_list'] * 1e3:.1f} ms per step, x{ratios[-1]:.3f}; a rebuild every "
                  f"{(lists.cells.checks - checks) / max(lists.cells.rebuilds - builds, 1):.1f} "
                  f"sorts; {lists.cells.listed_pairs() / lists.particles.n_fluid:.0f} listed "
                  f"per fluid particle; t = {lists.time:.4f} s", flush=True)
        print(f"{n} thread(s): rows / lists median x{statistics.median(ratios):.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Speed of the default 2D dam break: particle-steps per second with 1 and 2 threads, and the
compile time of a first run (empty numba cache) against a cached run.

    python benchmarks/bench_dambreak.py [--steps 400] [--set KEY=VALUE ...] [--compare KEY=VALUE ...]

``--compare`` runs each variant (the case with that override) in the same process after the
baseline and prints its rate as a ratio to the baseline's, thread count by thread count.

Rates exclude compilation: the case is first advanced past the initial collapse (t = 0.2 s) so the
flow is developed, then timed over ``--steps`` steps for each thread count, in one process.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
CASE = REPO / "cases" / "dambreak_2d.toml"

STARTUP_SNIPPET = """
import time, sys
t0 = time.perf_counter()
from pysphysics.io.casefile import load_case
from pysphysics.assemble import build
s = build(load_case(sys.argv[1]))
t1 = time.perf_counter()
s.simulation.advance(1.0)
print(t1 - t0, time.perf_counter() - t1)
"""


def startup_times():
    """(import+build, first step incl. compile) for an empty cache, then for the filled cache."""
    out = []
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        for _ in range(2):
            res = subprocess.run([sys.executable, "-c", STARTUP_SNIPPET, str(CASE)], env=env,
                                 capture_output=True, text=True, check=True)
            out.append(tuple(float(v) for v in res.stdout.split()))
    return out


def rates(steps, overrides, threads_list):
    import numba

    from pysphysics.io.casefile import load_case
    from pysphysics.assemble import build

    setup = build(load_case(CASE, overrides))
    sim = setup.simulation
    sim.run(0.2)
    n = setup.particles.n
    evals = sim.integrator.evaluations_per_step
    rows = []
    for threads in threads_list:
        numba.set_num_threads(threads)
        sim.advance(10.0)  # warm the thread pool
        t0 = time.perf_counter()
        for _ in range(steps):
            sim.advance(10.0)
        el = time.perf_counter() - t0
        rows.append((threads, n * steps / el, el))
    return n, evals, rows


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=400)
    p.add_argument("--set", dest="overrides", action="append", default=[])
    p.add_argument("--no-startup", action="store_true", help="skip the compile-time measurement")
    p.add_argument("--compare", action="append", default=[], metavar="KEY=VALUE",
                   help="a variant to time against the baseline in this process (repeatable)")
    args = p.parse_args()
    import numba

    threads_list = [t for t in (1, 2) if t <= numba.config.NUMBA_NUM_THREADS]
    n, evals, rows = rates(args.steps, args.overrides, threads_list)
    from pysphysics.jit import threading_layer

    print(f"default 2D dam break, {n} particles, {evals} rate evaluation(s) per step, "
          f"threading layer {threading_layer()}, {args.steps} steps from t = 0.2 s")
    print(f"{'threads':>8} {'particle-steps/s':>18} {'ratio vs 1 thread':>18}")
    base = rows[0][1]
    for threads, rate, _ in rows:
        print(f"{threads:>8} {rate:>18.3e} {rate / base:>18.2f}")
    for variant in args.compare:
        _, _, vrows = rates(args.steps, args.overrides + [variant], threads_list)
        for (threads, rate, _), (_, base_rate, _) in zip(vrows, rows):
            print(f"{variant:>30} {threads} thread(s): {rate:.3e} particle-steps/s, "
                  f"{rate / base_rate:.2f}x the baseline")
    if not args.no_startup:
        (b1, c1), (b2, c2) = startup_times()
        print(f"first run (empty cache): build {b1:.1f} s + first step (compile) {c1:.1f} s")
        print(f"cached run:              build {b2:.1f} s + first step {c2:.1f} s  "
              f"(ratio {(b1 + c1) / (b2 + c2):.1f}x)")


if __name__ == "__main__":
    main()

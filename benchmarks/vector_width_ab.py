"""LLVM's 256-bit preference against the host's native vector width: whole steps of a case, in
alternating processes.

    python benchmarks/vector_width_ab.py [--case spheric_test2.toml] [--rounds 3] [--steps 20]
                                         [--threads 1 2] [--set K=V ...]

The compile target is fixed per process (numba makes its code generator once), so the two sides
cannot share a process as ``ab_in_process.py``'s do: each round runs one process as numba
compiles for the host (on AMD Zen 4 LLVM then uses 512-bit vectors) and one with
``NUMBA_CPU_FEATURES`` = the host's features plus LLVM's ``+prefer-256-bit``, in alternating
order (numba caches each target apart). Each process builds the case, takes 3 steps (compile;
the first process of a side compiles, later ones read the cache), then times ``--steps`` steps
at each thread count. The script prints every process's ms per step, each round's ratio
native/256 per thread count, the medians and the CPU model. Only meaningful on an AVX-512 host
(elsewhere both sides compile alike).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "benchmarks"))

from divider_floor import cpu_model  # noqa: E402

_CHILD = """
import json, sys, time
import numba
from pysphysics.assemble import build
from pysphysics.io.casefile import load_case
case, steps, threads, overrides = json.loads(sys.argv[1])
sim = build(load_case(case, overrides=overrides)).simulation
for _ in range(3):
    sim.advance(1e9)
out = {"features_256": "+prefer-256-bit" in (numba.config.CPU_FEATURES or "")}
for n in threads:
    numba.set_num_threads(n)
    sim.advance(1e9)
    t0 = time.perf_counter()
    for _ in range(steps):
        sim.advance(1e9)
    out[str(n)] = (time.perf_counter() - t0) / steps
print(json.dumps(out))
"""


#: LLVM's tuning flag that keeps the vectoriser to 256-bit vectors on an AVX-512 host
PREFER_256 = "+prefer-256-bit"


def features_256() -> str:
    """The host's CPU features (as numba reads them) with :data:`PREFER_256` added."""
    from llvmlite import binding

    return binding.get_host_cpu_features().flatten() + "," + PREFER_256


def run_side(side: str, case: str, steps: int, threads, overrides) -> dict:
    """One process of ``side`` ("native" or "256"): its seconds per step by thread count."""
    env = dict(os.environ)
    env.pop("NUMBA_CPU_FEATURES", None)
    if side == "256":
        env["NUMBA_CPU_FEATURES"] = features_256()
    arg = json.dumps([case, steps, list(threads), list(overrides)])
    done = subprocess.run([sys.executable, "-c", _CHILD, arg], env=env, cwd=REPO, check=True,
                          capture_output=True, text=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def ratios(rounds: list[dict], threads) -> dict:
    """Per thread count, each round's native/256 time ratio (above 1: 256 bits faster)."""
    return {n: [r["native"][str(n)] / r["256"][str(n)] for r in rounds] for n in threads}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default="cases/spheric_test2.toml")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--steps", type=int, default=20)
    ap.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--set", action="append", default=[], metavar="K=V")
    args = ap.parse_args(argv)
    print(f"CPU: {cpu_model()}; case {args.case} {' '.join(args.set)}; {args.steps} steps a "
          f"process after 3, threads {args.threads}")
    rounds = []
    for k in range(args.rounds):
        order = ("native", "256") if k % 2 == 0 else ("256", "native")
        result = {}
        for side in order:
            result[side] = run_side(side, args.case, args.steps, args.threads, args.set)
            times = ", ".join(f"{n} thr {result[side][str(n)] * 1e3:.1f} ms"
                              for n in args.threads)
            print(f"round {k + 1} {side:>6}: {times} per step "
                  f"(prefer-256-bit: {result[side]['features_256']})", flush=True)
        rounds.append(result)
    for n, rs in ratios(rounds, args.threads).items():
        print(f"{n} thread(s): native / 256 per round {' '.join(f'{r:.3f}' for r in rs)}; "
              f"median x{statistics.median(rs):.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""The pair loop of this working tree against a baseline git revision, alternating processes.

    python benchmarks/ab_pair_loop.py [--baseline HEAD] [--rounds 3] [--evals 20] [--threads 1]
                                      [--step] [--cases ...]

The baseline revision is checked out into a temporary git worktree (its own numba cache). Each
round runs one process of the baseline and one of the working tree, in turn, for every case
(2D dam break ~40k particles, 3D dam break ~30k, or with ``--cases`` also SPHERIC 2; float64
and float32). A process builds the case,
takes 3 steps (compiling, or loading its cache), then times ``Simulation.evaluate_rates`` (the
EOS pass and the pair loop) ``--evals`` times and reports the best. With ``--step`` it times
whole steps instead (``Simulation.advance``: sort, rates, integration, guards), two blocks of
``--evals`` steps after 5 more, and reports the best block's time per step: what a change outside
the pair loop, or in how its work is shared by the threads, costs a run. The table gives the median
over rounds of each side's best and their ratio: on a shared machine, alternating processes see
the same load, so the ratio is the number to quote.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

CASES = {
    "2D 40k": ("dambreak_2d.toml", ["resolution.dx=0.0078"]),
    "3D 30k": ("dambreak_3d.toml", ["resolution.dx=0.06"]),
    "SPHERIC": ("spheric_test2.toml", []),  # 81k particles, 29 % fluid
}

SNIPPET = """
import json, sys, time
sys.path.insert(0, sys.argv[1])
from pysphysics.io.casefile import load_case
from pysphysics.jit import set_threads
try:  # the case assembly's room since the redesign; runner.build before it (an older baseline)
    from pysphysics.assemble import build
except ImportError:
    from pysphysics.runner import build
set_threads(int(sys.argv[4]))
case = load_case(sys.argv[1] + "/cases/" + sys.argv[2], json.loads(sys.argv[3]))
sim = build(case).simulation
for _ in range(3):
    sim.advance(1.0)
evals = int(sys.argv[5])
best = float("inf")
if sys.argv[6] == "step":
    for _ in range(5):
        sim.advance(10.0)
    for _ in range(2):
        t0 = time.perf_counter()
        for _ in range(evals):
            sim.advance(10.0)
        best = min(best, (time.perf_counter() - t0) / evals)
else:
    for _ in range(evals):
        t0 = time.perf_counter()
        sim.evaluate_rates()
        best = min(best, time.perf_counter() - t0)
print(json.dumps({"n": sim.particles.n, "best_s": best}))
"""


def one(root: Path, case_file: str, overrides: list[str], threads: int, evals: int,
        what: str = "rates") -> dict:
    env = dict(os.environ, PYTHONPATH=str(root))
    out = subprocess.run([sys.executable, "-c", SNIPPET, str(root), case_file,
                          json.dumps(overrides), str(threads), str(evals), what],
                         capture_output=True, text=True, env=env, cwd=root, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", default="HEAD", help="git revision to compare with")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--evals", type=int, default=20)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--step", action="store_true",
                    help="time whole steps (blocks of --evals steps) instead of rate evaluations")
    ap.add_argument("--cases", nargs="*", default=["2D 40k", "3D 30k"], choices=list(CASES))
    ap.add_argument("--precisions", nargs="*", default=["float64", "float32"])
    a = ap.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="ab_baseline_") as tmp:
        base = Path(tmp) / "baseline"
        subprocess.run(["git", "-C", str(REPO), "worktree", "add", "--detach", str(base),
                        a.baseline], check=True, capture_output=True)
        try:
            rows = []
            for name in a.cases:
                case_file, overrides = CASES[name]
                for precision in a.precisions:
                    ov = overrides + [f"physics.precision={precision}"]
                    times = {"baseline": [], "tree": []}
                    n = 0
                    for _ in range(a.rounds):
                        for side, root in (("baseline", base), ("tree", REPO)):
                            r = one(root, case_file, ov, a.threads, a.evals,
                                    "step" if a.step else "rates")
                            times[side].append(r["best_s"])
                            n = r["n"]
                    b, t = (statistics.median(times[s]) for s in ("baseline", "tree"))
                    rows.append((name, precision, n, b, t, times))
                    print(f"{name:7s} {precision:8s} n={n:7d}  baseline {b * 1e3:8.2f} ms  "
                          f"tree {t * 1e3:8.2f} ms  speed-up x{b / t:.3f}  "
                          f"(rounds: {', '.join(f'{x * 1e3:.1f}' for x in times['baseline'])} | "
                          f"{', '.join(f'{x * 1e3:.1f}' for x in times['tree'])})", flush=True)
        finally:
            subprocess.run(["git", "-C", str(REPO), "worktree", "remove", "--force", str(base)],
                           check=False, capture_output=True)
    return rows


if __name__ == "__main__":
    main()

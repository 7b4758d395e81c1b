"""This working tree's rate evaluations (or steps) against a baseline revision's, in ONE process.

    python benchmarks/ab_in_process.py [--baseline HEAD] [--rounds 20] [--threads 1] [--step]
                                       [--cases "2D 40k" "3D 30k" SPHERIC] [--precisions ...]

``ab_pair_loop.py`` alternates processes; on the project's VM one process's speed differs from
the next's by up to +-30 % (benchmarks/NOTES.md, 2026-12-21), which hides a 10 % change. Here the
baseline's ``pysphysics`` package is exported (``git archive``) into a temporary folder under
another name, ``pysphysics_baseline``: the solver's modules import each other relatively, so the
copy is a package of its own, with its own numba cache. Each case is built by both packages from
the tree's case file, both take 3 steps, and then their calls alternate ``--rounds`` times:
``Simulation.evaluate_rates`` (the wall model's pass, the equation of state and the pair loop),
or with ``--step`` blocks of ``--evals`` whole steps. Both sides meet the same machine state
within milliseconds of each other. The table gives each side's best and median and their ratios,
and whether the two packages' rates of the same state (the tree's, copied into the baseline's
simulation after the warm-up) are bit-identical, or else their largest difference relative to
the largest rate. The post-processing package is not part of the copy's
reach (it imports ``pysphysics`` by name); the solver is.
"""

from __future__ import annotations

import argparse
import importlib
import io
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

#: the cases of ab_pair_loop.py (case file, overrides)
CASES = {
    "2D 40k": ("dambreak_2d.toml", ["resolution.dx=0.0078"]),
    "3D 30k": ("dambreak_3d.toml", ["resolution.dx=0.06"]),
    "SPHERIC": ("spheric_test2.toml", []),
}
BASELINE_NAME = "pysphysics_baseline"


def export_baseline(revision: str, into: Path) -> str:
    """Write the ``pysphysics`` package of ``revision`` to ``into/pysphysics_baseline``; returns
    the commit's short hash."""
    commit = subprocess.run(["git", "-C", str(REPO), "rev-parse", "--short", revision],
                            capture_output=True, text=True, check=True).stdout.strip()
    data = subprocess.run(["git", "-C", str(REPO), "archive", "--format=tar", commit, "pysphysics"],
                          capture_output=True, check=True).stdout
    with tarfile.open(fileobj=io.BytesIO(data)) as tar:
        tar.extractall(into, filter="data")
    (into / "pysphysics").rename(into / BASELINE_NAME)
    return commit


def rates_of(sim) -> dict:
    sim.evaluate_rates()
    return {"drho": sim.drho.copy(), "acc": sim.acc.copy(), "visc_max": sim.visc_max.copy()}


def same_rates(baseline, tree) -> str:
    """Give the baseline's simulation the tree's particle state (both sorted anew), evaluate both
    and compare: whether the two codes compute the same rates of the same state."""
    ours = tree.particles.state_arrays()
    for name, a in baseline.particles.state_arrays().items():
        a[...] = ours[name]
    for sim in (baseline, tree):
        sim.sort()
    return difference(rates_of(baseline), rates_of(tree))


def difference(a: dict, b: dict) -> str:
    if all(np.array_equal(a[k], b[k]) for k in a):
        return "bit-identical"
    worst = max(np.abs(a[k] - b[k]).max() / max(np.abs(a[k]).max(), 1e-300) for k in a)
    return f"differ by up to {worst:.1e} of scale"


def timed(sim, step: bool, evals: int) -> float:
    t0 = time.perf_counter()
    if step:
        for _ in range(evals):
            sim.advance(10.0)
        return (time.perf_counter() - t0) / evals
    sim.evaluate_rates()
    return time.perf_counter() - t0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", default="HEAD", help="git revision to compare with")
    ap.add_argument("--rounds", type=int, default=20)
    ap.add_argument("--evals", type=int, default=10, help="steps per timed block with --step")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--step", action="store_true", help="time blocks of whole steps")
    ap.add_argument("--cases", nargs="*", default=list(CASES), choices=list(CASES))
    ap.add_argument("--precisions", nargs="*", default=["float64", "float32"])
    a = ap.parse_args(argv)
    tree = {m: importlib.import_module(f"pysphysics.{m}")
            for m in ("assemble", "io.casefile", "jit")}
    tree["jit"].set_threads(a.threads)
    rows = []
    with tempfile.TemporaryDirectory(prefix="ab_in_process_") as tmp:
        commit = export_baseline(a.baseline, Path(tmp))
        sys.path.insert(0, tmp)
        base = {m: importlib.import_module(f"{BASELINE_NAME}.{m}")
                for m in ("assemble", "io.casefile")}
        print(f"baseline {a.baseline} ({commit}) against the working tree, {a.threads} thread(s), "
              f"{'steps' if a.step else 'rate evaluations'}, {a.rounds} alternating rounds")
        for name in a.cases:
            case_file, overrides = CASES[name]
            for precision in a.precisions:
                ov = overrides + [f"physics.precision={precision}"]
                sims = {side: mods["assemble"].build(mods["io.casefile"].load_case(
                    REPO / "cases" / case_file, ov)).simulation
                    for side, mods in (("baseline", base), ("tree", tree))}
                for sim in sims.values():
                    for _ in range(3):
                        sim.advance(10.0)
                same = same_rates(sims["baseline"], sims["tree"])
                times = {side: [] for side in sims}
                for _ in range(a.rounds):
                    for side, sim in sims.items():
                        times[side].append(timed(sim, a.step, a.evals))
                best = {s: min(v) for s, v in times.items()}
                med = {s: statistics.median(v) for s, v in times.items()}
                rows.append((name, precision, best, med, same))
                print(f"{name:7s} {precision:8s} n={sims['tree'].particles.n:7d}  "
                      f"baseline {best['baseline'] * 1e3:8.2f} / {med['baseline'] * 1e3:8.2f} ms  "
                      f"tree {best['tree'] * 1e3:8.2f} / {med['tree'] * 1e3:8.2f} ms (best / "
                      f"median)  speed-up x{best['baseline'] / best['tree']:.3f} / "
                      f"x{med['baseline'] / med['tree']:.3f}  ({same})", flush=True)
    return rows


if __name__ == "__main__":
    main()

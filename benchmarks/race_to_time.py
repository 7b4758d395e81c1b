"""A case run to a simulated time by this tree and by a baseline revision, in ONE process.

    python benchmarks/race_to_time.py [--baseline 6d6e985] [--case spheric_test2.toml]
                                      [--t-end 2.0] [--slice 0.02] [--threads 2] [--set KEY=VALUE]
                                      [--tree-set KEY=VALUE] [--own-cases]

Issue 22 asks for the default SPHERIC Benchmark 2 case to t = 2 s on 2 threads at least 2x faster
than the main of the day it was filed, the two measured in the same run. Both packages build the
case from the tree's case file (``ab_in_process.export_baseline`` gives the baseline its own name
and numba cache), check that they compute the same rates of the same state, and then advance
their simulations in alternating slices of ``--slice`` seconds of simulated time until both reach
``--t-end``: each side meets the machine as it is within a slice of the other, which on a VM whose
speed drifts by +-30 % from minute to minute (benchmarks/NOTES.md) is the only fair way to put two
long runs side by side. The first slice of each side (its compilation, or the load of its numba
cache) is reported apart and not counted.

It prints the CPU, the load average before and after, each side's steps and wall time, the ratio
over the whole run and over each fifth of it (the flow, and so the cost of a step, changes as the
dam breaks), and each side's fluid particles at the end (the SPHERIC tank's roof is open: water
thrown over it leaves the run). Observers (gauges, output) are not
run: what is timed is the solver's step loop, ``Simulation.advance``.

By default both sides build the tree's case file: the ratio is the code's speed on one case.
``--own-cases`` gives each side its own revision's case file instead (the baseline's from
``git show``): the default case as a user of each revision runs it, the case's own choices (a
time step, a precision) included; the header prints where the two files differ. ``--set``
overrides the case for both sides, ``--tree-set`` for the tree's side only.
"""

from __future__ import annotations

import argparse
import importlib
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import ab_in_process as ab  # noqa: E402  (the baseline export and the rate comparison)
from divider_floor import cpu_model  # noqa: E402

REPO = ab.REPO


def fifths(slices: list, t_end: float) -> list:
    """Sum the (end time, wall time) slices into the five fifths of [0, t_end]."""
    out = [0.0] * 5
    for t, wall in slices:
        out[min(4, int(5.0 * (t - 1e-12) / t_end))] += wall
    return out


def race(sims: dict, t_end: float, slice_s: float, progress: bool = False) -> dict:
    """Advance every simulation of ``sims`` in alternating slices to ``t_end``; returns per side
    the first slice's wall time, the rest's (end time, wall time) slices and the steps taken.
    ``progress``: print each side's wall time so far at every tenth of ``t_end``."""
    out = {side: {"first": 0.0, "slices": [], "steps0": sim.step_count}
           for side, sim in sims.items()}
    k = 0
    while any(sim.time < t_end for sim in sims.values()):
        k += 1
        target = min(t_end, k * slice_s)
        for side, sim in sims.items():
            t0 = time.perf_counter()
            while sim.time < target:
                sim.advance(target)
            wall = time.perf_counter() - t0
            if k == 1:
                out[side]["first"] = wall
                out[side]["steps1"] = sim.step_count
            else:
                out[side]["slices"].append((target, wall))
        if progress and int(10 * target / t_end + 1e-9) > int(10 * (target - slice_s) / t_end
                                                             + 1e-9):
            print(f"  t = {target:.3f} s: " + ", ".join(
                f"{side} {sum(w for _, w in r['slices']):.1f} s" for side, r in out.items()),
                flush=True)
    for side, sim in sims.items():
        out[side]["steps"] = sim.step_count - out[side]["steps1"]
    return out


def case_differences(a: Path, b: Path) -> str:
    """The keys whose values differ between two case files, as "key a -> b" (the TOML read
    without the package: only what the files say)."""
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10: the package's dependency
        import tomli as tomllib

    def flat(d, prefix=""):
        out = {}
        for k, v in d.items():
            if isinstance(v, dict):
                out.update(flat(v, f"{prefix}{k}."))
            else:
                out[f"{prefix}{k}"] = v
        return out

    fa, fb = (flat(tomllib.loads(p.read_text())) for p in (a, b))
    return ", ".join(f"{k} {fa.get(k, '(unset)')} -> {fb.get(k, '(unset)')}"
                     for k in sorted(set(fa) | set(fb)) if fa.get(k) != fb.get(k))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", default="6d6e985",
                    help="git revision to race (default: main when issue 22 was filed)")
    ap.add_argument("--case", default="spheric_test2.toml", help="a file of cases/")
    ap.add_argument("--t-end", type=float, default=2.0, help="simulated time (s)")
    ap.add_argument("--slice", type=float, default=0.02, help="simulated seconds per turn")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="a case override, for both sides")
    ap.add_argument("--tree-set", action="append", default=[], metavar="KEY=VALUE",
                    help="a case override for the tree's side only")
    ap.add_argument("--own-cases", action="store_true",
                    help="each side runs its own revision's case file (default: the tree's)")
    a = ap.parse_args(argv)
    tree = {m: importlib.import_module(f"pysphysics.{m}") for m in ("assemble", "io.casefile",
                                                                     "jit")}
    tree["jit"].set_threads(a.threads)
    load_before = os.getloadavg()
    with tempfile.TemporaryDirectory(prefix="race_to_time_") as tmp:
        commit = ab.export_baseline(a.baseline, Path(tmp))
        sys.path.insert(0, tmp)
        base = {m: importlib.import_module(f"{ab.BASELINE_NAME}.{m}")
                for m in ("assemble", "io.casefile")}
        cases = {"baseline": REPO / "cases" / a.case, "tree": REPO / "cases" / a.case}
        if a.own_cases:
            cases["baseline"] = Path(tmp) / a.case
            cases["baseline"].write_text(subprocess.run(
                ["git", "-C", str(REPO), "show", f"{a.baseline}:cases/{a.case}"],
                capture_output=True, text=True, check=True).stdout)
        sets = {"baseline": a.set, "tree": a.set + a.tree_set}
        sims = {side: mods["assemble"].build(
                    mods["io.casefile"].load_case(cases[side], sets[side])).simulation
                for side, mods in (("baseline", base), ("tree", tree))}
        head = subprocess.run(["git", "-C", str(REPO), "rev-parse", "--short", "HEAD"],
                                 capture_output=True, text=True).stdout.strip()
        print(f"{a.case} {' '.join(a.set)} to t = {a.t_end:g} s, {a.threads} thread(s), "
              f"slices of {a.slice:g} s; baseline {a.baseline} ({commit}) against the tree "
              f"(HEAD {head} and its working changes"
              + (f"; the tree's side also {' '.join(a.tree_set)}" if a.tree_set else "") + ")")
        if a.own_cases:
            print("each side runs its own revision's case file; they differ in: "
                  + (case_differences(cases["baseline"], cases["tree"]) or "nothing"))
        print(f"CPU: {cpu_model()}, {os.cpu_count()} CPUs; load average before "
              f"{load_before[0]:.2f}")
        print(f"particles {sims['tree'].particles.n} ({sims['tree'].particles.n_fluid} fluid); "
              f"the rates of the first state: {ab.same_rates(sims['baseline'], sims['tree'])}",
              flush=True)
        result = race(sims, a.t_end, a.slice, progress=True)
    print(f"load average after {os.getloadavg()[0]:.2f}")
    totals = {}
    for side, r in result.items():
        wall = sum(w for _, w in r["slices"])
        totals[side] = wall
        sim = sims[side]
        print(f"  {side:8s} first slice {r['first']:7.1f} s (not counted); then {r['steps']} "
              f"steps in {wall:8.1f} s ({wall / max(r['steps'], 1) * 1e3:.1f} ms a step), ended "
              f"at t = {sim.time:.4f} s with {sim.particles.n_fluid} fluid particles")
    parts = {side: fifths(r["slices"], a.t_end) for side, r in result.items()}
    ratios = " ".join(f"{b / t:.2f}" if t > 0 else "-"
                      for b, t in zip(parts["baseline"], parts["tree"]))
    print(f"  baseline / tree wall time: x{totals['baseline'] / totals['tree']:.2f} over the run; "
          f"per fifth of [0, {a.t_end:g}] s: {ratios}")
    return totals


if __name__ == "__main__":
    main()

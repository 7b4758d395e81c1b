"""One benchmark command for the performance issue: speed, cost split, output, memory, start-up and
the cost of each optional term, printed as one table (plus small sections) and written as CSV.

    python benchmarks/suite.py [--quick] [--csv FILE] [--sizes-2d N ...] [--sizes-3d N ...]
                               [--steps K] [--warmup K] [--threads 1 2]
                               [--precisions float64 float32] [--repeat R]
                               [--no-startup] [--no-terms]
                               [--set KEY=VALUE ...]

What is measured, and how:

* Sizes. The 2D dam break (``cases/dambreak_2d.toml``) and the 3D dam break
  (``cases/dambreak_3d.toml`` with ``resolution.h_factor = 1.7`` as in SPHERIC Benchmark 2) at
  about the requested particle counts (walls included): ``resolution.dx`` is found by a secant
  iteration on log N against log dx, counting the particles of real builds (walls make N deviate
  from dx^-dim).
* Speed (one subprocess per case, size and precision, so that its peak memory is its own). The
  compiled code is first loaded on a tiny build of the same case, then the case is built and
  advanced ``--warmup`` steps (off the initial lattice, every work array allocated) and ``--steps``
  steps are timed for each thread count (``numba.set_num_threads``), ``--repeat`` times round with
  the thread counts alternating; medians are reported. By default a timed block is about 2e6
  particle-steps in 2D and 5e5 in 3D (5 to 100 steps) and the warm-up as long. Per row:
  particle-steps/s; neighbour evaluations/s, COUNTED (the in-support pairs the pair loop
  evaluates, from ``pysphysics.neighbours.count_neighbours`` as in ``bench_interactions.py``, times
  the integrator's rate evaluations per step); the same per thread; ns per particle-step; the
  split of a step from ``sim.timings`` (sort, rates = pressure + pair loop, the pair loop
  alone, boundaries = moving walls + damping zone + mDBC wall pass, rest = integration + guards + snapshot); the cost per particle-step relative to the smallest size of the same case,
  precision and thread count (issue target: within +-25 % from 10k to 640k), and the same for
  the cost per counted neighbour evaluation (``eval_cost_vs_smallest``: flat when the loop is
  O(N), whatever the mix of fluid and wall particles at each N).
* Output: the time to write one VTU frame of the state with the runner's output observer
  (``pysphysics.observers.ParticleOutput``) into a temporary directory, in ms and in steps.
* Memory: the bytes of every numpy array held by the particles (``state_arrays()``), the
  simulation (rates, pressure terms, last-good snapshot), the cell list, the scheme's work arrays
  and the integrator, divided by N (issue targets: < 400 B/particle in 2D, < 600 in 3D); and the
  process's peak RSS (``ru_maxrss``) after the timed steps (build transients included), and after
  the VTU frame, less its RSS once imports and compiled code are loaded. The compiled code is
  loaded on a small build first; when the measured size is not above that build's (the 3D case
  cannot be built coarser than ~11k particles), the peak is that build's own.
* Start-up: import + build and first step of the 2D default case and a small 3D case in fresh
  processes, first with ``NUMBA_CACHE_DIR`` pointing at an empty folder (compiles), then at the
  filled one.
* Terms: the 2D dam break at about 40k particles, 1 thread, float64, each optional term switched
  (one build per variant, all in one process, timed in alternating rounds so load drift hits all
  alike: max(3, --repeat) rounds of 10 steps, medians; the Shepard filter runs every 10 steps,
  once a round), as a ratio of particle-steps/s to the default case. A term that is off is not
  in the compiled loop: ``density_diffusion = "none"`` must be at least as fast as the baseline.

The CSV (default ``runs/benchmarks/suite.csv``) holds one row per table row; the terms and the
start-up go to ``<stem>_terms.csv`` and ``<stem>_startup.csv`` beside it. ``--quick`` shrinks
everything (2D ~2k and ~8k, 3D ~11k particles: the coarsest spacing the 3D geometry accepts is
dx = 0.125 m; 2 steps, 1 thread, float64, no start-up) to run in well under a minute (the test
uses it). Absolute numbers only mean something on a quiet machine: the load average before and
after is printed.
"""

from __future__ import annotations

import argparse
import csv
import gc
import json
import math
import os
import platform
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from pysphysics.memory import add_arrays

REPO = Path(__file__).resolve().parents[1]
CASES = {
    2: ("dambreak_2d", REPO / "cases" / "dambreak_2d.toml", []),
    3: ("dambreak_3d", REPO / "cases" / "dambreak_3d.toml", ["resolution.h_factor=1.7"]),
}
TINY_DX = {2: 0.1, 3: 0.125}  # small builds (712 and 10 880 particles) to load the compiled code
STEP_BUDGET = {2: 2e6, 3: 5e5}  # particle-steps per timed block (3D costs ~3x per particle-step)
MEMORY_TARGET = {2: 400, 3: 600}  # bytes per particle, from the issue
FLATNESS_TARGET = 0.25
DEFAULT_CSV = REPO / "runs" / "benchmarks" / "suite.csv"
RESULT_TAG = "SUITE-RESULT "

FULL = dict(sizes_2d=[10_000, 40_000, 160_000, 640_000], sizes_3d=[30_000, 120_000, 500_000],
            threads=[1, 2], precisions=["float64", "float32"], terms_size=40_000,
            terms_steps=10, terms_rounds=3, startup=True)
# --quick (the test of this script) times the variants that compile no pair loop of their own
# beyond the ones the test suite compiles anyway: each other variant is a numba specialisation,
# ~20 s of compile that would only test this script's bookkeeping again.
QUICK_TERMS = ["baseline (default case)", "time.integrator=leapfrog", "time.integrator=verlet",
               "physics.precision=float32", "boundaries.model=mdbc"]
QUICK = dict(sizes_2d=[2_000, 8_000], sizes_3d=[10_000], threads=[1], precisions=["float64"],
             steps=2, warmup=2, terms_size=2_000, terms_steps=2, terms_rounds=1, startup=False,
             term_variants=QUICK_TERMS)

COLUMNS = [
    "case", "dim", "dx", "n", "n_fluid", "precision", "threads", "steps", "evaluations_per_step",
    "pairs", "neighbours_per_particle", "neighbours_per_fluid_particle",
    "particle_steps_per_s", "neighbour_evals_per_s", "evals_per_thread_s", "ns_per_particle_step",
    "cost_vs_smallest", "eval_cost_vs_smallest", "step_ms", "sort_pct", "rates_pct", "pair_loop_pct", "boundaries_pct", "rest_pct", "vtu_ms", "vtu_in_steps",
    "bytes_per_particle", "bytes_particles", "bytes_simulation", "bytes_cells", "bytes_scheme",
    "bytes_integrator", "rss_bytes_per_particle", "rss_bytes_per_particle_with_output",
    "load_before", "load_after",
]
TERM_COLUMNS = ["variant", "n", "steps", "rounds", "particle_steps_per_s", "ratio_vs_baseline",
                "evaluations_per_step"]
STARTUP_COLUMNS = ["case", "n", "cache", "build_s", "first_step_s"]


# --- measurements inside one process -----------------------------------------------------------
def prepare(path, overrides, warmup: int):
    """Build the case and advance it ``warmup`` steps."""
    from pysphysics.io.casefile import load_case
    from pysphysics.assemble import build

    setup = build(load_case(path, overrides))
    for _ in range(warmup):
        setup.simulation.advance(10.0)
    return setup


def neighbour_counts(setup) -> np.ndarray:
    """In-support neighbours of each particle as the pair loop visits them: fluid particles from
    fluid and walls, walls from fluid only (as ``bench_interactions.py`` counts them)."""
    from pysphysics.jit import Specialised
    from pysphysics.neighbours import count_neighbours

    p, c = setup.particles, setup.simulation.cells
    counts = np.zeros(p.n, dtype=np.int64)
    Specialised(count_neighbours, p.dim)(p.pos, c.cell, c.ncell, c.reach, c.fluid_start,
                                         c.boundary_start, p.n_fluid, setup.scheme.support, False,
                                         counts)
    return counts


def time_steps(sim, steps: int):
    """(wall seconds, {timer: seconds spent in the timed steps}) of ``steps`` steps."""
    before = dict(sim.timings)
    t0 = time.perf_counter()
    for _ in range(steps):
        sim.advance(10.0)
    elapsed = time.perf_counter() - t0
    return elapsed, {k: sim.timings[k] - before[k] for k in before}


def held_bytes(setup) -> dict:
    """Bytes of the arrays held by each part of a running setup (an array shared by two parts is
    counted in the first)."""
    sim = setup.simulation
    parts = {"particles": setup.particles.state_arrays(), "simulation": sim,
             "cells": sim.cells, "scheme": setup.scheme._work, "integrator": sim.integrator}
    seen, out = {}, {}
    for name, obj in parts.items():
        mine = add_arrays(obj, {})
        out[name] = sum(v for k, v in mine.items() if k not in seen)
        seen.update(mine)
    return out


def output_seconds(sim) -> float:
    """Wall time of one VTU frame (plus its .pvd) written by the runner's output observer."""
    from pysphysics.observers import ParticleOutput

    with tempfile.TemporaryDirectory() as tmp:
        out = ParticleOutput(Path(tmp))
        t0 = time.perf_counter()
        out.frame(sim)
        return time.perf_counter() - t0


def peak_rss() -> int:
    """The process's peak resident set so far, in bytes (ru_maxrss is in KiB on Linux)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


def current_rss() -> int:
    """The process's resident set now, in bytes (Linux; elsewhere the peak so far)."""
    try:
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, IndexError):
        return peak_rss()


def measure_size(spec: dict) -> dict:
    """Everything the table reports for one case, size and precision (run in its own process)."""
    import numba

    from pysphysics.jit import threading_layer

    tiny = prepare(spec["path"], spec["overrides"] + [f"resolution.dx={spec['tiny_dx']}"], 1)
    neighbour_counts(tiny)
    output_seconds(tiny.simulation)
    del tiny
    gc.collect()
    rss0 = current_rss()  # imports and compiled code loaded, the small build freed

    numba.set_num_threads(spec["threads"][0])
    setup = prepare(spec["path"], spec["overrides"] + [f"resolution.dx={spec['dx']}"],
                    spec["warmup"])
    sim, p = setup.simulation, setup.particles
    counts = neighbour_counts(setup)
    runs = {t: [] for t in spec["threads"]}
    split = {t: {} for t in spec["threads"]}
    for _ in range(spec["repeat"]):
        for t in spec["threads"]:
            numba.set_num_threads(t)
            if not runs[t] and t != spec["threads"][0]:
                sim.advance(10.0)  # wakes the thread pool at this count
            elapsed, parts = time_steps(sim, spec["steps"])
            runs[t].append(elapsed)
            for k, v in parts.items():
                split[t][k] = split[t].get(k, 0.0) + v
    rss_solver = peak_rss()
    vtu = output_seconds(sim)
    return {
        "n": p.n, "n_fluid": p.n_fluid, "pairs": int(counts.sum()),
        "fluid_pairs": int(counts[:p.n_fluid].sum()),
        "evaluations_per_step": sim.integrator.evaluations_per_step,
        "elapsed": {t: statistics.median(v) for t, v in runs.items()},
        "split": split, "vtu_s": vtu, "bytes": held_bytes(setup),
        # Linux keeps RSS counters per thread and syncs them lazily: ~100 kB of noise, so clamp
        "rss_growth": max(rss_solver - rss0, 0), "rss_growth_output": max(peak_rss() - rss0, 0),
        "threading_layer": threading_layer(),
    }


# --- sizes -------------------------------------------------------------------------------------
def particle_count(path, overrides, dx: float) -> int:
    from pysphysics.io.casefile import load_case
    from pysphysics.assemble import build

    return build(load_case(path, overrides + [f"resolution.dx={dx}"])).particles.n


def dx_for(path, overrides, dim: int, target: int, tol: float = 0.03) -> tuple[float, int]:
    """A spacing giving about ``target`` particles, and its particle count: secant steps on
    log N(log dx) from the case's own dx, with the exponent -dim as the first slope. A spacing
    the case refuses (too coarse for its geometry) halves the step back."""
    from pysphysics.io.casefile import CaseError, load_case

    dx = load_case(path, overrides).resolution.dx
    n = particle_count(path, overrides, dx)
    x0, y0, slope = math.log(dx), math.log(n), -float(dim)
    for _ in range(10):
        if abs(y0 - math.log(target)) < tol:
            break
        x1 = x0 + (math.log(target) - y0) / slope
        try:
            y1 = math.log(particle_count(path, overrides, float(f"{math.exp(x1):.6g}")))
        except CaseError:
            slope *= 2.0
            continue
        if x1 != x0:
            slope = min((y1 - y0) / (x1 - x0), -0.5)
        x0, y0 = x1, y1
    return float(f"{math.exp(x0):.6g}"), round(math.exp(y0))


def default_steps(n: int, dim: int) -> int:
    """Timed steps per block: about STEP_BUDGET[dim] particle-steps (~2-4 s on one core), 5 to
    100 steps."""
    return int(min(100, max(5, round(STEP_BUDGET[dim] / n))))


# --- orchestration -----------------------------------------------------------------------------
def run_worker(spec: dict) -> dict:
    """``measure_size(spec)`` in a fresh process of this script."""
    res = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--worker",
                          json.dumps(spec)], capture_output=True, text=True)
    lines = [ln for ln in res.stdout.splitlines() if ln.startswith(RESULT_TAG)]
    if res.returncode or not lines:
        raise RuntimeError(f"worker for {spec} failed (exit {res.returncode}):\n"
                           f"{res.stdout[-2000:]}\n{res.stderr[-4000:]}")
    out = json.loads(lines[-1][len(RESULT_TAG):])
    out["elapsed"] = {int(k): v for k, v in out["elapsed"].items()}
    out["split"] = {int(k): v for k, v in out["split"].items()}
    return out


def rows_for(name, dim, dx, precision, spec, res) -> list[dict]:
    """The table rows (one per thread count) of one worker's result."""
    n, steps, evals = res["n"], spec["steps"], res["evaluations_per_step"]
    mem = res["bytes"]
    common = dict(
        case=name, dim=dim, dx=dx, n=n, n_fluid=res["n_fluid"], precision=precision, steps=steps,
        evaluations_per_step=evals, pairs=res["pairs"], neighbours_per_particle=res["pairs"] / n,
        neighbours_per_fluid_particle=res["fluid_pairs"] / max(res["n_fluid"], 1),
        vtu_ms=1e3 * res["vtu_s"], bytes_per_particle=sum(mem.values()) / n,
        rss_bytes_per_particle=res["rss_growth"] / n,
        rss_bytes_per_particle_with_output=res["rss_growth_output"] / n,
        **{f"bytes_{k}": v for k, v in mem.items()})
    rows = []
    for t in spec["threads"]:
        el, split = res["elapsed"][t], res["split"][t]
        step = split["step"] or float("nan")
        rest = step - split["sort"] - split["rates"] - split["boundaries"]
        rows.append(dict(
            common, threads=t, particle_steps_per_s=n * steps / el,
            neighbour_evals_per_s=evals * res["pairs"] * steps / el,
            evals_per_thread_s=evals * res["pairs"] * steps / el / t,
            ns_per_particle_step=1e9 * el / (n * steps), step_ms=1e3 * el / steps,
            sort_pct=100 * split["sort"] / step, rates_pct=100 * split["rates"] / step,
            pair_loop_pct=100 * split["pair_loop"] / step,
            boundaries_pct=100 * split["boundaries"] / step, rest_pct=100 * rest / step, vtu_in_steps=res["vtu_s"] / (el / steps)))
    return rows


def size_rows(opts, info: dict) -> list[dict]:
    rows = []
    for dim, sizes in ((2, opts["sizes_2d"]), (3, opts["sizes_3d"])):
        name, path, base = CASES[dim]
        for target in sizes:
            dx, n_est = dx_for(path, base, dim, target)
            steps = opts["steps"] or default_steps(n_est, dim)
            for precision in opts["precisions"]:
                spec = dict(path=str(path), dx=dx, tiny_dx=TINY_DX[dim], threads=opts["threads"],
                            steps=steps, warmup=opts["warmup"] or steps, repeat=opts["repeat"],
                            overrides=base + opts["overrides"]
                            + [f"physics.precision={precision}"])
                load = os.getloadavg()[0]
                res = run_worker(spec)
                info.setdefault("threading_layer", res["threading_layer"])
                for row in rows_for(name, dim, dx, precision, spec, res):
                    rows.append(dict(row, load_before=load, load_after=os.getloadavg()[0]))
                print(f"  measured {name} N={res['n']} {precision} "
                      f"(load {load:.2f})", file=sys.stderr, flush=True)
    add_flatness(rows)
    return rows


def add_flatness(rows):
    """cost_vs_smallest: ns per particle-step over that of the smallest N of the same case,
    precision and thread count; eval_cost_vs_smallest: the same for the time per counted
    neighbour evaluation. The first is the issue's measure; it also moves when the mix of the
    particles changes with N (3D tanks: walls, which gather from fluid only, are 91 % of the
    particles at 30k and 82 % at 120k), which the second does not see."""
    smallest = {}
    for r in sorted(rows, key=lambda r: r["n"]):
        key = (r["case"], r["precision"], r["threads"])
        first = smallest.setdefault(key, r)
        r["cost_vs_smallest"] = r["ns_per_particle_step"] / first["ns_per_particle_step"]
        r["eval_cost_vs_smallest"] = first["neighbour_evals_per_s"] / r["neighbour_evals_per_s"]


def term_variants(every: int) -> list[tuple[str, list[str]]]:
    return [
        ("baseline (default case)", []),
        ("physics.density_diffusion=none", ["physics.density_diffusion=none"]),
        ("physics.viscosity=none", ["physics.viscosity=none"]),
        ("physics.viscosity=laminar", ["physics.viscosity=laminar"]),
        ("physics.viscosity=laminar_sps", ["physics.viscosity=laminar_sps"]),
        (f"physics.density_filter=shepard, every={every}",
         ["physics.density_filter=shepard", f"physics.shepard.every={every}"]),
        ("time.integrator=leapfrog", ["time.integrator=leapfrog"]),
        ("time.integrator=verlet", ["time.integrator=verlet"]),
        ("physics.precision=float32", ["physics.precision=float32"]),
        ("boundaries.model=mdbc", ["boundaries.model=mdbc"]),
    ]


def term_rows(opts) -> list[dict]:
    """Every variant built in this process, timed in alternating rounds of ``terms_steps`` steps
    (the Shepard filter runs once per round), 1 thread, float64."""
    import numba

    numba.set_num_threads(1)
    _, path, base = CASES[2]
    dx, _ = dx_for(path, base, 2, opts["terms_size"])
    steps, rounds = opts["terms_steps"], max(opts["terms_rounds"], opts["repeat"])
    variants = term_variants(steps)
    if opts.get("term_variants"):
        variants = [v for v in variants if v[0] in opts["term_variants"]]
    setups = [prepare(path, base + ov + [f"resolution.dx={dx}"], max(2, steps))
              for _, ov in variants]
    times = [[] for _ in variants]
    for _ in range(rounds):
        for k, s in enumerate(setups):
            times[k].append(time_steps(s.simulation, steps)[0])
    rates = [s.particles.n * steps / statistics.median(t) for s, t in zip(setups, times)]
    return [dict(variant=name, n=s.particles.n, steps=steps, rounds=rounds,
                 particle_steps_per_s=rate, ratio_vs_baseline=rate / rates[0],
                 evaluations_per_step=s.simulation.integrator.evaluations_per_step)
            for (name, _), s, rate in zip(variants, setups, rates)]


STARTUP_SNIPPET = """
import sys, time
t0 = time.perf_counter()
from pysphysics.io.casefile import load_case
from pysphysics.assemble import build
s = build(load_case(sys.argv[1], sys.argv[2:]))
t1 = time.perf_counter()
s.simulation.advance(1.0)
print(s.particles.n, t1 - t0, time.perf_counter() - t1)
"""


def startup_rows() -> list[dict]:
    """Import + build and first step in fresh processes: empty numba cache, then the filled one
    (as ``bench_dambreak.startup_times``, for the 2D default case and a small 3D case)."""
    cases = [("dambreak_2d", CASES[2][1], []),
             ("dambreak_3d (dx 0.1)", CASES[3][1], CASES[3][2] + ["resolution.dx=0.1"])]
    rows = []
    for name, path, overrides in cases:
        with tempfile.TemporaryDirectory() as cache:
            env = dict(os.environ, NUMBA_CACHE_DIR=cache)
            for label in ("empty", "filled"):
                res = subprocess.run([sys.executable, "-c", STARTUP_SNIPPET, str(path), *overrides],
                                     env=env, capture_output=True, text=True, check=True)
                n, b, f = res.stdout.split()[-3:]
                rows.append(dict(case=name, n=int(n), cache=label, build_s=float(b),
                                 first_step_s=float(f)))
    return rows


# --- printing and CSV --------------------------------------------------------------------------
def print_table(rows):
    head = (f"{'case':<12}{'dim':>4}{'N':>9}{'prec':>8}{'thr':>4}{'steps':>6}{'p-steps/s':>11}"
            f"{'evals/s':>10}{'/thread':>10}{'ns/p-step':>10}{'vs min N':>9}{'/eval':>6}"
            f"{'step ms':>9}"
            f"{'sort%':>6}{'rates%':>7}{'loop%':>6}{'bnd%':>5}{'rest%':>6}{'vtu ms':>8}"
            f"{'vtu/step':>9}")
    print(head)
    print("-" * len(head))
    for r in rows:
        print(f"{r['case']:<12}{r['dim']:>4}{r['n']:>9}{r['precision']:>8}{r['threads']:>4}"
              f"{r['steps']:>6}{r['particle_steps_per_s']:>11.3e}"
              f"{r['neighbour_evals_per_s']:>10.2e}"
              f"{r['evals_per_thread_s']:>10.2e}{r['ns_per_particle_step']:>10.0f}"
              f"{r['cost_vs_smallest']:>9.2f}{r['eval_cost_vs_smallest']:>6.2f}"
              f"{r['step_ms']:>9.1f}{r['sort_pct']:>6.1f}"
              f"{r['rates_pct']:>7.1f}{r['pair_loop_pct']:>6.1f}{r['boundaries_pct']:>5.1f}"
              f"{r['rest_pct']:>6.1f}{r['vtu_ms']:>8.1f}"
              f"{r['vtu_in_steps']:>9.2f}")
    print("evals = counted in-support pairs x rate evaluations per step; vs min N = cost per "
          f"particle-step over the smallest N's (target within +-{FLATNESS_TARGET:.0%}), /eval the "
          "same per counted evaluation; rates = "
          "pressure + pair loop (loop: the pair loop alone); bnd = moving walls + damping + mDBC; rest = "
          "integration + guards + snapshot; vtu = one frame by the runner's output observer")
    flat = {}
    for r in rows:
        flat.setdefault((r["case"], r["precision"], r["threads"]), []).append(
            (r["cost_vs_smallest"], r["eval_cost_vs_smallest"]))
    for (case, prec, t), v in flat.items():
        if len(v) > 1:
            dev = max(abs(x - 1) for x, _ in v)
            dev_eval = max(abs(y - 1) for _, y in v)
            ok = "within" if dev <= FLATNESS_TARGET else "OUTSIDE"
            print(f"  flatness {case} {prec} {t} thread(s): max deviation {dev:.0%} per "
                  f"particle-step ({ok} target), {dev_eval:.0%} per neighbour evaluation")


def print_memory(rows):
    print(f"\n{'memory':<12}{'N':>9}{'prec':>8}{'B/particle':>11}{'target':>7}{'particles':>10}"
          f"{'sim':>6}{'cells':>6}{'scheme':>7}{'integr':>7}{'RSS B/p':>9}{'+output':>9}")
    done = set()
    for r in rows:
        key = (r["case"], r["n"], r["precision"])
        if key in done:
            continue
        done.add(key)
        per = {k: r[f"bytes_{k}"] / r["n"] for k in ("particles", "simulation", "cells", "scheme",
                                                      "integrator")}
        print(f"{r['case']:<12}{r['n']:>9}{r['precision']:>8}{r['bytes_per_particle']:>11.0f}"
              f"{MEMORY_TARGET[r['dim']]:>7}{per['particles']:>10.0f}{per['simulation']:>6.0f}"
              f"{per['cells']:>6.0f}{per['scheme']:>7.0f}{per['integrator']:>7.0f}"
              f"{r['rss_bytes_per_particle']:>9.0f}{r['rss_bytes_per_particle_with_output']:>9.0f}")
    print("B/particle = numpy arrays held (state, rates, snapshot, cells, work, integrator) / N; "
          "RSS = peak RSS growth / N over the build and the steps (+ one VTU frame)")


def print_terms(rows):
    print(f"\n{'term (2D, 1 thread, float64)':<44}{'N':>8}{'p-steps/s':>11}{'vs baseline':>12}"
          f"{'evals/step':>11}")
    for r in rows:
        print(f"{r['variant']:<44}{r['n']:>8}{r['particle_steps_per_s']:>11.3e}"
              f"{r['ratio_vs_baseline']:>11.2f}x{r['evaluations_per_step']:>11}")
    if rows:
        print(f"median of {rows[0]['rounds']} alternating round(s) of {rows[0]['steps']} steps; "
              "the Shepard filter runs once per round")


def print_startup(rows):
    print(f"\n{'start-up':<24}{'N':>7}{'numba cache':>12}{'import+build s':>15}"
          f"{'first step s':>13}")
    for r in rows:
        print(f"{r['case']:<24}{r['n']:>7}{r['cache']:>12}{r['build_s']:>15.2f}"
              f"{r['first_step_s']:>13.2f}")


def write_csv(path: Path, rows, columns):
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=columns, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)


def sibling(path: Path, suffix: str) -> Path:
    return path.with_name(f"{path.stem}_{suffix}{path.suffix or '.csv'}")


# --- command line ------------------------------------------------------------------------------
def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="tiny sizes, for the test (< 1 minute)")
    p.add_argument("--csv", type=Path, default=DEFAULT_CSV)
    p.add_argument("--sizes-2d", type=int, nargs="*", help="target particle counts, 2D dam break")
    p.add_argument("--sizes-3d", type=int, nargs="*", help="target particle counts, 3D dam break")
    p.add_argument("--steps", type=int, help="timed steps per block (default: ~2e6 particle-steps,"
                   " 5..100)")
    p.add_argument("--warmup", type=int, help="steps before timing (default: as --steps)")
    p.add_argument("--threads", type=int, nargs="+")
    p.add_argument("--precisions", nargs="+", choices=["float64", "float32"])
    p.add_argument("--repeat", type=int, default=1, help="timed blocks per row (median)")
    p.add_argument("--no-startup", action="store_true", help="skip the cold/warm start-up")
    p.add_argument("--no-terms", action="store_true", help="skip the optional-term costs")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="case override for every size row, e.g. --set time.integrator=leapfrog")
    p.add_argument("--worker", help=argparse.SUPPRESS)
    return p.parse_args(argv)


def options(a) -> dict:
    """The run's settings: --quick or the full defaults, overridden by the options given."""
    opts = dict(QUICK if a.quick else FULL)
    opts.setdefault("steps", None)
    opts.setdefault("warmup", None)
    for key in ("sizes_2d", "sizes_3d", "threads", "precisions", "steps", "warmup"):
        if getattr(a, key) is not None:
            opts[key] = getattr(a, key)
    opts["repeat"] = a.repeat
    opts["overrides"] = list(a.overrides)
    opts["startup"] = opts["startup"] and not a.no_startup
    opts["terms"] = not a.no_terms
    return opts


def main(argv=None):
    a = parse_args(argv)
    if a.worker:
        print(RESULT_TAG + json.dumps(measure_size(json.loads(a.worker))))
        return None
    import numba

    opts = options(a)
    usable = [t for t in opts["threads"] if t <= numba.config.NUMBA_NUM_THREADS]
    if usable != opts["threads"]:
        print(f"threads {opts['threads']} cut to {usable} (numba has "
              f"{numba.config.NUMBA_NUM_THREADS})", file=sys.stderr)
    opts["threads"] = usable
    info = {"load_before": os.getloadavg()}
    rows = size_rows(opts, info)
    terms = term_rows(opts) if opts["terms"] else []
    startup = startup_rows() if opts["startup"] else []
    info["load_after"] = os.getloadavg()
    if "threading_layer" not in info:
        from pysphysics.jit import threading_layer

        info["threading_layer"] = threading_layer()

    cpus = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    print(f"\npysphysics benchmark suite: numba {numba.__version__}, threading layer "
          f"{info['threading_layer']}, {cpus} CPU(s) usable ({os.cpu_count()} in the "
          f"machine), {platform.processor() or platform.machine()}, python "
          f"{platform.python_version()}")
    before, after = (", ".join(f"{v:.2f}" for v in info[k]) for k in ("load_before", "load_after"))
    print(f"load average (1, 5, 15 min) before: {before}; after: {after}")
    print(f"case overrides of the size rows: {' '.join(opts['overrides']) or 'none'}\n")
    print_table(rows)
    print_memory(rows)
    if terms:
        print_terms(terms)
    if startup:
        print_startup(startup)
    write_csv(a.csv, rows, COLUMNS)
    written = [a.csv]
    if terms:
        written.append(sibling(a.csv, "terms"))
        write_csv(written[-1], terms, TERM_COLUMNS)
    if startup:
        written.append(sibling(a.csv, "startup"))
        write_csv(written[-1], startup, STARTUP_COLUMNS)
    print("\nwrote " + ", ".join(str(p) for p in written))
    return rows, terms, startup


if __name__ == "__main__":
    main()

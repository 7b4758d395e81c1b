"""The CUDA backend against the CPU backend on one machine, in one run: particle-steps per second.

    python benchmarks/gpu.py [--sizes 0.1 1 4] [--precisions float32 float64] [--steps 40]
                             [--cpu-max 1.0] [--spheric] [--json FILE]

For each size (millions of particles) the 3D dam break of ``cases/dambreak_3d.toml`` is built at
the spacing that gives about that many particles (the count is a + b dx^-2 + c dx^-3 fitted to
three coarse builds, then checked by the build itself), advanced ``--warmup`` steps (compiling
the kernels, or loading numba's cache) and timed over ``--steps`` steps with
``Simulation.advance``. Each step returns the time step's maxima and the guards' counts to the
host, so the clock sees the device's work, not only its launches. The CPU backend runs the same
case on every core of the machine (numba threads) for the sizes up to ``--cpu-max`` millions, in
the same process, so the ratio is measured side by side. ``--spheric`` also runs the SPHERIC
Benchmark 2 case (``cases/spheric_test2.toml``) at 45 particles per depth to t = 2 s on the GPU
in float32 and reports its wall time (the issue's goal: under 10 minutes on an H100).

Prints the device (``describe()``: name, compute capability), the CPU model and core count, and a
table; ``--json`` writes the same rows. Needs a GPU with numba-cuda (``pip install ".[cuda]"``);
on a machine without one it stops with the backend's message (exit 2).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from benchmarks.divider_floor import cpu_model  # noqa: E402
from pysphysics.assemble import build  # noqa: E402
from pysphysics.io.casefile import load_case  # noqa: E402

CASE = REPO / "cases" / "dambreak_3d.toml"
SPHERIC = REPO / "cases" / "spheric_test2.toml"
SPHERIC_DEPTH = 0.55  # m: the reservoir's water depth


def count(dx: float) -> int:
    """Particles of the 3D dam break at spacing ``dx`` (built on the cpu)."""
    return build(load_case(CASE, [f"resolution.dx={dx!r}", "run.backend=cpu"])).particles.n


def spacing_for(target: float) -> float:
    """The dx that gives about ``target`` particles: n = a + b/dx^2 + c/dx^3 fitted to three
    coarse builds (fluid volume and wall area), solved for dx."""
    probes = np.array([0.08, 0.06, 0.045])
    counts = np.array([count(dx) for dx in probes], dtype=float)
    basis = np.stack([np.ones_like(probes), probes**-2.0, probes**-3.0], axis=1)
    a, b, c = np.linalg.solve(basis, counts)
    lo, hi = 1e-4, 0.2  # n(dx) decreases: bisection on log dx
    for _ in range(60):
        mid = np.sqrt(lo * hi)
        if a + b / mid**2 + c / mid**3 > target:
            lo = mid
        else:
            hi = mid
    return float(np.sqrt(lo * hi))


def rate(dx: float, backend: str, precision: str, warmup: int, steps: int) -> dict:
    """Particle-steps per second of one configuration (after ``warmup`` steps)."""
    sets = [f"resolution.dx={dx!r}", f"run.backend={backend}", f"physics.precision={precision}",
            "guards.on_escape=drop"]
    t0 = time.perf_counter()
    setup = build(load_case(CASE, sets))
    built = time.perf_counter() - t0
    sim = setup.simulation
    t0 = time.perf_counter()
    for _ in range(warmup):
        sim.advance(10.0)
    warm = time.perf_counter() - t0
    t0 = time.perf_counter()
    for _ in range(steps):
        sim.advance(10.0)
    wall = time.perf_counter() - t0
    n = sim.particles.n
    return {"backend": backend, "precision": precision, "particles": n, "dx": dx,
            "steps": steps, "wall_s": wall, "particle_steps_per_s": n * steps / wall,
            "build_s": built, "warmup_s": warm, "device": setup.derived.get("device", "")}


def spheric_run() -> dict:
    """SPHERIC Benchmark 2 at 45 particles per depth to t = 2 s on the GPU (float32)."""
    from pysphysics.runner import run_case

    dx = SPHERIC_DEPTH / 45
    case = load_case(SPHERIC, [f"resolution.dx={dx!r}", "run.backend=cuda",
                               "physics.precision=float32", "case.end_time=2.0"])
    out = REPO / "runs" / "gpu_spheric45"
    t0 = time.perf_counter()
    summary = run_case(case, out=out, overwrite=True)
    return {"case": "spheric_test2, 45 per depth", "dx": dx, "particles": summary.particles,
            "steps": summary.steps, "wall_s": time.perf_counter() - t0,
            "outcome": summary.outcome, "run_dir": str(out)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", nargs="*", type=float, default=[0.1, 1.0, 4.0],
                    help="millions of particles")
    ap.add_argument("--precisions", nargs="*", default=["float32", "float64"])
    ap.add_argument("--warmup", type=int, default=5)
    ap.add_argument("--steps", type=int, default=40)
    ap.add_argument("--cpu-max", type=float, default=1.0,
                    help="run the CPU backend up to this many millions of particles")
    ap.add_argument("--spheric", action="store_true")
    ap.add_argument("--json", type=Path)
    a = ap.parse_args(argv)

    from pysphysics.backends import backend_problem
    from pysphysics.jit import set_threads

    problem = backend_problem("cuda")
    if problem:
        print(f"error: {problem}", file=sys.stderr)
        return 2
    threads = set_threads(None)
    print(f"CPU: {cpu_model()}, {os.cpu_count()} logical cores, {threads} numba threads")
    rows = []
    for size in a.sizes:
        dx = spacing_for(size * 1e6)
        for precision in a.precisions:
            backends = ["cuda"] + (["cpu"] if size <= a.cpu_max else [])
            for backend in backends:
                row = rate(dx, backend, precision, a.warmup, a.steps)
                rows.append(row)
                print(f"{backend:4s} {precision:7s} n={row['particles']:9d} "
                      f"{row['particle_steps_per_s']:10.3e} particle-steps/s "
                      f"({row['steps']} steps in {row['wall_s']:.2f} s; "
                      f"warm-up {row['warmup_s']:.1f} s)"
                      + (f"  device: {row['device']}" if row["device"] else ""), flush=True)
            gpu = [r for r in rows if r["dx"] == dx and r["precision"] == precision]
            if len(gpu) == 2:
                ratio = gpu[0]["particle_steps_per_s"] / gpu[1]["particle_steps_per_s"]
                print(f"     ratio cuda/cpu {ratio:.1f}x")
    result = {"cpu": cpu_model(), "threads": threads, "rows": rows}
    if a.spheric:
        result["spheric"] = spheric_run()
        s = result["spheric"]
        print(f"SPHERIC 2 at 45 per depth: {s['particles']} particles, {s['steps']} steps to t = 2 s "
              f"in {s['wall_s']:.0f} s ({s['outcome']})")
    if a.json:
        a.json.write_text(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

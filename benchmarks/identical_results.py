"""Bit-for-bit: every shipped case and every method choice, run short, against a recorded baseline.

    python benchmarks/identical_results.py record DIR     # on the revision before a change
    python benchmarks/identical_results.py compare DIR    # on the revision after it

A refactoring that must leave every result unchanged (the redesign of issue 20, say) is checked
with this: each variant runs through the command line (``pysphysics run``, so the script does not
depend on the internals it checks) for a few dozen steps, and its final checkpoint, the full
float64 state (positions, velocities, densities, masses, ids, integrator state) and the last VTU
frame's bytes, is stored by ``record`` and compared exactly by ``compare``. Variants: every case
in ``cases/`` at its own resolution, and the 2D dam break at dx = 0.05 m with each kernel,
viscosity, density diffusion, filter, integrator, wall model and precision in turn.

``--only SUBSTRING`` runs the variants whose name contains it; ``--threads N`` (default 1: a
parallel reduction's order, and so its rounding, may depend on the threads).

Record and compare in the same numba cache state: a parallel function loaded from numba's disk
cache can round differently from the same function freshly compiled (seen here on the pair loop:
a warm second run of the dam break took 138 steps instead of 139, at HEAD as after a change). So
run both with an empty ``NUMBA_CACHE_DIR`` and the full variant list in its order (each
specialisation is then compiled fresh on its first variant and loaded by the later ones, the same
way both times), or both on a fully warm cache.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]

COARSE = ["resolution.dx=0.05", "output.interval=0.01"]

VARIANTS = {
    "case dambreak_2d": ("dambreak_2d.toml", "0.02", []),
    "case dambreak_3d": ("dambreak_3d.toml", "0.006", []),
    "case still_water_2d": ("still_water_2d.toml", "0.02", []),
    "case wavetank_piston": ("wavetank_piston.toml", "0.04", []),
    "case wavetank_flap": ("wavetank_flap.toml", "0.04", []),
    "case spheric_test2": ("spheric_test2.toml", "0.004", []),
    "case spheric_test2_2d": ("spheric_test2_2d.toml", "0.03", []),
    "kernel cubic_spline": ("dambreak_2d.toml", "0.05", COARSE + ["physics.kernel=cubic_spline"]),
    "kernel quintic_spline": ("dambreak_2d.toml", "0.05",
                              COARSE + ["physics.kernel=quintic_spline"]),
    "viscosity laminar": ("dambreak_2d.toml", "0.05", COARSE + ["physics.viscosity=laminar"]),
    "viscosity laminar_sps": ("dambreak_2d.toml", "0.05",
                              COARSE + ["physics.viscosity=laminar_sps"]),
    "viscosity none": ("dambreak_2d.toml", "0.05", COARSE + ["physics.viscosity=none"]),
    "diffusion molteni_colagrossi": ("dambreak_2d.toml", "0.05",
                                     COARSE + ["physics.density_diffusion=molteni_colagrossi"]),
    "diffusion none": ("dambreak_2d.toml", "0.05", COARSE + ["physics.density_diffusion=none"]),
    "filter shepard": ("dambreak_2d.toml", "0.05", COARSE + ["physics.density_filter=shepard"]),
    "filter mls": ("dambreak_2d.toml", "0.05", COARSE + ["physics.density_filter=mls"]),
    "integrator leapfrog": ("dambreak_2d.toml", "0.05", COARSE + ["time.integrator=leapfrog"]),
    "integrator verlet": ("dambreak_2d.toml", "0.05", COARSE + ["time.integrator=verlet"]),
    "integrator predictor_corrector": ("dambreak_2d.toml", "0.05",
                                       COARSE + ["time.integrator=predictor_corrector"]),
    "walls mdbc": ("dambreak_2d.toml", "0.05", COARSE + ["boundaries.model=mdbc"]),
    "precision float32": ("dambreak_2d.toml", "0.05", COARSE + ["physics.precision=float32"]),
    "3D mdbc leapfrog": ("dambreak_3d.toml", "0.03",
                         ["resolution.dx=0.08", "boundaries.model=mdbc",
                          "time.integrator=leapfrog"]),
}


def run_variant(name: str, threads: int, work: Path) -> dict:
    case, end, sets = VARIANTS[name]
    out = work / name.replace(" ", "_")
    cmd = [sys.executable, "-m", "pysphysics.cli", "run", str(REPO / "cases" / case), "--out",
           str(out), "--end-time", end, "--threads", str(threads)]
    for s in sets:
        cmd += ["--set", s]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=REPO)
    if proc.returncode != 0:
        raise SystemExit(f"{name}: exit {proc.returncode}\n{proc.stderr[-2000:]}")
    with np.load(out / "checkpoint.npz") as data:
        arrays = {k: data[k].copy() for k in data.files if k != "__meta__"}
        meta = json.loads(bytes(data["__meta__"]).decode())
    frames = sorted((out / "particles").glob("particles_*.vtu"))
    return {"arrays": arrays, "step": meta["step"], "time": meta["time"],
            "integrator_state": meta.get("integrator_state"),
            "last_frame": np.frombuffer(frames[-1].read_bytes(), dtype=np.uint8),
            "seconds": time.perf_counter() - t0}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("mode", choices=["record", "compare"])
    p.add_argument("dir", type=Path, help="where the baseline is recorded / read")
    p.add_argument("--only", default="", help="run the variants whose name contains this")
    p.add_argument("--threads", type=int, default=1)
    args = p.parse_args(argv)
    names = [n for n in VARIANTS if args.only in n]
    args.dir.mkdir(parents=True, exist_ok=True)
    failed = 0
    with tempfile.TemporaryDirectory() as tmp:
        for name in names:
            r = run_variant(name, args.threads, Path(tmp))
            stem = args.dir / name.replace(" ", "_")
            if args.mode == "record":
                np.savez(f"{stem}.npz", last_frame=r["last_frame"],
                         **{f"state_{k}": v for k, v in r["arrays"].items()})
                Path(f"{stem}.json").write_text(json.dumps(
                    {"step": r["step"], "time": r["time"],
                     "integrator_state": r["integrator_state"]}, default=float))
                print(f"recorded  {name:34s} {r['step']:6d} steps, {r['seconds']:6.1f} s")
                continue
            with np.load(f"{stem}.npz") as base:
                meta = json.loads(Path(f"{stem}.json").read_text())
                diffs = []
                if r["step"] != meta["step"] or r["time"] != meta["time"]:
                    diffs.append(f"step/time {r['step']}/{r['time']!r} vs "
                                 f"{meta['step']}/{meta['time']!r}")
                keys = {k[len("state_"):] for k in base.files if k.startswith("state_")}
                if keys != set(r["arrays"]):
                    diffs.append(f"state arrays {sorted(r['arrays'])} vs {sorted(keys)}")
                for k in sorted(keys & set(r["arrays"])):
                    a, b = r["arrays"][k], base[f"state_{k}"]
                    if a.shape != b.shape or a.dtype != b.dtype or not np.array_equal(a, b):
                        worst = (np.max(np.abs(a.astype(float) - b.astype(float)))
                                 if a.shape == b.shape else "shape")
                        diffs.append(f"{k} differs (max |diff| {worst})")
                if json.dumps(r["integrator_state"], default=float) != json.dumps(
                        meta["integrator_state"], default=float):
                    diffs.append("integrator state differs")
                if not np.array_equal(r["last_frame"], base["last_frame"]):
                    diffs.append("last VTU frame's bytes differ")
            verdict = "identical" if not diffs else "DIFFERENT: " + "; ".join(diffs)
            failed += bool(diffs)
            print(f"{name:34s} {r['step']:6d} steps, {r['seconds']:6.1f} s  {verdict}")
    if args.mode == "compare":
        print(f"{len(names) - failed} of {len(names)} variants bit-identical")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())

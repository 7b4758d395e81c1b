"""The first impact of the 2D dam break (cases/dambreak_2d_lobovsky.toml) over resolutions, sound
speeds, wall models and viscosity (Molteni-Colagrossi diffusion, delta = 0.1, in every row; the
peer's rows are WCSPH and EDAC): wall-sensor peaks against the peer's reference runs, with the
wall time of each run (docs/spheric.md, "The impact pressure").

    python benchmarks/impact_study.py [--out runs/impact_study] [--only NAME ...] [--threads 1]

Each variant is the case with ``--set`` overrides; a variant whose run directory already holds a
finished run (summary.json with outcome "done") is not run again. The table (markdown) goes to
stdout and ``OUT/impact_study.md``; every run's figures to its ``impact.json``.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
CASE = REPO / "cases" / "dambreak_2d_lobovsky.toml"

#: name -> overrides of the case (40 particles per depth, c0 = 20 sqrt(gH), mDBC, alpha = 0.01,
#: no artificial viscosity on the walls); "friction" rows put it back on the walls (wall_factor 1,
#: the default of [physics.artificial])
VARIANTS = {
    "base": [],
    "c0_10": ["fluid.c0_coefficient=10.0"],
    "c0_40": ["fluid.c0_coefficient=40.0"],
    "c0_80": ["fluid.c0_coefficient=80.0"],
    "dx_80": ["resolution.dx=0.0075"],
    # the kernel's reach (the case: h = 2 dx, as the peer)
    "h_1.7": ["resolution.h_factor=1.7"],
    "h_2.5": ["resolution.h_factor=2.5"],
    "dynamic": ['boundaries.model="dynamic"'],
    # frames at the peer's output spacing, 0.01 sqrt(H/g): the sensors read the peer's way too
    "peer_frames": ["output.interval=0.002473"],
    "alpha_0.02": ["physics.artificial.alpha=0.02"],
    "friction": ["physics.artificial.wall_factor=1.0"],
    "friction_c0_10": ["physics.artificial.wall_factor=1.0", "fluid.c0_coefficient=10.0"],
    "friction_c0_40": ["physics.artificial.wall_factor=1.0", "fluid.c0_coefficient=40.0"],
    # Monaghan's quadratic term: acts where pairs close fast (impacts), ~nothing in waves
    "friction_beta_0.5": ["physics.artificial.wall_factor=1.0", "physics.artificial.beta=0.5"],
    "friction_beta_1": ["physics.artificial.wall_factor=1.0", "physics.artificial.beta=1.0"],
    "friction_alpha_0.05": ["physics.artificial.wall_factor=1.0", "physics.artificial.alpha=0.05"],
}


def run_case(case: Path, run_dir: Path, sets: list[str], threads: int, label: str) -> Path:
    """``pysphysics run case`` with the ``--set`` overrides ``sets`` into ``run_dir``, unless it
    already holds a finished run (summary.json with outcome "done"); returns ``run_dir``. The
    studies' one way to run a variant (this one's and ``spheric_analog_study.py``'s)."""
    summary = run_dir / "summary.json"
    if summary.exists() and json.loads(summary.read_text()).get("outcome") == "done":
        return run_dir
    cmd = [sys.executable, "-m", "pysphysics.cli", "run", str(case), "--out", str(run_dir),
           "--overwrite", "--threads", str(threads)]
    for s in sets:
        cmd += ["--set", s]
    print(f"running {label}: {' '.join(sets) or '(the case)'}", file=sys.stderr, flush=True)
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    return run_dir


def run_variant(name: str, sets: list[str], out: Path, threads: int) -> Path:
    return run_case(CASE, out / name, sets, threads, name)


def table(rows: list[tuple[str, dict, dict]]) -> str:
    from pysphysics.post.validate_impact import peer_reference

    sensors = list(rows[0][1]["sensors"]) if rows else []
    head = ("| variant | H/dx | c0 / sqrt(gH) | walls | alpha, beta, wall_factor | wall time (s) | "
            + " | ".join(f"{s} peak raw / 1 ms / peer spacing" for s in sensors) + " |")
    lines = [head, "|" + "---|" * (6 + len(sensors))]
    for name, r, summary in rows:
        cells = " | ".join(f"{v['peak']:.2f} / {v['peak_window']:.2f} / {v['peak_peer_spacing']:.2f}"
                           + (f" (peer's reading {v['peak_peer_reading']:.2f})"
                              if "peak_peer_reading" in v else "")
                           for v in r["sensors"].values())
        av = r["artificial"]
        visc = f"{av.get('alpha', 0):g}, {av.get('beta', 0):g}, {av.get('wall_factor', 1):g}"
        lines.append(f"| {name} | {r['particles_per_depth']:.0f} | {r['c0_coefficient']:g} | "
                     f"{r['boundary']} | {visc} | {summary['wall_time']:.0f} | {cells} |")
    for peer in peer_reference():
        cells = " | ".join(f"{peer[f'P{k}_peak1_p_over_rhogH']:.2f}" for k in range(1, len(sensors) + 1))
        lines.append(f"| TrixiParticles {peer['scheme']} | {peer['H_over_dx']:.0f} | "
                     f"{peer['c0_m_s'] / (9.81 * 0.6) ** 0.5:.0f} | pressure extrapolation | "
                     f"0.02, 0, 0 | | {cells} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=REPO / "runs" / "impact_study")
    ap.add_argument("--only", nargs="*", choices=sorted(VARIANTS), default=None)
    ap.add_argument("--threads", type=int, default=1)
    a = ap.parse_args(argv)
    from pysphysics.post.validate_impact import compare

    names = a.only or list(VARIANTS)
    rows = []
    for name in names:
        run_dir = run_variant(name, VARIANTS[name], a.out, a.threads)
        r = compare(run_dir)
        (run_dir / "impact.json").write_text(json.dumps(r, indent=2) + "\n")
        rows.append((name, r, json.loads((run_dir / "summary.json").read_text())))
    text = table(rows)
    a.out.mkdir(parents=True, exist_ok=True)
    (a.out / "impact_study.md").write_text(text + "\n")
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

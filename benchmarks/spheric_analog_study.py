"""The first 0.5 s of SPHERIC Benchmark 2 on its centre plane (cases/spheric_test2_2d.toml) over
resolutions and model choices: arrivals at H3, H2 and P1 (raw / with the time origin from H4's
draw-down), the P1 peak (raw / 2 ms average) and the face 3 mm above the bed, the H4 lag, and the
wall time of each run (docs/spheric.md, "Is it the resolution?").

    python benchmarks/spheric_analog_study.py [--out runs/spheric_analog] [--only NAME ...]
        [--depths 18 30 45 90] [--threads 1]

Each variant is the case with ``--set`` overrides, run at ``0.55 / N`` m for each N of
``--depths`` (particles per depth) into ``OUT/<variant>_<N>``; a run directory that already holds
a finished run (summary.json with outcome "done") is not run again. The table (markdown) goes to
stdout and ``OUT/spheric_analog.md``; every run's figures
(:func:`pysphysics.post.validate_spheric.compare` over 0-0.5 s) to its ``spheric.json``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from impact_study import run_case  # noqa: E402  (run a variant unless it has finished)

REPO = Path(__file__).resolve().parents[1]
CASE = REPO / "cases" / "spheric_test2_2d.toml"
DEPTH = 0.55  # m
T_END = 0.5  # s, the case's end: the first impact on the box's front face

_WAVE_PHYSICS = ["physics.viscosity=laminar", "physics.density_diffusion=antuono",
                 "resolution.h_factor=2.5"]
#: name -> overrides of the case (mDBC, alpha = 0.05 between fluid particles and none on the
#: walls, Fourtakas diffusion, h = 1.7 dx, c0 = 10 sqrt(gH), leapfrog)
VARIANTS = {
    "base": [],
    "h_2.0": ["resolution.h_factor=2.0"],
    "h_2.5": ["resolution.h_factor=2.5"],
    "antuono": ["physics.density_diffusion=antuono"],
    "laminar": ["physics.viscosity=laminar"],
    "alpha_0.02": ["physics.artificial.alpha=0.02"],
    # the wave cases' choices (docs/waves.md, "The wave cases' physics now")
    "wave_physics": _WAVE_PHYSICS,
    "wave_physics_c0_15": _WAVE_PHYSICS + ["fluid.c0_coefficient=15.0"],
    # the time step: the case's Courant number 0.2 (DualSPHysics' default) against larger ones
    # (docs/spheric.md, "The time step")
    "cfl_0.3": ["time.cfl=0.3"],
    "cfl_0.4": ["time.cfl=0.4"],
    "cfl_0.5": ["time.cfl=0.5"],
}


def run_variant(name: str, sets: list[str], depth_particles: int, out: Path,
                threads: int) -> Path:
    return run_case(CASE, out / f"{name}_{depth_particles}",
                    [f"resolution.dx={DEPTH / depth_particles:.7g}", *sets], threads,
                    f"{name} at {depth_particles} per depth")


def row(name: str, depth_particles: int, r: dict, summary: dict) -> str:
    """One table row from :func:`compare`'s figures and the run's summary."""
    def arrival(fig, key="simulation"):
        shifted = fig.get(f"{key}_origin_from_H4")
        return f"{fig[key]:.3f} / {shifted:.3f}" if shifted is not None else f"{fig[key]:.3f}"

    a, p1, low = r["arrival"], r["P1"], r.get("P1_low")
    lag = r["lag_H4"]["lag_s"] * 1e3 if "lag_H4" in r else float("nan")
    low_cell = (f"{low['peak_simulation'] / 1e3:.1f} / {low['peak_simulation_2ms'] / 1e3:.1f}"
                if low else "")
    return (f"| {name} | {depth_particles} | {summary['particles']} | {summary['wall_time']:.0f} | "
            f"{arrival(a['H3'])} | {arrival(a['H2'])} | {arrival(p1, 'arrival_simulation')} | "
            f"{lag:.1f} | {p1['peak_simulation'] / 1e3:.1f} / {p1['peak_simulation_2ms'] / 1e3:.1f}"
            f" | {low_cell} |")


HEADER = ("| variant | particles per depth | particles | wall time (s) | H3 (exp. 0.194 s) | "
          "H2 (0.358 s) | P1 impact (0.394 s) | H4 lag (ms) | P1 peak raw / 2 ms (kPa; "
          "exp. 11.24 / 10.94) | 3 mm above the bed (kPa) |\n" + "|---" * 10 + "|")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=REPO / "runs" / "spheric_analog")
    ap.add_argument("--only", nargs="*", choices=sorted(VARIANTS), default=None)
    ap.add_argument("--depths", nargs="*", type=int, default=[18, 30, 45, 90],
                    help="particles per 0.55 m depth")
    ap.add_argument("--threads", type=int, default=1)
    a = ap.parse_args(argv)
    from pysphysics.post.validate_spheric import compare

    lines = [HEADER]
    for name in a.only or list(VARIANTS):
        for n in a.depths:
            run_dir = run_variant(name, VARIANTS[name], n, a.out, a.threads)
            r = compare(run_dir, T_END)
            (run_dir / "spheric.json").write_text(json.dumps(r, indent=2) + "\n")
            lines.append(row(name, n, r, json.loads((run_dir / "summary.json").read_text())))
    text = "\n".join(lines)
    a.out.mkdir(parents=True, exist_ok=True)
    (a.out / "spheric_analog.md").write_text(text + "\n")
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

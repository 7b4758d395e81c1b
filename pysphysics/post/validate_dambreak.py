"""Validate the 2D dam break against Martin & Moyce (1952): run, compare the surge front, plot.

    python -m pysphysics.post.validate_dambreak --out runs/validation --plot docs/img/dambreak_front.png

Runs ``cases/dambreak_2d.toml`` (column a x 2a; or ``--case cases/dambreak_3d.toml``, whose
front is taken on the centre plane, the middle half of the width) at the case's dx (a/50 by default) to its end time
(the front has passed Z = 4 by then), writing frames every 0.01 s (T = 0.044 in Martin & Moyce units), then compares
the front (largest x of the fluid particles) with Table 2 over T <= 3 with one fitted time shift.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ..io.casefile import load_case
from ..rundir import write_json
from ..runner import run_case
from .martin_moyce import compare_front, front_series_from_run, plot_front_comparison

DEFAULT_CASE = Path(__file__).resolve().parents[2] / "cases" / "dambreak_2d.toml"


def validate(case_path=DEFAULT_CASE, out="runs/validation_dambreak_2d", overrides=(), end_time=None,
             interval=0.01, threads=None, plot=None):
    """Run the case and return ``{"mean": FrontComparison, "max": FrontComparison}`` (the shift
    fitted to the mean and to the largest relative error)."""
    case = load_case(case_path, [f"output.interval={interval}", *overrides])
    summary = run_case(case, out=out, threads=threads, end_time=end_time)
    band = None
    if case.case.dimensions == 3:  # the centre plane: the middle half of the tank's width
        w = case.dambreak.tank_width
        band = (0.25 * w, 0.75 * w)
    t, x = front_series_from_run(summary.run_dir, y_band=band)
    a = case.dambreak.column_width
    n2 = case.dambreak.column_height / a
    results = {fit: compare_front(t, x, a=a, n2=n2, g=case.fluid.gravity, fit=fit)
               for fit in ("mean", "max")}
    report = {fit: r.as_dict() for fit, r in results.items()}
    report["run"] = {"dx": case.resolution.dx, "particles": summary.particles,
                     "steps": summary.steps, "wall_time_s": summary.wall_time,
                     "particle_steps_per_s": summary.particle_steps_per_second}
    write_json(Path(summary.run_dir) / "front_validation.json", report)
    if plot:
        Path(plot).parent.mkdir(parents=True, exist_ok=True)
        plot_front_comparison(results["mean"], plot,
                              title=f"{case.case.dimensions}D dam break, dx = a/"
                                    f"{round(a / case.resolution.dx)}")
    return results, summary


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--case", default=str(DEFAULT_CASE))
    p.add_argument("--out", default="runs/validation_dambreak_2d")
    p.add_argument("--plot", default=None, help="PNG of simulation vs experiment")
    p.add_argument("--threads", type=int)
    p.add_argument("--set", dest="overrides", action="append", default=[])
    args = p.parse_args(argv)
    results, summary = validate(args.case, args.out, args.overrides, threads=args.threads,
                                plot=args.plot)
    for fit, r in results.items():
        print(f"shift fitted to the {fit} error: {r.summary()}")
    print(summary.text())


if __name__ == "__main__":
    main()

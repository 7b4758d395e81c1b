"""Floating bodies in still water against Archimedes: the draft at which each floats.

The case is ``cases/floating_box_2d.toml`` with a second body: a box (0.2 x 0.1 m) and a cylinder
(0.16 m across) of half the water's density, released 2 cm above their floating positions. They heave,
radiate waves (which the tank's walls send back) and settle about their equilibrium; the draft is
the still-water level (the mean of the surface gauges) less the body's lowest point, both averaged
over the second half of the run, and is compared with Archimedes' M / rho0 = the displaced area
(:func:`pysphysics.assemble.archimedes_draft`). The heave's range over that window is reported
beside it.

Run it with ``python -m pysphysics.post.validate_floating`` or the slow test
``tests/test_validation_floating.py``; the result goes to ``<run>/floating_validation.json``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from ..io.gauges import BODIES_FILE, SURFACE_FILE, read_gauges

CASE = Path(__file__).resolve().parents[2] / "cases" / "floating_box_2d.toml"
#: the box of the case and a cylinder beside it, both half the water's density
TWO_BODIES = ["floating.shapes=\"box cylinder\"", "floating.centre_x=[0.6, 1.4]",
              "floating.centre_z=[0.42, 0.42]", "floating.size_x=[0.2, 0.16]",
              "floating.size_z=[0.1, 0.16]", "floating.density=[500.0, 500.0]",
              "floating.free=\"xzr xzr\"", "gauges.surface_x=[0.2, 1.0, 1.8]"]


#: the 3D check: a box 0.2 x 0.2 x 0.1 m and a sphere 0.12 m across, half the water's density,
#: released 1 cm high in a 1 x 0.6 m tank of water 0.3 m deep, dx = 0.02 m (the still-water case
#: turned 3D)
STILL_3D = CASE.parent / "still_water_2d.toml"
THREE_D = ["case.dimensions=3", "still_water.tank_length=1.0", "still_water.tank_width=0.6",
           "still_water.tank_height=0.5", "still_water.water_depth=0.3", "resolution.dx=0.02",
           "fluid.c0_coefficient=10.0", "physics.density_diffusion=fourtakas",
           "physics.artificial.alpha=0.01", "physics.artificial.wall_factor=0.0",
           "boundaries.model=mdbc", "floating.shapes=\"box sphere\"",
           "floating.centre_x=[0.3, 0.7]", "floating.centre_y=[0.3, 0.3]",
           "floating.centre_z=[0.31, 0.31]", "floating.size_x=[0.2, 0.12]",
           "floating.size_y=[0.2, 0.12]", "floating.size_z=[0.1, 0.12]",
           "floating.density=[500.0, 500.0]", "gauges.surface_x=[0.1, 0.5, 0.9]",
           "gauges.surface_y=[0.1, 0.5, 0.1]", "gauges.interval=0.01", "output.interval=0.1"]


def max_rotation(record, number: int, keep) -> float:
    """The largest rotation (deg) of body ``number`` over the samples ``keep``: |theta| in 2D,
    the rotation vector's length in 3D."""
    tag = f"body{number}"
    if f"{tag} theta [deg]" in record.columns:
        return float(np.abs(record[f"{tag} theta [deg]"][keep]).max())
    vec = np.array([record[f"{tag} rotation {a} [deg]"][keep] for a in "xyz"])
    return float(np.sqrt((vec**2).sum(axis=0)).max())


def analyse(run_dir, setup, start: float) -> list[dict]:
    """Each body's measured draft from ``start`` on against Archimedes'."""
    from ..assemble import archimedes_draft

    bodies = read_gauges(Path(run_dir) / "gauges" / BODIES_FILE)
    surface = read_gauges(Path(run_dir) / "gauges" / SURFACE_FILE)
    level = float(np.mean([col[surface.time >= start] for col in surface.columns.values()]))
    keep = bodies.time >= start
    out = []
    for k, (shape, body) in enumerate(zip(setup.body_shapes, setup.bodies.bodies)):
        z = bodies[f"body{k + 1} z [m]"][keep]
        half = 0.5 * shape.size[-1]
        draft = level - (z.mean() - half)
        expected = archimedes_draft(shape, body.mass, setup.case.fluid.rho0)
        out.append({"body": body.name, "draft": float(draft), "archimedes": float(expected),
                    "relative_error": float(draft / expected - 1.0),
                    "heave_range_mm": float(1000 * (z.max() - z.min())),
                    "max_roll_deg": max_rotation(bodies, k + 1, keep),
                    "still_level": level})
    return out


def run_validation(out, overrides=(), end_time: float = 3.0, threads=None,
                   dim: int = 2) -> dict:
    """Run the two bodies (2D, or the 3D box and sphere of ``THREE_D``) to ``end_time`` and
    compare their drafts over its second half."""
    from ..assemble import build
    from ..io.casefile import load_case
    from ..runner import run_case

    if dim == 2:
        case = load_case(CASE, TWO_BODIES + list(overrides))
    else:
        case = load_case(STILL_3D, THREE_D + ["case.name=floating_3d"] + list(overrides))
    summary = run_case(case, out=out, end_time=end_time, threads=threads, overwrite=True)
    result = {"bodies": analyse(out, build(case), 0.5 * end_time), "dx": case.resolution.dx,
              "end_time": end_time, "wall_time_s": summary.wall_time,
              "particles": summary.particles}
    (Path(out) / "floating_validation.json").write_text(json.dumps(result, indent=2) + "\n")
    return result


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default="runs/floating_validation")
    ap.add_argument("--end-time", type=float, default=3.0)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--dim", type=int, choices=(2, 3), default=2)
    a = ap.parse_args(argv)
    r = run_validation(a.out, a.set, a.end_time, a.threads, a.dim)
    for b in r["bodies"]:
        print(f"{b['body']}: draft {b['draft']:.4f} m, Archimedes {b['archimedes']:.4f} m "
              f"({100 * b['relative_error']:+.2f} %), heave range {b['heave_range_mm']:.1f} mm "
              f"over t = {0.5 * r['end_time']:g} .. {r['end_time']:g} s (dx = {r['dx']:g} m)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

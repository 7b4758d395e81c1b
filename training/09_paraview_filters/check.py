"""Exercise 09 check: what the SPH filters gave you in ParaView, against pysphysics and physics.

    python training/09_paraview_filters/check.py runs/ex09_dambreak            # the full exercise
    python training/09_paraview_filters/check.py runs/ex09_quick --quick       # the shortened form

It reads the three tables you saved from ParaView with File -> Save Data (CSV), by default in
RUNDIR/paraview/ (README, steps 2-4; training/09_paraview_filters/export.py writes the same files
from pvpython):
  probe_line.csv   SPH Probe Line, x = 0.5 m from the bed to z = 2.2 m, at t = 0 s
  surface.csv      SPH Free Surface at t = 0.4 s
  integrals.csv    SPH Integrate: volume in the box (0, 0)-(4, 4), force on the wall (4, 0)-(4, 4)
A missing table, or one without the columns of its filter, is unusable input (exit 2).

Checks (full: dx = a/50; quick: dx = a/10), measured values from the runs made while writing it:
  * each table is its filter's output on this run: the same numbers as the command-line
    implementation (pysphysics.post: sample_frame, free_surface, fluid_volume and wall_force) on
    the same frames and points, to the 5 significant digits ParaView's CSV writer keeps
    (relative 1e-4; measured 2e-5). A table saved at another time fails here;
  * probe line: the pressure is hydrostatic, rho0 g (2a - z), within 1 % of rho0 g 2a for
    2h <= z <= 2a - 2h (measured 0.44 % at a/50, 0.33 % at a/10);
  * free surface at t = 0.4 s: the area under it is the water's, a x 2a = 2 m^2, within 5 %
    (quick 15 %): mass conservation seen from the surface alone (measured +2.4 % at a/50, the
    tongue lifted ~1 dx off the bed by the dynamic wall particles counts as water);
  * integrate: one row per frame; the mass rho0 a 2a in every row; the volume sum m/rho within 1 %
    of 2 m^2 (weak compressibility; measured -0.49 % at t = 0); F_n on the right wall exactly 0
    while the surge front is farther than 1.5 dx + 2h from the wall, positive on average after it
    arrives (measured 8.3 kN/m mean at a/50).
"""

from __future__ import annotations

import csv
import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np
from checklib import Checker, InputError, check_hydrostatic_line, one_run, parser, pct, run_main

HOW = {"probe_line": "SPH Probe Line (0.5, 0, 0) -> (0.5, 0, 2.2), 111 points, at t = 0 s",
       "surface": "SPH Free Surface at t = 0.4 s",
       "integrals": "SPH Integrate, Volume box (0, 0, 0)-(4, 0, 4), Force on (4, 0, 0) + (0, 0, 4)"}
LINE_TIME, SURFACE_TIME = 0.0, 0.4
DIGITS = 1e-4  # relative: the CSV writer's 5 significant digits
AREA_TOL = {False: 0.05, True: 0.15}


def read_table(path: Path, what: str, need) -> dict:
    """A CSV of ParaView's writer as {column: float array}; InputError if unusable."""
    if not path.is_file():
        raise InputError(f"{path} does not exist: in ParaView, {HOW[what]}, then File -> Save Data "
                         f"as {path} (README, steps 2-4)")
    try:
        with open(path, newline="", encoding="utf-8") as f:
            rows = list(csv.reader(f))
        header, body = rows[0], [r for r in rows[1:] if r]
        data = np.array([[float(v) for v in r] for r in body], dtype=float).reshape(-1, len(header))
    except (OSError, UnicodeDecodeError, IndexError, ValueError) as e:
        raise InputError(f"{path} is not a CSV table of numbers saved by ParaView: {e}") from None
    table = {name: data[:, k] for k, name in enumerate(header)}
    missing = [n for n in need if not any(c == n or c.startswith(n) for c in table)]
    if missing or not len(data):
        raise InputError(f"{path} has no {', '.join(missing) or 'rows'}: it is not the output of "
                         f"{HOW[what]} (columns: {', '.join(header)})")
    return table


def column(table, prefix):
    return next(v for k, v in table.items() if k == prefix or k.startswith(prefix))


def close(got, ref, atol):
    """Largest |got - ref| / (|ref| DIGITS + atol) over the finite values, and whether the NaNs
    (no fluid) are in the same places."""
    same_nan = bool(np.array_equal(np.isnan(got), np.isnan(ref)))
    ok = np.isfinite(ref) & np.isfinite(got)
    worst = float(np.max(np.abs(got[ok] - ref[ok]) / (np.abs(ref[ok]) * DIGITS + atol), initial=0.0))
    return worst, same_nan


def frame_near(run, t):
    k = int(np.argmin(np.abs(run.times - t)))
    return k, run.frame(k)


def main(argv=None) -> int:
    p = parser(__doc__.splitlines()[0])
    p.add_argument("--tables", type=Path, metavar="DIR",
                   help="folder of probe_line.csv, surface.csv, integrals.csv (default RUNDIR/paraview)")
    args = p.parse_args(argv)
    run_dir, case, _ = one_run(args.run_dirs, "dambreak")
    if case.case.dimensions != 2:
        raise InputError(f"{run_dir} is a 3D run; this exercise uses the 2D dam break")
    folder = args.tables or run_dir / "paraview"
    line = read_table(folder / "probe_line.csv", "probe_line", ["Points:0", "Points:2", "Pressure",
                                                                "fluid_fraction"])
    surf = read_table(folder / "surface.csv", "surface", ["Points:0", "Points:2"])
    ig = read_table(folder / "integrals.csv", "integrals", ["time [s]", "volume", "mass", "F_n"])

    from pysphysics.post.integrals import Box, Segment, fluid_volume, wall_force
    from pysphysics.post.rundata import open_run
    from pysphysics.post.sample import points_probe, sample_frame
    from pysphysics.post.surface import free_surface

    run = open_run(run_dir)
    db, dx, g, rho0, h = case.dambreak, run.dx, run.gravity, run.rho0, run.h
    a, H = db.column_width, db.column_height
    wall_x = round(db.tank_length / dx) * dx  # the generator snaps the tank to the lattice
    chk = Checker(f"Exercise 09: SPH filters in ParaView on {run_dir}", args.quick)
    chk.info(f"a = {a:g} m, 2a = {H:g} m, dx = {dx:g} m = a/{a / dx:.0f}, h = {h:g} m; "
             f"{len(run.index)} frames to t = {run.times[-1]:g} s; tables from {folder}")

    # ---- SPH Probe Line at t = 0
    x, z, p_line, phi = line["Points:0"], line["Points:2"], line["Pressure"], line["fluid_fraction"]
    if np.ptp(x) > 1e-6 or not (0 < x[0] < a):
        raise InputError(f"{folder / 'probe_line.csv'}: the line is not vertical inside the column "
                         f"(0 < x < a = {a:g} m): {HOW['probe_line']}")
    k0, state = frame_near(run, LINE_TIME)
    ref = sample_frame(state, points_probe(np.c_[x, z], 2), ["Pressure"])
    worst_p, nan_p = close(p_line, ref["Pressure"], 1.0)
    worst_f, nan_f = close(phi, ref["fluid_fraction"], 1e-5)
    chk.check("probe line: the filter's numbers are pysphysics probe's", worst_p <= 1 and worst_f <= 1
              and nan_p and nan_f, f"largest difference {max(worst_p, worst_f):.2f} x (1e-4 |value| + "
              f"1 Pa / 1e-5) at the {len(x)} points, NaN (dry) at the same points: {nan_p and nan_f}",
              "<= 1", f"the same SPH interpolation at t = {run.times[k0]:g} s; a line saved at "
              "another time differs (move the time slider to 0 before Save Data)")
    check_hydrostatic_line(chk, f"probe line x = {x[0]:g}", z, p_line, h, H, rho0, g,
                           str(folder / "probe_line.csv"))

    # ---- SPH Free Surface at t = 0.4 s
    pts = np.c_[surf["Points:0"], surf["Points:2"]]
    ks, state = frame_near(run, SURFACE_TIME)
    ref_pts = free_surface(state).points
    if len(ref_pts) and len(pts):
        d = np.sqrt(((pts[:, None, :] - ref_pts[None, :, :]) ** 2).sum(axis=2))
        off = max(float(d.min(axis=1).max()), float(d.min(axis=0).max()))
    else:
        off = math.inf
    tol_m = DIGITS * max(float(np.abs(ref_pts).max(initial=1.0)), 1.0)
    chk.check("free surface: the filter's line is pysphysics surface's", len(pts) == len(ref_pts)
              and off <= tol_m, f"{len(pts)} points against {len(ref_pts)}, farthest apart "
              f"{off:.2g} m", f"the same points within {tol_m:.1g} m (5 digits)",
              f"the 0.5 level of the fluid fraction at t = {run.times[ks]:g} s; saved at another time "
              "it differs")
    edges = np.arange(0.0, pts[:, 0].max() + dx, dx)
    bins = np.digitize(pts[:, 0], edges) - 1
    top = np.array([pts[bins == i, 1].max() if np.any(bins == i) else np.nan for i in range(len(edges) - 1)])
    centre = 0.5 * (edges[1:] + edges[:-1])
    known = np.isfinite(top)
    area = float(np.sum(np.interp(centre, centre[known], top[known])) * dx)
    tol = AREA_TOL[args.quick]
    chk.check(f"free surface at t = {run.times[ks]:g} s: the area under it is the water's",
              abs(area / (a * H) - 1) < tol, f"{area:.4f} m^2 ({pct(area / (a * H) - 1)} from a x 2a)",
              f"a x 2a = {a * H:g} m^2 within {pct(tol)}", "mass conservation: the surface bounds "
              "all the water; the tongue lifted ~1 dx off the bed counts as water")

    # ---- SPH Integrate over all frames
    t_ig = ig["time [s]"]
    if len(t_ig) != len(run.index) or np.max(np.abs(t_ig - run.times)) > 1e-6:
        raise InputError(f"{folder / 'integrals.csv'} has {len(t_ig)} rows for {len(run.index)} frames: "
                         "save the table of SPH Integrate (one row per time step)")
    vol, mass, force = column(ig, "volume"), column(ig, "mass"), column(ig, "F_n")
    box, wall = Box([0.0, 0.0], [4.0, 4.0]), Segment.line([wall_x, 0.0], [wall_x, 4.0])
    worst, front = 0.0, []
    for k in range(len(run.index)):
        st = run.frame(k)
        front.append(float(st.pos[0, st.fluid].max()))
        if k in (0, len(run.index) // 2, len(run.index) - 1):
            v, m, _ = fluid_volume(st, box)
            f_vec, _ = wall_force(st, wall)
            for got, want, atol in ((vol[k], v, 1e-6), (mass[k], m, 1e-3), (force[k], f_vec @ wall.normal, 1.0)):
                worst = max(worst, abs(got - want) / (abs(want) * DIGITS + atol))
    chk.check("integrate: the filter's table is pysphysics integrate's", worst <= 1,
              f"largest difference {worst:.2f} x (1e-4 |value| + atol) on the first, middle and last "
              "frames", "<= 1", "volume, mass and wall force computed by the same functions")
    area_w = a * H
    chk.check("integrate: mass conserved", np.all(np.abs(mass / (rho0 * area_w) - 1) < DIGITS),
              f"{mass.min():.6g} .. {mass.max():.6g} kg/m", f"rho0 a 2a = {rho0 * area_w:g} kg/m",
              "every particle keeps its mass and stays in the tank")
    dev = np.abs(vol / area_w - 1)
    chk.check("integrate: volume conserved", dev.max() < 0.01, f"largest |V/(a 2a) - 1| = {pct(dev.max())}",
              "< 1.00 %", "sum m/rho changes only with the weak compressibility (~1 %)")
    front = np.array(front)
    reach = 1.5 * dx + 2 * h
    dry = front < wall_x - reach
    chk.check("integrate: no force on the right wall before the water reaches it",
              np.all(np.abs(force[dry]) < 1.0), f"largest |F_n| = {np.abs(force[dry]).max(initial=0):.3g} "
              f"N/m over {int(dry.sum())} frames", "< 1 N/m", "the pressure is sampled 1.5 dx in front "
              "of the wall, where no particle is yet")
    after = front >= wall_x - 1.5 * dx
    mean = float(force[after].mean()) if after.any() else math.nan
    chk.check("integrate: the surge pushes the right wall", after.any() and mean > 0,
              f"mean F_n {mean / 1e3:.2f} kN/m over {int(after.sum())} frames after the front arrived"
              if after.any() else "the front never reached the wall", "> 0",
              "exercise 07 compares it with the momentum flux of the incoming stream")
    return chk.finish()


if __name__ == "__main__":
    sys.exit(run_main(main))

"""Exercise 07 check: what the post-processing commands measured on the dam break, against physics.

    python training/07_postprocessing/check.py runs/ex07_dambreak            # the full exercise
    python training/07_postprocessing/check.py runs/ex07_quick --quick       # the shortened form

It reads what the commands of the exercise wrote under RUNDIR/post/ (docs/postprocessing.md):
  post/integrate/integrals.csv   pysphysics integrate --volume 0,0:4,4 --force 4,0:4,4
  post/surface/gauges.csv        pysphysics surface --gauge 0.5     (and surface.pvd: the lines)
  post/probe/points.csv          pysphysics probe --point ... (the point in front of the right wall)
  post/probe/line.csv            pysphysics probe --line 0.5,0:0.5,2.2 (a vertical line in the column)
and, to know where the surge front is, the particle frames themselves (the largest x of the fluid).
A missing output is "not usable input" (exit 2), with the command that makes it.

Checks (full: dx = a/50; quick: dx = a/10), measured values from the runs made while writing it:
  * volume: the fluid volume sum m/rho in the tank stays a x 2a = 2 m^2 within 1 % in every frame
    (weak compressibility: density changes of order (u/c0)^2 and p/(rho0 c0^2) <= 1 %; measured:
    -0.49 % at t = 0, the hydrostatic compression <p>/(rho0 c0^2) = 0.5 %, then within 0.4 %);
    the mass is rho0 a 2a within 1e-6 (no particle lost; the masses are single precision).
  * wall force, dry: F_n on the right wall is 0 (|F_n| < 1 N/m) in every frame where the front is
    farther than 1.5 dx + 2h from the wall (no particle can reach the points where the force is
    sampled). Measured: exactly 0.
  * wall force, after the impact: its mean over the frames from the front's arrival on is positive
    and compared with the horizontal thrust of the incoming stream, measured on the particles
    between 0.7 a and 0.3 a in front of the wall: momentum flux sum m u^2 / width plus the
    hydrostatic rho0 g d^2 / 2 (a jet turned upwards by the wall pushes it with its momentum flux).
    Ratio within 0.6 .. 1.4 (quick 0.3 .. 3). Measured 0.89 (a/50), 1.6 (a/10: the coarse impact
    is violent and noisy).
  * wall probe (the first --point): dry (NaN) while the front is farther than 2h from it, wet
    after the arrival; full only: the median pressure after the arrival against the stagnation
    pressure rho0 U^2 / 2 of the front speed U within 0.7 .. 2.5 (measured 1.27: the run-up column
    above the corner adds its hydrostatic head).
  * vertical line at t = 0: the pressure is hydrostatic, rho0 g (2a - z), within 1 % of rho0 g 2a
    for 2h <= z <= 2a - 2h (where the kernel sees neither the bed nor the surface). Measured 0.44 %
    (a/50), 0.33 % (a/10).
  * surface gauge at x = 0.5 m: starts at 2a within 0.1 dx (measured 0.003 dx); falls
    monotonically during the collapse (no rise between frames larger than 0.1 dx up to t = 0.8 s;
    measured: none); and has collapsed (below 0.75 x 2a) by t = 0.6 s (measured 0.51, 0.52).
  * free-surface line: one surface file per particle frame, each with at least one polyline.
"""

from __future__ import annotations

import math
import re
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from checklib import (Checker, InputError, check_hydrostatic_line, one_run, parser, pct,  # noqa: E402
                      run_main)
from checklib import particle_frames as read_frames  # noqa: E402

import numpy as np  # noqa: E402

COMMANDS = {
    "integrate": "pysphysics integrate RUNDIR --volume 0,0:4,4 --force 4,0:4,4",
    "surface": "pysphysics surface RUNDIR --gauge 0.5",
    "probe": "pysphysics probe RUNDIR --point 3.97,0.05 --line 0.5,0:0.5,2.2 --n 45 "
             "--field Pressure,Velocity",
}
FULL = {"thrust": (0.6, 1.4), "stagnation": (0.7, 2.5)}
QUICK = {"thrust": (0.3, 3.0), "stagnation": None}
VOLUME_TOL = 0.01
GAUGE_X = 0.5
COLLAPSE_END = 0.8  # s: the gauge at x = 0.5 m falls (nothing comes back before the bore, ~1.5 s)


def need(path: Path, command: str) -> Path:
    if not path.is_file():
        raise InputError(f"{path} does not exist: run `{COMMANDS[command]}` first (README, step 2)")
    return path


def read_csv(path: Path):
    from pysphysics.io.gauges import read_gauges

    try:
        return read_gauges(path)
    except (OSError, ValueError) as e:
        raise InputError(f"{path} cannot be read: {e}") from None


def column(series, prefix: str, path: Path, where=lambda name: True):
    for name, values in series.columns.items():
        if name.startswith(prefix) and where(name):
            return name, values
    raise InputError(f"{path} has no column '{prefix}...' (columns: {', '.join(series.columns)})")


def particle_frames(run: Path, wall_x: float, a: float):
    """Per frame: time, surge front (largest x of the fluid), and in the strip 0.7a..0.3a in front
    of the right wall the water depth and the momentum flux sum m u^2 / width."""
    from pysphysics.post.results import points_2d, vector_2d

    lo, hi = wall_x - 0.7 * a, wall_x - 0.3 * a
    out = []
    # an unreadable frame, or one without these arrays, is a ResultsError naming it: exit 2
    for fr in read_frames(run, need=("Type", "Mass", "Density", "Velocity")):
        try:
            p, v = points_2d(fr), vector_2d(fr)
        except ValueError as e:  # y != 0: not the 2D run's x-z plane
            raise InputError(f"{fr.path}: {e}") from None
        fl = fr.arrays["Type"] == 0
        if not fl.any():
            raise InputError(f"{fr.path} has no fluid particles (Type 0): the surge front and the "
                             "stream in front of the wall cannot be measured")
        x, u = p[fl, 0], v[fl, 0]
        m, rho = fr.arrays["Mass"][fl], fr.arrays["Density"][fl]
        s = (x >= lo) & (x < hi)
        out.append((fr.time, float(x.max()), float((m[s] / rho[s]).sum() / (hi - lo)),
                    float((m[s] * u[s] ** 2).sum() / (hi - lo))))
    return np.array(out)


def vtp_counts(path: Path) -> tuple[int, int]:
    """(points, polylines) of a .vtp, read from its <Piece> header."""
    head = path.read_text(errors="replace")[:4000]
    m = re.search(r'NumberOfPoints="(\d+)".*?NumberOfLines="(\d+)"', head, re.S)
    return (int(m.group(1)), int(m.group(2))) if m else (0, 0)


def main(argv=None) -> int:
    args = parser(__doc__.splitlines()[0]).parse_args(argv)
    run, case, summary = one_run(args.run_dirs, "dambreak")
    if case.case.dimensions != 2:
        raise InputError(f"{run} is a 3D run; this exercise post-processes the 2D dam break")
    post = run / "post"
    f_int = need(post / "integrate" / "integrals.csv", "integrate")
    f_gauge = need(post / "surface" / "gauges.csv", "surface")
    f_surf = need(post / "surface" / "surface.pvd", "surface")
    f_points = need(post / "probe" / "points.csv", "probe")
    f_line = need(post / "probe" / "line.csv", "probe")

    db, dx, g = case.dambreak, case.resolution.dx, case.fluid.gravity
    rho0, h = case.fluid.rho0, summary["derived"]["h"]
    a, H = db.column_width, db.column_height
    wall_x = round(db.tank_length / dx) * dx  # the generator snaps the tank to the lattice
    tol = QUICK if args.quick else FULL
    chk = Checker(f"Exercise 07: post-processing of {run}", args.quick)
    chk.info(f"a = {a:g} m, 2a = {H:g} m, dx = {dx:g} m = a/{a / dx:.0f}, h = {h:g} m, right wall "
             f"at x = {wall_x:g} m; {summary['particles']} particles, outcome: {summary['outcome']}")
    frames = particle_frames(run, wall_x, a)
    t_frames, front = frames[:, 0], frames[:, 1]
    arrived = np.flatnonzero(front >= wall_x - 1.5 * dx)
    t_arrive = float(t_frames[arrived[0]]) if arrived.size else math.nan
    chk.info(f"{len(t_frames)} frames to t = {t_frames[-1]:g} s; the front reaches the right wall "
             f"(within 1.5 dx) at t = {t_arrive:.2f} s" if arrived.size else
             f"{len(t_frames)} frames to t = {t_frames[-1]:g} s; the front never reached the right "
             f"wall (largest x {front.max():.3f} m)")

    # ---- integrate: volume and mass
    ig = read_csv(f_int)
    vname, vol = column(ig, "volume", f_int)
    mname, mass = column(ig, "mass", f_int)
    area = a * H
    dev = np.abs(vol / area - 1)
    k = int(np.argmax(dev))
    chk.check("fluid volume conserved", dev.max() < VOLUME_TOL,
              f"largest |V/(a 2a) - 1| = {pct(dev.max())} (t = {ig.time[k]:g} s: V = {vol[k]:.5f} m^2; "
              f"at t = 0: {pct(vol[0] / area - 1)})", f"< {pct(VOLUME_TOL)}",
              "sum m/rho changes only by the weak compressibility, (u/c0)^2 and p/(rho0 c0^2) ~ 1 %")
    later = dev[1:] if dev.size > 1 else dev
    chk.info(f"volume after t = 0: {vol[1:].min():.5f} .. {vol[1:].max():.5f} m^2 (largest deviation "
             f"{pct(later.max())})" if vol.size > 1 else "only one frame")
    chk.check("mass conserved", np.all(np.abs(mass / (rho0 * area) - 1) < 1e-6),
              f"{mass.min():.8g} .. {mass.max():.8g} kg/m", f"rho0 a 2a = {rho0 * area:g} kg/m within "
              "1e-6 (the masses are stored in single precision)",
              "every particle keeps its mass and stays in the tank")

    # ---- integrate: the force on the right wall
    def on_right_wall(name):
        m = re.search(r"on x=([-\d.e+]+) z=[-\d.e+]+ -> x=([-\d.e+]+) z=", name)
        return bool(m) and abs(float(m.group(1)) - wall_x) < 0.5 * dx and \
            abs(float(m.group(2)) - wall_x) < 0.5 * dx
    fname, force = column(ig, "F_n", f_int, on_right_wall)
    if len(ig.time) != len(t_frames) or np.max(np.abs(ig.time - t_frames)) > 1e-6:
        raise InputError(f"{f_int} does not have one row per particle frame: run "
                         f"`{COMMANDS['integrate']}` again without --every")
    reach = 1.5 * dx + 2 * h
    dry = front < wall_x - reach
    chk.check("wall force is zero before the water can reach the wall", np.all(np.abs(force[dry]) < 1.0),
              f"largest |F_n| = {np.abs(force[dry]).max() if dry.any() else 0:.3g} N/m over "
              f"{int(dry.sum())} frames with the front more than 1.5 dx + 2h = {reach:.3f} m away",
              "< 1 N/m", "no water, no load: the force is sampled 1.5 dx in front of the wall")
    if not arrived.size:
        chk.check("wall force after the impact", False, "the front never reached the wall",
                  "a run to t >= 0.75 s", "the front arrives at ~0.68 s at a/50, ~0.72 s at a/10")
    else:
        after = t_frames >= t_arrive
        thrust = frames[after, 3] + 0.5 * rho0 * g * frames[after, 2] ** 2
        f_mean = float(force[after].mean())
        ratio = f_mean / float(thrust.mean())
        lo, hi = tol["thrust"]
        chk.info(f"F_n after the arrival ({int(after.sum())} frames): mean {f_mean / 1e3:.2f} kN/m, "
                 f"peak {force[after].max() / 1e3:.2f} kN/m; thrust of the incoming stream "
                 f"(0.7a..0.3a in front of the wall) {thrust.mean() / 1e3:.2f} kN/m")
        chk.check("wall force after the impact: positive, of the size of the incoming thrust",
                  f_mean > 0 and lo <= ratio <= hi,
                  f"mean F_n / (momentum flux + rho0 g d^2/2) = {ratio:.2f}",
                  f"{lo:g} .. {hi:g}", "a jet turned up by the wall pushes it with its momentum flux; "
                  "measured 0.89 at a/50" + ("" if not args.quick else ", 1.6 at a/10"))

    # ---- probe: the point in front of the right wall
    pr = read_csv(f_points)
    pname, pres = column(pr, "Pressure", f_points)
    m = re.search(r"at x=([-\d.e+]+) z=([-\d.e+]+)", pname)
    if not m:
        raise InputError(f"{f_points}: cannot read the probe position from '{pname}'")
    px, pz = float(m.group(1)), float(m.group(2))
    if not (wall_x - 0.2 * a < px < wall_x):
        raise InputError(f"{f_points}: the first probe point x = {px:g} m is not just in front of the "
                         f"right wall (x = {wall_x:g} m): run `{COMMANDS['probe']}`")
    if len(pr.time) != len(t_frames):
        raise InputError(f"{f_points} does not have one row per particle frame: run the probe "
                         "again without --every")
    far = front < px - 2 * h
    wet_after = np.isfinite(pres) & (t_frames >= t_arrive) if arrived.size else np.zeros_like(far)
    chk.check(f"wall probe at x = {px:g}, z = {pz:g}: dry until the front, wet after",
              np.all(np.isnan(pres[far])) and wet_after.any(),
              f"{int(np.isnan(pres[far]).sum())} of {int(far.sum())} frames before the front NaN; "
              f"{int(wet_after.sum())} wet frames after the arrival",
              "all NaN before, at least one value after", "Shepard interpolation has no value "
              "where no particle is within 2h")
    if wet_after.any():
        i0 = max(0, int(np.searchsorted(t_frames, t_arrive - 0.1)))
        j = int(arrived[0])
        U = (front[j - 1] - front[i0]) / (t_frames[j - 1] - t_frames[i0]) if j - 1 > i0 else math.nan
        p_med = float(np.median(pres[wet_after]))
        stag = 0.5 * rho0 * U ** 2
        chk.info(f"front speed over the last 0.1 s before the arrival U = {U:.2f} m/s, rho0 U^2/2 = "
                 f"{stag / 1e3:.1f} kPa; at the wall probe after the arrival: median "
                 f"{p_med / 1e3:.1f} kPa, peak {np.nanmax(pres[wet_after]) / 1e3:.1f} kPa")
        if tol["stagnation"]:
            lo, hi = tol["stagnation"]
            chk.check("wall probe pressure after the impact vs the stagnation pressure",
                      lo <= p_med / stag <= hi, f"median p / (rho0 U^2/2) = {p_med / stag:.2f}",
                      f"{lo:g} .. {hi:g}", "Bernoulli at the corner where the stream turns, plus the "
                      "run-up's hydrostatic head; measured 1.27 at a/50")

    # ---- probe: the vertical line at t = 0
    ln = read_csv(f_line)
    try:
        xl, zl, pl = ln.columns["x [m]"], ln.columns["z [m]"], ln.columns["Pressure [Pa]"]
    except KeyError:
        raise InputError(f"{f_line} is not the line of `{COMMANDS['probe']}` "
                         f"(columns: {', '.join(ln.columns)})") from None
    first = ln.time == ln.time.min()
    if np.ptp(xl[first]) > 1e-9 or not (0 < xl[first][0] < a):
        raise InputError(f"{f_line}: the line is not vertical inside the column (0 < x < a): run "
                         f"`{COMMANDS['probe']}`")
    check_hydrostatic_line(chk, f"line x = {xl[first][0]:g}", zl[first], pl[first], h, H, rho0, g,
                           str(f_line), "; use more (--n)")

    # ---- surface: the gauge at x = 0.5 m
    sg = read_csv(f_gauge)
    gname, zs = column(sg, "z_surface", f_gauge, lambda n: abs(float(n.rsplit("=", 1)[1]) - GAUGE_X) < 1e-6)
    zs0 = float(zs[0])
    chk.check(f"surface gauge x = {GAUGE_X:g} at t = 0", abs(zs0 - H) <= 0.1 * dx,
              f"z = {zs0:.5f} m ({abs(zs0 - H) / dx:.3f} dx from 2a)", "2a within 0.1 dx",
              "the 0.5 level of the fluid fraction lies on the top of the particles' volume")
    win = sg.time <= COLLAPSE_END + 1e-9
    rises = np.diff(zs[win])
    chk.check(f"surface gauge x = {GAUGE_X:g} falls monotonically during the collapse",
              np.all(np.isfinite(zs[win])) and (rises.max() if rises.size else 0) <= 0.1 * dx,
              f"largest rise between frames {max(0.0, float(np.nanmax(rises)) if rises.size else 0):.4f} m "
              f"up to t = {sg.time[win][-1]:g} s", f"<= 0.1 dx = {0.1 * dx:.4f} m",
              "the column only empties until the reflected bore comes back (~1.5 s)")
    if sg.time[-1] >= 0.6 - 1e-9:
        z06 = float(np.interp(0.6, sg.time, zs))
        chk.check(f"surface gauge x = {GAUGE_X:g} has collapsed by t = 0.6 s", z06 < 0.75 * H,
                  f"z = {z06:.3f} m = {z06 / H:.2f} x 2a", "< 0.75 x 2a",
                  "measured 0.51 at a/50 and 0.52 at a/10")
    chk.info(f"gauge x = {GAUGE_X:g}: " + ", ".join(
        f"t = {t:.1f} s: {np.interp(t, sg.time, zs):.3f} m"
        for t in (0.2, 0.4, 0.6, 0.8) if t <= sg.time[-1]))

    # ---- surface: one line per frame
    from pysphysics.io.vtk_output import read_pvd
    from pysphysics.post.results import ResultsError

    try:
        surfs = read_pvd(f_surf)
    except ResultsError as e:
        raise InputError(str(e)) from None
    st = np.array([t for t, _ in surfs])
    missing = [t for t in t_frames if not np.any(np.abs(st - t) < 1e-6)]
    empty = [t for t, f in surfs if vtp_counts(f)[1] < 1 or vtp_counts(f)[0] < 2]
    chk.check("free-surface line in every frame", not missing and not empty,
              f"{len(surfs)} surface files for {len(t_frames)} particle frames; {len(missing)} frames "
              f"without one, {len(empty)} without a line", "one line per frame",
              "run `pysphysics surface RUNDIR` without --every")
    gifs = sorted((post / "render").glob("*.gif")) if (post / "render").is_dir() else []
    chk.info(f"animation: {', '.join(str(p) for p in gifs)}" if gifs else
             "no GIF under post/render/ yet: `pysphysics render RUNDIR --gif` (README, step 2)")
    return chk.finish()


if __name__ == "__main__":
    sys.exit(run_main(main))

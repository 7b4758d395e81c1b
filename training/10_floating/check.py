"""Exercise 10 check: a box floating in regular waves.

    python training/10_floating/check.py runs/ex10_floating
    python training/10_floating/check.py runs/ex10_quick --quick      # the shortened form

From gauges/bodies.csv and gauges/surface.csv of one wave-tank run with one floating box:
  * at rest (before the first wave reaches the box): its draft, the still-water level less its
    lowest point, against Archimedes' M / (rho0 B) (within 3 %; quick 10 %: 5 particles across
    the draft);
  * in the waves (the last two wave periods of the record): the heave's period, twice the mean
    spacing of its zero crossings about its mean, against the wave period T (within 5 %; quick:
    only that it heaves, at least a quarter of the wave's amplitude);
  * the heave response: the heave's amplitude over the incident wave's (the first gauge before
    the box, over the same two periods). A box much narrower than the wavelength (B / L = 0.15
    here) follows the surface: between 0.6 and 1.4 (quick: above 0.25).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from checklib import Checker, InputError, one_run, parser, pct, run_main  # noqa: E402

import numpy as np  # noqa: E402

from pysphysics.waves import wavelength  # noqa: E402


def read(run, name):
    from pysphysics.io.gauges import read_gauges

    path = run / "gauges" / name
    if not path.is_file():
        raise InputError(f"{path} is missing: the case needs [floating] bodies and [gauges] "
                         f"surface_x (the exercise's case file has both)")
    try:
        return read_gauges(path)
    except (ValueError, IndexError) as e:
        raise InputError(f"{path} cannot be read: {e}") from None


def half_range(y) -> float:
    return 0.5 * float(np.max(y) - np.min(y))


def crossings(t, y):
    y = y - y.mean()
    i = np.flatnonzero(np.signbit(y[:-1]) != np.signbit(y[1:]))
    return t[i] - y[i] * (t[i + 1] - t[i]) / (y[i + 1] - y[i])


def main(argv=None) -> int:
    args = parser(__doc__.splitlines()[0]).parse_args(argv)
    run, case, summary = one_run(args.run_dirs, "wavetank")
    chk = Checker("Exercise 10: a box floating in waves", args.quick)
    shapes = case.floating.shapes.split()
    if shapes != ["box"]:
        raise InputError(f"{run}: this exercise checks one floating box, the case has "
                         f"{shapes or 'none'}")
    bodies, surface = read(run, "bodies.csv"), read(run, "surface.csv")
    chk.check("the run", summary["outcome"] == "done", summary["outcome"], "done",
              "the body stayed in the tank, the guards passed")
    wm, tank = case.wavemaker, case.wavetank
    period, depth = wm.period, tank.depth
    height = case.floating.size_z[0]
    width = case.floating.size_x[0]
    mass = case.floating.mass[0] if case.floating.mass and case.floating.mass[0] > 0 else (
        case.floating.density[0] * width * height)
    archimedes = mass / (case.fluid.rho0 * width)
    # at rest: before the ramped wave train reaches the box (the front travels at about the
    # shallow-water speed sqrt(g h) at most)
    x_box = case.floating.centre_x[0]
    arrival = x_box / math.sqrt(case.fluid.gravity * depth)
    t, z = bodies.time, bodies["body1 z [m]"]
    rest = (t > 0.3) & (t < arrival)
    if rest.sum() < 5:
        raise InputError(f"{run}: the record has too few samples before the waves reach the box "
                         f"(t < {arrival:.2f} s)")
    draft = depth - (z[rest].mean() - 0.5 * height)
    tol = 0.10 if args.quick else 0.03
    chk.check("draft at rest", abs(draft / archimedes - 1) < tol,
              f"{1e3 * draft:.1f} mm vs Archimedes {1e3 * archimedes:.1f} mm "
              f"({pct(draft / archimedes - 1)})", f"within {pct(tol)}",
              "the box displaces its own mass of water")
    window = t >= t[-1] - 2 * period
    heave = half_range(z[window])
    gauges = [(float(name.split("x=")[-1]), col) for name, col in surface.columns.items()]
    before = [col for x, col in gauges if x < x_box - 0.5 * width]
    if not before:
        raise InputError(f"{run}: no surface gauge before the box (x < {x_box - 0.5 * width:g} m)")
    wave = half_range(before[0][surface.time >= surface.time[-1] - 2 * period])
    chk.info(f"over the last two periods: heave amplitude {1e3 * heave:.1f} mm, incident wave "
             f"amplitude {1e3 * wave:.1f} mm, largest roll "
             f"{np.abs(bodies['body1 theta [deg]'][window]).max():.2f} deg")
    if args.quick:
        chk.check("it heaves", heave > 0.25 * wave, f"{1e3 * heave:.1f} mm",
                  f"more than a quarter of the wave amplitude {1e3 * wave:.1f} mm")
    else:
        zc = crossings(t[window], z[window])
        measured = 2 * np.diff(zc).mean() if zc.size >= 3 else math.nan
        chk.check("heave period", abs(measured / period - 1) < 0.05,
                  f"{measured:.3f} s", f"the wave period {period:g} s within 5 %",
                  "a body in regular waves moves at their frequency")
        ratio = heave / wave
        chk.check("heave response", 0.6 < ratio < 1.4, f"{ratio:.2f} of the wave amplitude",
                  "0.6 .. 1.4", f"B / L = {width / float(wavelength(period, depth)):.2f}: a "
                  "narrow box rides the wave")
    return chk.finish()


if __name__ == "__main__":
    sys.exit(run_main(main))

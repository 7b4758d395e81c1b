"""Sloshing in a swayed rectangular tank against linear theory: the first natural period.

The case is ``cases/sloshing_2d.toml``: a tank of length L with water of depth h swayed with a
small amplitude at (near) its first natural period for a few periods, faded out and stopped; the
water then sloshes freely at its own period. Surface gauges fixed to the tank at the midpoints of
``n`` equal intervals across it give the elevation eta(x_i, t); its first-mode amplitude

    a_1(t) = (2 / n) sum_i eta(x_i, t) cos(pi x_i / L)

filters out the other odd modes the sway excites (the midpoint sums of cos(pi x / L) cos(m pi x / L)
vanish for m != 1 up to m = 2n - 1). The free period is twice the mean spacing of a_1's zero
crossings (up and down, linearly interpolated) from ``settle`` seconds after the tank stops; it
is compared with T_1 = 2 pi / sqrt(g k tanh(k h)), k = pi / L
(:func:`pysphysics.waves.sloshing_period`), for the tank's inner length and still depth.

Run it with ``python -m pysphysics.post.validate_sloshing [--dx 0.0125] [--set KEY=VALUE ...]``
or the slow test ``tests/test_validation_sloshing.py``; the result goes to
``<run>/sloshing_validation.json``.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

from ..cases.geometry import lattice_count
from ..io.gauges import SURFACE_FILE, read_gauges
from ..waves import sloshing_period

CASE = Path(__file__).resolve().parents[2] / "cases" / "sloshing_2d.toml"
#: gauges across the tank for the modal projection
GAUGES = 20
#: seconds after the tank stops before the free period is measured
SETTLE = 0.3


def gauge_positions(length: float, n: int = GAUGES) -> np.ndarray:
    """The midpoints of ``n`` equal intervals of [0, L] (m)."""
    return (np.arange(n) + 0.5) * length / n


def modal_amplitude(x, elevation, length: float, mode: int = 1) -> np.ndarray:
    """a_n(t) = (2 / m) sum_i eta_i(t) cos(n pi x_i / L) over m gauges at midpoints; ``elevation``
    (m, nt) relative to the still level, m."""
    x = np.asarray(x, dtype=float)
    shape = np.cos(mode * math.pi * x / length)
    return 2.0 / x.size * shape @ np.asarray(elevation, dtype=float)


def zero_crossings(time, signal) -> np.ndarray:
    """Times where ``signal`` changes sign, linearly interpolated (s)."""
    t, y = np.asarray(time, float), np.asarray(signal, float)
    i = np.flatnonzero(np.signbit(y[:-1]) != np.signbit(y[1:]))
    return t[i] - y[i] * (t[i + 1] - t[i]) / (y[i + 1] - y[i])


def free_period(time, signal, start: float) -> dict:
    """The period of a free oscillation from ``start`` on: twice the mean half-period between
    zero crossings of the signal less its mean there; with the spread (the standard
    deviation of the whole periods between every other crossing) and the half periods used."""
    t = np.asarray(time, float)
    keep = t >= start
    y = np.asarray(signal, float)[keep]
    crossings = zero_crossings(t[keep], y - y.mean())
    halves = np.diff(crossings)
    if halves.size < 2:
        raise ValueError(f"fewer than three zero crossings after t = {start:g} s: the record is "
                         f"too short or the water does not slosh")
    # the spread of whole periods: crest and trough differ in a finite wave, so its half periods
    # alternate about the mean
    periods = crossings[2:] - crossings[:-2]
    return {"period": float(2 * halves.mean()), "spread": float(periods.std()),
            "half_periods": int(halves.size), "from": float(crossings[0]),
            "to": float(crossings[-1])}


def validation_overrides(length: float, dx: float | None = None, gauges: int = GAUGES) -> list:
    """The case keys that set the validation's gauges (and resolution)."""
    xs = ", ".join(f"{v:.6g}" for v in gauge_positions(length, gauges))
    out = [f"gauges.surface_x=[{xs}]"]
    if dx is not None:
        out.append(f"resolution.dx={dx}")
    return out


def analyse(case, run_dir, setup) -> dict:
    """The measured free period of a run of the sloshing case against linear theory."""
    scene = setup.scene
    length = float(scene.tank_upper[0] - scene.tank_lower[0])
    depth = float(scene.water_level - scene.tank_lower[-1])
    series = read_gauges(Path(run_dir) / "gauges" / SURFACE_FILE)
    eta = np.array(list(series.columns.values())) - depth
    x = np.asarray(case.gauges.surface_x, dtype=float)
    a1 = modal_amplitude(x, eta, length)
    sway = setup.tank_motion.sway
    stop = getattr(sway, "stop_time", math.inf)
    if not math.isfinite(stop):
        raise ValueError("the sway never stops (tank_motion.cycles = 0): no free oscillation")
    measured = free_period(series.time, a1, stop + SETTLE)
    theory = float(sloshing_period(length, depth, 1, case.fluid.gravity))
    tail = series.time >= stop + SETTLE
    return {"length": length, "depth": depth, "dx": case.resolution.dx,
            "wall_model": case.boundaries.model, "theory_period": theory,
            "measured_period": measured["period"], "spread": measured["spread"],
            "half_periods": measured["half_periods"], "window": [measured["from"], measured["to"]],
            "relative_error": measured["period"] / theory - 1.0,
            "amplitude_mm": float(1000 * np.abs(a1[tail]).max()),
            "forcing_period": sway.period}


def run_validation(out, overrides=(), dx: float | None = None, threads=None) -> dict:
    """Run the sloshing case with the validation's gauges and compare its free period."""
    from ..assemble import build
    from ..io.casefile import load_case
    from ..runner import run_case

    base = load_case(CASE, list(overrides) + ([f"resolution.dx={dx}"] if dx else []))
    # the tank's inner length as the generator snaps it to the lattice
    length = lattice_count(base.still_water.tank_length, base.resolution.dx) * base.resolution.dx
    case = load_case(CASE, list(overrides) + validation_overrides(length, dx))
    summary = run_case(case, out=out, threads=threads, overwrite=True)
    result = analyse(case, out, build(case))
    result["wall_time_s"] = summary.wall_time
    result["particles"] = summary.particles
    (Path(out) / "sloshing_validation.json").write_text(json.dumps(result, indent=2) + "\n")
    return result


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default="runs/sloshing_validation")
    ap.add_argument("--dx", type=float, default=None)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--threads", type=int, default=None)
    a = ap.parse_args(argv)
    r = run_validation(a.out, a.set, a.dx, a.threads)
    print(f"first sloshing mode: measured T = {r['measured_period']:.4f} s (+- {r['spread']:.4f}, "
          f"{r['half_periods']} half periods), linear theory {r['theory_period']:.4f} s: "
          f"{100 * r['relative_error']:+.2f} %  (dx = {r['dx']:g} m, {r['wall_model']} walls, "
          f"amplitude {r['amplitude_mm']:.1f} mm)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Exercise 03 check: what the kernel, the artificial viscosity and density diffusion do to still water.

    python training/03_choices/check.py runs/ex03_diffusion [runs/ex03_kernel runs/ex03_alpha]
    python training/03_choices/check.py runs/ex03_quick --quick      # the shortened form

Still water has an exact answer: p = rho0 g (H - z) and no motion. For the last frame of each run
it measures, over the interior fluid (more than 2h from the surface and the side walls; the fit
of pysphysics.study.hydrostatic_fit), and for the water within 2h of the bed:
  * pressure noise: RMS of the pressure about the best straight line p(z), over rho0 g H;
  * bed pressure error |p_bed - rho0 g H| / (rho0 g H), p_bed the line at z = 0: does the tank
    carry the weight of its water?
  * near-bed deviation: the mean of p - rho0 g (H - z) below z = 2h, over rho0 g H;
  * pressure gradient error |dp/dz + rho0 g| / (rho0 g);
  * spurious speed: the largest fluid speed over sqrt(g H).

Then it compares runs that differ in one choice only:
  * density_diffusion "none" vs "fourtakas": noise(none) / noise(fourtakas) > 3 (quick: > 2).
    Without a diffusive term the continuity equation keeps every particle-scale density
    oscillation; delta-SPH adds a density Laplacian that damps them over a few h / c0.
  * "molteni_colagrossi" vs "fourtakas": the mean pressure of the water within 2h of the bed
    lower by more than 1 % of rho0 g H (both forms). Molteni-Colagrossi diffuses the whole
    density difference, including the hydrostatic one, so it drains the stratification where the
    kernel is cut by the bed; Fourtakas diffuses only the dynamic part. Measured: 2.0 % lower at
    H/dx = 40 after 1.5 s; 5 % at H/dx = 10 after 0.5 s (the deficit grows with time and with dx:
    the diffusive flux scales with delta h c0). The bed pressure extrapolated from the whole
    depth is printed too; at H/dx = 40 it hardly shows the deficit (0.7 % vs 0.9 %).
  * viscosity alpha low vs high (all else equal): the spurious speed falls as alpha rises
    (artificial viscosity damps relative motion of neighbours).
  * every "fourtakas" run: bed error < 2 % (quick 3 %), the acceptance of tests/test_still_water.py.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from checklib import (Checker, InputError, expand_run_dirs, load_run, parser, pct,  # noqa: E402
                      read_frame, require_generator, run_main)

import numpy as np  # noqa: E402

MC_DEFICIT = 0.01  # near-bed pressure deficit of Molteni-Colagrossi against Fourtakas, of rho0 g H

CHOICES = ("kernel", "viscosity", "alpha", "density_diffusion", "delta", "dx", "end_time")


def settings(case) -> dict:
    ph = case.physics
    return {"kernel": ph.kernel, "viscosity": ph.viscosity,
            "alpha": ph.artificial.alpha if ph.viscosity == "artificial" else None,
            "density_diffusion": ph.density_diffusion,
            "delta": (getattr(ph, ph.density_diffusion).delta
                      if ph.density_diffusion != "none" else None),
            "dx": case.resolution.dx, "end_time": case.case.end_time}


def measure(run):
    from pysphysics.derived import smoothing_length
    from pysphysics.post.results import series_index
    from pysphysics.study import hydrostatic_fit

    case, summary = load_run(run)
    require_generator(case, run, "still_water")
    if not summary["outcome"].startswith("done"):
        raise InputError(f"{run}: the run did not finish ({summary['outcome']})")
    t, path = series_index(run)[-1]
    frame = read_frame(path, t, need=("Type", "Pressure", "Velocity"))
    try:
        fit = hydrostatic_fit(frame, case)
    except ValueError as e:
        raise InputError(f"{run}: {e}") from None
    fluid = np.asarray(frame["Type"]) == 0
    speed = float(np.linalg.norm(np.asarray(frame["Velocity"])[fluid], axis=1).max())
    g, rho0 = case.fluid.gravity, case.fluid.rho0
    # the water next to the bed (below 2h, away from the side walls): its mean pressure deviation
    h = smoothing_length(case)
    x, z = np.asarray(frame.points)[fluid, 0], np.asarray(frame.points)[fluid, 2]
    p = np.asarray(frame["Pressure"], dtype=float)[fluid]
    near = (z < 2 * h) & (x > 2 * h) & (x < case.still_water.tank_length - 2 * h)
    dev = p[near] - rho0 * g * (fit["H"] - z[near])
    return {"run": run, "set": settings(case), "time": t,
            "noise": fit["rms"] / fit["p_ref"],
            "bed": abs(fit["p_bed"] - fit["p_ref"]) / fit["p_ref"],
            "near_bed": float(dev.mean()) / fit["p_ref"],
            "gradient": abs(-fit["slope"] - rho0 * g) / (rho0 * g),
            "speed": speed / math.sqrt(g * fit["H"])}


def label(s: dict) -> str:
    alpha = f" alpha={s['alpha']:g}" if s["alpha"] is not None else ""
    return f"{s['kernel']}, {s['viscosity']}{alpha}, {s['density_diffusion']}"


def pairs(runs, key):
    """Pairs of runs equal in every choice but ``key``."""
    for i, a in enumerate(runs):
        for b in runs[i + 1:]:
            diff = [k for k in CHOICES if a["set"][k] != b["set"][k]]
            if diff == [key] or (key == "density_diffusion" and set(diff) <= {key, "delta"}
                                 and key in diff):
                yield a, b


def main(argv=None) -> int:
    args = parser(__doc__.splitlines()[0]).parse_args(argv)
    runs = [measure(r) for r in expand_run_dirs(args.run_dirs)]
    quick = args.quick
    chk = Checker("Exercise 03: numerical choices in still water", quick)
    chk.say(f"{'run':<44} {'noise':>8} {'bed err':>8} {'near bed':>8} {'grad err':>8} "
            f"{'speed':>8}  choices")
    for r in runs:
        name = "/".join(Path(r["run"]).parts[-2:])
        chk.say(f"{name[-44:]:<44} {pct(r['noise']):>8} {pct(r['bed']):>8} "
                f"{100 * r['near_bed']:+7.2f}% {pct(r['gradient']):>8} {pct(r['speed']):>8}  "
                f"{label(r['set'])}")
    chk.info("noise, bed error and near-bed deviation (mean p - rho0 g (H - z) below 2h) in % of "
             "rho0 g H; gradient error in % of rho0 g; speed in % of sqrt(g H)")
    # Runs with the same choices (e.g. the base member of two studies) are compared once.
    unique = {}
    for r in runs:
        key = tuple(r["set"][k] for k in CHOICES)
        if key in unique:
            chk.info(f"{r['run']} has the same choices as {unique[key]['run']}: compared once")
        else:
            unique[key] = r
    runs = list(unique.values())
    found = False

    ratio_min = 2.0 if quick else 3.0
    for a, b in pairs(runs, "density_diffusion"):
        dd = {a["set"]["density_diffusion"]: a, b["set"]["density_diffusion"]: b}
        if {"none", "fourtakas"} <= set(dd):
            found = True
            ratio = dd["none"]["noise"] / max(dd["fourtakas"]["noise"], 1e-12)
            chk.check("density diffusion removes pressure noise", ratio > ratio_min,
                      f"noise without / with Fourtakas diffusion = {ratio:.1f} "
                      f"({pct(dd['none']['noise'])} / {pct(dd['fourtakas']['noise'])})",
                      f"> {ratio_min:g}", "delta-SPH damps the particle-scale density oscillations")
        if {"molteni_colagrossi", "fourtakas"} <= set(dd):
            found = True
            mc, ft = dd["molteni_colagrossi"], dd["fourtakas"]
            deficit = ft["near_bed"] - mc["near_bed"]
            chk.check("Molteni-Colagrossi loses pressure at the bed", deficit > MC_DEFICIT,
                      f"near-bed pressure {100 * mc['near_bed']:+.2f} % of rho0 g H "
                      f"(Molteni-Colagrossi) vs {100 * ft['near_bed']:+.2f} % (Fourtakas): "
                      f"{pct(deficit)} lower", f"lower by > {pct(MC_DEFICIT)}",
                      "it diffuses the hydrostatic density difference too, and the wall "
                      "truncates the kernel there")
            chk.info(f"bed pressure from the linear fit: error {pct(mc['bed'])} (Molteni-Colagrossi) "
                     f"vs {pct(ft['bed'])} (Fourtakas); gradient error {pct(mc['gradient'])} vs "
                     f"{pct(ft['gradient'])}")
    for a, b in pairs(runs, "alpha"):
        found = True
        lo, hi = sorted((a, b), key=lambda r: r["set"]["alpha"])
        chk.check(f"viscosity alpha {lo['set']['alpha']:g} -> {hi['set']['alpha']:g} damps motion",
                  hi["speed"] < lo["speed"],
                  f"largest speed {pct(lo['speed'])} -> {pct(hi['speed'])} of sqrt(gH)",
                  "smaller with the larger alpha", "artificial viscosity damps relative velocities")
        chk.info(f"pressure noise alpha {lo['set']['alpha']:g} -> {hi['set']['alpha']:g}: "
                 f"{pct(lo['noise'])} -> {pct(hi['noise'])}")
    for a, b in pairs(runs, "kernel"):
        found = True
        chk.info(f"kernel {a['set']['kernel']} vs {b['set']['kernel']}: noise {pct(a['noise'])} vs "
                 f"{pct(b['noise'])}, bed error {pct(a['bed'])} vs {pct(b['bed'])}")
    lim = 0.03 if quick else 0.02
    for r in runs:
        if r["set"]["density_diffusion"] == "fourtakas":
            found = True
            chk.check(f"hydrostatic with Fourtakas diffusion ({r['set']['kernel']}"
                      + (f", alpha {r['set']['alpha']:g}" if r["set"]["alpha"] is not None else "")
                      + ")", r["bed"] < lim, f"bed error {pct(r['bed'])}", f"< {pct(lim)}",
                      "the weight of the water, carried by the bed")
    if not found:
        raise InputError("nothing to compare: give runs that differ in density_diffusion, "
                         "physics.artificial.alpha or the kernel (see the README)")
    return chk.finish()


if __name__ == "__main__":
    sys.exit(run_main(main))

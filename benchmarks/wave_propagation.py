"""How a regular wave's height decays along a flat flume, at a wave case's own resolution, and
what takes the energy (docs/waves.md, "Propagation").

    python benchmarks/wave_propagation.py [--case cases/wavetank_piston.toml] [--only NAME ...]
        [--wavelengths 1 2 3] [--threads 1] [--out runs/wave_propagation]

The flume is the case's (its depth, dx, wave height and period) made flat: the beach is
removed, surface gauges stand at ``--wavelengths`` wavelengths from the paddle, then ``--gap``
wavelengths of flat bed (0.5 by default) and a damping zone one wavelength long end it. Each gauge's height is the mean zero up-crossing height over
``--periods`` waves, from one period after the ramped train reaches it
(:func:`pysphysics.post.validate_waves.measure`); the decay per wavelength is the exponential fit
through the gauges (:func:`pysphysics.post.wave_analysis.height_decay`). Each variant is the
case with ``--set`` overrides, one choice changed at a time; a variant whose run directory
holds a finished result (decay.json) is not run again. The table (markdown) goes to stdout and
``OUT/propagation.md``.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]

#: name -> overrides of the case: what might take the energy, one choice at a time
VARIANTS = {
    "case": [],  # the wave case as it is now (the others: on top of its earlier physics)
    "base": [],
    "alpha_0.005": ["physics.artificial.alpha=0.005"],
    "alpha_0.02": ["physics.artificial.alpha=0.02"],
    "laminar": ["physics.viscosity=laminar"],
    "no_diffusion": ["physics.density_diffusion=none"],
    "molteni_colagrossi": ["physics.density_diffusion=molteni_colagrossi"],
    "symplectic_float64": ["time.integrator=symplectic", "physics.precision=float64"],
    "cfl_0.1": ["time.cfl=0.1"],
    "mdbc": ["boundaries.model=mdbc"],
    # no artificial viscosity between the water and the bed (a friction alpha h c0 / 8 there)
    "wall_factor_0": ["physics.artificial.wall_factor=0.0"],
    # the kernel's neighbour count: the error of SPH's sums at a fixed h/dx does not fall with dx
    # (benchmarks/standing_wave.py: 2.9 % per wavelength at h = 1.7 dx, 0.6 % at 2.5 dx)
    "laminar_h_2.5": ["physics.viscosity=laminar", "resolution.h_factor=2.5"],
    "laminar_antuono_h_2.5": ["physics.viscosity=laminar", "resolution.h_factor=2.5",
                              "physics.density_diffusion=antuono"],
}


def variant_overrides(name: str) -> list[str]:
    """A variant's overrides of the wave case (``validate_waves.on_earlier_physics``)."""
    from pysphysics.post.validate_waves import on_earlier_physics

    return on_earlier_physics(VARIANTS, name)


def flume_overrides(case, wavelengths, periods: int, gap: float = 0.5, damping: float = 1.0,
                    name: str = "") -> list[str]:
    """``--set`` overrides that make ``case``'s flume flat, with gauges at ``wavelengths``
    wavelengths from the paddle and a damping zone ``gap`` wavelengths past the last."""
    from pysphysics.waves import group_velocity, wavenumber

    wm, tank, g = case.wavemaker, case.wavetank, case.fluid.gravity
    wavelength = 2 * math.pi / float(wavenumber(wm.period, tank.depth, g))
    gauges = [n * wavelength for n in wavelengths]
    last = max(gauges)
    cg = float(group_velocity(wm.period, tank.depth, g))
    end = wm.ramp_periods * wm.period + last / cg + (periods + 2.5) * wm.period
    return [f"case.name={name or case.case.name + '_flat'}", f"case.end_time={end:.4f}",
            f"wavetank.length={last + (gap + damping) * wavelength:.4f}",
            "wavetank.beach_slope=0.0", "wavetank.beach_toe=0.0",
            f"wavetank.damping_length={damping * wavelength:.4f}",
            f"gauges.surface_x=[{', '.join(f'{x:.4f}' for x in gauges)}]", "gauges.probe_x=[]",
            "gauges.probe_z=[]", f"gauges.interval={wm.period / 40:.5f}",
            f"output.interval={wm.period:.6f}"]


def run_variant(case_file, name, overrides, wavelengths, periods, out_root, threads,
                gap: float = 0.5) -> dict:
    from pysphysics.io.casefile import load_case
    from pysphysics.post.validate_waves import measure
    from pysphysics.post.wave_analysis import height_decay
    from pysphysics.runner import run_case
    from pysphysics.waves import wavenumber

    base = load_case(case_file, list(overrides))
    case = load_case(case_file, list(overrides) + flume_overrides(
        base, wavelengths, periods, gap=gap, name=f"{base.case.name}_{name}"))
    run_dir = Path(out_root) / case.case.name
    done = run_dir / "decay.json"
    if done.exists():
        return json.loads(done.read_text())
    t0 = time.perf_counter()
    summary = run_case(case, out=run_dir, threads=threads, overwrite=True)
    wall = time.perf_counter() - t0
    wm, depth, g = case.wavemaker, case.wavetank.depth, case.fluid.gravity
    m = measure(run_dir, depth, wm.period, wm.ramp_periods * wm.period, g, periods)
    wavelength = 2 * math.pi / float(wavenumber(wm.period, depth, g))
    x = np.array([s["x"] for s in m["gauges"]])
    heights = np.array([s["height"] for s in m["gauges"]])
    first = np.array([s["first_harmonic_height"] for s in m["gauges"]])
    filtered = np.array([s["filtered_height"] for s in m["gauges"]])
    loss, _, resid = height_decay(x, heights, wavelength)
    loss1, _, _ = height_decay(x, first, wavelength)
    loss_filtered, _, _ = height_decay(x, filtered, wavelength)
    target = wm.wave_height
    result = {"variant": name, "overrides": list(overrides), "dx": case.resolution.dx,
              "depth_particles": depth / case.resolution.dx,
              "height_particles": target / case.resolution.dx,
              "wavelength_particles": wavelength / case.resolution.dx,
              "kh": 2 * math.pi / wavelength * depth, "wavelength": wavelength,
              "target_height": target, "x_over_L": list(x / wavelength),
              "height_over_target": list(heights / target),
              "first_harmonic_over_target": list(first / target),
              "filtered_over_target": list(filtered / target),
              "loss_per_wavelength": loss, "first_harmonic_loss_per_wavelength": loss1,
              "filtered_loss_per_wavelength": loss_filtered,
              "fit_residual": resid, "particles": summary.particles, "steps": summary.steps,
              "wall_time_s": wall, "periods": periods, "gap_wavelengths": gap}
    done.write_text(json.dumps(result, indent=2) + "\n")
    return result


def filtered_loss(result) -> str:
    """The filtered height's loss per wavelength of a result, '-' for one measured before it."""
    loss = result.get("filtered_loss_per_wavelength")
    return "-" if loss is None else f"{100 * loss:.2f} %"


def table(results) -> str:
    rows = [("| variant | overrides | particles per depth / H / L | H/H_target at the gauges | "
             "loss per L (H) | loss per L (2 a1) | loss per L (H filtered at 5 f) | particles | "
             "steps | wall time |"),
            "|---|---|---|---|---|---|---|---|---|---|"]
    for r in results:
        rows.append(
            f"| {r['variant']} | {' '.join(r['overrides']) or '(the case)'} | "
            f"{r['depth_particles']:.0f} / {r['height_particles']:.1f} / "
            f"{r['wavelength_particles']:.0f} | "
            f"{', '.join(f'{v:.3f}' for v in r['height_over_target'])} | "
            f"{100 * r['loss_per_wavelength']:.2f} % | "
            f"{100 * r['first_harmonic_loss_per_wavelength']:.2f} % | "
            f"{filtered_loss(r)} | {r['particles']} | "
            f"{r['steps']} | {r['wall_time_s'] / 60:.1f} min |")
    return "\n".join(rows)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default=str(REPO / "cases" / "wavetank_piston.toml"))
    ap.add_argument("--only", nargs="*", choices=sorted(VARIANTS))
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="an override applied to every variant")
    ap.add_argument("--wavelengths", type=float, nargs="+", default=[1, 2, 3, 4, 5])
    ap.add_argument("--periods", type=int, default=2)
    ap.add_argument("--gap", type=float, default=0.5,
                    help="wavelengths from the last gauge to the damping zone")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--out", default="runs/wave_propagation")
    a = ap.parse_args(argv)
    results = [run_variant(a.case, name, a.set + variant_overrides(name), a.wavelengths, a.periods, a.out,
                           a.threads, a.gap)
               for name in (a.only or VARIANTS)]
    text = table(results)
    Path(a.out).mkdir(parents=True, exist_ok=True)
    (Path(a.out) / "propagation.md").write_text(text + "\n")
    print(text)


if __name__ == "__main__":
    main()

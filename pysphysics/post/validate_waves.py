"""Regular waves from a piston or flap against linear wavemaker theory.

The validation flume (:func:`validation_overrides`) is flat, ``depth_particles`` spacings deep,
with a damping zone one wavelength long at its end. Surface gauges stand from 3 h after the paddle
(clear of its evanescent modes) to one wavelength before the damping zone. At each gauge the waves
are measured by zero up-crossing: the first 4 complete waves starting one period after the fully
ramped wave train reaches it (the ramp's end travels at the group velocity). The mean height over the gauges
is compared with the Biesel target H, and the mean period with the paddle's. Beside it the first
harmonic's height 2 |c1| over the same 4 periods is reported (``first_harmonic_ratio``): that is
what linear theory predicts; the crest-to-trough height of a non-linear wave also holds its
harmonics (at kh = 0.5 and H/h = 1/3 it is 1.2-1.4 times 2 |c1|). And the filtered height
(``filtered_height``): the crest-to-trough height of the window's first five harmonics, the
record low-passed at 5 f, which particle-scale noise on the gauge does not raise
(:func:`pysphysics.post.wave_analysis.harmonic_height`).

Run it with ``python -m pysphysics.post.validate_waves --paddle piston --kh 1.0 [--documented]``
(``--documented``: the depth, settings and gap of docs/waves.md, ``DOCUMENTED_RUNS``) or the slow test
``tests/test_validation_waves.py``; results and a figure go to the run directory.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

from ..io.gauges import SURFACE_FILE, read_gauges
from .wave_analysis import harmonic_amplitudes, harmonic_height, zero_upcrossing_waves

MEASURE_PERIODS = 4
#: harmonics of the window's fit: the first three give the harmonic ratios, all five the filtered
#: height (:func:`pysphysics.post.wave_analysis.harmonic_height`)
FILTER_HARMONICS = 5

#: the wave cases' physics until the standing-wave study of docs/waves.md (artificial viscosity
#: alpha = 0.01 on fluid and walls, Fourtakas diffusion, h = 1.7 dx, c0 = 10 sqrt(gh)), with
#: which the runs of DOCUMENTED_RUNS and the propagation tables were measured, symplectic in
#: float64 unless a run says otherwise; the cases now run water's viscosity, Antuono's diffusion,
#: h = 2.5 dx, c0 = 15 sqrt(gh), Verlet in float32
EARLIER_WAVE_PHYSICS = ("physics.viscosity=artificial", "physics.artificial.alpha=0.01",
                        "physics.density_diffusion=fourtakas", "resolution.h_factor=1.7",
                        "fluid.c0_coefficient=10.0", "time.integrator=symplectic",
                        "physics.precision=float64")


#: The runs of docs/waves.md, by (paddle, kh): particles per depth, extra case overrides, and the
#: wavelengths from the last gauge to the damping zone. kh = 1 and 0.5 ran with Verlet in float32
#: (2.1x faster than symplectic in float64 on the flume); the piston at kh = 0.5 at 30 particles per
#: depth (0.42x the cost of 40: its flume is 4 wavelengths of 12.6 h). The flap at kh = 0.5 at 45
#: per depth (H/h = 0.22, nearer linear theory than 0.33 at 30), second order, and 2.5 wavelengths
#: from the gauges to the damping zone, so that what the zone reflects reaches the gauges only at
#: the end of their window (with 1 wavelength it came back mid-window and the heights grew).
FAST = ("time.integrator=verlet", "physics.precision=float32")
DOCUMENTED_RUNS = {
    ("piston", 2.0): (40, EARLIER_WAVE_PHYSICS, 1.0),
    ("flap", 2.0): (40, EARLIER_WAVE_PHYSICS, 1.0),
    ("piston", 1.0): (40, EARLIER_WAVE_PHYSICS + FAST, 1.0),
    ("flap", 1.0): (40, EARLIER_WAVE_PHYSICS + FAST, 1.0),
    ("piston", 0.5): (30, EARLIER_WAVE_PHYSICS + FAST, 1.0),
    ("flap", 0.5): (45, EARLIER_WAVE_PHYSICS + FAST + ("wavemaker.order=2",), 2.5),
}
#: the shortened flume (half a wavelength to the damping zone, 2 waves a gauge, Verlet in
#: float32) with the cases' own physics, measured in docs/waves.md ("Where the goals of issue 21
#: stand"): (paddle, kh) -> (particles per depth, overrides, gap, waves per gauge, H/H_target)
CASE_PHYSICS_RUNS = {
    ("piston", 2.0): (40, FAST, 0.5, 2, 0.968), ("flap", 2.0): (40, FAST, 0.5, 2, 0.964),
}


def on_earlier_physics(variants: dict, name: str) -> list[str]:
    """The overrides of variant ``name`` of a wave-case study (``variants``: name -> overrides):
    on top of ``EARLIER_WAVE_PHYSICS``, with which such tables were measured, except "case",
    the case as it is now."""
    extra = list(variants[name])
    return extra if name == "case" else [*EARLIER_WAVE_PHYSICS, *extra]


def validation_overrides(paddle: str, kh: float, dx: float = 0.005, depth_particles: int = 40,
                         height_particles: int = 10, g: float = 9.81, stretch: float = 0.25,
                         gap: float = 1.0, damping: float = 1.0, n_gauges: int = 5,
                         measure_periods: float = MEASURE_PERIODS, name: str = "") -> list[str]:
    """``--set`` overrides of ``cases/wavetank_<paddle>.toml`` that build the validation flume:
    gauges over ``stretch`` wavelengths from 3 h, then ``gap`` wavelengths to a damping zone
    ``damping`` wavelengths long; the run lasts until ``measure_periods`` waves after the ramped
    train has passed the last gauge. ``name``: the case name (default waves_<paddle>_kh<kh>)."""
    from ..waves import group_velocity, period_from_kh

    h = depth_particles * dx
    height = height_particles * dx
    period = float(period_from_kh(kh, h, g))
    wavelength = 2 * math.pi * h / kh
    first, last = 3 * h, 3 * h + stretch * wavelength
    damping = damping * wavelength
    length = last + gap * wavelength + damping
    cg = float(group_velocity(period, h, g))
    ramp = 2.0
    # 4 complete zero up-crossing waves need up to 5 periods after the start of the window
    end = ramp * period + last / cg + (measure_periods + 2.5) * period
    gauges = np.linspace(first, last, n_gauges)
    return [
        f"case.name={name or f'waves_{paddle}_kh{kh:g}'}", f"case.end_time={end:.4f}",
        f"wavetank.length={length:.4f}", f"wavetank.depth={h:.6g}",
        f"wavetank.tank_height={2 * h:.6g}", "wavetank.beach_slope=0.0",
        f"wavetank.damping_length={damping:.4f}",
        f"wavemaker.paddle={paddle}", "wavemaker.motion=regular", f"wavemaker.period={period:.6f}",
        f"wavemaker.wave_height={height:.6g}", "wavemaker.stroke=0.0",
        f"wavemaker.ramp_periods={ramp}",
        f"gauges.surface_x=[{', '.join(f'{x:.4f}' for x in gauges)}]", "gauges.probe_x=[]",
        "gauges.probe_z=[]", f"gauges.interval={period / 40:.5f}",
        f"resolution.dx={dx:g}", f"output.interval={period:.6f}",
    ]


def gauge_windows(run_dir, depth: float, period: float, ramp_time: float, g: float = 9.81):
    """(time, [(x, t0, eta)]) of a run's surface gauges, t0 the start of each gauge's measuring
    window: one period after the end of the ramp, travelling at the group velocity, reaches it."""
    from ..waves import group_velocity

    series = read_gauges(Path(run_dir) / "gauges" / SURFACE_FILE)
    cg = float(group_velocity(period, depth, g))
    out = []
    for name, eta in series.columns.items():
        x = float(name.rsplit("=", 1)[1])
        out.append((x, ramp_time + x / cg + period, eta))
    return series.time, out


def measure(run_dir, depth: float, period: float, ramp_time: float, g: float = 9.81,
            periods: int = MEASURE_PERIODS) -> dict:
    """Mean height and period at every surface gauge of a run over the first ``periods`` waves
    of each gauge's window (see module docstring)."""
    time, windows = gauge_windows(run_dir, depth, period, ramp_time, g)
    gauges = []
    for x, t0, eta in windows:
        stats = zero_upcrossing_waves(time, eta, t0)
        heights = stats.heights[:periods]  # the first complete waves after t0
        wave_periods = stats.periods[:periods]
        # what linear theory predicts is the first harmonic: 2 |c1| over the same periods
        c = harmonic_amplitudes(time, eta, period, t0, periods, harmonics=FILTER_HARMONICS)
        gauges.append({"x": x, "t_start": t0, "height": float(np.mean(heights)),
                       "period": float(np.mean(wave_periods)), "waves": int(heights.size),
                       "first_harmonic_height": float(2 * abs(c[0])),
                       "filtered_height": harmonic_height(c),
                       "harmonic_ratios": [float(abs(c[1]) / abs(c[0])),
                                           float(abs(c[2]) / abs(c[0]))]})
    return {"gauges": gauges,
            "height": float(np.mean([s["height"] for s in gauges])),
            "period": float(np.mean([s["period"] for s in gauges])),
            "first_harmonic_height": float(np.mean([s["first_harmonic_height"] for s in gauges])),
            "filtered_height": float(np.mean([s["filtered_height"] for s in gauges])),
            "waves_per_gauge": min(s["waves"] for s in gauges)}


def plot(run_dir, result: dict, out):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    series = read_gauges(Path(run_dir) / "gauges" / SURFACE_FILE)
    depth, target = result["depth"], result["target_height"]
    fig, axes = plt.subplots(len(series.columns), 1, figsize=(9, 1.2 + 1.3 * len(series.columns)),
                             sharex=True, squeeze=False)
    for ax, (name, eta), gauge in zip(axes[:, 0], series.columns.items(), result["gauges"]):
        ax.plot(series.time, eta - depth, lw=0.9)
        for s in (0.5, -0.5):
            ax.axhline(s * target, color="k", ls="--", lw=0.6)
        ax.axvspan(gauge["t_start"], gauge["t_start"] + (result["measure_periods"] + 0.5) * result["period_target"],
                   color="C2", alpha=0.12)
        ax.set_ylabel("eta [m]")
        ax.text(0.01, 0.82, f"x = {gauge['x']:.3f} m: H = {gauge['height'] * 1e3:.1f} mm",
                transform=ax.transAxes, fontsize=8)
    axes[-1, 0].set_xlabel("time [s]")
    axes[0, 0].set_title(f"{result['paddle']}, kh = {result['kh']:g}: H/H_target = "
                         f"{result['height_ratio']:.3f}, T/T_paddle = {result['period_ratio']:.4f} "
                         f"(dashed: +-H_target/2; shaded: measured)", fontsize=9)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def run_validation(paddle: str, kh: float, out_root="runs/validation_waves", threads=None,
                   dx: float = 0.005, depth_particles: int = 40, case_file=None,
                   extra_overrides=(), gap: float = 1.0,
                   measure_periods: int = MEASURE_PERIODS, height_particles: int = 10) -> dict:
    """Run the validation flume and compare with theory; writes result.json and waves.png.

    ``extra_overrides`` (``--set`` strings, e.g. ``time.integrator=verlet``) are applied after the
    flume's own and recorded in the result; ``gap``: wavelengths from the last gauge to the damping
    zone (see :func:`validation_overrides`); ``measure_periods``: waves measured per gauge (the
    run ends when they have passed the last gauge); ``height_particles``: the target height in
    spacings."""
    import time

    from ..io.casefile import load_case
    from ..runner import run_case

    root = Path(__file__).resolve().parents[2]
    case_file = case_file or root / "cases" / f"wavetank_{paddle}.toml"
    overrides = validation_overrides(paddle, kh, dx, depth_particles, height_particles, gap=gap,
                                     measure_periods=measure_periods) + list(extra_overrides)
    case = load_case(case_file, overrides)
    run_dir = Path(out_root) / case.case.name
    t0 = time.perf_counter()
    summary = run_case(case, out=run_dir, threads=threads, overwrite=True)
    wall = time.perf_counter() - t0
    wm, depth = case.wavemaker, case.wavetank.depth
    m = measure(run_dir, depth, wm.period, wm.ramp_periods * wm.period, case.fluid.gravity,
                measure_periods)
    result = {"paddle": paddle, "kh": kh, "depth": depth, "dx": case.resolution.dx,
              "target_height": wm.wave_height, "period_target": wm.period,
              "height_ratio": m["height"] / wm.wave_height, "period_ratio": m["period"] / wm.period,
              "first_harmonic_ratio": m["first_harmonic_height"] / wm.wave_height,
              "filtered_height_ratio": m["filtered_height"] / wm.wave_height,
              "order": wm.order, "gap_wavelengths": gap, "measure_periods": measure_periods,
              "boundary_model": case.boundaries.model,
              "integrator": case.time.integrator, "precision": case.physics.precision,
              "extra_overrides": list(extra_overrides), "particles": summary.particles, "steps": summary.steps, "wall_time_s": wall,
              "particle_steps_per_s": summary.particle_steps_per_second, **m}
    (run_dir / "result.json").write_text(json.dumps(result, indent=2, default=float) + "\n")
    plot(run_dir, result, run_dir / "waves.png")
    return result


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--paddle", choices=["piston", "flap"], required=True)
    ap.add_argument("--kh", type=float, required=True)
    ap.add_argument("--dx", type=float, default=0.005)
    ap.add_argument("--depth-particles", type=int, default=40)
    ap.add_argument("--threads", type=int)
    ap.add_argument("--gap", type=float,
                    help="wavelengths from the last gauge to the damping zone (default 1, or the "
                         "documented run's)")
    ap.add_argument("--measure-periods", type=int, default=MEASURE_PERIODS,
                    help="waves measured per gauge (default %(default)s); fewer end the run sooner")
    ap.add_argument("--out", default="runs/validation_waves")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="extra case override, e.g. --set time.integrator=verlet")
    ap.add_argument("--documented", action="store_true",
                    help="the depth, overrides and gap of docs/waves.md for this paddle and kh "
                         "(2, 1 or 0.5)")
    a = ap.parse_args(argv)
    depth, extra, gap = a.depth_particles, list(a.set), 1.0
    if a.documented:
        if (a.paddle, a.kh) not in DOCUMENTED_RUNS:
            kh = sorted({k for _, k in DOCUMENTED_RUNS})
            ap.error(f"--documented: docs/waves.md has kh = {kh}, not {a.kh:g}")
        depth, documented, gap = DOCUMENTED_RUNS[(a.paddle, a.kh)]
        extra = list(documented) + extra
    gap = a.gap if a.gap is not None else gap
    r = run_validation(a.paddle, a.kh, a.out, a.threads, a.dx, depth, extra_overrides=extra,
                       gap=gap, measure_periods=a.measure_periods)
    print(json.dumps({k: v for k, v in r.items() if k != "gauges"}, indent=2, default=float))


if __name__ == "__main__":
    main()

"""The free second harmonic a paddle radiates, measured in the flume, against wavemaker theory.

A first-order paddle radiates, beside the Stokes wave it aims at, a free wave at twice its
frequency that travels at its own speed (Madsen 1971; Schaffer 1996); second-order generation
(``wavemaker.order = 2``) is meant to cancel it. This runs a flat flume (kh = 0.5 by default, a
moderate wave inside the second-order range: Ursell number below 26) with gauges over a quarter
of the beat length 2 pi / (k_free - 2k), takes the complex amplitudes of the first and second
harmonics at every gauge over 3 periods once the ramped train has passed (``harmonic_amplitudes``),
and splits the second harmonic into a bound part, which follows the local first harmonic as c1^2,
and a free wave at k_free (``free_second_harmonic``).
The measured free amplitude is compared with the theory's for the same paddle
(``second_order_paddle(...).free_elevation``: the first-order paddle's free wave, or what is left
with the correction).

    python -m pysphysics.post.validate_second_order --paddle piston --order 1
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from .validate_waves import gauge_windows, validation_overrides
from .wave_analysis import bound_and_free, free_second_harmonic, harmonic_amplitudes

PERIODS = 3
BEAT_FRACTION = 0.25  # of the beat length, spanned by the gauges
#: The flume: kh = 0.5, 20 particles per depth, H/h = 0.15 (Ursell number 23.7).
SETTINGS = dict(kh=0.5, dx=0.01, depth_particles=20, height_particles=3)


def run(paddle: str, order: int, out_root="runs/second_order", threads=None, extra=()) -> dict:
    from ..io.casefile import load_case
    from ..runner import run_case
    from ..waves import period_from_kh, wavenumber

    kh = SETTINGS["kh"]
    root = Path(__file__).resolve().parents[2]
    h = SETTINGS["depth_particles"] * SETTINGS["dx"]
    period = float(period_from_kh(kh, h))
    k, k_free = kh / h, float(wavenumber(period / 2, h))
    beat = 2 * np.pi / (k_free - 2 * k)
    ov = validation_overrides(paddle, kh, SETTINGS["dx"], SETTINGS["depth_particles"],
                              SETTINGS["height_particles"], stretch=BEAT_FRACTION * beat * k / (2 * np.pi),
                              gap=0.5, damping=0.75, n_gauges=9, measure_periods=PERIODS,
                              name=f"{paddle}_order{order}")
    ov += [f"wavemaker.order={order}", *extra]
    case = load_case(root / "cases" / f"wavetank_{paddle}.toml", ov)
    run_dir = Path(out_root) / case.case.name
    summary = run_case(case, out=run_dir, threads=threads, overwrite=True)
    return analyse(run_dir, paddle, order, case, summary)


def analyse(run_dir, paddle, order, case, summary=None) -> dict:
    from ..waves import second_order_paddle, stokes2_b2, wavenumber

    wm, h = case.wavemaker, case.wavetank.depth
    period, height = wm.period, wm.wave_height
    k = float(wavenumber(period, h))
    k_free = float(wavenumber(period / 2, h))
    time, windows = gauge_windows(run_dir, h, period, wm.ramp_periods * period,
                                  case.fluid.gravity)
    xs, c1, c2 = [], [], []
    for x, t0, eta in windows:
        c = harmonic_amplitudes(time, eta, period, t0, PERIODS)
        xs.append(x)
        c1.append(c[0])
        c2.append(c[1])
    xs, c1, c2 = np.array(xs), np.array(c1), np.array(c2)
    a1 = float(np.mean(np.abs(c1)))
    beta, free, resid = free_second_harmonic(xs, c1, c2, k_free)
    bound_const, free_const, resid_const = bound_and_free(xs, c2, 2 * k, k_free)
    # theory, scaled to the measured first harmonic (both parts go as a1^2)
    scale = (a1 / (0.5 * height)) ** 2
    theory = second_order_paddle(height, period, h, paddle, wm.hinge_depth)
    free_theory = abs(theory.free_elevation(theory.x2 if order == 2 else 0.0)) * scale
    free_first_order = abs(theory.free_elevation(0.0)) * scale
    result = {
        "paddle": paddle, "order": order, "kh": k * h, "depth": h, "height_target": height,
        "ursell": height * (2 * np.pi / k) ** 2 / h ** 3,
        "a1": a1, "a1_over_target": a1 / (0.5 * height),
        "bound_a2": abs(beta) * a1 ** 2, "bound_a2_stokes": k * a1 ** 2 * float(stokes2_b2(k * h)),
        "free_a2": abs(free), "free_a2_theory": free_theory,
        "free_a2_first_order_theory": free_first_order, "fit_residual": resid,
        # the same split with a bound wave of constant amplitude (reads a1's drift as free wave)
        "constant_bound_a2": abs(bound_const), "constant_bound_free_a2": abs(free_const),
        "constant_bound_fit_residual": resid_const,
        "gauges_x": xs.tolist(), "c1_abs": np.abs(c1).tolist(), "c2_abs": np.abs(c2).tolist(),
    }
    if summary is not None:
        result.update(particles=summary.particles, steps=summary.steps,
                      particle_steps_per_s=summary.particle_steps_per_second)
    (Path(run_dir) / "harmonics.json").write_text(json.dumps(result, indent=2) + "\n")
    return result


def plot(results: list[dict], out):
    """Second-harmonic amplitude |c2| along the flume, order 1 against order 2, per paddle."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paddles = sorted({r["paddle"] for r in results}, reverse=True)
    fig, axes = plt.subplots(1, len(paddles), figsize=(5 * len(paddles), 3.6), squeeze=False,
                             sharey=True)
    for ax, paddle in zip(axes[0], paddles):
        for r in sorted((r for r in results if r["paddle"] == paddle), key=lambda r: r["order"]):
            x = np.asarray(r["gauges_x"]) / r["depth"]
            ax.plot(x, np.asarray(r["c2_abs"]) * 1e3, "o-",
                    label=f"order {r['order']}: free {r['free_a2'] * 1e3:.2f} mm "
                          f"(theory, order 1: {r['free_a2_first_order_theory'] * 1e3:.2f})")
        mine = [r for r in results if r["paddle"] == paddle]
        ax.axhline(mine[0]["bound_a2_stokes"] * 1e3, color="k", ls="--", lw=0.8,
                   label="Stokes bound a2 (order 1's a1)")
        ax.set_title(f"{paddle}, kh = {results[0]['kh']:.2g}, H/h = "
                     f"{results[0]['height_target'] / results[0]['depth']:.2g}", fontsize=9)
        ax.set_xlabel("x / h")
        ax.legend(fontsize=7)
    axes[0, 0].set_ylabel("second harmonic |c2| [mm]")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--paddle", choices=["piston", "flap"], required=True)
    ap.add_argument("--order", type=int, choices=[1, 2], required=True)
    ap.add_argument("--threads", type=int)
    ap.add_argument("--out", default="runs/second_order")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--analyse", metavar="RUNDIR", help="analyse a finished run instead of running")
    a = ap.parse_args(argv)
    if a.analyse:
        from ..io.casefile import load_case

        r = analyse(a.analyse, a.paddle, a.order, load_case(Path(a.analyse) / "case.toml"))
    else:
        r = run(a.paddle, a.order, a.out, a.threads, a.set)
    print(json.dumps({k: v for k, v in r.items() if not isinstance(v, list)}, indent=2))


if __name__ == "__main__":
    main()

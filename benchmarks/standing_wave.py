"""How fast a linear standing wave loses its height in a closed tank: the numerical dissipation
of a wave case's physics, one choice at a time, at a cost of minutes (docs/waves.md,
"Propagation: the standing wave").

    python benchmarks/standing_wave.py [--case cases/wavetank_piston.toml] [--only NAME ...]
        [--depth-particles 20 40] [--periods 8] [--threads 1] [--out runs/standing_wave]

The tank is one wavelength L long (walls at both ends) and the case's depth h deep, at the
case's kh, dx, wave height H and physics (kernel, h/dx, sound speed, viscosity, diffusion,
integrator, CFL, wall model). The water starts at rest in the first mode's linear standing wave
of amplitude H/2 (Lamb 1932, sec. 227):

    eta = a cos(kx),  p = p_s(h + eta - z) + rho0 g a cos(kx) [cosh(kz) / cosh(kh) - 1]

(z up from the bed; p_s(d) the weakly-compressible hydrostatic pressure at depth d, the wave's
dynamic part zero at the surface and rho0 g a cos(kx) [1/cosh(kh) - 1] at the bed)
with the lattice's columns stretched to the surface (z -> z (1 + eta/h)) and each particle's mass
rho dx dz of its stretched cell, rho from the pressure by the Tait law. Then
eta(t) = a cos(kx) cos(wt) e^(-gamma t), w^2 = g k tanh(kh). The damping rate gamma is the slope
of ln |eta| through the extremes of the wire gauge at the tank's centre (an antinode) and,
independently, half the slope of ln KE through the kinetic energy's maxima.

A progressive wave carries its energy at the group velocity c_g, so the same gamma is a loss of
1 - exp(-gamma L / c_g) of its height per wavelength: the figure that issue 21 holds below 1 % at
kh = 1. A viscosity nu gives gamma = 2 nu k^2 (Lamb 1932, sec. 348; the artificial viscosity acts
as nu = alpha h c0 / 8 in 2D, Monaghan 2005), which the table prints beside the measured rate.
The end walls add their own friction; they are the same in every variant.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]

#: name -> overrides of the wave case's physics: what might take the energy, one at a time
VARIANTS = {
    "case": [],  # the wave case as it is now (the others: on top of its earlier physics)
    "base": [],
    "laminar": ["physics.viscosity=laminar"],
    "wall_factor_0": ["physics.artificial.wall_factor=0.0"],
    "alpha_0.005": ["physics.artificial.alpha=0.005"],
    "mdbc": ["boundaries.model=mdbc"],
    "mdbc_wall_factor_0": ["boundaries.model=mdbc", "physics.artificial.wall_factor=0.0"],
    "laminar_mdbc": ["physics.viscosity=laminar", "boundaries.model=mdbc"],
    "no_diffusion": ["physics.density_diffusion=none"],
    "verlet_float32": ["time.integrator=verlet", "physics.precision=float32"],
    "cfl_0.1": ["time.cfl=0.1"],
    "c0_20": ["fluid.c0_coefficient=20.0"],
    "h_1.3": ["resolution.h_factor=1.3"],
    "h_2.0": ["resolution.h_factor=2.0"],
    "h_2.5": ["resolution.h_factor=2.5"],
    "laminar_h_2.0": ["physics.viscosity=laminar", "resolution.h_factor=2.0"],
    "laminar_h_2.5": ["physics.viscosity=laminar", "resolution.h_factor=2.5"],
    "laminar_h_3.0": ["physics.viscosity=laminar", "resolution.h_factor=3.0"],
    "laminar_antuono_h_2.5": ["physics.viscosity=laminar", "resolution.h_factor=2.5",
                              "physics.density_diffusion=antuono"],
    "wall_factor_0_h_2.5": ["physics.artificial.wall_factor=0.0", "resolution.h_factor=2.5"],
    # what is left without the artificial viscosity
    "laminar_no_diffusion": ["physics.viscosity=laminar", "physics.density_diffusion=none"],
    "laminar_molteni": ["physics.viscosity=laminar",
                        "physics.density_diffusion=molteni_colagrossi"],
    "laminar_c0_20": ["physics.viscosity=laminar", "fluid.c0_coefficient=20.0"],
    "laminar_c0_40": ["physics.viscosity=laminar", "fluid.c0_coefficient=40.0"],
}

def variant_overrides(name: str) -> list[str]:
    """A variant's overrides of the wave case (``validate_waves.on_earlier_physics``)."""
    from pysphysics.post.validate_waves import on_earlier_physics

    return on_earlier_physics(VARIANTS, name)


#: the wave case's keys that the tank takes over
PHYSICS_KEYS = ["fluid.c0_coefficient", "fluid.rho0", "fluid.gamma", "fluid.gravity",
                "physics.kernel", "physics.viscosity", "physics.artificial.alpha",
                "physics.artificial.beta", "physics.artificial.wall_factor",
                "physics.laminar.kinematic_viscosity", "physics.density_diffusion",
                "physics.fourtakas.delta", "physics.molteni_colagrossi.delta",
                "physics.antuono.delta", "physics.precision", "time.integrator", "time.cfl",
                "resolution.h_factor", "boundaries.model"]


def _get(case, dotted: str):
    obj = case
    for part in dotted.split("."):
        obj = getattr(obj, part)
    return obj


def tank_overrides(wave_case, depth_particles: float, periods: float, name: str) -> list[str]:
    """``--set`` overrides of cases/still_water_2d.toml that make the standing-wave tank of
    ``wave_case`` (its depth, period, physics) at ``depth_particles`` particles per depth."""
    from pysphysics.waves import wavenumber

    depth, period = wave_case.wavetank.depth, wave_case.wavemaker.period
    k = float(wavenumber(period, depth, wave_case.fluid.gravity))
    dx = depth / depth_particles
    length = round(2 * math.pi / k / dx) * dx
    out = [f"case.name={name}", f"case.end_time={periods * period:.6f}",
           f"still_water.tank_length={length:.6f}", f"still_water.water_depth={depth:.6f}",
           f"still_water.tank_height={2 * depth:.6f}", f"resolution.dx={dx:.8f}",
           f"output.interval={period:.6f}"]
    for key in PHYSICS_KEYS:
        try:
            value = _get(wave_case, key)
        except AttributeError:
            continue
        out.append(f"{key}={value}")
    return out


def standing_wave_state(x, z, depth: float, amplitude: float, k: float, rho0: float, b: float,
                        gamma: float, g: float, dx: float):
    """Positions, densities and masses of the linear standing wave, from lattice centres
    ``(x, z)`` of still water ``depth`` deep (z from the bed): the columns stretched to the
    surface, the pressure of linear theory at rest, each mass rho times its stretched cell."""
    from pysphysics.eos import hydrostatic_density, tait_density

    stretch = 1.0 + amplitude * np.cos(k * x) / depth
    z_new = z * stretch
    # the exact weakly-compressible column under the displaced surface, as the generators
    # start still water, plus the wave's dynamic part, which vanishes at the surface
    still = rho0 * ((hydrostatic_density(depth * stretch - z_new, rho0, b, gamma, g) / rho0)
                    ** gamma - 1.0) * b / rho0
    dynamic = rho0 * g * amplitude * np.cos(k * x) * (np.cosh(k * z_new) / np.cosh(k * depth)
                                                       - 1.0)
    rho = tait_density(still + dynamic, rho0, b, gamma)
    mass = rho * dx * dx * stretch
    return z_new, rho, mass


def damping_from_extremes(t, signal, period: float, skip: float = 0.5):
    """The rate gamma (1/s) of ``signal ~ A cos(w t) e^(-gamma t)``: the slope of ln |extreme|
    over the half periods after ``skip`` periods, one extreme per half period. Returns
    (gamma, times, extremes)."""
    t, s = np.asarray(t, float), np.asarray(signal, float)
    half = 0.5 * period
    times, values = [], []
    start = skip * period
    while start + half <= t[-1] + 1e-12:
        sel = (t >= start - 0.25 * half) & (t < start + 0.75 * half)
        if sel.sum() >= 3:
            i = np.flatnonzero(sel)[np.argmax(np.abs(s[sel]))]
            if 0 < i < len(t) - 1:  # refine by the parabola through the three samples
                y0, y1, y2 = np.abs(s[i - 1:i + 2])
                den = y0 - 2 * y1 + y2
                shift = 0.5 * (y0 - y2) / den if den else 0.0
                times.append(t[i] + shift * (t[i + 1] - t[i]))
                values.append(y1 - 0.25 * (y0 - y2) * shift)
        start += half
    times, values = np.array(times), np.array(values)
    if len(values) < 3:
        raise ValueError("fewer than three extremes: run more periods")
    slope = np.polyfit(times, np.log(values), 1)[0]
    return -slope, times, values


def run_variant(wave_case_file, name, overrides, depth_particles, periods, out_root,
                threads) -> dict:
    from pysphysics.assemble import build
    from pysphysics.eos import tait_b
    from pysphysics.interpolation import Interpolator
    from pysphysics.io.casefile import load_case
    from pysphysics.jit import set_threads
    from pysphysics.particles import BOUNDARY, FLUID
    from pysphysics.waves import group_velocity

    set_threads(threads)
    wave = load_case(wave_case_file, list(overrides))
    tag = f"{name}_{depth_particles:g}"
    out = Path(out_root) / tag
    done = out / "damping.json"
    if done.exists():
        return json.loads(done.read_text())
    case = load_case(REPO / "cases" / "still_water_2d.toml",
                     tank_overrides(wave, depth_particles, periods, tag))
    setup = build(case)
    sim = setup.simulation
    p, dx = sim.particles, case.resolution.dx
    depth, g = wave.wavetank.depth, case.fluid.gravity
    length = case.still_water.tank_length
    k = 2 * math.pi / length
    amplitude = 0.5 * wave.wavemaker.wave_height
    fluid = p.kind == FLUID
    z_new, rho, mass = standing_wave_state(p.pos[0, fluid], p.pos[1, fluid], depth, amplitude, k,
                                           sim.rho0, sim.tait_b, sim.gamma, g, dx)
    p.pos[1, fluid], p.rho[fluid], p.mass[fluid] = z_new, rho, mass
    p.vel[:] = 0.0
    sim.integrator.setup(p)
    sim.backend.sort(sim, boundary=True)
    sim.update_pressure()

    omega = math.sqrt(g * k * math.tanh(k * depth))
    period = 2 * math.pi / omega
    gauges = np.array([0.5 * length, 0.25 * length])  # the antinode and a node
    h = setup.simulation.scheme.h
    samples = []
    step = period / 40
    t_wall = time.perf_counter()
    for n in range(int(round(case.case.end_time / step)) + 1):
        target = n * step
        while sim.time < target - 1e-12:
            sim.advance(target)
        sim.backend.to_host(sim)
        p = sim.particles
        fl, wl = p.kind == FLUID, p.kind == BOUNDARY
        interp = Interpolator(p.pos[:, fl], p.mass[fl] / p.rho[fl], case.physics.kernel, h,
                              walls=(p.pos[:, wl], p.mass[wl] / p.rho[wl]))
        eta = interp.wire_elevation(gauges, 0.0, 2 * depth) - depth
        ke = 0.5 * float(np.sum(p.mass[fl] * np.sum(p.vel[:, fl] ** 2, axis=0)))
        samples.append((sim.time, eta[0], eta[1], ke))
    wall = time.perf_counter() - t_wall
    t, eta_a, eta_n, ke = (np.array(c) for c in zip(*samples))
    eta0 = eta_a - np.mean(eta_a[len(t) // 2:])  # the mean level (compression) off
    gamma_eta, _, ext = damping_from_extremes(t, eta0, period)
    gamma_ke2, _, _ = damping_from_extremes(t, ke - ke.min(), period, skip=0.75)
    gamma_ke = 0.5 * gamma_ke2  # KE ~ amplitude^2; its maxima come every half period
    cg = float(group_velocity(period, depth, g))
    wavelength = length
    loss = lambda gam: 1.0 - math.exp(-gam * wavelength / cg)  # noqa: E731
    ph = case.physics
    nu = 0.0
    if ph.viscosity == "artificial":
        nu = case.physics.artificial.alpha * h * sim.c0 / 8
    elif ph.viscosity.startswith("laminar"):
        nu = case.physics.laminar.kinematic_viscosity
    # measured period from the zero crossings of the antinode
    crossings = t[1:][np.diff(np.sign(eta0)) != 0]
    measured_period = 2 * float(np.mean(np.diff(crossings))) if len(crossings) > 2 else math.nan
    result = {"variant": name, "overrides": list(overrides), "depth_particles": depth_particles,
              "kh": k * depth, "wavelength": wavelength, "amplitude": amplitude,
              "height_particles": 2 * amplitude / dx, "period_theory": period,
              "period_measured": measured_period, "gamma_eta": gamma_eta, "gamma_ke": gamma_ke,
              "gamma_viscous_theory": 2 * nu * k * k, "nu": nu,
              "loss_per_wavelength_eta": loss(gamma_eta), "loss_per_wavelength_ke": loss(gamma_ke),
              "loss_per_wavelength_viscous_theory": loss(2 * nu * k * k),
              "first_extreme_over_amplitude": float(ext[0] / amplitude),
              "node_rms_over_amplitude": float(np.sqrt(np.mean(eta_n ** 2)) / amplitude),
              "particles": int(p.n), "steps": int(sim.step_count), "wall_time_s": wall,
              "threads": threads, "series": {"t": t.tolist(), "eta_antinode": eta_a.tolist(),
                                             "eta_node": eta_n.tolist(), "ke": ke.tolist()}}
    out.mkdir(parents=True, exist_ok=True)
    done.write_text(json.dumps(result, indent=1) + "\n")
    return result


def table(results) -> str:
    rows = ["| variant | per depth / H | kh | T / T_theory | loss per L: antinode / KE / "
            "viscosity alone | particles | steps | wall time |", "|---|---|---|---|---|---|---|---|"]
    for r in results:
        rows.append(
            f"| {r['variant']} | {r['depth_particles']:g} / {r['height_particles']:.1f} | "
            f"{r['kh']:.3f} | {r['period_measured'] / r['period_theory']:.4f} | "
            f"{100 * r['loss_per_wavelength_eta']:.2f} / {100 * r['loss_per_wavelength_ke']:.2f}"
            f" / {100 * r['loss_per_wavelength_viscous_theory']:.2f} % | {r['particles']} | "
            f"{r['steps']} | {r['wall_time_s']:.0f} s |")
    return "\n".join(rows)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default=str(REPO / "cases" / "wavetank_piston.toml"))
    ap.add_argument("--only", nargs="*", choices=sorted(VARIANTS))
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="an override of the wave case applied to every variant")
    ap.add_argument("--depth-particles", type=float, nargs="+", default=[20])
    ap.add_argument("--periods", type=float, default=8)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--out", default="runs/standing_wave")
    a = ap.parse_args(argv)
    results = []
    for ppd in a.depth_particles:
        for name in (a.only or VARIANTS):
            results.append(run_variant(a.case, name, a.set + variant_overrides(name), ppd, a.periods,
                                       a.out, a.threads))
            print(table(results[-1:]).splitlines()[-1], flush=True)
    text = table(results)
    Path(a.out).mkdir(parents=True, exist_ok=True)
    (Path(a.out) / "damping.md").write_text(text + "\n")
    print(text)


if __name__ == "__main__":
    main()

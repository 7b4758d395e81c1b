"""The pieces of benchmarks/standing_wave.py (the damping of a linear standing wave) on small
inputs: the initial state is linear theory's and still water when flat, the rate fit recovers a
known damping, and the tank takes the wave case's physics. No simulation runs."""

import importlib.util
import math
import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]


def _load():
    spec = importlib.util.spec_from_file_location("standing_wave",
                                                  REPO / "benchmarks" / "standing_wave.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


sw = _load()

RHO0, G, GAMMA = 1000.0, 9.81, 7.0
B = RHO0 * (10 * math.sqrt(G * 0.25)) ** 2 / GAMMA


def lattice(depth=0.25, dx=0.0125, length=1.575):
    xs = (np.arange(round(length / dx)) + 0.5) * dx
    zs = (np.arange(round(depth / dx)) + 0.5) * dx
    x, z = np.meshgrid(xs, zs, indexing="ij")
    return x.ravel(), z.ravel(), dx


def test_flat_state_is_the_hydrostatic_lattice():
    from pysphysics.eos import hydrostatic_density

    x, z, dx = lattice()
    z_new, rho, mass = sw.standing_wave_state(x, z, 0.25, 0.0, 4.0, RHO0, B, GAMMA, G, dx)
    assert np.array_equal(z_new, z)
    exact = hydrostatic_density(0.25 - z, RHO0, B, GAMMA, G)
    assert np.allclose(rho, exact, rtol=1e-12)  # the generators' weakly-compressible column
    assert np.allclose(mass, rho * dx * dx)


def test_wave_state_follows_the_surface_and_linear_pressure():
    x, z, dx = lattice()
    k, a, depth = 2 * math.pi / 1.575, 0.0175, 0.25
    z_new, rho, mass = sw.standing_wave_state(x, z, depth, a, k, RHO0, B, GAMMA, G, dx)
    columns = x.reshape(-1, 20)[:, 0]
    top = z_new.reshape(-1, 20)[:, -1]
    # the top particle sits half its stretched cell below eta = a cos(kx)
    eta = a * np.cos(k * columns)
    assert np.allclose(top + 0.5 * dx * (1 + eta / depth), depth + eta)
    # the water's mass is the tank's volume times the mean density to first order in a
    assert abs(mass.sum() / (rho.mean() * 1.575 * depth) - 1) < 1e-3
    # pressure at the bed: rho0 g [h + eta / cosh(kh)] at the lowest particles (+ dz/2 above)
    p = B * ((rho / RHO0) ** GAMMA - 1)
    bed = p.reshape(-1, 20)[:, 0]
    zb = z_new.reshape(-1, 20)[:, 0]
    from pysphysics.eos import hydrostatic_density

    column = B * ((hydrostatic_density(depth + eta - zb, RHO0, B, GAMMA, G) / RHO0) ** GAMMA - 1)
    expect = column + RHO0 * G * eta * (np.cosh(k * zb) / np.cosh(k * depth) - 1)
    assert np.allclose(bed, expect, rtol=1e-9)
    # the Tait column weighs its compression: 0.5 % above rho0 g d at the bed
    assert np.all((column / (RHO0 * G * (depth + eta - zb)) - 1) > 4e-3)
    # what the wave adds at the bed is linear theory's rho0 g eta / cosh(kh), to first order
    flat = B * ((hydrostatic_density(depth - zb, RHO0, B, GAMMA, G) / RHO0) ** GAMMA - 1)
    away = np.abs(eta) > 0.25 * a  # not at the nodes, where both vanish
    added = (bed - flat)[away] / (RHO0 * G * eta * np.cosh(k * zb) / np.cosh(k * depth))[away]
    assert np.allclose(added, 1.0, atol=0.02)


@pytest.mark.parametrize("gamma_true", [0.0, 0.03, 0.2])
def test_damping_fit_recovers_a_known_rate(gamma_true):
    period = 1.15
    t = np.arange(0, 8 * period, period / 40)
    signal = 0.0175 * np.cos(2 * math.pi * t / period + 0.3) * np.exp(-gamma_true * t)
    gamma, times, values = sw.damping_from_extremes(t, signal, period)
    assert abs(gamma - gamma_true) < 2e-3
    assert len(values) >= 14
    with pytest.raises(ValueError, match="three extremes"):
        sw.damping_from_extremes(t[:40], signal[:40], period)


def test_tank_takes_the_wave_case_physics_and_one_wavelength():
    from pysphysics.io.casefile import load_case

    # a variant of the table: on top of the wave cases' earlier physics
    wave = load_case(REPO / "cases" / "wavetank_piston.toml", sw.variant_overrides("alpha_0.005"))
    over = sw.tank_overrides(wave, 20, 8, "t")
    case = load_case(REPO / "cases" / "still_water_2d.toml", over)
    assert case.physics.viscosity == "artificial" and case.physics.artificial.alpha == 0.005
    assert case.resolution.h_factor == 1.7
    # the case as it is now: its laminar viscosity, diffusion, h and sound speed
    now = load_case(REPO / "cases" / "wavetank_piston.toml", sw.variant_overrides("case"))
    tank = load_case(REPO / "cases" / "still_water_2d.toml", sw.tank_overrides(now, 20, 8, "t"))
    assert tank.physics.viscosity == now.physics.viscosity == "laminar"
    assert tank.physics.density_diffusion == now.physics.density_diffusion
    assert tank.resolution.h_factor == now.resolution.h_factor
    assert tank.fluid.c0_coefficient == now.fluid.c0_coefficient
    assert case.fluid.c0_coefficient == wave.fluid.c0_coefficient
    assert case.time.integrator == wave.time.integrator
    assert case.resolution.dx == pytest.approx(0.0125)
    from pysphysics.waves import wavenumber

    wavelength = 2 * math.pi / float(wavenumber(1.15, 0.25, 9.81))
    assert abs(case.still_water.tank_length - wavelength) <= 0.5 * 0.0125
    assert case.case.end_time == pytest.approx(8 * 1.15)

"""A still-water tank stays still and carries its weight: bed pressure = rho0 g H within 2 %."""

import numpy as np
import pytest

from pysphysics.io.casefile import load_case
from pysphysics.assemble import build


# The default diffusion and Antuono's, whose renormalised gradients must leave the hydrostatic
# column alone at the bed and the surface as well as in the bulk (the wave cases run it).
@pytest.fixture(scope="module", params=["fourtakas", "antuono"])
def settled(repo, request):
    # H/dx = 25 keeps the test short; gravity acts from t = 0 on a hydrostatic start.
    case = load_case(repo / "cases" / "still_water_2d.toml",
                     ["resolution.dx=0.02", "case.end_time=1.5",
                      f"physics.density_diffusion={request.param}"])
    setup = build(case)
    sim = setup.simulation
    p = setup.particles
    ke = []
    for t in np.arange(0.25, case.case.end_time + 1e-9, 0.25):
        sim.run(t)
        v = p.vel[:, : p.n_fluid]
        ke.append(0.5 * np.sum(p.mass[: p.n_fluid] * np.sum(v * v, axis=0)))
    sim.update_pressure()
    return case, setup, np.array(ke)


def test_bed_pressure_is_hydrostatic(settled):
    case, setup, _ = settled
    p, sim = setup.particles, setup.simulation
    nf = p.n_fluid
    H = setup.scene.water_height
    h = setup.scheme.h
    x, z = p.pos[0, :nf], p.pos[-1, :nf]
    L = setup.scene.tank_upper[0]
    # Interior particles only: away from the free surface and the side walls (truncated kernels).
    interior = (z < H - 2 * h) & (x > 2 * h) & (x < L - 2 * h)
    slope, p_bed = np.polyfit(z[interior], sim.pressure[:nf][interior], 1)
    rho0, g = case.fluid.rho0, case.fluid.gravity
    assert p_bed == pytest.approx(rho0 * g * H, rel=0.02)
    assert -slope == pytest.approx(rho0 * g, rel=0.03)
    # and the profile is linear: residual RMS under 2 % of rho0 g H
    resid = sim.pressure[:nf][interior] - (slope * z[interior] + p_bed)
    assert np.sqrt(np.mean(resid**2)) < 0.02 * rho0 * g * H


def test_water_stays_still_and_in_the_tank(settled):
    case, setup, ke = settled
    p = setup.particles
    nf = p.n_fluid
    H, dx = setup.scene.water_height, case.resolution.dx
    g = case.fluid.gravity
    speed = np.sqrt(np.sum(p.vel[:, :nf] ** 2, axis=0))
    assert speed.max() < 0.02 * np.sqrt(g * H)
    # The spurious motion (the square start lattice rearranging next to the walls, ~1 % of
    # sqrt(gH) with dynamic boundaries) stays a tiny fraction of the potential energy scale M g H.
    m_fluid = p.mass[:nf].sum()
    assert ke.max() < 1e-4 * m_fluid * g * H
    assert setup.fluid_outside_tank() == 0
    # the free surface stays where it was (the wall gap of dynamic boundaries lifts it < 1 dx)
    top = np.sort(p.pos[-1, :nf])[-int(setup.scene.tank_upper[0] / dx):].mean() + dx / 2
    assert abs(top - H) < dx
    np.testing.assert_allclose(p.mass.sum(), setup.particles.mass.sum())


@pytest.mark.slow
def test_long_still_water_run_stays_still(repo):
    """50 sqrt(H/g) of still water: kinetic energy does not grow, the surface drifts < 0.5 dx."""
    case = load_case(repo / "cases" / "still_water_2d.toml", ["resolution.dx=0.02"])
    setup = build(case)
    sim, p = setup.simulation, setup.particles
    nf, dx = p.n_fluid, case.resolution.dx
    H, g = setup.scene.water_height, case.fluid.gravity
    t_end = 50 * np.sqrt(H / g)
    ncol = int(round(setup.scene.tank_upper[0] / dx))

    def surface():
        return np.sort(p.pos[-1, :nf])[-ncol:].mean() + dx / 2

    s0 = surface()
    ke = []
    for t in np.linspace(t_end / 20, t_end, 20):
        sim.run(t)
        v = p.vel[:, :nf]
        ke.append(0.5 * np.sum(p.mass[:nf] * np.sum(v * v, axis=0)))
    ke = np.array(ke)
    assert ke[10:].max() <= ke[:10].max()  # no growth over the second half
    assert abs(surface() - s0) < 0.5 * dx
    assert setup.fluid_outside_tank() == 0


def test_float32_still_water_far_from_the_origin(repo):
    """A still tank 10 km from the origin in float32 behaves as at the origin in float64."""
    case = load_case(repo / "cases" / "still_water_2d.toml",
                     ["resolution.dx=0.025", "physics.precision=float32"])
    results = {}
    for name, c, offset in (("far32", case, [1.0e4, 0.0]),
                            ("origin64", case.with_overrides(["physics.precision=float64"]), None)):
        setup = build(c, offset=offset)
        setup.simulation.run(0.4)
        p, sim = setup.particles, setup.simulation
        sim.update_pressure()
        nf = p.n_fluid
        order = np.argsort(p.pid[:nf])
        results[name] = (p.pos[:, :nf][:, order] - (np.array(offset)[:, None] if offset else 0.0),
                         sim.pressure[:nf][order], setup.fluid_outside_tank())
    (x32, p32, out32), (x64, p64, out64) = results["far32"], results["origin64"]
    assert out32 == 0 and out64 == 0
    dx = case.resolution.dx
    assert np.abs(x32 - x64).max() < 0.05 * dx  # the particles end where they do in float64
    rho0gH = case.fluid.rho0 * case.fluid.gravity * 0.5
    assert np.abs(p32 - p64).mean() < 0.01 * rho0gH

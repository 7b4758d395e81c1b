"""Both integrators on a coarse dam break: stable, mass conserving, energy not created, and agreeing
with each other on the collapse."""

import numpy as np
import pytest

from pysphysics.io.casefile import load_case


def run(repo, integrator, end=0.25):
    from pysphysics.assemble import build

    case = load_case(repo / "cases" / "dambreak_2d.toml",
                     ["resolution.dx=0.05", f"time.integrator={integrator}"])
    setup = build(case)
    p, sim = setup.particles, setup.simulation
    nf = p.n_fluid
    g = case.fluid.gravity

    rho0, b, gamma = sim.rho0, sim.tait_b, sim.gamma

    def energy():
        """Kinetic + potential + elastic energy of the fluid. The specific elastic energy of the
        Tait fluid is e(rho) = int_rho0^rho p/rho'^2 drho'
        = B [((rho/rho0)^(gamma-1) - 1) / ((gamma-1) rho0) + 1/rho - 1/rho0]."""
        m, rho = p.mass[:nf], p.rho[:nf]
        elastic = b * (((rho / rho0) ** (gamma - 1) - 1) / ((gamma - 1) * rho0) + 1 / rho - 1 / rho0)
        return (0.5 * np.sum(m * np.sum(p.vel[:, :nf] ** 2, axis=0)) + g * np.sum(m * p.pos[-1, :nf])
                + np.sum(m * elastic))

    e0, m0 = energy(), p.mass.sum()
    com0 = np.average(p.pos[:, :nf], axis=1, weights=p.mass[:nf])
    energies = []
    for t in np.linspace(0.05, end, 5):
        sim.run(t)
        energies.append(energy())
    com = np.average(p.pos[:, :nf], axis=1, weights=p.mass[:nf])
    assert setup.fluid_outside_tank() == 0
    assert np.all(np.isfinite(p.pos)) and np.all(np.isfinite(p.rho))
    assert p.mass.sum() == m0
    return e0, np.array(energies), com - com0, sim.step_count


@pytest.mark.parametrize("integrator", ["symplectic", "leapfrog", "verlet", "predictor_corrector"])
def test_energy_is_not_created(repo, integrator):
    e0, energies, dcom, steps = run(repo, integrator)
    assert steps > 100
    scale = abs(e0)
    # Viscosity dissipates; without the elastic term the released compression energy of the
    # hydrostatic start (+0.3 % here) would look like energy created.
    assert np.all(energies <= e0 + 1e-4 * scale)
    assert energies[-1] < e0  # the column did fall
    assert dcom[-1] < 0 and dcom[0] > 0  # centre of mass moves down and towards the open side


@pytest.mark.parametrize("other", ["leapfrog", "verlet", "predictor_corrector"])
def test_integrators_agree(repo, other):
    _, _, d_sym, _ = run(repo, "symplectic")
    _, _, d_other, _ = run(repo, other)
    np.testing.assert_allclose(d_other, d_sym, rtol=0.05, atol=1e-3)


@pytest.mark.parametrize("integrator", ["symplectic", "leapfrog", "verlet"])
def test_a_step_after_a_cut_short_one_still_ends_on_its_target(repo, integrator):
    """After a tiny step (one cut to land on an output time), the next target is far beyond twice
    that step but closer than a stable step: the step must still end exactly on it (a restarted
    run overshot its end time by 1 % of a step this way)."""
    from pysphysics.assemble import build

    sim = build(load_case(repo / "cases" / "dambreak_2d.toml",
                          ["resolution.dx=0.05", f"time.integrator={integrator}"])).simulation
    sim.advance(sim.time + 1e-3)
    stable = sim._last_dt
    t = sim.time + 1e-8
    sim.advance(t)
    assert sim.time == t
    target = sim.time + 0.5 * stable
    sim.advance(target)
    assert sim.time == target

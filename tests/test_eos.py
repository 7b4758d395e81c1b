"""Tait equation of state and the hydrostatic start."""

import numpy as np
import pytest

from pysphysics.eos import (hydrostatic_density, speed_of_sound, tait_b, tait_density,
                            tait_pressure, tait_sound_speed)


def test_tait_pressure_and_inverse():
    rho0, gamma = 1000.0, 7.0
    c0 = speed_of_sound(10.0, 9.81, 2.0)
    assert c0 == pytest.approx(10 * np.sqrt(9.81 * 2.0))
    b = tait_b(rho0, c0, gamma)
    assert b == pytest.approx(c0**2 * rho0 / gamma)
    assert tait_pressure(rho0, rho0, b, gamma) == 0.0
    rho = 1010.0
    p = tait_pressure(rho, rho0, b, gamma)
    assert p == pytest.approx(b * ((rho / rho0) ** 7 - 1))
    assert tait_density(p, rho0, b, gamma) == pytest.approx(rho)
    # dp/drho at rho0 is c0^2 (the sound speed), and c(rho) follows the Tait law
    d = 1e-4
    dpdrho = (tait_pressure(rho0 + d, rho0, b, gamma) - tait_pressure(rho0 - d, rho0, b, gamma)) / (2 * d)
    assert dpdrho == pytest.approx(c0**2, rel=1e-6)
    assert tait_sound_speed(rho, rho0, c0, gamma) == pytest.approx(c0 * (rho / rho0) ** 3)


def test_hydrostatic_density_matches_reference_profile(refdata):
    """Exact weakly-compressible equilibrium (shared/refdata/hydrostatic_exact_profiles.csv)."""
    lines = [ln for ln in (refdata / "hydrostatic_exact_profiles.csv").read_text().splitlines()
             if ln.strip() and not ln.startswith("#")]
    header = lines[0].split(",")
    data = np.array([[float(v) for v in ln.split(",")] for ln in lines[1:]])
    table = {name: data[:, k] for k, name in enumerate(header)}
    H, g, rho0, gamma = 1.0, 9.81, 1000.0, 7.0
    for coef, col_p, col_rho in [(10, "p_over_rho0gH_c0_10sqrtgH_gamma7", "rho_over_rho0_c0_10sqrtgH_gamma7"),
                                 (20, "p_over_rho0gH_c0_20sqrtgH_gamma7", "rho_over_rho0_c0_20sqrtgH_gamma7")]:
        b = tait_b(rho0, speed_of_sound(coef, g, H), gamma)
        rho = hydrostatic_density(table["depth_over_H"] * H, rho0, b, gamma, g)
        np.testing.assert_allclose(rho / rho0, table[col_rho], rtol=2e-5)
        p = tait_pressure(rho, rho0, b, gamma) / (rho0 * g * H)
        np.testing.assert_allclose(p, table[col_p], atol=2e-5)


@pytest.mark.parametrize("gamma", [7.0, 7.5, 1.4])
def test_eos_pass_matches_the_tait_law(gamma):
    """The per-particle pass (products for gamma = 7, pow otherwise) against numpy's powers."""
    from pysphysics.eos import update_pressure_terms

    rho0, c0 = 1000.0, 20.0
    b = tait_b(rho0, c0, gamma)
    rho = rho0 * (1.0 + np.linspace(-0.02, 0.03, 1001))
    p, pr2, c = np.zeros_like(rho), np.zeros_like(rho), np.zeros_like(rho)
    update_pressure_terms(rho, rho0, b, gamma, c0, -np.inf, p, pr2, c)
    expected = b * ((rho / rho0) ** gamma - 1.0)
    np.testing.assert_allclose(p, expected, rtol=1e-12, atol=1e-12 * b)
    np.testing.assert_allclose(pr2, expected / rho ** 2, rtol=1e-12, atol=1e-12 * b / rho0 ** 2)
    np.testing.assert_allclose(c, c0 * (rho / rho0) ** (0.5 * (gamma - 1.0)), rtol=1e-13)


def test_no_tension_cuts_the_pressure_at_zero_and_keeps_the_rest():
    """fluid.tension = "none": p = max(p_Tait, 0); p/rho^2 follows the cut pressure, the sound
    speed still follows the density; a NaN density stays NaN (the guards see it); "kept" (-inf)
    is the Tait law bit for bit."""
    from pysphysics.eos import TENSIONS, update_pressure_terms

    rho0, c0, gamma = 1000.0, 20.0, 7.0
    b = tait_b(rho0, c0, gamma)
    rho = rho0 * (1.0 + np.linspace(-0.02, 0.03, 1001))
    rho[7] = np.nan
    out = {}
    for name in ("kept", "none"):
        arrays = [np.zeros_like(rho) for _ in range(3)]
        update_pressure_terms(rho, rho0, b, gamma, c0, TENSIONS[name].data["pressure_floor"],
                              *arrays)
        out[name] = arrays
    (p, pr2, c), (q, qr2, d) = out["kept"], out["none"]
    assert np.array_equal(p[~np.isnan(p)], tait_pressure(rho, rho0, b, gamma)[~np.isnan(p)])
    assert np.isnan(p[7]) and np.isnan(q[7])
    ok = ~np.isnan(rho)
    assert (p[ok] < 0).sum() > 300
    np.testing.assert_array_equal(q[ok], np.maximum(p[ok], 0.0))
    np.testing.assert_array_equal(qr2[ok], q[ok] / rho[ok] ** 2)
    np.testing.assert_array_equal(d[ok], c[ok])


def test_a_dam_break_without_tension_holds_no_negative_pressure(repo):
    from pysphysics.assemble import build
    from pysphysics.io.casefile import load_case

    lowest = {}
    for tension in ("kept", "none"):
        sim = build(load_case(repo / "cases" / "dambreak_2d.toml",
                              ["resolution.dx=0.04", f"fluid.tension={tension}"])).simulation
        for _ in range(150):
            sim.advance(10.0)
        lowest[tension] = float(sim.pressure[:sim.particles.n_fluid].min())
    assert lowest["kept"] < -100.0  # the surge's surface under tension
    assert lowest["none"] == 0.0

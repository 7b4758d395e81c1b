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
    update_pressure_terms(rho, rho0, b, gamma, c0, p, pr2, c)
    expected = b * ((rho / rho0) ** gamma - 1.0)
    np.testing.assert_allclose(p, expected, rtol=1e-12, atol=1e-12 * b)
    np.testing.assert_allclose(pr2, expected / rho ** 2, rtol=1e-12, atol=1e-12 * b / rho0 ** 2)
    np.testing.assert_allclose(c, c0 * (rho / rho0) ** (0.5 * (gamma - 1.0)), rtol=1e-13)

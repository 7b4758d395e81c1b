"""The fused pair loop (pysphysics.scheme.pair_rates) against the slow, obviously-correct sums of
tests/naive.py: every term, in 2D and 3D, in float64 and float32, on 1 and 2 threads."""

import numba
import numpy as np
import pytest

from pysphysics.neighbours import CellList
from pysphysics.kernels import support_radius
from pysphysics.scheme import Scheme

import naive
from test_neighbours import pressure_state, random_set


@pytest.mark.parametrize("dim,kernel,diffusion", [
    (2, "wendland_c2", "none"), (2, "cubic_spline", "molteni_colagrossi"),
    (2, "wendland_c2", "fourtakas"), (3, "wendland_c2", "fourtakas"),
    (2, "quintic_spline", "fourtakas"), (2, "wendland_c2", "antuono"),
    (3, "wendland_c2", "antuono")])
def test_pair_loop_equals_naive_rates(dim, kernel, diffusion):
    ps = random_set(dim, 300 if dim == 2 else 500, 120, seed=10 + dim)
    h = 0.06 if dim == 2 else 0.09
    cells = CellList(np.full(dim, -0.2), np.full(dim, 1.2), support_radius(kernel) * h)
    cells.sort(ps, fluid=True, boundary=True)
    rho0, c0 = 1000.0, 20.0
    n = ps.n
    p, pr2, c = pressure_state(ps, rho0, c0)
    scheme = Scheme(dim=dim, kernel=kernel, viscosity="artificial", h=h, alpha=0.1, beta=0.2,
                    diffusion=diffusion, delta=0.1, c0=c0, rho0=rho0)
    g = np.zeros(dim)
    g[-1] = -9.81
    drho, acc, vmax = np.zeros(n), np.zeros((dim, n)), np.zeros(n)
    scheme.rates(ps, cells, pr2, c, drho, acc, vmax, g)
    ref_drho, ref_acc = naive.rates(ps.pos.T, ps.vel.T, ps.rho, ps.mass, p, c, ps.n_fluid, h,
                                    kernel, 0.1, 0.2, g, diffusion, 0.1, c0, rho0)
    # Fourtakas' hydrostatic density difference is expanded to second order in the loop.
    rtol = 1e-6 if diffusion == "fourtakas" else 1e-9
    np.testing.assert_allclose(drho, ref_drho, rtol=rtol, atol=rtol * np.abs(ref_drho).max())
    np.testing.assert_allclose(acc[:, : ps.n_fluid].T, ref_acc, rtol=1e-9,
                               atol=1e-9 * np.abs(ref_acc).max())
    assert np.abs(ref_drho).max() > 0 and np.abs(ref_acc - g).max() > 0.1
    # The viscous time-step maximum: walls leave it to the fluid side of each wall-fluid pair.
    ref_vmax = naive.viscous_maximum(ps.pos.T, ps.vel.T, ps.n_fluid, h, scheme.support)
    assert vmax.max() == pytest.approx(ref_vmax, rel=1e-12) and ref_vmax > 0
    assert np.all(vmax[ps.n_fluid:] == 0.0)


def test_wall_factor_scales_the_walls_artificial_viscosity_only():
    """physics.artificial.wall_factor: 0 takes the Monaghan viscosity off fluid-wall pairs (and
    only off them), 0.5 halves it there; 1 is the loop unchanged (the same compiled body: the
    factor is a run-time scalar)."""
    dim, kernel, h = 2, "wendland_c2", 0.06
    ps = random_set(dim, 300, 120, seed=12)
    cells = CellList(np.full(dim, -0.2), np.full(dim, 1.2), support_radius(kernel) * h)
    cells.sort(ps, fluid=True, boundary=True)
    p, pr2, c = pressure_state(ps, 1000.0, 20.0)
    g = np.array([0.0, -9.81])
    out = {}
    for factor in (1.0, 0.5, 0.0):
        scheme = Scheme(dim=dim, kernel=kernel, viscosity="artificial", h=h, alpha=0.1, beta=0.2,
                        wall_viscosity_factor=factor)
        drho, acc, vmax = np.zeros(ps.n), np.zeros((dim, ps.n)), np.zeros(ps.n)
        scheme.rates(ps, cells, pr2, c, drho, acc, vmax, g)
        ref = naive.rates(ps.pos.T, ps.vel.T, ps.rho, ps.mass, p, c, ps.n_fluid, h, kernel, 0.1,
                          0.2, g, wall_factor=factor)[1]
        np.testing.assert_allclose(acc[:, : ps.n_fluid].T, ref, rtol=1e-9,
                                   atol=1e-9 * np.abs(ref).max())
        out[factor] = acc[:, : ps.n_fluid]
    # the fluid particles that see a wall feel the factor; the others do not
    changed = np.abs(out[1.0] - out[0.0]).max(axis=0) > 1e-9
    assert 0 < changed.sum() < ps.n_fluid
    assert "x 0 with walls" in " ".join(Scheme(2, kernel, "artificial", h, alpha=0.1,
                                               wall_viscosity_factor=0.0).terms())


# 2D only: the laminar term's 3D branch is compiled into, and compared by, the SPS test's 3D
# case (laminar_sps sums the laminar term too), which saves a specialisation's compile.
@pytest.mark.parametrize("dim", [2])
def test_laminar_viscosity_equals_naive(dim):
    ps = random_set(dim, 250, 80, seed=20 + dim)
    h = 0.07 if dim == 2 else 0.1
    cells = CellList(np.full(dim, -0.2), np.full(dim, 1.2), 2 * h)
    cells.sort(ps, fluid=True, boundary=True)
    n = ps.n
    p, pr2, c = pressure_state(ps)
    nu = 0.05  # large, so the term dominates and is tested
    s = Scheme(dim=dim, kernel="wendland_c2", viscosity="laminar", h=h, nu=nu)
    drho, acc, vmax = np.zeros(n), np.zeros((dim, n)), np.zeros(n)
    s.rates(ps, cells, pr2, c, drho, acc, vmax, np.zeros(dim))
    ref = naive.rates(ps.pos.T, ps.vel.T, ps.rho, ps.mass, p, c, ps.n_fluid, h, "wendland_c2",
                      0.0, 0.0, np.zeros(dim), nu=nu)[1]
    inviscid = naive.rates(ps.pos.T, ps.vel.T, ps.rho, ps.mass, p, c, ps.n_fluid, h,
                           "wendland_c2", 0.0, 0.0, np.zeros(dim))[1]
    np.testing.assert_allclose(acc[:, : ps.n_fluid].T, ref, rtol=1e-9, atol=1e-9 * np.abs(ref).max())
    assert np.abs(ref - inviscid).max() > 1e-3 * np.abs(ref).max()


@pytest.mark.parametrize("dim", [2, 3])
def test_sps_turbulence_equals_naive(dim):
    ps = random_set(dim, 200, 60, seed=30 + dim)
    h = 0.08 if dim == 2 else 0.12
    cells = CellList(np.full(dim, -0.2), np.full(dim, 1.2), 2 * h)
    cells.sort(ps, fluid=True, boundary=True)
    n = ps.n
    p, pr2, c = np.zeros(n), np.zeros(n), np.zeros(n)
    # No pressure, water viscosity and a wide filter: the SPS stress dominates what is compared.
    nu, delta = 1e-6, 1.0
    s = Scheme(dim=dim, kernel="wendland_c2", viscosity="laminar_sps", h=h, nu=nu, sps_delta=delta)
    drho, acc, vmax = np.zeros(n), np.zeros((dim, n)), np.zeros(n)
    s.rates(ps, cells, pr2, c, drho, acc, vmax, np.zeros(dim))
    args = (ps.pos.T, ps.vel.T, ps.rho, ps.mass, p, c, ps.n_fluid, h, "wendland_c2", 0.0, 0.0,
            np.zeros(dim))
    ref = naive.rates(*args, nu=nu, sps_delta=delta)[1]
    laminar_only = naive.rates(*args, nu=nu)[1]
    np.testing.assert_allclose(acc[:, : ps.n_fluid].T, ref, rtol=1e-8, atol=1e-8 * np.abs(ref).max())
    assert np.abs(ref - laminar_only).max() > 1e-3 * np.abs(ref).max()


def test_no_viscosity_scheme_drops_the_term():
    ps = random_set(2, 200, 50, seed=3)
    h = 0.07
    cells = CellList(np.full(2, -0.2), np.full(2, 1.2), 2 * h)
    cells.sort(ps, fluid=True, boundary=True)
    n = ps.n
    p, pr2, c = pressure_state(ps)
    out = {}
    for visc in ("none", "artificial"):
        s = Scheme(dim=2, kernel="wendland_c2", viscosity=visc, h=h, alpha=0.5)
        drho, acc, vmax = np.zeros(n), np.zeros((2, n)), np.zeros(n)
        s.rates(ps, cells, pr2, c, drho, acc, vmax, np.zeros(2))
        out[visc] = acc
    ref = naive.rates(ps.pos.T, ps.vel.T, ps.rho, ps.mass, p, c, ps.n_fluid, h, "wendland_c2",
                      0.0, 0.0, np.zeros(2))[1]
    np.testing.assert_allclose(out["none"][:, : ps.n_fluid].T, ref, rtol=1e-9, atol=1e-9)
    assert not np.allclose(out["none"], out["artificial"])
    assert "artificial viscosity" not in " ".join(Scheme(2, "wendland_c2", "none", h).terms())


@pytest.mark.parametrize("offset", [0.0, 1.0e4])
def test_float32_pair_loop_matches_float64_even_far_from_the_origin(offset):
    """The float32 loop agrees with float64 to float32 round-off, also 10 km from the origin
    (positions are differenced in float64 before rounding)."""
    dim, h = 2, 0.06
    ps = random_set(dim, 300, 100, seed=50)
    ps.pos[0] += offset
    cells = CellList(np.array([offset - 0.2, -0.2]), np.array([offset + 1.2, 1.2]), 2 * h)
    cells.sort(ps, fluid=True, boundary=True)
    n = ps.n
    p, pr2, c = pressure_state(ps)
    g = np.array([0.0, -9.81])
    out = {}
    for precision in ("float64", "float32"):
        s = Scheme(dim=dim, kernel="wendland_c2", viscosity="artificial", h=h, alpha=0.1,
                   diffusion="fourtakas", delta=0.1, c0=20.0, precision=precision)
        drho, acc, vmax = np.zeros(n), np.zeros((dim, n)), np.zeros(n)
        s.rates(ps, cells, pr2, c, drho, acc, vmax, g)
        out[precision] = (drho, acc)
    for k in range(2):
        a64, a32 = out["float64"][k], out["float32"][k]
        assert np.abs(a32 - a64).max() < 2e-5 * np.abs(a64).max()


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs 2 numba threads")
@pytest.mark.parametrize("dim", [2, 3])
def test_pair_loop_gives_the_same_rates_on_1_and_2_threads(dim):
    # Every particle gathers its own sums (no atomics): how the chunks are dealt to the threads
    # must not change a single bit. Few fluid particles among many walls, as in the 3D cases.
    ps = random_set(dim, 150, 900, seed=30 + dim)
    h = 0.06 if dim == 2 else 0.09
    cells = CellList(np.full(dim, -0.2), np.full(dim, 1.2), 2.0 * h)
    cells.sort(ps, fluid=True, boundary=True)
    _, pr2, c = pressure_state(ps)
    scheme = Scheme(dim=dim, kernel="wendland_c2", viscosity="artificial", h=h, alpha=0.1,
                    diffusion="fourtakas", delta=0.1, c0=20.0, rho0=1000.0)
    g = np.array([0.0] * (dim - 1) + [-9.81])
    out = []
    before = numba.get_num_threads()
    try:
        for threads in (1, 2):
            numba.set_num_threads(threads)
            drho, acc, vmax = np.zeros(ps.n), np.zeros((dim, ps.n)), np.zeros(ps.n)
            scheme.rates(ps, cells, pr2, c, drho, acc, vmax, g)
            out.append((drho, acc, vmax))
    finally:
        numba.set_num_threads(before)
    for one, two in zip(*out):
        np.testing.assert_array_equal(one, two)
    assert np.abs(out[0][0]).max() > 0

"""The renormalised density gradients (pysphysics.gradients) and the Antuono et al. (2010)
density diffusion that reads them: exact for a linear density field in the bulk, at a free
surface and in a disordered set; zero where the neighbours do not span the space; and the
diffusion of a linear field is zero at the surface, where Molteni & Colagrossi's is not."""

import numpy as np
import pytest

from pysphysics.kernels import support_radius
from pysphysics.neighbours import CellList
from pysphysics.particles import ParticleSet
from pysphysics.scheme import Scheme

import naive

GRADIENT = np.array([3.0, -50.0])  # kg/m^4: a density rising downwards and along x


def block(dim=2, dx=0.01, shape=(40, 20), jitter=0.0, seed=0, walls=False):
    """A block of fluid on a lattice (top face free), density linear in space; with ``walls``
    two layers of wall particles under it."""
    axes = [(np.arange(n) + 0.5) * dx for n in shape[:dim]]
    pts = np.stack([g.ravel() for g in np.meshgrid(*axes, indexing="ij")], axis=1)
    pts = pts + np.random.default_rng(seed).uniform(-jitter, jitter, pts.shape) * dx
    gradient = GRADIENT if dim == 2 else np.array([3.0, 1.0, -50.0])
    wall = np.zeros((0, dim))
    if walls:
        wall_axes = axes[:-1] + [np.array([-0.5, -1.5]) * dx]
        wall = np.stack([g.ravel() for g in np.meshgrid(*wall_axes, indexing="ij")], axis=1)
    rho = 1000.0 + pts @ gradient
    ps = ParticleSet.from_blocks(pts, wall, rho, np.full(len(wall), 1000.0), 1.0)
    ps.mass[: len(pts)] = rho * dx**dim
    ps.mass[len(pts):] = 1000.0 * dx**dim
    h = 1.7 * dx
    upper = np.array([n * dx for n in shape[:dim]]) + 0.05
    cells = CellList(np.full(dim, -0.05), upper, support_radius("wendland_c2") * h)
    cells.sort(ps, fluid=True, boundary=True)
    return ps, cells, h, gradient


def scheme(dim, h, diffusion):
    return Scheme(dim=dim, kernel="wendland_c2", viscosity="none", h=h, diffusion=diffusion,
                  delta=0.1, c0=20.0, rho0=1000.0)


@pytest.mark.parametrize("dim,jitter,walls", [(2, 0.0, False), (2, 0.2, True), (3, 0.0, False)])
def test_gradients_are_exact_for_a_linear_field(dim, jitter, walls):
    shape = (24, 12) if dim == 2 else (10, 8, 8)
    ps, cells, h, gradient = block(dim, shape=shape, jitter=jitter, walls=walls)
    g = scheme(dim, h, "antuono").density_gradients(ps, cells)
    fluid = slice(0, ps.n_fluid)
    # everywhere in the fluid, the free surface, the corners and beside the walls included
    np.testing.assert_allclose(g[:, fluid].T, np.broadcast_to(gradient, (ps.n_fluid, dim)),
                               rtol=1e-9, atol=1e-9 * np.abs(gradient).max())
    assert np.all(g[:, ps.n_fluid:] == 0.0)  # walls: none
    if walls:  # the numpy reference of tests/naive.py agrees
        ref = naive.renormalised_gradients(ps.pos.T, ps.rho, ps.mass, ps.n_fluid, h,
                                           "wendland_c2")
        np.testing.assert_allclose(g.T, ref, rtol=1e-9, atol=1e-9)


def test_a_row_of_particles_gets_no_gradient():
    """One line of spray does not span the plane: its moment matrix is singular."""
    dx = 0.01
    pts = np.stack([(np.arange(12) + 0.5) * dx, np.full(12, 0.1)], axis=1)
    ps = ParticleSet.from_blocks(pts, np.zeros((0, 2)), 1000.0 + 3.0 * pts[:, 0], np.zeros(0),
                                 0.1)
    h = 1.7 * dx
    cells = CellList(np.full(2, -0.05), np.full(2, 0.3), support_radius("wendland_c2") * h)
    cells.sort(ps, fluid=True, boundary=True)
    g = scheme(2, h, "antuono").density_gradients(ps, cells)
    assert np.all(g == 0.0)


def test_antuono_diffusion_of_a_linear_field_is_zero_at_the_free_surface():
    """Molteni & Colagrossi's term is first order where the support is cut: a linear field
    diffuses at the free surface (delta c0 d rho/dn, whatever h). Antuono's is zero there."""
    ps, cells, h, _ = block()
    n = ps.n
    out = {}
    for diffusion in ("molteni_colagrossi", "antuono"):
        drho, acc, vmax = np.zeros(n), np.zeros((2, n)), np.zeros(n)
        scheme(2, h, diffusion).rates(ps, cells, np.zeros(n), np.full(n, 20.0), drho, acc,
                                      vmax, np.zeros(2))
        out[diffusion] = drho  # at rest: the diffusion alone
    x, z = ps.pos
    top = (z > 0.19) & (x > 0.05) & (x < 0.35)
    inside = (z > 0.05) & (z < 0.15) & (x > 0.05) & (x < 0.35)
    mc, an = out["molteni_colagrossi"], out["antuono"]
    assert np.abs(mc[inside]).max() < 1e-8  # the bulk: both consistent on a lattice
    assert np.abs(mc[top]).min() > 50.0  # kg/m^3/s at the surface row
    assert np.abs(an).max() < 1e-8  # everywhere, surface and edges included

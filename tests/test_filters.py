"""The density filters (pysphysics.filters, run by Scheme.filter_density): Shepard against the
naive sum, MLS reproducing a linear density field."""

import numpy as np
import pytest

from pysphysics.neighbours import CellList
from pysphysics.scheme import Scheme

from test_neighbours import random_set


def test_shepard_filter_equals_naive_and_keeps_a_uniform_density():
    from pysphysics.kernels import KERNELS, kernel_normalisation, kernel_value

    dim, h = 2, 0.07
    ps = random_set(dim, 300, 100, seed=7)
    cells = CellList(np.full(dim, -0.2), np.full(dim, 1.2), 2 * h)
    cells.sort(ps, fluid=True, boundary=True)
    s = Scheme(dim=dim, kernel="wendland_c2", viscosity="none", h=h, density_filter="shepard",
               filter_every=1)
    before = ps.rho.copy()
    assert s.filter_density(ps, cells, step=1)
    alpha = kernel_normalisation("wendland_c2", h, dim)
    r = np.sqrt(np.sum((ps.pos[:, :, None] - ps.pos[:, None, :]) ** 2, axis=0))
    w = np.vectorize(lambda q: kernel_value(KERNELS.code("wendland_c2"), q, alpha))(r / h) * ps.mass[None, :]
    ref = (w.sum(axis=1) / (w / before[None, :]).sum(axis=1))[: ps.n_fluid]
    np.testing.assert_allclose(ps.rho[: ps.n_fluid], ref, rtol=1e-12)
    np.testing.assert_array_equal(ps.rho[ps.n_fluid:], before[ps.n_fluid:])  # walls untouched
    ps.rho[:] = 1000.0  # a uniform density is a fixed point of the filter
    s.filter_density(ps, cells, step=1)
    np.testing.assert_allclose(ps.rho, 1000.0, rtol=1e-12)
    every30 = Scheme(dim=dim, kernel="wendland_c2", viscosity="none", h=h,
                     density_filter="shepard", filter_every=30)
    assert not every30.filter_density(ps, cells, step=29)
    assert every30.filter_density(ps, cells, step=60)


@pytest.mark.parametrize("dim", [2, 3])
def test_mls_filter_reproduces_a_linear_density_field(dim):
    """MLS reproduces a linear field exactly on a disordered set; Shepard does not."""
    h = 0.07 if dim == 2 else 0.12
    ps = random_set(dim, 400 if dim == 2 else 900, 0, seed=40 + dim)
    cells = CellList(np.full(dim, -0.2), np.full(dim, 1.2), 2 * h)
    cells.sort(ps, fluid=True, boundary=True)
    grad = np.array([3.0, -2.0, 5.0][:dim])
    ps.rho[:] = 1000.0 + grad @ ps.pos
    exact = ps.rho.copy()
    out = {}
    for name in ("mls", "shepard"):
        ps.rho[:] = exact
        s = Scheme(dim=dim, kernel="wendland_c2", viscosity="none", h=h, density_filter=name,
                   filter_every=1)
        s.filter_density(ps, cells, step=1)
        out[name] = ps.rho.copy()
    # every particle with a full neighbourhood (not near the cloud's edge)
    inner = np.all((ps.pos > 2 * h) & (ps.pos < 1 - 2 * h), axis=0)
    np.testing.assert_allclose(out["mls"], exact, rtol=1e-12)
    assert np.abs(out["shepard"] - exact)[inner].max() > 1e-3

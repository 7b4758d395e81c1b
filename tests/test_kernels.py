"""Kernels: normalisation, zero summed gradient, gradient = dW/dr, in 2D and 3D."""

import numpy as np
import pytest

from pysphysics.kernels import (KERNELS, kernel_gradient, kernel_normalisation, kernel_value,
                                support_radius)


def lattice(dim, dx, extent):
    k = np.arange(-extent, extent + 1) * dx
    grid = np.meshgrid(*([k] * dim), indexing="ij")
    return np.stack([g.ravel() for g in grid], axis=1)


@pytest.mark.parametrize("name", KERNELS.names)
@pytest.mark.parametrize("dim", [2, 3])
def test_kernel_integrates_to_one(name, dim):
    h, dx = 1.0, 0.1 if dim == 2 else 0.2
    radius = support_radius(name)
    pts = lattice(dim, dx, int(1.1 * radius * h / dx))
    q = np.linalg.norm(pts, axis=1) / h
    alpha = kernel_normalisation(name, h, dim)
    w = np.array([kernel_value(KERNELS.code(name), qi, alpha) for qi in q])
    assert np.all(w >= 0)
    assert np.all(w[q >= radius] == 0) and np.all(w[q < 0.99 * radius] > 0)
    assert abs(w.sum() * dx**dim - 1.0) < 2e-3


@pytest.mark.parametrize("name", KERNELS.names)
@pytest.mark.parametrize("dim", [2, 3])
def test_summed_gradient_vanishes_and_matches_derivative(name, dim):
    h, dx = 1.0, 0.25
    kid = KERNELS.code(name)
    alpha = kernel_normalisation(name, h, dim)
    # Off-lattice centre: the sum of grad W over a full symmetric neighbourhood is zero only by
    # symmetry, so test both the symmetric sum and a pointwise derivative check.
    pts = lattice(dim, dx, 14)
    r = np.linalg.norm(pts, axis=1)
    f = np.array([kernel_gradient(kid, ri / h, alpha, h) for ri in r])
    grad = -(f[:, None] * pts)  # grad at x_i = 0 of W(x_i - x_j): r_ij = -x_j
    assert np.abs(grad.sum(axis=0)).max() < 1e-12 * np.abs(grad).max() * len(pts)
    # pointwise: F r = dW/dr
    for q in [0.1, 0.5, 0.99, 1.01, 1.5, 1.9, 2.5]:
        eps = 1e-6
        dwdr = (kernel_value(kid, q + eps, alpha) - kernel_value(kid, q - eps, alpha)) / (2 * eps * h)
        assert kernel_gradient(kid, q, alpha, h) * q * h == pytest.approx(dwdr, rel=1e-6)
    # gradient points inwards (W decreases with r) and vanishes at the support edge
    assert kernel_gradient(kid, 0.7, alpha, h) < 0
    assert kernel_gradient(kid, support_radius(name), alpha, h) == 0.0
    assert np.isfinite(kernel_gradient(kid, 0.0, alpha, h))  # the i == j pair


def test_unknown_kernel_and_dimension():
    with pytest.raises(ValueError):
        kernel_normalisation("gaussian", 1.0, 2)
    with pytest.raises(ValueError):
        kernel_normalisation("wendland_c2", 1.0, 1)

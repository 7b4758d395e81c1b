"""Slow, obviously-correct reference implementations (O(N^2), numpy) to test the fast loops."""

import numpy as np

from pysphysics.kernels import KERNELS, kernel_gradient, kernel_normalisation, support_radius


def gradient_factor(name, r, h, dim):
    alpha = kernel_normalisation(name, h, dim)
    kid = KERNELS.code(name)
    f = np.array([kernel_gradient(kid, ri / h, alpha, h) for ri in r.ravel()]).reshape(r.shape)
    return np.where(r < support_radius(name) * h, f, 0.0)


def sps_stress(pos, vel, rho, mass, n_fluid, h, kernel, delta, cs=0.12, ci=0.0066):
    """tau/rho^2 per particle as a full (n, 3, 3) tensor (Dalrymple & Rogers 2006), walls zero."""
    n, dim = pos.shape
    rij = pos[:, None, :] - pos[None, :, :]
    f = gradient_factor(kernel, np.linalg.norm(rij, axis=2), h, dim)
    grad = f[:, :, None] * rij
    du = vel[None, :, :] - vel[:, None, :]  # v_j - v_i
    g = np.einsum("ij,ija,ijb->iab", mass[None, :] / rho[None, :] * np.ones((n, 1)), du, grad)
    g3 = np.zeros((n, 3, 3))
    idx = [0, 2] if dim == 2 else [0, 1, 2]
    g3[np.ix_(range(n), idx, idx)] = g
    s = 0.5 * (g3 + g3.transpose(0, 2, 1))
    snorm = np.sqrt(2 * np.sum(s * s, axis=(1, 2)))
    nu_t = (cs * delta) ** 2 * snorm
    tr = np.trace(s, axis1=1, axis2=2) / 3
    eye = np.eye(3)[None]
    tau = (2 * nu_t[:, None, None] * (s - tr[:, None, None] * eye)
           - (2 / 3) * ci * delta**2 * (snorm**2)[:, None, None] * eye)
    tau[n_fluid:] = 0.0
    return (tau / rho[:, None, None])[:, idx][:, :, idx]  # the formula gives tau/rho


def rates(pos, vel, rho, mass, pressure, sound, n_fluid, h, kernel, alpha, beta, gravity,
          diffusion="none", delta=0.0, c0=0.0, rho0=1000.0, nu=0.0, sps_delta=0.0,
          wall_factor=1.0):
    """drho/dt for all particles, dv/dt for fluid (WCSPH + Monaghan viscosity + dynamic walls).
    ``wall_factor`` scales the Monaghan viscosity of fluid-wall pairs.

    pos, vel: (n, dim). Boundary particles gather from fluid only; fluid from everything.
    """
    n, dim = pos.shape
    rij = pos[:, None, :] - pos[None, :, :]
    vij = vel[:, None, :] - vel[None, :, :]
    r = np.linalg.norm(rij, axis=2)
    f = gradient_factor(kernel, r, h, dim)
    grad = f[:, :, None] * rij
    is_fluid = np.arange(n) < n_fluid
    use = np.ones((n, n), dtype=bool)
    use[~is_fluid[:, None] & ~is_fluid[None, :]] = False  # no boundary-boundary pairs
    np.fill_diagonal(use, False)
    vdotr = np.sum(vij * rij, axis=2)
    drho = np.sum(np.where(use, mass[None, :] * np.sum(vij * grad, axis=2), 0.0), axis=1)
    eta2 = 0.01 * h * h
    if diffusion != "none":
        # delta-SPH between fluid particles: delta h c0 sum_j psi_ij . grad_i W_ij m_j / rho_j
        drho_ji = rho[None, :] - rho[:, None]
        if diffusion == "fourtakas":
            g = np.linalg.norm(gravity)
            zij = pos[:, None, -1] - pos[None, :, -1]
            drho_ji = drho_ji - rho0 * ((1 + rho0 * g * zij / (rho0 * c0**2 / 7.0)) ** (1 / 7.0) - 1)
        psi = 2 * drho_ji[:, :, None] * (-rij) / (r**2 + eta2)[:, :, None]
        if diffusion == "antuono":
            # Antuono et al. (2010): psi less the renormalised gradients of both particles, each
            # with r^2/(r^2 + eta^2) as the loop has it, so that a linear field gives 0
            g_l = renormalised_gradients(pos, rho, mass, n_fluid, h, kernel)
            lin = (g_l[:, None, :] + g_l[None, :, :]) * (r**2 / (r**2 + eta2))[:, :, None]
            psi = psi - lin
        term = delta * h * c0 * np.sum(psi * grad, axis=2) * (mass / rho)[None, :]
        ff = is_fluid[:, None] & is_fluid[None, :] & use
        drho = drho + np.sum(np.where(ff, term, 0.0), axis=1)
    mu = h * vdotr / (r**2 + eta2)
    cbar = 0.5 * (sound[:, None] + sound[None, :])
    rbar = 0.5 * (rho[:, None] + rho[None, :])
    visc = np.where(vdotr < 0, (-alpha * cbar * mu + beta * mu**2) / rbar, 0.0)
    visc = visc * np.where(is_fluid[None, :], 1.0, wall_factor)
    coef = pressure[:, None] / rho[:, None] ** 2 + pressure[None, :] / rho[None, :] ** 2 + visc
    acc = -np.sum(np.where(use[:, :, None], mass[None, :, None] * coef[:, :, None] * grad, 0.0), axis=1)
    if nu:
        # Lo & Shao (2002) laminar viscosity: sum_j m_j 4 nu (r_ij.grad W)/((rho_i+rho_j)(r^2+eta^2)) v_ij
        rdotgrad = np.sum(rij * grad, axis=2)
        lam = 4 * nu * mass[None, :] * rdotgrad / ((rho[:, None] + rho[None, :]) * (r**2 + eta2))
        acc = acc + np.sum(np.where(use[:, :, None], lam[:, :, None] * vij, 0.0), axis=1)
    if sps_delta:
        t = sps_stress(pos, vel, rho, mass, n_fluid, h, kernel, sps_delta)
        pair = t[:, None, :, :] + t[None, :, :, :]
        term = np.einsum("ijab,ijb->ija", pair, grad) * mass[None, :, None]
        acc = acc + np.sum(np.where(use[:, :, None], term, 0.0), axis=1)
    acc = acc + np.asarray(gravity)[None, :]
    return drho, acc[:n_fluid]


def renormalised_gradients(pos, rho, mass, n_fluid, h, kernel, min_ratio=0.05):
    """<grad rho>^L_i = L_i sum_j (rho_j - rho_i) grad_i W_ij V_j over the fluid, L_i^-1 =
    sum_j (r_j - r_i) (x) grad_i W_ij V_j; zero for walls and where det(L^-1) < min_ratio times
    the product of its diagonal. (n, dim)."""
    n, dim = pos.shape
    out = np.zeros((n, dim))
    fl = slice(0, n_fluid)
    for i in range(n_fluid):
        rij = pos[i] - pos[fl]
        f = gradient_factor(kernel, np.linalg.norm(rij, axis=1), h, dim)
        v = mass[fl] / rho[fl]
        grad = f[:, None] * rij
        m = np.einsum("ja,jb->ab", -rij, grad * v[:, None])
        b = np.sum((rho[fl] - rho[i])[:, None] * grad * v[:, None], axis=0)
        if np.prod(np.diag(m)) > 0 and np.linalg.det(m) >= min_ratio * np.prod(np.diag(m)):
            out[i] = np.linalg.solve(m, b)
    return out


def viscous_maximum(pos, vel, n_fluid, h, radius):
    """max over the pairs the loop visits (not wall-wall, r < radius) of |v_ij.r_ij| / (r^2 + eta^2)."""
    n = pos.shape[0]
    rij = pos[:, None, :] - pos[None, :, :]
    w = np.abs(np.sum((vel[:, None, :] - vel[None, :, :]) * rij, axis=2)) / (
        np.sum(rij * rij, axis=2) + 0.01 * h * h)
    is_fluid = np.arange(n) < n_fluid
    use = (is_fluid[:, None] | is_fluid[None, :]) & (np.linalg.norm(rij, axis=2) < radius)
    np.fill_diagonal(use, False)
    return w[use].max()

"""SPH interpolation at points (probes, wave gauges): fluid fraction, Shepard and linear-corrected
interpolation, free-surface elevation, against lattices with known answers and a brute-force sum."""

import numpy as np
import pytest

from pysphysics.interpolation import Interpolator
from pysphysics.kernels import kernel_normalisation, support_radius
from pysphysics.particles import ParticleSet

KERNELS = ["wendland_c2", "cubic_spline", "quintic_spline"]
DX = 0.01
H_OVER_DX = 1.7


def lattice(dim, shape, dx=DX, jitter=0.0, seed=0):
    """Particle centres of a block [0, shape*dx]^dim filled on a lattice (centres at (i + 1/2) dx),
    optionally jittered by ``jitter`` dx (uniform in +-jitter); returns the (dim, n) positions and
    the (dim, n) unjittered ones."""
    axes = [(np.arange(k) + 0.5) * dx for k in shape]
    nominal = np.vstack([a.ravel() for a in np.meshgrid(*axes, indexing="ij")])
    rng = np.random.default_rng(seed)
    pos = nominal + rng.uniform(-jitter, jitter, nominal.shape) * dx
    return pos, nominal


def brute_force(pos, vol, fields, points, kernel, h):
    """O(n m) numpy reference: phi, Shepard and MLS values (2D/3D)."""
    dim = pos.shape[0]
    alpha = kernel_normalisation(kernel, h, dim)
    rel = (pos[:, None, :] - points[:, :, None]) / h  # (dim, m, n)
    q = np.sqrt((rel**2).sum(axis=0))
    if kernel == "wendland_c2":
        t = np.clip(1 - q / 2, 0, None)
        w = alpha * t**4 * (2 * q + 1)
    elif kernel == "cubic_spline":
        w = alpha * np.where(q < 1, 1 - 1.5 * q**2 + 0.75 * q**3, 0.25 * np.clip(2 - q, 0, None)**3)
    else:
        w = alpha * (np.clip(3 - q, 0, None)**5 - 6 * np.clip(2 - q, 0, None)**5
                     + 15 * np.clip(1 - q, 0, None)**5)
    vw = vol[None, :] * w  # (m, n)
    phi = vw.sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        shepard = (fields @ vw.T) / phi
    p = np.concatenate([np.ones((1,) + q.shape), rel])  # (dim+1, m, n)
    mls = np.full_like(shepard, np.nan)
    for i in range(points.shape[1]):
        a = (p[:, i, :] * vw[i]) @ p[:, i, :].T
        if phi[i] > 0 and np.linalg.cond(a) < 1e8:
            b = (p[:, i, :] * vw[i]) @ fields.T  # (dim+1, k)
            mls[:, i] = np.linalg.solve(a, b)[0]
    return phi, shepard, mls


def interior_points(dim, shape, margin, rng, m=40):
    lo = np.full(dim, margin)
    hi = np.array(shape) * DX - margin
    return lo[:, None] + rng.uniform(size=(dim, m)) * (hi - lo)[:, None]


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("kernel", KERNELS)
def test_fluid_fraction_one_inside_zero_outside(dim, kernel):
    shape = (24, 24) if dim == 2 else (14, 14, 14)
    pos, _ = lattice(dim, shape)
    h = H_OVER_DX * DX
    interp = Interpolator(pos, np.full(pos.shape[1], DX**dim), kernel, h)
    support = support_radius(kernel) * h
    rng = np.random.default_rng(1)
    phi = interp.fluid_fraction(interior_points(dim, shape, support + DX, rng))
    # a discrete lattice sum, not exactly 1: within +-0.3 % (Wendland, cubic), 4e-5 (quintic)
    np.testing.assert_allclose(phi, 1.0, atol=5e-3 if kernel != "quintic_spline" else 1e-4)
    # beyond one support from every particle: exactly 0 (inside the grid and far outside it)
    far = np.array(shape) * DX + support * 1.01
    out = np.stack([far, far * 3, -far], axis=1)
    assert np.all(interp.fluid_fraction(out) == 0.0)
    # a flat face: 0.5 on the surface of the particles' volume (mid-face, x = y = centre)
    face = np.array(shape) * DX / 2
    face[-1] = shape[-1] * DX
    np.testing.assert_allclose(interp.fluid_fraction(face), 0.5, atol=3e-3)


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("kernel", KERNELS)
def test_shepard_reproduces_a_constant(dim, kernel):
    shape = (16, 12) if dim == 2 else (10, 10, 8)
    pos, _ = lattice(dim, shape, jitter=0.2, seed=dim)
    h = H_OVER_DX * DX
    rng = np.random.default_rng(2)
    vol = DX**dim * rng.uniform(0.8, 1.2, pos.shape[1])
    interp = Interpolator(pos, vol, kernel, h)
    # everywhere near the block, surfaces and corners included
    pts = interior_points(dim, shape, -DX, rng, m=200)
    values, phi, fallback = interp.interpolate(pts, np.full(pos.shape[1], 3.7), full_output=True)
    ok = phi >= 0.1
    assert ok.sum() > 100 and not fallback.any()
    np.testing.assert_allclose(values[ok], 3.7, rtol=1e-13)
    assert np.all(np.isnan(values[~ok]))  # "no fluid here"
    lin = interp.interpolate(pts, np.full(pos.shape[1], 3.7), correction="linear")
    np.testing.assert_allclose(lin[ok], 3.7, rtol=1e-12)


@pytest.mark.parametrize("dim,kernel", [(2, "wendland_c2"), (2, "cubic_spline"),
                                        (2, "quintic_spline"), (3, "wendland_c2")])
def test_linear_correction_reproduces_linear_fields(dim, kernel):
    """f = a + b.x exact to round-off in the interior and within 2 dx below the free surface."""
    shape = (30, 20) if dim == 2 else (12, 12, 12)
    pos, _ = lattice(dim, shape, jitter=0.05, seed=3)
    h = H_OVER_DX * DX
    n = pos.shape[1]
    interp = Interpolator(pos, np.full(n, DX**dim), kernel, h)
    grad = np.array([2.0, -1.5, 4.0])[:dim]
    f = 1.25 + grad @ pos
    velocity = np.vstack([f, 2 * f, -f][:dim])  # a vector field, (dim, n)
    rng = np.random.default_rng(4)
    top = shape[-1] * DX
    # x (and y) away from the side faces; z from the interior up to the free surface
    side = support_radius(kernel) * h + DX
    lo = np.full(dim, side)
    hi = np.array(shape) * DX - side
    lo[-1], hi[-1] = top - 2 * DX, top
    near_surface = lo[:, None] + rng.uniform(size=(dim, 60)) * (hi - lo)[:, None]
    pts = np.hstack([interior_points(dim, shape, side, rng), near_surface])
    out, phi, fallback = interp.interpolate(pts, {"f": f, "u": velocity}, correction="linear",
                                            full_output=True)
    assert not fallback.any() and phi.min() > 0.45  # up to the surface, none above it
    exact = 1.25 + grad @ pts
    assert out["f"].shape == (pts.shape[1],) and out["u"].shape == (dim, pts.shape[1])
    np.testing.assert_allclose(out["f"], exact, rtol=0, atol=1e-10)
    np.testing.assert_allclose(out["u"][1], 2 * exact, rtol=0, atol=1e-10)
    # Shepard is not exact for a linear field near the surface (it sees only the fluid below)
    shep = interp.interpolate(near_surface, f)
    assert np.abs(shep - (1.25 + grad @ near_surface)).max() > 1e-3


def test_linear_falls_back_to_shepard_where_ill_conditioned():
    pos, _ = lattice(2, (20, 10))
    h = H_OVER_DX * DX
    interp = Interpolator(pos, np.full(pos.shape[1], DX**2), "wendland_c2", h)
    f = np.random.default_rng(5).normal(size=pos.shape[1])
    # dx/2 above the surface (condition ~45): linear; 1.05 dx above (phi ~ 0.11, condition ~230):
    # Shepard
    pts = np.array([[0.1, 0.1], [0.1 + 0.5 * DX, 0.1 + 1.05 * DX]])
    lin, phi, fallback = interp.interpolate(pts, f, correction="linear", full_output=True)
    assert np.all(phi > 0.1) and list(fallback) == [False, True]
    shep = interp.interpolate(pts, f)
    assert lin[1] == pytest.approx(shep[1], rel=1e-12) and lin[0] != pytest.approx(shep[0])
    # a one-particle-thick row: the moment matrix is singular
    row = np.vstack([(np.arange(30) + 0.5) * DX, np.full(30, 0.2)])
    line = Interpolator(row, np.full(30, DX**2), "wendland_c2", h)
    v, phi, fallback = line.interpolate(np.array([[0.1], [0.2]]), np.arange(30.0),
                                        correction="linear", full_output=True)
    assert fallback[0] and np.isfinite(v[0])


@pytest.mark.parametrize("correction", ["shepard", "linear"])
def test_hydrostatic_pressure_on_a_vertical_line(correction):
    """p = rho0 g (H - z) of a still-water lattice 40 dx deep, jittered by 0.05 dx: within 2 % more
    than 3h below the surface. The particles carry the pressure of their nominal depth and a Tait
    density, so the field is not exactly linear in the jittered positions."""
    rho0, g, nz = 1000.0, 9.81, 40
    depth = nz * DX
    pos, nominal = lattice(2, (30, nz), jitter=0.05, seed=7)
    p = rho0 * g * (depth - nominal[1])
    c0 = 10 * np.sqrt(g * depth)
    rho = rho0 * (1 + p * 7 / (rho0 * c0**2)) ** (1 / 7)
    h = H_OVER_DX * DX
    interp = Interpolator(pos, rho0 * DX**2 / rho, "wendland_c2", h)
    z = np.linspace(0.5 * DX, depth - 3 * h, 60)
    for x in (0.1, 0.15, 0.2):
        got = interp.interpolate(np.vstack([np.full_like(z, x), z]), p, correction=correction)
        exact = rho0 * g * (depth - z)
        assert np.abs(got / exact - 1).max() < 0.02


@pytest.mark.parametrize("kernel", KERNELS)
@pytest.mark.parametrize("jitter", [0.0, 0.05])
def test_surface_elevation_2d_still_water(kernel, jitter):
    """The 0.5 level of phi is the surface of the particles' volume: H, dx/2 above the top row."""
    nz = 40
    depth = nz * DX
    pos, _ = lattice(2, (60, nz), jitter=jitter, seed=11)
    h = H_OVER_DX * DX
    interp = Interpolator(pos, np.full(pos.shape[1], DX**2), kernel, h)
    side = support_radius(kernel) * h + DX
    xs = np.linspace(side, 60 * DX - side, 9)
    eta = interp.surface_elevation(xs, z_min=0.0, z_max=2 * depth)
    err = np.abs(eta - depth) / DX
    assert err.max() < (0.01 if jitter == 0 else 0.1), err.max()
    if jitter == 0:  # the top particles' centres are dx/2 below the surface found
        top_row = pos[1].max()
        np.testing.assert_allclose(eta - top_row, DX / 2, atol=0.01 * DX)
    # any sampling step gives the same crossing (it is refined to round-off)
    eta_coarse = interp.surface_elevation(xs, 0.0, 2 * depth, dz=1.3 * h)
    np.testing.assert_allclose(eta_coarse, eta, atol=1e-6 * DX)


def test_surface_elevation_no_fluid_and_ranges():
    pos, _ = lattice(2, (20, 10))
    h = H_OVER_DX * DX
    interp = Interpolator(pos, np.full(pos.shape[1], DX**2), "wendland_c2", h)
    depth = 10 * DX
    eta = interp.surface_elevation(np.array([0.1, 5.0, -1.0]), 0.0, 1.0)
    assert eta[0] == pytest.approx(depth, abs=0.01 * DX) and np.all(np.isnan(eta[1:]))
    # fluid already at z_max: the surface is above the range
    assert np.isnan(interp.surface_elevation(np.array([0.1]), 0.0, 0.5 * depth)[0])
    # the range may start inside the grid or far above it; z_min above the surface: NaN
    assert interp.surface_elevation(0.1, 0.9 * depth, depth + 0.1 * DX)[0] == pytest.approx(
        depth, abs=0.01 * DX)
    assert np.isnan(interp.surface_elevation(0.1, 1.5 * depth, 3 * depth)[0])
    # a splash (a 4x4 blob) above the water on the line: the highest crossing is its top
    blob, _ = lattice(2, (4, 4))
    blob += np.array([[0.08], [0.2]])
    both = np.hstack([pos, blob])
    splash = Interpolator(both, np.full(both.shape[1], DX**2), "wendland_c2", h)
    assert splash.surface_elevation(0.1, 0.0, 1.0)[0] == pytest.approx(0.24, abs=0.05 * DX)
    with pytest.raises(ValueError):
        interp.surface_elevation(0.1, 1.0, 0.0)


def test_surface_elevation_3d_still_water():
    nz = 12
    depth = nz * DX
    pos, _ = lattice(3, (16, 14, nz), jitter=0.05, seed=13)
    h = H_OVER_DX * DX
    interp = Interpolator(pos, np.full(pos.shape[1], DX**3), "wendland_c2", h)
    side = 2 * h + DX
    xy = np.array([[side, 16 * DX - side, 0.08, 0.07], [side, 14 * DX - side, 0.07, 0.05]])
    eta = interp.surface_elevation(xy, 0.0, 2 * depth)
    assert np.abs(eta - depth).max() < 0.1 * DX
    assert np.isnan(interp.surface_elevation(np.array([[1.0], [1.0]]), 0.0, 1.0)[0])


@pytest.mark.parametrize("dim", [2, 3])
def test_results_do_not_depend_on_particle_order(dim):
    shape = (20, 14) if dim == 2 else (10, 9, 8)
    pos, _ = lattice(dim, shape, jitter=0.1, seed=17)
    n = pos.shape[1]
    rng = np.random.default_rng(19)
    vol = DX**dim * rng.uniform(0.9, 1.1, n)
    f = np.vstack([rng.normal(size=n), np.sin(pos[0] * 40)])
    h = H_OVER_DX * DX
    pts = interior_points(dim, shape, -DX, rng, m=100)
    xs = pts[:-1, :5] if dim == 3 else pts[0, :5]
    perm = rng.permutation(n)
    pos_copy, vol_copy, f_copy = pos.copy(), vol.copy(), f.copy()
    results = []
    for p_, v_, f_ in ((pos, vol, f), (pos[:, perm], vol[perm], f[:, perm])):
        interp = Interpolator(p_, v_, "wendland_c2", h)
        results.append((interp.fluid_fraction(pts), interp.interpolate(pts, f_),
                        interp.interpolate(pts, f_, correction="linear"),
                        interp.surface_elevation(xs, 0.0, 1.0)))
    for a, b in zip(*results):
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-14)
    # the caller's arrays are left as they were
    np.testing.assert_array_equal(pos, pos_copy)
    np.testing.assert_array_equal(vol, vol_copy)
    np.testing.assert_array_equal(f, f_copy)


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("kernel", KERNELS)
def test_against_brute_force_on_random_particles(dim, kernel):
    rng = np.random.default_rng(23 + dim)
    n = 300 if dim == 2 else 500
    pos = rng.uniform(0.0, 0.2, size=(dim, n))
    vol = rng.uniform(0.5, 1.5, n) * (0.2**dim / n)
    h = H_OVER_DX * (0.2**dim / n) ** (1 / dim)  # 1.7 mean spacings
    fields = np.vstack([rng.normal(size=n), pos[0] ** 2 + pos[-1]])
    points = np.hstack([rng.uniform(-0.03, 0.23, size=(dim, 180)),
                        rng.uniform(0.3, 0.5, size=(dim, 20))])  # far from every particle
    interp = Interpolator(pos, vol, kernel, h)
    phi_ref, shep_ref, mls_ref = brute_force(pos, vol, fields, points, kernel, h)
    np.testing.assert_allclose(interp.fluid_fraction(points), phi_ref, rtol=1e-12, atol=1e-14)
    assert (phi_ref == 0).sum() >= 20 and (phi_ref > 0.5).sum() > 40  # both regimes exercised
    shep = interp.interpolate(points, fields, min_fraction=0.0)
    has = phi_ref > 0
    np.testing.assert_allclose(shep[:, has], shep_ref[:, has], rtol=1e-10, atol=1e-12)
    assert np.all(np.isnan(shep[:, ~has]))
    lin, _, fallback = interp.interpolate(points, fields, correction="linear", min_fraction=0.0,
                                          full_output=True)
    good = has & ~fallback
    assert good.sum() > 50
    np.testing.assert_allclose(lin[:, good], mls_ref[:, good], rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(lin[:, has & fallback], shep_ref[:, has & fallback], rtol=1e-10,
                               atol=1e-12)


def test_from_particles_and_input_checks():
    fluid, _ = lattice(2, (10, 8))
    wall = np.array([[0.05, -0.005], [0.06, -0.005]])
    ps = ParticleSet.from_blocks(fluid.T, wall, 1000.0, 1000.0, 1000.0 * DX**2)
    h = H_OVER_DX * DX
    interp = Interpolator.from_particles(ps, "wendland_c2", h)
    assert interp.n == fluid.shape[1]
    np.testing.assert_allclose(interp.fluid_fraction(np.array([0.05, 0.04])), 1.0, atol=5e-3)
    with pytest.raises(ValueError):
        Interpolator(fluid, np.ones(3), "wendland_c2", h)
    with pytest.raises(ValueError):
        Interpolator(fluid, np.ones(fluid.shape[1]), "gaussian", h)
    with pytest.raises(ValueError):
        interp.interpolate(np.zeros((3, 2)), np.ones(interp.n))
    with pytest.raises(ValueError):
        interp.interpolate(np.zeros((2, 2)), np.ones(interp.n + 1))
    with pytest.raises(ValueError):
        interp.interpolate(np.zeros((2, 2)), np.ones(interp.n), correction="quadratic")
    # no particles at all: no fluid anywhere
    empty = Interpolator(np.zeros((2, 0)), np.zeros(0), "wendland_c2", h)
    assert empty.fluid_fraction(np.zeros((2, 3))).tolist() == [0.0, 0.0, 0.0]
    assert np.isnan(empty.interpolate(np.zeros((2, 1)), np.zeros(0))[0])
    assert np.isnan(empty.surface_elevation(0.0, 0.0, 1.0)[0])


def _bed_and_film(rows, nx=40, wall_layers=4, wall_height=0):
    """A film of ``rows`` lattice rows on a bed (walls at z < 0), and optionally a vertical wall
    of ``wall_height`` rows standing at x < 0 (2D, spacing DX)."""
    film, _ = lattice(2, (nx, rows)) if rows else (np.zeros((2, 0)), None)
    bed, _ = lattice(2, (nx + 2 * wall_layers, wall_layers))
    bed += np.array([[-wall_layers * DX], [-wall_layers * DX]])
    walls = [bed]
    if wall_height:
        side, _ = lattice(2, (wall_layers, wall_height))
        side += np.array([[-wall_layers * DX], [0.0]])
        walls.append(side)
    walls = np.hstack(walls)
    return film, walls


@pytest.mark.parametrize("rows", [1, 2, 3, 20])
def test_surface_with_walls_sees_a_film_on_the_bed(rows):
    """With the walls counted as solid (the open-space fraction), a film one particle thick on the
    bed reads its thickness; without them it is not seen (phi < 0.5); far from the bed the two
    agree."""
    film, walls = _bed_and_film(rows)
    h = H_OVER_DX * DX
    vol = np.full(film.shape[1], DX**2)
    xs = np.linspace(15 * DX, 25 * DX, 3)
    plain = Interpolator(film, vol, "wendland_c2", h).surface_elevation(xs, -2 * DX, 0.5)
    solid = Interpolator(film, vol, "wendland_c2", h,
                         walls=(walls, np.full(walls.shape[1], DX**2))).surface_elevation(
                             xs, -2 * DX, 0.5)
    thickness = rows * DX
    # psi = phi_f / (1 - phi_w) is below 0.5 at the top of a thin film, where the bed still
    # reaches (phi_f + phi_w = 0.5 there): a one-row film reads ~0.8 DX
    assert np.abs(solid - thickness).max() < (0.25 if rows == 1 else 0.1) * DX, solid / DX
    if rows == 1:
        assert np.all(np.isnan(plain))  # a single row never reaches phi = 0.5
    if rows == 20:
        np.testing.assert_allclose(solid, plain, atol=1e-9)


def test_surface_with_walls_dry_bed_and_beside_a_wall():
    h = H_OVER_DX * DX
    _, walls = _bed_and_film(0)
    wall_vol = np.full(walls.shape[1], DX**2)
    blob, _ = lattice(2, (3, 3))
    blob += np.array([[0.3], [0.2]])  # water elsewhere: the bed under the line is dry
    dry = Interpolator(blob, np.full(blob.shape[1], DX**2), "wendland_c2", h,
                       walls=(walls, wall_vol)).surface_elevation(np.array([0.1]), -2 * DX, 0.5)
    assert np.isnan(dry[0])
    # water 10 rows deep against a vertical wall 30 rows high: the line DX/2 from the wall
    film, walls = _bed_and_film(10, wall_height=30)
    vol = np.full(film.shape[1], DX**2)
    line = np.array([0.5 * DX])
    solid = Interpolator(film, vol, "wendland_c2", h,
                         walls=(walls, np.full(walls.shape[1], DX**2))).surface_elevation(
                             line, -2 * DX, 0.5)
    plain = Interpolator(film, vol, "wendland_c2", h).surface_elevation(line, -2 * DX, 0.5)
    assert abs(solid[0] - 10 * DX) < 0.1 * DX
    assert abs(plain[0] - 10 * DX) > abs(solid[0] - 10 * DX)  # the wall's missing volume biases phi

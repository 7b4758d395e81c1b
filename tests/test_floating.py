"""Floating rigid bodies (issue 24): the bodies' particles, mass, inertia and ghosts; the rigid
motion's update; the fluid's force on a body as the exact reaction of the pair loop's terms; the
case keys and their refusals; a short run with its record and a bit-identical restart. The
Archimedes draft is the slow tests/test_validation_floating.py."""

import math

import numpy as np
import pytest

from pysphysics.assemble import archimedes_draft, build
from pysphysics.bodies import FloatingBody
from pysphysics.cases.bodies import BodyShape, body_particles, ghost_points, remove_displaced
from pysphysics.io.casefile import CaseError, load_case
from pysphysics.io.gauges import BODIES_FILE, read_gauges
from pysphysics.particles import MOTION_ID
from pysphysics.runner import run_case

DX = 0.01


def floating(repo, *extra):
    return load_case(repo / "cases" / "floating_box_2d.toml",
                     ["resolution.dx=0.02", "still_water.tank_length=1.0", "floating.centre_x=[0.5]",
                      "gauges.surface_x=[0.25, 0.75]",
                      *extra])


@pytest.mark.parametrize("kind, size", [("box", (0.2, 0.1)), ("cylinder", (0.16, 0.16))])
def test_a_body_is_its_surface_layers(kind, size):
    shape = BodyShape(kind, (0.5, 0.4), size)
    pts = body_particles(shape, DX, 4)
    d = shape.signed_distance(pts)
    assert np.all(d < 0) and np.all(d > -4 * DX - 1e-12)  # inside, within 4 layers of the surface
    np.testing.assert_allclose(pts.mean(axis=0), shape.centre, atol=1e-3 * DX)
    # every ghost is the particle mirrored through the surface: outside, the midpoint on it
    g = ghost_points(shape, pts)
    assert np.all(shape.signed_distance(g) >= -d - 1e-9)
    np.testing.assert_allclose(shape.signed_distance(0.5 * (g + pts)), 0.0, atol=1e-9)
    if kind == "box":  # 20 x 10 lattice points less the 12 x 2 hollow inside
        assert len(pts) == 200 - 24
        assert shape.inertia(10.0) == pytest.approx(10.0 * (0.04 + 0.01) / 12)
    else:
        assert shape.inertia(10.0) == pytest.approx(0.5 * 10.0 * 0.08 ** 2)


def test_the_water_a_body_displaces_is_removed():
    shape = BodyShape("box", (0.5, 0.4), (0.2, 0.1))
    x, z = np.meshgrid((np.arange(100) + 0.5) * DX, (np.arange(45) + 0.5) * DX, indexing="ij")
    fluid = np.stack([x.ravel(), z.ravel()], axis=1)
    kept = remove_displaced(fluid, [shape], DX)
    # the box spans z = 0.35 .. 0.45: 20 columns of the 10 rows in it are gone
    assert len(fluid) - len(kept) == 20 * 10
    assert np.all(shape.signed_distance(kept) >= 0.5 * DX - 1e-12)


def test_archimedes_draft():
    box = BodyShape("box", (0, 0), (0.2, 0.1))
    assert archimedes_draft(box, 500 * box.area, 1000.0) == pytest.approx(0.05)
    cyl = BodyShape("cylinder", (0, 0), (0.2, 0.2))
    assert archimedes_draft(cyl, 500 * cyl.area, 1000.0) == pytest.approx(0.1, rel=1e-9)
    assert math.isnan(archimedes_draft(box, 2000 * box.area, 1000.0))  # it sinks


def test_constant_loads_give_uniformly_accelerated_motion():
    body = FloatingBody("b", 0, centre=np.array([0.3, 0.2]), mass=2.0, inertia=0.5,
                        gravity=np.array([0.0, -9.81]))
    body.velocity = np.array([0.1, 0.0])
    body.omega = 0.2
    body.begin_step(1.0)
    body.set_loads(np.array([1.0, 20.0]), 0.25)
    ref = np.array([[0.4, 0.3], [0.2, 0.25]])  # two particles at rest, (dim, m)
    pos, vel = body.place(ref, 1.5)
    tau = 0.5
    a = np.array([1.0 / 2.0, 20.0 / 2.0 - 9.81])
    np.testing.assert_allclose(body.position, [0.3, 0.2] + np.array([0.1, 0]) * tau + 0.5 * a * tau**2)
    assert body.angle == pytest.approx(0.2 * tau + 0.5 * 0.5 * tau**2)
    # the particles: rotated about the centre and carried with it; velocity = V + omega x r
    arm = pos - body.position[:, None]
    np.testing.assert_allclose(np.linalg.norm(arm, axis=0),
                               np.linalg.norm(ref - body.centre[:, None], axis=0))
    np.testing.assert_allclose(vel[0], body.velocity[0] + body.omega * arm[1])
    np.testing.assert_allclose(vel[1], body.velocity[1] - body.omega * arm[0])
    # a body free only to heave keeps its x and its angle
    heave = FloatingBody("h", 0, centre=np.array([0.3, 0.2]), mass=2.0, inertia=0.5, free="z")
    heave.begin_step(0.0)
    heave.set_loads(np.array([5.0, 0.0]), 3.0)
    heave.advance(0.3)
    assert heave.position[0] == 0.3 and heave.angle == 0.0 and heave.position[1] < 0.2


def test_the_force_on_the_body_is_the_reaction_of_the_pair_loop(repo):
    """sum over the fluid of m_i times the acceleration the body's particles give it is minus the
    force the body pass finds: momentum is conserved between fluid and body."""
    setup = build(floating(repo, "floating.centre_z=[0.41]"))
    sim = setup.simulation
    p = sim.particles
    # a disturbed state: the fluid moving, so the viscous term is in the balance too
    rng = np.random.default_rng(4)
    p.vel[:, : p.n_fluid] = rng.normal(0, 0.05, (2, p.n_fluid))
    sim.evaluate_rates()
    body = setup.bodies.bodies[0]
    with_body = sim.acc[:, : p.n_fluid].copy()
    own = p.extras[MOTION_ID] == body.motion_id
    saved = p.mass.copy()
    p.mass[own] = 0.0  # the body's particles contribute nothing to the fluid
    sim.backend.pair_rates(sim)
    p.mass[:] = saved
    reaction = (p.mass[: p.n_fluid] * (with_body - sim.acc[:, : p.n_fluid])).sum(axis=1)
    assert np.abs(body.fluid_force).max() > 10.0  # the water carries the body
    np.testing.assert_allclose(body.fluid_force, -reaction, rtol=1e-9, atol=1e-9)


def test_a_short_run_records_the_body_and_restarts_bit_for_bit(repo, tmp_path):
    case = floating(repo, "gauges.interval=0.005", "output.interval=0.02")
    straight = tmp_path / "straight"
    run_case(case, out=straight, end_time=0.04)
    first = tmp_path / "restarted"
    run_case(case, out=first, end_time=0.02)
    run_case(case, out=first, end_time=0.04, restart=first)
    a = read_gauges(straight / "gauges" / BODIES_FILE)
    b = read_gauges(first / "gauges" / BODIES_FILE)
    np.testing.assert_array_equal(a.time, b.time)
    for name in a.columns:
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)
    z = a["body1 z [m]"]
    assert z[-1] < z[0]  # released 2 cm high, it falls
    assert a["body1 Fz [N/m]"][-1] > 0  # the water pushes it up
    assert np.isnan(a["body1 Fz [N/m]"][0])  # the initial row: no force evaluated yet
    # the bodies' own series beside the particles', restarted as they are
    from pysphysics.io.vtk_output import read_pvd
    from pysphysics.post.results import read_frame

    for run in (straight, first):
        frames = read_pvd(run / "bodies.pvd")
        assert [t for t, _ in frames] == [t for t, _ in read_pvd(run / "particles.pvd")]
    last = read_frame(frames[-1][1])
    setup = build(case)
    n_body = setup.derived["floating_bodies"][0]["particles"]
    assert len(last.points) == n_body and set(np.unique(last["Body"])) == {1}
    np.testing.assert_allclose(last.points[:, -1].mean(), b["body1 z [m]"][-1], atol=1e-6)


@pytest.mark.parametrize("keys, words", [
    (["case.dimensions=3"], ["floating.centre_y", "give one per body"]),
    (["floating.centre_z=[0.42, 0.3]"], ["floating.centre_z", "2 value(s)", "1 bodies"]),
    (["floating.centre_x=[0.05]"], ["inside the tank", "wall layers"]),
    (["floating.density=[-5.0]"], ["floating.density", "positive"]),
    (["floating.size_z=[0.01]"], ["floating.size_z", "2 particle"]),
    (["floating.shapes=\"box box\"", "floating.centre_x=[0.9, 1.0]", "floating.centre_z=[0.42, 0.42]",
      "floating.size_x=[0.2, 0.2]", "floating.size_z=[0.1, 0.1]", "floating.density=[500.0, 500.0]",
      "floating.free=\"\""],
     ["overlap"]),
    (["floating.shapes=\"sphere\""], ["floating.shapes", "box and cylinder"]),
    (["floating.free=\"xy\""], ["floating.free"]),
    (["floating.spring_stiffness=[10.0]"], ["floating.spring_anchor_x", "one value per body"]),
    (["floating.hinge_x=[1.0]"], ["floating.hinge_z", "one value per body"]),
    (["physics.viscosity=\"laminar_sps\""], ["physics.viscosity", "SPS stress"]),
])
def test_bad_floating_bodies_are_refused_with_the_key(repo, keys, words):
    with pytest.raises(CaseError) as e:
        load_case(repo / "cases" / "floating_box_2d.toml", keys)
    for w in words:
        assert w in str(e.value)


def symplectic_free_motion(body, dt, steps):
    """The body's centre and angle under its own constraints and gravity, no fluid, advanced
    as the symplectic integrator places it (loads at n, the half step, loads at n + 1/2)."""
    t, zs, angles = 0.0, [], []
    for _ in range(steps):
        body.begin_step(t)
        body.set_loads(np.zeros(2), 0.0)
        body.advance(t + 0.5 * dt)
        body.set_loads(np.zeros(2), 0.0)
        t += dt
        body.advance(t)
        zs.append(body.position[1])
        angles.append(body.angle)
    return np.arange(1, steps + 1) * dt, np.array(zs), np.array(angles)


def period_of(t, y):
    y = y - 0.5 * (y.max() + y.min())
    i = np.flatnonzero(np.signbit(y[:-1]) != np.signbit(y[1:]))
    crossings = t[i] - y[i] * (t[i + 1] - t[i]) / (y[i + 1] - y[i])
    return 2 * np.diff(crossings).mean()


def test_a_body_on_a_spring_oscillates_at_sqrt_k_over_m():
    k, mass = 1000.0, 10.0  # the weight stretches it by M g / k = 0.1 m of its 0.5 m
    body = FloatingBody("moored", 0, centre=np.array([1.0, 0.5]), mass=mass, inertia=0.1,
                        spring=(k, np.array([1.0, 0.0]), 0.5, False))  # released at the rest length
    t, z, _ = symplectic_free_motion(body, 1e-3, 3000)
    assert period_of(t, z) == pytest.approx(2 * math.pi * math.sqrt(mass / k), rel=1e-3)
    # about the equilibrium where the spring carries the weight: z = 0.5 - M g / k
    assert 0.5 * (z.max() + z.min()) == pytest.approx(0.5 - mass * 9.81 / k, abs=1e-4)


def test_a_hinged_body_swings_as_a_pendulum():
    mass, inertia, arm = 10.0, 0.04167, 0.2
    body = FloatingBody("flap", 0, centre=np.array([1.0, 0.4]), mass=mass, inertia=inertia,
                        hinge=np.array([1.0, 0.4 + arm]))
    body.omega = 0.05  # a small swing
    t, z, angle = symplectic_free_motion(body, 1e-3, 4000)
    expected = 2 * math.pi * math.sqrt((inertia + mass * arm**2) / (mass * 9.81 * arm))
    assert period_of(t, angle) == pytest.approx(expected, rel=2e-3)
    # the centre stays on its circle about the hinge
    x_c = body.position
    assert np.hypot(*(x_c - body.hinge)) == pytest.approx(arm, rel=1e-12)


# --------------------------------------------------------------------------------------------------
# 3D bodies

def test_rotation_vectors_and_matrices_are_inverse():
    from pysphysics.bodies import rotation_matrix, rotation_vector

    w = np.array([0.3, -1.1, 0.7])
    r = rotation_matrix(w)
    np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(r) == pytest.approx(1.0)
    np.testing.assert_allclose(rotation_vector(r), w, atol=1e-12)
    # about y, the 2D convention: the top (+z) towards +x for a positive angle
    np.testing.assert_allclose(rotation_matrix([0.0, 0.1, 0.0]) @ [0, 0, 1],
                               [math.sin(0.1), 0.0, math.cos(0.1)], atol=1e-12)


def test_a_free_3d_body_keeps_its_angular_momentum_and_energy():
    """Torque-free rotation of an asymmetric top (Euler's equations): the angular momentum
    I_w omega and the kinetic energy stay, to the scheme's second order."""
    from pysphysics.bodies import FloatingBody3D

    body = FloatingBody3D("top", 0, centre=np.zeros(3), mass=1.0, inertia=np.array([1.0, 2.0, 3.0]),
                          gravity=np.zeros(3))
    body.omega = np.array([0.1, 2.0, -0.1])  # near the unstable middle axis: it tumbles

    def invariants():
        iw = body.rotation @ body.inertia @ body.rotation.T
        return iw @ body.omega, 0.5 * body.omega @ iw @ body.omega

    l0, e0 = invariants()
    t, dt = 0.0, 1e-3
    spin = []
    for _ in range(5000):
        body.begin_step(t)
        body.set_loads(np.zeros(3), np.zeros(3))
        body.advance(t + 0.5 * dt)
        body.set_loads(np.zeros(3), np.zeros(3))
        t += dt
        body.advance(t)
        spin.append((body.rotation.T @ body.omega)[1])  # about the body's own middle axis
    l1, e1 = invariants()
    np.testing.assert_allclose(l1, l0, atol=2e-3 * np.linalg.norm(l0))
    assert e1 == pytest.approx(e0, rel=2e-3)
    assert min(spin) < 0.0  # it tumbled: the test covers the gyroscopic term


def floating_3d(repo, *extra):
    return load_case(repo / "cases" / "still_water_2d.toml", [
        "case.dimensions=3", "still_water.tank_length=0.6", "still_water.tank_width=0.32",
        "still_water.water_depth=0.25", "still_water.tank_height=0.4", "resolution.dx=0.025",
        "fluid.c0_coefficient=10.0", "floating.shapes=\"sphere box\"",
        "floating.centre_x=[0.175, 0.425]", "floating.centre_y=[0.16, 0.16]",
        "floating.centre_z=[0.26, 0.26]", "floating.size_x=[0.1, 0.1]",
        "floating.size_y=[0.1, 0.1]", "floating.size_z=[0.1, 0.1]",
        "floating.density=[500.0, 500.0]", *extra])


def test_3d_bodies_build_and_the_force_is_the_reaction_of_the_pair_loop(repo):
    setup = build(floating_3d(repo))
    sphere, box = setup.body_shapes
    assert sphere.kind == "sphere" and sphere.volume == pytest.approx(math.pi / 6 * 0.1**3)
    assert archimedes_draft(sphere, 500 * sphere.volume, 1000.0) == pytest.approx(0.05)
    assert archimedes_draft(box, 500 * box.volume, 1000.0) == pytest.approx(0.05)
    np.testing.assert_allclose(np.diag(setup.bodies.bodies[1].inertia), 500 * 1e-3 * 0.02 / 12)
    sim = setup.simulation
    p = sim.particles
    p.vel[:, : p.n_fluid] = np.random.default_rng(2).normal(0, 0.05, (3, p.n_fluid))
    sim.evaluate_rates()
    with_bodies = sim.acc[:, : p.n_fluid].copy()
    saved = p.mass.copy()
    for body in setup.bodies.bodies:
        p.mass[p.extras[MOTION_ID] == body.motion_id] = 0.0
    sim.backend.pair_rates(sim)
    p.mass[:] = saved
    reaction = (p.mass[: p.n_fluid] * (with_bodies - sim.acc[:, : p.n_fluid])).sum(axis=1)
    total = sum(b.fluid_force for b in setup.bodies.bodies)
    assert total[2] > 1.0  # the water holds them up
    np.testing.assert_allclose(total, -reaction, rtol=1e-9, atol=1e-9)
    # a few steps: they move, and the record has the 3D columns
    sim.run(0.01)
    assert setup.bodies.bodies[0].position[2] != 0.26


@pytest.mark.parametrize("keys, words", [
    (["floating.shapes=\"cylinder box\""], ["cylinder is not a 3D body", "box and sphere"]),
    (["floating.centre_y=[0.15]"], ["floating.centre_y", "1 value(s)", "2 bodies"]),
    (["floating.centre_y=[0.03, 0.16]"], ["inside the tank", "y = 0 .. 0.32 m"]),
    (["floating.inertia=[1.0, 1.0]"], ["floating.inertia", "principal moments"]),
])
def test_bad_3d_bodies_are_refused_with_the_key(repo, keys, words):
    with pytest.raises(CaseError) as e:
        floating_3d(repo, *keys)
    for w in words:
        assert w in str(e.value)


def test_the_bodies_record_and_plot_in_2d_and_3d(tmp_path):
    from types import SimpleNamespace

    from pysphysics.bodies import FloatingBody3D
    from pysphysics.io.gauges import BodyRecorder
    from pysphysics.post.gauge_plots import plot_run_gauges

    for dim, body in ((2, FloatingBody("b", 0, centre=np.array([0.5, 0.4]), mass=1.0, inertia=1.0)),
                      (3, FloatingBody3D("b", 0, centre=np.array([0.5, 0.3, 0.4]), mass=1.0,
                                         inertia=np.ones(3)))):
        run = tmp_path / f"{dim}d"
        rec = BodyRecorder(run, [body], 0.1)
        rec.on_step(SimpleNamespace(time=0.0), None)
        body.set_loads(np.arange(1.0, dim + 1), 2.0 if dim == 2 else np.full(3, 2.0))
        body.position = body.position + 0.01
        rec.on_step(SimpleNamespace(time=0.1), None)
        rec.close()
        series = read_gauges(run / "gauges" / BODIES_FILE)
        assert len(series.columns) == (9 if dim == 2 else 18)
        assert np.isnan(series["body1 Fz [N/m]" if dim == 2 else "body1 Fz [N]"][0])
        assert series["body1 z [m]"][1] == pytest.approx(0.41)
        assert (run / "gauges" / "bodies.png") in plot_run_gauges(run)


def test_a_slack_mooring_line_only_pulls():
    line = (500.0, np.array([1.0, 0.0]), 0.3, True)
    body = FloatingBody("buoy", 0, centre=np.array([1.0, 0.25]), mass=1.0, inertia=0.1,
                        spring=line)
    np.testing.assert_array_equal(body.spring_force(), 0.0)  # shorter than the line: slack
    body.position = np.array([1.0, 0.35])
    np.testing.assert_allclose(body.spring_force(), [0.0, -500.0 * 0.05])  # taut: it pulls down
    stiff = FloatingBody("buoy", 0, centre=np.array([1.0, 0.25]), mass=1.0, inertia=0.1,
                         spring=line[:3] + (False,))
    np.testing.assert_allclose(stiff.spring_force(), [0.0, 500.0 * 0.05])  # a spring pushes back


def box_mesh(path, lower, upper):
    """A closed triangle mesh of the box [lower, upper], outward faces, written with meshio."""
    import meshio

    lo, hi = np.asarray(lower, float), np.asarray(upper, float)
    corners = np.array([[(lo, hi)[i][0], (lo, hi)[j][1], (lo, hi)[k][2]]
                        for i in (0, 1) for j in (0, 1) for k in (0, 1)])
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    tris = [t for a, b, c, d in quads for t in ((a, b, c), (a, c, d))]
    meshio.write(path, meshio.Mesh(corners, [("triangle", np.array(tris))]))
    return path


def test_a_mesh_body_has_the_mass_properties_and_particles_of_its_solid(tmp_path):
    from pysphysics.cases.mesh_body import MeshShape

    mesh = box_mesh(tmp_path / "box.obj", (0, 0, 0), (200, 200, 100))  # in mm
    shape = MeshShape.from_file(mesh, (0.5, 0.3, 0.3), scale=1e-3)
    assert shape.volume == pytest.approx(0.004)
    np.testing.assert_allclose(shape.lower(), [0.4, 0.2, 0.25], atol=1e-12)
    np.testing.assert_allclose(shape.inertia(2.0), np.diag([2 * 0.05 / 12, 2 * 0.05 / 12,
                                                            2 * 0.08 / 12]), atol=1e-12)
    # the same particles and ghosts as the box it is
    box = BodyShape("box", (0.5, 0.3, 0.3), (0.2, 0.2, 0.1))
    pts = body_particles(shape, 0.02, 3)
    assert len(pts) == len(body_particles(box, 0.02, 3))
    np.testing.assert_allclose(shape.signed_distance(pts), box.signed_distance(pts), atol=1e-12)
    # each ghost the mirror through the nearest surface point: outside as far as it is inside
    g = ghost_points(shape, pts)
    np.testing.assert_allclose(shape.signed_distance(g), -shape.signed_distance(pts), atol=1e-12)
    np.testing.assert_allclose(box.signed_distance(0.5 * (g + pts)), 0.0, atol=1e-12)


def test_mesh_files_that_cannot_be_bodies_are_refused(repo, tmp_path):
    import meshio

    open_mesh = tmp_path / "open.obj"  # a box with its lid missing
    box_mesh(open_mesh, (0, 0, 0), (0.1, 0.1, 0.1))
    m = meshio.read(open_mesh)
    meshio.write(open_mesh, meshio.Mesh(m.points, [("triangle", m.cells[0].data[:-2])]))
    keys = ["floating.shapes=\"mesh box\"", f"floating.mesh_file=\"{open_mesh}\""]
    with pytest.raises(CaseError, match="not closed"):
        floating_3d(repo, *keys)
    with pytest.raises(CaseError, match="cannot be read"):
        floating_3d(repo, "floating.shapes=\"mesh box\"", "floating.mesh_file=\"missing.stl\"")
    with pytest.raises(CaseError, match="mesh_file must name"):
        floating_3d(repo, "floating.shapes=\"mesh box\"")
    # a closed one builds, with the tensor of its solid
    good = box_mesh(tmp_path / "good.obj", (0, 0, 0), (0.1, 0.1, 0.1))
    setup = build(floating_3d(repo, "floating.shapes=\"mesh box\"", f"floating.mesh_file=\"{good}\""))
    assert setup.body_shapes[0].kind == "mesh"
    assert setup.bodies.bodies[0].inertia.shape == (3, 3)
    assert setup.derived["floating_bodies"][0]["particles"] == len(
        body_particles(BodyShape("box", (0.175, 0.16, 0.26), (0.1,) * 3), 0.025, 4))

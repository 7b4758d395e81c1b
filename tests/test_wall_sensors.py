"""Wall pressure sensors and wire gauges (issue 21): the pressure extrapolated onto a wall face
(Adami et al. 2012) reads the hydrostatic pressure on the face, in a corner 3 mm above the bed
and under an accelerating wall, where a point probe in the fluid does not; a sensor averages over
its area; the wire gauge reads the water column, so a sheet over the gauge adds its thickness, not
its height; and the case keys reach the CSV of a real run."""

import numpy as np
import pytest

from pysphysics.cli import main
from pysphysics.interpolation import Interpolator
from pysphysics.io.casefile import load_case
from pysphysics.io.gauges import SENSORS_FILE, parse_normals, read_gauges, sensor_points
from pysphysics.runner import run_case
from test_interpolation import lattice

DX = 0.01
H = 1.7 * DX
RHO0, G = 1000.0, 9.81
DEPTH = 0.3  # m: 30 particles deep


def hydrostatic_block(width=40, depth=30, jitter=0.0):
    """A 2D block of water [0, width dx] x [0, depth dx] at rest: positions, volumes, the exact
    hydrostatic pressure and the density."""
    pos, _ = lattice(2, (width, depth), dx=DX, jitter=jitter, seed=7)
    p = RHO0 * G * (depth * DX - pos[1])
    return pos, np.full(pos.shape[1], DX**2), p, np.full(pos.shape[1], RHO0)


def test_wall_pressure_reads_the_hydrostatic_pressure_on_the_faces():
    pos, vol, p, rho = hydrostatic_block(jitter=0.05)
    interp = Interpolator(pos, vol, "wendland_c2", H, 2)
    # the bed under the middle, the side wall half way down, the corner 3 mm above the bed
    faces = np.array([[0.2, 0.0], [0.0, 0.15], [0.0, 0.003]]).T
    exact = RHO0 * G * (DEPTH - faces[1])
    read = interp.wall_pressure(faces, p, rho, (0.0, -G))
    np.testing.assert_allclose(read, exact, rtol=2e-3)
    # a point probe (Shepard of the fluid pressure) on the bed reads the particles' mean depth:
    # about rho g (0.6 h) low; on the face it is not the pressure on the face
    probe = interp.interpolate(faces, p)
    assert exact[0] - probe[0] > 0.3 * RHO0 * G * H
    # dry: above the water the face reads 0, not NaN
    assert interp.wall_pressure(np.array([[0.0], [0.5]]), p, rho, (0.0, -G))[0] == 0.0


def test_wall_pressure_carries_the_wall_acceleration():
    """A tank accelerating at a along +x, no gravity: the fluid presses on the wall behind it
    (the face at x = 0, normal +x) with p = rho a (x_f - x_w) more than at a fluid particle."""
    pos, vol, _, rho = hydrostatic_block()
    a = 3.0
    width = 40 * DX
    p = RHO0 * a * (width - pos[0])  # the steady pressure of the accelerating water
    interp = Interpolator(pos, vol, "wendland_c2", H, 2)
    face = np.array([[0.0], [0.15]])
    read = interp.wall_pressure(face, p, rho, (0.0, 0.0), wall_acceleration=(a, 0.0))[0]
    assert read == pytest.approx(RHO0 * a * width, rel=2e-3)
    at_rest = interp.wall_pressure(face, p, rho, (0.0, 0.0))[0]
    assert RHO0 * a * width - at_rest > 0.3 * RHO0 * a * H  # the acceleration term matters


def test_spray_on_a_face_weighs_by_the_space_it_fills():
    """Three particles at 40 rho g H touching a wall: Shepard's mean reads their full pressure, the
    open-space mean (D = max(phi_f, 1 - phi_w)) a share of it; over a face covered by water the two
    agree."""
    wall, _ = lattice(2, (4, 20), dx=DX)
    wall[0] -= 4 * DX  # wall particles behind the face x = 0
    wall_vol = np.full(wall.shape[1], DX**2)
    walls = Interpolator(wall, wall_vol, "wendland_c2", H, 2)
    face = np.array([[0.0], [0.1]])
    phi_w = walls.fluid_fraction(face)
    assert phi_w[0] == pytest.approx(0.5, abs=5e-3)
    spray = np.array([[0.5 * DX, 0.5 * DX, 1.5 * DX], [0.095, 0.105, 0.1]])
    p_spray = np.full(3, 40 * RHO0 * G * 0.6)
    fluid = Interpolator(spray, np.full(3, DX**2), "wendland_c2", H, 2)
    rho = np.full(3, RHO0)
    shepard = fluid.wall_pressure(face, p_spray, rho, (0.0, 0.0))[0]
    weighted = fluid.wall_pressure(face, p_spray, rho, (0.0, 0.0), wall_fraction=phi_w)[0]
    assert shepard == pytest.approx(p_spray[0], rel=1e-12)
    share = fluid.fluid_fraction(face)[0] / (1.0 - phi_w[0])
    assert 0.05 < share < 0.9  # three particles within dx of the point: 2/3 of its space
    assert weighted == pytest.approx(share * p_spray[0], rel=1e-9)
    # water over the whole face: the two readings agree within the lattice's sum
    pos, vol, p, rho = hydrostatic_block()
    full = Interpolator(pos, vol, "wendland_c2", H, 2)
    a = full.wall_pressure(face, p, rho, (0.0, -G))[0]
    b = full.wall_pressure(face, p, rho, (0.0, -G), wall_fraction=phi_w)[0]
    assert b == pytest.approx(a, rel=5e-3)


def test_sensor_points_sample_the_sensing_area():
    # 2D: a segment of the diameter along the face, midpoints
    seg = sensor_points((1.0, 0.05), (0, -1.0), 0.0084, 0.002, 2)
    assert seg.shape == (2, 5)
    np.testing.assert_allclose(seg[0], 1.0)
    np.testing.assert_allclose(seg[1].mean(), 0.05)
    assert seg[1].max() - seg[1].min() == pytest.approx(0.0084 * 4 / 5)
    # on a z face the segment runs along x
    flat = sensor_points((0.3, 0.0), (2, 1.0), 0.01, 0.001, 2)
    np.testing.assert_allclose(flat[1], 0.0)
    # 3D: a disc on the face, centred, its points within the radius, the area's share of a grid
    disc = sensor_points((0.8, 0.5, 0.02), (0, 1.0), 0.02, 0.001, 3)
    np.testing.assert_allclose(disc[0], 0.8)
    np.testing.assert_allclose(disc[1:].mean(axis=1), (0.5, 0.02), atol=1e-12)
    assert np.hypot(disc[1] - 0.5, disc[2] - 0.02).max() <= 0.01
    assert disc.shape[1] == pytest.approx(np.pi / 4 * 20**2, rel=0.03)
    # smaller than the spacing: the centre alone
    assert sensor_points((0.8, 0.5, 0.02), (0, 1.0), 0.001, 0.002, 3).shape == (3, 1)
    assert parse_normals("+x -z", 2) == [(0, 1.0), (2, -1.0)]
    with pytest.raises(ValueError, match="x-z plane"):
        parse_normals("+y", 2)


def test_a_sensor_on_a_pressure_gradient_averages_over_its_area():
    """On a face with a linear pressure profile the area average equals the centre value; with a
    kink (the free surface crossing the sensor) it is the mean of the wet part, not the centre."""
    pos, vol, p, rho = hydrostatic_block()
    interp = Interpolator(pos, vol, "wendland_c2", H, 2)
    seg = sensor_points((0.0, 0.15), (0, 1.0), 0.04, 0.5 * DX, 2)
    read = interp.wall_pressure(seg, p, rho, (0.0, -G))
    assert read.mean() == pytest.approx(RHO0 * G * 0.15, rel=2e-3)
    # across the surface: half the sensor dry
    seg = sensor_points((0.0, DEPTH), (0, 1.0), 0.04, 0.5 * DX, 2)
    read = interp.wall_pressure(seg, p, rho, (0.0, -G))
    centre = interp.wall_pressure(np.array([[0.0], [DEPTH]]), p, rho, (0.0, -G))[0]
    assert read.mean() > 2 * centre
    assert read.mean() == pytest.approx(RHO0 * G * 0.01 / 2, rel=0.25)  # wet half, mean 1 cm


def _with_sheet(sheet_height):
    """Still water DEPTH deep over a bed of 4 wall layers, and a sheet two particles thick whose
    bottom is ``sheet_height`` above the still level."""
    water, _ = lattice(2, (40, 30), dx=DX)
    sheet, _ = lattice(2, (40, 2), dx=DX)
    sheet[1] += DEPTH + sheet_height
    bed, _ = lattice(2, (40, 4), dx=DX)
    bed[1] -= 4 * DX
    fluid = np.hstack([water, sheet])
    vol = np.full(fluid.shape[1], DX**2)
    return Interpolator(fluid, vol, "wendland_c2", H, 2, walls=(bed, np.full(bed.shape[1], DX**2)))


def test_wire_gauge_reads_the_water_column_not_the_top_of_a_sheet():
    lines = np.array([0.2])
    still = _with_sheet(10.0)  # the sheet far above the line's range: still water alone
    # the lattice's fluid fraction averages a little below 1 (Wendland C2, h = 1.7 dx): the
    # column reads 0.037 dx low on 30 particles (0.12 %)
    assert still.wire_elevation(lines, 0.0, 0.6)[0] == pytest.approx(DEPTH, abs=0.05 * DX)
    assert still.surface_elevation(lines, 0.0, 0.6)[0] == pytest.approx(DEPTH, abs=0.02 * DX)
    sheet = _with_sheet(0.1)  # a 2 dx sheet 10 cm above the water
    wire = sheet.wire_elevation(lines, 0.0, 0.6)[0]
    crossing = sheet.surface_elevation(lines, 0.0, 0.6)[0]
    assert wire == pytest.approx(DEPTH + 2 * DX, abs=0.05 * DX)
    assert crossing == pytest.approx(DEPTH + 0.1 + 2 * DX, abs=0.05 * DX)
    # a dry line reads the bed
    assert sheet.wire_elevation(np.array([2.0]), 0.0, 0.6)[0] == 0.0


SENSORS = ["resolution.dx=0.025", "gauges.interval=0.01", "output.interval=0.02",
           "gauges.surface_x=[0.5]", 'gauges.surface_reading="wire"',
           "gauges.sensor_x=[0.5, 0.0, 0.0]", "gauges.sensor_z=[0.0, 0.25, 0.003]",
           'gauges.sensor_normals="+z +x +x"', "gauges.sensor_diameter=0.02"]


def test_a_run_records_the_sensors_and_the_wire_gauge(repo, tmp_path):
    case = load_case(repo / "cases" / "still_water_2d.toml", SENSORS)
    run_case(case, out=tmp_path, end_time=0.03)
    rec = read_gauges(tmp_path / "gauges" / SENSORS_FILE)
    rho_g = case.fluid.rho0 * case.fluid.gravity
    np.testing.assert_allclose(rec.time, [0.0, 0.01, 0.02, 0.03], atol=1e-3)
    for name, z in (("x=0.5 z=0 +z", 0.0), ("x=0 z=0.25 +x", 0.25), ("x=0 z=0.003 +x", 0.003)):
        # the start-up's pressure waves swing the fluid's pressure by 1.5 % here (dynamic walls,
        # 20 particles deep); a probe's reading on the face would be rho g 0.6 h = 5 % low
        np.testing.assert_allclose(rec[f"p [Pa] at {name}"], rho_g * (0.5 - z), rtol=0.02)
    assert any("Adami" in c for c in rec.comments)
    wire = read_gauges(tmp_path / "gauges" / "surface.csv")
    np.testing.assert_allclose(wire["z_surface [m] at x=0.5"], 0.5, atol=0.1 * 0.025)
    assert any("wire gauge" in c for c in wire.comments)
    assert main(["plot", str(tmp_path), "--out", str(tmp_path / "plots")]) == 0
    assert (tmp_path / "plots" / "sensors.png").stat().st_size > 1000


@pytest.mark.parametrize("sets,words", [
    (["gauges.sensor_x=[0.5, 0.2]", "gauges.sensor_z=[0.0, 0.0]", 'gauges.sensor_normals="+z"'],
     ["gauges.sensor_normals", "one face normal per sensor", "got 1"]),
    (["gauges.sensor_x=[0.5]", "gauges.sensor_z=[0.0]", 'gauges.sensor_normals="+y"'],
     ["gauges.sensor_normals", "x-z plane"]),
    (["gauges.sensor_x=[0.5]", "gauges.sensor_z=[]", 'gauges.sensor_normals="+z"'],
     ["gauges.sensor_z", "one value per sensor"]),
    (["gauges.sensor_x=[0.5]", "gauges.sensor_z=[0.0]", 'gauges.sensor_normals="up"'],
     ["gauges.sensor_normals", "+x, -x"]),
])
def test_bad_sensor_keys_are_named(repo, capsys, sets, words):
    args = ["check", str(repo / "cases" / "still_water_2d.toml")]
    for s in sets:
        args += ["--set", s]
    assert main(args) == 2
    err = capsys.readouterr().err
    for w in words:
        assert w in err
    assert "Traceback" not in err


def test_first_impact_figures_of_a_known_record():
    """A 0.5 ms spike to 10 rho g H on a 2 rho g H plateau before T = 4.5, and a larger one after it
    (the second impact, not counted): the raw peak is the spike's, the 1 ms mean about half of it,
    and the peer's 0.01 sqrt(H/g) output, whose times fall either side of the spike, sees only the
    plateau."""
    from pysphysics.post.validate_impact import PEER_SPACING, first_impact, peer_reference

    depth, rho_g = 0.6, RHO0 * G
    t_unit = np.sqrt(depth / G)
    t = np.arange(0.0, 6.0 * t_unit, 0.0001)
    p = np.zeros_like(t)
    start = 2.5 * t_unit
    p[(t >= start) & (t < start + 0.02)] = 2.0 * rho_g * depth
    spacing = PEER_SPACING * t_unit  # 2.47 ms
    between = (np.ceil(start / spacing) + 1) * spacing  # a peer output time on the plateau
    spike = (t >= between + 0.3 * spacing) & (t < between + 0.5 * spacing)
    p[spike] = 10.0 * rho_g * depth
    p[t > 5.0 * t_unit] = 30.0 * rho_g * depth  # after T = 4.5: not the first impact
    f = first_impact(t, p, depth, RHO0, G, window=0.001)
    assert f["peak"] == pytest.approx(10.0)
    assert f["T_first"] == pytest.approx(2.5, abs=1e-3)  # the plateau's start
    assert f["T_peak"] == pytest.approx((between + 0.3 * spacing) / t_unit, abs=1e-3)
    assert 5.0 < f["peak_window"] < 10.0
    assert f["peak_peer_spacing"] == pytest.approx(2.0)
    rows = {(r["scheme"], r["H_over_dx"]): r for r in peer_reference()}
    assert rows[("wcsph", 40.0)]["P1_peak1_p_over_rhogH"] == pytest.approx(2.8005)


def test_a_sample_reads_only_the_fluid_near_its_gauges_and_reads_the_same(repo, tmp_path,
                                                                          monkeypatch):
    """A sample interpolates from the fluid within one support of its lines and points only:
    every particle within the kernel's reach of a reading is among them, far fewer than the
    fluid, and the readings are those of the whole fluid to round-off."""
    from pysphysics.assemble import build
    from pysphysics.io.gauges import GaugeRecorder
    from pysphysics.observers import gauge_recorder

    case = load_case(repo / "cases" / "dambreak_2d.toml", [
        "resolution.dx=0.05", "gauges.surface_x=[0.6]", 'gauges.surface_reading="wire"',
        "gauges.sensor_x=[0.5, 0.0]", "gauges.sensor_z=[0.0, 0.3]",
        'gauges.sensor_normals="+z +x"', "gauges.sensor_diameter=0.1",
        "gauges.probe_x=[0.4]", "gauges.probe_z=[0.2]"])
    setup = build(case)
    sim = setup.simulation
    for _ in range(30):  # the column falling: a field that is not uniform
        sim.advance(1.0)
    rec = gauge_recorder(setup, tmp_path / "near")
    p, nf = sim.particles, sim.particles.n_fluid
    near = rec._fluid_near(p.pos[:, :nf])
    assert 0 < near.size < 0.6 * nf
    support = 2.0 * setup.scheme.h
    x, z = p.pos[:, :nf]
    reach = np.zeros(nf, dtype=bool)
    for line in rec.surface_points[0]:
        reach |= np.abs(x - line) < support
    for pts in [*rec.sensor_points, rec.probe_points]:
        for px, pz in pts.T:
            reach |= np.hypot(x - px, z - pz) < support
    assert set(np.flatnonzero(reach)) <= set(near)
    rec.sample(sim)
    rec.close()
    monkeypatch.setattr(GaugeRecorder, "_fluid_near", lambda self, pos: np.arange(pos.shape[1]))
    every = gauge_recorder(setup, tmp_path / "all")
    every.sample(sim)
    every.close()
    for name in ("surface.csv", SENSORS_FILE, "probes.csv"):
        a = read_gauges(tmp_path / "near" / "gauges" / name)
        b = read_gauges(tmp_path / "all" / "gauges" / name)
        assert list(a.columns) == list(b.columns)
        for col in a.columns:
            np.testing.assert_allclose(a[col], b[col], rtol=2e-6, atol=1e-6, err_msg=col)


def test_a_recorder_kept_over_a_run_reads_what_a_new_one_reads(repo, tmp_path):
    """The walls a recorder selected at its first sample are reused only while the wall block
    keeps its order: in a moving tank the walls are sorted again every step, and a kept recorder
    must read the sensor as a new one does."""
    from pysphysics.assemble import build
    from pysphysics.observers import gauge_recorder

    case = load_case(repo / "cases" / "sloshing_2d.toml", [
        "resolution.dx=0.025", "gauges.interval=0.001", "tank_motion.roll_amplitude=10.0",
        "tank_motion.roll_period=2.0", "tank_motion.ramp_periods=0.0",
        "tank_motion.cycles=0.0"])
    setup = build(case)
    sim = setup.simulation
    kept = gauge_recorder(setup, tmp_path / "kept")
    kept.sample(sim)
    order = sim.particles.pid[sim.particles.n_fluid:].copy()
    while sim.time < 0.2:
        sim.advance(0.2)
    assert not np.array_equal(order, sim.particles.pid[sim.particles.n_fluid:])  # re-sorted
    kept.sample(sim)
    kept.close()
    new = gauge_recorder(setup, tmp_path / "new")
    new.sample(sim)
    new.close()
    for name in (SENSORS_FILE, "surface.csv"):
        a = read_gauges(tmp_path / "kept" / "gauges" / name)
        b = read_gauges(tmp_path / "new" / "gauges" / name)
        for col in a.columns:
            np.testing.assert_allclose(a[col][-1], b[col][-1], rtol=2e-6, atol=1e-6,
                                       err_msg=col)

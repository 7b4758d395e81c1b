"""A moving (sloshing) tank (issue 24): the rigid motion's kinematics, the case keys and their
refusals, the guards and the gauges in the tank's frame, and a short run whose walls are where the
motion puts them. The natural-period validation is slow: tests/test_validation_sloshing.py."""

import math

import numpy as np
import pytest

from pysphysics.assemble import build
from pysphysics.boundaries.motion import (MOTION_REF, RegularSignal, TabulatedSignal,
                                          TankMotion, tank_motion)
from pysphysics.cli import main
from pysphysics.io.casefile import CaseError, load_case
from pysphysics.io.gauges import MOVING_TANK_NOTE, SURFACE_FILE, read_gauges
from pysphysics.runner import run_case

ROLL = ["tank_motion.sway_amplitude=0.1", "tank_motion.sway_period=2.0",
        "tank_motion.roll_amplitude=10.0", "tank_motion.roll_period=2.0",
        "tank_motion.ramp_periods=0.0", "tank_motion.cycles=0.0"]


def sloshing(repo, *extra):
    return load_case(repo / "cases" / "sloshing_2d.toml",
                     ["resolution.dx=0.025", "gauges.surface_x=[0.1, 0.5, 0.9]", *extra])


def motion(dim=2):
    sway = RegularSignal(0.05, 1.3, ramp_time=0.4, stop_time=3.9)
    roll = RegularSignal(math.radians(8.0), 1.7, ramp_time=0.5)
    pivot = np.array([0.4, 0.2, 0.1][:dim]) if dim == 3 else np.array([0.4, 0.1])
    return TankMotion(sway, roll, pivot)


@pytest.mark.parametrize("dim", [2, 3])
def test_the_velocity_and_acceleration_are_the_rates_of_the_position(dim):
    m = motion(dim)
    ref = np.random.default_rng(3).uniform(-1, 1, (dim, 7))
    for t in (0.3, 1.1, 2.45, 3.8):
        eps = 1e-6
        pos, vel = m.place(ref, t)
        ahead, _ = m.place(ref, t + eps)
        behind, _ = m.place(ref, t - eps)
        np.testing.assert_allclose(vel, (ahead - behind) / (2 * eps), atol=1e-7)
        if dim == 3:
            np.testing.assert_array_equal(pos[1], ref[1])  # a roll about y leaves y
        # the acceleration of one point, against the rate of its velocity
        v_ahead = m.place(ref[:, :1], t + 1e-4)[1][:, 0]
        v_behind = m.place(ref[:, :1], t - 1e-4)[1][:, 0]
        np.testing.assert_allclose(m.acceleration(ref[:, 0], t), (v_ahead - v_behind) / 2e-4,
                                   atol=1e-5)
        # the tank frame is the rest frame: to_tank undoes place, distances are kept
        np.testing.assert_allclose(m.to_tank(pos, t), ref, atol=1e-12)
        np.testing.assert_allclose(np.linalg.norm(pos[:, 1:] - pos[:, :1], axis=0),
                                   np.linalg.norm(ref[:, 1:] - ref[:, :1], axis=0), rtol=1e-12)


def test_a_stopped_signal_fades_out_to_rest():
    s = RegularSignal(0.01, 1.0, ramp_time=1.0, stop_time=3.0)
    for t in (0.0, 2.99999999, 3.0, 5.0):
        x, u = s(t)
        assert abs(x) < 1e-9 and abs(u) < 1e-7
    # the rate is the derivative of the value, on the fade-out too
    for t in (0.4, 1.5, 2.3, 2.9):
        assert s(t)[1] == pytest.approx((s(t + 1e-6)[0] - s(t - 1e-6)[0]) / 2e-6, abs=1e-7)
    assert abs(s(1.25)[0]) == pytest.approx(0.01)  # full amplitude between the ramps
    # without a stop time the wavemaker's signal is what it was
    assert RegularSignal(0.01, 1.0, 1.0)(7.3) == RegularSignal(0.01, 1.0, 1.0, stop_time=math.inf)(7.3)


def test_the_swept_box_holds_the_tank_wherever_it_goes():
    m = motion()
    walls = np.random.default_rng(5).uniform(0, 1, (2, 200))
    lo, hi = m.swept_box(walls, 0.0)
    for t in np.linspace(0, 5, 401):
        pos = m.place(walls, t)[0]
        assert np.all(pos >= lo[:, None] - 1e-12) and np.all(pos <= hi[:, None] + 1e-12)


def test_the_case_builds_a_tank_whose_walls_all_move(repo):
    case = sloshing(repo, *ROLL)
    setup = build(case)
    p, tank = setup.particles, setup.tank_motion
    assert isinstance(tank, TankMotion)
    nf = p.n_fluid
    assert np.all(p.extras["motion_id"][nf:] == 0)
    # the default pivot: the middle of the tank's floor
    np.testing.assert_allclose(tank.pivot, [0.5 * setup.scene.tank_upper[0], 0.0])
    # the cell grid holds the tank at its furthest roll and sway
    setup.simulation.motions.apply(p, 0.5)  # X = 0.1 m, theta = 10 deg
    lo = setup.simulation.cells.origin
    assert np.all(p.pos[:, nf:] > lo[:, None])
    # the resolved case reads it back, and check prints it
    assert "tank motion" in main_output(["check", str(repo / "cases" / "sloshing_2d.toml")])


def main_output(argv):
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main(argv) == 0
    return buf.getvalue()


def test_no_tank_motion_leaves_the_walls_fixed(repo):
    setup = build(load_case(repo / "cases" / "still_water_2d.toml"))
    assert setup.tank_motion is None and setup.simulation.motions is None
    assert tank_motion(setup.case, setup.scene.tank_lower, setup.scene.tank_upper) is None


def transported(setup, t):
    """The still water of ``setup`` carried rigidly with its tank to time t (the fluid at rest in
    the tank's frame)."""
    sim, tank = setup.simulation, setup.tank_motion
    p = sim.particles
    nf = p.n_fluid
    p.pos[:, :nf] = tank.place(p.extras[MOTION_REF][:, :nf], t)[0]
    sim.motions.apply(p, t)
    sim.time = t


def test_the_guards_check_the_walls_in_the_tank_frame(repo):
    from pysphysics.guards import GuardFailure, Guards

    setup = build(sloshing(repo, *ROLL))
    sim = setup.simulation
    transported(setup, 0.5)  # rolled 10 degrees and swayed 0.1 m: inside its walls
    sim.guards.check(sim)
    # the same positions checked against the tank at rest: water behind its walls
    g = sim.guards
    at_rest = Guards(g.bounds, setup.case.fluid.rho0, *g.density_band)
    with pytest.raises(GuardFailure, match="crossed a wall"):
        at_rest.check(sim)
    # a particle pushed through the moving tank's right wall is caught
    p = sim.particles
    right = int(np.argmax(p.extras[MOTION_REF][0, : p.n_fluid]))
    p.pos[:, right] = setup.tank_motion.place(np.array([[1.05], [0.2]]), 0.5)[0][:, 0]
    with pytest.raises(GuardFailure, match="crossed a wall") as e:
        sim.guards.check(sim)
    # the diagnosis measures it in the tank's frame: 5 cm behind the right wall (against the
    # walls at rest the rolled water would read 117 particles up to 0.176 m behind them)
    assert "right wall" in str(e.value) and "0.05" in str(e.value), str(e.value)


def values(series):
    """The first sample of every gauge in a gauge file read back."""
    return np.array([col[0] for col in series.columns.values()])


def test_gauges_fixed_to_the_tank_read_the_water_it_carries(repo, tmp_path):
    from pysphysics.observers import gauge_recorder

    case = sloshing(repo, *ROLL, "gauges.probe_x=[0.5]", "gauges.probe_z=[0.25]")
    readings = []
    for t in (0.0, 0.5):
        setup = build(case)
        transported(setup, t)
        rec = gauge_recorder(setup, tmp_path / f"t{t}")
        rec.sample(setup.simulation)
        rec.close()
        readings.append(read_gauges(tmp_path / f"t{t}" / "gauges" / SURFACE_FILE))
    rest, rolled = (values(r) for r in readings)
    np.testing.assert_allclose(rolled, rest, atol=1e-9)
    depth = setup.scene.water_level
    np.testing.assert_allclose(rest, depth, atol=0.25 * case.resolution.dx)
    assert MOVING_TANK_NOTE in (tmp_path / "t0.5" / "gauges" / SURFACE_FILE).read_text()
    # read in the inertial frame instead, the rolled water is not at the gauge's level
    setup = build(case)
    transported(setup, 0.5)
    rec = gauge_recorder(setup, tmp_path / "inertial")
    rec.frame = None
    rec.sample(setup.simulation)
    rec.close()
    inertial = values(read_gauges(tmp_path / "inertial" / "gauges" / SURFACE_FILE))
    assert np.max(np.abs(inertial - rest)) > 0.05


def test_a_short_run_moves_the_walls_with_the_tank(repo, tmp_path):
    case = sloshing(repo, "tank_motion.sway_amplitude=0.01", "tank_motion.sway_period=0.2",
                    "tank_motion.ramp_periods=0.0")

    class Last:
        def on_step(self, sim, info):
            self.sim = sim

        def on_output(self, sim):
            pass

    last = Last()
    summary = run_case(case, out=tmp_path, end_time=0.05, observers=[last])
    assert summary.outcome == "done" and summary.outside_tank == 0
    p, t = last.sim.particles, last.sim.time
    nf = p.n_fluid
    expected = p.extras[MOTION_REF][0, nf:] + 0.01 * math.sin(2 * math.pi * t / 0.2)
    np.testing.assert_allclose(p.pos[0, nf:], expected, atol=1e-12)
    assert MOVING_TANK_NOTE in (tmp_path / "gauges" / SURFACE_FILE).read_text()


@pytest.mark.parametrize("case, keys, words", [
    ("wavetank_piston", ["tank_motion.sway_amplitude=0.01"], ["[tank_motion]", "wave flume"]),
    ("still_water_2d", ["tank_motion.sway_amplitude=0.01", "tank_motion.sway_file=\"m.csv\""],
     ["not both"]),
    ("still_water_2d", ["tank_motion.roll_amplitude=2.0", "tank_motion.pivot=[0.5, 0.1, 0.0]"],
     ["tank_motion.pivot", "2 coordinates"]),
    ("still_water_2d", ["tank_motion.sway_amplitude=2.0"], ["tank_motion.sway_amplitude", "length"]),
    ("still_water_2d", ["tank_motion.roll_amplitude=60.0"], ["tank_motion.roll_amplitude"]),
    ("still_water_2d", ["tank_motion.roll_file=\"missing.csv\""],
     ["tank_motion.roll_file", "cannot be read"]),
])
def test_bad_tank_motions_are_refused_with_the_key(repo, case, keys, words):
    with pytest.raises(CaseError) as e:
        load_case(repo / "cases" / f"{case}.toml", keys)
    text = str(e.value)
    for w in words:
        assert w in text


def test_a_roll_from_a_file_in_degrees(repo, tmp_path):
    f = tmp_path / "roll.csv"
    f.write_text("time,angle\n0,0\n1,5\n2,0\n")
    case_file = tmp_path / "case.toml"
    case_file.write_text((repo / "cases" / "sloshing_2d.toml").read_text()
                         .replace("sway_amplitude = 0.002", "roll_file = \"roll.csv\""))
    setup = build(load_case(case_file, ["resolution.dx=0.025"]))
    roll = setup.tank_motion.roll
    assert isinstance(roll, TabulatedSignal) and setup.tank_motion.sway is None
    assert roll(1.0)[0] == pytest.approx(math.radians(5.0))


def test_a_3d_tank_rolls_about_y(repo):
    """The tank motion in 3D: a roll about the y axis through the floor's middle moves every
    wall particle where the motion has it (y unchanged), and the run's guards see the water
    inside its rolling walls."""
    case = load_case(repo / "cases" / "still_water_2d.toml", [
        "case.dimensions=3", "still_water.tank_length=0.3", "still_water.tank_width=0.2",
        "still_water.water_depth=0.15", "still_water.tank_height=0.3", "resolution.dx=0.025",
        "fluid.c0_coefficient=10.0", "tank_motion.roll_amplitude=3.0",
        "tank_motion.roll_period=0.2", "tank_motion.ramp_periods=0.0"])
    setup = build(case)
    sim, tank = setup.simulation, setup.tank_motion
    np.testing.assert_allclose(tank.pivot, [0.15, 0.1, 0.0])
    sim.run(0.05)  # a quarter period: rolled 3 degrees
    p = sim.particles
    nf = p.n_fluid
    ref = p.extras[MOTION_REF][:, nf:]
    expected = tank.place(ref, sim.time)[0]
    np.testing.assert_allclose(p.pos[:, nf:], expected, atol=1e-12)
    np.testing.assert_allclose(p.pos[1, nf:], ref[1], atol=1e-15)
    assert math.degrees(tank.state(sim.time)[2]) == pytest.approx(3.0, rel=1e-6)

"""Stability guards: each failure stops cleanly with its exit code, message and failure files."""

import numpy as np
import pytest

from pysphysics.cli import main
from pysphysics.guards import EXIT_DIVERGED, EXIT_PARTICLES_LOST, GuardFailure
from pysphysics.io.casefile import load_case
from pysphysics.post.results import read_series
from pysphysics.assemble import build
from test_neighbours import random_set

COARSE = ["resolution.dx=0.05"]


def coarse_setup(repo, *extra):
    return build(load_case(repo / "cases" / "dambreak_2d.toml", COARSE + list(extra)))


def test_too_soft_fluid_stops_with_the_density_guard(repo, tmp_path, capsys):
    rc = main(["run", str(repo / "cases" / "dambreak_2d.toml"), "--out", str(tmp_path),
               "--end-time", "0.5", "--set", "resolution.dx=0.05", "--set", "fluid.c0_coefficient=1.5",
               "--set", "output.interval=0.01"])
    err = capsys.readouterr().err
    assert rc == EXIT_DIVERGED
    assert "density" in err and "c0_coefficient" in err and "Traceback" not in err
    # what was measured, and the cause it points to: a flow near the speed of sound, compressed
    # over many steps (not a jump: the time step is not blamed)
    measured, causes = err.split("Measured: ", 1)[1].split("Likely causes: ", 1)
    assert "Mach" in measured and "changed by up to" in measured
    assert "too fast for the speed of sound" in causes and "time.cfl" not in causes
    assert (tmp_path / "failure_last_good.vtu").is_file()
    assert (tmp_path / "failure_offending.vtu").is_file()
    frames = read_series(tmp_path)  # what was written before stays viewable
    assert len(frames) >= 2 and all(np.all(np.isfinite(f.arrays["Pressure"])) for f in frames)
    assert "guard failed" in (tmp_path / "run.log").read_text()


def test_non_finite_state_is_caught(repo):
    s = coarse_setup(repo)
    s.particles.vel[0, 10] = np.nan
    culprit = s.particles.pid[10]
    with pytest.raises(GuardFailure) as e:
        s.simulation.advance(1.0)
    assert e.value.check == "non-finite" and e.value.exit_code == EXIT_DIVERGED
    assert culprit in set(s.particles.pid[e.value.offending])


def test_escaped_particles_stop_the_run_or_are_dropped(repo):
    s = coarse_setup(repo)
    s.particles.pos[-1, :3] = 100.0  # far above the domain
    with pytest.raises(GuardFailure) as e:
        s.simulation.advance(1.0)
    assert e.value.check == "escaped" and e.value.exit_code == EXIT_PARTICLES_LOST
    assert len(e.value.offending) == 3

    s = coarse_setup(repo, "guards.on_escape=drop")
    nf, n = s.particles.n_fluid, s.particles.n
    s.particles.pos[-1, :3] = 100.0
    s.simulation.advance(1.0)
    assert s.particles.n_fluid == nf - 3 and s.particles.n == n - 3
    assert s.simulation.guards.dropped == 3
    s.simulation.run(0.02)  # and the run goes on
    assert np.all(np.isfinite(s.particles.pos))


def test_dropping_keeps_every_other_particle_in_order():
    ps = random_set(3, 50, 20, seed=2)
    ps.extras["rate_acc"] = np.arange(3.0 * ps.n).reshape(3, ps.n)
    before = {k: a.copy() for k, a in ps.state_arrays().items()}
    gone = [3, 17, 48]
    ps.drop_fluid(gone)
    keep = np.ones(70, dtype=bool)
    keep[gone] = False
    assert ps.n_fluid == 47 and ps.n == 67
    for k, a in ps.state_arrays().items():
        np.testing.assert_array_equal(a, before[k][..., keep])
        assert a.flags["C_CONTIGUOUS"]


def test_the_last_good_state_is_the_one_before_the_step(repo):
    """Every array of the snapshot, the walls' blocks included, equals the state before the
    step: in steady steps (static walls: the walls' positions are copied once) and after particles
    were dropped (new arrays), with dynamic and with mDBC walls."""
    for extra in (["guards.on_escape=drop"], ["boundaries.model=mdbc", "guards.on_escape=drop"]):
        s = coarse_setup(repo, *extra)
        sim = s.simulation
        for step in range(6):
            if step == 3:
                s.particles.pos[-1, :2] = 100.0  # dropped at the end of this step
            before = {k: a.copy() for k, a in s.particles.state_arrays().items()}
            sim.advance(1.0)
            assert sim.last_good[1] == step
            for k, a in sim.last_good[2].items():
                np.testing.assert_array_equal(a, before[k], err_msg=f"{extra} step {step}: {k}")
        assert sim.guards.dropped == 2


def test_wall_penetration_is_detected(repo):
    s = coarse_setup(repo)
    s.particles.pos[0, 5] = -0.1  # inside the left wall, below its top
    with pytest.raises(GuardFailure) as e:
        s.simulation.advance(1.0)
    assert e.value.check == "penetrated" and e.value.exit_code == EXIT_PARTICLES_LOST


def test_floor_height_is_np_interp_on_even_samples():
    from pysphysics.guards import floor_height

    xs = np.linspace(-0.3, 2.7, 121)
    zs = np.sin(3 * xs) + 0.2 * xs
    x = np.concatenate([np.random.default_rng(1).uniform(-1.0, 3.5, 500), xs, [xs[-1] + 1e-12]])
    got = np.array([floor_height(v, xs[0], 1.0 / (xs[1] - xs[0]), zs) for v in x])
    np.testing.assert_allclose(got, np.interp(x, xs, zs), rtol=0, atol=1e-12)


def test_uneven_floor_samples_are_refused():
    from pysphysics.guards import Bounds

    box = dict(domain_lower=np.zeros(2), domain_upper=np.ones(2), wall_lower=np.zeros(2),
               wall_upper=np.ones(2), wall_top=1.0, tolerance=0.01)
    Bounds(**box, floor_x=np.linspace(0, 1, 5), floor_z=np.zeros(5))
    with pytest.raises(ValueError, match="evenly spaced"):
        Bounds(**box, floor_x=np.array([0.0, 0.1, 0.3]), floor_z=np.zeros(3))


def test_fluid_below_the_beach_is_detected(repo):
    s = build(load_case(repo / "cases" / "wavetank_piston.toml", ["resolution.dx=0.02"]))
    p, bounds = s.particles, s.simulation.guards.bounds
    assert bounds.floor_x.size > 0
    x_beach = bounds.floor_x[np.argmax(bounds.floor_z > 0.1)]
    fluid = np.flatnonzero(p.pos[0, : p.n_fluid] < x_beach - 0.2)
    i = fluid[np.argmax(p.pos[1, fluid])]  # a surface particle, moved under the beach
    p.pos[0, i], p.pos[1, i] = x_beach, 0.1 - 0.05
    culprit = p.pid[i]  # the step re-sorts the particles
    with pytest.raises(GuardFailure) as e:
        s.simulation.advance(1.0)
    assert e.value.check == "penetrated" and set(p.pid[e.value.offending]) == {culprit}


# --------------------------------------------------------------------------
# the diagnosis names what was measured, and only the causes consistent with it
# --------------------------------------------------------------------------
from types import SimpleNamespace  # noqa: E402


def fake_sim(pos, vel, rho, pos0=None, rho_prev=None, c0=40.0, dt=1e-3, cfl=0.2, dx=0.05):
    """A 2D simulation reduced to what the guards read: fluid particles in a 1 m x 1 m tank (walls
    at x = 0, x = 1 and z = 0, top at z = 1) and their state at the start of the step."""
    from pysphysics.guards import Bounds, Guards

    pos, vel, rho = (np.ascontiguousarray(a, dtype=float) for a in (pos, vel, rho))
    n = rho.size
    pid = np.arange(n)
    bounds = Bounds(domain_lower=np.array([-0.3, -0.3]), domain_upper=np.array([1.3, 1.8]),
                    wall_lower=np.zeros(2), wall_upper=np.ones(2), wall_top=1.0,
                    tolerance=0.5 * dx)
    h = 1.7 * dx
    good = {"pos": (pos if pos0 is None else np.asarray(pos0, float)).copy(),
            "vel": vel.copy(), "rho": (rho if rho_prev is None else np.asarray(rho_prev, float)).copy(),
            "pid": pid.copy()}
    particles = SimpleNamespace(pos=pos, vel=vel, rho=rho, pid=pid, n=n, n_fluid=n, dim=2)
    sim = SimpleNamespace(particles=particles, rho0=1000.0, c0=c0, time=0.5, step_count=100,
                          _last_dt=dt, control=SimpleNamespace(h=h, cfl=cfl, dt_min=1e-8),
                          scheme=SimpleNamespace(h=h, support=2 * h),
                          last_good=(0.5 - dt, 99, good))
    return sim, Guards(bounds, 1000.0, 0.7, 1.3)


def failure_of(sim, guards) -> GuardFailure:
    with pytest.raises(GuardFailure) as e:
        guards.check(sim)
    return e.value


# three particles in the middle of the tank, at rest; each test disturbs the first
MIDDLE = [[0.4, 0.5, 0.6], [0.5, 0.5, 0.5]]


def test_a_density_jump_is_diagnosed_as_the_time_step():
    sim, guards = fake_sim(MIDDLE, np.zeros((2, 3)), [1350.0, 1000, 1000],
                           rho_prev=[950.0, 1000, 1000], cfl=1.5)
    f = failure_of(sim, guards)
    assert f.check == "density" and list(f.offending) == [0]
    assert "rho/rho0 from 1.35 to 1.35 (1 above 1.3, compressed)" in f.measured
    assert "changed by up to 0.4 rho0 (from 0.95 to 1.35 rho0)" in f.measured
    assert len(f.causes) == 1 and "time step is too large" in f.causes[0] and "1.5" in f.causes[0]
    assert "c0_coefficient" not in str(f)  # the flow is at rest: its speed is not the cause


def test_a_slow_compression_of_a_fast_flow_is_diagnosed_as_the_speed_of_sound():
    vel = np.zeros((2, 3))
    vel[0, 2] = 30.0  # Mach 0.75 at c0 = 40 m/s
    sim, guards = fake_sim(MIDDLE, vel, [1310.0, 1000, 1000], rho_prev=[1305.0, 1000, 1000])
    f = failure_of(sim, guards)
    assert "Mach 0.75 (c0 = 40 m/s)" in f.measured and "0.005 rho0" in f.measured
    assert len(f.causes) == 1 and "too fast for the speed of sound" in f.causes[0]
    assert "fluid.c0_coefficient about 7.5-fold" in f.causes[0]
    assert "time.cfl" not in " ".join(f.causes)


def test_a_compression_at_a_wall_names_the_wall():
    vel = np.zeros((2, 3))
    vel[1, 0] = -8.0  # Mach 0.2, down onto the bed
    sim, guards = fake_sim([[0.4, 0.5, 0.6], [0.01, 0.5, 0.5]], vel, [1320.0, 1000, 1000],
                           rho_prev=[1310.0, 1000, 1000])
    f = failure_of(sim, guards)
    assert "1 of 1 within the kernel support" in f.measured and "the bed (z = 0 m)" in f.measured
    assert any("pressed against the bed (z = 0 m)" in c for c in f.causes)
    assert not any("too fast for the speed of sound" in c for c in f.causes)  # Mach 0.2


def test_a_splash_over_the_walls_is_told_from_a_blow_up():
    vel = np.zeros((2, 3))
    vel[1, 0] = 5.0
    sim, guards = fake_sim([[0.4, 0.5, 0.6], [1.805, 0.5, 0.5]], vel, [1000.0] * 3,
                           pos0=[[0.4, 0.5, 0.6], [1.8, 0.5, 0.5]])
    f = failure_of(sim, guards)
    assert f.check == "escaped" and "1 above the top (z > 1.8 m)" in f.measured
    assert "0 of 1 outside already" in f.measured and "speeds up to 5 m/s" in f.measured
    assert len(f.causes) == 1 and "thrown over the walls" in f.causes[0]
    assert "rising at up to 5 m/s" in f.causes[0] and "blow-up" not in f.causes[0]

    vel[:, 0] = [0.0, 80.0]  # Mach 2, 0.8 m in one step: not a splash
    sim, guards = fake_sim([[0.4, 0.5, 0.6], [1.85, 0.5, 0.5]], vel, [1000.0] * 3,
                           pos0=[[0.4, 0.5, 0.6], [1.05, 0.5, 0.5]])
    f = failure_of(sim, guards)
    assert "numerical blow-up" in f.causes[0] and "moved 0.8 m in one step" in f.causes[0]
    assert "thrown over" not in str(f)


def test_a_wall_crossing_names_the_wall_the_depth_and_how_it_was_crossed():
    vel = np.zeros((2, 3))
    vel[0, 0] = -0.05
    # crept: from 0.02 m behind (inside the dx/2 tolerance) to 0.03 m behind the left wall
    sim, guards = fake_sim([[-0.03, 0.5, 0.6], [0.5, 0.5, 0.5]], vel, [1000.0] * 3,
                           pos0=[[-0.02, 0.5, 0.6], [0.5, 0.5, 0.5]])
    f = failure_of(sim, guards)
    assert f.check == "penetrated"
    assert "1 behind the left wall, up to 0.03 m (0.6 dx) behind it" in f.measured
    assert len(f.causes) == 1 and "crept through slowly (0.01 m in the last step" in f.causes[0]
    # crossed: 0.06 m in one step, more than dx/2
    vel[0, 0] = -10.0
    sim, guards = fake_sim([[1.04, 0.5, 0.6], [0.5, 0.5, 0.5]], vel, [1000.0] * 3,
                           pos0=[[0.98, 0.5, 0.6], [0.5, 0.5, 0.5]])
    f = failure_of(sim, guards)
    assert "1 behind the right wall" in f.measured
    assert len(f.causes) == 1 and "crossed in one step: 0.06 m (1.2 dx)" in f.causes[0]


def test_particles_put_outside_are_not_blamed_on_the_flow(repo):
    """The guard tests above move particles by hand before the step: the diagnosis says so."""
    s = coarse_setup(repo)
    s.particles.pos[0, 5] = -0.1
    with pytest.raises(GuardFailure) as e:
        s.simulation.advance(1.0)
    assert "1 behind the left wall, up to 0.1 m (2 dx)" in e.value.measured
    assert len(e.value.causes) == 1
    assert "already at the start of the step (t = 0 s, step 0)" in e.value.causes[0]
    s = coarse_setup(repo)
    s.particles.pos[-1, :3] = 100.0
    with pytest.raises(GuardFailure) as e:
        s.simulation.advance(1.0)
    assert "3 above the top" in e.value.measured and "3 of 3 outside already" in e.value.measured
    assert "the state was set so" in e.value.causes[0]


def test_non_finite_and_dt_collapse_diagnoses(repo):
    """The measured diagnoses the solver's two guards can raise (pysphysics.solver calls the
    generic GuardFailure; these build the measured one from the same numbers)."""
    from pysphysics.guards import dt_collapse_failure, nonfinite_failure

    s = coarse_setup(repo)
    s.particles.vel[0, 10] = np.nan
    with pytest.raises(GuardFailure) as e:
        s.simulation.advance(1.0)
    f = nonfinite_failure(s.simulation, e.value.offending)
    assert f.check == "non-finite" and "non-finite velocity in 1" in f.measured
    assert "1 particle(s) non-finite already at the start of the step" in f.measured
    assert "already at the start of the step" in f.causes[0]

    sim = coarse_setup(repo).simulation
    h = sim.control.h
    f = dt_collapse_failure(sim, 1e-9, amax=1e12, vmax=3.0, cmax=sim.c0, mu=0.0)
    assert "limited by the force term" in f.measured and "forces blowing up" in f.causes[0]
    f = dt_collapse_failure(sim, 1e-9, amax=9.81, vmax=3.0, cmax=1e3 * sim.c0, mu=0.0)
    assert "limited by the sound term" in f.measured and "the fluid is compressed" in f.causes[0]
    f = dt_collapse_failure(sim, 1e-9, amax=9.81, vmax=3.0, cmax=sim.c0, mu=1e3 * sim.c0 / h)
    assert "limited by the viscous term" in f.measured and "closing in" in f.causes[0]

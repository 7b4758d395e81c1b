"""Numbers in range but absurd, runs that would take years, gauges where no water can be: refused
before the run (exit code 2, a message naming the file or --set, the key, the value and what was
expected), instead of a guard that fires later and blames the wrong cause, or a NaN record."""

import math

import pytest

from pysphysics.cli import main
from pysphysics.case_reference import reference_markdown
from pysphysics.io import rules, schema
from pysphysics.io.casefile import CaseError, load_case
from pysphysics.plausibility import VISCOUS_LIMIT, duration_text, run_estimate
from pysphysics.assemble import build, describe

COARSE = ["resolution.dx=0.1"]  # the dam break in 712 particles: builds in milliseconds


def dambreak(repo, *extra):
    return load_case(repo / "cases" / "dambreak_2d.toml", COARSE + list(extra))


def build_error(case) -> str:
    with pytest.raises(CaseError) as info:
        build(case)
    msg = str(info.value)
    assert "\n" not in msg
    return msg


# --------------------------------------------------------------------------
# physically implausible values: refused by the loader, as any out-of-range value
# --------------------------------------------------------------------------
@pytest.mark.parametrize("setting, expected", [
    ("fluid.rho0=1e-300", "1 to 100000 kg/m^3"),
    ("fluid.rho0=1e6", "1 to 100000 kg/m^3"),
    ("physics.artificial.alpha=1e300", "<= 10"),
    ("physics.artificial.beta=1e3", "<= 10"),
    ("fluid.gravity=1e-300", "0.1 to 1000 m/s^2"),
    ("fluid.gravity=1e300", "0.1 to 1000 m/s^2"),
    ("fluid.gamma=1e-3", "1 to 10"),
    ("fluid.gamma=1e3", "1 to 10"),
    ("dambreak.tank_length=1e300", "0.001 to 10000 m"),
    ("dambreak.column_height=1e-5", "0.001 to 10000 m"),
])
def test_implausible_values_are_refused_by_check(repo, capsys, setting, expected):
    case_file = repo / "cases" / "dambreak_2d.toml"
    assert main(["check", str(case_file), "--set", setting]) == 2
    err = capsys.readouterr().err
    key, value = setting.split("=")
    assert f"--set {setting}" in err and str(case_file) in err
    assert f"{key} = " in err and "physically implausible" in err and expected in err
    assert "Traceback" not in err


@pytest.mark.parametrize("setting, expected", [
    ("physics.laminar.kinematic_viscosity=1e300", "1e-08 to 1 m^2/s"),
    ("physics.laminar.kinematic_viscosity=1e-300", "1e-08 to 1 m^2/s"),
])
def test_implausible_viscosity_is_refused(repo, setting, expected):
    with pytest.raises(CaseError) as info:
        dambreak(repo, "physics.viscosity=laminar", setting)
    assert "physics.laminar.kinematic_viscosity" in str(info.value) and expected in str(info.value)


def test_hard_bounds_keep_their_messages_and_plausible_ranges_are_documented():
    """gravity = 0 still fails its hard bound ('> 0'), not the plausible range; the reference
    lists both."""
    k = schema.find_key("fluid.gravity")
    assert k.violation(0.0) == "> 0 m/s^2" and k.implausibility(0.0) is not None
    assert k.implausibility(9.81) is None and k.implausibility(1.62) is None  # Earth, the Moon
    text = reference_markdown()
    assert "| > 0; plausible: 1 to 100000 |" in text  # fluid.rho0
    assert "`max_particle_steps`" in text and "## Checks of the built case" in text


@pytest.mark.parametrize("extra, words", [
    (["wavemaker.wave_height=0.5"], "its trough, H/2 below the still-water level, would lie "
                                    "below the bed"),  # h = 0.25 m
    (["wavemaker.period=500"], "needs a paddle stroke of"),  # H = 3.5 cm at kh = 0.002: S = 17 m
    (["wavemaker.wave_height=0", "wavemaker.stroke=7.5", "wavemaker.period=100"],
     "not shorter than the flume"),  # H = 7.5 cm from a stroke of 7.5 m in the 7 m flume
    (["wavemaker.period=1e-300"], "physically implausible"),  # was a ValueError traceback (kh nan)
])
def test_impossible_waves_are_refused(repo, extra, words):
    with pytest.raises(CaseError) as info:
        load_case(repo / "cases" / "wavetank_piston.toml", extra)
    assert words in str(info.value) and "wavetank_piston.toml" in str(info.value)


def test_a_motion_file_sweeping_the_flume_is_refused(repo, tmp_path):
    f = tmp_path / "huge.txt"
    f.write_text("0 0\n1 1e300\n")  # was a ValueError 'Maximum allowed size exceeded' in build
    case_file = tmp_path / "case.toml"
    case_file.write_text((repo / "cases" / "wavetank_piston.toml").read_text())
    with pytest.raises(CaseError) as info:
        load_case(case_file, ["wavemaker.motion=file", "wavemaker.file=huge.txt",
                              "wavemaker.wave_height=0.0"])
    assert "wavemaker.file" in str(info.value) and "half or more" in str(info.value)


# --------------------------------------------------------------------------
# the run length
# --------------------------------------------------------------------------
def test_a_run_of_years_is_refused_with_the_estimate_and_the_way_out(repo):
    msg = build_error(dambreak(repo, "case.end_time=1e7"))
    assert "--set case.end_time=1e7" in msg and "dambreak_2d.toml" in msg
    assert "case.end_time = 10000000.0 s" in msg and "the first time step dt = " in msg
    assert "712 particles = 9.5e+12 particle-steps, about 110 days at 1,000,000" in msg
    assert "guards.max_particle_steps = 100000000000.0 (the default)" in msg
    assert "set guards.max_particle_steps to at least" in msg


def test_the_limit_is_lifted_deliberately(repo):
    case = dambreak(repo, "case.end_time=1e7")
    need = run_estimate(build(dambreak(repo)), 1e7)["particle_steps"]
    setup = build(case.with_overrides([f"guards.max_particle_steps={need * 1.1:.3g}"]))
    assert setup.derived["steps_to_end_estimate"] > 10**9


def test_the_estimate_is_particles_times_steps_at_the_first_dt(repo):
    setup = build(dambreak(repo))
    est = run_estimate(setup)
    d = setup.derived
    assert est["steps"] == pytest.approx(1.0 / d["first_dt"])  # dambreak_2d.toml: end_time 1 s
    assert est["particle_steps"] == pytest.approx(est["steps"] * setup.particles.n)
    assert est["seconds"] == pytest.approx(est["particle_steps"] / rules.THROUGHPUT)
    assert "run length       ~" in describe(setup) and "guards.max_particle_steps" in describe(setup)
    assert duration_text(3e8) == "9.5 years" and duration_text(1e5) == "28 h"


def test_the_longest_documented_run_is_well_inside_the_limit(repo):
    """The slowest run of docs/waves.md (the flap at kh = 0.5, 45 particles per depth, about 2 h
    of one core) estimates 1.8e10 particle-steps: the default limit leaves it a factor of five."""
    from pysphysics.post.validate_waves import DOCUMENTED_RUNS, validation_overrides

    depth_particles, extra, gap = DOCUMENTED_RUNS[("flap", 0.5)]
    case = load_case(repo / "cases" / "wavetank_flap.toml",
                     validation_overrides("flap", 0.5, 0.005, depth_particles, gap=gap) + list(extra))
    est = run_estimate(build(case))
    assert 1e10 < est["particle_steps"] < rules.MAX_PARTICLE_STEPS / 5
    assert case.guards.max_particle_steps == rules.MAX_PARTICLE_STEPS == 1e11


# --------------------------------------------------------------------------
# the first time step and the viscosity it can carry
# --------------------------------------------------------------------------
def test_a_first_step_below_dt_min_is_refused(repo):
    msg = build_error(dambreak(repo, "time.dt_min=0.01"))
    assert "time.dt_min = 0.01 s (from --set time.dt_min=0.01)" in msg
    assert "'dt collapse'" in msg and "first time step" in msg


def test_an_artificial_viscosity_too_strong_for_the_step_is_refused(repo):
    # measured: alpha * cfl = 2 (alpha 10 at CFL 0.2) blows up with a density guard
    msg = build_error(dambreak(repo, "physics.artificial.alpha=10"))
    assert "physics.artificial.alpha = 10.0" in msg and "diffusion number" in msg
    assert f"explicit limit {VISCOUS_LIMIT:g}" in msg and "time.cfl" in msg
    build(dambreak(repo, "physics.artificial.alpha=5"))  # alpha * cfl = 1.0: ran, and is accepted
    build(dambreak(repo, "physics.artificial.alpha=1", "time.cfl=1.0"))


# --------------------------------------------------------------------------
# gauges and probes where no water can be
# --------------------------------------------------------------------------
def test_a_probe_outside_the_tank_is_refused(repo):
    msg = build_error(dambreak(repo, "gauges.probe_x=[1.0, 4.5]", "gauges.probe_z=[0.1, 0.1]"))
    assert "probe 2 at (x = 4.5, z = 0.1) m is outside the tank" in msg
    assert "gauges.probe_x = [1.0, 4.5] m" in msg and "not within x = 0 to 4 m" in msg
    assert "z = 0 to 4 m" in msg and "NaN" in msg


def test_a_probe_above_the_walls_or_below_the_floor_is_refused(repo):
    assert "its z = 4.5 m" in build_error(dambreak(repo, "gauges.probe_x=[1.0]",
                                                   "gauges.probe_z=[4.5]"))
    assert "its z = -0.05 m" in build_error(dambreak(repo, "gauges.probe_x=[1.0]",
                                                     "gauges.probe_z=[-0.05]"))


def test_a_surface_gauge_needs_only_be_inside_horizontally(repo):
    build(dambreak(repo, "gauges.surface_x=[0.0, 2.0, 4.0]"))  # on the walls' faces: accepted
    msg = build_error(dambreak(repo, "gauges.surface_x=[2.0, -0.5]"))
    assert "surface gauge 2 is outside the tank: its x = -0.5 m" in msg
    assert "gauges.surface_x = [2.0, -0.5] m (from --set gauges.surface_x=[2.0, -0.5])" in msg


def test_a_probe_inside_an_obstacle_is_refused(repo):
    case = load_case(repo / "cases" / "spheric_test2_2d.toml",
                     ["gauges.probe_x=[0.8445, 0.7]", "gauges.probe_z=[0.021, 0.1]"])
    msg = build_error(case)
    assert "probe 2 at (x = 0.7, z = 0.1) m lies inside obstacle 1 of dambreak.obstacles" in msg
    assert "x = 0.6635 to 0.8245 m" in msg


def test_a_probe_under_the_beach_is_refused(repo):
    case = load_case(repo / "cases" / "wavetank_piston.toml",
                     ["resolution.dx=0.025", "gauges.probe_x=[6.5]", "gauges.probe_z=[0.1]"])
    msg = build_error(case)
    assert "probe 1 at (x = 6.5, z = 0.1) m lies below the bed" in msg
    assert "z = 0.25 m at x = 6.5 m" in msg


def test_a_probe_beside_the_tank_in_3d_is_refused(repo):
    case = load_case(repo / "cases" / "dambreak_3d.toml",
                     ["resolution.dx=0.125", "gauges.probe_x=[1.0]", "gauges.probe_y=[0.7]",
                      "gauges.probe_z=[0.1]"])
    msg = build_error(case)
    assert "its y = 0.7 m" in msg and "gauges.probe_y" in msg


def test_run_refuses_a_gauge_outside_with_exit_2(repo, tmp_path, capsys):
    rc = main(["run", str(repo / "cases" / "still_water_2d.toml"), "--out", str(tmp_path / "r"),
               "--end-time", "0.01", "--set", "resolution.dx=0.1", "--set", "gauges.probe_x=[3.0]",
               "--set", "gauges.probe_z=[0.1]"])
    err = capsys.readouterr().err
    assert rc == 2 and "Traceback" not in err
    assert "--set gauges.probe_x=[3.0]" in err and "outside the tank" in err
    assert not (tmp_path / "r" / "gauges").exists()  # nothing was recorded


def test_shipped_gauges_are_inside(repo):
    for name in ("wavetank_piston", "wavetank_flap", "spheric_test2_2d"):
        case = load_case(repo / "cases" / f"{name}.toml")
        s = build(case)
        assert math.isfinite(run_estimate(s)["particle_steps"]) and "run length" in describe(s)

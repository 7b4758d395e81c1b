"""The wave-tank case: its case-file checks, a short run (paddle motion, mass, walls), restarts."""

import math

import numpy as np
import pytest

from pysphysics.io import checkpoint as ckpt
from pysphysics.io.casefile import CaseError, load_case
from pysphysics.boundaries.wavemakers import wavemaker
from pysphysics.assemble import build
from pysphysics.runner import run_case
from pysphysics.waves import transfer_function, wavenumber

# A coarse flume that runs a few hundred steps in seconds; gauges off unless a test asks.
COARSE = ["resolution.dx=0.025", "wavetank.length=3.0", "wavetank.beach_toe=2.0",
          "gauges.surface_x=[]", "gauges.probe_x=[]", "gauges.probe_z=[]",
          "output.interval=0.1", "output.checkpoint_every=1"]


def load(repo, paddle="piston", extra=()):
    return load_case(repo / "cases" / f"wavetank_{paddle}.toml", COARSE + list(extra))


def error_of(repo, extra, paddle="piston"):
    with pytest.raises(CaseError) as e:
        load(repo, paddle, extra)
    msg = str(e.value)
    assert "\n" not in msg
    return msg


@pytest.mark.parametrize("paddle", ["piston", "flap"])
def test_shipped_wave_tanks_load_without_warnings(repo, paddle):
    case = load_case(repo / "cases" / f"wavetank_{paddle}.toml")
    assert case.case.generator == "wavetank" and case.wavemaker.paddle == paddle
    assert case.warnings == ()


@pytest.mark.parametrize("paddle, hinge", [("piston", 0.0), ("flap", 0.0), ("flap", 0.1)])
def test_stroke_for_a_target_height_follows_the_transfer_function(repo, paddle, hinge):
    case = load(repo, paddle, [f"wavemaker.hinge_depth={hinge}"] if paddle == "flap" else [])
    motion, info = wavemaker(case)
    h, T = case.wavetank.depth, case.wavemaker.period
    kh = float(wavenumber(T, h)) * h
    ratio = float(transfer_function(kh, paddle, hinge / h))
    assert info["stroke"] * ratio == pytest.approx(case.wavemaker.wave_height, rel=1e-12)
    # the paddle's face at the still-water level passes S/2 at the top of its swing (after the
    # ramp, a quarter period into a cycle)
    t = case.wavemaker.ramp_periods * T + 0.25 * T
    x0, slope, z0 = motion.face_line(t)
    assert x0 + slope * (h - z0) == pytest.approx(0.5 * info["stroke"], rel=1e-9)


@pytest.mark.parametrize("paddle, hinge", [("piston", 0.0), ("flap", 0.0), ("flap", 0.1)])
def test_second_order_signal_adds_the_full_theory_correction(repo, paddle, hinge):
    """order = 2: the still-water-level motion gains X2 = Re{x2 e^(-2iwt)} of second_order_paddle
    (a flap as the angle X2 / (h + d)), on top of the unchanged first-order stroke."""
    from pysphysics.waves import second_order_paddle

    extra = [f"wavemaker.hinge_depth={hinge}"] if paddle == "flap" else []
    first, info1 = wavemaker(load(repo, paddle, extra))
    second, info2 = wavemaker(load(repo, paddle, extra + ["wavemaker.order=2"]))
    case = load(repo, paddle, extra)
    h, T, H = case.wavetank.depth, case.wavemaker.period, case.wavemaker.wave_height
    x2 = second_order_paddle(H, T, h, paddle, hinge).x2
    assert info2["stroke"] == info1["stroke"] and info2["second_order_amplitude"] == abs(x2) > 0
    w = 2 * math.pi / T
    for t in np.linspace(2.0 * T, 3.0 * T, 7):  # after the ramp
        def top(motion):
            x0, slope, z0 = motion.face_line(t)
            return x0 + slope * (h - z0)
        lever = 1.0 if paddle == "piston" else h + hinge
        extra_x = (x2.imag * math.sin(2 * w * t) + x2.real * math.cos(2 * w * t))
        if paddle == "piston":
            assert top(second) - top(first) == pytest.approx(extra_x, abs=1e-12)
        else:  # angles add: tan(a + b) - tan(a) ~ b (1 + tan^2 a)
            assert math.atan(top(second) / lever) - math.atan(top(first) / lever) == pytest.approx(
                extra_x / lever, rel=1e-9, abs=1e-15)


@pytest.mark.parametrize("extra, words", [
    (["wavemaker.stroke=0.05"], "exactly one of wavemaker.wave_height"),
    (["wavemaker.order=3"], "wavemaker.order"),
    (["wavemaker.wave_height=0.0"], "exactly one of wavemaker.wave_height"),
    (["wavemaker.motion=file"], "needs wavemaker.file"),
    (["wavemaker.motion=file", "wavemaker.file=nowhere.txt"], "nowhere.txt"),
    (["wavetank.depth=0.6"], "not lower than the tank walls"),
    (["wavetank.beach_toe=3.5"], "beach toe must lie inside"),
    (["wavetank.obstacle=[1.0, 0.9, 1.2, 1.3]", "wavetank.obstacle_height=0.1"], "in order"),
    (["wavetank.obstacle=[1.0, 1.2]"], "needs 4 x values"),
    (["wavetank.obstacle=[1.0, 1.1, 1.2, 1.3]"], "obstacle_height"),
    (["wavetank.damping_length=3.0"], "shorter than"),
    (["case.dimensions=3"], "2D flumes"),
    (["resolution.dx=0.1"], "too coarse"),
    (["gauges.probe_x=[1.0]"], "one value per probe"),
])
def test_bad_wave_tank_input_names_the_key(repo, extra, words):
    assert words in error_of(repo, extra)


def test_breaking_wave_is_warned_about(repo):
    case = load(repo, extra=["wavemaker.wave_height=0.22"])
    assert any("breaking limit" in w for w in case.warnings)


def test_motion_file_drives_the_paddle(repo, tmp_path):
    f = tmp_path / "stroke.txt"
    f.write_text("time [s], x [m]\n0 0\n1 0.02\n2 0\n")
    case_text = (repo / "cases" / "wavetank_piston.toml").read_text()
    case_file = tmp_path / "case.toml"
    case_file.write_text(case_text)
    case = load_case(case_file, COARSE + ["wavemaker.motion=file", "wavemaker.file=stroke.txt",
                                          "wavemaker.wave_height=0.0"])
    motion, info = wavemaker(case)
    assert motion.face_line(0.5)[0] == pytest.approx(0.01)
    bad = tmp_path / "bad.txt"
    bad.write_text("0 0\n1 0.02\n0.5 0\n")
    with pytest.raises(CaseError, match="times must increase"):
        load_case(case_file, COARSE + ["wavemaker.motion=file", "wavemaker.file=bad.txt"])


@pytest.fixture(scope="module")
def short_run(repo, tmp_path_factory):
    out = tmp_path_factory.mktemp("wavetank")
    case = load(repo, "piston", ["wavemaker.period=0.8", "wavemaker.ramp_periods=0.5"])
    setup0 = build(case)
    summary = run_case(case, out=out, end_time=0.5)
    return case, setup0, summary, out


def test_short_run_moves_the_paddle_and_keeps_mass_and_walls(short_run):
    case, setup0, summary, out = short_run
    assert summary.outcome == "done" and summary.outside_tank == 0
    arrays, meta = ckpt.read_checkpoint(out)
    nf = int(meta["n_fluid"])
    p0 = setup0.particles
    # mass: no particle created or lost
    assert nf == p0.n_fluid and arrays["mass"].sum() == pytest.approx(p0.mass.sum(), rel=1e-14)
    # the paddle sits where its formula puts it at t = 0.5 s
    motion, info = wavemaker(case)
    x_face, _, _ = motion.face_line(meta["time"])
    ids = arrays["extra_motion_id"]
    ref = arrays["extra_motion_ref"]
    moving = ids == 0
    np.testing.assert_allclose(arrays["pos"][0, moving], ref[0, moving] + x_face, atol=1e-12)
    assert np.abs(x_face) > 1e-3  # it did move
    # no fluid behind the paddle face or below the beach
    pos = arrays["pos"][:, :nf]
    assert pos[0].min() > x_face
    floor = np.interp(pos[0], *setup0.scene.floor)
    assert np.all(pos[1] > floor)


def test_restart_with_a_moving_paddle_is_identical(repo, tmp_path, short_run):
    case, _, _, out = short_run
    ref, ref_meta = ckpt.read_checkpoint(out)
    run_case(case, out=tmp_path, end_time=0.3)
    run_case(case, end_time=0.5, restart=tmp_path)
    got, meta = ckpt.read_checkpoint(tmp_path)
    assert meta["step"] == ref_meta["step"]
    o1, o2 = np.argsort(ref["pid"]), np.argsort(got["pid"])
    for k in ("pos", "vel", "rho"):
        np.testing.assert_array_equal(got[k][..., o2], ref[k][..., o1], err_msg=k)


def test_damping_zone_and_wavemaker_are_described(repo):
    from pysphysics.assemble import describe

    case = load(repo, extra=["wavetank.damping_length=0.8", "wavetank.beach_slope=0.0"])
    text = describe(build(case))
    assert "wavemaker        piston" in text and "damping zone     x = 2.2 .. 3 m" in text
    assert math.isclose(build(case).simulation.damping.rate, 2 * math.pi / case.wavemaker.period)

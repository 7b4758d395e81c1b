"""Stability at the extremes: each run has one right outcome, measured and pinned here -- it stays
stable (exit 0), or it stops with a clean guarded exit (exit 3 and the guard's message) -- and
never a traceback, a hang or NaN output. (An earlier form accepted any of 0, 3 and 4, so it could
not fail on a run that should have stayed stable.)"""

import numpy as np
import pytest

from pysphysics.cli import main
from pysphysics.post.results import read_series

COARSE = ["--set", "resolution.dx=0.1", "--set", "output.interval=0.05"]


def run(repo, tmp_path, *sets, end="0.5"):
    args = ["run", str(repo / "cases" / "dambreak_2d.toml"), "--out", str(tmp_path),
            "--end-time", end] + COARSE
    for s in sets:
        args += ["--set", s]
    return main(args)


def assert_clean(rc, tmp_path, capsys, expected=0):
    err = capsys.readouterr().err
    print(f"exit code {rc}: {err.strip().splitlines()[-1] if err.strip() else ''}")
    assert "Traceback" not in err
    assert rc == expected, err
    if rc:
        assert "guard" in err and "Likely causes" in err
        assert (tmp_path / "failure_last_good.vtu").is_file()
    for frame in read_series(tmp_path):  # nothing written is NaN
        for name in ("Velocity", "Pressure", "Density"):
            assert np.all(np.isfinite(frame.arrays[name])), (frame.time, name)
    return rc


# CFL 1 is past the usual 0.1-0.3 and still runs this coarse dam break; 3 blows up at step 11
@pytest.mark.parametrize("cfl, expected", [("0.05", 0), ("0.4", 0), ("1.0", 0), ("3.0", 3)])
def test_cfl_range(repo, tmp_path, capsys, cfl, expected):
    assert_clean(run(repo, tmp_path, f"time.cfl={cfl}"), tmp_path, capsys, expected)


@pytest.mark.parametrize("coef", ["5", "40"])
def test_speed_of_sound_range(repo, tmp_path, capsys, coef):
    assert_clean(run(repo, tmp_path, f"fluid.c0_coefficient={coef}"), tmp_path, capsys)


def test_inviscid(repo, tmp_path, capsys):
    assert_clean(run(repo, tmp_path, "physics.artificial.alpha=0"), tmp_path, capsys)


def test_very_coarse_column(repo, tmp_path, capsys):
    # H/dx = 5 (a square 2 m column at dx = 0.4 m: 5 x 5 particles)
    rc = main(["run", str(repo / "cases" / "dambreak_2d.toml"), "--out", str(tmp_path),
               "--end-time", "0.5", "--set", "resolution.dx=0.4", "--set", "output.interval=0.05",
               "--set", "dambreak.column_width=2.0"])
    assert_clean(rc, tmp_path, capsys)


def test_violent_column_ten_times_taller(repo, tmp_path, capsys):
    rc = run(repo, tmp_path, "dambreak.column_height=20", "dambreak.tank_height=24", end="0.8")
    assert_clean(rc, tmp_path, capsys)


@pytest.mark.parametrize("integrator", ["leapfrog", "verlet", "predictor_corrector"])
def test_other_integrators_on_the_dam_break(repo, tmp_path, capsys, integrator):
    rc = run(repo, tmp_path, f"time.integrator={integrator}", end="0.8")
    assert_clean(rc, tmp_path, capsys)

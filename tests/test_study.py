"""``pysphysics study``: the matrix runs, is recorded and plotted; failures and bad input behave.

Members are tiny (still water at dx = 0.05 to t = 0.05 s, the dam break at dx = 0.1 to the 0.75 s
the Martin & Moyce comparison needs): a second or two each once the solver is compiled.
"""

import argparse
import csv

import numpy as np
import pytest

from pysphysics import study as st
from pysphysics.io.casefile import load_case
from pysphysics.post.results import Frame
from pysphysics.solver import SimulationDiverged

STILL = ["--set", "resolution.dx=0.05", "--end-time", "0.05", "--threads", "1"]


def run(argv):
    parser = argparse.ArgumentParser()
    st.add_study_parser(parser.add_subparsers(dest="command", required=True))
    return st.run_study_command(parser.parse_args(["study", *argv]))


def rows(out):
    with open(out / "study.csv", newline="") as f:
        return list(csv.DictReader(f))


def test_still_water_matrix(repo, tmp_path, capsys):
    out = tmp_path / "s"
    rc = run([str(repo / "cases/still_water_2d.toml"), "--vary", "kernel=wendland_c2,cubic_spline",
              "--vary", "physics.artificial.alpha=0.05,0.1", *STILL, "--out", str(out)])
    assert rc == 0
    r = rows(out)
    assert len(r) == 4
    assert list(r[0]) == ["member", "kernel", "physics.artificial.alpha", *st.RUN_COLUMNS,
                          *st.REFERENCES["still_water"].columns]
    assert [(x["kernel"], x["physics.artificial.alpha"]) for x in r] == [
        ("wendland_c2", "0.05"), ("wendland_c2", "0.1"), ("cubic_spline", "0.05"), ("cubic_spline", "0.1")]
    for x in r:
        assert x["status"] == "ok"
        assert int(x["particles"]) > 0 and int(x["steps"]) > 0
        assert float(x["bed_pressure_error"]) < 0.05
        assert (out / x["member"] / "summary.json").exists()
    assert (out / "study.png").stat().st_size > 10_000
    err = capsys.readouterr().err
    assert "[4/4] kernel=cubic_spline physics.artificial.alpha=0.1 ... ok," in err
    assert "bed pressure error" in err


def test_dambreak_member_is_scored_against_martin_moyce(repo, tmp_path):
    out = tmp_path / "d"
    assert run([str(repo / "cases/dambreak_2d.toml"), "--vary", "dx=0.1", "--threads", "1",
                "--out", str(out)]) == 0
    (r,) = rows(out)
    assert r["status"] == "ok"
    for col in st.REFERENCES["dambreak"].columns:
        assert np.isfinite(float(r[col]))
    assert 0 < float(r["front_mean_error"]) < 0.2
    assert float(r["front_max_error"]) >= float(r["front_mean_error"])
    assert abs(float(r["front_shift"])) <= 0.3


def test_failed_members_are_recorded_and_the_study_goes_on(repo, tmp_path, monkeypatch):
    import pysphysics.runner

    real = pysphysics.runner.run_case

    class Diverged(SimulationDiverged):  # independent of the guard's constructor signature
        def __init__(self, message):
            RuntimeError.__init__(self, message)

    def flaky(case, out=None, **kw):
        if case.physics.artificial.alpha == 0.1:
            raise Diverged("non-finite density at step 7")
        if case.physics.artificial.alpha == 0.2:
            raise RuntimeError("disk full")
        return real(case, out=out, **kw)

    monkeypatch.setattr(pysphysics.runner, "run_case", flaky)
    out = tmp_path / "f"
    rc = run([str(repo / "cases/still_water_2d.toml"), "--vary", "alpha=0.05,0.1,0.2", *STILL,
              "--out", str(out)])
    assert rc == 0
    status = [x["status"] for x in rows(out)]
    assert status[0] == "ok"
    assert status[1] == "diverged: non-finite density at step 7"
    assert status[2] == "error: RuntimeError: disk full"
    assert (out / "study.png").exists()


@pytest.mark.parametrize("vary, message", [
    ("dxx=0.1", "no case key 'dxx'; did you mean 'dx'"),
    ("delta=0.1,0.2", "ambiguous"),
    ("tank_length=1.0", "ambiguous"),
    ("h_factor=1.7,0.5", "member [2/2] h_factor=0.5"),
    ("kernel=quintic", "member [1/1] kernel=quintic"),
])
def test_bad_input_exits_2_before_anything_runs(repo, tmp_path, capsys, vary, message):
    out = tmp_path / "bad"
    assert run([str(repo / "cases/still_water_2d.toml"), "--vary", vary, *STILL, "--out", str(out)]) == 2
    assert message in capsys.readouterr().err
    assert not out.exists()


def test_dambreak_end_time_must_cover_the_comparison(repo, tmp_path, capsys):
    assert run([str(repo / "cases/dambreak_2d.toml"), "--vary", "dx=0.1", "--end-time", "0.5",
                "--out", str(tmp_path / "x")]) == 2
    assert "too short for the reference comparison" in capsys.readouterr().err


def test_key_resolution():
    assert st.resolve_key("dx") == "resolution.dx"
    assert st.resolve_key("kernel") == "physics.kernel"
    assert st.resolve_key("fourtakas.delta") == "physics.fourtakas.delta"
    assert st.resolve_key("resolution.dx") == "resolution.dx"
    assert st.parse_vary("dx=0.04, 0.02").values == ["0.04", "0.02"]
    assert st._split_values('[1, 2],[3, 4],"a,b"') == ["[1, 2]", "[3, 4]", '"a,b"']


def test_hydrostatic_bed_pressure_error_of_an_exact_profile(repo):
    case = load_case(repo / "cases/still_water_2d.toml", ["resolution.dx=0.05"])
    H, dx, L = 0.5, 0.05, 1.0
    x, z = np.meshgrid(np.arange(dx / 2, L, dx), np.arange(dx / 2, H, dx))
    pts = np.stack([x.ravel(), 0 * x.ravel(), z.ravel()], axis=1)
    p = 1000.0 * 9.81 * (H - pts[:, 2])
    frame = Frame(0.0, pts, {"Pressure": p, "Type": np.zeros(len(p), dtype=np.uint8)})
    assert st.hydrostatic_bed_pressure_error(frame, case) < 1e-12
    frame.arrays["Pressure"] = 1.03 * p
    assert st.hydrostatic_bed_pressure_error(frame, case) == pytest.approx(0.03)

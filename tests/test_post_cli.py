"""The post-processing subcommands (probe, grid, surface, integrate, render) end to end: outputs,
one-line errors with exit code 2, a run that stopped midway and one tiny real run. The ParaView
scripts are tested in test_paraview.py."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pysphysics.cli import main
from pysphysics.io.gauges import read_gauges
from pysphysics.io.vtk_output import read_pvd
from test_post_sample import still_water_run

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    return still_water_run(tmp_path_factory.mktemp("cli"), H=0.5, times=(0.0, 0.1, 0.2))


def _run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_every_command_writes_its_outputs(run_dir, capsys, tmp_path):
    out = tmp_path / "post"
    code, stdout, err = _run(capsys, "probe", run_dir, "--point", "0.5,0.25", "--line", "0.5,0:0.5,0.6",
                             "--n", "7", "--field", "Pressure,Velocity", "--plot", "--out", out / "probe")
    assert code == 0, err
    assert {Path(p).name for p in stdout.split()} == {"points.pvd", "points.csv", "line.pvd", "line.csv",
                                                      "points.png"}
    g = read_gauges(out / "probe" / "points.csv")
    assert list(g.time) == [0.0, 0.1, 0.2]
    assert g["Pressure [Pa] at x=0.5 z=0.25"] == pytest.approx(np.full(3, 1000 * 9.81 * 0.25), rel=1e-3)

    code, stdout, err = _run(capsys, "grid", run_dir, "--box", "0,0:1,0.6", "--spacing", "0.1",
                             "--every", "2", "--out", out / "grid")
    assert code == 0, err
    assert [t for t, _ in read_pvd(out / "grid" / "grid.pvd")] == [0.0, 0.2]  # --every 2 keeps the last

    ref = tmp_path / "ref.csv"
    ref.write_text("# a reference\ntime,eta\n0,0.5\n0.2,0.5\n", encoding="utf-8")
    code, stdout, err = _run(capsys, "surface", run_dir, "--gauge", "0.5", "--gauge", "0.25", "--plot",
                             "--reference", ref, "--out", out / "surface")
    assert code == 0, err
    assert (out / "surface" / "surface.pvd").is_file() and (out / "surface" / "gauges.png").is_file()
    g = read_gauges(out / "surface" / "gauges.csv")
    np.testing.assert_allclose(g["z_surface [m] at x=0.5"], 0.5, atol=1e-3)

    code, stdout, err = _run(capsys, "integrate", run_dir, "--volume", "0,0:1,1", "--flux", "0.5,0:0.5,0.7",
                             "--force", "1,0:1,0.7", "--out", out / "int")
    assert code == 0, err
    g = read_gauges(out / "int" / "integrals.csv")
    assert g["volume [m^2] in box x=0..1 z=0..1"] == pytest.approx(np.full(3, 0.5))

    code, stdout, err = _run(capsys, "render", run_dir, "--time", "0.1", "--field", "Speed", "--surface",
                             "--out", out / "render")
    assert code == 0, err
    assert [Path(p).name for p in stdout.split()] == ["Speed_00001.png"]
    code, stdout, err = _run(capsys, "render", run_dir, "--gif", "--out", out / "render")
    assert code == 0, err
    gif = out / "render" / "Pressure.gif"
    assert gif.read_bytes()[:6] in (b"GIF89a", b"GIF87a")


def test_default_output_folder_is_rundir_post(tmp_path, capsys):
    run_dir = still_water_run(tmp_path, times=(0.0,))
    code, stdout, err = _run(capsys, "probe", run_dir, "--point", "0.5,0.2")
    assert code == 0, err
    assert (run_dir / "post" / "probe" / "points.csv").is_file()


@pytest.mark.parametrize("argv, message", [
    (["probe", "{missing}", "--point", "1,1"], "does not exist"),
    (["probe", "{notrun}", "--point", "1,1"], "no case.toml"),
    (["probe", "{run}", "--point", "1,1", "--field", "Presure"], "unknown field 'Presure'"),
    (["probe", "{run}", "--point", "1,1,1"], "malformed --point '1,1,1'"),
    (["probe", "{run}", "--point", "1;1"], "malformed --point"),
    (["probe", "{run}", "--line", "0,0:1"], "malformed point '1'"),
    (["probe", "{run}", "--line", "0,0:1,1:2,2"], "expected 2 points"),
    (["probe", "{run}", "--point", "nan,1"], "finite"),
    (["probe", "{run}"], "needs --point"),
    (["probe", "{run}", "--point", "1,1", "--every", "0"], "--every 0"),
    (["grid", "{run}", "--box", "1,1:0,0"], "must exceed"),
    (["grid", "{run}", "--plane", "0,0:1,0:0,1"], "3D"),
    (["surface", "{run}", "--gauge", "x"], "malformed --gauge"),
    (["integrate", "{run}"], "needs --volume"),
    (["integrate", "{run}", "--force", "1,1:1,1"], "zero length"),
    (["render", "{run}", "--field", "Vorticity"], "unknown field 'Vorticity'"),
    (["render", "{run}", "--range", "5,1"], "HI must exceed LO"),
    (["probe", "{badpvd}", "--point", "1,1"], "not valid XML"),
])
def test_bad_input_gives_one_line_and_exit_2(argv, message, run_dir, tmp_path, capsys):
    notrun = tmp_path / "notrun"
    notrun.mkdir()
    badpvd = tmp_path / "badpvd"
    shutil.copytree(run_dir, badpvd, ignore=shutil.ignore_patterns("post"))
    (badpvd / "particles.pvd").write_text("<VTKFile type=", encoding="utf-8")
    names = {"missing": tmp_path / "nope", "notrun": notrun, "run": run_dir, "badpvd": badpvd}
    code, out, err = _run(capsys, *[a.format(**names) for a in argv])
    assert code == 2
    assert err.startswith("error: ") and err.count("\n") == 1 and "Traceback" not in err
    assert message in err, err


def test_a_run_stopped_midway(tmp_path, capsys):
    """The .pvd lists the complete frames only: a half-written next frame (the solver writes to a
    temporary name first) and a missing summary.json do not matter."""
    run_dir = still_water_run(tmp_path, times=(0.0, 0.1, 0.2))
    pvd = run_dir / "particles.pvd"
    text = pvd.read_text(encoding="utf-8")
    pvd.write_text("\n".join(ln for ln in text.splitlines() if "particles_00002" not in ln) + "\n",
                   encoding="utf-8")
    vtu = run_dir / "particles" / "particles_00002.vtu"
    vtu.write_bytes(vtu.read_bytes()[:500])  # truncated, and not listed
    assert not (run_dir / "summary.json").exists()
    for argv in (["probe", run_dir, "--line", "0.5,0:0.5,0.6", "--n", "5"], ["surface", run_dir],
                 ["integrate", run_dir, "--volume", "0,0:1,1"], ["render", run_dir]):
        code, out, err = _run(capsys, *argv)
        assert code == 0, err
    assert [t for t, _ in read_pvd(run_dir / "post" / "probe" / "line.pvd")] == [0.0, 0.1]
    assert [t for t, _ in read_pvd(run_dir / "post" / "surface" / "surface.pvd")] == [0.0, 0.1]
    assert list(read_gauges(run_dir / "post" / "integrate" / "integrals.csv").time) == [0.0, 0.1]


def test_cli_on_a_tiny_real_run(tmp_path, capsys):
    """The solver's own output, end to end: 2D dam break at dx = 0.05 for a few steps."""
    run_dir = tmp_path / "db"
    code, out, err = _run(capsys, "run", REPO / "cases" / "dambreak_2d.toml", "--set", "resolution.dx=0.05",
                          "--set", "output.interval=0.005", "--end-time", "0.01", "--out", run_dir)
    assert code == 0, err
    code, out, err = _run(capsys, "probe", run_dir, "--point", "0.5,0.5", "--field", "Pressure,Density")
    assert code == 0, err
    g = read_gauges(run_dir / "post" / "probe" / "points.csv")
    assert len(g.time) == 3
    assert g["Pressure [Pa] at x=0.5 z=0.5"][0] == pytest.approx(1000 * 9.81 * 1.5, rel=0.05)
    code, out, err = _run(capsys, "surface", run_dir, "--gauge", "0.5")
    assert code == 0, err
    z = read_gauges(run_dir / "post" / "surface" / "gauges.csv")["z_surface [m] at x=0.5"]
    assert z[0] == pytest.approx(2.0, abs=0.025)


def test_help_lists_the_post_commands():
    proc = subprocess.run([sys.executable, "-m", "pysphysics.cli", "--help"], capture_output=True,
                          text=True, timeout=120)
    for cmd in ("probe", "grid", "surface", "integrate", "render"):
        assert cmd in proc.stdout


def test_progress_bar_only_on_a_terminal():
    import io

    from pysphysics.post.commands import FrameProgress

    class Tty(io.StringIO):
        def isatty(self):
            return True

    plain, tty = io.StringIO(), Tty()
    for stream in (plain, tty):
        bar = FrameProgress("probe", stream)
        for k in range(1, 4):
            bar(k, 3)
        bar.close()
    assert plain.getvalue() == ""
    assert tty.getvalue().count("\r") == 3 and "3/3 frames" in tty.getvalue() and tty.getvalue().endswith("\n")


def test_a_frame_without_water(tmp_path, capsys):
    """Only walls left (all water gone): NaN probes, an empty surface, zero integrals; no error."""
    from test_post_sample import hydrostatic_arrays, make_run, tank_particles

    pos, kind = tank_particles()
    wet = hydrostatic_arrays(pos, kind, 0.5)
    walls = kind == 1
    dry = {k: v[walls] for k, v in wet.items()}
    run_dir = make_run(tmp_path / "run", [(0.0, pos, wet), (0.1, pos[:, walls], dry)])
    for argv in (["probe", run_dir, "--point", "0.5,0.2"], ["surface", run_dir, "--gauge", "0.5"],
                 ["integrate", run_dir, "--volume", "0,0:1,1", "--force", "1,0:1,0.7"]):
        code, out, err = _run(capsys, *argv)
        assert code == 0, err
    g = read_gauges(run_dir / "post" / "probe" / "points.csv")
    assert np.isnan(g["Pressure [Pa] at x=0.5 z=0.2"][1])
    assert np.isnan(read_gauges(run_dir / "post" / "surface" / "gauges.csv")["z_surface [m] at x=0.5"][1])
    integ = read_gauges(run_dir / "post" / "integrate" / "integrals.csv")
    assert integ["volume [m^2] in box x=0..1 z=0..1"][1] == 0

"""The default case runs end to end through the CLI and writes a PVD that pyvista opens."""

import subprocess
import sys
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from pysphysics.cli import main

pv = pytest.importorskip("pyvista")


@pytest.fixture(scope="module")
def default_run(repo, tmp_path_factory):
    out = tmp_path_factory.mktemp("run") / "dambreak"
    rc = main(["run", str(repo / "cases" / "dambreak_2d.toml"), "--end-time", "0.012",
               "--set", "output.interval=0.004", "--out", str(out)])
    assert rc == 0
    return out


def test_run_directory_is_self_describing(default_run):
    for name in ("case.toml", "run.log", "summary.json", "particles.pvd"):
        assert (default_run / name).is_file(), name
    log = (default_run / "run.log").read_text()
    assert "particle-steps/s" in log and "first step" in log


def test_pvd_has_physical_times_and_the_arrays(default_run):
    root = ET.parse(default_run / "particles.pvd").getroot()
    times = [float(d.get("timestep")) for d in root.iter("DataSet")]
    np.testing.assert_allclose(times, [0.0, 0.004, 0.008, 0.012], atol=1e-12)
    reader = pv.get_reader(str(default_run / "particles.pvd"))
    np.testing.assert_allclose(reader.time_values, times)
    reader.set_active_time_value(times[-1])
    mesh = reader.read()
    mesh = mesh[0] if isinstance(mesh, pv.MultiBlock) else mesh
    for name in ("Velocity", "Pressure", "Density", "Mass", "Type", "Id"):
        assert name in mesh.point_data, name
    assert mesh.point_data["Velocity"].shape == (mesh.n_points, 3)
    kinds = mesh.point_data["Type"]
    assert set(np.unique(kinds)) == {0, 1}
    assert sorted(mesh.point_data["Id"]) == list(range(mesh.n_points))
    # 2D runs are written in the x-z plane; the water has started to fall
    assert np.all(mesh.points[:, 1] == 0)
    fluid = kinds == 0
    assert mesh.point_data["Velocity"][fluid, 2].min() < 0
    assert np.all(np.isfinite(mesh.point_data["Pressure"]))


def test_console_command_and_bad_input(repo, tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('[case]\nname = "x"\n[resolution]\ndx = -0.01\n')
    res = subprocess.run([sys.executable, "-m", "pysphysics.cli", "run", str(bad)],
                         capture_output=True, text=True)
    assert res.returncode == 2
    assert "resolution.dx" in res.stderr and str(bad) in res.stderr
    assert "Traceback" not in res.stderr
    res = subprocess.run([sys.executable, "-m", "pysphysics.cli", "check",
                          str(repo / "cases" / "dambreak_2d.toml"), "--set", "physics.kernl=x"],
                         capture_output=True, text=True)
    assert res.returncode == 2 and "physics.kernel" in res.stderr and "Traceback" not in res.stderr


def test_check_prints_derived_values(repo, capsys):
    assert main(["check", str(repo / "cases" / "dambreak_2d.toml")]) == 0
    out = capsys.readouterr().out
    for word in ("fluid 5000", "h ", "c0", "B (Tait)", "first dt", "memory", "steps to end",
                 "pair loop", "density diffusion"):
        assert word in out, word

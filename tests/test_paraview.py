"""The ParaView scripts in paraview/, each run once by a real ``pvpython`` (Debian's ParaView 5.11
in CI) on a small synthetic run: still_water_2d.py after ``pysphysics surface``, ``probe`` and
``grid`` have written their post/ outputs (the surface has no point arrays: ``ColorBy(display,
None)`` crashed on it), pysphysics_view.py on a run without post/ outputs, dambreak_2d.py on a 3D
run, wavetank_flap.py with ``--range`` and wavetank_piston.py with a field the probes lack. Each
screenshot must be a valid PNG, and the default colour range the fluid particles' of the frame
shown, not the walls'. The walls' pressure is set 20 kPa above the hydrostatic one here, where it
takes most of the map and left the fluid one colour (a real dynamic boundary's walls run above the
fluid too: 24 kPa against 19.5 kPa in the 2D dam break at dx = 0.05 m after 0.01 s).

A run written by 2 MPI ranks (frames as .pvtu with one .vtu piece per rank, one piece empty) is
opened through its .pvd by a small pvpython script, which must see every particle, the arrays and
the times of a serial run, and pysphysics_view.py must colour it as it colours a serial run.

Without a display, Debian's pvpython needs an X server even with --force-offscreen-rendering (it
crashes with SIGSEGV), so the scripts run under ``xvfb-run -a`` (see docs/paraview.md). A missing
pvpython or xvfb-run skips these tests, except under CI (the environment variable CI set), where it
is a failure: .ci/run installs both.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from pysphysics.cli import main
from pysphysics.io.vtk_output import ParticleSeriesWriter
from test_post_sample import G, RHO0, hydrostatic_arrays, make_run, tank_particles

REPO = Path(__file__).resolve().parents[1]
SIZE = (640, 400)
H = 0.5  # still-water depth of the 2D runs (m)
WALL_EXTRA = 2.0e4  # the walls' pressure above the hydrostatic one (Pa): 4x the fluid's largest


# Xvfb without its reset: pvpython opens and closes one X connection (a display test) before it
# opens its render window, Xvfb resets when its last client leaves, and a connection made during
# the reset fails ("bad X server connection ... Aborting": about 1 run in 12 here, none in 54 with
# -noreset)
XVFB_RUN = ["xvfb-run", "-a", "-s", "-screen 0 1280x1024x24 -noreset"]


def _pvpython():
    """The command that runs a pvpython script here: under xvfb-run without a display."""
    tools = ["pvpython"] + ([] if os.environ.get("DISPLAY") else ["xvfb-run"])
    missing = [t for t in tools if shutil.which(t) is None]
    if missing:
        msg = f"{' and '.join(missing)} not found (Debian: apt-get install paraview xvfb)"
        if os.environ.get("CI"):
            pytest.fail(f"CI is set and {msg}")
        pytest.skip(msg)
    if os.environ.get("DISPLAY"):  # offscreen: no window flashes on the developer's screen
        return ["pvpython", "--force-offscreen-rendering"]
    return [*XVFB_RUN, "pvpython"]


def _view(script, run_dir, shot, *extra):
    """Run paraview/``script`` on ``run_dir``; returns its stdout, after checking that it succeeded
    and wrote a PNG."""
    cmd = [*_pvpython(), str(REPO / "paraview" / script), str(run_dir), "--screenshot", str(shot),
           "--size", *map(str, SIZE), *extra]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert shot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    return proc.stdout


def _printed_range(stdout, field="Pressure"):
    """The colour range the script says it used, and where it came from."""
    m = re.search(rf"^{field} range (\S+) \.\. (\S+) \((.*)\)$", stdout, re.M)
    assert m, stdout
    return float(m[1]), float(m[2]), m[3]


def _pixels(shot):
    """The screenshot as RGB floats in 0..1, (rows, columns, 3); decoding it checks it is a PNG."""
    import matplotlib.image

    img = matplotlib.image.imread(shot)
    assert img.shape[:2] == (SIZE[1], SIZE[0])
    return img[..., :3]


def _fluid_colours(rgb):
    """Warm and cool pixels in the middle of the view, where the camera puts the tank (the scalar
    bar, right, and the orientation axes, lower left, are outside). The background is a grey blue
    (blue - red = 0.11) and the walls grey. A fluid coloured over the whole map has many of both;
    coloured with the walls' range it is all cool."""
    w = rgb.shape[1]
    tank = rgb[:, int(0.2 * w):int(0.78 * w)]
    warm = tank[..., 0] - tank[..., 2] > 0.25
    cool = tank[..., 2] - tank[..., 0] > 0.25
    return int(warm.sum()), int(cool.sum())


def _with_wall_load(arrays, pos, kind, depth):
    """Walls WALL_EXTRA above the hydrostatic pressure, as a dynamic boundary's walls run higher,
    and a density that follows the pressure (p = c^2 (rho - rho0), c = 20 m/s) in fluid and walls."""
    p = RHO0 * G * (depth - pos[-1])
    arrays["Pressure"] = np.where(kind == 0, arrays["Pressure"], p + WALL_EXTRA)
    arrays["Density"] = RHO0 + arrays["Pressure"] / 20.0**2
    return arrays


def _fluid_range(arrays, kind, field="Pressure"):
    a = np.asarray(arrays[field], np.float32)[kind == 0]  # the frames store float32
    return float(a.min()), float(a.max())


def _tank_2d(run_dir):
    """Still water of depth H, walls loaded, two frames (0 and 0.1 s)."""
    pos, kind = tank_particles(H=H)
    arrays = _with_wall_load(hydrostatic_arrays(pos, kind, H), pos, kind, H)
    return make_run(run_dir, [(t, pos, arrays) for t in (0.0, 0.1)]), arrays, kind


def _post(run_dir, *commands):
    for argv in commands:
        assert main([str(a) for a in [argv[0], run_dir, *argv[1:]]]) == 0


@pytest.fixture(scope="module")
def run_2d(tmp_path_factory):
    return _tank_2d(tmp_path_factory.mktemp("pv") / "run")


@pytest.fixture(scope="module")
def run_2d_post(tmp_path_factory):
    """The 2D tank after surface, probe (a point and a line, Pressure only) and grid."""
    run_dir, arrays, kind = _tank_2d(tmp_path_factory.mktemp("pv") / "run")
    _post(run_dir, ["surface"], ["probe", "--point", "0.5,0.25", "--line", "0.5,0:0.5,0.6"],
          ["grid", "--box", "0,0:1,0.6", "--spacing", "0.05"])
    assert {p.name for p in (run_dir / "post").glob("*/*.pvd")} == {"surface.pvd", "points.pvd", "line.pvd",
                                                                   "grid.pvd"}
    return run_dir, arrays, kind


def test_case_script_after_surface_probe_and_grid(run_2d_post, tmp_path):
    """The crash case: still_water_2d.py with post/surface (no point arrays), post/probe and
    post/grid present; the Pressure range is the fluid's, and the fluid spans the colour map."""
    run_dir, arrays, kind = run_2d_post
    out = _view("still_water_2d.py", run_dir, tmp_path / "view.png")
    lo, hi, origin = _printed_range(out)
    assert (lo, hi) == pytest.approx(_fluid_range(arrays, kind), rel=1e-6)
    assert origin == "fluid particles at t = 0.1 s"  # the last frame
    warm, cool = _fluid_colours(_pixels(tmp_path / "view.png"))
    assert warm > 500 and cool > 500, (warm, cool)


def test_generic_view_without_post_outputs(run_2d, tmp_path):
    """pysphysics_view.py on a bare run: the fluid, not the walls, sets the Pressure range, so the
    fluid shows both ends of the colour map (with the walls' range it was all blue)."""
    run_dir, arrays, kind = run_2d
    assert not (run_dir / "post").exists()
    out = _view("pysphysics_view.py", run_dir, tmp_path / "view.png", "--time", "0.02")
    warm, cool = _fluid_colours(_pixels(tmp_path / "view.png"))
    assert warm > 500 and cool > 500, (warm, cool)
    lo, hi, origin = _printed_range(out)
    assert (lo, hi) == pytest.approx(_fluid_range(arrays, kind), rel=1e-6)
    assert hi < WALL_EXTRA and origin == "fluid particles at t = 0 s"  # the frame nearest 0.02 s


def test_3d_run_with_post_outputs(tmp_path):
    """3D (through dambreak_2d.py: a wrapper only sets defaults): the surface is a triangle mesh,
    with no point arrays either; probes and a grid present; coloured by Density, which the probes
    (Pressure only) lack: they are drawn in one colour, the range is the fluid's density range."""
    depth = 0.2
    pos, kind = tank_particles(L=0.4, H=depth, dim=3, width=0.1)
    arrays = _with_wall_load(hydrostatic_arrays(pos, kind, depth), pos, kind, depth)
    run_dir = make_run(tmp_path / "run", [(0.0, pos, arrays)], dim=3)
    _post(run_dir, ["surface"], ["probe", "--point", "0.2,0.05,0.1", "--line", "0.2,0.05,0:0.2,0.05,0.3"],
          ["grid", "--box", "0,0,0:0.4,0.1,0.3", "--spacing", "0.05"])
    out = _view("dambreak_2d.py", run_dir, tmp_path / "view.png", "--field", "Density")
    lo, hi, origin = _printed_range(out, "Density")
    assert (lo, hi) == pytest.approx(_fluid_range(arrays, kind, "Density"), rel=1e-6)
    assert origin == "fluid particles at t = 0 s"
    rgb = _pixels(tmp_path / "view.png")
    assert len(np.unique((rgb * 15).round().reshape(-1, 3), axis=0)) > 20  # not one flat colour


# pvpython: what ParaView reads from a .pvd, one line of JSON per time, and a lone .pvtu's time
PVTU_PROBE = r"""
import json, sys
from paraview.simple import OpenDataFile, PVDReader
from paraview import servermanager

reader = PVDReader(FileName=sys.argv[1])
print("TIMES " + json.dumps(list(reader.TimestepValues)))
for t in reader.TimestepValues:
    reader.UpdatePipeline(t)
    data = servermanager.Fetch(reader)
    pd, fd = data.GetPointData(), data.GetFieldData().GetArray("TimeValue")
    arrays = {pd.GetArrayName(i): [pd.GetArray(i).GetNumberOfComponents(), pd.GetArray(i).GetDataTypeAsString()]
              for i in range(pd.GetNumberOfArrays())}
    ids = pd.GetArray("Id")
    print("FRAME " + json.dumps({
        "time": t, "class": data.GetClassName(), "points": data.GetNumberOfPoints(),
        "cells": data.GetNumberOfCells(), "arrays": arrays,
        "scalars": pd.GetScalars().GetName() if pd.GetScalars() else None,
        "time_value": fd.GetValue(0) if fd else None,
        "ids": sorted(int(ids.GetValue(i)) for i in range(ids.GetNumberOfTuples())),
        "pressure": [pd.GetArray("Pressure").GetRange()[k] for k in (0, 1)]}))
lone = OpenDataFile(sys.argv[2])
print("LONE " + json.dumps([lone.GetXMLName(), list(lone.TimestepValues)]))
"""


def test_parallel_run_pvtu_frames(tmp_path):
    """2 ranks: the tank split at x = 0.5 at t = 0, all on rank 1 (rank 0's piece empty) at 0.1 s.
    ParaView joins the pieces of each .pvtu into the serial run's dataset, at the .pvd's times."""
    pos, kind = tank_particles(H=H)
    arrays = _with_wall_load(hydrostatic_arrays(pos, kind, H), pos, kind, H)
    run_dir = make_run(tmp_path / "run", [])  # case.toml only
    writers = [ParticleSeriesWriter(run_dir, piece=(r, 2)) for r in range(2)]
    times = (0.0, 0.1)
    for t, on_rank0 in zip(times, (pos[0] < 0.5, np.zeros(pos.shape[1], bool))):
        for r, sel in ((1, ~on_rank0), (0, on_rank0)):
            writers[r].write(t, pos[:, sel].T, {k: np.asarray(v)[sel] for k, v in arrays.items()})
    pvtu = run_dir / "particles" / "particles_00001.pvtu"
    assert pvtu.is_file() and (run_dir / "particles" / "particles_00001_p0001.vtu").is_file()

    script = tmp_path / "probe_pvtu.py"
    script.write_text(PVTU_PROBE)
    proc = subprocess.run([*_pvpython(), str(script), str(run_dir / "particles.pvd"), str(pvtu)],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    lines = {}
    for line in proc.stdout.splitlines():
        key, _, rest = line.partition(" ")
        lines.setdefault(key, []).append(json.loads(rest) if key in ("TIMES", "FRAME", "LONE") else None)
    assert lines["TIMES"] == [list(times)], proc.stdout
    n = pos.shape[1]
    p32 = np.asarray(arrays["Pressure"], np.float32)
    for frame, t in zip(lines["FRAME"], times):
        assert frame["time"] == t and frame["time_value"] == t
        assert frame["class"] == "vtkUnstructuredGrid" and frame["points"] == frame["cells"] == n
        assert frame["ids"] == list(range(n))  # every particle, once
        assert frame["arrays"] == {"Velocity": [3, "float"], "Pressure": [1, "float"], "Density": [1, "float"],
                                   "Mass": [1, "float"], "Type": [1, "int"], "Id": [1, "int"]}
        assert frame["scalars"] == "Pressure"
        assert frame["pressure"] == pytest.approx([float(p32.min()), float(p32.max())], rel=1e-6)
    assert lines["LONE"] == [["XMLPUnstructuredGridReader", [0.1]]]  # a lone .pvtu knows its time

    out = _view("pysphysics_view.py", run_dir, tmp_path / "view.png")
    lo, hi, origin = _printed_range(out)
    assert (lo, hi) == pytest.approx(_fluid_range(arrays, kind), rel=1e-6)
    assert origin == "fluid particles at t = 0.1 s"
    warm, cool = _fluid_colours(_pixels(tmp_path / "view.png"))
    assert warm > 500 and cool > 500, (warm, cool)

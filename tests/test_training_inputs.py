"""The exercise checks (training/NN_name/check.py) on run directories whose files are unusable:
exit code 2 and one message naming the file and what is wrong -- never a traceback.

A check promises exit 2 "when the input is not usable". Each test writes a small synthetic run
directory (the exercise's case resolved into case.toml, a summary.json, two particle frames with
:class:`~pysphysics.io.vtk_output.ParticleSeriesWriter`), damages one frame -- cut in half, random
bytes, a valid VTU of another program (no Type, Mass, Density: by hand in inline ASCII, and as
ParaView saves it, raw binary appended after the XML header), a PolyData file renamed ``.vtu`` --
and runs the check in this process through its own ``run_main`` (what ``python check.py`` does),
so an exception escaping it fails the test. One test runs a script as a subprocess.

Exercise 04 is the exception by design: its failure files (failure_last_good.vtu,
failure_offending.vtu) are what it checks ("both failure files readable"), so an unusable one is a
FAIL line naming the file (exit 1), not a refusal.
"""

from __future__ import annotations

import importlib.util
import json
import re
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pysphysics.io.casefile import load_case
from pysphysics.io.vtk_output import ParticleSeriesWriter, write_vtu

REPO = Path(__file__).resolve().parents[1]
TRAINING = REPO / "training"
N = 24

# what the message must say for each damage (a foreign file: which particle array it lacks)
MISSING = r"has no '(Type|Mass|Density|Pressure|Velocity)'"
WHAT = {"truncated": "truncated or corrupt", "random": "truncated or corrupt",
        "foreign": MISSING, "paraview": MISSING, "polydata": "not a VTK UnstructuredGrid"}


# --------------------------------------------------------------------------------------------------
# files
def _particles(rng, t):
    """A small 2D frame of fluid (Type 0) and wall (Type 1) particles with every array."""
    pos = np.column_stack([rng.uniform(0.0, 1.0, N), rng.uniform(0.0, 1.0, N)])
    arrays = {"Velocity": rng.normal(size=(N, 2)), "Pressure": 9810.0 * (1.0 - pos[:, 1]),
              "Density": np.full(N, 1000.0), "Mass": np.full(N, 0.4),
              "Type": (np.arange(N) >= N // 2).astype(np.int32), "Id": np.arange(N)}
    return pos, arrays


def _foreign_xml(kind: str = "UnstructuredGrid") -> str:
    """A valid VTK XML file of another program: 3 points with a 'Temperature' array, ASCII."""
    cells = ('<Cells><DataArray type="Int64" Name="connectivity" format="ascii">0 1 2</DataArray>'
             '<DataArray type="Int64" Name="offsets" format="ascii">1 2 3</DataArray>'
             '<DataArray type="UInt8" Name="types" format="ascii">1 1 1</DataArray></Cells>')
    verts = ('<Verts><DataArray type="Int64" Name="connectivity" format="ascii">0 1 2</DataArray>'
             '<DataArray type="Int64" Name="offsets" format="ascii">1 2 3</DataArray></Verts>')
    piece = ('<Piece NumberOfPoints="3" NumberOfCells="3">' if kind == "UnstructuredGrid" else
             '<Piece NumberOfPoints="3" NumberOfVerts="3" NumberOfLines="0" NumberOfStrips="0" '
             'NumberOfPolys="0">')
    return ('<?xml version="1.0"?>\n'
            f'<VTKFile type="{kind}" version="0.1" byte_order="LittleEndian">\n'
            f'<{kind}>{piece}'
            '<PointData><DataArray type="Float64" Name="Temperature" format="ascii">20 21 22'
            '</DataArray></PointData>'
            '<Points><DataArray type="Float64" NumberOfComponents="3" format="ascii">'
            '0 0 0 1 0 0 0 0 1</DataArray></Points>'
            f'{cells if kind == "UnstructuredGrid" else verts}</Piece></{kind}>\n</VTKFile>\n')


def _paraview_vtu() -> bytes:
    """The same foreign grid as ParaView saves it: raw binary data appended after the header."""
    blocks = [np.array([20.0, 21.0, 22.0]), np.array([0, 0, 0, 1, 0, 0, 0, 0, 1], float),
              np.arange(3, dtype=np.int64), np.arange(1, 4, dtype=np.int64),
              np.ones(3, dtype=np.uint8)]
    offsets, data = [], b""
    for b in blocks:
        offsets.append(len(data))
        data += struct.pack("<I", b.nbytes) + b.tobytes()
    o = offsets
    head = ('<?xml version="1.0"?>\n<VTKFile type="UnstructuredGrid" version="0.1" '
            'byte_order="LittleEndian" header_type="UInt32">\n<UnstructuredGrid>'
            '<Piece NumberOfPoints="3" NumberOfCells="3">'
            f'<PointData><DataArray type="Float64" Name="Temperature" format="appended" offset="{o[0]}"/>'
            '</PointData><Points><DataArray type="Float64" NumberOfComponents="3" format="appended" '
            f'offset="{o[1]}"/></Points><Cells>'
            f'<DataArray type="Int64" Name="connectivity" format="appended" offset="{o[2]}"/>'
            f'<DataArray type="Int64" Name="offsets" format="appended" offset="{o[3]}"/>'
            f'<DataArray type="UInt8" Name="types" format="appended" offset="{o[4]}"/>'
            '</Cells></Piece></UnstructuredGrid>\n<AppendedData encoding="raw">\n_')
    return head.encode() + data + b"\n</AppendedData>\n</VTKFile>\n"


def damage(path: Path, how: str) -> None:
    if how == "truncated":
        data = path.read_bytes()
        path.write_bytes(data[: len(data) // 2])
    elif how == "random":
        path.write_bytes(np.random.default_rng(3).bytes(3000))
    elif how == "foreign":
        path.write_text(_foreign_xml())
    elif how == "paraview":
        path.write_bytes(_paraview_vtu())
    elif how == "polydata":
        path.write_text(_foreign_xml("PolyData"))
    else:  # pragma: no cover
        raise ValueError(how)


def make_run(root: Path, case: str, *, overrides=(), outcome="done", times=(0.0, 0.3)) -> Path:
    """A finished-looking run directory of ``training/<case>``; returns it."""
    run = root
    run.mkdir(parents=True, exist_ok=True)
    c = load_case(TRAINING / case, list(overrides))
    (run / "case.toml").write_text(c.to_toml(), encoding="utf-8")
    summary = {"outcome": outcome, "particles": N, "steps": 10, "simulated_time": times[-1],
               "wall_time": 1.0, "startup_time": 0.1, "particle_steps_per_second": 1e5,
               "derived": {"fluid_particles": N // 2, "h": 0.034, "c0": 44.0}}
    (run / "summary.json").write_text(json.dumps(summary), encoding="utf-8")
    rng = np.random.default_rng(1)
    w = ParticleSeriesWriter(run)
    for t in times:
        w.write(t, *_particles(rng, t))
    return run


def frame_file(run: Path, k: int = 1) -> Path:
    return run / "particles" / f"particles_{k:05d}.vtu"


_MODULES: dict[str, object] = {}


def check_module(exercise: str):
    if exercise not in _MODULES:
        path = TRAINING / exercise / "check.py"
        spec = importlib.util.spec_from_file_location(f"training_check_{exercise}", path)
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        _MODULES[exercise] = mod
    return _MODULES[exercise]


def run_check(exercise: str, argv, capsys) -> tuple[int, str, str]:
    """Run the check as ``python check.py ARGV`` would (its run_main around its main), in-process."""
    mod = check_module(exercise)
    code = mod.run_main(mod.main, [str(a) for a in argv])
    out = capsys.readouterr()
    return code, out.out, out.err


def assert_refused(code, out, err, path: Path, how: str):
    assert code == 2, f"exit {code}\n{out}\n{err}"
    assert err.startswith("error: ") and len(err.strip().splitlines()) == 1, err
    assert str(path) in err, f"the message does not name {path}: {err}"
    assert re.search(WHAT[how], err), f"the message does not say '{WHAT[how]}': {err}"


# --------------------------------------------------------------------------------------------------
DAMAGES = ["truncated", "random", "foreign", "paraview", "polydata"]
FRONT = [("01_dambreak", "01_dambreak/dambreak.toml"), ("02_resolution", "02_resolution/dambreak.toml")]


@pytest.mark.parametrize("how", DAMAGES)
@pytest.mark.parametrize("exercise,case", FRONT, ids=[e for e, _ in FRONT])
def test_front_checks_refuse_a_bad_frame(exercise, case, how, tmp_path, capsys):
    """01 and 02 read every frame for the surge front."""
    run = make_run(tmp_path / "run", case)
    damage(frame_file(run), how)
    assert_refused(*run_check(exercise, [run, "--quick"], capsys), frame_file(run), how)


@pytest.mark.parametrize("how", DAMAGES)
def test_still_water_check_refuses_a_bad_last_frame(how, tmp_path, capsys):
    """03 fits the hydrostatic pressure of the last frame (Type, Pressure, Velocity)."""
    run = make_run(tmp_path / "run", "03_choices/still_water.toml")
    damage(frame_file(run), how)
    assert_refused(*run_check("03_choices", [run, "--quick"], capsys), frame_file(run), how)


def _stability_runs(tmp_path):
    failed = make_run(tmp_path / "cfl3", "04_stability/dambreak.toml", overrides=["time.cfl=3.0"],
                      outcome="failed (density)", times=(0.0,))
    (failed / "run.log").write_text("guard failed: density outside 900..1100 kg/m^3 at t = 0.01 s\n")
    rng = np.random.default_rng(2)
    for name in ("failure_last_good.vtu", "failure_offending.vtu"):
        write_vtu(failed / name, *_particles(rng, 0.01), time=0.01)
    done = make_run(tmp_path / "cfl0.2", "04_stability/dambreak.toml", overrides=["time.cfl=0.2"])
    return failed, done


@pytest.mark.parametrize("how", DAMAGES)
def test_stability_check_refuses_a_bad_frame_of_a_finished_run(how, tmp_path, capsys):
    """04 prints the pressure range of each finished run at t = 0.3 s (Pressure, Type)."""
    failed, done = _stability_runs(tmp_path)
    damage(frame_file(done), how)
    assert_refused(*run_check("04_stability", [failed, done], capsys), frame_file(done), how)


def test_stability_check_fails_a_foreign_failure_file(tmp_path, capsys):
    """An unusable failure_offending.vtu is what 04 checks for: a FAIL naming it, exit 1 (a cut
    one always was; a foreign one, without Density, was a KeyError)."""
    failed, done = _stability_runs(tmp_path)
    bad = failed / "failure_offending.vtu"
    how = "foreign"
    damage(bad, how)
    code, out, err = run_check("04_stability", [failed, done], capsys)
    assert code == 1, out + err
    line = next(ln for ln in out.splitlines() if "diagnosis written" in ln)
    assert line.startswith("FAIL") and "NOT readable" in line and str(bad) in line, line
    assert re.search(WHAT[how], line), line


@pytest.mark.parametrize("how", ["foreign", "paraview"])
def test_postprocessing_check_names_a_foreign_frame(how, tmp_path, capsys):
    """07 reads every frame for the front and the stream at the wall (Type, Mass, Density,
    Velocity); it said ``'Type'`` (a KeyError) without the file for a foreign frame."""
    run = make_run(tmp_path / "run", "07_postprocessing/dambreak.toml")
    for f in ("integrate/integrals.csv", "surface/gauges.csv", "surface/surface.pvd",
              "probe/points.csv", "probe/line.csv"):  # only their presence is checked first
        (run / "post" / f).parent.mkdir(parents=True, exist_ok=True)
        (run / "post" / f).write_text("")
    damage(frame_file(run), how)
    assert_refused(*run_check("07_postprocessing", [run, "--quick"], capsys), frame_file(run), how)


@pytest.mark.parametrize("exercise", ["05_waves", "06_beach"])
def test_wave_checks_refuse_a_corrupt_gauge_record(exercise, tmp_path, capsys):
    """05 and 06 read gauges/surface.csv: random bytes there are unusable input, not a traceback."""
    case = {"05_waves": "05_waves/wavetank_piston.toml", "06_beach": "06_beach/wavetank_beach.toml"}
    run = make_run(tmp_path / "run", case[exercise])
    record = run / "gauges" / "surface.csv"
    record.parent.mkdir()
    record.write_bytes(b"time [s],z_surface [m] at x=1\n0,0.25\n0.01,0.2\x00\xff\xfe 7")
    code, out, err = run_check(exercise, [run, "--quick"], capsys)
    assert code == 2 and err.startswith("error: ") and str(record) in err, out + err


def test_script_exits_2_without_a_traceback(tmp_path):
    """The real thing: ``python training/01_dambreak/check.py RUNDIR`` on a cut frame."""
    run = make_run(tmp_path / "run", "01_dambreak/dambreak.toml")
    damage(frame_file(run), "truncated")
    r = subprocess.run([sys.executable, str(TRAINING / "01_dambreak" / "check.py"), str(run)],
                       cwd=REPO, capture_output=True, text=True, timeout=120)
    assert r.returncode == 2, r.stdout + r.stderr
    assert "Traceback" not in r.stderr and str(frame_file(run)) in r.stderr, r.stderr

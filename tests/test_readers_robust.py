"""The result readers never trust their input: every damaged file gives a ResultsError naming it.

Each test writes a good series with ParticleSeriesWriter, damages it, and checks that
``read_pvd``, ``read_frame``, ``read_series`` and ``front_series_from_run`` raise
:class:`ResultsError` (a ``ValueError``) with a one-sentence message naming the file.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import pytest

from pysphysics.io.vtk_output import ParticleSeriesWriter, read_pvd, write_vtu
from pysphysics.post.martin_moyce import front_series_from_run
from pysphysics.post.results import ResultsError, read_frame, read_series, series_index

N = 40


def _arrays(rng, n=N, with_type=True):
    a = {"Velocity": rng.random((n, 2)), "Pressure": rng.random(n), "Density": 1000 + rng.random(n),
         "Id": np.arange(n)}
    if with_type:
        a["Type"] = (np.arange(n) >= n // 2).astype(np.int32)
    return a


@pytest.fixture
def run(tmp_path) -> Path:
    """A good run directory with three frames."""
    rng = np.random.default_rng(7)
    w = ParticleSeriesWriter(tmp_path / "run")
    for t in (0.0, 0.05, 0.1):
        w.write(t, rng.random((N, 2)), _arrays(rng))
    return tmp_path / "run"


def frame_file(run: Path, k: int = 1) -> Path:
    return run / "particles" / f"particles_{k:05d}.vtu"


def error(fn, *args, names: Path | str) -> str:
    with pytest.raises(ResultsError) as info:
        fn(*args)
    msg = str(info.value)
    assert len(msg.splitlines()) == 1, msg
    assert str(names) in msg, f"message does not name {names}: {msg}"
    return msg


def test_good_series_reads(run):
    frames = read_series(run)
    assert [f.time for f in frames] == [0.0, 0.05, 0.1]
    assert all(f.points.shape == (N, 3) for f in frames)
    t, x = front_series_from_run(run)
    assert t.tolist() == [0.0, 0.05, 0.1] and np.all(np.isfinite(x))
    assert issubclass(ResultsError, ValueError)


@pytest.mark.parametrize("keep", [0.5, 0.9, 0.99])
def test_truncated_vtu(run, keep, capfd):
    f = frame_file(run)
    data = f.read_bytes()
    f.write_bytes(data[: int(len(data) * keep)])
    msg = error(read_frame, f, names=f)
    assert "truncated" in msg
    error(read_series, run, names=f)
    error(front_series_from_run, run, names=f)
    assert "ERR" not in capfd.readouterr().err  # VTK's own error log is silenced


def test_empty_vtu(run):
    f = frame_file(run, 2)
    f.write_bytes(b"")
    assert "empty" in error(read_frame, f, names=f)
    error(read_series, run, names=f)


def test_vtu_not_xml_or_not_vtu(run):
    f = frame_file(run)
    f.write_bytes(b"\x89PNG\r\n\x1a\n garbage")
    error(read_frame, f, names=f)
    f.write_text('<?xml version="1.0"?><VTKFile type="PolyData"><PolyData/></VTKFile>')
    assert "UnstructuredGrid" in error(read_frame, f, names=f)
    f.write_text('<?xml version="1.0"?><VTKFile type="UnstructuredGrid"><UnstructuredGrid/></VTKFile>')
    assert "Piece" in error(read_frame, f, names=f)


@pytest.mark.parametrize("offset, junk", [(0, "!!!!"), (50, "QUFB")])  # bad base64 header, bad zlib
def test_corrupt_vtu_payload(run, capfd, caplog, offset, junk):
    """Complete XML, but the base64/zlib data of an array is damaged."""
    f = frame_file(run)
    text = f.read_text()
    start = text.index('Name="Pressure"')
    body = text.index(">", start) + 1 + offset
    f.write_text(text[:body] + junk + text[body + 4:])
    with caplog.at_level(logging.WARNING):
        msg = error(read_frame, f, names=f)
    assert "corrupt" in msg
    assert "ERR" not in capfd.readouterr().err  # neither VTK's log nor pyvista's logging records
    assert not [r for r in caplog.records if r.levelno >= logging.ERROR]


def test_vtu_point_count_mismatch(run):
    f = frame_file(run)
    f.write_text(f.read_text().replace(f'NumberOfPoints="{N}"', f'NumberOfPoints="{N + 5}"'))
    error(read_frame, f, names=f)


def test_missing_vtu(run):
    f = frame_file(run, 1)
    f.unlink()
    assert "does not exist" in error(read_frame, f, names=f)
    pvd = run / "particles.pvd"
    msg = error(read_pvd, pvd, names=pvd)
    assert "particles_00001.vtu" in msg and "do not exist" in msg
    error(read_series, run, names=pvd)
    error(front_series_from_run, run, names=pvd)


@pytest.mark.parametrize("content", [b"", b"   \n", b"not xml at all", b"<VTKFile type='Collection'>",
                                     b"\xff\xfe\x00garbage", b"{\"json\": true}"])
def test_pvd_not_xml(run, content):
    pvd = run / "particles.pvd"
    pvd.write_bytes(content)
    error(read_pvd, pvd, names=pvd)
    error(series_index, run, names=pvd)
    error(front_series_from_run, run, names=pvd)


def test_pvd_not_a_collection(run):
    pvd = run / "particles.pvd"
    pvd.write_text('<?xml version="1.0"?><VTKFile type="UnstructuredGrid"></VTKFile>')
    assert "Collection" in error(read_pvd, pvd, names=pvd)


def test_pvd_without_dataset(run):
    pvd = run / "particles.pvd"
    pvd.write_text('<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1">\n'
                   "  <Collection>\n  </Collection>\n</VTKFile>\n")
    assert "no DataSet" in error(read_pvd, pvd, names=pvd)
    error(read_series, run, names=pvd)


@pytest.mark.parametrize("attrs", ['timestep="abc" file="particles/particles_00000.vtu"',
                                   'timestep="nan" file="particles/particles_00000.vtu"',
                                   'timestep="0.0"', 'timestep="0.0" file=""'])
def test_pvd_bad_dataset_entry(run, attrs):
    pvd = run / "particles.pvd"
    pvd.write_text(f'<?xml version="1.0"?><VTKFile type="Collection"><Collection><DataSet {attrs}/>'
                   "</Collection></VTKFile>")
    error(read_pvd, pvd, names=pvd)


def test_run_directory_without_pvd(run, tmp_path):
    (run / "particles.pvd").unlink()
    msg = error(read_series, run, names=run)
    assert "particles.pvd" in msg
    error(front_series_from_run, run, names=run)
    missing = tmp_path / "nowhere"
    error(read_series, missing, names=missing)


def test_vtu_without_type_array(tmp_path):
    rng = np.random.default_rng(1)
    w = ParticleSeriesWriter(tmp_path)
    w.write(0.0, rng.random((N, 2)), _arrays(rng))
    f = w.write(0.1, rng.random((N, 2)), _arrays(rng, with_type=False))
    msg = error(front_series_from_run, tmp_path, names=f)
    assert "'Type'" in msg and "Pressure" in msg


def test_vtu_without_fluid(tmp_path):
    rng = np.random.default_rng(2)
    w = ParticleSeriesWriter(tmp_path)
    a = _arrays(rng)
    a["Type"] = np.ones(N, dtype=np.int32)
    f = w.write(0.0, rng.random((N, 2)), a)
    error(front_series_from_run, tmp_path, names=f)


# --------------------------------------------------------------------------------------------------
# parallel frames: a .pvtu listing one .vtu piece per rank
# --------------------------------------------------------------------------------------------------
@pytest.fixture
def prun(tmp_path) -> Path:
    """A good run directory written by 2 (simulated) ranks, three frames."""
    rng = np.random.default_rng(8)
    writers = [ParticleSeriesWriter(tmp_path / "prun", piece=(r, 2)) for r in range(2)]
    for t in (0.0, 0.05, 0.1):
        for w in writers:
            w.write(t, rng.random((N // 2, 2)), _arrays(rng, N // 2))
    return tmp_path / "prun"


def pvtu_file(run: Path, k: int = 1) -> Path:
    return run / "particles" / f"particles_{k:05d}.pvtu"


def piece_file(run: Path, k: int = 1, r: int = 1) -> Path:
    return run / "particles" / f"particles_{k:05d}_p{r:04d}.vtu"


def test_good_parallel_series_reads(prun):
    frames = read_series(prun)
    assert [f.time for f in frames] == [0.0, 0.05, 0.1]
    assert all(f.points.shape == (N, 3) and f.path.suffix == ".pvtu" for f in frames)
    t, x = front_series_from_run(prun)
    assert t.tolist() == [0.0, 0.05, 0.1] and np.all(np.isfinite(x))


def test_missing_piece(prun):
    f, piece = pvtu_file(prun), piece_file(prun)
    piece.unlink()
    msg = error(read_frame, f, names=f)
    assert str(piece) in msg and "does not exist" in msg
    error(read_series, prun, names=piece)
    error(front_series_from_run, prun, names=f)


def test_missing_pvtu(prun):
    f = pvtu_file(prun)
    f.unlink()
    assert "does not exist" in error(read_frame, f, names=f)
    pvd = prun / "particles.pvd"
    assert "particles_00001.pvtu" in error(read_pvd, pvd, names=pvd)
    error(read_series, prun, names=pvd)


@pytest.mark.parametrize("keep", [0.2, 0.6, 0.95])
def test_truncated_pvtu(prun, keep):
    f = pvtu_file(prun)
    data = f.read_bytes()
    f.write_bytes(data[: int(len(data) * keep)])
    assert "truncated" in error(read_frame, f, names=f)
    error(read_series, prun, names=f)
    error(front_series_from_run, prun, names=f)


@pytest.mark.parametrize("content, says", [
    (b"", "empty"),
    (b"\x89PNG\r\n\x1a\n garbage", "XML"),
    (b'<?xml version="1.0"?><VTKFile type="UnstructuredGrid"><UnstructuredGrid/></VTKFile>', "PUnstructuredGrid"),
    (b'<?xml version="1.0"?><VTKFile type="PUnstructuredGrid"><PUnstructuredGrid/></VTKFile>', "no <Piece>"),
    (b'<?xml version="1.0"?><VTKFile type="PUnstructuredGrid"><PUnstructuredGrid><Piece/></PUnstructuredGrid>'
     + b'</VTKFile>', "Source"),
    (b'<?xml version="1.0"?><VTKFile type="PUnstructuredGrid"><PUnstructuredGrid><PPointData>'
     + b'<PDataArray type="Float32" Name="Pressure" NumberOfComponents="x"/></PPointData>'
     + b'<Piece Source="particles_00001_p0000.vtu"/></PUnstructuredGrid></VTKFile>', "components"),
])
def test_corrupt_pvtu(prun, content, says):
    f = pvtu_file(prun)
    f.write_bytes(content)
    assert says in error(read_frame, f, names=f)
    error(read_series, prun, names=f)


def test_corrupt_piece(prun):
    f, piece = pvtu_file(prun), piece_file(prun)
    data = piece.read_bytes()
    piece.write_bytes(data[: len(data) // 2])
    msg = error(read_frame, f, names=f)
    assert str(piece) in msg and "truncated" in msg
    error(read_series, prun, names=piece)


@pytest.mark.parametrize("change", ["drop Density", "float64", "3D velocity"])
def test_piece_arrays_disagree(prun, change):
    """A piece whose arrays are not the ones the .pvtu declares (missing, another type, other
    components), as a rank with other arrays would write."""
    f, piece = pvtu_file(prun), piece_file(prun)
    rng = np.random.default_rng(3)
    a = _arrays(rng, N // 2)
    kw = {}
    if change == "drop Density":
        del a["Density"]
    elif change == "float64":
        kw["float_dtype"] = np.float64
    else:
        a["Velocity"] = rng.random((N // 2, 4))
    write_vtu(piece, rng.random((N // 2, 2)), a, time=0.05, int_dtype=np.int32, **kw)
    msg = error(read_frame, f, names=f)
    assert str(piece) in msg and "disagrees" in msg
    error(read_series, prun, names=f)


def test_piece_of_another_time(prun):
    """A piece left from another frame (an earlier run on more ranks, a frame dropped at a restart)."""
    f, piece = pvtu_file(prun), piece_file(prun)
    piece.write_bytes(piece_file(prun, k=2).read_bytes())
    msg = error(read_frame, f, names=f)
    assert "different times" in msg and str(piece) in msg
    error(read_series, prun, names=f)

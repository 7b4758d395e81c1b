"""Parallel frames: ParticleSeriesWriter(piece=(rank, n)) writes one .vtu piece per rank and rank 0
the .pvtu and the .pvd; the series must read (our reader, VTK) exactly as the serial series of the
same particles does, and a restart may change the number of ranks (see pysphysics/io/vtk_output.py).

The ranks are simulated: one writer per rank in this process, called in turn for each frame.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pytest
from conftest import block_pyvista

from pysphysics.io.vtk_output import (
    ParticleSeriesWriter,
    pad_to_3d,
    read_pvd,
    write_pvtu,
    write_vtu,
)
from pysphysics.post.martin_moyce import front_series_from_run
from pysphysics.post.results import read_frame, read_series

TIMES = [0.0, 0.012345678901234567, 1.0 / 3.0]
NAMES = ("Velocity", "Pressure", "Density", "Mass", "Type", "Id")


def _arrays(rng, n, dim, first_id=0):
    return {
        "Velocity": rng.normal(size=(n, dim)),
        "Pressure": rng.normal(size=n) * 1e4,
        "Density": 1000.0 + rng.normal(size=n),
        "Mass": np.full(n, 0.1),
        "Type": (np.arange(n) % 2).astype(np.int64),
        "Id": np.arange(first_id, first_id + n, dtype=np.int64),
    }


def _rank_data(rng, sizes, dim):
    """[(points, arrays), ...] of each rank: sizes[r] particles (0 allowed), Ids continuing."""
    out, first = [], 0
    for n in sizes:
        out.append((rng.normal(size=(n, dim)), _arrays(rng, n, dim, first)))
        first += n
    return out


def _join(data):
    """What the frame must read as: the ranks' points (padded to 3D) and arrays concatenated."""
    pts = np.concatenate([p for p, _ in data])
    arrays = {k: np.concatenate([a[k] for _, a in data]) for k in NAMES}
    if pts.shape[1] == 2:
        pts, arrays["Velocity"] = pad_to_3d(pts), pad_to_3d(arrays["Velocity"])
    return pts, arrays


def _write_parallel(run_dir, frames, n, order=None, **kw):
    """Write ``frames`` ([(time, per-rank data), ...]) with one writer per simulated rank; returns
    the writers and, per frame, what each rank's write returned."""
    writers = [ParticleSeriesWriter(run_dir, piece=(r, n), **kw) for r in range(n)]
    returned = []
    for t, data in frames:
        got = {}
        for r in (order or range(n)):
            got[r] = writers[r].write(t, *data[r])
        returned.append(got)
    return writers, returned


def _pvd_files(run_dir):
    """The files the .pvd lists ([] if there is none yet)."""
    pvd = run_dir / "particles.pvd"
    return [ds.get("file") for ds in ET.parse(pvd).getroot().iter("DataSet")] if pvd.exists() else []


def _assert_frame(fr, data, float_dtype=np.float32):
    pts, arrays = _join(data)
    assert fr.points.dtype == float_dtype and fr.points.shape == pts.shape
    np.testing.assert_array_equal(fr.points, pts.astype(float_dtype))
    assert sorted(fr.arrays) == sorted(NAMES)
    for k in NAMES:
        a = fr.arrays[k]
        if k in ("Type", "Id"):
            assert a.dtype == np.int32
            np.testing.assert_array_equal(a, arrays[k])
        else:
            assert a.dtype == float_dtype and a.shape == arrays[k].shape
            np.testing.assert_array_equal(a, arrays[k].astype(float_dtype))


@pytest.mark.parametrize("n, dim", [(2, 2), (3, 2), (3, 3)])
def test_parallel_series_reads_as_the_joined_particles(tmp_path, n, dim):
    rng = np.random.default_rng(10 * n + dim)
    # an empty piece in every frame, rank 0's included (its arrays declare the .pvtu's)
    sizes = [[5, 0, 7][:n], [0, 4, 3][:n], [6, 2, 0][:n]]
    frames = [(t, _rank_data(rng, s, dim)) for t, s in zip(TIMES, sizes)]
    # ranks in any order: rank 0 last in one frame, first in the others
    writers, returned = _write_parallel(tmp_path, frames, n, order=list(range(n))[::-1])
    sub = tmp_path / "particles"
    for k, got in enumerate(returned):
        assert got[0] == sub / f"particles_{k:05d}.pvtu"
        for r in range(1, n):
            assert got[r] == sub / f"particles_{k:05d}_p{r:04d}.vtu"
        for r in range(n):
            assert (sub / f"particles_{k:05d}_p{r:04d}.vtu").is_file()
    assert not list(sub.glob(f"*_p{n:04d}.vtu")) and not list(sub.glob("particles_?????.vtu"))
    assert not list(tmp_path.rglob("*.tmp"))
    assert _pvd_files(tmp_path) == [f"particles/particles_{k:05d}.pvtu" for k in range(3)]
    for w in writers:  # every rank knows the series
        assert w.frame == 3 and w.last_time == TIMES[-1]
        assert w.frames == [(t, sub / f"particles_{k:05d}.pvtu") for k, t in enumerate(TIMES)]
    assert [p for _, p in read_pvd(tmp_path / "particles.pvd")] == [p for _, p in writers[0].frames]

    series = read_series(tmp_path)
    assert [fr.time for fr in series] == TIMES
    for fr, (t, data), (_, f) in zip(series, frames, writers[0].frames):
        assert fr.path == f
        _assert_frame(fr, data)
        assert read_frame(f).time == t  # alone: the pieces' TimeValue


def test_parallel_frame_equals_serial_frame(tmp_path):
    """The same particles written on 3 ranks and serially read the same, float64 on disk too."""
    rng = np.random.default_rng(5)
    data = _rank_data(rng, [4, 0, 9], 2)
    _write_parallel(tmp_path / "par", [(0.5, data)], 3, float_dtype=np.float64)
    serial = ParticleSeriesWriter(tmp_path / "ser", float_dtype=np.float64)
    serial.write(0.5, np.concatenate([p for p, _ in data]),
                 {k: np.concatenate([a[k] for _, a in data]) for k in NAMES})
    (par,), (ser,) = read_series(tmp_path / "par"), read_series(tmp_path / "ser")
    assert par.time == ser.time == 0.5 and par.path.suffix == ".pvtu"
    np.testing.assert_array_equal(par.points, ser.points)
    assert par.points.dtype == np.float64 and list(par.arrays) == list(ser.arrays)
    for k in ser.arrays:
        assert par.arrays[k].dtype == ser.arrays[k].dtype
        np.testing.assert_array_equal(par.arrays[k], ser.arrays[k])


def _declarations(el):
    return [(a.get("Name"), a.get("type"), a.get("NumberOfComponents")) for a in el]


@pytest.mark.parametrize("float_dtype", [np.float32, np.float64])
def test_pvtu_declares_what_the_pieces_hold(tmp_path, float_dtype):
    rng = np.random.default_rng(3)
    data = _rank_data(rng, [0, 6], 2)
    for _, a in data:
        a["Flag"] = np.ones(len(a["Id"]), bool)
        a["Column"] = rng.normal(size=(len(a["Id"]), 1))  # (N, 1) is a scalar
    _write_parallel(tmp_path, [(0.25, data)], 2, float_dtype=float_dtype)
    pvtu = ET.parse(tmp_path / "particles" / "particles_00000.pvtu").getroot()
    assert pvtu.get("type") == "PUnstructuredGrid"
    grid = pvtu.find("PUnstructuredGrid")
    assert [p.get("Source") for p in grid.findall("Piece")] == ["particles_00000_p0000.vtu",
                                                              "particles_00000_p0001.vtu"]
    ppd = grid.find("PPointData")
    for r in range(2):
        piece = ET.parse(tmp_path / "particles" / f"particles_00000_p{r:04d}.vtu").getroot()
        pd = piece.find("UnstructuredGrid/Piece/PointData")
        assert _declarations(ppd) == _declarations(pd)
        assert (ppd.get("Scalars"), ppd.get("Vectors")) == (pd.get("Scalars"), pd.get("Vectors")) == \
            ("Pressure", "Velocity")
        assert _declarations(grid.find("PPoints")) == _declarations(piece.find("UnstructuredGrid/Piece/Points"))
        assert piece.find("UnstructuredGrid/FieldData/DataArray").get("Name") == "TimeValue"
    assert {n: (t, c) for n, t, c in _declarations(ppd)}["Velocity"] == (
        "Float64" if float_dtype == np.float64 else "Float32", "3")
    assert grid.find("FieldData/DataArray").get("Name") == "TimeValue"
    # (dtype, ncomponents) specs declare the same as example arrays
    kw = {"two_d": True, "time": 0.25, "float_dtype": float_dtype, "int_dtype": np.int32}
    specs = {"Velocity": (np.float64, 2), "Pressure": (float, 1), "Density": (np.float64, 1),
             "Mass": (np.float64, 1), "Type": (np.int64, 1), "Id": (np.int64, 1), "Flag": (bool, 1),
             "Column": (np.float64, 1)}
    a = write_pvtu(tmp_path / "a.pvtu", ["x_p0000.vtu", "x_p0001.vtu"], data[1][1], **kw)
    b = write_pvtu(tmp_path / "b.pvtu", ["x_p0000.vtu", "x_p0001.vtu"], specs, **kw)
    assert a.read_text() == b.read_text()
    assert a.read_text().replace("x_p", "particles_00000_p") == \
        (tmp_path / "particles" / "particles_00000.pvtu").read_text()


def test_pieces_store_int32(tmp_path):
    """Integers in pieces are int32 whatever their values (rank 0 declares for all ranks); a value
    beyond int32 is an error there, while a serial frame stores it as int64."""
    w = ParticleSeriesWriter(tmp_path / "par", piece=(1, 2))
    ids = np.array([0, 2**40])
    with pytest.raises(ValueError, match="'Id'.*int32"):
        w.write(0.0, np.zeros((2, 2)), {"Id": ids})
    f = ParticleSeriesWriter(tmp_path / "ser").write(0.0, np.zeros((2, 2)), {"Id": ids})
    assert read_frame(f).arrays["Id"].dtype == np.int64
    with pytest.raises(ValueError, match="piece"):
        ParticleSeriesWriter(tmp_path, piece=(2, 2))
    with pytest.raises(ValueError, match="piece"):
        ParticleSeriesWriter(tmp_path, piece=(0, 0))


def test_vtk_reads_the_pvtu_series(tmp_path):
    pv = pytest.importorskip("pyvista")
    rng = np.random.default_rng(4)
    frames = [(t, _rank_data(rng, s, 2)) for t, s in zip(TIMES[:2], [[3, 5], [0, 8]])]
    writers, _ = _write_parallel(tmp_path, frames, 2)
    for (t, data), (_, f) in zip(frames, writers[0].frames):
        mesh = pv.read(str(f))
        pts, arrays = _join(data)
        assert mesh.n_points == mesh.n_cells == len(pts) and np.all(mesh.celltypes == 1)
        np.testing.assert_array_equal(mesh.points, pts.astype(np.float32))
        assert sorted(mesh.point_data.keys()) == sorted(NAMES)
        for k in NAMES:
            np.testing.assert_array_equal(mesh.point_data[k], arrays[k].astype(mesh.point_data[k].dtype))
        assert mesh.point_data["Id"].dtype == np.int32 and mesh.point_data["Velocity"].shape == (len(pts), 3)
        assert mesh.field_data["TimeValue"][0] == t
    reader = pv.PVDReader(str(tmp_path / "particles.pvd"))
    assert list(reader.time_values) == TIMES[:2]
    reader.set_active_time_value(TIMES[1])
    assert reader.read()[0].n_points == 8


def test_empty_pieces_and_reader_without_pyvista(tmp_path, monkeypatch):
    """A frame whose pieces are all empty reads as 0 particles; an empty piece also reads without
    pyvista (meshio cannot read a VTU of 0 points: its declarations give the empty arrays)."""

    rng = np.random.default_rng(6)
    frames = [(0.0, _rank_data(rng, [0, 0], 2)), (0.1, _rank_data(rng, [0, 5], 2))]
    writers, _ = _write_parallel(tmp_path, frames, 2)
    empty = read_frame(writers[0].frames[0][1])
    assert empty.points.shape == (0, 3) and empty.arrays["Velocity"].shape == (0, 3)
    assert empty.arrays["Id"].dtype == np.int32 and empty.time == 0.0
    block_pyvista(monkeypatch)
    series = read_series(tmp_path)
    assert [fr.time for fr in series] == [0.0, 0.1]
    for fr, (_, data) in zip(series, frames):
        _assert_frame(fr, data)
    lone = write_vtu(tmp_path / "lone.vtu", np.zeros((0, 3)), {"Pressure": np.zeros(0)})
    fr = read_frame(lone, time=2.0)
    assert fr.points.shape == (0, 3) and fr.arrays["Pressure"].dtype == np.float32 and fr.time == 2.0


def test_restart_changes_the_number_of_ranks(tmp_path):
    """2 ranks, then serial from a checkpoint (a frame dropped), then 3 ranks: the numbering
    continues after the highest frame kept, whatever wrote it, and the .pvd lists both kinds."""
    rng = np.random.default_rng(8)
    # numbered from 10, so that continuing after the highest number differs from counting entries
    _write_parallel(tmp_path, [(t, _rank_data(rng, [3, 4], 2)) for t in (0.0, 0.1, 0.2)], 2, start_frame=10)
    # serial from the checkpoint at 0.1: frame 12 (a .pvtu) is dropped and its number reused
    w = ParticleSeriesWriter.reopen(tmp_path, restart_time=0.1)
    assert w.frame == 12 and [t for t, _ in w.frames] == [0.0, 0.1]
    serial = _rank_data(rng, [6], 2)
    assert w.write(0.15, *serial[0]) == tmp_path / "particles" / "particles_00012.vtu"
    assert _pvd_files(tmp_path) == ["particles/particles_00010.pvtu", "particles/particles_00011.pvtu",
                                    "particles/particles_00012.vtu"]
    # then 3 ranks, no frame dropped: every rank continues at 13
    writers = [ParticleSeriesWriter.reopen(tmp_path, piece=(r, 3)) for r in range(3)]
    assert [x.frame for x in writers] == [13, 13, 13]
    assert all(x.frames == w.frames for x in writers)
    par = _rank_data(rng, [2, 0, 5], 2)
    for r in (2, 1, 0):
        writers[r].write(0.3, *par[r])
    assert _pvd_files(tmp_path)[2:] == ["particles/particles_00012.vtu", "particles/particles_00013.pvtu"]
    # serially again after the parallel frames, without a restart time: after the highest number
    assert ParticleSeriesWriter.reopen(tmp_path).frame == 14
    # and in parallel from a checkpoint before the serial frame: it is dropped, 12 is reused
    again = ParticleSeriesWriter.reopen(tmp_path, restart_time=0.1, piece=(1, 2))
    assert again.frame == 12 and (again.rank, again.n_pieces) == (1, 2)
    series = read_series(tmp_path)
    assert [fr.time for fr in series] == [0.0, 0.1, 0.15, 0.3]
    assert [len(fr.points) for fr in series] == [7, 7, 6, 7]
    _assert_frame(series[2], serial)
    _assert_frame(series[3], par)


def test_pvd_written_only_when_the_frame_is_complete(tmp_path):
    """index=False: the frame is recorded but the .pvd keeps the previous frames until rank 0's
    write_index (called after all ranks wrote: a barrier in a real run)."""
    rng = np.random.default_rng(9)
    writers = [ParticleSeriesWriter(tmp_path, piece=(r, 2)) for r in range(2)]
    for t in (0.0, 0.1):
        data = _rank_data(rng, [2, 3], 2)
        writers[0].write(t, *data[0], index=False)
        assert _pvd_files(tmp_path) == [f"particles/particles_{k:05d}.pvtu" for k in range(int(t * 10))]
        writers[1].write(t, *data[1], index=False)
        writers[1].write_index()  # no-op off rank 0
        assert len(_pvd_files(tmp_path)) == int(t * 10)
        writers[0].write_index()
        assert len(_pvd_files(tmp_path)) == int(t * 10) + 1
    assert [len(fr.points) for fr in read_series(tmp_path)] == [5, 5]


def test_post_processing_reads_parallel_runs(tmp_path):
    """What the post-processing commands build on (iter_series through the surge front here)."""
    rng = np.random.default_rng(11)
    frames = []
    for t, front in ((0.0, 1.0), (0.1, 1.5)):
        data = _rank_data(rng, [10, 10], 2)
        for pts, a in data:
            pts[:, 0] = rng.uniform(0.0, front, len(pts))
            a["Type"][:] = 0
        frames.append((t, data))
    _write_parallel(tmp_path, frames, 2)
    t, x = front_series_from_run(tmp_path)
    assert t.tolist() == [0.0, 0.1]
    expect = [max(p[:, 0].max() for p, _ in data) for _, data in frames]
    np.testing.assert_allclose(x, expect, rtol=1e-6)

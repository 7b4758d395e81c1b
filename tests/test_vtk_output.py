"""ParticleSeriesWriter: VTU + PVD output for ParaView (see pysphysics/io/vtk_output.py)."""

import re
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from conftest import block_pyvista

from pysphysics.io.vtk_output import ParticleSeriesWriter, read_pvd, write_vtu
from pysphysics.post.results import points_2d, read_frame, read_series, vector_2d

pv = pytest.importorskip("pyvista")

TIMES = [0.0, 0.012345678901234567, 0.1, 1.0 / 3.0]


def _frame(rng, n, dim):
    return (
        rng.normal(size=(n, dim)),
        {
            "Velocity": rng.normal(size=(n, dim)),
            "Pressure": rng.normal(size=n) * 1e4,
            "Density": 1000.0 + rng.normal(size=n),
            "Mass": np.full(n, 0.1),
            "Type": (np.arange(n) % 2).astype(np.int64),
            "Id": rng.permutation(n).astype(np.int64),
        },
    )


def _pvd_entries(pvd):
    root = ET.parse(pvd).getroot()
    assert root.get("type") == "Collection"
    return [(ds.get("timestep"), ds.get("file")) for ds in root.iter("DataSet")]


@pytest.mark.parametrize("dim", [2, 3])
def test_series_roundtrip_pyvista(tmp_path, dim):
    rng = np.random.default_rng(dim)
    n = 257
    w = ParticleSeriesWriter(tmp_path)
    written = []
    for k, t in enumerate(TIMES):
        pts, arr = _frame(rng, n, dim)
        f = w.write(t, pts, arr)
        written.append((pts, arr))
        assert f == tmp_path / "particles" / f"particles_{k:05d}.vtu"
        # the pvd is valid after every write and lists exactly the frames so far, physical times
        entries = _pvd_entries(tmp_path / "particles.pvd")
        assert [float(e[0]) for e in entries] == TIMES[: k + 1]
        assert [e[1] for e in entries] == [f"particles/particles_{i:05d}.vtu" for i in range(k + 1)]
        assert not list(tmp_path.glob("*.tmp")) and not list(tmp_path.glob(".*tmp"))

    reader = pv.PVDReader(str(tmp_path / "particles.pvd"))
    assert np.allclose(reader.time_values, TIMES, rtol=0, atol=0)
    for t, (pts, arr) in zip(TIMES, written):
        reader.set_active_time_value(t)
        mesh = reader.read()[0]
        assert mesh.n_points == n and mesh.n_cells == n
        assert np.all(mesh.celltypes == 1)  # VTK_VERTEX
        if dim == 2:
            expect_pts = np.column_stack([pts[:, 0], np.zeros(n), pts[:, 1]])
            v = arr["Velocity"]
            expect_v = np.column_stack([v[:, 0], np.zeros(n), v[:, 1]])
        else:
            expect_pts, expect_v = pts, arr["Velocity"]
        assert mesh.points.dtype == np.float32
        np.testing.assert_allclose(mesh.points, expect_pts, rtol=1e-6, atol=1e-6)
        vel = mesh.point_data["Velocity"]
        assert vel.shape == (n, 3) and vel.dtype == np.float32
        np.testing.assert_allclose(vel, expect_v, rtol=1e-6, atol=1e-6)
        if dim == 2:
            assert np.all(vel[:, 1] == 0) and np.all(mesh.points[:, 1] == 0)
        for name in ("Pressure", "Density", "Mass"):
            a = mesh.point_data[name]
            assert a.shape == (n,) and a.dtype == np.float32
            np.testing.assert_allclose(a, arr[name], rtol=1e-6)
        for name in ("Type", "Id"):
            a = mesh.point_data[name]
            assert a.dtype == np.int32
            np.testing.assert_array_equal(a, arr[name])
        assert mesh.field_data["TimeValue"][0] == t


def test_vtu_is_binary_and_zlib_compressed(tmp_path):
    rng = np.random.default_rng(0)
    pts, arr = _frame(rng, 1000, 2)
    f = ParticleSeriesWriter(tmp_path).write(0.5, pts, arr)
    text = f.read_text()
    header = text[: text.index("<UnstructuredGrid>")]
    assert 'compressor="vtkZLibDataCompressor"' in header
    root = ET.fromstring(text)
    arrays = list(root.iter("DataArray"))
    assert len(arrays) >= 10
    assert all(a.get("format") == "binary" for a in arrays)
    assert 'format="ascii"' not in text
    # compressed: far smaller than the raw float32/int32 payload would be in base64
    raw = 1000 * (3 * 4 + 3 * 4 + 4 * 5) + 1000 * (4 + 4 + 1)
    assert len(text) < 1.33 * raw
    # a constant array (400 kB raw as float32) compresses to almost nothing
    n = 100000
    g0 = write_vtu(tmp_path / "c0.vtu", np.zeros((n, 2)), {})
    g1 = write_vtu(tmp_path / "c1.vtu", np.zeros((n, 2)), {"Mass": np.ones(n)})
    assert g1.stat().st_size - g0.stat().st_size < 4000


def test_results_reader_and_2d_helpers(tmp_path):
    rng = np.random.default_rng(1)
    w = ParticleSeriesWriter(tmp_path, name="fluid")
    pts, arr = _frame(rng, 50, 2)
    w.write(0.25, pts, arr)
    w.write(0.5, pts + 1.0, arr)
    frames = read_series(tmp_path, name="fluid")
    assert [fr.time for fr in frames] == [0.25, 0.5]
    np.testing.assert_allclose(points_2d(frames[1]), pts + 1.0, rtol=1e-6)
    np.testing.assert_allclose(vector_2d(frames[0]), arr["Velocity"], rtol=1e-6)
    assert frames[0].arrays["Type"].dtype == np.int32
    # same result via the pvd path, and the TimeValue of a lone vtu
    assert [fr.time for fr in read_series(tmp_path / "fluid.pvd")] == [0.25, 0.5]
    assert read_frame(frames[1].path).time == 0.5
    pts3, arr3 = _frame(rng, 10, 3)
    with pytest.raises(ValueError, match="2D"):
        points_2d(read_frame(write_vtu(tmp_path / "x.vtu", pts3, arr3)))


def test_results_reader_without_pyvista(tmp_path, monkeypatch):

    rng = np.random.default_rng(2)
    pts, arr = _frame(rng, 30, 2)
    ParticleSeriesWriter(tmp_path).write(0.125, pts, arr)
    block_pyvista(monkeypatch)
    (fr,) = read_series(tmp_path)
    assert fr.time == 0.125
    np.testing.assert_allclose(points_2d(fr), pts, rtol=1e-6)
    np.testing.assert_array_equal(fr.arrays["Id"], arr["Id"])


def test_restart_reopen(tmp_path):
    rng = np.random.default_rng(3)
    w = ParticleSeriesWriter(tmp_path)
    for t in (0.0, 0.1, 0.2, 0.3):
        w.write(t, *_frame(rng, 20, 2))
    # restart from a checkpoint at t = 0.2: frame at 0.3 is dropped, numbering continues at 3
    w2 = ParticleSeriesWriter.reopen(tmp_path, restart_time=0.2)
    assert w2.frame == 3 and [t for t, _ in w2.frames] == [0.0, 0.1, 0.2]
    f = w2.write(0.25, *_frame(rng, 20, 2))
    assert f.name == "particles_00003.vtu"
    entries = read_pvd(tmp_path / "particles.pvd")
    assert [t for t, _ in entries] == [0.0, 0.1, 0.2, 0.25]
    assert all(p.exists() for _, p in entries)
    assert np.allclose(pv.PVDReader(str(tmp_path / "particles.pvd")).time_values, [0.0, 0.1, 0.2, 0.25])
    # reopen without a restart time appends after everything; explicit existing= works the same
    w3 = ParticleSeriesWriter.reopen(tmp_path)
    assert w3.frame == 4
    w4 = ParticleSeriesWriter(tmp_path, start_frame=4, existing=[(t, p) for t, p in entries])
    w4.write(0.5, *_frame(rng, 20, 2))
    assert [e[1] for e in _pvd_entries(tmp_path / "particles.pvd")][-2:] == [
        "particles/particles_00003.vtu",
        "particles/particles_00004.vtu",
    ]
    # reopen of a run with no pvd gives a fresh writer
    assert ParticleSeriesWriter.reopen(tmp_path / "new").frame == 0


def test_bad_input(tmp_path):
    w = ParticleSeriesWriter(tmp_path)
    pts = np.zeros((5, 2))
    with pytest.raises(ValueError, match="shape"):
        w.write(0.0, pts, {"Pressure": np.zeros(4)})
    with pytest.raises(ValueError):
        w.write(0.0, np.zeros((5, 4)), {})
    w.write(0.0, pts, {"Pressure": np.zeros(5)})
    with pytest.raises(ValueError, match="reopen"):
        w.write(0.0, pts, {"Pressure": np.zeros(5)})
    assert len(read_pvd(w.pvd_path)) == 1


def test_pvd_time_digits(tmp_path):
    w = ParticleSeriesWriter(tmp_path)
    t = 0.1 + 0.2  # 0.30000000000000004
    w.write(t, np.zeros((3, 2)), {})
    (ts,) = [e[0] for e in _pvd_entries(w.pvd_path)]
    assert float(ts) == t and re.fullmatch(r"[0-9.e+-]+", ts)

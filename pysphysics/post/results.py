"""Read a particle series written by :class:`pysphysics.io.vtk_output.ParticleSeriesWriter`.

The ``.pvd`` index is parsed here with ``xml.etree`` (so the times are exactly the physical times
the writer stored); each ``.vtu`` is read with pyvista/VTK when pyvista is importable (fast C++
reader) and with meshio otherwise (a hard dependency of the package; meshio 5.3 cannot read a
frame with zero particles, so such a frame's empty arrays are made from its XML declarations).

A frame of a parallel run is a ``.pvtu`` listing one ``.vtu`` piece per rank: its XML is parsed
here, each piece read as above, and the points and arrays joined in the order of the pieces, so
that a frame reads the same whatever the number of ranks that wrote it.

Points come back as stored, ``(N, 3)``; for a 2D run the middle (y) column is zero and
:func:`points_2d` / :func:`vector_2d` give back the solver's ``(x, z)`` layout.

Nothing read is trusted: a missing, empty, truncated or corrupt ``.vtu``, ``.pvtu`` or ``.pvd``,
a ``.pvd`` that lists no frames or names missing files, a ``.pvtu`` naming a missing piece or
whose pieces' arrays or times disagree with it or each other, and a run directory without a
``.pvd`` all raise
:class:`ResultsError` (a ``ValueError``) with one sentence naming the file and what is wrong.
"""

from __future__ import annotations

import logging
import os
import warnings
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterator

import numpy as np

from pysphysics.io.vtk_output import ResultsError, read_pvd, read_xml_root

__all__ = ["ResultsError", "Frame", "read_frame", "iter_series", "read_series", "series_index", "points_2d",
           "vector_2d", "require_arrays", "FRAME_COMPONENTS"]

#: Components of the point arrays of a particle frame (ParticleSeriesWriter), for require_arrays.
FRAME_COMPONENTS = {"Velocity": 3, "Pressure": 1, "Density": 1, "Mass": 1, "Type": 1, "Id": 1}


@dataclass
class Frame:
    """One output time: ``time`` (s), ``points`` (N, 3) as stored, point ``arrays`` by name."""

    time: float
    points: np.ndarray
    arrays: dict[str, np.ndarray] = field(default_factory=dict)
    path: Path | None = None

    def __getitem__(self, name: str) -> np.ndarray:
        return self.arrays[name]


def _check_vtu_file(path: Path) -> int:
    """Check that ``path`` is a complete VTK XML UnstructuredGrid file; return its number of points."""
    return _check_vtu_root(path)[0]


def _check_vtu_root(path: Path):
    """:func:`_check_vtu_file`'s checks; returns (number of points, the XML root)."""
    try:
        size = path.stat().st_size
    except FileNotFoundError:
        raise ResultsError(f"VTU file '{path}' does not exist.") from None
    except OSError as exc:
        raise ResultsError(f"VTU file '{path}' cannot be read: {exc.strerror or exc}.") from None
    if path.is_dir():
        raise ResultsError(f"VTU file '{path}' is a directory, not a file.")
    if size == 0:
        raise ResultsError(f"VTU file '{path}' is empty (0 bytes).")
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        root = _raw_appended_header(path)
        if root is None:
            raise ResultsError(f"VTU file '{path}' is truncated or corrupt: it is not complete XML "
                               f"({exc}).") from None
    except OSError as exc:
        raise ResultsError(f"VTU file '{path}' cannot be read: {exc.strerror or exc}.") from None
    if root.tag != "VTKFile" or root.get("type") != "UnstructuredGrid":
        raise ResultsError(f"VTU file '{path}' is not a VTK UnstructuredGrid file (its root element is "
                           f"<{root.tag[:40]}> of type {root.get('type')!r:.40}).")
    pieces = root.findall("./UnstructuredGrid/Piece")
    if not pieces:
        raise ResultsError(f"VTU file '{path}' is corrupt: it has no <Piece> of particles.")
    try:
        n = sum(int(p.get("NumberOfPoints", "")) for p in pieces)
    except ValueError:
        raise ResultsError(f"VTU file '{path}' is corrupt: a <Piece> has no valid NumberOfPoints.") from None
    if n < 0:
        raise ResultsError(f"VTU file '{path}' is corrupt: it has a negative NumberOfPoints.")
    return n, root


_RAW = b'<AppendedData encoding="raw"'


def _raw_appended_header(path: Path):
    """The XML header of a complete VTK file whose data follow as raw binary (``<AppendedData
    encoding="raw">``, ParaView's default when it saves a file), which is not XML and so fails to
    parse although the file is valid; None for any other file. pysphysics writes inline base64,
    XML throughout. Complete: the file ends with ``</AppendedData></VTKFile>`` (a file cut in its
    data does not; VTK's reader then reports what is missing)."""
    try:
        with open(path, "rb") as f:
            head = f.read(1 << 20)  # the header precedes the data; 1 MiB holds any header
            f.seek(max(0, path.stat().st_size - 64))
            tail = b"".join(f.read().split())
    except OSError:
        return None
    at = head.find(_RAW)
    if at < 0 or not tail.endswith(b"</AppendedData></VTKFile>"):
        return None
    try:
        return ET.fromstring(head[:at] + b"</VTKFile>")
    except ET.ParseError:
        return None


def require_arrays(frame: Frame, names) -> None:
    """Raise :class:`ResultsError` naming the frame's file unless it has every point array in
    ``names`` in the layout of a pysphysics particle frame (:data:`FRAME_COMPONENTS`). A valid VTK
    file written by another program passes the reader but lacks them: it is not a particle frame."""
    missing = [n for n in names if n not in frame.arrays]
    if missing:
        have = ", ".join(sorted(frame.arrays)) or "none"
        raise ResultsError(f"{_kind(frame.path)} file '{frame.path}' is not a pysphysics particle frame: it has no "
                           f"{', '.join(repr(n) for n in missing)} point array"
                           f"{'s' * (len(missing) > 1)} (its point arrays: {have}).")
    for n in names:
        a = np.asarray(frame.arrays[n])
        comps = 1 if a.ndim == 1 else int(np.prod(a.shape[1:]))
        want = FRAME_COMPONENTS.get(n, comps)
        if comps != want:
            raise ResultsError(f"{_kind(frame.path)} file '{frame.path}' is not a pysphysics particle frame: its "
                               f"point array {n!r} has {comps} components, a particle frame's has "
                               f"{want}.")


def _kind(path) -> str:
    """"PVTU" for a parallel frame, "VTU" otherwise: the word the messages name a frame file by."""
    return "PVTU" if path is not None and Path(path).suffix.lower() == ".pvtu" else "VTU"


def _first_line(text: str) -> str:
    lines = [ln.strip() for ln in str(text).splitlines() if ln.strip() and not ln.startswith("ERROR: In")]
    return (lines[0] if lines else str(text).strip())[:200]


def _drop_pyvista_records(record: logging.LogRecord) -> bool:
    """Root-logger filter used while reading: pyvista logs VTK's read errors there; they are
    turned into a ResultsError instead."""
    return "pyvista" not in record.pathname


#: numpy dtypes of the VTK XML type names (DataArray / PDataArray ``type``)
_VTK_DTYPES = {name: np.dtype(code) for name, code in (
    ("Int8", "i1"), ("UInt8", "u1"), ("Int16", "i2"), ("UInt16", "u2"), ("Int32", "i4"), ("UInt32", "u4"),
    ("Int64", "i8"), ("UInt64", "u8"), ("Float32", "f4"), ("Float64", "f8"))}


def _empty_vtu(path: Path, root) -> tuple[np.ndarray, dict[str, np.ndarray], None]:
    """The points and point arrays of a VTU of 0 points, from its declarations (meshio cannot read
    one); its TimeValue is not decoded (the series' time stands)."""
    def empty(el, ncomp_default=1):
        dtype = _VTK_DTYPES.get(el.get("type", ""))
        try:
            ncomp = int(el.get("NumberOfComponents", ncomp_default))
        except ValueError:
            ncomp = 0
        if dtype is None or ncomp < 1:
            raise ResultsError(f"VTU file '{path}' is corrupt: its array {el.get('Name')!r:.40} has type "
                               f"{el.get('type')!r:.20} and {el.get('NumberOfComponents')!r:.20} components.")
        return np.zeros((0,) if ncomp == 1 else (0, ncomp), dtype)

    piece = root.find("./UnstructuredGrid/Piece")
    pts_el = piece.find("./Points/DataArray")
    pts = empty(pts_el, 3) if pts_el is not None else np.zeros((0, 3))
    arrays = {el.get("Name"): empty(el) for el in piece.findall("./PointData/DataArray") if el.get("Name")}
    return pts, arrays, None


def _read_vtu(path: Path) -> tuple[np.ndarray, dict[str, np.ndarray], float | None]:
    n, root = _check_vtu_root(path)
    try:
        import pyvista as pv
    except ImportError:  # pragma: no cover - exercised only without pyvista
        pv = None
    try:
        if pv is not None:
            # VTK reports a corrupt payload on its logger, not as an exception: catch and silence it
            root_logger = logging.getLogger()
            root_logger.addFilter(_drop_pyvista_records)
            try:
                with warnings.catch_warnings(), pv.vtk_verbosity("off"), \
                        pv.VtkErrorCatcher(raise_errors=False, send_to_logging=False) as caught:
                    warnings.simplefilter("ignore")
                    mesh = pv.read(str(path))
            finally:
                root_logger.removeFilter(_drop_pyvista_records)
            errors = [e for e in caught.events if getattr(e, "kind", "ERROR") == "ERROR"]
            if errors:
                raise ResultsError(f"VTU file '{path}' is corrupt: VTK reports "
                                   f"\"{_first_line(errors[0].alert if hasattr(errors[0], 'alert') else errors[0])}\".")
            pts = np.array(mesh.points)
            arrays = {k: np.array(mesh.point_data[k]) for k in mesh.point_data.keys()}
            tv = mesh.field_data["TimeValue"] if "TimeValue" in mesh.field_data else None
        elif n == 0:
            pts, arrays, tv = _empty_vtu(path, root)
        else:
            import meshio

            mesh = meshio.read(path)
            pts = np.asarray(mesh.points)
            arrays = {k: np.asarray(v) for k, v in mesh.point_data.items()}
            tv = mesh.field_data["TimeValue"] if "TimeValue" in mesh.field_data else None
    except ResultsError:
        raise
    except Exception as exc:  # any reader failure on a damaged file
        raise ResultsError(f"VTU file '{path}' is corrupt: the reader failed with "
                           f"{type(exc).__name__}: {_first_line(exc)}.") from None
    if pts.ndim != 2 or pts.shape != (n, 3):
        raise ResultsError(f"VTU file '{path}' is corrupt: it declares {n} points but {pts.shape[0] if pts.ndim else 0} "
                           f"could be read.")
    for name, a in arrays.items():
        if a.shape[:1] != (n,):
            raise ResultsError(f"VTU file '{path}' is corrupt: point array {name!r} has {a.shape[0] if a.ndim else 0} "
                               f"values for {n} points.")
    t = None
    if tv is not None:
        tv = np.asarray(tv).ravel()
        if tv.size and np.isfinite(tv[0]):
            t = float(tv[0])
    return pts, arrays, t


def _pvtu_root(path: Path):
    """The XML root of ``path``, checked to be a VTK PUnstructuredGrid file with pieces."""
    what = f"PVTU file '{path}'"
    root = read_xml_root(path, what, "is truncated or corrupt: it is not complete XML ({}).")
    if root.tag != "VTKFile" or root.get("type") != "PUnstructuredGrid" or root.find("PUnstructuredGrid") is None:
        raise ResultsError(f"{what} is not a VTK PUnstructuredGrid file (its root element is "
                           f"<{root.tag[:40]}> of type {root.get('type')!r:.40}).")
    return root.find("PUnstructuredGrid")


def _declared(path: Path, el) -> tuple[np.dtype, int]:
    """(dtype, number of components) a PDataArray of ``path`` declares."""
    dtype = _VTK_DTYPES.get(el.get("type", ""))
    try:
        ncomp = int(el.get("NumberOfComponents", "1"))
    except ValueError:
        ncomp = 0
    if dtype is None or ncomp < 1:
        raise ResultsError(f"PVTU file '{path}' is corrupt: it declares the array {el.get('Name')!r:.40} with "
                           f"type {el.get('type')!r:.20} and {el.get('NumberOfComponents')!r:.20} components.")
    return dtype, ncomp


def _components(a: np.ndarray) -> int:
    return 1 if a.ndim == 1 else int(np.prod(a.shape[1:]))


def _read_pvtu(path: Path) -> tuple[np.ndarray, dict[str, np.ndarray], float | None]:
    """Points, arrays and time of a ``.pvtu``: its pieces joined in their order. The arrays are
    those its PPointData declares (as VTK's reader does); each piece must hold them with the
    declared type and components, and pieces that carry a TimeValue must agree on it (a piece
    left from an earlier run with another number of ranks or a dropped frame does not)."""
    grid = _pvtu_root(path)
    sources = [el.get("Source") for el in grid.findall("Piece")]
    if not sources:
        raise ResultsError(f"PVTU file '{path}' is corrupt: it lists no <Piece>.")
    bad = next((i for i, src in enumerate(sources) if not src), None)
    if bad is not None:
        raise ResultsError(f"PVTU file '{path}' is corrupt: its <Piece> {bad} names no Source file.")
    declared = {}
    for el in grid.findall("./PPointData/PDataArray"):
        if not el.get("Name"):
            raise ResultsError(f"PVTU file '{path}' is corrupt: its PPointData declares an array without a Name.")
        declared[el.get("Name")] = _declared(path, el)
    pts_el = grid.find("./PPoints/PDataArray")
    pts_dtype = _declared(path, pts_el)[0] if pts_el is not None else None

    points, arrays, times = [], {name: [] for name in declared}, []
    for i, src in enumerate(sources):
        f = Path(src) if Path(src).is_absolute() else path.parent / src
        where = f"PVTU file '{path}' piece {i} '{f}'"
        if not f.is_file():
            raise ResultsError(f"{where} does not exist{' (it is a directory)' if f.is_dir() else ''}.")
        try:
            pts, piece_arrays, t = _read_vtu(f)
        except ResultsError as exc:
            raise ResultsError(f"PVTU file '{path}' piece {i}: {exc}") from None
        if pts_dtype is not None and pts.dtype != pts_dtype:
            raise ResultsError(f"{where} disagrees with the PVTU: its points are {pts.dtype}, the PVTU "
                               f"declares {pts_dtype}.")
        for name, (dtype, ncomp) in declared.items():
            a = piece_arrays.get(name)
            if a is None:
                raise ResultsError(f"{where} disagrees with the PVTU: it has no point array {name!r}, which the "
                                   "PVTU declares.")
            if _components(a) != ncomp or a.dtype != dtype:
                raise ResultsError(f"{where} disagrees with the PVTU: its point array {name!r} is {a.dtype} with "
                                   f"{_components(a)} components, the PVTU declares {dtype} with {ncomp}.")
            arrays[name].append(a)
        points.append(pts)
        if t is not None:
            times.append((t, i, f))
    for t, i, f in times[1:]:
        if t != times[0][0]:
            raise ResultsError(f"PVTU file '{path}' joins pieces of different times: piece {times[0][1]} "
                               f"'{times[0][2]}' has TimeValue {times[0][0]!r}, piece {i} '{f}' {t!r} (a piece "
                               "left from an earlier run?).")
    return (np.concatenate(points), {name: np.concatenate(a) for name, a in arrays.items()},
            times[0][0] if times else None)


def read_frame(path: str | os.PathLike, time: float | None = None) -> Frame:
    """Read one ``.vtu``, or a parallel run's ``.pvtu`` (its pieces joined in their order);
    ``time`` defaults to the file's ``TimeValue`` field (a ``.pvtu``: its pieces'; NaN if absent)."""
    path = Path(path)
    pts, arrays, t_file = (_read_pvtu if path.suffix.lower() == ".pvtu" else _read_vtu)(path)
    if time is None:
        time = t_file if t_file is not None else float("nan")
    return Frame(float(time), pts, arrays, path)


def _pvd_of(run_dir_or_pvd: str | os.PathLike, name: str) -> Path:
    p = Path(run_dir_or_pvd)
    if p.is_dir():
        pvd = p / f"{name}.pvd"
        if not pvd.exists():
            found = sorted(q.name for q in p.glob("*.pvd"))
            other = f"; it has {', '.join(found[:5])}" if found else ""
            raise ResultsError(f"run directory '{p}' has no particle series '{pvd.name}' (no frame was "
                               f"written there, or it is not a run directory{other}).")
        return pvd
    if not p.exists():
        raise ResultsError(f"no particle series at '{p}': neither a run directory nor a .pvd file exists there.")
    return p


def series_index(run_dir_or_pvd: str | os.PathLike, name: str = "particles") -> list[tuple[float, Path]]:
    """``[(time, vtu or pvtu path), ...]`` of a run directory (``<dir>/<name>.pvd``) or of a ``.pvd`` file."""
    return read_pvd(_pvd_of(run_dir_or_pvd, name))


def iter_series(run_dir_or_pvd: str | os.PathLike, name: str = "particles") -> Iterator[Frame]:
    """Yield the frames one by one (memory stays at one frame), in ``.pvd`` order."""
    for t, f in series_index(run_dir_or_pvd, name):
        yield read_frame(f, time=t)


def read_series(run_dir_or_pvd: str | os.PathLike, name: str = "particles") -> list[Frame]:
    """All frames of a series as a list (see :func:`iter_series` for large runs)."""
    return list(iter_series(run_dir_or_pvd, name))


def points_2d(frame: Frame, check: bool = True) -> np.ndarray:
    """``(N, 2)`` positions ``(x, z)`` of a 2D run (the writer stored ``(x, 0, z)``).

    With ``check`` a non-zero y column raises ``ValueError`` (the frame is not from a 2D run).
    """
    return _drop_middle(frame.points, "points", check)


def vector_2d(frame: Frame, name: str = "Velocity", check: bool = True) -> np.ndarray:
    """``(N, 2)`` components ``(x, z)`` of a padded 3-component array of a 2D run."""
    return _drop_middle(frame.arrays[name], name, check)


def _drop_middle(a: np.ndarray, what: str, check: bool) -> np.ndarray:
    a = np.asarray(a)
    if a.ndim != 2 or a.shape[1] != 3:
        raise ValueError(f"{what} has shape {a.shape}; expected (N, 3)")
    if check and np.any(a[:, 1] != 0):
        raise ValueError(f"{what} has non-zero y components: not a 2D (x, z) run")
    return a[:, [0, 2]]

"""Particle output for ParaView: one binary, zlib-compressed ``.vtu`` per output time plus a ``.pvd``.

Layout of a run directory written by :class:`ParticleSeriesWriter`::

    <run_dir>/particles.pvd                      collection: physical time -> file
    <run_dir>/particles/particles_00000.vtu      frame 0
    <run_dir>/particles/particles_00001.vtu      frame 1 ...

and of a run on several MPI ranks (``ParticleSeriesWriter(..., piece=(rank, n_pieces))``), where
each rank writes its own particles and the ``.pvtu`` lists the pieces of a frame::

    <run_dir>/particles.pvd                      collection: physical time -> .pvtu (rank 0 writes it)
    <run_dir>/particles/particles_00000.pvtu     frame 0: the list of its pieces (rank 0)
    <run_dir>/particles/particles_00000_p0000.vtu  frame 0, rank 0's particles
    <run_dir>/particles/particles_00000_p0001.vtu  frame 0, rank 1's particles ...

Why this format (see ``shared/DESIGN.md``, "Output for ParaView"):

* The ``.pvd`` ``timestep`` attribute is the *physical* time (SPHysics wrote the frame index, so
  ParaView's time axis and any time-dependent filter were wrong). Times are written with ``repr`` so
  they round-trip exactly.
* The ``.pvd`` is rewritten atomically (temporary file in the same directory + ``os.replace``) after
  every frame, and each ``.vtu`` is likewise written to a temporary name first, so a run killed at
  any moment leaves a viewable series that only lists complete files.
* Particles move, so every frame carries its own points (meshio's XDMF time series shares one
  geometry over all steps and does not fit). One ``VTK_VERTEX`` cell per particle makes ParaView
  render the points without a filter (a bare point cloud with no cells is invisible in "Surface").
* The vertical is the **last** coordinate in this code. A 2D point ``(x, z)`` is written as
  ``(x, 0, z)``: the zero is inserted in the *middle*, so ParaView shows the x–z plane upright
  (gravity along -Z). Two-component vector arrays of a 2D run are padded the same way,
  ``(vx, vz) -> (vx, 0, vz)``.
* Floating-point data are stored as float32 by default (half the disk, ample for viewing; the
  solver keeps float64), integers as int32 (int64 only if the values do not fit), booleans as uint8.
* A parallel frame is a VTK ``PUnstructuredGrid`` (``.pvtu``): ParaView's reader joins its pieces
  into one dataset, so it shows what a serial run's ``.vtu`` shows. Its ``PPointData`` declares
  exactly the arrays, types and components the pieces hold (the same conversion code chooses
  both), and the pieces store integers as int32 whatever their values, so that no rank's choice
  can differ from the one rank 0 declared.
* The XML is written directly (VTK XML format version 1.0, inline base64 "binary" data, zlib
  compressed in 32 KiB blocks, ``header_type="UInt64"``): the layout ParaView's own writer uses,
  readable by VTK/pyvista and meshio, with no dependency beyond numpy and the standard library.
  Each ``.vtu`` also carries a ``TimeValue`` field array, so a single file opened alone in ParaView
  still knows its time.

Reference for the file format: "VTK File Formats", VTK User's Guide (Kitware), section on XML
formats (``UnstructuredGrid``, ``PUnstructuredGrid``, ``Collection``) and the ``vtkZLibDataCompressor`` block header.
"""

from __future__ import annotations

import base64
import math
import os
import re
import xml.etree.ElementTree as ET
import zlib
from pathlib import Path
from typing import Iterable, Mapping, Sequence
from xml.sax.saxutils import quoteattr

import numpy as np

from .files import atomic_write_text

__all__ = ["ParticleSeriesWriter", "ResultsError", "read_pvd", "write_vtu", "write_pvtu", "pad_to_3d"]


class ResultsError(ValueError):
    """A result file or run directory is missing, empty, truncated or corrupt; the message names it.

    Defined here, with the writer and the PVD reader, so that the post-processing readers
    (:mod:`pysphysics.post.results`) import it from below."""

VTK_VERTEX = 1
_PIECE_INT = np.dtype("<i4")  # the integers of a parallel frame's pieces, whatever their values
_BLOCK_SIZE = 32768  # uncompressed bytes per zlib block (VTK's default)

_VTK_TYPE_NAMES = {
    np.dtype("<f4"): "Float32",
    np.dtype("<f8"): "Float64",
    np.dtype("<i4"): "Int32",
    np.dtype("<i8"): "Int64",
    np.dtype("<u1"): "UInt8",
}


# --------------------------------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------------------------------
def pad_to_3d(values: np.ndarray) -> np.ndarray:
    """Return an ``(N, 3)`` copy of ``(N, 2)`` data ``(x, z)`` as ``(x, 0, z)``; ``(N, 3)`` unchanged.

    The zero goes in the middle because the vertical is the last coordinate in pysphysics: a 2D run
    lives in the x–z plane, and ParaView must show it upright with gravity along -Z.
    """
    values = np.asarray(values)
    if values.ndim != 2 or values.shape[1] not in (2, 3):
        raise ValueError(f"expected an (N, 2) or (N, 3) array, got shape {values.shape}")
    if values.shape[1] == 3:
        return values
    out = np.zeros((values.shape[0], 3), dtype=values.dtype)
    out[:, 0] = values[:, 0]
    out[:, 2] = values[:, 1]
    return out


def _disk_array(values: np.ndarray, float_dtype: np.dtype, int_dtype=None) -> np.ndarray:
    """Convert to the little-endian dtype stored on disk (floats -> float_dtype, ints -> int32, or
    int64 if the values do not fit; ``int_dtype`` given: ints -> that, an error if they do not fit)."""
    values = np.asarray(values)
    kind = values.dtype.kind
    if kind == "b":
        return np.ascontiguousarray(values, dtype="<u1")
    if kind in "iu" and int_dtype is not None:
        int_dtype = np.dtype(int_dtype).newbyteorder("<")
        info = np.iinfo(int_dtype)
        if values.size and (values.min() < info.min or values.max() > info.max):
            raise ValueError(f"integer array does not fit in {int_dtype.name}")
        return np.ascontiguousarray(values, dtype=int_dtype)
    if kind in "iu":
        if values.size == 0 or (
            values.min() >= np.iinfo(np.int32).min and values.max() <= np.iinfo(np.int32).max
        ):
            return np.ascontiguousarray(values, dtype="<i4")
        if values.max() > np.iinfo(np.int64).max:
            raise ValueError("integer array does not fit in int64")
        return np.ascontiguousarray(values, dtype="<i8")
    if kind == "f":
        return np.ascontiguousarray(values, dtype=float_dtype)
    raise TypeError(f"unsupported array dtype {values.dtype} (use float, int or bool)")


def _encode_zlib(values: np.ndarray, level: int) -> str:
    """Inline "binary" payload of a compressed VTK XML DataArray (UInt64 header).

    Header = [number of blocks, uncompressed block size, uncompressed size of the last block,
    compressed size of each block], base64-encoded on its own, followed by the base64 of the
    concatenated compressed blocks (this is what vtkXMLWriter produces and vtkXMLReader expects).
    """
    raw = values.tobytes()
    n = len(raw)
    blocks = [zlib.compress(raw[i : i + _BLOCK_SIZE], level) for i in range(0, n, _BLOCK_SIZE)]
    last = n - (len(blocks) - 1) * _BLOCK_SIZE if blocks else 0
    header = np.array([len(blocks), _BLOCK_SIZE, last] + [len(b) for b in blocks], dtype="<u8")
    return (
        base64.b64encode(header.tobytes()).decode("ascii")
        + base64.b64encode(b"".join(blocks)).decode("ascii")
    )


def _data_array(name: str | None, values: np.ndarray, level: int, indent: str, tuples: bool = False) -> str:
    ncomp = 1 if values.ndim == 1 else values.shape[1]
    attrs = f'type="{_VTK_TYPE_NAMES[values.dtype]}"'
    if name is not None:
        attrs += f" Name={quoteattr(name)}"
    if ncomp != 1:
        attrs += f' NumberOfComponents="{ncomp}"'
    if tuples:
        attrs += f' NumberOfTuples="{values.shape[0]}"'
    attrs += ' format="binary"'
    return f"{indent}<DataArray {attrs}>{_encode_zlib(values, level)}</DataArray>\n"


# --------------------------------------------------------------------------------------------------
# single file
# --------------------------------------------------------------------------------------------------

def field_data_block(time: float | None, level: int, indent: str) -> list[str]:
    """``<FieldData>`` with the frame's physical time as ``TimeValue`` (none when time is None)."""
    if time is None:
        return []
    return [f"{indent}<FieldData>\n",
            _data_array("TimeValue", np.array([float(time)], dtype="<f8"), level, indent + "  ", True),
            f"{indent}</FieldData>\n"]


def _point_array(name: str, values, n: int | None, two_d: bool, float_dtype, int_dtype=None) -> np.ndarray:
    """The array as stored on disk: (n,) scalar or (n, D) vector ((n, 2) padded to 3 components in
    2D, (n, 1) flattened), in its disk dtype. ``n`` None: any length (a declaration's example)."""
    v = np.asarray(values)
    if v.ndim not in (1, 2) or (n is not None and v.shape[0] != n):
        raise ValueError(f"array {name!r} has shape {v.shape}; expected ({n},) or ({n}, D)")
    if v.ndim == 2 and v.shape[1] == 1:
        v = v[:, 0]
    if two_d and v.ndim == 2 and v.shape[1] == 2:
        v = pad_to_3d(v)
    try:
        return _disk_array(v, float_dtype, int_dtype)
    except ValueError as exc:
        raise ValueError(f"array {name!r}: {exc}") from None


def _active_attributes(disk_arrays: Mapping[str, np.ndarray]) -> str:
    """`` Scalars=... Vectors=...``: the first float scalar and the first 3-vector are the active
    ones (what ParaView colours by and glyphs with at first)."""
    scalars = next((k for k, v in disk_arrays.items() if v.ndim == 1 and v.dtype.kind == "f"), None)
    vectors = next((k for k, v in disk_arrays.items() if v.ndim == 2 and v.shape[1] == 3), None)
    active = ""
    if scalars is not None:
        active += f" Scalars={quoteattr(scalars)}"
    if vectors is not None:
        active += f" Vectors={quoteattr(vectors)}"
    return active


def point_data_block(arrays, n: int, two_d: bool, float_dtype, level: int, indent: str,
                     int_dtype=None) -> list[str]:
    """``<PointData>`` of n points: (n,) scalars, (n, D) vectors ((n, 2) padded to 3 components in
    2D, (n, 1) flattened); the first float scalar and the first vector are the active ones.
    ``int_dtype``: see :func:`_disk_array`."""
    disk = {name: _point_array(name, values, n, two_d, float_dtype, int_dtype)
            for name, values in (arrays or {}).items()}
    body = [_data_array(name, v, level, indent + "  ") for name, v in disk.items()]
    return [f"{indent}<PointData{_active_attributes(disk)}>\n", *body, f"{indent}</PointData>\n"]


def _disk_float_dtype(float_dtype) -> np.dtype:
    float_dtype = np.dtype(float_dtype).newbyteorder("<")
    if float_dtype not in (np.dtype("<f4"), np.dtype("<f8")):
        raise ValueError("float_dtype must be float32 or float64")
    return float_dtype


def write_vtu(
    path: str | os.PathLike,
    points: np.ndarray,
    arrays: Mapping[str, np.ndarray] | None = None,
    *,
    time: float | None = None,
    float_dtype=np.float32,
    compression_level: int = 6,
    int_dtype=None,
) -> Path:
    """Write one particle frame as a binary, zlib-compressed VTK ``.vtu`` (atomically).

    ``points`` is ``(N, 2)`` — ``(x, z)``, written as ``(x, 0, z)`` — or ``(N, 3)``; N may be 0 (a
    rank without particles writes an empty piece). ``arrays`` maps names to ``(N,)`` or ``(N, D)``
    point arrays; in a 2D run ``(N, 2)`` arrays are padded to ``(N, 3)`` like the points. ``time``
    (if given) is stored as the ``TimeValue`` field array. Integer arrays are stored as int32, or
    int64 if their values need it; ``int_dtype`` fixes the type instead (the pieces of a parallel
    frame: all must match the ``.pvtu``), and values that do not fit are a ``ValueError``.
    """
    path = Path(path)
    float_dtype = _disk_float_dtype(float_dtype)
    pts = np.asarray(points)
    if pts.ndim != 2 or pts.shape[1] not in (2, 3):
        raise ValueError(f"points must have shape (N, 2) or (N, 3), got {pts.shape}")
    if pts.dtype.kind not in "fiu":
        raise TypeError(f"points must be numeric, got dtype {pts.dtype}")
    two_d = pts.shape[1] == 2
    n = pts.shape[0]
    pts3 = _disk_array(pad_to_3d(pts).astype(np.float64, copy=False), float_dtype)

    level = int(compression_level)
    lines = [
        '<?xml version="1.0"?>\n',
        '<VTKFile type="UnstructuredGrid" version="1.0" byte_order="LittleEndian" '
        'header_type="UInt64" compressor="vtkZLibDataCompressor">\n',
        "  <UnstructuredGrid>\n",
    ]
    lines += field_data_block(time, level, "    ")
    lines.append(f'    <Piece NumberOfPoints="{n}" NumberOfCells="{n}">\n')
    lines += point_data_block(arrays, n, two_d, float_dtype, level, "      ", int_dtype)

    lines.append("      <Points>\n")
    lines.append(_data_array("Points", pts3, level, "        "))
    lines.append("      </Points>\n")

    idx_dtype = "<i4" if n < np.iinfo(np.int32).max else "<i8"
    lines.append("      <Cells>\n")
    lines.append(_data_array("connectivity", np.arange(n, dtype=idx_dtype), level, "        "))
    lines.append(_data_array("offsets", np.arange(1, n + 1, dtype=idx_dtype), level, "        "))
    lines.append(_data_array("types", np.full(n, VTK_VERTEX, dtype="<u1"), level, "        "))
    lines.append("      </Cells>\n")
    lines.append("    </Piece>\n  </UnstructuredGrid>\n</VTKFile>\n")
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, "".join(lines))
    return path


def _declared_array(name: str, spec, two_d: bool, float_dtype, int_dtype) -> np.ndarray:
    """An empty array of what :func:`write_vtu` stores for ``spec``: an example array (any number
    of points) or ``(dtype, ncomponents)``, converted by the same code as the pieces' arrays."""
    if isinstance(spec, tuple) and len(spec) == 2 and isinstance(spec[1], (int, np.integer)):
        try:
            dtype = np.dtype(spec[0])
        except TypeError:
            dtype = None
        if dtype is not None:
            ncomp = int(spec[1])
            if ncomp < 1:
                raise ValueError(f"array {name!r}: NumberOfComponents must be >= 1, got {ncomp}")
            spec = np.zeros((0,) if ncomp == 1 else (0, ncomp), dtype=dtype)
    return _point_array(name, spec, None, two_d, float_dtype, int_dtype)


def write_pvtu(
    path: str | os.PathLike,
    pieces: Sequence[str],
    arrays: Mapping[str, object] | None = None,
    *,
    two_d: bool,
    time: float | None = None,
    float_dtype=np.float32,
    int_dtype=None,
    compression_level: int = 6,
) -> Path:
    """Write the ``.pvtu`` (VTK ``PUnstructuredGrid``) that joins the ``.vtu`` pieces of one frame
    (atomically); the pieces themselves are written by :func:`write_vtu`, one per rank.

    ``pieces``: the pieces' file names, relative to the folder of ``path`` (as VTK resolves them),
    in the order the points are to be joined. ``arrays``: the point arrays of every piece, by name,
    each an example array (a rank's own ``(N,)`` / ``(N, D)`` array, any N, 0 included) or
    ``(dtype, ncomponents)`` with ncomponents as passed to :func:`write_vtu` (2 in a 2D run
    becomes 3). The declarations (types, ``NumberOfComponents``, active scalars and vectors) are
    what :func:`write_vtu` writes for those arrays with the same ``two_d`` (points ``(N, 2)``),
    ``float_dtype`` and ``int_dtype`` — pass the pieces' ``int_dtype``: without it an example's
    integers are declared as its values need, a spec's as int32. ``time`` is stored as the
    ``TimeValue`` field array, as in a ``.vtu`` (VTK's reader takes the time of a ``.pvtu`` opened
    alone from it; in a series the ``.pvd``'s timestep is the time).
    """
    path = Path(path)
    float_dtype = _disk_float_dtype(float_dtype)
    pieces = [str(p) for p in pieces]
    if not pieces:
        raise ValueError("a .pvtu needs at least one piece")
    level = int(compression_level)
    disk = {name: _declared_array(name, spec, bool(two_d), float_dtype, int_dtype)
            for name, spec in (arrays or {}).items()}
    lines = [
        '<?xml version="1.0"?>\n',
        '<VTKFile type="PUnstructuredGrid" version="1.0" byte_order="LittleEndian" '
        'header_type="UInt64" compressor="vtkZLibDataCompressor">\n',
        '  <PUnstructuredGrid GhostLevel="0">\n',
    ]
    lines += field_data_block(time, level, "    ")
    lines.append(f"    <PPointData{_active_attributes(disk)}>\n")
    for name, v in disk.items():
        ncomp = "" if v.ndim == 1 else f' NumberOfComponents="{v.shape[1]}"'
        lines.append(f'      <PDataArray type="{_VTK_TYPE_NAMES[v.dtype]}" Name={quoteattr(name)}{ncomp}/>\n')
    lines.append("    </PPointData>\n")
    lines.append("    <PPoints>\n")
    lines.append(f'      <PDataArray type="{_VTK_TYPE_NAMES[float_dtype]}" Name="Points" NumberOfComponents="3"/>\n')
    lines.append("    </PPoints>\n")
    lines += [f"    <Piece Source={quoteattr(p)}/>\n" for p in pieces]
    lines.append("  </PUnstructuredGrid>\n</VTKFile>\n")
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, "".join(lines))
    return path


# --------------------------------------------------------------------------------------------------
# PVD collection
# --------------------------------------------------------------------------------------------------
def read_pvd(pvd_path: str | os.PathLike) -> list[tuple[float, Path]]:
    """Return ``[(time, absolute path of the dataset file), ...]`` from a ``.pvd`` collection.

    The dataset files are ``.vtu`` frames, or a parallel run's ``.pvtu`` frames (a ``.pvtu``'s
    pieces are checked by the frame reader, :func:`pysphysics.post.results.read_frame`).

    Entries are returned in file order; relative ``file`` attributes are resolved against the
    directory holding the ``.pvd`` (as ParaView does). The input is not trusted: a missing, empty
    or non-XML file, one that is not a VTK Collection, lists no ``DataSet``, has an entry without a
    finite ``timestep`` or a ``file``, or names files that do not exist raises
    :class:`ResultsError` (a ``ValueError``) naming the ``.pvd``.
    """

    pvd_path = Path(pvd_path)
    out = []
    for t, name in _read_pvd_raw(pvd_path):
        f = Path(name)
        out.append((t, f if f.is_absolute() else pvd_path.parent / f))
    if not out:
        raise ResultsError(f"PVD file '{pvd_path}' lists no DataSet: the series has no frames.")
    missing = [f for _, f in out if not _is_file(f)]
    if missing:
        more = f" and {len(missing) - 1} more" if len(missing) > 1 else ""
        raise ResultsError(f"PVD file '{pvd_path}' names {len(missing)} of its {len(out)} frame files that "
                           f"do not exist: '{missing[0]}'{more}.")
    return out


def _is_file(path: Path) -> bool:
    try:
        return path.is_file()
    except (OSError, ValueError):  # e.g. a name too long for the file system
        return False


def read_xml_root(path: Path, what: str, not_xml: str):
    """The XML root element of ``path``; a :class:`ResultsError` starting with ``what`` when the
    file is missing, unreadable, empty or not XML (``not_xml``: the message's end, ``{}`` the
    parser's words)."""
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise ResultsError(f"{what} does not exist.") from None
    except IsADirectoryError:
        raise ResultsError(f"{what} is a directory, not a file.") from None
    except OSError as exc:
        raise ResultsError(f"{what} cannot be read: {exc.strerror or exc}.") from None
    if not data.strip():
        raise ResultsError(f"{what} is empty.")
    try:
        return ET.fromstring(data)
    except ET.ParseError as exc:
        raise ResultsError(f"{what} " + not_xml.format(exc)) from None


def _read_pvd_raw(pvd_path: Path) -> list[tuple[float, str]]:
    """``[(timestep, file attribute), ...]`` of a ``.pvd``; raises ResultsError (a ValueError)
    if the file is missing, empty, not XML or not a well-formed VTK Collection."""

    what = f"PVD file '{pvd_path}'"
    root = read_xml_root(pvd_path, what, "is not valid XML ({}); it may be truncated or not a .pvd.")
    if root.tag != "VTKFile" or root.get("type") != "Collection":
        raise ResultsError(f"{what} is not a VTK Collection (.pvd) file (its root element is "
                           f"<{root.tag[:40]}> of type {root.get('type')!r:.40}).")
    out = []
    for i, ds in enumerate(root.iter("DataSet")):
        ts, name = ds.get("timestep", "0"), ds.get("file")
        try:
            t = float(ts)
        except ValueError:
            t = math.nan
        if not math.isfinite(t):
            raise ResultsError(f"{what} is corrupt: DataSet {i} has timestep {ts!r:.40}, not a finite number.")
        if not name:
            raise ResultsError(f"{what} is corrupt: DataSet {i} (timestep {t!r}) names no file.")
        out.append((t, name))
    return out


def _pvd_text(entries: Sequence[tuple[float, str]]) -> str:
    lines = [
        '<?xml version="1.0"?>\n',
        '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">\n',
        "  <Collection>\n",
    ]
    for t, f in entries:
        lines.append(f'    <DataSet timestep="{t!r}" group="" part="0" file={quoteattr(f)}/>\n')
    lines.append("  </Collection>\n</VTKFile>\n")
    return "".join(lines)


class ParticleSeriesWriter:
    """Write a particle time series for ParaView: ``<run_dir>/<name>.pvd`` + ``particles/*.vtu``.

    >>> w = ParticleSeriesWriter("runs/dambreak")                       # doctest: +SKIP
    >>> w.write(0.0, pos, {"Velocity": vel, "Pressure": p, "Density": rho,
    ...                    "Mass": m, "Type": kind, "Id": pid})       # doctest: +SKIP

    Every :meth:`write` stores frame ``<run_dir>/particles/<name>_NNNNN.vtu`` (``NNNNN`` = frame
    counter, starting at ``start_frame``) and then atomically rewrites the ``.pvd`` listing all
    frames so far, with ``timestep`` = physical time and paths relative to ``run_dir``. Times must
    increase strictly from frame to frame.

    Restarting a series: :meth:`reopen` reads an existing ``.pvd``, keeps the frames up to the
    restart time and continues the numbering after them; or pass ``start_frame`` and ``existing``
    (``[(time, file), ...]``, files absolute or relative to ``run_dir``) yourself. A fresh writer
    (no ``existing``) starts a new series: its first write replaces any old ``.pvd`` of that name
    (old ``.vtu`` files are overwritten frame by frame, never deleted).

    Parameters: ``float_dtype`` (float32 default, or float64) is the on-disk float precision;
    ``compression_level`` is the zlib level (1 fastest … 9 smallest).

    A run on several MPI ranks gives every rank its writer with ``piece=(rank, n_pieces)`` (the
    same ``run_dir``, name, start and ``existing`` on all): each :meth:`write` then stores the
    rank's particles as ``<subdir>/<name>_NNNNN_pRRRR.vtu`` (``RRRR`` = rank), rank 0 also the
    frame ``<subdir>/<name>_NNNNN.pvtu`` listing the n_pieces pieces, and only rank 0 writes the
    ``.pvd``, whose entries then name the ``.pvtu`` files. Every rank keeps the same list of
    frames (:attr:`frames`, :attr:`last_time`). ``piece=(0, 1)`` or None: the serial files.
    The pieces store integers as int32 (a larger value is a ``ValueError``), so that the types
    rank 0 declares hold for every rank's piece.
    """

    def __init__(
        self,
        run_dir: str | os.PathLike,
        name: str = "particles",
        *,
        start_frame: int = 0,
        existing: Iterable[tuple[float, str | os.PathLike]] = (),
        subdir: str = "particles",
        float_dtype=np.float32,
        compression_level: int = 6,
        piece: tuple[int, int] | None = None,
    ):
        if not re.fullmatch(r"[A-Za-z0-9_.\-]+", name):
            raise ValueError(f"series name {name!r} must be a plain file-name stem")
        rank, n_pieces = (0, 1) if piece is None else (int(piece[0]), int(piece[1]))
        if n_pieces < 1 or not 0 <= rank < n_pieces:
            raise ValueError(f"piece must be (rank, n_pieces) with 0 <= rank < n_pieces, got {piece!r}")
        self.rank, self.n_pieces = rank, n_pieces
        self.run_dir = Path(run_dir)
        self.name = name
        self.subdir = subdir
        self.float_dtype = np.dtype(float_dtype)
        self.compression_level = int(compression_level)
        self.frame = int(start_frame)
        if self.frame < 0:
            raise ValueError("start_frame must be >= 0")
        self._entries: list[tuple[float, str]] = []
        for t, f in existing:
            self._entries.append((float(t), self._relative(Path(f))))
        times = [t for t, _ in self._entries]
        if any(b <= a for a, b in zip(times, times[1:])):
            raise ValueError("existing frames must have strictly increasing times")
        (self.run_dir / self.subdir).mkdir(parents=True, exist_ok=True)

    # -- restart ---------------------------------------------------------------------------------
    @classmethod
    def reopen(
        cls,
        run_dir: str | os.PathLike,
        name: str = "particles",
        *,
        restart_time: float | None = None,
        **kwargs,
    ) -> "ParticleSeriesWriter":
        """Continue the series in ``<run_dir>/<name>.pvd`` (a fresh writer if there is none).

        Frames with time greater than ``restart_time`` (e.g. written after the checkpoint the run
        restarts from) are dropped from the collection; numbering resumes after the highest frame
        number kept, so new frames overwrite the dropped files. The frames kept may be ``.vtu`` or
        ``.pvtu`` (a run restarted on another number of ranks, serial included: pass ``piece``
        among ``kwargs``). On several ranks, every rank must reopen before rank 0 writes.
        """
        run_dir = Path(run_dir)
        pvd = run_dir / f"{name}.pvd"
        if not pvd.exists():
            return cls(run_dir, name, **kwargs)
        entries = _read_pvd_raw(pvd)  # files as written: relative to run_dir (or absolute)
        if restart_time is not None:
            entries = [(t, f) for t, f in entries if t <= restart_time]
        pat = re.compile(re.escape(name) + r"_(\d+)\.p?vtu$")
        numbers = [int(m.group(1)) for _, f in entries if (m := pat.search(f))]
        start = max(numbers) + 1 if numbers else len(entries)
        return cls(run_dir, name, start_frame=start, existing=entries, **kwargs)

    # -- properties ------------------------------------------------------------------------------
    @property
    def pvd_path(self) -> Path:
        return self.run_dir / f"{self.name}.pvd"

    @property
    def frames(self) -> list[tuple[float, Path]]:
        """``[(time, absolute path), ...]`` of the frames listed in the collection."""
        return [(t, self.run_dir / f) for t, f in self._entries]

    @property
    def last_time(self) -> float | None:
        return self._entries[-1][0] if self._entries else None

    def _relative(self, f: Path) -> str:
        """Path string for the .pvd: relative to run_dir when possible (relative input = as is)."""
        if f.is_absolute():
            for base in (self.run_dir.absolute(), self.run_dir.resolve()):
                try:
                    return f.relative_to(base).as_posix()
                except ValueError:
                    pass
        return f.as_posix()

    # -- writing ---------------------------------------------------------------------------------
    def write(self, time: float, points: np.ndarray, arrays: Mapping[str, np.ndarray], *,
              index: bool = True) -> Path:
        """Write one frame at physical ``time`` (s) and rewrite the ``.pvd``; return the ``.vtu`` path.

        ``points``: ``(N, 2)`` (x, z) or ``(N, 3)``; ``arrays``: name -> ``(N,)`` or ``(N, D)``.
        The solver passes ``Velocity``, ``Pressure``, ``Density``, ``Mass``, ``Type``, ``Id``.

        With ``piece`` (n_pieces > 1): this rank's piece (N may be 0), and on rank 0 the ``.pvtu``
        (declaring rank 0's arrays: every rank passes the same names and components) and the
        ``.pvd``; returns the ``.pvtu`` on rank 0, the piece on the others. Rank 0 does not wait for
        the other ranks' pieces: to keep "the ``.pvd`` lists only complete frames" across a kill,
        call with ``index=False``, wait for all ranks (a barrier), then :meth:`write_index` on rank 0.
        """
        time = float(time)
        if not math.isfinite(time):
            raise ValueError(f"time must be finite, got {time}")
        if self._entries and time <= self._entries[-1][0]:
            raise ValueError(
                f"time {time!r} is not after the last frame's time {self._entries[-1][0]!r}; "
                "to restart a series use ParticleSeriesWriter.reopen(run_dir, restart_time=...)"
            )
        stem = f"{self.name}_{self.frame:05d}"
        if self.n_pieces == 1:
            rel = f"{self.subdir}/{stem}.vtu"
            path = write_vtu(
                self.run_dir / rel,
                points,
                arrays,
                time=time,
                float_dtype=self.float_dtype,
                compression_level=self.compression_level,
            )
        else:
            rel = f"{self.subdir}/{stem}.pvtu"
            pieces = [f"{stem}_p{r:04d}.vtu" for r in range(self.n_pieces)]
            path = write_vtu(
                self.run_dir / self.subdir / pieces[self.rank],
                points,
                arrays,
                time=time,
                float_dtype=self.float_dtype,
                compression_level=self.compression_level,
                int_dtype=_PIECE_INT,
            )
            if self.rank == 0:
                path = write_pvtu(
                    self.run_dir / rel,
                    pieces,
                    arrays,
                    two_d=np.shape(points)[1] == 2,
                    time=time,
                    float_dtype=self.float_dtype,
                    int_dtype=_PIECE_INT,
                    compression_level=self.compression_level,
                )
        self._entries.append((time, rel))
        self.frame += 1
        if index:
            self.write_index()
        return path

    def write_index(self) -> None:
        """Rewrite the ``.pvd`` listing every frame written so far (rank 0 only; no-op elsewhere)."""
        if self.rank == 0:
            atomic_write_text(self.pvd_path, _pvd_text(self._entries))

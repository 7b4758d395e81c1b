"""VTK XML writers for post-processed data: PolyData (``.vtp``), ImageData (``.vti``),
StructuredGrid (``.vts``) and a ``.pvd`` collection that grows frame by frame.

Same conventions as the particle writer :mod:`pysphysics.io.vtk_output`, whose encoding helpers
are reused (binary, zlib-compressed inline data, ``header_type="UInt64"``, atomic writes):

* the vertical is the last coordinate; 2D points ``(x, z)`` and 2-component vectors are written
  as ``(x, 0, z)``, so ParaView shows the x–z plane upright;
* every file carries its physical time as the ``TimeValue`` field array (ParaView reads it when a
  file is opened alone), and the ``.pvd`` lists physical times, rewritten after each frame so an
  interrupted post-processing run leaves a readable series;
* floats are stored as float64 by default here: post-processed data are small, and surface
  positions or integrated values should not be rounded to 7 digits.

Reference: "VTK File Formats", VTK User's Guide (Kitware), XML formats (``PolyData``,
``ImageData``, ``StructuredGrid``, ``Collection``).
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from pysphysics.io.files import atomic_write_text
from pysphysics.io.vtk_output import (
    _data_array,
    _disk_array,
    _pvd_text,
    field_data_block,
    pad_to_3d,
    point_data_block,
)

__all__ = ["write_vtp", "write_vti", "write_vts", "PVDSeries"]

_HEADER = ('<?xml version="1.0"?>\n<VTKFile type="{kind}" version="1.0" byte_order="LittleEndian" '
           'header_type="UInt64" compressor="vtkZLibDataCompressor">\n')


def _points3(points: np.ndarray) -> np.ndarray:
    """(m, 2) -> (m, 3) padded (x, 0, z); (m, 3) unchanged; (0, d) allowed."""
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] not in (2, 3):
        raise ValueError(f"points must have shape (m, 2) or (m, 3), got {pts.shape}")
    return pad_to_3d(pts)


def _cells(tag: str, cells: Sequence[np.ndarray], level: int, indent: str) -> list[str]:
    """``<Verts>``/``<Lines>``/``<Polys>`` block: connectivity + offsets (int64)."""
    if not cells:
        return []
    conn = np.concatenate([np.asarray(c, dtype="<i8").ravel() for c in cells])
    offsets = np.cumsum([np.asarray(c).size for c in cells]).astype("<i8")
    return [f"{indent}<{tag}>\n",
            _data_array("connectivity", np.ascontiguousarray(conn, dtype="<i8"), level, indent + "  "),
            _data_array("offsets", offsets, level, indent + "  "),
            f"{indent}</{tag}>\n"]


def _float_dtype(float_dtype) -> np.dtype:
    dt = np.dtype(float_dtype).newbyteorder("<")
    if dt not in (np.dtype("<f4"), np.dtype("<f8")):
        raise ValueError("float_dtype must be float32 or float64")
    return dt


def write_vtp(path: str | os.PathLike, points: np.ndarray,
              arrays: Mapping[str, np.ndarray] | None = None, *, verts: bool = False,
              lines: Sequence[np.ndarray] = (), polys: Sequence[np.ndarray] = (),
              time: float | None = None, float_dtype=np.float64, compression_level: int = 6) -> Path:
    """Write a ``.vtp`` PolyData file atomically.

    ``points`` (m, 2) (x, z) or (m, 3); ``arrays`` name -> (m,) or (m, D) point arrays. Cells:
    ``verts`` = one vertex cell per point (probes: visible in ParaView without a filter);
    ``lines`` = polylines, each an array of point indices; ``polys`` = polygons (e.g. triangles).
    ``time`` is stored as the ``TimeValue`` field array.
    """
    path = Path(path)
    fdt = _float_dtype(float_dtype)
    raw = np.asarray(points)
    pts = _points3(raw)
    m = pts.shape[0]
    level = int(compression_level)
    vert_cells = [np.arange(m)] if verts and m else []
    # one vertex cell per point, written as a single connectivity/offset pair of arrays
    vert_block = []
    if vert_cells:
        vert_block = [
            "      <Verts>\n",
            _data_array("connectivity", np.arange(m, dtype="<i8"), level, "        "),
            _data_array("offsets", np.arange(1, m + 1, dtype="<i8"), level, "        "),
            "      </Verts>\n",
        ]
    lines = [np.asarray(c) for c in lines if np.asarray(c).size]
    polys = [np.asarray(c) for c in polys if np.asarray(c).size]
    out = [_HEADER.format(kind="PolyData"), "  <PolyData>\n"]
    out += field_data_block(time, level, "    ")
    out.append(f'    <Piece NumberOfPoints="{m}" NumberOfVerts="{m if vert_cells else 0}" '
               f'NumberOfLines="{len(lines)}" NumberOfStrips="0" NumberOfPolys="{len(polys)}">\n')
    out += point_data_block(arrays, m, raw.shape[1] == 2, fdt, level, "      ")
    out += ["      <Points>\n", _data_array("Points", _disk_array(pts, fdt), level, "        "),
            "      </Points>\n"]
    out += vert_block
    out += _cells("Lines", lines, level, "      ")
    out += _cells("Polys", polys, level, "      ")
    out.append("    </Piece>\n  </PolyData>\n</VTKFile>\n")
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, "".join(out))
    return path


def _extent(shape3) -> str:
    return " ".join(f"0 {n - 1}" for n in shape3)


def write_vti(path: str | os.PathLike, origin, spacing, shape,
              arrays: Mapping[str, np.ndarray] | None = None, *, time: float | None = None,
              float_dtype=np.float64, compression_level: int = 6) -> Path:
    """Write a regular grid as ``.vti`` ImageData atomically.

    ``origin`` and ``spacing`` have 3 entries (2D grids: ``(x0, 0, z0)``, ``(dx, 1, dz)``),
    ``shape`` = ``(nx, ny, nz)`` points (``ny = 1`` for an x–z grid). Arrays are (m,) or (m, D),
    m = nx ny nz, in VTK order: x fastest, then y, then z. 2-component arrays are padded to
    (vx, 0, vz) when ``ny == 1``.
    """
    path = Path(path)
    fdt = _float_dtype(float_dtype)
    shape3 = tuple(int(n) for n in shape)
    if len(shape3) != 3 or min(shape3) < 1:
        raise ValueError(f"shape must be 3 positive counts (nx, ny, nz), got {shape}")
    o = [float(v) for v in origin]
    s = [float(v) for v in spacing]
    if len(o) != 3 or len(s) != 3 or not all(math.isfinite(v) for v in o + s) or min(s) <= 0:
        raise ValueError("origin and spacing need 3 finite entries, spacing positive")
    m = int(np.prod(shape3))
    level = int(compression_level)
    ext = _extent(shape3)
    out = [_HEADER.format(kind="ImageData"),
           f'  <ImageData WholeExtent="{ext}" Origin="{o[0]!r} {o[1]!r} {o[2]!r}" '
           f'Spacing="{s[0]!r} {s[1]!r} {s[2]!r}">\n']
    out += field_data_block(time, level, "    ")
    out.append(f'    <Piece Extent="{ext}">\n')
    out += point_data_block(arrays, m, shape3[1] == 1, fdt, level, "      ")
    out.append("      <CellData>\n      </CellData>\n")
    out.append("    </Piece>\n  </ImageData>\n</VTKFile>\n")
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, "".join(out))
    return path


def write_vts(path: str | os.PathLike, points: np.ndarray, shape,
              arrays: Mapping[str, np.ndarray] | None = None, *, time: float | None = None,
              float_dtype=np.float64, compression_level: int = 6) -> Path:
    """Write a curvilinear (here: oblique planar) grid as ``.vts`` StructuredGrid atomically.

    ``points`` (m, 3) in VTK order (first index fastest) for ``shape`` = (n1, n2, n3) points.
    Used for planes whose edges are not along the coordinate axes (ImageData cannot hold them).
    """
    path = Path(path)
    fdt = _float_dtype(float_dtype)
    shape3 = tuple(int(n) for n in shape)
    pts = _points3(points)
    m = int(np.prod(shape3))
    if pts.shape[0] != m:
        raise ValueError(f"{pts.shape[0]} points for a grid of {shape3} = {m} points")
    level = int(compression_level)
    ext = _extent(shape3)
    out = [_HEADER.format(kind="StructuredGrid"), f'  <StructuredGrid WholeExtent="{ext}">\n']
    out += field_data_block(time, level, "    ")
    out.append(f'    <Piece Extent="{ext}">\n')
    out += point_data_block(arrays, m, False, fdt, level, "      ")
    out += ["      <Points>\n", _data_array("Points", _disk_array(pts, fdt), level, "        "),
            "      </Points>\n"]
    out.append("    </Piece>\n  </StructuredGrid>\n</VTKFile>\n")
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, "".join(out))
    return path


class PVDSeries:
    """A ``.pvd`` collection rewritten (atomically) after every :meth:`add`.

    ``timestep`` = physical time; files are stored relative to the ``.pvd``'s folder. Times must
    increase strictly (they come from a particle series, which guarantees it).
    """

    def __init__(self, pvd_path: str | os.PathLike):
        self.path = Path(pvd_path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.entries: list[tuple[float, str]] = []

    def add(self, time: float, file: str | os.PathLike) -> None:
        time = float(time)
        if self.entries and time <= self.entries[-1][0]:
            raise ValueError(f"time {time!r} is not after the last entry's {self.entries[-1][0]!r}")
        rel = Path(os.path.relpath(Path(file).absolute(), self.path.parent.absolute()))
        self.entries.append((time, rel.as_posix()))
        atomic_write_text(self.path, _pvd_text(self.entries))

"""Read a particle series written by :class:`pysphysics.io.vtk_output.ParticleSeriesWriter`.

The ``.pvd`` index is parsed here with ``xml.etree`` (so the times are exactly the physical times
the writer stored); each ``.vtu`` is read with pyvista/VTK when pyvista is importable (fast C++
reader) and with meshio otherwise (a hard dependency of the package; meshio 5.3 cannot read a
frame with zero particles, VTK can).

Points come back as stored, ``(N, 3)``; for a 2D run the middle (y) column is zero and
:func:`points_2d` / :func:`vector_2d` give back the solver's ``(x, z)`` layout.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterator

import numpy as np

from pysphysics.io.vtk_output import read_pvd

__all__ = ["Frame", "read_frame", "iter_series", "read_series", "series_index", "points_2d", "vector_2d"]


@dataclass
class Frame:
    """One output time: ``time`` (s), ``points`` (N, 3) as stored, point ``arrays`` by name."""

    time: float
    points: np.ndarray
    arrays: dict[str, np.ndarray] = field(default_factory=dict)
    path: Path | None = None

    def __getitem__(self, name: str) -> np.ndarray:
        return self.arrays[name]


def _read_vtu(path: Path) -> tuple[np.ndarray, dict[str, np.ndarray], float | None]:
    try:
        import pyvista as pv
    except ImportError:  # pragma: no cover - exercised only without pyvista
        pv = None
    if pv is not None:
        mesh = pv.read(str(path))
        pts = np.array(mesh.points)
        arrays = {k: np.array(mesh.point_data[k]) for k in mesh.point_data.keys()}
        t = mesh.field_data["TimeValue"][0] if "TimeValue" in mesh.field_data else None
    else:
        import meshio

        mesh = meshio.read(path)
        pts = np.asarray(mesh.points)
        arrays = {k: np.asarray(v) for k, v in mesh.point_data.items()}
        t = mesh.field_data["TimeValue"].ravel()[0] if "TimeValue" in mesh.field_data else None
    return pts, arrays, (None if t is None else float(t))


def read_frame(path: str | os.PathLike, time: float | None = None) -> Frame:
    """Read one ``.vtu``; ``time`` defaults to its ``TimeValue`` field (NaN if absent)."""
    path = Path(path)
    pts, arrays, t_file = _read_vtu(path)
    if time is None:
        time = t_file if t_file is not None else float("nan")
    return Frame(float(time), pts, arrays, path)


def _pvd_of(run_dir_or_pvd: str | os.PathLike, name: str) -> Path:
    p = Path(run_dir_or_pvd)
    if p.is_dir():
        p = p / f"{name}.pvd"
    if not p.exists():
        raise FileNotFoundError(f"no particle series at {p}")
    return p


def series_index(run_dir_or_pvd: str | os.PathLike, name: str = "particles") -> list[tuple[float, Path]]:
    """``[(time, vtu path), ...]`` of a run directory (``<dir>/<name>.pvd``) or of a ``.pvd`` file."""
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

"""Gauges and probes sampled during a run, written as CSV with units in the header.

- ``gauges/surface.csv``: free-surface height z (m) on vertical lines at the given x (and y in
  3D), from an SPH interpolation of the fluid (the 0.5 level of the kernel-summed fluid fraction,
  or by default of the open-space fraction that also counts the walls near the line as solid,
  :meth:`pysphysics.interpolation.Interpolator.surface_elevation`), not from the highest particle.
- ``gauges/probes.csv``: velocity components (m/s) and pressure (Pa) at given points, Shepard
  interpolated from the fluid particles (NaN where there is no fluid).

Rows are written when a step ends at or after each multiple of the sampling interval, with the
time of that step; each row is flushed, so a stopped run keeps its record up to the stop, and a
restart drops the rows after the checkpoint before appending.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .files import LineFile

SURFACE_FILE = "surface.csv"
PROBES_FILE = "probes.csv"


def _coord_text(p, axes) -> str:
    """'x=0.5 z=0.1': column names without commas, so any CSV reader splits them right."""
    return " ".join(f"{a}={c:.6g}" for a, c in zip(axes, p))


@dataclass
class GaugeSeries:
    """A gauge file read back: ``time`` (s), ``columns`` name -> array, ``comments`` (header)."""

    time: np.ndarray
    columns: dict
    comments: list

    def __getitem__(self, name):
        return self.columns[name]


def read_gauges(path) -> GaugeSeries:
    """Read a gauge CSV written by :class:`GaugeRecorder` (comment lines start with '#')."""
    path = Path(path)
    comments, rows, header = [], [], None
    with open(path, newline="", encoding="utf-8") as f:
        for line in f:
            if line.startswith("#"):
                comments.append(line[1:].strip())
                continue
            if header is None:
                header = next(csv.reader([line]))
                continue
            if line.strip():
                rows.append([float(v) for v in line.strip().split(",")])
    if header is None:
        raise ValueError(f"{path}: no header row")
    data = np.array(rows, dtype=float).reshape(-1, len(header))
    cols = {name: data[:, k] for k, name in enumerate(header)}
    return GaugeSeries(time=cols[header[0]], columns=dict(list(cols.items())[1:]), comments=comments)


class GaugeRecorder:
    """Observer sampling surface gauges and point probes every ``interval`` seconds."""

    def __init__(self, run_dir: Path, *, kernel: str, h: float, dim: int, interval: float,
                 surface_points, probe_points, z_range, still_level: float, restart_time=None,
                 surface_walls: bool = True):
        self.dir = Path(run_dir) / "gauges"
        self.dir.mkdir(parents=True, exist_ok=True)
        self.kernel, self.h, self.dim = kernel, h, dim
        self.interval = interval
        self.surface_points = np.asarray(surface_points, dtype=float).reshape(dim - 1, -1)
        self.probe_points = np.asarray(probe_points, dtype=float).reshape(dim, -1)
        self.z_range = z_range
        self.surface_walls = surface_walls
        self.files = []
        self._surface = self._probes = None
        line_axes = "xy" if dim == 3 else "x"
        point_axes = "xyz" if dim == 3 else "xz"
        if self.surface_points.shape[1]:
            names = ["time [s]"] + [f"z_surface [m] at {_coord_text(p, line_axes)}"
                                    for p in self.surface_points.T]
            how = ("the 0.5 level of the open-space fraction phi_f / (1 - phi_w) (phi_f, phi_w: "
                   "sum_j (m_j / rho_j) W(x - x_j, h) over the fluid, the wall particles)"
                   if surface_walls else "the 0.5 level of the SPH fluid fraction "
                   "sum_j (m_j / rho_j) W(x - x_j, h) of the fluid particles")
            self._surface = self._open(SURFACE_FILE, names, [
                "free-surface height z (m above z = 0) on vertical lines: " + how,
                f"still-water level z = {still_level:.6g} m; NaN: no water on the line",
                "gauges at " + "; ".join(_coord_text(p, line_axes) for p in self.surface_points.T)],
                restart_time)
        if self.probe_points.shape[1]:
            comps = ["u", "v", "w"] if dim == 3 else ["u", "w"]
            names = ["time [s]"]
            for p in self.probe_points.T:
                names += [f"{c} [m/s] at {_coord_text(p, point_axes)}" for c in comps]
                names.append(f"p [Pa] at {_coord_text(p, point_axes)}")
            self._probes = self._open(PROBES_FILE, names, [
                "velocity (m/s) and pressure (Pa) at points, Shepard-interpolated from the fluid "
                "particles; NaN: no fluid at the point (fluid fraction below the threshold)"],
                restart_time)
        self.next_time = 0.0
        if restart_time is not None:
            self.next_time = (math.floor(restart_time / interval + 1e-9) + 1) * interval

    def _open(self, name, header, comments, restart_time):
        path = self.dir / name
        if restart_time is not None and path.exists():
            keep = []
            for line in path.read_text(encoding="utf-8").splitlines(keepends=True):
                if line.startswith("#") or not line[:1].isdigit() and not line[:1] in "-.":
                    keep.append(line)
                elif float(line.split(",", 1)[0]) <= restart_time + 1e-12:
                    keep.append(line)
            f = LineFile(path)
            f.writelines(keep)
        else:
            f = LineFile(path)
            for c in comments:
                f.write(f"# {c}\n")
            f.write(",".join(header) + "\n")
        self.files.append(f)
        return f

    def sample(self, sim):
        from ..interpolation import Interpolator

        sim.to_host()  # a device backend's state, copied back to the host arrays read here
        p = sim.particles
        nf = p.n_fluid
        pos = p.pos[:, :nf]
        vol = p.mass[:nf] / p.rho[:nf]
        walls = self._walls_near_lines(p) if self.surface_walls and self._surface else None
        interp = Interpolator(pos, vol, self.kernel, self.h, self.dim, walls=walls)
        t = f"{sim.time:.9g}"
        if self._surface is not None:
            z = interp.surface_elevation(self.surface_points[0] if self.dim == 2
                                         else self.surface_points, *self.z_range)
            self._surface.write(t + "," + ",".join(f"{v:.7g}" for v in z) + "\n")
        if self._probes is not None:
            sim.update_pressure()
            sim.to_host()
            fields = np.vstack([p.vel[:, :nf], sim.pressure[None, :nf]])
            vals = np.asarray(interp.interpolate(self.probe_points, fields))  # (dim + 1, m)
            self._probes.write(t + "," + ",".join(f"{v:.7g}" for v in vals.T.ravel()) + "\n")

    def _walls_near_lines(self, p):
        """(positions, volumes) of the wall particles within one support of a surface line,
        horizontally: the only ones the surface search can see."""
        from ..kernels import support_radius

        support = support_radius(self.kernel) * self.h
        wall = p.pos[:, p.n_fluid:]
        near = np.zeros(wall.shape[1], dtype=bool)
        for line in self.surface_points.T:
            near |= np.all(np.abs(wall[:-1] - line[:, None]) < support, axis=0)
        idx = p.n_fluid + np.flatnonzero(near)
        return p.pos[:, idx], p.mass[idx] / p.rho[idx]

    def on_step(self, sim, info):
        if sim.time >= self.next_time - 1e-9 * self.interval:
            self.sample(sim)
            self.next_time = (math.floor(sim.time / self.interval + 1e-9) + 1) * self.interval

    def on_output(self, sim):
        pass

    def close(self):
        for f in self.files:
            f.close()

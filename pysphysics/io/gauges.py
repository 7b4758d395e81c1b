"""Gauges and probes sampled during a run, written as CSV with units in the header.

- ``gauges/surface.csv``: free-surface height z (m) on vertical lines at the given x (and y in
  3D), from an SPH interpolation of the fluid (the 0.5 level of the kernel-summed fluid fraction,
  or by default of the open-space fraction that also counts the walls near the line as solid,
  :meth:`pysphysics.interpolation.Interpolator.surface_elevation`), not from the highest particle.
  With ``surface_reading = "wire"`` the line reads as a wire gauge does: the bed level plus the
  water column along it (:meth:`~pysphysics.interpolation.Interpolator.wire_elevation`), so a thin
  sheet over the gauge adds its thickness, not its height.
- ``gauges/probes.csv``: velocity components (m/s) and pressure (Pa) at given points, Shepard
  interpolated from the fluid particles (NaN where there is no fluid).
- ``gauges/sensors.csv``: wall pressure sensors (Pa): the pressure on a wall face, extrapolated
  from the fluid to points on the face (Adami et al. 2012,
  :meth:`~pysphysics.interpolation.Interpolator.wall_pressure`) and averaged over the sensor's
  area (a disc in 3D, a segment in 2D, of the sensor's diameter); the sum over the fluid is
  divided by the open space in the kernel's reach (air counts at 0), so spray touching the face
  weighs by the space it fills and a dry face reads 0, as a real sensor does. Sampled, not averaged in time, at the interval, as a data logger samples.

Rows are written when a step ends at or after each multiple of the sampling interval, with the
time of that step; each row is flushed, so a stopped run keeps its record up to the stop, and a
restart drops the rows after the checkpoint before appending.
"""

from __future__ import annotations

import csv
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .files import LineFile

SURFACE_FILE = "surface.csv"
PROBES_FILE = "probes.csv"
BODIES_FILE = "bodies.csv"
SENSORS_FILE = "sensors.csv"
AXES = "xyz"


def parse_normals(text: str, dim: int) -> list[tuple[int, float]]:
    """'+x -z' -> [(0, 1.0), (2, -1.0)]: each sensor's face normal (axis, sign), into the fluid.
    2D runs live in the x-z plane: only x and z."""
    out = []
    for word in text.split():
        axis = AXES.index(word[1])
        if dim == 2 and axis == 1:
            raise ValueError(f"{word!r}: a 2D run lies in the x-z plane; its faces' normals are "
                             f"+x, -x, +z or -z")
        out.append((axis, 1.0 if word[0] == "+" else -1.0))
    return out


def sensor_points(centre, normal: tuple[int, float], diameter: float, spacing: float,
                  dim: int) -> np.ndarray:
    """Points (dim, k) that sample a sensor's face: its centre when ``diameter`` is at most
    ``spacing``; else the midpoints of a segment of that length along the face (2D), or the
    centres of the squares of a grid of side <= ``spacing`` that fall in the disc (3D), so the
    mean over them is the face pressure averaged over the sensor's area (midpoint rule)."""
    c = np.asarray(centre, dtype=float).reshape(dim, 1)
    if diameter <= spacing:
        return c
    n = math.ceil(diameter / spacing)
    offsets = ((np.arange(n) + 0.5) / n - 0.5) * diameter
    axis = normal[0]  # in x, y, z
    if dim == 2:  # (x, z) arrays: the tangent of an x-normal face is z, of a z-normal face x
        t = np.zeros((2, 1))
        t[1 if axis == 0 else 0] = 1.0
        return c + t * offsets[None, :]
    tangents = [d for d in range(3) if d != axis]
    u, v = np.meshgrid(offsets, offsets, indexing="ij")
    inside = u ** 2 + v ** 2 <= (0.5 * diameter) ** 2
    pts = np.repeat(c, int(inside.sum()), axis=1)
    pts[tangents[0]] += u[inside]
    pts[tangents[1]] += v[inside]
    return pts


def _coord_text(p, axes) -> str:
    """'x=0.5 z=0.1': column names without commas, so any CSV reader splits them right."""
    return " ".join(f"{a}={c:.6g}" for a, c in zip(axes, p))


def column_coordinate(column: str, axis: str) -> float:
    """The ``axis`` coordinate a column name carries (``p [Pa] at x=0.8245 z=0.021 +x``, as
    :func:`_coord_text` writes it), NaN where it carries none."""
    m = re.search(rf"\b{axis}=([-+0-9.eE]+)", column)
    return float(m.group(1)) if m else float("nan")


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


#: the header line of a moving tank's gauge files
MOVING_TANK_NOTE = ("the gauges move with the tank: their coordinates are the tank's at rest; "
                    "surface heights are along the tank's vertical; velocities are the inertial "
                    "ones, in the tank's axes")


def open_record(path, header, comments, restart_time=None) -> LineFile:
    """A time-series CSV opened for writing: comment lines (``# ...``), then the header. On a
    restart (``restart_time``), an existing file keeps its comments, header and the rows up to
    that time, and the run appends from there (one record of each sample)."""
    path = Path(path)
    if restart_time is not None and path.exists():
        keep = []
        for line in path.read_text(encoding="utf-8").splitlines(keepends=True):
            if line.startswith("#") or not line[:1].isdigit() and not line[:1] in "-.":
                keep.append(line)
            elif float(line.split(",", 1)[0]) <= restart_time + 1e-12:
                keep.append(line)
        f = LineFile(path)
        f.writelines(keep)
        return f
    f = LineFile(path)
    for c in comments:
        f.write(f"# {c}\n")
    f.write(",".join(header) + "\n")
    return f


class PeriodicSampler:
    """An observer that calls ``sample(sim)`` every ``interval`` s of simulated time, from t = 0
    or, on a restart, from the first sampling time after the restart."""

    def start_sampling(self, interval: float, restart_time=None) -> None:
        self.interval = interval
        self.next_time = 0.0
        if restart_time is not None:
            self.next_time = (math.floor(restart_time / interval + 1e-9) + 1) * interval

    def on_step(self, sim, info):
        if sim.time >= self.next_time - 1e-9 * self.interval:
            self.sample(sim)
            self.next_time = (math.floor(sim.time / self.interval + 1e-9) + 1) * self.interval

    def on_output(self, sim):
        pass


class BodyRecorder(PeriodicSampler):
    """Observer writing the floating bodies' motion and loads every ``interval`` s to
    ``gauges/bodies.csv``: per body its centre x, z (m), rotation theta about y (deg, the top
    towards +x), velocity u, w (m/s), rate of turn (deg/s), and the fluid's force Fx, Fz (N per m
    of width) and torque (N m per m). ``bodies``: objects with ``name``, ``position``,
    ``velocity``, ``orientation()``, ``omega``, ``fluid_force`` and ``torque``
    (:class:`pysphysics.bodies.FloatingBody`). The loads are NaN before the first evaluation
    (the initial state's row)."""

    def __init__(self, run_dir, bodies, interval: float, restart_time=None):
        self.bodies = list(bodies)
        self.dim = len(self.bodies[0].position) if self.bodies else 2
        names = ["time [s]"]
        for k in range(len(self.bodies)):
            tag = f"body{k + 1}"
            if self.dim == 2:
                names += [f"{tag} x [m]", f"{tag} z [m]", f"{tag} theta [deg]", f"{tag} u [m/s]",
                          f"{tag} w [m/s]", f"{tag} omega [deg/s]", f"{tag} Fx [N/m]",
                          f"{tag} Fz [N/m]", f"{tag} torque [N m/m]"]
                continue
            names += ([f"{tag} {a} [m]" for a in "xyz"]
                      + [f"{tag} rotation {a} [deg]" for a in "xyz"]
                      + [f"{tag} {a} [m/s]" for a in "uvw"]
                      + [f"{tag} omega {a} [deg/s]" for a in "xyz"]
                      + [f"{tag} F{a} [N]" for a in "xyz"]
                      + [f"{tag} torque {a} [N m]" for a in "xyz"])
        folder = Path(run_dir) / "gauges"
        folder.mkdir(parents=True, exist_ok=True)
        self.file = open_record(folder / BODIES_FILE, names, [
            ("floating bodies: centre of mass, rotation about y (positive: the top towards +x), "
             "velocities, and the fluid's force and torque about the centre (gravity not "
             "included), per m of width" if self.dim == 2 else
             "floating bodies: centre of mass, orientation as a rotation vector (axis times "
             "angle, deg: for small angles the rotations about x, y, z), velocities, angular "
             "velocity, and the fluid's force and torque about the centre (gravity not "
             "included)"),
            "bodies: " + "; ".join(f"body{k + 1} = {b.name}" for k, b in enumerate(self.bodies))],
            restart_time)
        self.start_sampling(interval, restart_time)

    def sample(self, sim):
        row = [f"{sim.time:.9g}"]
        for b in self.bodies:
            torque = np.atleast_1d(b.torque)
            loads = ((*b.fluid_force, *torque) if b.loads_known
                     else (math.nan,) * (b.fluid_force.size + torque.size))
            values = (*b.position, *np.degrees(np.atleast_1d(b.orientation())), *b.velocity,
                      *np.degrees(np.atleast_1d(b.omega)), *loads)
            row += [f"{v:.9g}" for v in values]
        self.file.write(",".join(row) + "\n")

    def close(self):
        self.file.close()


def _in_boxes(axes, lo, hi) -> np.ndarray:
    """Indices of the columns of ``axes`` (d, n) strictly inside any of the boxes
    ``lo[:, k] .. hi[:, k]`` (d, k), in order. One pass over every column for the boxes' common
    box, then each box's own test on the few inside it: 9 sensors over SPHERIC 2's 57 401 walls
    took 34 ms a sample when each point scanned them all, 1.2 ms so (the same selection)."""
    common = np.all((axes > lo.min(axis=1)[:, None]) & (axes < hi.max(axis=1)[:, None]), axis=0)
    inside = np.flatnonzero(common)
    candidates = axes[:, inside]
    near = np.zeros(inside.size, dtype=bool)
    for k in range(lo.shape[1]):
        near |= np.all((candidates > lo[:, k, None]) & (candidates < hi[:, k, None]), axis=0)
    return inside[near]


class _NoRecord:
    """The record of a rank that does not write (parallel runs: rank 0 writes)."""

    def write(self, text):
        pass

    def close(self):
        pass


class GaugeRecorder(PeriodicSampler):
    """Observer sampling surface gauges and point probes every ``interval`` seconds."""

    def __init__(self, run_dir: Path, *, kernel: str, h: float, dim: int, interval: float,
                 surface_points, probe_points, z_range, still_level: float, restart_time=None,
                 surface_walls: bool = True, surface_reading: str = "crossing",
                 sensor_faces=(), sensor_names=(), gravity=None, frame=None, reducer=None):
        self.dir = Path(run_dir) / "gauges"
        self.dir.mkdir(parents=True, exist_ok=True)
        self.kernel, self.h, self.dim = kernel, h, dim
        self.interval = interval
        self.surface_points = np.asarray(surface_points, dtype=float).reshape(dim - 1, -1)
        self.probe_points = np.asarray(probe_points, dtype=float).reshape(dim, -1)
        self.z_range = z_range
        self.surface_walls = surface_walls
        self.wire = surface_reading == "wire"
        #: one (dim, k) array of face points per sensor (see :func:`sensor_points`)
        self.sensor_points = [np.asarray(face, dtype=float) for face in sensor_faces]
        self._sensor_flat = (np.hstack(self.sensor_points) if self.sensor_points
                             else np.zeros((dim, 0)))
        self.gravity = None if gravity is None else np.asarray(gravity, dtype=float)
        #: a moving tank's motion (``TankMotion``): every point is fixed to the tank, given in its
        #: frame at rest, and the particles are read in that frame
        self.frame = frame
        #: a parallel run's (:class:`pysphysics.parallel.gauges.GaugeReducer`): each rank reads
        #: the points of its own slab (its particles and halos cover their kernel support), the
        #: others read 0, and the sum over the ranks is written by rank 0
        self.reducer = reducer
        self.files = []
        self._surface = self._probes = self._sensors = None
        self._wall_index = {}  # _walls_near's selections while the walls stay put
        self._walls_of = -1  # the wall count they were made for
        line_axes = "xy" if dim == 3 else "x"
        point_axes = "xyz" if dim == 3 else "xz"
        if self.surface_points.shape[1]:
            names = ["time [s]"] + [f"z_surface [m] at {_coord_text(p, line_axes)}"
                                    for p in self.surface_points.T]
            fraction = ("the open-space fraction phi_f / (1 - phi_w) (phi_f, phi_w: "
                        "sum_j (m_j / rho_j) W(x - x_j, h) over the fluid, the wall particles)"
                        if surface_walls else "the SPH fluid fraction "
                        "sum_j (m_j / rho_j) W(x - x_j, h) of the fluid particles")
            how = (f"a wire gauge: z = {z_range[0]:.6g} m (the bed) plus the integral of "
                   f"{fraction} along the line" if self.wire else f"the 0.5 level of {fraction}")
            self._surface = self._open(SURFACE_FILE, names, [
                "free-surface height z (m above z = 0) on vertical lines: " + how,
                f"still-water level z = {still_level:.6g} m; " + (
                    "the bed level: no water on the line" if self.wire
                    else "NaN: no water on the line"),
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
        if self.sensor_points:
            names = ["time [s]"] + [f"p [Pa] at {n}" for n in sensor_names]
            self._sensors = self._open(SENSORS_FILE, names, [
                "wall pressure (Pa, gauge) on wall faces: p_w = sum_f V_f W [p_f + rho_f g . "
                "(x_w - x_f)] / max(phi_f, 1 - phi_w) over the fluid (Adami et al. 2012, eq. 27, "
                "over the open space: phi_f, phi_w the fluid's and walls' kernel-summed volume; "
                "air at 0), averaged over each sensor's area; 0 on a dry face",
                "sensors (centre, face normal into the fluid, diameter, face points): "
                + "; ".join(f"{n} ({pts.shape[1]})" for n, pts in
                            zip(sensor_names, self.sensor_points))], restart_time)
        self.start_sampling(interval, restart_time)

    def _open(self, name, header, comments, restart_time):
        if self.frame is not None:
            comments = list(comments) + [MOVING_TANK_NOTE]
        if self.reducer is not None and not self.reducer.root:
            return _NoRecord()
        f = open_record(self.dir / name, header, comments, restart_time)
        self.files.append(f)
        return f

    def sample(self, sim):
        from ..interpolation import Interpolator

        if self.reducer is not None:
            self.reducer.refresh(sim)  # the halos where their owners have them now
        sim.to_host()  # a device backend's state, copied back to the host arrays read here
        p = sim.particles
        nf = p.n_fluid
        pos, wall_pos = p.pos[:, :nf], p.pos[:, nf:]
        if self.frame is not None:  # the particles where the tank at rest has them
            from ..boundaries.motion import MOTION_REF

            pos = self.frame.to_tank(pos, sim.time)
            wall_pos = p.extras[MOTION_REF][:, nf:]
        # only the fluid within one support of a gauge's line or point: every particle that
        # adds to a reading, without sorting the whole fluid at each sample (SPHERIC 2 samples
        # at 1 kHz, about every second step)
        near = self._fluid_near(pos)
        pos = pos[:, near]
        vol = p.mass[:nf][near] / p.rho[:nf][near]
        wall_vol = p.mass[nf:] / p.rho[nf:]
        # the walls near the gauges, found once while the wall block keeps its order: nothing
        # moves them (a paddle, a floating body or a moving tank, whose walls are sorted again
        # at every step even though they are read at rest), in a serial run
        static = (self.reducer is None and getattr(sim, "motions", None) is None
                  and getattr(sim, "bodies", None) is None)
        if not static or self._walls_of != wall_pos.shape[1]:
            self._wall_index = {}
        self._walls_of = wall_pos.shape[1]
        walls = (self._walls_near(wall_pos, wall_vol, self.surface_points, horizontal=True)
                 if self.surface_walls and self._surface else None)
        interp = Interpolator(pos, vol, self.kernel, self.h, self.dim, walls=walls)
        t = f"{sim.time:.9g}"
        if self._surface is not None:
            lines = self.surface_points[0] if self.dim == 2 else self.surface_points
            read = interp.wire_elevation if self.wire else interp.surface_elevation
            z = self._reduce(read(lines, *self.z_range), self.surface_points)
            self._surface.write(t + "," + ",".join(f"{v:.7g}" for v in z) + "\n")
        if self._probes is not None or self._sensors is not None:
            sim.update_pressure()
            sim.to_host()
        if self._sensors is not None:
            flat = self._sensor_flat
            wall = Interpolator(*self._walls_near(wall_pos, wall_vol, flat), self.kernel, self.h,
                                self.dim)
            phi_w = wall.fluid_fraction(flat)
            ends = np.cumsum([pts.shape[1] for pts in self.sensor_points])[:-1]
            if self.frame is None:
                p_face = self._reduce(interp.wall_pressure(
                    flat, sim.pressure[:nf][near], p.rho[:nf][near], self.gravity,
                    wall_fraction=phi_w), flat)
                means = [float(np.mean(part)) for part in np.split(p_face, ends)]
            else:  # g - a_w of each sensor, in the tank's axes
                means = []
                for pts, phi in zip(self.sensor_points, np.split(phi_w, ends)):
                    accel = self.frame.acceleration(pts.mean(axis=1), sim.time)
                    g = self.frame.vector_to_tank(self.gravity - accel, sim.time)
                    means.append(float(np.mean(interp.wall_pressure(
                        pts, sim.pressure[:nf][near], p.rho[:nf][near], g, wall_fraction=phi))))
            self._sensors.write(t + "," + ",".join(f"{v:.7g}" for v in means) + "\n")
        if self._probes is not None:
            vel = p.vel[:, :nf][:, near]
            if self.frame is not None:
                vel = self.frame.vector_to_tank(vel, sim.time)
            fields = np.vstack([vel, sim.pressure[None, :nf][:, near]])
            vals = self._reduce(np.asarray(interp.interpolate(self.probe_points, fields)),
                                self.probe_points)  # (dim + 1, m)
            self._probes.write(t + "," + ",".join(f"{v:.7g}" for v in vals.T.ravel()) + "\n")

    def _reduce(self, values, points):
        """``values`` at ``points`` (last axis: the points) as the owners of the points read
        them (a serial run: as they are)."""
        if self.reducer is None:
            return values
        values = np.where(self.reducer.owns(points), values, 0.0)
        return self.reducer.sum(values)

    def _walls_near(self, wall, volume, points, horizontal=False):
        """(positions, volumes) of the wall particles (``wall`` (dim, nb), ``volume`` (nb,))
        within one support of any of ``points`` (dim, k), or of vertical lines at ``points``
        (dim - 1, k) when ``horizontal`` (the only walls a surface search can see)."""
        key = (id(points), horizontal)  # the recorder's own arrays of lines and points
        idx = self._wall_index.get(key)
        if idx is None:
            support = self._support()
            axes = wall[:-1] if horizontal else wall
            idx = self._wall_index[key] = _in_boxes(axes, points - support, points + support)
        return wall[:, idx], volume[idx]

    def _fluid_near(self, pos) -> np.ndarray:
        """Indices of the fluid particles (``pos`` (dim, n)) within one support, in every
        coordinate, of a surface gauge's line or of a sensor's or probe's point, in order: all
        that add to a reading."""
        support = self._support()
        near = np.zeros(pos.shape[1], dtype=bool)
        if self._surface is not None:
            lines = self.surface_points
            near[_in_boxes(pos[:-1], lines - support, lines + support)] = True
        # a box per sensor around its face points, and one per probe
        boxes = [(pts.min(axis=1), pts.max(axis=1)) for pts in self.sensor_points]
        if self._probes is not None:
            boxes += list(zip(self.probe_points.T, self.probe_points.T))
        if boxes:
            lo = np.stack([b[0] for b in boxes], axis=1) - support
            hi = np.stack([b[1] for b in boxes], axis=1) + support
            near[_in_boxes(pos, lo, hi)] = True
        return np.flatnonzero(near)

    def _support(self) -> float:
        from ..kernels import support_radius

        return support_radius(self.kernel) * self.h

    def close(self):
        for f in self.files:
            f.close()

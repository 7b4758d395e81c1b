"""Boundary particles with prescribed motion: piston and flap wavemakers, a moving (sloshing) tank,
and motion from a file.

Moving particles keep the dynamic-boundary treatment (their density follows the continuity
equation and the equation of state); only their positions and velocities are prescribed, exactly,
at every (sub-)step time the integrator asks for. Each moving particle stores its position at zero
displacement (``motion_ref``) and the index of its motion (``motion_id``, -1 = fixed) in the
particle extras, so the cell sort permutes them with the particles and checkpoints carry them.

Conventions: x is the wave direction (the paddle pushes water towards +x when its displacement is
positive), z the vertical (last coordinate). A flap angle theta > 0 tilts its top towards +x.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..particles import MOTION_ID, MOTION_REF  # noqa: F401 (the moving walls' extras)


def smooth_ramp(t: float, ramp_time: float) -> tuple[float, float]:
    """Start-up factor r(t) = (1 - cos(pi t / T_r)) / 2 for 0 <= t < T_r, 1 after, and dr/dt.

    Multiplying the paddle signal by r makes both its displacement and its velocity start from zero
    (no impulsive start, which would radiate a spurious transient ahead of the waves).
    """
    if ramp_time <= 0 or t >= ramp_time:
        return 1.0, 0.0
    if t <= 0:
        return 0.0, 0.0
    a = math.pi / ramp_time
    return 0.5 * (1.0 - math.cos(a * t)), 0.5 * a * math.sin(a * t)


@dataclass(frozen=True)
class RegularSignal:
    """Paddle signal X(t) = r(t) [A1 sin(w t) + A2 sin(2 w t) + B2 cos(2 w t)] and its rate.

    ``A1`` is half the stroke S/2 (a displacement in m, or an angle in rad for a flap); ``A2`` and
    ``B2`` the second-order correction (``pysphysics.waves.second_order_paddle``), 0 for
    first-order generation.
    """

    amplitude: float
    period: float
    ramp_time: float = 0.0
    second_harmonic: float = 0.0
    second_harmonic_cos: float = 0.0
    #: the signal ends at this time, faded out over the ramp time before it (r(t_stop - t) with
    #: the same ramp), so displacement and velocity come to rest together; inf: never
    stop_time: float = math.inf

    def __call__(self, t: float) -> tuple[float, float]:
        if t >= self.stop_time:
            return 0.0, 0.0
        w = 2.0 * math.pi / self.period
        s2, c2 = math.sin(2 * w * t), math.cos(2 * w * t)
        s = (self.amplitude * math.sin(w * t) + self.second_harmonic * s2
             + self.second_harmonic_cos * c2)
        ds = w * (self.amplitude * math.cos(w * t)
                  + 2.0 * (self.second_harmonic * c2 - self.second_harmonic_cos * s2))
        r, dr = smooth_ramp(t, self.ramp_time)
        if math.isfinite(self.stop_time):
            q, dq = smooth_ramp(self.stop_time - t, self.ramp_time)
            r, dr = r * q, dr * q - r * dq
        return r * s, dr * s + r * ds

    @property
    def extent(self) -> tuple[float, float]:
        a = abs(self.amplitude) + math.hypot(self.second_harmonic, self.second_harmonic_cos)
        return -a, a


class MotionFileError(ValueError):
    """A motion file that cannot be used; the message names the file, the line and the problem."""


@dataclass(frozen=True)
class TabulatedSignal:
    """A signal read from a file of (time, value) rows: piecewise-linear value; the velocity is
    the piecewise-linear interpolation of central differences, so it is continuous. Before the
    first time the value is the first one; after the last, the last one (the paddle stops)."""

    times: np.ndarray
    values: np.ndarray
    rates: np.ndarray = field(repr=False, default=None)
    source: str = ""

    def __post_init__(self):
        if self.rates is None:
            rates = np.gradient(self.values, self.times) if self.times.size > 1 else np.zeros(1)
            object.__setattr__(self, "rates", rates)

    def __call__(self, t: float) -> tuple[float, float]:
        v = float(np.interp(t, self.times, self.values))
        if t <= self.times[0] or t >= self.times[-1]:
            return v, 0.0
        return v, float(np.interp(t, self.times, self.rates))

    @property
    def extent(self) -> tuple[float, float]:
        return float(self.values.min()), float(self.values.max())

    @classmethod
    def read(cls, path, scale: float = 1.0) -> "TabulatedSignal":
        """Read two whitespace- or comma-separated columns, time (s) and value; lines starting with
        '#' are comments. ``scale`` converts the value's unit (e.g. degrees to radians)."""
        path = Path(path)
        try:
            text = path.read_text(encoding="utf-8", errors="replace")
        except OSError as e:
            raise MotionFileError(f"motion file {path}: cannot be read ({e.strerror})") from None
        rows = []
        for lineno, line in enumerate(text.splitlines(), 1):
            line = line.split("#", 1)[0].strip()
            if not line:
                continue
            parts = line.replace(",", " ").replace(";", " ").split()
            try:
                t, v = float(parts[0]), float(parts[1])
            except (IndexError, ValueError):
                if not rows:  # a header line of column names
                    continue
                raise MotionFileError(f"motion file {path}, line {lineno}: expected two numbers "
                                      f"(time in s, then the value), got {line[:60]!r}") from None
            if not (math.isfinite(t) and math.isfinite(v)):
                raise MotionFileError(f"motion file {path}, line {lineno}: values must be finite")
            if rows and t <= rows[-1][0]:
                raise MotionFileError(f"motion file {path}, line {lineno}: times must increase "
                                      f"({t:g} s follows {rows[-1][0]:g} s)")
            rows.append((t, v))
        if len(rows) < 2:
            raise MotionFileError(f"motion file {path}: needs at least two rows of (time, value)")
        a = np.asarray(rows, dtype=float)
        return cls(times=a[:, 0].copy(), values=a[:, 1] * scale, source=str(path))


@dataclass(frozen=True)
class Piston:
    """A paddle translating along x: x = x_ref + X(t), u = dX/dt."""

    signal: object

    def place(self, ref, t):
        x, u = self.signal(t)
        pos = ref.copy()
        pos[0] += x
        vel = np.zeros_like(ref)
        vel[0] = u
        return pos, vel

    face_x: float = 0.0  # x of the face (the side towards the water) at zero displacement

    def face_line(self, t):
        """The face at time t as x = x0 + slope (z - z0): (x0, slope, z0)."""
        return self.face_x + self.signal(t)[0], 0.0, 0.0


@dataclass(frozen=True)
class Flap:
    """A paddle rotating about a horizontal hinge (y axis) at (hinge_x, hinge_z) by theta(t):

        x = x_h + a_x cos(theta) + a_z sin(theta),   z = z_h - a_x sin(theta) + a_z cos(theta),

    with (a_x, a_z) the particle's offset from the hinge at theta = 0; the velocity is
    dtheta/dt (a_z', -a_x') for the rotated offset (a_x', a_z')."""

    signal: object  # theta (rad)
    hinge_x: float
    hinge_z: float

    def place(self, ref, t):
        th, om = self.signal(t)
        c, s = math.cos(th), math.sin(th)
        ax = ref[0] - self.hinge_x
        az = ref[-1] - self.hinge_z
        rx = ax * c + az * s
        rz = -ax * s + az * c
        pos = ref.copy()
        pos[0] = self.hinge_x + rx
        pos[-1] = self.hinge_z + rz
        vel = np.zeros_like(ref)
        vel[0] = om * rz
        vel[-1] = -om * rx
        return pos, vel

    def face_line(self, t):
        """The face at time t as x = x0 + slope (z - z0), the face passing through the hinge at
        zero angle: (x0, slope, z0)."""
        return self.hinge_x, math.tan(self.signal(t)[0]), self.hinge_z


def signal_acceleration(signal, t: float, step: float = 1e-4) -> float:
    """d2X/dt2 of a signal at t: the central difference of its rate over +-``step`` s (second-order
    accurate for a smooth signal; what a wall pressure reading needs of the wall's motion)."""
    lo = max(t - step, 0.0)
    return (signal(t + step)[1] - signal(lo)[1]) / (t + step - lo)


@dataclass(frozen=True)
class TankMotion:
    """The imposed rigid motion of a whole tank (sloshing): a sway X(t) along x and a roll theta(t)
    about an axis parallel to y through ``pivot`` (its top towards +x for theta > 0, the
    convention of :class:`Flap`), in the inertial frame. A point at ``ref`` on the tank at rest is
    at

        x(t) = pivot + R(theta) (ref - pivot) + X e_x,

    with R(theta) the rotation in the x-z plane (y unchanged in 3D), and moves at
    u = X' e_x + theta' (a_z, [0,] -a_x) for a = R(theta) (ref - pivot). Either signal may be None
    (no sway, no roll). The tank's own frame (where gauges, probes and wall sensors are fixed) is
    the rest frame: :meth:`to_tank` takes inertial points there."""

    sway: object
    roll: object
    pivot: np.ndarray

    def state(self, t: float) -> tuple[float, float, float, float]:
        """(X, X', theta, theta') at time t."""
        x, u = self.sway(t) if self.sway is not None else (0.0, 0.0)
        th, om = self.roll(t) if self.roll is not None else (0.0, 0.0)
        return x, u, th, om

    @staticmethod
    def _rotate(rel, theta):
        c, s = math.cos(theta), math.sin(theta)
        out = rel.copy()
        out[0] = rel[0] * c + rel[-1] * s
        out[-1] = -rel[0] * s + rel[-1] * c
        return out

    def _pivot(self):
        return np.asarray(self.pivot, dtype=float).reshape(-1, 1)

    def place(self, ref, t):
        x, u, th, om = self.state(t)
        piv = self._pivot()
        arm = self._rotate(ref - piv, th)
        pos = piv + arm
        pos[0] += x
        vel = np.zeros_like(ref)
        vel[0] = u + om * arm[-1]
        vel[-1] = -om * arm[0]
        return pos, vel

    def to_tank(self, points, t):
        """Inertial points ``(dim, m)`` at time t in the tank's rest frame (the inverse of
        :meth:`place`)."""
        x, _, th, _ = self.state(t)
        piv = self._pivot()
        rel = np.array(points, dtype=float) - piv
        rel[0] -= x
        return piv + self._rotate(rel, -th)

    def vector_to_tank(self, vector, t):
        """An inertial vector ``(dim,)`` or ``(dim, m)`` in the tank's axes at time t."""
        v = np.asarray(vector, dtype=float)
        return self._rotate(v.reshape(v.shape[0], -1), -self.state(t)[2]).reshape(v.shape)

    def acceleration(self, ref, t: float) -> np.ndarray:
        """Inertial acceleration ``(dim,)`` of the tank point at rest position ``ref`` ``(dim,)``:
        X'' e_x + theta'' (a_z, [0,] -a_x) - theta'^2 a, for the rotated arm a."""
        _, _, th, om = self.state(t)
        ax = signal_acceleration(self.sway, t) if self.sway is not None else 0.0
        alpha = signal_acceleration(self.roll, t) if self.roll is not None else 0.0
        piv = np.asarray(self.pivot, dtype=float)
        arm = self._rotate((np.asarray(ref, dtype=float) - piv).reshape(-1, 1), th)[:, 0]
        acc = np.zeros_like(arm)  # in the x-z plane: a roll about y does not move y
        acc[0] = ax + alpha * arm[-1] - om * om * arm[0]
        acc[-1] = -alpha * arm[0] - om * om * arm[-1]
        return acc

    def swept_box(self, points, margin: float) -> tuple[np.ndarray, np.ndarray]:
        """A box holding ``points`` ``(dim, m)`` (at rest) over the whole motion, grown by
        ``margin``: the extremes of X and of theta over the signals' extents, the angles between
        sampled every degree (a coordinate is extremal at the ends or where its arm passes an
        axis; the sampling misses that by less than r (1 - cos 0.5 deg), added to the margin)."""
        xs = self.sway.extent if self.sway is not None else (0.0, 0.0)
        ths = self.roll.extent if self.roll is not None else (0.0, 0.0)
        n = max(2, int(math.ceil(math.degrees(ths[1] - ths[0]))) + 1)
        piv = self._pivot()
        rel = np.asarray(points, dtype=float) - piv
        radius = float(np.sqrt((rel[0] ** 2 + rel[-1] ** 2).max())) if rel.size else 0.0
        margin = margin + radius * (1.0 - math.cos(math.radians(0.5)))
        lo = np.full(rel.shape[0], np.inf)
        hi = -lo
        for th in np.unique(np.append(np.linspace(ths[0], ths[1], n), 0.0)):
            arm = piv + self._rotate(rel, th)
            lo = np.minimum(lo, arm.min(axis=1))
            hi = np.maximum(hi, arm.max(axis=1))
        lo[0] += min(xs[0], 0.0)
        hi[0] += max(xs[1], 0.0)
        return lo - margin, hi + margin


class MovingBoundaries:
    """The prescribed motions of a run, applied to the boundary particles tagged with them."""

    def __init__(self, motions):
        self.motions = list(motions)

    @staticmethod
    def tag(particles, motion_of_boundary):
        """Store ``motion_id`` (per boundary particle, -1 fixed) and the rest positions."""
        n, nf = particles.n, particles.n_fluid
        ids = np.full(n, -1, dtype=np.int64)
        ids[nf:] = motion_of_boundary
        particles.extras[MOTION_ID] = ids
        particles.extras[MOTION_REF] = particles.pos.copy()

    def apply(self, particles, t: float):
        """Put every moving particle where its motion has it at time t, with its velocity."""
        ids = particles.extras[MOTION_ID]
        ref = particles.extras[MOTION_REF]
        nf = particles.n_fluid
        tail = ids[nf:]
        for k, motion in enumerate(self.motions):
            idx = np.flatnonzero(tail == k) + nf
            if idx.size == 0:
                continue
            pos, vel = motion.place(ref[:, idx], t)
            particles.pos[:, idx] = pos
            particles.vel[:, idx] = vel


def tank_motion(case, tank_lower, tank_upper) -> TankMotion | None:
    """The tank motion a case asks for (``[tank_motion]``), or None when its tank stands still.

    A regular sway or roll starts over ``ramp_periods`` of its period and, with ``cycles`` > 0,
    fades out over the same time to stop after that many periods; a file's signal is used as
    given (degrees to radians for the roll). The default pivot is the middle of the tank's floor.
    """
    tm = case.tank_motion

    def signal(amplitude, period, file, unit):
        if file:
            return TabulatedSignal.read(case.path(file), unit)
        if amplitude <= 0:
            return None
        stop = tm.cycles * period if tm.cycles > 0 else math.inf
        return RegularSignal(amplitude * unit, period, tm.ramp_periods * period, stop_time=stop)

    sway = signal(tm.sway_amplitude, tm.sway_period, tm.sway_file, 1.0)
    roll = signal(tm.roll_amplitude, tm.roll_period, tm.roll_file, math.pi / 180.0)
    if sway is None and roll is None:
        return None
    lo, hi = np.asarray(tank_lower, float), np.asarray(tank_upper, float)
    if len(tm.pivot):
        pivot = np.asarray(tm.pivot, dtype=float)
    else:
        pivot = 0.5 * (lo + hi)
        pivot[-1] = lo[-1]
    return TankMotion(sway, roll, pivot)

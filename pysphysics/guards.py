"""Stability guards, checked every step at the cost of one pass over the particles.

A failed guard stops the run with a message that says which check failed, when, how many particles,
what was measured on them (the density ratio and its jump in the last step, the speed as a Mach
number, the wall crossed and how far, where they were at the start of the step) and only the
causes consistent with that measurement; the runner then writes the last good state and the
offending particles as VTU files and exits with the guard's own code (see :mod:`pysphysics.cli`).
The measurement costs nothing while the run is healthy: it is made once, when a guard fails.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field, replace

import numpy as np
from numba import njit, prange

from .jit import GUARD_PARALLEL, INLINE_GUARD

EXIT_DIVERGED = 3
EXIT_PARTICLES_LOST = 4

#: The generic causes of each failure: the fallback when nothing was measured (a GuardFailure
#: raised without a diagnosis) or the measurement itself failed.
REMEDIES = {
    "non-finite": "the time step is too large for the flow (lower time.cfl), the speed of sound is "
                  "too low for the velocities reached (raise fluid.c0_coefficient), or the walls have "
                  "too few layers (boundaries.layers)",
    "density": "the time step is too large (lower time.cfl; 0.1-0.3 is usual), the flow is more "
               "violent than the weakly-compressible assumption allows at this c0 (raise "
               "fluid.c0_coefficient), or particles are being squeezed into a wall (more wall "
               "layers, smaller dx); widen guards.density_min/max only if you know why",
    "dt collapse": "accelerations are blowing up: lower time.cfl, raise artificial viscosity, or "
                   "refine dx",
    "escaped": "particles were thrown out of the computational domain (over the walls or through a "
               "corner): make the tank walls higher, or set guards.on_escape = \"drop\" to remove "
               "them and continue (as DualSPHysics does)",
    "body": "a floating body reached a wall: place it further from the walls, or constrain "
            "it (floating.free)",
    "penetrated": "fluid particles crossed a wall: use more wall layers (boundaries.layers), a "
                  "smaller time.cfl or a higher fluid.c0_coefficient",
}

#: A density change of more than this (as a fraction of rho0) in one step is a jump, the mark of
#: an unstable time step; a flow that compresses the fluid does so over many steps. Measured on
#: the dam break: a CFL of 3 jumps 0.37 rho0 in its failing step, an artificial viscosity too
#: strong for the step 0.09; a too-soft fluid (c0_coefficient 1.5) drifts 0.0003 per step.
DENSITY_JUMP = 0.03

#: Mach number max|v| / c0 from which the flow itself compresses the fluid by tens of per cent
#: (an impact compresses by ~Mach, a stagnation point by ~Mach^2 / 2; weak compressibility aims
#: at Mach ~0.1, and the dam break's front runs at 0.2 with the default c0)
FAST_FLOW_MACH = 0.25


class GuardFailure(RuntimeError):
    """A guard failed. ``check`` names it, ``offending`` holds the indices of the culprits.

    ``measured`` (text) is what the guard measured on them and ``causes`` the causes consistent
    with it; without a measurement the generic :data:`REMEDIES` of the check are given.
    """

    def __init__(self, check: str, message: str, exit_code: int, offending=None, causes=None,
                 measured: str = ""):
        self.check = check
        self.exit_code = exit_code
        self.measured = measured
        self.causes = list(causes) if causes else [REMEDIES[check]]
        text = message
        if measured:
            text += f" Measured: {measured}."
        super().__init__(f"{text} Likely causes: {'; '.join(self.causes)}.")
        self.offending = np.zeros(0, dtype=np.int64) if offending is None else offending


_NO_FLOOR = np.zeros(0)


@dataclass(frozen=True)
class Bounds:
    """Where fluid may be. ``domain_*`` is the computational box; ``wall_*`` the inner tank faces
    (a fluid particle more than ``tolerance`` behind a face and below ``wall_top`` has penetrated).
    ``floor_x, floor_z``: a bed surface (beach, obstacles) sampled along x that fluid must stay
    above; empty for the flat tank floor. ``solids``: obstacle boxes fluid must stay out of."""

    domain_lower: np.ndarray
    domain_upper: np.ndarray
    wall_lower: np.ndarray
    wall_upper: np.ndarray
    wall_top: float
    tolerance: float
    floor_x: np.ndarray = field(default_factory=lambda: _NO_FLOOR)
    floor_z: np.ndarray = field(default_factory=lambda: _NO_FLOOR)
    solids: np.ndarray = field(default_factory=lambda: np.zeros((0, 2, 3)))  # (k, 2, dim) boxes

    def __post_init__(self):
        # The guard reads the floor by index, not by search: the samples must be evenly spaced.
        fx = np.asarray(self.floor_x, dtype=float)
        if fx.size != np.asarray(self.floor_z).size:
            raise ValueError("Bounds.floor_x and floor_z differ in length")
        if fx.size == 0:
            return
        steps = np.diff(fx)
        if fx.size < 2 or steps[0] <= 0.0 or not np.allclose(steps, steps[0], rtol=1e-9, atol=0.0):
            raise ValueError("Bounds.floor_x must be 2 or more evenly spaced, increasing samples")


@njit(**INLINE_GUARD)
def floor_height(x, x0, inv_step, floor_z):
    """The bed height at ``x`` from samples ``floor_z`` at x0 + k / inv_step, linear between
    them and held at the end values outside (as ``np.interp``), in O(1): the guard calls it for
    every fluid particle of every step, where ``np.interp``'s search cost more than the pair loop's
    half (12.8 of 21 ms per step in a 70k-particle flume)."""
    last = floor_z.size - 1
    s = (x - x0) * inv_step
    if not (s > 0.0):  # also NaN: the domain check flags it
        return floor_z[0]
    if s >= last:
        return floor_z[last]
    k = int(s)
    w = s - k
    return floor_z[k] + w * (floor_z[k + 1] - floor_z[k])


@njit(**INLINE_GUARD)
def classify_particle(pos, rho, i, dom_lo, dom_hi, wall_lo, wall_hi, wall_top, tol, rho_lo, rho_hi,
                      floor, x0, inv_step, floor_x, floor_z, face, solids):
    """The flag of fluid particle ``i`` (:func:`classify_particles`), for every backend (the CUDA
    backend's kernel calls it per particle)."""
    dim = pos.shape[0]
    f = 0
    r = rho[i]
    if not (r >= rho_lo and r <= rho_hi):
        f = 1
    outside = False
    behind = False
    for d in range(dim):
        v = pos[d, i]
        if not (v >= dom_lo[d] and v <= dom_hi[d]):
            outside = True
        if d < dim - 1:
            if (v < wall_lo[d] - tol or v > wall_hi[d] + tol) and pos[dim - 1, i] < wall_top:
                behind = True
        elif v < wall_lo[d] - tol:
            behind = True
    z = pos[dim - 1, i]
    if floor and z < floor_height(pos[0, i], x0, inv_step, floor_z) - tol:
        behind = True
    if face[3] != 0.0 and z < wall_top and pos[0, i] < face[0] + face[1] * (z - face[2]) - tol:
        behind = True
    for b in range(solids.shape[0]):
        inside = True
        for d in range(dim):
            v = pos[d, i]
            if v < solids[b, 0, d] + tol or v > solids[b, 1, d] - tol:
                inside = False
        if inside:
            behind = True
    if outside:
        f = 2
    elif behind:
        f = 3
    return f


@njit(**GUARD_PARALLEL)
def classify_particles(pos, rho, n_fluid, dom_lo, dom_hi, wall_lo, wall_hi, wall_top, tol,
                       rho_lo, rho_hi, floor_x, floor_z, face, solids, flags):
    """flags[i]: 0 ok, 1 density out of band, 2 outside the domain, 3 behind a wall.

    Behind a wall also means below the sampled floor (``floor_x, floor_z``, when not empty) or
    behind a moving paddle face x = face[0] + face[1] (z - face[2]) (when face[3] != 0), or
    more than ``tol`` inside one of the ``solids`` boxes.

    Returns the counts (density, escaped, penetrated). ``floor_x`` must be evenly spaced
    (:class:`Bounds` checks it).
    """
    n_rho = 0
    n_out = 0
    n_pen = 0
    floor = floor_x.size > 0
    x0 = floor_x[0] if floor else 0.0
    inv_step = 1.0 / (floor_x[1] - floor_x[0]) if floor else 0.0
    for i in prange(n_fluid):
        f = classify_particle(pos, rho, i, dom_lo, dom_hi, wall_lo, wall_hi, wall_top, tol,
                              rho_lo, rho_hi, floor, x0, inv_step, floor_x, floor_z, face, solids)
        flags[i] = f
        if f == 1:
            n_rho += 1
        elif f == 2:
            n_out += 1
        elif f == 3:
            n_pen += 1
    return n_rho, n_out, n_pen


# --------------------------------------------------------------------------------------------------
# diagnosis: what a failed guard measured, and the causes consistent with it
# --------------------------------------------------------------------------------------------------
_AXES = {2: "xz", 3: "xyz"}


def _g(x: float) -> str:
    return f"{x:.3g}"


def _point(pos) -> str:
    """'(x = 0.848, z = 0.0899) m'."""
    axes = _AXES.get(len(pos), "xyz")
    return "(" + ", ".join(f"{a} = {_g(v)}" for a, v in zip(axes, pos)) + ") m"


@dataclass
class _Measure:
    """The run's scales and the offending particles' state now and at the start of the step."""

    rho0: float
    c0: float
    h: float
    dx: float
    cfl: float
    dt: float
    support: float
    time: float
    step: int
    start: tuple[float, int] | None  # (time, step) at the start of the failing step
    pos: np.ndarray  # (dim, k) now
    vel: np.ndarray
    rho: np.ndarray
    pos0: np.ndarray | None  # (dim, k) at the start of the step (None: not kept)
    rho_prev: np.ndarray | None
    fluid_speed_max: float  # over all fluid particles, m/s

    @property
    def speed(self) -> np.ndarray:
        return np.sqrt(np.sum(self.vel**2, axis=0))

    @property
    def moved(self) -> np.ndarray | None:
        """How far each particle moved in the failing step (m); None when not known."""
        return None if self.pos0 is None else np.sqrt(np.sum((self.pos - self.pos0) ** 2, axis=0))


def _measure(sim, dx: float, idx) -> _Measure:
    """What the diagnosis needs, from the simulation, for the particles ``idx``; ``dx`` is the
    particle spacing (m)."""
    p = sim.particles
    idx = np.asarray(idx, dtype=np.int64)
    control = getattr(sim, "control", None)
    scheme = getattr(sim, "scheme", None)
    h = float(getattr(control, "h", getattr(scheme, "h", dx)))
    support = float(getattr(scheme, "support", 2.0 * h))
    pos0 = rho_prev = start = None
    good = getattr(sim, "last_good", None)
    if good is not None:
        start = (float(good[0]), int(good[1]))
    if good is not None and "pid" in good[2]:
        pid0 = np.asarray(good[2]["pid"])
        order = np.argsort(pid0, kind="stable")
        where = np.searchsorted(pid0[order], p.pid[idx])
        where = np.minimum(where, max(pid0.size - 1, 0))
        found = order[where]
        if pid0.size and np.all(pid0[found] == p.pid[idx]):
            pos0 = np.asarray(good[2]["pos"])[:, found]
            rho_prev = np.asarray(good[2]["rho"])[found]
    with np.errstate(all="ignore"):
        fluid_v = np.sqrt(np.sum(p.vel[:, : p.n_fluid] ** 2, axis=0))
        vmax = float(np.nanmax(fluid_v)) if fluid_v.size and np.isfinite(fluid_v).any() else 0.0
    return _Measure(rho0=float(sim.rho0), c0=float(getattr(sim, "c0", math.nan)), h=h,
                    dx=dx, cfl=float(getattr(control, "cfl", math.nan)),
                    dt=float(getattr(sim, "_last_dt", math.nan)), support=support,
                    time=float(sim.time), step=int(sim.step_count), start=start, pos=p.pos[:, idx],
                    vel=p.vel[:, idx], rho=p.rho[idx], pos0=pos0, rho_prev=rho_prev,
                    fluid_speed_max=vmax)


def _wall_faces(b: Bounds, dim: int):
    """The tank's faces as (name, axis, side, coordinate); side -1: fluid lies above/after it."""
    faces = [("the left wall", 0, -1, b.wall_lower[0]), ("the right wall", 0, +1, b.wall_upper[0])]
    if dim == 3:
        faces += [("the front wall", 1, -1, b.wall_lower[1]), ("the back wall", 1, +1, b.wall_upper[1])]
    faces.append(("the bed", dim - 1, -1, b.wall_lower[dim - 1]))
    return faces


def _floor(b: Bounds, x):
    return np.interp(x, b.floor_x, b.floor_z) if b.floor_x.size else None


def nearest_wall(b: Bounds, pos, face=None):
    """Distance (m) of each point ``pos`` (dim, k) to the nearest solid -- tank face (side faces
    only below the top of the walls), sampled floor, obstacle box, paddle face -- and its name."""
    dim, k = pos.shape
    best = np.full(k, np.inf)
    names = np.array(["no wall"] * k, dtype=object)
    below_top = pos[dim - 1] < b.wall_top

    def take(dist, name):
        nonlocal best
        dist = np.where(np.isfinite(dist), dist, np.inf)
        closer = dist < best
        best = np.where(closer, dist, best)
        names[closer] = name

    for name, axis, side, at in _wall_faces(b, dim):
        d = (pos[axis] - at) if side < 0 else (at - pos[axis])
        d = np.abs(d)
        if axis < dim - 1:
            d = np.where(below_top, d, np.inf)
        take(d, f"{name} ({'xyz'[axis] if dim == 3 else 'xz'[axis]} = {_g(at)} m)")
    fz = _floor(b, pos[0])
    if fz is not None:
        take(np.abs(pos[dim - 1] - fz), "the bed profile (beach or obstacle)")
    for j in range(b.solids.shape[0]):
        lo, hi = b.solids[j, 0, :dim], b.solids[j, 1, :dim]
        gap = np.maximum(np.maximum(lo[:, None] - pos, pos - hi[:, None]), 0.0)
        take(np.sqrt(np.sum(gap**2, axis=0)), f"obstacle {j + 1}")
    if face is not None and face[3] != 0.0:
        take(np.abs(pos[0] - (face[0] + face[1] * (pos[dim - 1] - face[2]))), "the paddle face")
    return best, names


def walls_crossed(b: Bounds, pos, face=None):
    """For each point ``pos`` (dim, k): the name of the wall it is behind (as the guard decides,
    more than ``tolerance`` behind a face) and how far behind it is (m); '' and 0 for none."""
    dim, k = pos.shape
    names = np.array([""] * k, dtype=object)
    depth = np.zeros(k)
    tol = b.tolerance
    below_top = pos[dim - 1] < b.wall_top

    def mark(behind_by, name, applies=True):
        hit = applies & (behind_by > tol) & (names == "")
        names[hit] = name
        depth[hit] = behind_by[hit]

    for name, axis, side, at in _wall_faces(b, dim):
        by = (at - pos[axis]) if side < 0 else (pos[axis] - at)
        mark(by, name, below_top if axis < dim - 1 else True)
    fz = _floor(b, pos[0])
    if fz is not None:
        mark(fz - pos[dim - 1], "the bed profile (beach or obstacle)")
    if face is not None and face[3] != 0.0:
        mark(face[0] + face[1] * (pos[dim - 1] - face[2]) - pos[0], "the paddle face", below_top)
    for j in range(b.solids.shape[0]):
        lo, hi = b.solids[j, 0, :dim], b.solids[j, 1, :dim]
        inside = np.min(np.minimum(pos - lo[:, None], hi[:, None] - pos), axis=0)
        mark(inside, f"obstacle {j + 1}")
    return names, depth


def _counts(names) -> str:
    """'3 behind the left wall, 1 behind the bed' from an array of names."""
    values, n = np.unique(np.asarray(names, dtype=str), return_counts=True)
    order = np.argsort(-n, kind="stable")
    return ", ".join(f"{n[i]} {values[i]}" for i in order)


def _placed_cause(m: _Measure, what: str) -> str:
    t, step = m.start if m.start is not None else (m.time, m.step)
    return (f"they were {what} already at the start of the step (t = {_g(t)} s, step {step}), "
            f"so no motion of this step took them there: the state was set so (the initial "
            f"particles, a restarted checkpoint, or a change made outside the solver)")


def diagnose_density(m: _Measure, band, b: Bounds, face=None) -> tuple[str, list[str]]:
    """Measured text and consistent causes of a density-band failure."""
    ratio = m.rho / m.rho0
    high = ratio > band[1]
    worst = int(np.argmax(np.abs(ratio - 1.0)))
    mach = m.fluid_speed_max / m.c0 if m.c0 > 0 else math.inf
    dist, wall = nearest_wall(b, m.pos, face)
    near = dist < m.support
    sides = [f"{n} {word}" for n, word in ((int(high.sum()), f"above {band[1]:g}, compressed"),
                                             (int((~high).sum()), f"below {band[0]:g}, stretched"))
             if n]
    parts = [f"rho/rho0 from {ratio.min():.4g} to {ratio.max():.4g} ({', '.join(sides)}), the "
             f"worst at {_point(m.pos[:, worst])}"]
    jump = None
    if m.rho_prev is not None:
        change = np.abs(m.rho - m.rho_prev) / m.rho0
        jump = float(change.max())
        j = int(np.argmax(change))
        parts.append(f"in the failing step (dt = {_g(m.dt)} s) the density changed by up to "
                     f"{_g(jump)} rho0 (from {m.rho_prev[j] / m.rho0:.4g} to {ratio[j]:.4g} rho0)")
    parts.append(f"the fastest fluid particle moves at {_g(m.fluid_speed_max)} m/s, Mach "
                 f"{_g(mach)} (c0 = {_g(m.c0)} m/s)")
    parts.append(f"{int(near.sum())} of {ratio.size} within the kernel support ({_g(m.support)} m) "
                 f"of a wall" + (f", the nearest {_g(dist.min())} m from {wall[int(np.argmin(dist))]}"
                                 if np.isfinite(dist).any() else ""))
    causes = []
    if jump is not None and jump >= DENSITY_JUMP:
        early = f", {m.step} steps into the run" if m.step <= 20 else ""
        causes.append(f"the time step is too large for the scheme: a stable step changes the density "
                      f"gradually, this one by {_g(jump)} rho0 at time.cfl = {_g(m.cfl)}{early} "
                      f"(an instability that grows every step; 0.1-0.3 is usual): lower time.cfl")
    elif mach >= FAST_FLOW_MACH:
        factor = 10.0 * mach
        causes.append(f"the flow is too fast for the speed of sound: at Mach {_g(mach)} the "
                      f"weakly-compressible fluid's density changes by tens of per cent (weak "
                      f"compressibility needs c0 >= 10 max|v|, Mach 0.1): raise "
                      f"fluid.c0_coefficient about {_g(factor)}-fold")
    if near.sum() * 2 >= ratio.size and (jump is None or jump < DENSITY_JUMP):
        nearest = wall[int(np.argmin(dist))]
        if high[near].sum() * 2 >= near.sum():
            causes.append(f"the particles are pressed against {nearest}: the wall particles push "
                          f"back only through their density, so the fluid beside them takes the "
                          f"impact (Mach {_g(mach)}): a larger fluid.c0_coefficient stiffens the "
                          f"fluid and the wall, a smaller resolution.dx thins the layer that is hit")
        else:
            causes.append(f"the flow is pulling away from {nearest} and stretches the fluid beside "
                          f"it (a tension, down to {ratio.min():.4g} rho0): WCSPH cannot cavitate; "
                          f"a larger fluid.c0_coefficient resists the stretching, and lowering "
                          f"guards.density_min is right only if the flow really separates there")
    if not high.all() and not causes:
        causes.append(f"the fluid is being stretched (down to {ratio.min():.4g} rho0, a tension) at "
                      f"Mach {_g(mach)}, slowly and away from walls: WCSPH cannot cavitate where a "
                      f"flow breaks up; lower guards.density_min only if the flow really tears")
    if not causes:
        causes.append("a slow drift of the density (not a jump, not a fast flow, not at a wall): "
                      "look at failure_offending.vtu; a density diffusion term "
                      "(physics.density_diffusion) keeps the density noise down; widen "
                      "guards.density_max only if you know why")
    return "; ".join(parts), causes


def _blowup_cause(m: _Measure, moved, mach) -> str:
    return (f"a numerical blow-up, not a flow: a particle moved {_g(moved)} m in one step "
            f"(dt = {_g(m.dt)} s), {_g(moved / m.h)} smoothing lengths, at up to Mach {_g(mach)}: "
            f"lower time.cfl (now {_g(m.cfl)}), or raise fluid.c0_coefficient when the flow is "
            f"this fast")


def diagnose_escape(m: _Measure, b: Bounds) -> tuple[str, list[str]]:
    """Measured text and consistent causes of particles out of the computational domain."""
    dim = m.pos.shape[0]
    axes = _AXES[dim]
    side = np.array(["not finite"] * m.pos.shape[1], dtype=object)
    for d in range(dim):
        for test, word in ((m.pos[d] > b.domain_upper[d], f"{axes[d]} > {_g(b.domain_upper[d])} m"),
                           (m.pos[d] < b.domain_lower[d], f"{axes[d]} < {_g(b.domain_lower[d])} m")):
            side[test & (side == "not finite")] = ("above the top" if d == dim - 1 and ">" in word
                                                   else "below the bottom" if d == dim - 1
                                                   else "beyond") + f" ({word})"
    speed = m.speed
    with np.errstate(invalid="ignore"):
        mach = float(np.nanmax(speed) / m.c0) if np.isfinite(speed).any() else math.inf
    parts = [f"{_counts(side)} of the domain {_point(b.domain_lower)} to {_point(b.domain_upper)}",
             f"speeds up to {_g(np.nanmax(speed)) if np.isfinite(speed).any() else 'non-finite'} "
             f"m/s (Mach {_g(mach)})"]
    moved = m.moved
    already = None
    if m.pos0 is not None:
        inside0 = np.all((m.pos0 >= b.domain_lower[:, None]) & (m.pos0 <= b.domain_upper[:, None]),
                         axis=0)
        already = ~inside0
        parts.append(f"{int(already.sum())} of {already.size} outside already at the start of the "
                     f"step; moved up to {_g(np.nanmax(moved))} m in it (dt = {_g(m.dt)} s)")
    causes = []
    if already is not None and already.all():
        causes.append(_placed_cause(m, "outside the domain"))
        return "; ".join(parts), causes
    fresh = np.ones(side.size, bool) if already is None else ~already
    far = moved is not None and np.nanmax(moved[fresh]) > m.support
    if far or mach >= 1.0 or not np.all(np.isfinite(m.pos)):
        causes.append(_blowup_cause(m, float(np.nanmax(moved[fresh])) if moved is not None else
                                    math.nan, mach))
    elif all(str(x).startswith("above the top") for x in side[fresh]):
        rise = float(np.nanmax(m.vel[dim - 1][fresh]))
        causes.append(f"thrown over the walls by the flow (rising at up to {_g(rise)} m/s over the "
                      f"wall top z = {_g(b.wall_top)} m): make the tank walls higher, or set "
                      f"guards.on_escape = \"drop\" to remove such particles and go on")
    else:
        causes.append(f"they left through a wall or a corner below its top at Mach {_g(mach)}: the "
                      f"wall did not hold them (lower time.cfl, raise fluid.c0_coefficient), or "
                      f"set guards.on_escape = \"drop\"")
    return "; ".join(parts), causes


def diagnose_penetration(m: _Measure, b: Bounds, face=None) -> tuple[str, list[str]]:
    """Measured text and consistent causes of fluid particles behind a wall."""
    names, depth = walls_crossed(b, m.pos, face)
    names = np.where(names == "", "behind a wall", np.char.add("behind ", names.astype(str)))
    speed = m.speed
    mach = float(speed.max() / m.c0) if speed.size and m.c0 > 0 else math.nan
    parts = [f"{_counts(names)}, up to {_g(depth.max())} m ({_g(depth.max() / m.dx)} dx) behind "
             f"it; speeds up to {_g(speed.max())} m/s (Mach {_g(mach)})"]
    moved = m.moved
    already = None
    if m.pos0 is not None:
        before, _ = walls_crossed(b, m.pos0, face)
        already = before != ""
        parts.append(f"{int(already.sum())} of {already.size} behind it already at the start of the "
                     f"step; moved up to {_g(moved.max())} m in it (dt = {_g(m.dt)} s)")
    causes = []
    if already is not None and already.all():
        causes.append(_placed_cause(m, "behind the wall"))
        return "; ".join(parts), causes
    fresh = np.ones(names.size, bool) if already is None else ~already
    step = float(moved[fresh].max()) if moved is not None else math.nan
    if mach >= 1.0:
        causes.append(f"they hit the wall faster than sound (Mach {_g(mach)}): a numerical blow-up "
                      f"(or a velocity set from outside the solver), not a flow: lower time.cfl "
                      f"(now {_g(m.cfl)})")
    elif moved is not None and step > 0.5 * m.dx:
        causes.append(f"they crossed in one step: {_g(step)} m ({_g(step / m.dx)} dx) at Mach "
                      f"{_g(mach)}, further than the wall can push back within a step: lower "
                      f"time.cfl (now {_g(m.cfl)})")
    elif mach >= FAST_FLOW_MACH:
        causes.append(f"an impact at Mach {_g(mach)}, too fast for the wall's push-back (the "
                      f"pressure of its particles' density) at this c0: raise fluid.c0_coefficient")
    else:
        causes.append(f"they crept through slowly ({_g(step)} m in the last step, Mach {_g(mach)}): "
                      f"the wall's push-back, the pressure of its particles' density, is too weak "
                      f"for the load: raise fluid.c0_coefficient (a stiffer fluid and wall), or "
                      f"use more wall layers (boundaries.layers) if a thin wall is crossed")
    return "; ".join(parts), causes


def _in_tank_frame(m: _Measure, frame) -> _Measure:
    """A moving tank's measurement with the positions in its frame, where its walls are those of
    the bounds (the domain box stays inertial: the escape diagnosis keeps them as they are)."""
    pos0 = None
    if m.pos0 is not None and m.start is not None:
        pos0 = frame.to_tank(m.pos0, m.start[0])
    return replace(m, pos=frame.to_tank(m.pos, m.time), pos0=pos0)


def _diagnosis(kind: str, sim, guards: "Guards", idx) -> tuple[str, list[str]]:
    """The measurement and causes of one failure; never raises (a failed measurement is reported
    as such, with the generic causes)."""
    try:
        with np.errstate(all="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN slices of a blown-up state
            m = _measure(sim, 2.0 * guards.bounds.tolerance, idx)
            if guards.frame is not None and kind != "escaped":
                m = _in_tank_frame(m, guards.frame)
            face = guards._face if guards.paddle is not None else None
            if kind == "density":
                return diagnose_density(m, guards.density_band, guards.bounds, face)
            if kind == "escaped":
                return diagnose_escape(m, guards.bounds)
            return diagnose_penetration(m, guards.bounds, face)
    except Exception as exc:  # the diagnosis must never hide the failure itself
        return (f"(the diagnosis could not be measured: {type(exc).__name__}: {exc})",
                [REMEDIES[kind]])


def nonfinite_failure(sim, offending) -> GuardFailure:
    """The 'non-finite' GuardFailure with its diagnosis: which quantities are non-finite, whether
    the state was already so at the start of the step, and how fast the flow was before it."""
    p = sim.particles
    idx = np.asarray(offending, dtype=np.int64)
    where = f"t = {sim.time:.6g} s, step {sim.step_count}"
    message = f"non-finite acceleration, velocity or density in {idx.size} particle(s) at {where}."
    try:
        def bad(a):
            a = np.asarray(a)
            return int((~np.isfinite(a[..., idx])).reshape(-1, idx.size).any(axis=0).sum())

        what = [f"{name} in {n}" for name, n in (("acceleration", bad(sim.acc)),
                                                 ("velocity", bad(p.vel)), ("density", bad(p.rho)),
                                                 ("position", bad(p.pos))) if n]
        guards = getattr(sim, "guards", None)
        m = _measure(sim, 2.0 * guards.bounds.tolerance if guards is not None else sim.control.h,
                     idx)
        parts = ["non-finite " + ", ".join(what) if what else "non-finite rates"]
        already, mach0 = None, 0.0
        good = getattr(sim, "last_good", None)
        if good is not None:
            st = good[2]
            fin = np.isfinite(st["vel"]).all(axis=0) & np.isfinite(st["rho"]) & np.isfinite(
                st["pos"]).all(axis=0)
            already = int((~fin).sum())
            sp = np.sqrt(np.sum(np.where(np.isfinite(st["vel"]), st["vel"], 0.0) ** 2, axis=0))
            mach0 = float(sp[: p.n_fluid].max() / m.c0) if p.n_fluid else 0.0
            parts.append(f"{already} particle(s) non-finite already at the start of the step; the "
                         f"fastest fluid particle then moved at Mach {_g(mach0)} (c0 = {_g(m.c0)} "
                         f"m/s); dt = {_g(m.dt)} s")
        if already:
            causes = [_placed_cause(m, "non-finite")]
        elif already is not None and mach0 >= 1.0:
            causes = [f"the flow had already blown up (Mach {_g(mach0)} before the step) without "
                      f"leaving the density band: lower time.cfl (now {_g(m.cfl)})"]
        else:
            causes = [f"the rates of a finite state became non-finite in one step: particles on top "
                      f"of each other or a density near zero; lower time.cfl (now {_g(m.cfl)}), and "
                      f"look at failure_last_good.vtu for particles that overlap"]
        return GuardFailure("non-finite", message, EXIT_DIVERGED, idx, causes, "; ".join(parts))
    except Exception as exc:
        return GuardFailure("non-finite", message, EXIT_DIVERGED, idx,
                            measured=f"(the diagnosis could not be measured: {exc})")


def dt_collapse_failure(sim, dt: float, amax: float, vmax: float, cmax: float, mu: float,
                        offending=None) -> GuardFailure:
    """The 'dt collapse' GuardFailure with its diagnosis: which limit of the time step
    (:class:`pysphysics.solver.TimeStepControl`) collapsed -- the force term sqrt(h / max|a|),
    the sound term h / max c or the viscous term 1 / max mu -- and what it says."""
    c = sim.control
    h, g = c.h, float(np.linalg.norm(getattr(sim, "gravity", [9.81]))) or 9.81
    message = (f"the time step collapsed to {dt:.3g} s (< time.dt_min = {c.dt_min:g} s) at "
               f"t = {sim.time:.6g} s, step {sim.step_count}: max |a| = {amax:.3g} m/s^2, "
               f"max |v| = {vmax:.3g} m/s.")
    limits = {"force": math.sqrt(h / amax) if amax > 0 else math.inf,
              "sound": h / cmax if cmax > 0 else math.inf,
              "viscous": 1.0 / mu if mu > 0 else math.inf}
    which = min(limits, key=limits.get)
    measured = (f"limited by the {which} term of the time step (force sqrt(h/max|a|) = "
                f"{_g(limits['force'])} s, sound h/max c = {_g(limits['sound'])} s, viscous 1/max mu "
                f"= {_g(limits['viscous'])} s, times time.cfl = {_g(c.cfl)}); max |a| = "
                f"{_g(amax / g)} g, max c = {_g(cmax / sim.c0)} c0")
    if which == "force":
        causes = [f"forces blowing up: an acceleration of {_g(amax / g)} g pushes particles apart "
                  f"(particles squeezed onto each other or into a wall): lower time.cfl, raise "
                  f"the artificial viscosity, or refine resolution.dx"]
    elif which == "sound":
        ratio = (cmax / sim.c0) ** (2.0 / (sim.gamma - 1.0)) if sim.gamma != 1 else math.nan
        causes = [f"the fluid is compressed: the sound speed reached {_g(cmax / sim.c0)} c0, a "
                  f"density of about {_g(ratio)} rho0: lower time.cfl, or raise "
                  f"fluid.c0_coefficient if the flow is fast for this c0"]
    else:
        causes = [f"neighbours are closing in on each other fast (max h|v.r|/r^2 = {_g(mu)} 1/s): "
                  f"particles about to collide; lower time.cfl or raise the artificial viscosity"]
    if offending is None:
        a2 = np.sum(sim.acc[:, : sim.particles.n_fluid] ** 2, axis=0)
        offending = np.argsort(a2)[-10:]
    return GuardFailure("dt collapse", message, EXIT_DIVERGED, offending, causes, measured)


class Guards:
    """The per-step checks of one run."""

    def __init__(self, bounds: Bounds, rho0: float, density_min: float, density_max: float,
                 on_escape: str = "stop", paddle=None, frame=None):
        if on_escape not in ("stop", "drop"):
            raise ValueError("on_escape must be 'stop' or 'drop'")
        self.bounds = bounds
        self.rho_lo = density_min * rho0
        self.rho_hi = density_max * rho0
        self.density_band = (density_min, density_max)
        self.on_escape = on_escape
        self.paddle = paddle  # a motion with face_line(t) -> (x0, dx/dz, z0), or None
        # a moving tank's motion (to_tank(points, t)): its walls are checked in its frame
        self.frame = frame
        self._face = np.zeros(4)
        self.dropped = 0
        self._flags = np.zeros(0, dtype=np.uint8)

    def _classify_in_tank(self, sim) -> tuple:
        """The checks of a moving tank: density and walls on the fluid's positions in the tank's
        frame (where its faces, floor and solids are those of the scene at rest), the domain box
        on the inertial positions."""
        sim.to_host()
        p, b = sim.particles, self.bounds
        nf = p.n_fluid
        in_tank = self.frame.to_tank(p.pos[:, :nf], sim.time)
        unbounded = np.full(p.dim, np.inf)
        n_rho, _, n_pen = classify_particles(
            in_tank, p.rho, nf, -unbounded, unbounded, b.wall_lower, b.wall_upper, b.wall_top,
            b.tolerance, self.rho_lo, self.rho_hi, b.floor_x, b.floor_z, self._face, b.solids,
            self._flags)
        pos = p.pos[:, :nf]
        out = ~np.all((pos >= b.domain_lower[:, None]) & (pos <= b.domain_upper[:, None]), axis=0)
        flags = self._flags[:nf]
        n_pen -= int(np.count_nonzero(flags[out] == 3))
        n_rho -= int(np.count_nonzero(flags[out] == 1))
        flags[out] = 2
        return n_rho, int(out.sum()), n_pen

    def check(self, sim):
        """Raise :class:`GuardFailure`, or drop escaped particles when configured to."""
        p = sim.particles
        if self._flags.size != p.n:
            self._flags = np.zeros(p.n, dtype=np.uint8)
        b = self.bounds
        if self.paddle is not None:
            self._face[:3] = self.paddle.face_line(sim.time)
            self._face[3] = 1.0
        backend = getattr(sim, "backend", None)
        if self.frame is not None:
            n_rho, n_out, n_pen = self._classify_in_tank(sim)
        elif backend is not None:  # classify_particles (above) on the backend's arrays
            n_rho, n_out, n_pen = backend.classify(sim, self)
        else:  # a simulation reduced to what the guards read (tests): its arrays on the host
            n_rho, n_out, n_pen = classify_particles(
                p.pos, p.rho, p.n_fluid, b.domain_lower, b.domain_upper, b.wall_lower,
                b.wall_upper, b.wall_top, b.tolerance, self.rho_lo, self.rho_hi, b.floor_x,
                b.floor_z, self._face, b.solids, self._flags)
        where = f"at t = {sim.time:.6g} s, step {sim.step_count}"
        flags = self._flags[: p.n_fluid]
        if n_rho:
            bad = np.flatnonzero(flags == 1)
            lo, hi = p.rho[bad].min(), p.rho[bad].max()
            measured, causes = _diagnosis("density", sim, self, bad)
            raise GuardFailure(
                "density",
                f"density left the band [{self.density_band[0]:g}, {self.density_band[1]:g}] rho0 in "
                f"{n_rho} fluid particle(s) {where} (min {lo:.6g}, max {hi:.6g} kg/m^3).",
                EXIT_DIVERGED, bad, causes, measured)
        if n_out or n_pen:
            if self.on_escape == "drop":
                lost = np.flatnonzero((flags == 2) | (flags == 3))
                sim.drop_fluid(lost)
                self.dropped += lost.size
                return
            if n_out:
                bad = np.flatnonzero(flags == 2)
                measured, causes = _diagnosis("escaped", sim, self, bad)
                raise GuardFailure(
                    "escaped", f"{n_out} fluid particle(s) left the computational domain {where}.",
                    EXIT_PARTICLES_LOST, bad, causes, measured)
            bad = np.flatnonzero(flags == 3)
            measured, causes = _diagnosis("penetrated", sim, self, bad)
            raise GuardFailure(
                "penetrated", f"{n_pen} fluid particle(s) crossed a wall {where}.",
                EXIT_PARTICLES_LOST, bad, causes, measured)

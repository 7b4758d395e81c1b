"""Checks of a case that need the built scene and its first time step, made before anything runs.

The loader (:mod:`pysphysics.io.casefile`) checks every key on its own and against the others;
some faults only show once the particles exist and the first time step is known:

* the run length: the particles times the steps to ``case.end_time`` at the first time step,
  against ``guards.max_particle_steps`` (:func:`check_run_length`);
* a first time step already below ``time.dt_min``, which would stop the run at its first step
  with a 'dt collapse' that blames the accelerations (:func:`check_time_step`);
* an artificial viscosity too strong for the time step, which blows up with a density guard that
  blames the time step or the speed of sound (:func:`check_viscous_stability`);
* gauges and probes outside the tank or inside a solid, which record NaN for the whole run
  (:func:`check_gauges`).

Each check is a pure function of the case and the built :class:`~pysphysics.assemble.Setup` (or
its scene) and raises :class:`~pysphysics.io.casefile.CaseError` with a one-paragraph message
naming the file or ``--set``, the keys, their values and what was expected. ``assemble.build``
calls :func:`check_setup` last, so ``pysphysics check`` and ``pysphysics run`` refuse such a
case (exit code 2) before a step is taken.
"""

from __future__ import annotations

import math

import numpy as np

from .io.casefile import case_error, value_ref
from .io.rules import THROUGHPUT, round_up

__all__ = ["CHECKS", "check_setup", "check_run_length", "check_time_step", "check_viscous_stability",
           "check_gauges", "run_estimate", "duration_text", "VISCOUS_LIMIT"]

#: Explicit diffusion limit nu dt / h^2 <= 0.125 (Morris et al. 1997, J. Comput. Phys. 136, 214),
#: applied to Monaghan's artificial viscosity, which acts as a kinematic viscosity
#: nu = alpha h c0 / (2 (d + 2)) (Monaghan 2005, Rep. Prog. Phys. 68, 1703). In 2D this is
#: alpha * cfl <= 1 at the sound-limited first step. Measured on the dam break (dx = 0.05 m, to
#: t = 0.5 s): alpha * cfl = 1.0 ran (alpha 5 at CFL 0.2, 2 at 0.5, 1 at 1.0), 1.5 and 2.0 blew up
#: (alpha 3 at CFL 0.5, 10 at 0.2) with a density guard.
VISCOUS_LIMIT = 0.125


def duration_text(seconds: float) -> str:
    """'42 s', '3.5 min', '28 h', '110 days', '15 years'."""
    if not math.isfinite(seconds):
        return "forever"
    # (unit, its length in s, the shortest time written in it)
    for unit, size, start in (("years", 365.25 * 86400, 2 * 365.25 * 86400),
                              ("days", 86400, 2 * 86400), ("h", 3600, 3600), ("min", 60, 60)):
        if seconds >= start:
            return f"{_amount(seconds / size)} {unit}"
    return f"{_amount(seconds)} s"


def _amount(x: float) -> str:
    """Two significant digits, without an exponent below a million: 9.5, 110, 2,300, 1.5e+07."""
    if x < 100:
        return f"{x:.2g}"
    if x < 1e6:
        return f"{float(f'{x:.2g}'):,.0f}"
    return f"{x:.2g}"


def _count(x: float) -> str:
    """7432 -> '7,432'; 4.9e14 -> '4.9e+14'."""
    return f"{int(x):,}" if x < 1e7 else f"{x:.2g}"


def _down(x: float) -> float:
    """``x`` rounded down to two significant digits."""
    if not (math.isfinite(x) and x > 0):
        return x
    e = math.floor(math.log10(x)) - 1
    return math.floor(x / 10.0**e + 1e-9) * 10.0**e


def run_estimate(setup, end_time: float | None = None) -> dict:
    """The estimated length of a run to ``end_time`` (default ``case.end_time``): steps at the
    first time step, particle-steps (particles times steps: the unit of ``summary.json``'s rate)
    and the wall time at :data:`~pysphysics.io.rules.THROUGHPUT` particle-steps per second.

    The first step is the longest the run usually takes (the flow only adds speed), so the
    estimate is a lower bound of the real cost.
    """
    end = setup.case.case.end_time if end_time is None else end_time
    dt0 = setup.derived["first_dt"]
    steps = end / dt0 if dt0 > 0 else math.inf
    n = setup.particles.n
    particle_steps = steps * n
    return {"steps": steps, "particles": n, "particle_steps": particle_steps,
            "seconds": particle_steps / THROUGHPUT, "first_dt": dt0, "end_time": end}


def check_run_length(case, setup, end_time: float | None = None) -> None:
    """The estimated run length, the particles times the steps to `case.end_time` at the first
    time step, must not exceed `guards.max_particle_steps` (default 1e11 particle-steps, about
    28 h at 1e6 particle-steps/s).

    ``end_time`` replaces ``case.end_time`` (a run's ``--end-time``). A case that asks for years
    (``case.end_time = 1e7`` s at a step of 1e-4 s) would otherwise start, show an ETA nobody
    reads and run until it is killed. The limit is a case key, so a deliberately long run raises
    it in its case file, where the next reader sees it.
    """
    est = run_estimate(setup, end_time)
    limit = case.guards.max_particle_steps
    if est["particle_steps"] <= limit:
        return
    dt0 = est["first_dt"]
    d = setup.derived
    longest = _down(limit / est["particles"] * dt0)
    at_limit = duration_text(limit / THROUGHPUT)
    end_ref = (value_ref(case, "case.end_time") if end_time is None
               else f"an end time of {end_time:g} s")
    raise case_error(
        case,
        f"the run is too long: {end_ref} at the first time step dt = {dt0:.3g} s (time.cfl "
        f"{case.time.cfl:g} x h / c0, h = {d['h']:.3g} m, c0 = {d['c0']:.3g} m/s) takes about "
        f"{_count(est['steps'])} steps of {_count(est['particles'])} particles = "
        f"{_count(est['particle_steps'])} particle-steps, about {duration_text(est['seconds'])} at "
        f"{_count(THROUGHPUT)} particle-steps/s (2 cores, docs/performance.md); the limit is "
        f"{value_ref(case, 'guards.max_particle_steps')} (about {at_limit}). Shorten case.end_time "
        f"(at most about {longest:.3g} s at this resolution) or coarsen resolution.dx; for a "
        f"deliberately long run set guards.max_particle_steps to at least "
        f"{round_up(est['particle_steps']):.2g}",
        "case.end_time", "guards.max_particle_steps", "resolution.dx", "time.cfl")


def check_time_step(case, setup) -> None:
    """The first time step (at rest) must not be below `time.dt_min`: such a run would stop at
    its first step with guard 'dt collapse', whose diagnosis is about accelerations blowing up."""
    dt0 = setup.derived["first_dt"]
    if dt0 >= case.time.dt_min:
        return
    d = setup.derived
    raise case_error(
        case,
        f"the first time step, dt = {dt0:.3g} s at rest (time.cfl {case.time.cfl:g} x h / c0, h = "
        f"{d['h']:.3g} m, c0 = {d['c0']:.3g} m/s), is already below "
        f"{value_ref(case, 'time.dt_min')}: the run would stop at its first step with a 'dt "
        f"collapse' although nothing collapsed; lower time.dt_min below {dt0:.2g} s, or check "
        f"time.cfl and resolution.dx",
        "time.dt_min", "time.cfl", "resolution.dx")


def check_viscous_stability(case, setup) -> None:
    """With `physics.viscosity = "artificial"`, the viscosity it amounts to, nu = alpha h c0 /
    (2 (d + 2)), must keep nu dt / h^2 within the explicit limit 0.125 at the first time step (in
    2D: alpha * time.cfl at most about 1).

    See :data:`VISCOUS_LIMIT` for the source and the measurements. The variable time step does not contain the viscous limit: past it the run blows up, and the
    density guard then names the time step or the speed of sound instead of the viscosity.
    """
    if case.physics.viscosity != "artificial":
        return
    alpha = case.physics.artificial.alpha
    if alpha <= 0:
        return
    d = setup.derived
    dim = case.case.dimensions
    h, c0, dt0 = d["h"], d["c0"], d["first_dt"]
    nu = alpha * h * c0 / (2 * (dim + 2))
    number = nu * dt0 / h**2
    if number <= VISCOUS_LIMIT * (1 + 1e-9):
        return
    alpha_max = VISCOUS_LIMIT * h**2 / (dt0 * h * c0 / (2 * (dim + 2)))
    raise case_error(
        case,
        f"{value_ref(case, 'physics.artificial.alpha')} is too strong for the time step: the "
        f"artificial viscosity acts as a kinematic viscosity alpha h c0 / {2 * (dim + 2)} = "
        f"{nu:.3g} m^2/s, and at the first time step dt = {dt0:.3g} s "
        f"({value_ref(case, 'time.cfl')}) its diffusion number nu dt / h^2 = {number:.3g} "
        f"exceeds the explicit limit {VISCOUS_LIMIT:g}, which the variable time step does not "
        f"include: the run would blow up and a density guard would blame the time step; use "
        f"physics.artificial.alpha <= {_down(alpha_max):.2g} at this CFL, or lower time.cfl to "
        f"{_down(case.time.cfl * VISCOUS_LIMIT / number):.2g}",
        "physics.artificial.alpha", "time.cfl")


def _extent_text(lo, hi, axes) -> str:
    return ", ".join(f"{a} = {lo[i]:.6g} to {hi[i]:.6g} m" for i, a in enumerate(axes))


def check_gauges(case, scene) -> None:
    """Surface gauges must lie inside the tank horizontally; probes inside the tank's inner
    extent, outside every obstacle box and not below the bed profile (a beach, a submerged
    obstacle): elsewhere they never see water and record NaN for the whole run.

    The extent is the generated scene's (its walls snapped to the particle lattice), which is
    what the run samples. Points on a face are accepted.
    """
    g = case.gauges
    dim = case.case.dimensions
    lo = np.asarray(scene.tank_lower, float)
    hi = np.asarray(scene.tank_upper, float)
    axes = "xyz" if dim == 3 else "xz"
    tol = 1e-6 * case.resolution.dx
    where = (f"the tank's inner extent in the generated scene is {_extent_text(lo, hi, axes)} "
             f"(its walls on the particle lattice of resolution.dx = {case.resolution.dx:g} m)")
    generator = case.case.generator

    def fail(message, *keys):
        raise case_error(case, message, *keys)

    surface_keys = ["gauges.surface_x"] + (["gauges.surface_y"] if dim == 3 else [])
    for i in range(len(g.surface_x)):
        for d, k in enumerate(surface_keys):
            v = case.get(k)[i]
            if not lo[d] - tol <= v <= hi[d] + tol:
                fail(f"surface gauge {i + 1} is outside the tank: its {axes[d]} = {v:g} m, value "
                     f"{i + 1} of {value_ref(case, k)}, is not within {axes[d]} = {lo[d]:.6g} to "
                     f"{hi[d]:.6g} m: {where}. A gauge outside the water's reach records NaN for "
                     f"the whole run: move it inside", k)
    probe_keys = ["gauges.probe_x"] + (["gauges.probe_y"] if dim == 3 else []) + ["gauges.probe_z"]
    for i in range(len(g.probe_x)):
        point = np.array([case.get(k)[i] for k in probe_keys])
        shown = ", ".join(f"{a} = {v:g}" for a, v in zip(axes, point))
        for d, k in enumerate(probe_keys):
            if not lo[d] - tol <= point[d] <= hi[d] + tol:
                fail(f"probe {i + 1} at ({shown}) m is outside the tank: its {axes[d]} = "
                     f"{point[d]:g} m, value {i + 1} of {value_ref(case, k)}, is not within "
                     f"{axes[d]} = {lo[d]:.6g} to {hi[d]:.6g} m: {where}. A probe outside the "
                     f"water's reach records NaN for the whole run: move it inside", k)
        if scene.solids is not None:
            for j, (blo, bhi) in enumerate(np.asarray(scene.solids, float)):
                if np.all(point > blo + tol) and np.all(point < bhi - tol):
                    fail(f"probe {i + 1} at ({shown}) m lies inside obstacle {j + 1} of "
                         f"{generator}.obstacles ({_extent_text(blo, bhi, axes)}): a point inside "
                         f"a solid never has water and records NaN for the whole run; move it "
                         f"into the water, e.g. a few dx in front of a face",
                         *probe_keys, f"{generator}.obstacles")
        if scene.floor is not None:
            fx, fz = (np.asarray(a, float) for a in scene.floor)
            bed = float(np.interp(point[0], fx, fz))
            if point[-1] < bed - tol:
                fail(f"probe {i + 1} at ({shown}) m lies below the bed: the bed profile of "
                     f"[{generator}] (beach and obstacle) is at z = {bed:.6g} m at x = "
                     f"{point[0]:g} m, so gauges.probe_z = {point[-1]:g} m is inside the solid "
                     f"and records NaN for the whole run; put it above the bed",
                     *probe_keys)


#: the checks in the order :func:`check_setup` makes them (their docstrings' first paragraphs are
#: listed in docs/case_reference.md)
CHECKS = (check_time_step, check_viscous_stability, check_run_length, check_gauges)


def check_setup(case, setup, end_time: float | None = None) -> None:
    """Every check of this module, the most basic first; called at the end of
    :func:`pysphysics.assemble.build` (``end_time``: the run's end when it is not
    ``case.end_time``, e.g. ``--end-time``)."""
    check_time_step(case, setup)
    check_viscous_stability(case, setup)
    check_run_length(case, setup, end_time)
    check_gauges(case, setup.scene)

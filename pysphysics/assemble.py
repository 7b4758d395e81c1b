"""Assembling a run from a case: the scene, the particles in their initial state, the scheme,
the integrator, the guards and the simulation, with the derived values ``pysphysics check``
prints.

``build(case)`` is the one place that reads the case's choices and hands them to the core: the
generator (:mod:`pysphysics.cases`) makes the particle positions, :mod:`pysphysics.derived` gives
h, the particle mass, c0, B and the wall layers, the registries give the compiled methods, and the
initial density is the hydrostatic equilibrium of the weakly-compressible fluid (for the walls
next to the water too). :mod:`pysphysics.plausibility` then refuses a case that would run for
years, probe outside the tank or fail at its first step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .backends import BackendUnavailable, backend_problem, make_backend
from .boundaries.damping import DampingZone
from .boundaries.models import BOUNDARY_MODELS
from .bodies import FloatingBodies, FloatingBody, FloatingBody3D
from .boundaries.motion import MovingBoundaries, tank_motion
from .boundaries.wavemakers import wavemaker
from .cases import GENERATORS
from .cases.bodies import (body_particles, ghost_points, remove_displaced, shapes_from, snapped,
                           turned)
from .cases.geometry import distance_to_box
from .derived import HEADROOM, particle_mass, smoothing_length, wall_layers
from .eos import hydrostatic_density, speed_of_sound, tait_b
from .filters import DENSITY_FILTERS
from .guards import Bounds, Guards
from .integrators import INTEGRATORS, make_integrator
from .io.casefile import case_error, value_origin
from .io.keys import format_value
from .kernels import support_radius
from .memory import run_bytes
from .neighbour_lists import NEIGHBOUR_SEARCHES, VerletCells
from .neighbours import CellList
from .particles import MOTION_REF, ParticleSet
from .scheme import Scheme
from .solver import Simulation, TimeStepControl
from .terms import DENSITY_DIFFUSIONS, VISCOSITIES


@dataclass
class Setup:
    """Everything a run needs, built once from the case."""

    case: object
    scene: object
    particles: ParticleSet
    scheme: Scheme
    simulation: Simulation
    derived: dict
    #: the imposed motion of the whole tank (``[tank_motion]``), None when it stands still
    tank_motion: object = None
    #: the floating bodies (``[floating]``) with their shapes, None when there are none
    bodies: object = None
    body_shapes: tuple = ()

    def fluid_outside_tank(self, fluid=None) -> int:
        """Fluid particles outside the tank's walls (above the walls counts as outside), of
        all the fluid or of the fluid particles at indices ``fluid``."""
        p = self.particles
        wall = self.derived["wall_layers"] * self.case.resolution.dx
        lo = self.scene.tank_lower - wall
        hi = self.scene.tank_upper + wall
        pos = p.pos[:, : p.n_fluid] if fluid is None else p.pos[:, fluid]
        inside = np.all((pos >= lo[:, None]) & (pos <= hi[:, None]), axis=0)
        return int(pos.shape[1] - inside.sum())


def _generator_arguments(case, dim, dx, layers, paddle_retreat=0.0):
    name = case.case.generator
    table = getattr(case, name)
    args = {k: v for k, v in table.to_dict().items()}
    if dim == 2:
        args = {k: v for k, v in args.items() if k not in ("tank_width", "column_depth")}
    if name == "wavetank":
        args = {k: v for k, v in args.items() if k not in ("damping_length", "damping_rate")}
        args["paddle_retreat"] = paddle_retreat
        if case.wavemaker.paddle == "flap":  # a hinge above the bed stands on a fixed sill
            args["sill_height"] = max(-case.wavemaker.hinge_depth, 0.0)
    return name, dict(dim=dim, dx=dx, layers=layers, **args)


def initial_wall_density(boundary, scene, support, rho0, b, gamma, g):
    """Hydrostatic density for wall particles next to the initial water, rho0 elsewhere (the
    initial state of dynamic boundaries, Crespo et al. 2007).

    Walls in contact with the water continue its hydrostatic pressure, so the start is balanced;
    walls far from it stay at rho0, or a wave arriving later would meet a wall already pushing.
    """
    near = distance_to_box(boundary, scene.wet_lower, scene.wet_upper) <= support
    rho = np.full(len(boundary), rho0)
    depth = np.maximum(scene.water_level - boundary[near, -1], 0.0)  # walls above the water: rho0
    rho[near] = hydrostatic_density(depth, rho0, b, gamma, g)
    return rho


def check_backend(case) -> None:
    """Refuse a backend this machine cannot run (``run.backend``, or ``--backend``): a
    :class:`~pysphysics.io.casefile.CaseError` (exit 2) naming the key and what is missing, with
    how to install it. The cpu backend is always there (nothing is imported for it)."""
    name = case.run.backend
    if name == "cpu":
        return
    problem = backend_problem(name)
    if problem:
        raise case_error(case, f"run.backend = {format_value(name)}: {problem}", "run.backend")


def make_case_backend(case):
    """The backend the case runs on (``run.backend``): None for the cpu, whose
    :class:`~pysphysics.backends.cpu.CpuBackend` the Simulation makes itself (no GPU package
    imported), else the one :func:`pysphysics.backends.make_backend` makes. Raises
    :class:`~pysphysics.io.casefile.CaseError` when this machine cannot run it."""
    check_backend(case)
    name = case.run.backend
    if name == "cpu":
        return None
    try:
        return make_backend(name)
    except BackendUnavailable as e:
        raise case_error(case, f"run.backend = {format_value(name)}: {e}", "run.backend") from None


def backend_text(case, device: str | None = None) -> str:
    """``cuda on <device> (from --backend cuda)``: the backend, where it came from, and the
    precision of the pair loop (``physics.precision``, with where it came from), for
    ``pysphysics check`` and the run's log."""
    name, precision = case.run.backend, case.physics.precision

    def note(path):
        origin = value_origin(case, path)
        if origin == "default":
            return f"the default on {name}" if path == "physics.precision" else "the default"
        if origin == "file":
            return f"{path} in the case file"
        return f"from {origin.source}"

    where = f" on {device}" if device else ""
    return (f"{name}{where} ({note('run.backend')}); pair loop in {precision} "
            f"({note('physics.precision')})")


def build(case, offset=None, end_time: float | None = None) -> Setup:
    """Generate the particles and compose the scheme the case asks for (the whole scene translated
    by ``offset`` metres when given); ``end_time`` is the run's end when it is not
    ``case.end_time`` (``--end-time``): the run length is estimated and checked to it.
    Raises :class:`~pysphysics.io.casefile.CaseError` for a case refused once it is built
    (:mod:`pysphysics.plausibility`)."""
    end = case.case.end_time if end_time is None else end_time
    backend = make_case_backend(case)  # first: a backend this machine lacks is refused at once
    dim = case.case.dimensions
    dx = case.resolution.dx
    h = smoothing_length(case)
    mass = particle_mass(case)
    layers = wall_layers(case)
    motion, wave = (wavemaker(case) if case.case.generator == "wavetank" else (None, {}))
    gen_name, gen_args = _generator_arguments(case, dim, dx, layers,
                                              wave.get("paddle_retreat", 0.0))
    scene = GENERATORS[gen_name](**gen_args)
    if offset is not None:
        if motion is not None:
            raise ValueError("a wave tank cannot be shifted")
        scene = scene.shifted(offset)
    moving_tank = None
    if case.case.generator != "wavetank":
        moving_tank = tank_motion(case, scene.tank_lower, scene.tank_upper)
    if moving_tank is not None:  # every wall moves with the tank: motion 0
        scene.boundary_motion = np.zeros(len(scene.boundary), dtype=np.int64)
        motion = moving_tank
    shapes = body_shapes(case)
    properties = body_properties(case, shapes)
    heels = [math.radians(a) for a in case.floating.heel] or [0.0] * len(shapes)
    if shapes:  # the bodies' particles join the walls, with the motions after the tank's or paddle's
        first = 0 if motion is None else 1
        turns = [(a, c) if a else None for a, c in zip(heels, properties[3])]
        add_bodies(scene, shapes, dx, layers, first, turns)

    fl = case.fluid
    c0 = speed_of_sound(fl.c0_coefficient, fl.gravity, scene.water_height)
    b = tait_b(fl.rho0, c0, fl.gamma)
    rho_fluid = hydrostatic_density(scene.water_level - scene.fluid[:, -1], fl.rho0, b, fl.gamma,
                                    fl.gravity)
    support = support_radius(case.physics.kernel) * h
    rho_wall = initial_wall_density(scene.boundary, scene, support, fl.rho0, b, fl.gamma, fl.gravity)
    particles = ParticleSet.from_blocks(scene.fluid, scene.boundary, rho_fluid, rho_wall,
                                        mass)
    motions = None
    body_class = FloatingBody if dim == 2 else FloatingBody3D
    down = np.zeros(dim)
    down[-1] = -case.fluid.gravity
    bodies = [body_class(name=f"body {k + 1} ({s.kind})", motion_id=k + (motion is not None),
                         centre=c, mass=m, inertia=i, free=f, gravity=down, spring=sp, hinge=hg)
              for k, (s, m, i, f, c, sp, hg) in enumerate(zip(
                  shapes, *properties, *body_constraints(case, shapes)))]
    if motion is not None or bodies:
        motions = MovingBoundaries(([motion] if motion is not None else []) + bodies)
        MovingBoundaries.tag(particles, scene.boundary_motion)
    for body, heel in zip(bodies, heels):  # heeled: turned from its rest (upright) positions
        if heel:
            body.angle = heel
            own = particles.n_fluid + np.flatnonzero(scene.boundary_motion == body.motion_id)
            rest = particles.extras[MOTION_REF][:, own].T
            particles.pos[:, own] = turned(rest, heel, body.centre).T

    ph = case.physics
    wall_model = BOUNDARY_MODELS[case.boundaries.model]
    # Each method's parameters as the case gives them, read through its registry: the parameters of
    # a method not selected are not in the compiled loop (0 by convention in the Scheme).
    visc = VISCOSITIES.parameters_of(case)
    sps = {k: visc[k] for k in ("smagorinsky", "blin") if k in visc}
    every = DENSITY_FILTERS.parameters_of(case).get("every")
    scheme = Scheme(dim=dim, kernel=ph.kernel, viscosity=ph.viscosity, h=h,
                    alpha=visc.get("alpha", 0.0), beta=visc.get("beta", 0.0),
                    wall_viscosity_factor=visc.get("wall_factor", 1.0),
                    nu=visc.get("kinematic_viscosity", 0.0), sps_delta=dx, **sps,
                    precision=ph.precision, density_filter=ph.density_filter,
                    **({"filter_every": every} if every is not None else {}),
                    diffusion=ph.density_diffusion,
                    delta=DENSITY_DIFFUSIONS.parameters_of(case).get("delta", 0.0),
                    c0=c0, rho0=fl.rho0, g=fl.gravity, gamma=fl.gamma,
                    wall_continuity=wall_model.data["wall_continuity"])
    walls = None
    if wall_model.data["wall_pass"] is not None:
        walls = wall_model.data["wall_pass"].for_scene(scene, particles.n_fluid, scheme.kernel_id,
                                                       h, scheme.kernel_alpha, fl.rho0, support)
        for shape, body in zip(shapes, bodies):  # their ghosts through their own surface
            own = np.flatnonzero(scene.boundary_motion == body.motion_id)
            walls.add_body(particles.n_fluid + own, ghost_points(shape, scene.boundary[own]),
                           body.motion_id)
    integrator = make_integrator(case.time.integrator,
                                 **INTEGRATORS.parameters_of(case, case.time.integrator))

    wall = layers * dx
    lower = scene.tank_lower - wall - support
    upper = scene.tank_upper + wall + support
    upper[-1] += HEADROOM * (scene.tank_upper[-1] - scene.tank_lower[-1])
    lower = np.minimum(lower, scene.boundary.min(axis=0) - support)  # e.g. the bed behind a paddle
    if moving_tank is not None:  # the domain holds the tank wherever its motion takes it
        swept_lo, swept_hi = moving_tank.swept_box(scene.boundary.T, support)
        lower = np.minimum(lower, swept_lo)
        upper = np.maximum(upper, swept_hi + (upper - scene.tank_upper - wall - support))
    if case.run.neighbour_search == "verlet_list":
        skin = NEIGHBOUR_SEARCHES.parameters_of(case, "verlet_list")["skin"] * h
        cells = VerletCells(lower, upper, support, skin)
    else:
        cells = CellList(lower, upper, support)
    gravity = np.zeros(dim)
    gravity[-1] = -fl.gravity
    control = TimeStepControl(cfl=case.time.cfl, h=h, dt_min=case.time.dt_min)
    guards = build_guards(case, scene, lower, upper, dx, paddle=None if moving_tank else motion,
                          frame=moving_tank)
    damping = None
    if case.case.generator == "wavetank" and case.wavetank.damping_length > 0:
        tank = case.wavetank
        rate = tank.damping_rate or 2 * math.pi / case.wavemaker.period
        damping = DampingZone(scene.tank_upper[0] - tank.damping_length, scene.tank_upper[0], rate)
        wave["damping"] = {"x0": damping.x0, "x1": damping.x1, "rate": rate}
    floating = None
    if bodies:
        floating = FloatingBodies(bodies, scheme, scene.tank_lower, scene.tank_upper, 0.5 * dx)
    try:
        sim = Simulation(particles, scheme, cells, integrator, control, rho0=fl.rho0, tait_b=b,
                         gamma=fl.gamma, c0=c0, gravity=gravity, guards=guards, motions=motions,
                         damping=damping, walls=walls, bodies=floating,
                         **({} if backend is None else {"backend": backend}))
    except BackendUnavailable as e:  # a choice of the case the backend does not run (its key)
        raise case_error(case, f"run.backend = {format_value(case.run.backend)}: {e}",
                         "run.backend") from None

    # At rest the acceleration is g and the sound speed c0: the first step's value.
    dt0 = control(fl.gravity, c0 * (rho_fluid.max() / fl.rho0) ** (0.5 * (fl.gamma - 1)), 0.0)
    derived = {
        "fluid_particles": particles.n_fluid,
        "boundary_particles": particles.n_boundary,
        "wall_layers": layers,
        "h": h,
        "c0": c0,
        "tait_B": b,
        "water_height_for_c0": scene.water_height,
        "particle_mass": float(mass),
        "first_dt": dt0,
        "end_time": end,
        "steps_to_end_estimate": (int(math.ceil(end / dt0)) if math.isfinite(end / dt0)
                                  else math.inf),
        "rate_evaluations_per_step": integrator.evaluations_per_step,
        "memory_MiB": run_bytes(sim) / 2**20,
        "cells": [int(c) for c in cells.ncell],
        "pair_loop_terms": scheme.terms(),
        "backend": case.run.backend,
        "precision": scheme.precision,
    }
    describe_device = getattr(backend, "describe", None)
    if describe_device is not None:  # the device a non-cpu backend runs on
        derived["device"] = describe_device()
    if wave:
        derived["wavemaker"] = wave
    if moving_tank is not None:
        derived["tank_motion"] = tank_description(moving_tank)
    if bodies:
        derived["floating_bodies"] = [
            {"name": bd.name, "centre": [float(v) for v in bd.centre], "size": list(s.size),
             "mass": bd.mass, "inertia": np.asarray(bd.inertia).tolist(), "free": bd.free,
             "particles": int(np.count_nonzero(scene.boundary_motion == bd.motion_id)),
             "spring": None if bd.spring is None else {
                 "stiffness": bd.spring[0], "anchor": [float(v) for v in bd.spring[1]],
                 "rest_length": bd.spring[2], "slack": bd.spring[3]},
             "hinge": None if bd.hinge is None else [float(v) for v in bd.hinge],
             "draft_archimedes": archimedes_draft(s, bd.mass, fl.rho0)}
            for s, bd in zip(shapes, bodies)]
    setup = Setup(case, scene, particles, scheme, sim, derived, tank_motion=moving_tank,
                  bodies=floating, body_shapes=tuple(shapes))
    # What needs the scene and the first step: run length, gauges inside the tank, a first step
    # above dt_min, a viscosity the step can carry. Raises CaseError (exit 2), before any step.
    from .plausibility import check_setup

    check_setup(case, setup, None if end == case.case.end_time else end)
    return setup


def body_shapes(case) -> list:
    """The case's floating bodies' shapes (``[floating]``), sides snapped to the lattice."""
    fl = case.floating
    mesh = case.path(fl.mesh_file) if fl.mesh_file else None
    shapes = shapes_from(lambda key: getattr(fl, key), case.case.dimensions, mesh)
    return [snapped(s, case.resolution.dx) for s in shapes]


def body_properties(case, shapes) -> tuple[list, list, list, list]:
    """(masses, inertias, free degrees, centres of mass) of the bodies: given, or from the
    density and shape. A centre of mass given as its height KG above the keel (2D) lies on the
    vertical through the shape's centre; a uniform inertia is then taken about it (parallel axes,
    I = I_centroid + M e^2)."""
    fl = case.floating
    n = len(shapes)
    given_mass = list(fl.mass) or [0.0] * n
    given_inertia = list(fl.inertia) or [0.0] * n
    given_kg = list(fl.cog_above_keel) or [0.0] * n
    masses = [m if m > 0 else rho * s.volume for m, rho, s in zip(given_mass, fl.density, shapes)]
    centres, inertias = [], []
    for s, m, i, kg in zip(shapes, masses, given_inertia, given_kg):
        centroid = np.asarray(s.centre, dtype=float) + _centroid_offset(s)
        centre = centroid.copy()
        if kg > 0:
            centre[-1] = s.lower()[-1] + kg
        centres.append(centre)
        e = float(centre[-1] - centroid[-1])
        inertias.append(i if i > 0 else s.inertia(m) + (m * e * e if e else 0.0))
    free = fl.free.split() or ["xzr" if case.case.dimensions == 2 else "xyzr"] * n
    return masses, inertias, free, centres


def _centroid_offset(shape) -> np.ndarray:
    """The uniform shape's centroid relative to its centre (a mesh's centre is its centroid)."""
    offset = getattr(shape, "centroid_offset", None)
    return np.zeros(shape.dim) if offset is None else offset()


def body_constraints(case, shapes) -> tuple[list, list]:
    """(springs, hinges) of the bodies: (k, anchor, rest length) or None, a point or None."""
    fl = case.floating
    n = len(shapes)
    springs, hinges = [None] * n, [None] * n
    for k, s in enumerate(shapes):
        if fl.spring_stiffness and fl.spring_stiffness[k] > 0:
            anchor = np.array([fl.spring_anchor_x[k], fl.spring_anchor_z[k]])
            rest = (fl.spring_length[k] if fl.spring_length
                    else float(np.hypot(*(np.asarray(s.centre) - anchor))))
            springs[k] = (float(fl.spring_stiffness[k]), anchor, float(rest),
                          bool(fl.spring_slack))
        if fl.hinge_x:
            hinges[k] = np.array([fl.hinge_x[k], fl.hinge_z[k]])
    return springs, hinges


def archimedes_draft(shape, mass: float, rho0: float) -> float:
    """The draft (m) at which a body upright in still water displaces its own mass M / rho0: for a
    box that volume over its waterplane area; for a cylinder (2D) the depth of the circular
    segment, for a sphere of the spherical cap, of that volume (bisection). NaN when it sinks."""
    displaced = mass / rho0
    if displaced >= shape.volume or shape.kind == "mesh":  # a mesh's: not computed
        return math.nan
    if shape.kind == "box" and not getattr(shape, "bilge_radius", 0.0):
        return displaced / float(np.prod(shape.size[: shape.dim - 1]))
    if shape.kind == "box":  # rounded bilges: the area below draft d, by bisection
        r, beam = shape.bilge_radius, shape.size[0]
        z = (np.arange(400) + 0.5) / 400  # midpoints of [0, 1], scaled to [0, min(d, r)]

        def submerged(d):
            low = min(d, r)
            # each bilge leaves out r - sqrt(r^2 - (r - z)^2) of the width at height z < r
            cut = np.sum(r - np.sqrt(np.maximum(r * r - (r - z * low) ** 2, 0.0))) * low / 400
            return beam * d - 2.0 * cut

        lo, hi = 0.0, shape.size[1]
        for _ in range(60):
            d = 0.5 * (lo + hi)
            lo, hi = (d, hi) if submerged(d) < displaced else (lo, d)
        return 0.5 * (lo + hi)
    r = shape.radius

    def submerged(d):
        if shape.dim == 2:
            theta = 2 * math.acos(1 - d / r)
            return 0.5 * r * r * (theta - math.sin(theta))
        return math.pi * d * d * (3 * r - d) / 3.0

    lo, hi = 0.0, 2 * r
    for _ in range(60):
        d = 0.5 * (lo + hi)
        lo, hi = (d, hi) if submerged(d) < displaced else (lo, d)
    return 0.5 * (lo + hi)


def add_bodies(scene, shapes, dx: float, layers: int, first_motion: int, turns=None) -> None:
    """Put the bodies' particles into the scene's walls (motion ``first_motion`` + k for body k)
    at rest (upright), and take out the water they displace where they start (``turns``: per body
    None or (angle rad, pivot), a 2D body heeled about its centre of mass)."""
    parts = [body_particles(s, dx, layers) for s in shapes]
    motion = (np.full(len(scene.boundary), -1, dtype=np.int64) if scene.boundary_motion is None
              else np.asarray(scene.boundary_motion, dtype=np.int64))
    ids = [np.full(len(pts), first_motion + k, dtype=np.int64) for k, pts in enumerate(parts)]
    scene.fluid = remove_displaced(scene.fluid, shapes, dx, turns)
    scene.boundary = np.concatenate([scene.boundary, *parts])
    scene.boundary_motion = np.concatenate([motion, *ids])


def tank_description(tank) -> dict:
    """What ``pysphysics check`` prints of a tank motion: each signal's kind and size."""
    out = {"pivot": [float(v) for v in tank.pivot]}
    for name, sig, unit in (("sway", tank.sway, 1.0), ("roll", tank.roll, 180.0 / math.pi)):
        if sig is None:
            continue
        if hasattr(sig, "period"):
            out[name] = {"amplitude": sig.amplitude * unit, "period": sig.period,
                         "stop_time": sig.stop_time}
        else:
            out[name] = {"file": sig.source, "extent": [v * unit for v in sig.extent]}
    return out


def build_guards(case, scene, lower, upper, dx, paddle=None, frame=None) -> Guards:
    """Per-step checks: density band, domain box, walls (a fluid particle more than dx/2 behind a
    tank face, below the top of the walls, below the scene's floor profile or behind the paddle
    face, has penetrated). ``frame``: a moving tank's motion; its walls are checked in its
    frame."""
    g = case.guards
    floor = {} if scene.floor is None else {"floor_x": np.asarray(scene.floor[0], float),
                                            "floor_z": np.asarray(scene.floor[1], float)}
    if scene.solids is not None:
        floor["solids"] = np.ascontiguousarray(scene.solids, dtype=float)
    bounds = Bounds(domain_lower=np.asarray(lower, float), domain_upper=np.asarray(upper, float),
                    wall_lower=scene.tank_lower.astype(float), wall_upper=scene.tank_upper.astype(float),
                    wall_top=float(scene.tank_upper[-1]), tolerance=0.5 * dx, **floor)
    return Guards(bounds, case.fluid.rho0, g.density_min, g.density_max, g.on_escape, paddle=paddle,
                  frame=frame)


def describe(setup: Setup) -> str:
    """Human-readable derived values, as ``pysphysics check`` prints them."""
    from .io.rules import THROUGHPUT
    from .plausibility import duration_text, run_estimate

    d = setup.derived
    run = run_estimate(setup, d.get("end_time"))
    lines = [
        f"particles        {d['fluid_particles'] + d['boundary_particles']}  "
        f"(fluid {d['fluid_particles']}, boundary {d['boundary_particles']} in "
        f"{d['wall_layers']} wall layers)",
        f"h                {d['h']:.6g} m  (support 2h = {2 * d['h']:.6g} m)",
        f"c0               {d['c0']:.6g} m/s  (H = {d['water_height_for_c0']:.6g} m)",
        f"B (Tait)         {d['tait_B']:.6g} Pa",
        f"particle mass    {d['particle_mass']:.6g} kg" + (" per m" if len(d['cells']) == 2 else ""),
        f"first dt         {d['first_dt']:.4g} s  (at rest: CFL h / c0)",
        f"steps to end     ~{d['steps_to_end_estimate']}  (at the first dt; "
        f"{d['rate_evaluations_per_step']} rate evaluation(s) per step)",
        f"run length       ~{run['particle_steps']:.3g} particle-steps, about "
        f"{duration_text(run['seconds'])} at {THROUGHPUT:,.0f} particle-steps/s (limit "
        f"guards.max_particle_steps = {setup.case.guards.max_particle_steps:.3g})",
        f"memory           {d['memory_MiB']:.1f} MiB",
        f"cell grid        {' x '.join(map(str, d['cells']))}",
        f"backend          {backend_text(setup.case, d.get('device'))}",
        "pair loop        " + "; ".join(d["pair_loop_terms"]),
    ]
    w = d.get("wavemaker")
    if w and w["motion"] == "regular":
        lines.append(
            f"wavemaker        {w['paddle']}: T = {w['period']:.4g} s, kh = {w['kh']:.4g}, "
            f"L = {w['wavelength']:.4g} m, stroke S = {w['stroke']:.4g} m -> H = "
            f"{w['target_height']:.4g} m (H/S = {w['transfer_function']:.4g}, Biesel)"
            + (f", 2nd-order amplitude {w['second_order_amplitude']:.3g} m"
               if w["second_order_amplitude"] else ""))
    elif w:
        lines.append(f"wavemaker        {w['paddle']} driven by a motion file")
    for body in d.get("floating_bodies", ()):
        per = " per m" if len(d["cells"]) == 2 else ""
        inertia = body["inertia"]
        if np.ndim(inertia) == 0:
            inertia = f"{inertia:.4g}"
        elif np.ndim(inertia) == 1:
            inertia = "(" + ", ".join(f"{v:.4g}" for v in inertia) + ")"
        else:  # a mesh body's tensor: its diagonal
            inertia = "tensor, diagonal (" + ", ".join(f"{v:.4g}" for v in np.diag(inertia)) + ")"
        lines.append(f"floating body    {body['name']}: {body['particles']} particles, mass "
                     f"{body['mass']:.4g} kg{per}, inertia {inertia} kg m^2{per}, free in "
                     f"{body['free'] if body['hinge'] is None else 'r about the hinge'}; "
                     f"Archimedes draft {body['draft_archimedes']:.4g} m"
                     + (f"; spring k = {body['spring']['stiffness']:.4g} N/m to "
                        f"({body['spring']['anchor'][0]:.4g}, {body['spring']['anchor'][1]:.4g}) m, "
                        f"rest length {body['spring']['rest_length']:.4g} m"
                        + (" (slack: pulls only)" if body["spring"]["slack"] else "")
                        if body["spring"] else "")
                     + (f"; hinge at ({body['hinge'][0]:.4g}, {body['hinge'][1]:.4g}) m"
                        if body["hinge"] else ""))
    tm = d.get("tank_motion")
    if tm:
        parts = []
        for name, unit in (("sway", "m"), ("roll", "deg")):
            sig = tm.get(name)
            if sig is None:
                continue
            if "file" in sig:
                parts.append(f"{name} from {sig['file']} ({sig['extent'][0]:.4g} .. "
                             f"{sig['extent'][1]:.4g} {unit})")
            else:
                stop = (f", stops at t = {sig['stop_time']:.4g} s"
                        if math.isfinite(sig["stop_time"]) else "")
                parts.append(f"{name} {sig['amplitude']:.4g} {unit}, T = {sig['period']:.4g} s"
                             + stop)
        pivot = ", ".join(f"{v:.4g}" for v in tm["pivot"])
        lines.append(f"tank motion      {'; '.join(parts)} (pivot {pivot} m)")
    if w and "damping" in w:
        z = w["damping"]
        lines.append(f"damping zone     x = {z['x0']:.4g} .. {z['x1']:.4g} m, peak rate "
                     f"{z['rate']:.4g} 1/s")
    return "\n".join(lines)

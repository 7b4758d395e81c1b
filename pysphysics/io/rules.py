"""The domain rules of case files: what must hold between keys (a dam-break column inside its tank,
a resolution that resolves the water, a wave the theory can make), the size check that refuses a
case the machine cannot hold, and the plausible ranges of physical values.

Each rule is a function ``rule(v)`` that reads resolved values with ``v["section.key"]``, formats
references with ``v.ref("section.key")`` and calls ``v.fail(message, *keys)`` (error) or
``v.warn(message)``; its docstring's first line appears in the case reference. The declarations
(:mod:`pysphysics.io.schema`) attach each rule to its table.
"""

from __future__ import annotations

import math

import numpy as np

from ..derived import min_wall_layers
# the size texts and the memory reading are the numpy core's (pysphysics.post.sph_numpy, which
# the ParaView filters import without numba): one implementation for the solver, the
# post-processing limits and ParaView. available_memory_bytes is looked up here at each call,
# so tests can monkeypatch it.
from ..post.sph_numpy import available_memory as available_memory_bytes
from ..post.sph_numpy import bytes_text, count_text
from .gauges import parse_normals
from ..kernels import support_radius
from .keys import format_number

#: a water dimension must span at least this many particle spacings
MIN_PARTICLES_ACROSS = 4


# --------------------------------------------------------------------------
# cross-field rules
# --------------------------------------------------------------------------
def rule_dambreak_fits(v) -> None:
    """The water column must fit inside the tank: column_width <= tank_length, column_height < tank_height, and in 3D column_depth <= tank_width."""
    if v["dambreak.column_x"] + v["dambreak.column_width"] > v["dambreak.tank_length"] * (1 + 1e-12):
        where = ("the column stands against the left wall" if v["dambreak.column_x"] == 0 else
                 f"the column starts at {v.ref('dambreak.column_x')}")
        v.fail(f"the water column is longer than the tank: {v.ref('dambreak.column_width')} is greater "
               f"than {v.ref('dambreak.tank_length')}; {where} and must fit inside the tank",
               "dambreak.column_width", "dambreak.tank_length", "dambreak.column_x")
    if v["dambreak.column_height"] >= v["dambreak.tank_height"]:
        v.fail(f"the water column is not lower than the tank walls: {v.ref('dambreak.column_height')} "
               f"must be less than {v.ref('dambreak.tank_height')}",
               "dambreak.column_height", "dambreak.tank_height")
    if v["case.dimensions"] == 3 and v["dambreak.column_depth"] > v["dambreak.tank_width"]:
        v.fail(f"in this 3D case the water column is wider than the tank: "
               f"{v.ref('dambreak.column_depth')} is greater than {v.ref('dambreak.tank_width')}",
               "dambreak.column_depth", "dambreak.tank_width")


def rule_dambreak_obstacles(v) -> None:
    """Obstacles come as 4 (2D) or 6 (3D) numbers per box, each min < max, inside the tank, not overlapping the water column, and each side at least as thick as the wall layers (layers * dx), so fluid on one side does not feel the other through it."""
    obs = v["dambreak.obstacles"]
    if not obs:
        return
    dim = v["case.dimensions"]
    per = 2 * dim
    names = ["x", "y", "z"] if dim == 3 else ["x", "z"]
    if len(obs) % per:
        v.fail(f"{v.ref('dambreak.obstacles')} has {len(obs)} values: each box takes {per} "
               f"({', '.join(f'{n}min, {n}max' for n in names)}) in {dim}D", "dambreak.obstacles",
               "case.dimensions")
    tank = [v["dambreak.tank_length"]] + ([v["dambreak.tank_width"]] if dim == 3 else []) + [
        v["dambreak.tank_height"]]
    col_lo = [v["dambreak.column_x"]] + [0.0] * (dim - 1)
    col_hi = [v["dambreak.column_x"] + v["dambreak.column_width"]] + (
        [v["dambreak.column_depth"]] if dim == 3 else []) + [v["dambreak.column_height"]]
    hf, dx = v["resolution.h_factor"], v["resolution.dx"]
    thick = (v["boundaries.layers"] or min_wall_layers(hf, v["physics.kernel"])) * dx
    for b in range(len(obs) // per):
        box = obs[b * per:(b + 1) * per]
        lo, hi = box[0::2], box[1::2]
        label = f"obstacle {b + 1} of {v.ref('dambreak.obstacles')}"
        for n, a, c, t in zip(names, lo, hi, tank):
            if not a < c:
                v.fail(f"{label}: {n}min = {format_number(a)} must be less than {n}max = {format_number(c)}",
                       "dambreak.obstacles")
            if a < 0 or c > t * (1 + 1e-12):
                v.fail(f"{label} reaches outside the tank along {n} (0 to {format_number(t)} m)",
                       "dambreak.obstacles")
            if c - a < thick * (1 - 1e-9):
                v.fail(f"{label} is {format_number(c - a)} m thick along {n}, thinner than the wall layers "
                       f"({format_number(thick)} m = layers * dx): fluid on one side would feel the fluid on "
                       f"the other through it; make it thicker or refine resolution.dx",
                       "dambreak.obstacles", "resolution.dx")
        if all(a < ch and c > cl for a, c, cl, ch in zip(lo, hi, col_lo, col_hi)):
            v.fail(f"{label} overlaps the water column", "dambreak.obstacles",
                   "dambreak.column_x", "dambreak.column_width")


def _check_resolved(v, paths: list[str]) -> None:
    dx = v["resolution.dx"]
    for p in paths:
        n = v[p] / dx
        if n < MIN_PARTICLES_ACROSS * (1.0 - 1e-9):
            v.fail(f"{v.ref('resolution.dx')} is too coarse for the geometry: {v.ref(p)} is only "
                   f"{n:.3g} particle spacings, at least {MIN_PARTICLES_ACROSS} are needed; use "
                   f"resolution.dx <= {format_number(v[p] / MIN_PARTICLES_ACROSS)} m", "resolution.dx", p)


def rule_dambreak_resolution(v) -> None:
    """dx must resolve the water: column_width, column_height (and column_depth in 3D) must each span at least 4 particle spacings."""
    paths = ["dambreak.column_width", "dambreak.column_height"]
    if v["case.dimensions"] == 3:
        paths.append("dambreak.column_depth")
    _check_resolved(v, paths)


def rule_still_water_fits(v) -> None:
    """The water must stay below the top of the walls: water_depth < tank_height."""
    if v["still_water.water_depth"] >= v["still_water.tank_height"]:
        v.fail(f"the water is not lower than the tank walls: {v.ref('still_water.water_depth')} must "
               f"be less than {v.ref('still_water.tank_height')}",
               "still_water.water_depth", "still_water.tank_height")


def rule_still_water_resolution(v) -> None:
    """dx must resolve the water: water_depth, tank_length (and tank_width in 3D) must each span at least 4 particle spacings."""
    paths = ["still_water.water_depth", "still_water.tank_length"]
    if v["case.dimensions"] == 3:
        paths.append("still_water.tank_width")
    _check_resolved(v, paths)


def rule_wall_layers(v) -> None:
    """With boundaries.layers > 0, the walls (layers * dx thick) must cover the kernel support 2h = 2 * h_factor * dx."""
    layers = v["boundaries.layers"]
    if layers == 0:
        return
    hf, dx = v["resolution.h_factor"], v["resolution.dx"]
    kernel = v["physics.kernel"]
    need = min_wall_layers(hf, kernel)
    if layers < need:
        v.fail(f"walls thinner than the kernel support: {v.ref('boundaries.layers')} with "
               f"{v.ref('resolution.dx')} gives walls {format_number(layers * dx)} m thick, less than the kernel "
               f"support {support_radius(kernel):g}h = "
               f"{format_number(support_radius(kernel) * hf * dx)} m of {v.ref('physics.kernel')} "
               f"with {v.ref('resolution.h_factor')}; use at least "
               f"{need} layers, or 0 to choose automatically", "boundaries.layers",
               "resolution.dx", "resolution.h_factor", "physics.kernel")


# --------------------------------------------------------------------------
# size of the case: refuse what cannot be allocated, before allocating it
# --------------------------------------------------------------------------
#: memory assumed per particle by the size check: a deliberate upper bound (the solver's float64
#: arrays plus its work buffers take about 200-300 bytes per particle)
BYTES_PER_PARTICLE = 400

#: particle Ids are written to disk as int32
MAX_PARTICLES = 2**31 - 1

#: default of guards.max_particle_steps, the longest run (particles x steps) accepted without being
#: asked for: about 28 h at THROUGHPUT; the slowest documented run (the flap at kh = 0.5 of
#: docs/waves.md, ~2 h of one core) is well inside it, a case that would run for years is not
MAX_PARTICLE_STEPS = 1e11

#: particle-steps per second assumed when a run's wall time is estimated before it starts: what
#: the default symplectic scheme reaches on 2 cores (0.9-1.3e6, docs/performance.md)
THROUGHPUT = 1e6


def _lattice(extent: float, dx: float) -> float | int:
    n = extent / dx
    return round(n) if math.isfinite(n) else math.inf


def estimate_particles(dx: float, layers: int, tank: tuple[float, ...],
                       water: tuple[float, ...]) -> tuple[float | int, float | int]:
    """``(fluid, wall)`` particle counts of a box of water in an open-topped tank, both given by
    their inner extents per dimension (vertical last), with ``layers`` wall layers of spacing dx.

    The counts are those of the lattice the generators build: ``round(extent/dx)`` particles per
    water dimension, and the wall lattice around the tank (bed and side walls, corners filled, no
    lid) minus its inside, i.e. about ``layers * (bed + side walls) / dx^(dim-1)``.  Exact Python
    integers, or ``math.inf`` when ``extent/dx`` overflows.
    """
    nw = [_lattice(e, dx) for e in water]
    nt = [_lattice(e, dx) for e in tank]
    if math.inf in nw or math.inf in nt:
        return math.inf, math.inf
    fluid = math.prod(nw)
    outer = math.prod(n + 2 * layers for n in nt[:-1]) * (nt[-1] + layers)
    return fluid, outer - math.prod(nt)


def round_up(x: float) -> float:
    """Up to two significant digits: 0.003124 -> 0.0032."""
    if not (math.isfinite(x) and x > 0):
        return x
    e = math.floor(math.log10(x)) - 1
    up = math.ceil(x / 10.0**e - 1e-9) * 10.0**e
    return float(f"{up:.2g}")


def _check_size(v, tank_paths: list[str], water_paths: list[str], what: str) -> None:
    dx, hf = v["resolution.dx"], v["resolution.h_factor"]
    layers = v["boundaries.layers"] or min_wall_layers(hf, v["physics.kernel"])
    tank = tuple(v[p] for p in tank_paths)
    water = tuple(v[p] for p in water_paths)
    fluid, wall = estimate_particles(dx, layers, tank, water)
    total = fluid + wall
    avail = available_memory_bytes()
    need = total * BYTES_PER_PARTICLE
    too_big_for_memory = avail is not None and need > avail
    if not too_big_for_memory and total <= MAX_PARTICLES:
        return
    limit = MAX_PARTICLES if not too_big_for_memory else min(MAX_PARTICLES, avail // BYTES_PER_PARTICLE)

    def fits(s: float) -> bool:
        f, w = estimate_particles(s, layers, tank, water)
        return f + w <= limit

    # the coarsest dx the resolution rule allows: each water extent >= MIN_PARTICLES_ACROSS * dx
    coarsest = min(water) / MIN_PARTICLES_ACROSS
    keys = ("resolution.dx", "resolution.h_factor", "boundaries.layers", "case.dimensions",
            *tank_paths, *water_paths)
    about = "" if total == math.inf else "about "
    counts = (f"{about}{count_text(total)} particles ({count_text(fluid)} fluid, {count_text(wall)} "
              f"in {layers} wall layers)")
    if too_big_for_memory:
        head = (f"the case is too big for this machine: {what} with {v.ref('resolution.dx')} needs "
                f"{counts}, which at {BYTES_PER_PARTICLE} bytes per particle is "
                f"{about}{bytes_text(need)} of memory, but only {bytes_text(avail)} is available here")
    else:
        head = (f"the case has too many particles: {what} with {v.ref('resolution.dx')} needs "
                f"{counts}, more than the {MAX_PARTICLES:,} that the int32 particle "
                f"Ids of the output files can number")
    if limit < 1 or not fits(coarsest):
        v.fail(f"{head}; even the coarsest allowed spacing, resolution.dx = {format_number(coarsest)} m, "
               f"does not fit: make the tank or the water smaller"
               + (", or use fewer boundaries.layers" if v["boundaries.layers"] > min_wall_layers(hf, v["physics.kernel"]) else ""),
               *keys)
    lo, hi = dx, coarsest  # fits(hi) and not fits(lo): bisect in log space
    for _ in range(200):
        if hi <= lo * (1 + 1e-3):
            break
        mid = math.exp(0.5 * (math.log(lo) + math.log(hi)))
        lo, hi = (lo, mid) if fits(mid) else (mid, hi)
    suggest = round_up(hi)
    if not fits(suggest) or suggest > coarsest:
        suggest = hi
    v.fail(f"{head}; use a larger particle spacing, e.g. resolution.dx = {format_number(suggest)} m "
           f"({'about ' + count_text(sum(estimate_particles(suggest, layers, tank, water)))} particles)",
           *keys)


def rule_dambreak_size(v) -> None:
    """The particles (water column + walls, estimated from the geometry and dx before anything is allocated) must fit in the machine's available memory at 400 bytes per particle, and number at most 2**31 - 1 (int32 Ids)."""
    d3 = v["case.dimensions"] == 3
    tank = ["dambreak.tank_length"] + (["dambreak.tank_width"] if d3 else []) + ["dambreak.tank_height"]
    water = (["dambreak.column_width"] + (["dambreak.column_depth"] if d3 else [])
             + ["dambreak.column_height"])
    _check_size(v, tank, water, "the dam break")


def rule_still_water_size(v) -> None:
    """The particles (water layer + walls, estimated from the geometry and dx before anything is allocated) must fit in the machine's available memory at 400 bytes per particle, and number at most 2**31 - 1 (int32 Ids)."""
    d3 = v["case.dimensions"] == 3
    horiz = ["still_water.tank_length"] + (["still_water.tank_width"] if d3 else [])
    _check_size(v, horiz + ["still_water.tank_height"],
                horiz + ["still_water.water_depth"], "the still-water tank")


def rule_wavetank_geometry(v) -> None:
    """The wave tank is 2D; depth < tank_height; a beach toe (beach_slope > 0) and an obstacle (x_a <= x_b <= x_c <= x_d, x_a < x_d, obstacle_height > 0) lie inside the flume; the damping zone is shorter than the flume."""
    if v["case.dimensions"] != 2:
        v.fail(f"the wave tank generator builds 2D flumes: {v.ref('case.dimensions')} must be 2",
               "case.dimensions")
    length, depth = v["wavetank.length"], v["wavetank.depth"]
    if depth >= v["wavetank.tank_height"]:
        v.fail(f"the water is not lower than the tank walls: {v.ref('wavetank.depth')} must be less "
               f"than {v.ref('wavetank.tank_height')}", "wavetank.depth", "wavetank.tank_height")
    if v["wavetank.beach_slope"] > 0 and not 0 < v["wavetank.beach_toe"] < length:
        v.fail(f"the beach toe must lie inside the flume: {v.ref('wavetank.beach_toe')} must be "
               f"between 0 and {v.ref('wavetank.length')}", "wavetank.beach_toe", "wavetank.length")
    obs = v["wavetank.obstacle"]
    if obs:
        if len(obs) != 4:
            v.fail(f"{v.ref('wavetank.obstacle')} needs 4 x values [x_a, x_b, x_c, x_d] (toe, top "
                   f"start, top end, back toe; x_a = x_b and x_c = x_d for a rectangle), or [] for "
                   f"no obstacle", "wavetank.obstacle")
        if not (obs[0] <= obs[1] <= obs[2] <= obs[3] and obs[0] < obs[3]):
            v.fail(f"{v.ref('wavetank.obstacle')}: the x values must be in order, x_a <= x_b <= x_c "
                   f"<= x_d, with x_a < x_d", "wavetank.obstacle")
        if not (0 < obs[0] and obs[3] < length):
            v.fail(f"{v.ref('wavetank.obstacle')} must lie inside the flume, between 0 and "
                   f"{v.ref('wavetank.length')}", "wavetank.obstacle", "wavetank.length")
        if not 0 < v["wavetank.obstacle_height"] < v["wavetank.tank_height"]:
            v.fail(f"{v.ref('wavetank.obstacle_height')} must be above 0 and below "
                   f"{v.ref('wavetank.tank_height')}", "wavetank.obstacle_height")
        if v["wavetank.obstacle_height"] >= depth:
            v.warn(f"{v.ref('wavetank.obstacle_height')} is not below {v.ref('wavetank.depth')}: "
                   f"the obstacle is not submerged")
    if v["wavetank.damping_length"] >= length:
        v.fail(f"{v.ref('wavetank.damping_length')} must be shorter than {v.ref('wavetank.length')}",
               "wavetank.damping_length", "wavetank.length")


def rule_wavetank_resolution(v) -> None:
    """dx must resolve the water: depth and length must each span at least 4 particle spacings."""
    _check_resolved(v, ["wavetank.depth", "wavetank.length"])


def rule_wavetank_size(v) -> None:
    """The particles (water + walls, estimated before anything is allocated) must fit in the available memory at 400 bytes per particle, and number at most 2**31 - 1."""
    _check_size(v, ["wavetank.length", "wavetank.tank_height"], ["wavetank.length", "wavetank.depth"],
                "the wave tank")


def floating_shapes(v) -> list:
    """The case's floating bodies (:class:`pysphysics.cases.bodies.BodyShape`) from [floating]."""
    from ..cases.bodies import shapes_from

    mesh = v.path(v["floating.mesh_file"]) if v["floating.mesh_file"] else None
    return shapes_from(lambda key: v[f"floating.{key}"], v["case.dimensions"], mesh)


def rule_floating(v) -> None:
    """Every list of [floating] has one entry per shape (mass, inertia, springs and hinges may be empty); the viscosity is not laminar_sps; shapes are boxes and cylinders in 2D, boxes and spheres in 3D (no hinges, and inertias from the shape, in 3D); sizes and densities are positive; each body is at least 2 dx across, inside the tank at least one wall thickness (layers * dx) from its walls and from the other bodies."""
    from ..cases.bodies import SHAPES

    kinds = v["floating.shapes"].split()
    if not kinds:
        return
    dim = v["case.dimensions"]
    axes = "xz" if dim == 2 else "xyz"
    wrong = sorted(set(kinds) - set(SHAPES[dim]))
    if wrong:
        v.fail(f"{v.ref('floating.shapes')}: {', '.join(wrong)} is not a {dim}D body; in "
               f"{dim}D the shapes are {' and '.join(SHAPES[dim])}", "floating.shapes",
               "case.dimensions")
    n = len(kinds)
    if v["physics.viscosity"] == "laminar_sps":
        v.fail(f"floating bodies take physics.viscosity \"artificial\", \"laminar\" or \"none\", "
               f"not {v.ref('physics.viscosity')}: the SPS stress on a body is not summed",
               "physics.viscosity", "floating.shapes")
    if kinds.count("mesh") > 1:
        v.fail(f"{v.ref('floating.shapes')}: at most one \"mesh\" body (floating.mesh_file names "
               f"one surface)", "floating.shapes")
    if "mesh" in kinds and not v["floating.mesh_file"]:
        v.fail(f"{v.ref('floating.shapes')} has a \"mesh\" body: floating.mesh_file must name its "
               f"closed surface mesh", "floating.shapes", "floating.mesh_file")
    if "mesh" in kinds:
        from ..cases.mesh_body import MeshBodyError, read_surface

        try:
            read_surface(v.path(v["floating.mesh_file"]), v["floating.mesh_scale"])
        except MeshBodyError as e:
            v.fail(f"{v.ref('floating.mesh_file')}: {e}", "floating.mesh_file")
    needed = [f"centre_{a}" for a in axes] + ["size_x", "density"]
    if "box" in kinds:
        needed += [f"size_{a}" for a in axes[1:]]
    for name in needed:
        got = len(v[f"floating.{name}"])
        if got != n:
            v.fail(f"{v.ref(f'floating.{name}')} has {got} value(s) for the {n} bodies of "
                   f"{v.ref('floating.shapes')}: give one per body", f"floating.{name}",
                   "floating.shapes")
    for name in ("mass", "inertia"):
        got = len(v[f"floating.{name}"])
        if got not in (0, n):
            v.fail(f"{v.ref(f'floating.{name}')} has {got} value(s) for {n} bodies: give one per "
                   f"body (0 = computed) or none", f"floating.{name}")
        if any(m < 0 for m in v[f"floating.{name}"]):
            v.fail(f"{v.ref(f'floating.{name}')} must not be negative", f"floating.{name}")
    zero = {"bilge_radius": "sharp", "cog_above_keel": "the centroid", "heel": "upright"}
    for name, meaning in zero.items():
        got = v[f"floating.{name}"]
        if len(got) not in (0, n):
            v.fail(f"{v.ref(f'floating.{name}')} has {len(got)} value(s) for {n} bodies: give one "
                   f"per body (0 = {meaning}) or none", f"floating.{name}")
        if name != "heel" and any(x < 0 for x in got):
            v.fail(f"{v.ref(f'floating.{name}')} must not be negative", f"floating.{name}")
        if dim == 3 and any(got):
            v.fail(f"{v.ref(f'floating.{name}')} is for 2D bodies in this version",
                   f"floating.{name}", "case.dimensions")
    if any(not abs(a) <= 45.0 for a in v["floating.heel"]):
        v.fail(f"{v.ref('floating.heel')}: each body's heel must be within 45 degrees of upright",
               "floating.heel")
    if dim == 3 and any(v["floating.inertia"]):
        v.fail(f"{v.ref('floating.inertia')}: a 3D body takes a uniform body's principal moments "
               f"from its shape; give [] (or zeros)", "floating.inertia")
    for group in (("spring_stiffness", "spring_anchor_x", "spring_anchor_z"),
                  ("spring_length",), ("hinge_x", "hinge_z")):
        counts = {name: len(v[f"floating.{name}"]) for name in group}
        if any(c not in (0, n) for c in counts.values()) or len(set(counts.values())) > 1:
            keys = [f"floating.{name}" for name in group]
            v.fail(f"{', '.join(v.ref(k) for k in keys)}: give one value per body ({n}) in "
                   f"{'each' if len(group) > 1 else 'it'}, or none", *keys)
    if dim == 3 and (v["floating.hinge_x"] or v["floating.spring_stiffness"]):
        key = "floating.hinge_x" if v["floating.hinge_x"] else "floating.spring_stiffness"
        v.fail(f"{v.ref(key)}: hinges and springs are 2D only in this version", key,
               "case.dimensions")
    if v["floating.spring_length"] and not v["floating.spring_stiffness"]:
        v.fail(f"{v.ref('floating.spring_length')} needs springs: floating.spring_stiffness and "
               f"their anchors", "floating.spring_length", "floating.spring_stiffness")
    if any(k < 0 for k in v["floating.spring_stiffness"]) or any(
            L < 0 for L in v["floating.spring_length"]):
        v.fail(f"{v.ref('floating.spring_stiffness')} and floating.spring_length must not be "
               f"negative", "floating.spring_stiffness", "floating.spring_length")
    free = v["floating.free"].split()
    if free and len(free) != n:
        v.fail(f"{v.ref('floating.free')} has {len(free)} word(s) for {n} bodies: one per body",
               "floating.free")
    if dim == 2 and "y" in "".join(free):
        v.fail(f"{v.ref('floating.free')}: a 2D body moves in x, z and r (no y)", "floating.free")
    dx = v["resolution.dx"]
    shapes = floating_shapes(v)
    for k, (s, rho) in enumerate(zip(shapes, v["floating.density"])):
        what = f"floating body {k + 1} ({s.kind})"
        if min(s.size) < 2 * dx:
            axis = axes[int(np.argmin(s.size))] if s.kind == "box" else "x"
            v.fail(f"{what} is {format_number(min(s.size))} m across, less than 2 particle "
                   f"spacings ({v.ref('resolution.dx')}): it would have no particles to speak of",
                   f"floating.size_{axis}", "resolution.dx")
        if not rho > 0:
            v.fail(f"{what}: {v.ref('floating.density')} must be positive, got {rho:g}",
                   "floating.density")
        radii = v["floating.bilge_radius"]
        if dim == 2 and radii and radii[k] > 0:
            if s.kind != "box":
                v.fail(f"{what}: {v.ref('floating.bilge_radius')} rounds a box's bottom corners; "
                       f"give 0 for a {s.kind}", "floating.bilge_radius", "floating.shapes")
            elif radii[k] > 0.5 * min(s.size):
                v.fail(f"{what}: its bilge radius {format_number(radii[k])} m "
                       f"({v.ref('floating.bilge_radius')}) is more than half its smaller side "
                       f"({format_number(min(s.size))} m): the corners would overlap",
                       "floating.bilge_radius", "floating.size_x", "floating.size_z")
        kgs = v["floating.cog_above_keel"]
        if dim == 2 and kgs and not kgs[k] < s.upper()[-1] - s.lower()[-1]:
            v.fail(f"{what}: {v.ref('floating.cog_above_keel')} puts its centre of mass "
                   f"{format_number(kgs[k])} m above its keel, at or above its top "
                   f"({format_number(s.upper()[-1] - s.lower()[-1])} m high)",
                   "floating.cog_above_keel", "floating.size_z")
    generator = v["case.generator"]
    lo_tank = np.zeros(dim)
    if generator == "wavetank":
        hi_tank = np.array([v["wavetank.length"], v["wavetank.tank_height"]])
    else:
        extent = [v[f"{generator}.tank_length"]] + (
            [v[f"{generator}.tank_width"]] if dim == 3 else []) + [v[f"{generator}.tank_height"]]
        hi_tank = np.array(extent)
    gap = (v["boundaries.layers"] or min_wall_layers(v["resolution.h_factor"],
                                                      v["physics.kernel"])) * dx
    room = np.full(dim, gap)
    room[-1] = 0.0  # the top is open: a body may stand above the walls' top, not the floor
    for k, s in enumerate(shapes):
        lo, hi = s.lower(), s.upper()
        if np.any(lo < lo_tank + gap) or np.any(hi > hi_tank - room):
            spans = ", ".join(f"{a} = {format_number(a0)} .. {format_number(a1)} m"
                              for a, a0, a1 in zip(axes, lo, hi))
            inside = ", ".join(f"{a} = 0 .. {format_number(a1)} m" for a, a1 in zip(axes, hi_tank))
            v.fail(f"floating body {k + 1} spans {spans}: it must lie inside the tank ({inside}) "
                   f"at least {format_number(gap)} m (the wall layers) from its walls",
                   *[f"floating.centre_{a}" for a in axes])
        for j in range(k):
            o = shapes[j]
            if np.all(lo < o.upper() + gap) and np.all(o.lower() < hi + gap):
                v.fail(f"floating bodies {j + 1} and {k + 1} overlap or are closer than the wall "
                       f"layers ({format_number(gap)} m): bodies do not interact with each other",
                       *[f"floating.centre_{a}" for a in axes])


def tank_motion_given(v) -> bool:
    """Whether the case moves its tank (a sway or a roll, regular or from a file)."""
    return bool(v["tank_motion.sway_amplitude"] > 0 or v["tank_motion.roll_amplitude"] > 0
                or v["tank_motion.sway_file"] or v["tank_motion.roll_file"])


def rule_tank_motion(v) -> None:
    """A moving tank is a "dambreak" or "still_water" tank (a wave flume has its paddle); a sway or roll is regular or from a file, not both; motion files are readable (time, value) rows; the pivot has one coordinate per dimension; a sway moves the tank less than its length."""
    if not tank_motion_given(v):
        return
    generator = v["case.generator"]
    if generator not in ("dambreak", "still_water"):
        v.fail(f"[tank_motion] moves a whole tank, and {v.ref('case.generator')} builds a wave flume "
               f"driven by its paddle ([wavemaker]); remove the sway and roll of [tank_motion] or use "
               f"generator \"still_water\" or \"dambreak\"", "case.generator")
    from ..boundaries.motion import MotionFileError, TabulatedSignal

    reach = {}
    for what, unit in (("sway", "displacement in m"), ("roll", "angle in degrees")):
        amp, file = f"tank_motion.{what}_amplitude", f"tank_motion.{what}_file"
        if v[amp] > 0 and v[file]:
            v.fail(f"give a regular {what} ({v.ref(amp)}) or a {what} file ({v.ref(file)}), not "
                   f"both", amp, file)
        reach[what] = v[amp]
        if v[file]:
            try:
                signal = TabulatedSignal.read(v.path(v[file]))
            except MotionFileError as e:
                v.fail(f"{v.ref(file)} (rows of time in s, {unit}): {e}", file)
            reach[what] = max(abs(x) for x in signal.extent)
    if v["tank_motion.roll_file"] and reach["roll"] > 45.0:
        v.fail(f"{v.ref('tank_motion.roll_file')} rolls the tank {format_number(reach['roll'])} "
               f"degrees, more than 45: is the angle column in degrees?", "tank_motion.roll_file")
    pivot = v["tank_motion.pivot"]
    dim = v["case.dimensions"]
    if pivot and len(pivot) != dim:
        v.fail(f"{v.ref('tank_motion.pivot')} needs {dim} coordinates ({'x, y, z' if dim == 3 else 'x, z'}"
               f"), got {len(pivot)}", "tank_motion.pivot")
    length = v[f"{generator}.tank_length"]
    if reach["sway"] >= length:
        key = "tank_motion.sway_file" if v["tank_motion.sway_file"] else "tank_motion.sway_amplitude"
        v.fail(f"{v.ref(key)} sways the tank {format_number(reach['sway'])} m, as far as or further "
               f"than its length {v.ref(f'{generator}.tank_length')}: is the displacement in m?", key)


def rule_wavemaker(v) -> None:
    """Regular waves need a period and exactly one of wave_height and stroke, a wave height H below twice the depth (a trough above the bed) and a paddle stroke shorter than the flume; motion = "file" needs a readable file of (time, value) rows, for a piston displacements below half the flume length. Warns when the wave breaks or leaves the validity of the theory used (steepness, H/h, Ursell number), or the tank is too short to measure it."""
    from ..waves import transfer_function, wave_warnings, wavenumber

    paddle, motion = v["wavemaker.paddle"], v["wavemaker.motion"]
    depth = v["wavetank.depth"]
    hinge = v["wavemaker.hinge_depth"]
    if paddle == "flap" and hinge <= -depth:
        v.fail(f"{v.ref('wavemaker.hinge_depth')} puts the flap's hinge {format_number(-hinge)} m "
               f"above the bed, at or above the still-water level ({v.ref('wavetank.depth')}): "
               f"the flap would not move the water; a negative hinge_depth must be above -depth",
               "wavemaker.hinge_depth", "wavetank.depth")
    if paddle == "flap" and hinge < 0 and v["wavemaker.order"] == 2 and motion == "regular":
        v.fail(f"{v.ref('wavemaker.order')}: second-order generation is for a flap hinged at or "
               f"below the bed; {v.ref('wavemaker.hinge_depth')} hinges it above the bed (use "
               f"order = 1)", "wavemaker.order", "wavemaker.hinge_depth")
    if motion == "file":
        if not v["wavemaker.file"]:
            v.fail(f"{v.ref('wavemaker.motion')} needs wavemaker.file: a file of (time, "
                   + ("displacement in m" if paddle == "piston" else "angle in degrees")
                   + ") rows", "wavemaker.motion", "wavemaker.file")
        from ..boundaries.motion import MotionFileError, TabulatedSignal

        try:
            signal = TabulatedSignal.read(v.path(v["wavemaker.file"]))
        except MotionFileError as e:
            v.fail(f"{v.ref('wavemaker.file')}: {e}", "wavemaker.file")
        reach = max(abs(x) for x in signal.extent)
        if paddle == "piston" and reach >= 0.5 * v["wavetank.length"]:
            v.fail(f"{v.ref('wavemaker.file')} moves the piston {format_number(reach)} m from its rest "
                   f"position, half or more of {v.ref('wavetank.length')}: the paddle would sweep "
                   f"the flume (and the bed behind it would be built as long); is the displacement "
                   f"column in m?", "wavemaker.file", "wavetank.length")
        return
    height, stroke = v["wavemaker.wave_height"], v["wavemaker.stroke"]
    if (height > 0) == (stroke > 0):
        v.fail(f"regular waves need exactly one of wavemaker.wave_height (the target height H) and "
               f"wavemaker.stroke (the paddle stroke S, peak to peak at the still-water level); "
               f"got {v.ref('wavemaker.wave_height')} and {v.ref('wavemaker.stroke')}",
               "wavemaker.wave_height", "wavemaker.stroke")
    period, g = v["wavemaker.period"], v["fluid.gravity"]
    k = float(wavenumber(period, depth, g))
    kh = k * depth
    ratio = float(transfer_function(kh, paddle, v["wavemaker.hinge_depth"] / depth))
    given = "wavemaker.wave_height" if height > 0 else "wavemaker.stroke"
    if height <= 0:
        height = stroke * ratio
    else:
        stroke = height / ratio
    if height >= 2 * depth:
        v.fail(f"{v.ref(given)} asks for a wave of height H = {format_number(height)} m in water "
               f"{format_number(depth)} m deep ({v.ref('wavetank.depth')}): its trough, H/2 below the "
               f"still-water level, would lie below the bed (H >= 2h), and real waves break long "
               f"before, from H/h = 0.78 (McCowan); the paddle would only throw the water about",
               given, "wavetank.depth", "wavemaker.period")
    if stroke >= v["wavetank.length"]:
        v.fail(f"{v.ref(given)} at {v.ref('wavemaker.period')} needs a paddle stroke of "
               f"{format_number(stroke)} m (H/S = {format_number(ratio)} at kh = {format_number(kh)}, Biesel), not shorter "
               f"than the flume ({v.ref('wavetank.length')}): the paddle would sweep the flume; "
               f"lower the height or the period", given, "wavemaker.period", "wavetank.length")
    for w in wave_warnings(height, period, depth, order=v["wavemaker.order"], g=g):
        v.warn(w)
    wavelength = 2 * math.pi / k
    room = v["wavetank.length"] - v["wavetank.damping_length"]
    if v["wavetank.beach_slope"] > 0:
        room = min(room, v["wavetank.beach_toe"])
    if room < 3 * depth + wavelength:
        v.warn(f"the flat part of the flume before the damping zone or beach ({format_number(room)} m) is "
               f"shorter than 3 depths plus one wavelength ({format_number(3 * depth + wavelength)} m, "
               f"L = {format_number(wavelength)} m): there is no stretch where the wave is clear of the "
               f"paddle's evanescent modes and of the end's reflection")
    if 0 < v["wavetank.damping_length"] < 0.5 * wavelength:
        v.warn(f"{v.ref('wavetank.damping_length')} is shorter than half a wavelength "
               f"({format_number(0.5 * wavelength)} m): the zone will reflect a good part of the wave")


def rule_neighbour_search(v) -> None:
    """Neighbour lists are made and read by the cpu backend's pair loop only."""
    if v["run.neighbour_search"] == "verlet_list" and v["run.backend"] != "cpu":
        v.fail(f"{v.ref('run.neighbour_search')} runs on the cpu backend only, not with "
               f"{v.ref('run.backend')}; use \"cell_rows\" there", "run.neighbour_search",
               "run.backend")


def rule_gauges(v) -> None:
    """Each probe and wall pressure sensor needs its x and z (and y in 3D), each sensor its face
    normal; in 3D each surface gauge its x and y."""
    n = len(v["gauges.probe_x"])
    need = ["gauges.probe_z"] + (["gauges.probe_y"] if v["case.dimensions"] == 3 else [])
    for p in need:
        if len(v[p]) != n:
            v.fail(f"{v.ref(p)} must have one value per probe, as many as {v.ref('gauges.probe_x')}",
                   p, "gauges.probe_x")
    if v["case.dimensions"] == 3 and len(v["gauges.surface_y"]) != len(v["gauges.surface_x"]):
        v.fail(f"{v.ref('gauges.surface_y')} must have one value per surface gauge, as many as "
               f"{v.ref('gauges.surface_x')}", "gauges.surface_y", "gauges.surface_x")
    n = len(v["gauges.sensor_x"])
    need = ["gauges.sensor_z"] + (["gauges.sensor_y"] if v["case.dimensions"] == 3 else [])
    for p in need:
        if len(v[p]) != n:
            v.fail(f"{v.ref(p)} must have one value per sensor, as many as "
                   f"{v.ref('gauges.sensor_x')}", p, "gauges.sensor_x")
    words = v["gauges.sensor_normals"].split()
    if len(words) != n:
        v.fail(f"{v.ref('gauges.sensor_normals')} must name one face normal per sensor ({n}, as "
               f"many as {v.ref('gauges.sensor_x')}), got {len(words)}", "gauges.sensor_normals",
               "gauges.sensor_x")
    try:
        parse_normals(v["gauges.sensor_normals"], v["case.dimensions"])
    except ValueError as e:
        v.fail(f"{v.ref('gauges.sensor_normals')}: {e}", "gauges.sensor_normals")


def rule_output_interval(v) -> None:
    """(warning) An output.interval longer than case.end_time writes only the initial frame."""
    if v["output.interval"] > v["case.end_time"]:
        v.warn(f"{v.ref('output.interval')} is longer than {v.ref('case.end_time')}: "
               f"only the initial frame will be written")


# --------------------------------------------------------------------------
# plausible ranges (key(..., plausible=(low, high)))
# --------------------------------------------------------------------------
#: extents of tanks and of water: from 1 mm (below the capillary length of water, 2.7 mm, surface
#: tension -- absent from the model -- rules the flow) to 10 km (beyond any tank or harbour an SPH
#: run resolves; far beyond it squared distances overflow floating point)
EXTENT = (1e-3, 1e4)
#: positions and lengths that may be 0 (a column against the wall, no damping zone): at most 10 km
LENGTH = (None, 1e4)
#: liquids from liquefied gases (~400 kg/m^3) to mercury (13 546 kg/m^3), with a wide margin
RHO0 = (1.0, 1e5)
#: Tait exponent: 1 (a linear equation of state) to 10 (water: 7)
GAMMA = (1.0, 10.0)
#: from small moons (0.1 m/s^2; the Moon: 1.62) to a 100 g geotechnical centrifuge (Earth: 9.81)
GRAVITY = (0.1, 1000.0)
#: wave period: 0.1 s (a 1.6 cm deep-water wave, where surface tension starts to matter) to 1000 s
#: (a tsunami-like long wave)
PERIOD = (0.1, 1000.0)

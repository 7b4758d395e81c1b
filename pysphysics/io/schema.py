"""The declaration of every key of a pysphysics case file.

This module is THE one place where case keys live. Each key is declared once, with its type,
unit, default, one-line description and constraints; the loader (:mod:`pysphysics.io.casefile`),
the resolved-case writer and the case reference (``docs/case_reference.md``, made by
:mod:`pysphysics.case_reference`) are all derived from these declarations. What a key is lives in
:mod:`pysphysics.io.keys` (the meta-schema), what must hold between keys in
:mod:`pysphysics.io.rules`.

Adding things
-------------
* A new key: add a :func:`key` line to its :func:`section`.
* A new method (a kernel, a viscosity model, an integrator, ...): add it to its registry beside
  its code (:mod:`pysphysics.registry`); its name, summary and parameter table come from there.
* A new case generator: add it to ``case.generator`` and declare a top-level section with
  ``when=("case.generator", "my_generator")``, plus its cross-field rules (``rules=[...]``, in
  :mod:`pysphysics.io.rules`).

Regenerate the documentation with::

    python -m pysphysics.case_reference > docs/case_reference.md
"""

from __future__ import annotations

from typing import Iterator

from . import keys as _keys
from ..backends import BACKENDS, default_precision
from ..boundaries.models import BOUNDARY_MODELS
from ..boundaries.wavemakers import PADDLES
from ..filters import DENSITY_FILTERS
from ..integrators import INTEGRATORS
from ..kernels import KERNELS
from ..neighbour_lists import NEIGHBOUR_SEARCHES
from ..scheme import PRECISIONS
from ..terms import DENSITY_DIFFUSIONS, VISCOSITIES
from .keys import FloatVector, Key, Section, assemble, key, method_key, method_tables, section
from .rules import (EXTENT, GAMMA, GRAVITY, LENGTH, MAX_PARTICLE_STEPS, PERIOD, RHO0,
                    rule_dambreak_fits, rule_dambreak_obstacles, rule_floating,
                    rule_dambreak_resolution, rule_dambreak_size, rule_gauges,
                    rule_neighbour_search,
                    rule_output_interval, rule_still_water_fits, rule_still_water_resolution,
                    rule_still_water_size, rule_tank_motion, rule_wall_layers, rule_wavemaker,
                    rule_wavetank_geometry, rule_wavetank_resolution, rule_wavetank_size)

__all__ = ["SCHEMA", "iter_sections", "iter_keys", "find_key", "find_section"]


# --------------------------------------------------------------------------
# THE schema
# --------------------------------------------------------------------------
SCHEMA = section(
    "", "A pysphysics case file.",
    section(
        "case", "What is simulated and for how long.",
        key("name", str, "dambreak_2d", doc="run name, used for the default output folder",
            pattern=r"[A-Za-z0-9][A-Za-z0-9._-]*",
            pattern_doc="letters, digits, '.', '_', '-' (not starting with '.', '_', '-')"),
        key("generator", str, "dambreak", doc="which case generator builds the particles",
            choices={"dambreak": "water column against the left wall of a tank, see [dambreak]",
                     "still_water": "tank with water at rest (hydrostatic test), see [still_water]",
                     "wavetank": "2D wave flume with a piston or flap wavemaker, see [wavetank] "
                                 "and [wavemaker]"}),
        key("dimensions", int, 2, doc="number of space dimensions; vertical is the last coordinate",
            choices={2: "x-z plane", 3: "x-y-z"}),
        key("end_time", float, 1.5, "s", "simulated time to stop at", gt=0.0),
    ),
    section(
        "dambreak",
        "Geometry of generator \"dambreak\": a water column against the left wall of a tank "
        "(Martin & Moyce 1952).",
        key("tank_length", float, 4.0, "m", "inner length of the tank, along x", gt=0.0, plausible=EXTENT),
        key("tank_height", float, 4.0, "m", "inner height of the tank walls, along z (vertical)", gt=0.0, plausible=EXTENT),
        key("tank_width", float, 1.0, "m", "inner width of the tank, along y; 3D only", gt=0.0, only_3d=True, plausible=EXTENT),
        key("column_width", float, 1.0, "m", "water column length along x, Martin & Moyce's a", gt=0.0, plausible=EXTENT),
        key("column_height", float, 2.0, "m", "water column height, along z", gt=0.0, plausible=EXTENT),
        key("column_depth", float, 1.0, "m", "water column extent along y, at most tank_width; 3D only",
            gt=0.0, only_3d=True, plausible=EXTENT),
        key("column_x", float, 0.0, "m", "x of the water column's left side (0: against the left "
            "wall)", ge=0.0, plausible=LENGTH),
        key("obstacles", FloatVector(), (), "m", "solid boxes on the water's way, each as xmin, xmax, "
            "[ymin, ymax (3D),] zmin, zmax, one after the other in one list; [] = none"),
        when=("case.generator", "dambreak"),
        rules=[rule_dambreak_fits, rule_dambreak_resolution, rule_dambreak_obstacles,
               rule_dambreak_size],
    ),
    section(
        "still_water", "Geometry of generator \"still_water\": a tank with water at rest.",
        key("tank_length", float, 1.0, "m", "inner length of the tank, along x", gt=0.0, plausible=EXTENT),
        key("tank_height", float, 1.2, "m", "inner height of the tank walls, along z (vertical)", gt=0.0, plausible=EXTENT),
        key("tank_width", float, 1.0, "m", "inner width of the tank, along y; 3D only", gt=0.0, only_3d=True, plausible=EXTENT),
        key("water_depth", float, 0.6, "m", "depth of the water at rest", gt=0.0, plausible=EXTENT),
        when=("case.generator", "still_water"),
        rules=[rule_still_water_fits, rule_still_water_resolution, rule_still_water_size],
    ),
    section(
        "wavetank", "Geometry of generator \"wavetank\": a 2D flume with a wavemaker paddle at "
        "x = 0 (see [wavemaker]), a flat bed, optionally a submerged obstacle and a sloping beach, "
        "and a vertical wall at x = length.",
        key("length", float, 6.0, "m", "flume length from the paddle's rest position to the end wall",
            gt=0.0, plausible=EXTENT),
        key("depth", float, 0.3, "m", "still-water depth h over the flat bed", gt=0.0, plausible=EXTENT),
        key("tank_height", float, 0.6, "m", "height of the paddle and the walls above the bed",
            gt=0.0, plausible=EXTENT),
        key("beach_slope", float, 0.0, "-", doc="beach slope, rise over run (0.1 for 1:10); 0 = no "
            "beach, the flume ends at a vertical wall", ge=0.0, le=10.0),
        key("beach_toe", float, 0.0, "m", "x where the beach starts to rise from the bed", ge=0.0, plausible=LENGTH),
        key("obstacle", FloatVector(), (), "m", "a submerged obstacle on the bed: [x_a, x_b, x_c, "
            "x_d], toe, start and end of the top, back toe (x_a = x_b and x_c = x_d: a rectangle); "
            "[] = none"),
        key("obstacle_height", float, 0.0, "m", "height of the obstacle's top above the bed", ge=0.0, plausible=LENGTH),
        key("damping_length", float, 0.0, "m", "length of the damping zone that ends at the end "
            "wall (velocities relaxed, see docs/waves.md); 0 = none", ge=0.0, plausible=LENGTH),
        key("damping_rate", float, 0.0, "1/s", "peak relaxation rate at the end of the damping zone; "
            "0 = the wave's angular frequency 2 pi / T", ge=0.0),
        when=("case.generator", "wavetank"),
        rules=[rule_wavetank_geometry, rule_wavetank_resolution, rule_wavetank_size],
    ),
    section(
        "wavemaker", "The paddle at x = 0 of generator \"wavetank\" and its motion.",
        method_key(PADDLES),
        key("motion", str, "regular", doc="what drives the paddle",
            choices={"regular": "regular waves of period T, from a stroke or a target wave height "
                                "(linear wavemaker theory, Biesel & Suquet 1951)",
                     "file": "a file of (time, value) rows: piston displacement in m, or flap "
                             "angle in degrees (positive towards the water)"}),
        key("period", float, 1.0, "s", "wave period T (motion = \"regular\")", gt=0.0, plausible=PERIOD),
        key("wave_height", float, 0.0, "m", "target wave height H; the stroke follows from the "
            "Biesel transfer function (give this or stroke)", ge=0.0, plausible=LENGTH),
        key("stroke", float, 0.0, "m", "paddle stroke S, peak-to-peak displacement at the "
            "still-water level (give this or wave_height)", ge=0.0, plausible=LENGTH),
        key("order", int, 1, doc="wave generation order",
            choices={1: "linear (first-order) paddle signal",
                     2: "second-order piston or flap signal (full second-order wavemaker "
                        "theory, Schaffer 1996), which suppresses the spurious free second "
                        "harmonic"}),
        key("ramp_periods", float, 2.0, "-", doc="length of the smooth start, in periods (the signal is "
            "multiplied by (1 - cos(pi t / T_ramp)) / 2)", ge=0.0),
        key("hinge_depth", float, 0.0, "m", "flap only: depth of the hinge below the bed (0 = at "
            "the bed; negative: the hinge is that far above the bed, with a fixed wall below it, "
            "as in flumes whose flap is hinged on a sill)", plausible=LENGTH),
        key("file", str, "", doc="motion = \"file\": path of the motion file, relative to the case "
            "file"),
        when=("case.generator", "wavetank"),
        rules=[rule_wavemaker],
    ),
    section(
        "tank_motion", "Imposed motion of the whole tank (sloshing), for generators \"dambreak\" "
        "and \"still_water\": a sway along x and a roll about an axis parallel to y, in the "
        "inertial frame (the walls move; gravity stays along -z). Gauges, probes and wall sensors "
        "are fixed to the tank: their coordinates are the tank's at rest. No sway and no roll "
        "(the defaults): the tank stands still and the run pays nothing for this section.",
        key("sway_amplitude", float, 0.0, "m", "amplitude A of the sway X(t) = A sin(2 pi t / "
            "T_sway) along x; 0 = no regular sway", ge=0.0, plausible=LENGTH),
        key("sway_period", float, 1.0, "s", "period T_sway of the sway", gt=0.0, plausible=PERIOD),
        key("sway_file", str, "", doc="instead of a regular sway: a file of (time in s, "
            "displacement in m) rows, relative to the case file; \"\" = none"),
        key("roll_amplitude", float, 0.0, "deg", "amplitude of the roll theta(t) = amplitude "
            "sin(2 pi t / T_roll), positive tilting the tank's top towards +x; 0 = no regular "
            "roll", ge=0.0, le=45.0),
        key("roll_period", float, 1.0, "s", "period T_roll of the roll", gt=0.0, plausible=PERIOD),
        key("roll_file", str, "", doc="instead of a regular roll: a file of (time in s, angle in "
            "degrees) rows, relative to the case file; \"\" = none"),
        key("pivot", FloatVector(), (), "m", "the roll axis's point, x, [y,] z in the tank at "
            "rest; [] = the middle of the tank's floor"),
        key("ramp_periods", float, 1.0, "-", doc="smooth start of a regular sway or roll, in its "
            "periods (the signal times (1 - cos(pi t / T_ramp)) / 2)", ge=0.0),
        key("cycles", float, 0.0, "-", doc="a regular sway or roll stops after this many periods, "
            "faded out over the ramp (then the water sloshes freely: its natural period); 0 = "
            "it goes on to the end", ge=0.0),
        rules=[rule_tank_motion],
    ),
    section(
        "floating", "Floating rigid bodies: boxes and cylinders (2D), boxes and spheres (3D) of "
        "boundary particles moved by the fluid's force and torque on them and gravity "
        "(pysphysics.bodies). One entry per body "
        "in each list; no shapes (the default): no bodies, and the run pays nothing for them. "
        "Their motion and loads go to gauges/bodies.csv in the run folder, every gauges.interval.",
        key("shapes", str, "", doc="each body's shape, one word per body: \"box\" or "
            "\"cylinder\" (2D), \"box\", \"sphere\" or \"mesh\" (3D, see mesh_file), e.g. "
            "\"box box\"; \"\" = none",
            pattern=r"\s*((box|cylinder|sphere|mesh)(\s+(box|cylinder|sphere|mesh))*)?\s*",
            pattern_doc="the words box, cylinder, sphere and mesh separated by spaces"),
        key("mesh_file", str, "", doc="3D: the closed surface mesh (STL, OBJ, PLY, VTK, ... any "
            "format meshio reads) of the body of shape \"mesh\" (at most one), relative to the "
            "case file; its centre of mass is placed at the body's centre, its mass properties "
            "are the uniform solid's"),
        key("mesh_scale", float, 1.0, "-", doc="the mesh file's unit in m (0.001 for a file in mm)",
            gt=0.0),
        key("centre_x", FloatVector(), (), "m", "x of each body's centre (of its shape, and of "
            "mass unless cog_above_keel moves it) at the start"),
        key("centre_y", FloatVector(), (), "m", "y of each body's centre at the start; 3D only",
            only_3d=True),
        key("centre_z", FloatVector(), (), "m", "z of each body's centre at the start"),
        key("size_x", FloatVector(), (), "m", "a box's side along x, or a cylinder's or sphere's "
            "diameter"),
        key("size_y", FloatVector(), (), "m", "a box's side along y; 3D only", only_3d=True),
        key("size_z", FloatVector(), (), "m", "a box's side along z (ignored for a cylinder or a "
            "sphere: give its diameter again or 0)"),
        key("bilge_radius", FloatVector(), (), "m", "2D boxes: the radius of each box's two "
            "bottom corners (a ship section's bilges), 0 = sharp; [] = all sharp"),
        key("cog_above_keel", FloatVector(), (), "m", "2D: the height KG of each body's centre "
            "of mass above its lowest point (its keel), on the vertical through its centre; 0 = "
            "the uniform shape's centroid; [] = all uniform. The body turns about this point"),
        key("heel", FloatVector(), (), "deg", "2D: each body's rotation at the start about its "
            "centre of mass (positive: its top towards +x), released from rest there (a roll "
            "decay test); [] = all upright"),
        key("density", FloatVector(), (), "kg/m^3", "each body's mean density (its mass is the "
            "density times its volume, in 2D its area per m of width); below the water's it "
            "floats"),
        key("mass", FloatVector(), (), "kg", "instead of the density: each body's mass (per m of "
            "width in 2D), 0 = from the density; [] = all from the density"),
        key("inertia", FloatVector(), (), "kg m^2", "2D: each body's moment of inertia about its "
            "centre of mass per m of width, 0 = a uniform body's (M (a^2 + b^2) / 12, M R^2 / 2); [] = all "
            "uniform (3D bodies take a uniform body's principal moments)"),
        key("free", str, "", doc="each body's degrees of freedom, one word per body of the letters "
            "x, y (3D), z (translations) and r (rotation: about y in 2D, about every axis in 3D), "
            "e.g. \"xzr z\" (the second body only heaves); \"\" = all free",
            pattern=r"\s*([xyzr]+(\s+[xyzr]+)*)?\s*",
            pattern_doc="words of the letters x, y, z and r separated by spaces"),
        key("spring_stiffness", FloatVector(), (), "N/m", "2D: a linear spring (a mooring line) on "
            "each body's centre of mass, stiffness per m of width, 0 = none; [] = no springs"),
        key("spring_anchor_x", FloatVector(), (), "m", "x of each spring's fixed end"),
        key("spring_anchor_z", FloatVector(), (), "m", "z of each spring's fixed end"),
        key("spring_length", FloatVector(), (), "m", "each spring's rest length; [] = the "
            "distance from its anchor to the body's centre at the start (no force at the start)"),
        key("spring_slack", bool, False, doc="the springs are mooring lines that go slack: they "
            "pull when longer than their rest length and push not at all when shorter; false: "
            "linear both ways"),
        key("hinge_x", FloatVector(), (), "m", "2D: x of a hinge for each body: the body then only "
            "turns about it (a flap-type wave energy converter, a pendulum); [] = no hinges"),
        key("hinge_z", FloatVector(), (), "m", "z of each body's hinge"),
        rules=[rule_floating],
    ),
    section(
        "resolution", "Particle spacing and smoothing length.",
        key("dx", float, 0.02, "m", "initial particle spacing", gt=0.0),
        key("h_factor", float, 1.7, "-", doc="smoothing length h = h_factor * dx", ge=1.0, le=3.0),
    ),
    section(
        "fluid", "Weakly-compressible fluid (Tait equation of state) and gravity.",
        key("rho0", float, 1000.0, "kg/m^3", "reference density", gt=0.0, plausible=RHO0),
        key("gamma", float, 7.0, "-", doc="Tait exponent", gt=0.0, plausible=GAMMA),
        key("c0_coefficient", float, 10.0, "-",
            doc="speed of sound c0 = c0_coefficient * sqrt(g * H), H = initial water height",
            ge=1.0, le=100.0),
        key("gravity", float, 9.81, "m/s^2", "magnitude of gravity, acting along -z, the last coordinate",
            gt=0.0, plausible=GRAVITY),
    ),
    section(
        "physics", "SPH kernel, viscosity and density diffusion.",
        method_key(KERNELS),
        method_key(VISCOSITIES),
        *method_tables(VISCOSITIES),
        method_key(PRECISIONS, default_from=(BACKENDS.key, default_precision)),
        method_key(DENSITY_FILTERS),
        *method_tables(DENSITY_FILTERS),
        method_key(DENSITY_DIFFUSIONS),
        *method_tables(DENSITY_DIFFUSIONS),
    ),
    section(
        "time", "Time integration with a variable time step.",
        method_key(INTEGRATORS),
        key("cfl", float, 0.2, "-", doc="Courant number of the variable time step (0.1-0.3 is usual; "
            "values past the scheme's stability limit are allowed, and the guards stop the run "
            "when it blows up)", gt=0.0, le=10.0),
        key("dt_min", float, 1e-8, "s", "a time step below this is a collapse and stops the run", gt=0.0),
        *method_tables(INTEGRATORS),
    ),
    section(
        "boundaries", "Solid walls.",
        method_key(BOUNDARY_MODELS),
        key("layers", int, 0, doc="wall particle layers; 0 = auto, enough to cover the kernel support",
            ge=0),
        rules=[rule_wall_layers],
    ),
    section(
        "output", "Result files.",
        key("directory", str, "",
            doc="run folder; \"\" means runs/<case.name> relative to the current directory"),
        key("interval", float, 0.05, "s", "simulated time between VTU frames", gt=0.0),
        key("checkpoint_every", int, 10, doc="output frames between checkpoints (checkpoint.npz, "
            "replaced atomically; one is also written when the run ends or is stopped); 0 = only then",
            ge=0),
        rules=[rule_output_interval],
    ),
    section(
        "gauges", "Wave gauges and probes sampled during the run into CSV files under gauges/ of "
        "the run folder (SPH interpolation of the fluid, see docs/waves.md).",
        key("interval", float, 0.01, "s", "simulated time between samples", gt=0.0),
        key("surface_x", FloatVector(), (), "m", "x of the free-surface elevation gauges (vertical "
            "lines); [] = none"),
        key("surface_y", FloatVector(), (), "m", "y of the free-surface gauges, one per surface_x; "
            "3D only", only_3d=True),
        key("surface_walls", bool, True, doc="find the surface from the fraction of the space not "
            "taken by walls that holds water (sees a film one particle thick on the bed, unbiased "
            "beside walls); false: from the fluid fraction alone, which misses films thinner than "
            "about 1.5 dx"),
        key("probe_x", FloatVector(), (), "m", "x of the point probes of velocity and pressure; [] = "
            "none"),
        key("probe_y", FloatVector(), (), "m", "y of the point probes, one per probe_x; 3D only",
            only_3d=True),
        key("probe_z", FloatVector(), (), "m", "z of the point probes, one per probe_x"),
        key("surface_reading", str, "crossing", doc="how a surface gauge reads its line",
            choices={"crossing": "the highest level where the fraction crosses 0.5 (a thin sheet "
                                 "over the gauge counts as full depth)",
                     "wire": "the water column along the line from the bed, as a wire "
                             "(resistance or capacitance) gauge integrates it: a sheet adds its "
                             "thickness"}),
        key("sensor_x", FloatVector(), (), "m", "x of the centres of the wall pressure sensors, "
            "on a wall face (the pressure extrapolated from the fluid onto the face, Adami et al. "
            "2012; 0 when dry); [] = none"),
        key("sensor_y", FloatVector(), (), "m", "y of the sensors' centres, one per sensor_x; 3D "
            "only", only_3d=True),
        key("sensor_z", FloatVector(), (), "m", "z of the sensors' centres, one per sensor_x"),
        key("sensor_normals", str, "", doc="each sensor's face normal, pointing into the fluid, "
            "one word per sensor, e.g. \"+x +x -z\" (2D: x or z only)",
            pattern=r"\s*([+-][xyz](\s+[+-][xyz])*)?\s*",
            pattern_doc="words of a sign and an axis: +x, -x, +y, -y, +z, -z, separated by spaces"),
        key("sensor_diameter", float, 0.0, "m", "diameter of the sensors' sensing area (a disc on "
            "the face in 3D, a segment in 2D), averaged over; 0 = a point", ge=0.0,
            plausible=LENGTH),
        rules=[rule_gauges],
    ),
    section(
        "guards", "Checks made before a run (its estimated length) and every step of it; a failed "
        "check stops the run with a diagnosis of what was measured.",
        key("density_min", float, 0.7, "-", doc="lowest fluid density allowed, as a fraction of rho0",
            gt=0.0, lt=1.0),
        key("density_max", float, 1.3, "-", doc="highest fluid density allowed, as a fraction of rho0",
            gt=1.0),
        key("on_escape", str, "stop", doc="what to do with fluid particles that leave the domain "
            "or cross a wall",
            choices={"stop": "stop the run (exit code 4) and write the offending particles",
                     "drop": "remove them and continue, counting them in the log (DualSPHysics "
                             "behaviour)"}),
        key("max_particle_steps", float, MAX_PARTICLE_STEPS, "-", doc="longest run accepted, in "
            "particle-steps: the particles times the steps to case.end_time at the first time step "
            "(the estimate pysphysics check prints). The default, 1e11, is about 28 h at 1e6 "
            "particle-steps/s (2 cores, docs/performance.md); raise it deliberately for a longer run",
            gt=0.0),
    ),
    section(
        "run", "Where the run is computed (pysphysics run and check: --backend overrides "
        "run.backend). physics.precision, when the case does not set it, follows the backend.",
        method_key(BACKENDS),
        method_key(NEIGHBOUR_SEARCHES),
        *method_tables(NEIGHBOUR_SEARCHES),
        rules=[rule_neighbour_search],
    ),
)


assemble(SCHEMA)


def iter_sections(root: Section = SCHEMA) -> Iterator[Section]:
    """All sections of the case schema depth-first, parents before children (root first)."""
    return _keys.iter_sections(root)


def iter_keys(root: Section = SCHEMA) -> Iterator[Key]:
    """All keys of the case schema."""
    return _keys.iter_keys(root)


def find_key(path: str, root: Section = SCHEMA) -> Key | None:
    """The key at dotted ``path`` (``"physics.kernel"``), or None."""
    return _keys.find_key(path, root)


def find_section(path: str, root: Section = SCHEMA) -> Section | None:
    """The table at dotted ``path`` (``"physics.artificial"``), or None."""
    return _keys.find_section(path, root)

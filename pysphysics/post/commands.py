"""Post-processing subcommands of the ``pysphysics`` command line (no physics here: parsing,
progress and messages; the work is in :mod:`pysphysics.post.sample`, ``.surface``,
``.integrals`` and ``.render``)::

    pysphysics probe RUNDIR --point 3.99,0.1 [--point ...] | --points P:P:... | --line P0:P1
                     [--n 100] [--field Pressure,Velocity] [--correction linear] [--every K]
                     [--plot [--reference REF.csv]]
    pysphysics grid RUNDIR --box X0,Z0:X1,Z1 [--spacing D | --n NX,NZ] | --plane O:U:V --n N1,N2 (3D)
    pysphysics surface RUNDIR [--gauge X ...] [--no-line] [--keep-walls] [--spacing D]
    pysphysics integrate RUNDIR --volume BOX | --flux LINE | --force SEGMENT  (each repeatable)
    pysphysics render RUNDIR [--field Pressure] [--time T] [--surface] [--gif | --mp4] [--fps 8]

Coordinates: the numbers of a point are separated by commas (2D ``x,z``, 3D ``x,y,z``), the points
of a list by colons. A value starting with a minus sign must be attached with ``=``
(``--line=-0.1,0:1,0``), or argparse takes it for an option.

Every command writes under ``RUNDIR/post/<command>/`` unless ``--out`` is given, shows a progress
bar over the frames on stderr when stderr is a terminal, processes the frames listed in
``particles.pvd`` (so a run that stopped midway, or is still running, is processed up to its last
complete frame), and exits with 0, or with 2 and a one-line message on bad input (missing or
invalid run directory, unknown field, malformed coordinates, a request beyond the size limits),
5 when an output cannot be written, 130 on Ctrl-C.

Size limits (:mod:`pysphysics.post.limits`): each command sizes its request from the geometry,
the frames and the fields before it builds a point or reads more than the first frame -- points of
one geometry, output bytes of all frames, working memory against the memory available -- and
refuses beyond a limit with the sizes and a spacing / point count / ``--every`` that fits.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

EXIT_OK = 0
EXIT_BAD_INPUT = 2
EXIT_OUTPUT_FAILED = 5
EXIT_INTERRUPTED = 130

COMMANDS = ("probe", "grid", "surface", "integrate", "render")

__all__ = ["add_post_parsers", "run_post_command", "COMMANDS", "parse_point", "parse_points"]


class InputError(ValueError):
    """Bad command-line input; ``str(err)`` is the one-line message."""


# --------------------------------------------------------------------------------------------------
# parsing
# --------------------------------------------------------------------------------------------------
def parse_point(text: str, dim: int, what: str = "point") -> list[float]:
    """``"x,z"`` (2D) or ``"x,y,z"`` (3D) -> floats, or InputError."""
    axes = "x,z" if dim == 2 else "x,y,z"
    parts = [p.strip() for p in str(text).split(",")]
    try:
        values = [float(p) for p in parts]
    except ValueError:
        values = None
    if values is None or len(values) != dim or not all(math.isfinite(v) for v in values):
        raise InputError(f"malformed {what} {text!r}: expected {dim} finite numbers {axes} "
                         f"separated by commas (this is a {dim}D run)")
    return values


def parse_points(text: str, dim: int, count: int | None = None,
                 what: str = "point list") -> list[list[float]]:
    """``"P:P:..."`` -> list of points; ``count`` = the exact number required."""
    parts = str(text).split(":")
    if count is not None and len(parts) != count:
        shape = ":".join(["x,z" if dim == 2 else "x,y,z"] * count)
        raise InputError(f"malformed {what} {text!r}: expected {count} points {shape} "
                         "(numbers separated by commas, points by colons)")
    return [parse_point(p, dim, f"point {p!r} of the {what}") for p in parts]


def _counts(text: str, n: int, what: str) -> list[int]:
    try:
        values = [int(v) for v in str(text).split(",")]
    except ValueError:
        values = []
    if len(values) == 1 and n > 1:
        values = values * n
    if len(values) != n or min(values) < 2:
        raise InputError(f"malformed {what} {text!r}: expected {n} integers >= 2 separated by commas")
    return values


def _fields(args) -> list[str]:
    out = []
    for item in args.field or []:
        out += [f.strip() for f in item.split(",") if f.strip()]
    return out


# --------------------------------------------------------------------------------------------------
# progress bar
# --------------------------------------------------------------------------------------------------
class FrameProgress:
    """``progress(done, total)`` callback drawing a one-line bar on stderr (terminals only)."""

    def __init__(self, label: str, stream=None):
        self.stream = sys.stderr if stream is None else stream
        self.label = label
        self.active = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.drawn = False

    def __call__(self, done: int, total: int) -> None:
        if not self.active:
            return
        frac = done / total if total else 1.0
        bar = "#" * int(30 * frac)
        self.stream.write(f"\r{self.label} [{bar:<30}] {done}/{total} frames ")
        self.stream.flush()
        self.drawn = True

    def close(self) -> None:
        if self.drawn:
            self.stream.write("\n")
            self.stream.flush()
            self.drawn = False


# --------------------------------------------------------------------------------------------------
# parsers
# --------------------------------------------------------------------------------------------------
def _limits_epilog(command: str) -> str:
    """The --help text of a command's size limits (from the constants, so it stays true)."""
    from . import limits

    pts = limits.count_text(limits.MAX_POINTS)
    out = limits.bytes_text(limits.MAX_OUTPUT_BYTES)
    what = {
        "probe": f"at most {pts} points per line, {out} of output in all (VTP + CSV: ~150 bytes "
                 "per line point and frame with Pressure) and the memory available here; "
                 "coarsen with a smaller --n or --every K",
        "grid": f"at most {pts} grid points, {out} of output for all frames (8 bytes per value: "
                "~40 bytes per point and frame with Pressure,Velocity) and the memory available "
                "here (~24 bytes per coordinate and value of a point); coarsen with a larger "
                "--spacing, a smaller --n or --box, or --every K",
        "surface": f"the contouring grid (spacing dx/2 over the fluid plus one support) at most "
                   f"{pts} points and within the memory available here (~100 bytes per point), "
                   f"{out} of output; coarsen with a larger --spacing",
        "integrate": f"the quadrature of each --flux / --force segment (cells of dx/4, dx/2) at "
                     f"most {pts} points and within the memory available here; use shorter "
                     "segments",
        "render": f"images of at most {limits.count_text(limits.MAX_IMAGE_PIXELS)} pixels, {out} "
                  "of output (~1 byte per pixel and frame) and the memory available here (a GIF "
                  "keeps every frame: 3 bytes per pixel); fewer frames with --every K or --time T",
    }[command]
    return (f"Size limits, checked before anything is computed (exit 2 beyond them, with the sizes "
            f"and what fits): {what}. See docs/postprocessing.md, 'Size limits'.")


def add_post_parsers(subparsers) -> None:
    """Register probe, grid, surface, integrate and render on an ``add_subparsers()`` object."""
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("run_dir", metavar="RUNDIR", help="a run directory, e.g. runs/dambreak_2d")
    common.add_argument("--every", type=int, default=1, metavar="K",
                        help="process every K-th frame (the last frame always)")
    common.add_argument("--out", metavar="DIR", help="output folder (default RUNDIR/post/<command>)")

    def plot_options(parser, what):
        parser.add_argument("--plot", action="store_true", help=f"also plot {what} against time (PNG)")
        parser.add_argument("--reference", metavar="CSV",
                            help="with --plot: a (time, value) series to compare with")

    p = subparsers.add_parser(
        "probe", parents=[common], epilog=_limits_epilog("probe"),
        help="interpolate fields at points / along lines",
        description="SPH interpolation of saved fields at points or along lines, per output time: "
                    "VTP + PVD, and CSV (points: one wide CSV like the live probes; lines: one long "
                    "CSV per line).")
    p.add_argument("--point", action="append", default=[], metavar="X,Z",
                   help="a probe point (repeatable); 3D: X,Y,Z")
    p.add_argument("--points", action="append", default=[], metavar="P:P:...",
                   help="a list of points")
    p.add_argument("--line", action="append", default=[], metavar="X0,Z0:X1,Z1",
                   help="a line between two end points (repeatable)")
    p.add_argument("--n", type=int, default=100, help="points per line (default 100)")
    p.add_argument("--field", action="append", metavar="NAME[,NAME]",
                   help="fields to interpolate (default Pressure): Pressure, Density, Velocity, ...")
    p.add_argument("--correction", choices=("shepard", "linear"), default="shepard",
                   help="interpolation: Shepard (default) or first-order (linear) corrected")
    p.add_argument("--name", help="name of the outputs (default 'points', 'line', 'line_2', ...)")
    plot_options(p, "the point probes")

    g = subparsers.add_parser(
        "grid", parents=[common], epilog=_limits_epilog("grid"),
        help="interpolate fields on a grid or plane (VTI)",
        description="SPH interpolation of saved fields on a regular grid (2D: the x-z region; 3D: a "
                    "box) or a 3D plane, per output time: VTI + PVD.")
    g.add_argument("--box", metavar="X0,Z0:X1,Z1", help="grid filling this box (3D: X0,Y0,Z0:X1,Y1,Z1)")
    g.add_argument("--plane", metavar="O:U:V", help="3D: plane from origin O along edge vectors U, V")
    g.add_argument("--spacing", type=float, help="grid spacing in m (default dx)")
    g.add_argument("--n", metavar="N1,N2[,N3]", help="points per axis instead of --spacing")
    g.add_argument("--field", action="append", metavar="NAME[,NAME]",
                   help="fields (default Pressure,Velocity)")
    g.add_argument("--correction", choices=("shepard", "linear"), default="shepard")
    g.add_argument("--name", default=None, help="name of the outputs (default 'grid' / 'plane')")

    s = subparsers.add_parser(
        "surface", parents=[common], epilog=_limits_epilog("surface"),
        help="free surface: line/mesh (VTP) and gauges (CSV)",
        description="The 0.5 level of the fluid fraction: as a polyline (2D) / triangle mesh (3D) "
                    "per output time (VTP + PVD), and its height at gauges (CSV in the format of "
                    "the live gauges).")
    s.add_argument("--gauge", action="append", default=[], metavar="X",
                   help="a vertical gauge line at this x (3D: X,Y); repeatable")
    s.add_argument("--no-line", action="store_true", help="only the gauges, no surface line/mesh")
    s.add_argument("--keep-walls", action="store_true",
                   help="keep the parts of the 0.5 level that run along wetted walls")
    s.add_argument("--spacing", type=float, help="contouring grid spacing in m (default dx/2)")
    plot_options(s, "the gauges")

    i = subparsers.add_parser(
        "integrate", parents=[common], epilog=_limits_epilog("integrate"),
        help="volume in a box, flow rate, wall force (CSV)",
        description="Time series of integrals (one CSV): fluid volume in a box, flow rate through a "
                    "line (3D: rectangle O:U:V), pressure force on a wall segment. See "
                    "docs/postprocessing.md for the equations.")
    i.add_argument("--volume", action="append", default=[], metavar="X0,Z0:X1,Z1",
                   help="a box (repeatable)")
    i.add_argument("--flux", action="append", default=[], metavar="X0,Z0:X1,Z1",
                   help="a line (3D: O:U:V rectangle) to integrate the flow rate through")
    i.add_argument("--force", action="append", default=[], metavar="X0,Z0:X1,Z1",
                   help="a wall segment (3D: O:U:V rectangle) to integrate the pressure force on")
    i.add_argument("--correction", choices=("shepard", "linear"), default="shepard",
                   help="interpolation of the wall pressure")
    i.add_argument("--name", default="integrals", help="CSV name (default integrals)")
    plot_options(i, "the series")

    r = subparsers.add_parser(
        "render", parents=[common], epilog=_limits_epilog("render"),
        help="PNG snapshots / GIF animation of the particles",
        description="Particles coloured by a field (fluid; boundary grey): one PNG per frame, or "
                    "with --gif/--mp4 one animation.")
    r.add_argument("--field", default="Pressure",
                   help="Pressure (default), Density, Velocity or Speed (magnitude), ...")
    r.add_argument("--time", type=float, help="only the frame nearest to this time (s)")
    r.add_argument("--range", metavar="LO,HI", help="colour range (default: 1st-99th percentile)")
    r.add_argument("--gif", action="store_true", help="write an animated GIF instead of PNGs")
    r.add_argument("--mp4", action="store_true", help="write an MP4 instead of PNGs (needs ffmpeg)")
    r.add_argument("--fps", type=float, default=8.0, help="animation frames per second (default 8)")
    r.add_argument("--cmap", default="viridis", help="matplotlib colour map (default viridis)")
    r.add_argument("--surface", action="store_true",
                   help="draw the free surface over the particles (2D)")


# --------------------------------------------------------------------------------------------------
# commands
# --------------------------------------------------------------------------------------------------
def _out_dir(args, run, command: str) -> Path:
    return Path(args.out) if args.out else run.path / "post" / command


def _probe(args, run, progress) -> list:
    from . import limits
    from .sample import line_probe, points_probe, probe_size, probes_size, sample_run

    if args.n < 2:
        raise InputError(f"--n {args.n}: a line needs at least 2 points")
    pts = [parse_point(t, run.dim, "--point") for t in args.point]
    for t in args.points:
        pts += parse_points(t, run.dim, what="--points list")
    lines = [parse_points(t, run.dim, 2, "--line") for t in args.line]
    if not (pts or lines):
        raise InputError("probe needs --point, --points or --line")
    if args.reference and not args.plot:
        raise InputError("--reference is for --plot")
    if args.plot and not pts:
        raise InputError("--plot draws point probes against time; give --point/--points")
    fields = _fields(args) or ["Pressure"]
    frames = run.select(args.every)

    # sized before a point is built: the lines' --n is what can be too big
    def size_at(n: int):
        return probes_size(([probe_size("points", len(pts), run.dim, fields)] if pts else [])
                           + [probe_size("line", n, run.dim, fields)] * len(lines))

    def advice(excess) -> str:
        fit = limits.largest_count(size_at, args.n, len(frames)) if lines else None
        text = (f"Use fewer points per line: --n {fit} fits" if fit and fit < args.n else
                "Use fewer points" + (" per line (--n)" if lines else ""))
        every = limits.every_for(size_at(args.n), len(frames), args.every, run.select)
        return text + ", or fewer frames (" + (f"--every {every}" if every else "--every K") + ")"

    parts = ([f"{len(pts)} point{'s' * (len(pts) != 1)}"] if pts else []) + (
        [f"{len(lines)} line{'s' * (len(lines) != 1)} of {limits.count_text(args.n)} points"]
        if lines else [])
    limits.check(f"the probe ({' and '.join(parts)}; {', '.join(fields)})", size_at(args.n),
                 len(frames), advice)
    probes = [points_probe(pts, run.dim, args.name or "points")] if pts else []
    base = args.name or "line"
    for k, (p0, p1) in enumerate(lines, 1):
        probes.append(line_probe(p0, p1, args.n, run.dim, base if k == 1 else f"{base}_{k}"))
    if len({p.name for p in probes}) != len(probes):
        raise InputError("--name would give two outputs the same name; drop it or probe one geometry")
    out_dir = _out_dir(args, run, "probe")
    made = sample_run(run, probes, fields, out_dir, args.correction, frames, progress)
    if args.plot:
        from .render import plot_timeseries

        csv = out_dir / f"{probes[0].name}.csv"
        made.append(plot_timeseries(csv, csv.with_suffix(".png"), reference=args.reference,
                                    title=f"{run.name}: {probes[0].name}"))
    return made


def _grid(args, run, progress) -> list:
    from . import limits
    from .sample import grid_probe, plane_probe, probe_size, sample_run

    if bool(args.box) == bool(args.plane):
        raise InputError("grid needs exactly one of --box or --plane")
    if args.spacing is not None and args.n:
        raise InputError("give --spacing or --n, not both")
    if args.spacing is not None and not (args.spacing > 0 and math.isfinite(args.spacing)):
        raise InputError(f"--spacing {args.spacing}: expected a positive length in m")
    fields = _fields(args) or ["Pressure", "Velocity"]
    frames = run.select(args.every)
    if args.box:
        lo, hi = parse_points(args.box, run.dim, 2, "--box")
        extents = [b - a for a, b in zip(lo, hi)]
        kind, name, region = "grid", args.name or "grid", "a smaller --box"
    else:
        if run.dim != 3:
            raise InputError("--plane is for 3D runs; in 2D the plane is the x-z region: use --box")
        o, u, v = parse_points(args.plane, 3, 3, "--plane")
        extents = [math.hypot(*e) for e in (u, v)]
        kind, name, region = "plane", args.name or "plane", "a smaller --plane"

    # sized from the counts alone, before a point is built (a spacing too fine by 1000x asks for
    # 10^9 points in 2D: tens of GB)
    def size_of(shape):
        return probe_size(kind, limits.product(shape), run.dim, fields)

    if args.n:
        shape = _counts(args.n, len(extents), "--n")

        def scaled(c):  # c >= 1: every count divided by c
            return [max(int(n / c), 2) for n in shape]

        def fix() -> str:
            largest = max(shape) / 2 if max(shape) < 1e300 else math.inf  # all counts 2 (or none)
            c = limits.coarsest_spacing(lambda c: size_of(scaled(c)), 1.0, len(frames), largest)
            return (f"Use fewer points per axis: --n {','.join(str(n) for n in scaled(c))} fits"
                    if c else "Use fewer points per axis (--n)")
    else:
        spacing = args.spacing or run.dx
        shape = limits.axis_counts(extents, spacing)

        def fix() -> str:
            s = limits.coarsest_spacing(lambda s: size_of(limits.axis_counts(extents, s)), spacing,
                                        len(frames), max(max(extents), spacing))
            if not s:
                return "Use a larger --spacing"
            fit = limits.axis_counts(extents, s)
            return (f"Use a larger spacing: --spacing {s:g} m ("
                    f"{' x '.join(limits.count_text(n) for n in fit)} points) fits")

    def advice(excess) -> str:
        every = limits.every_for(size_of(shape), len(frames), args.every, run.select)
        return (f"{fix()}, or {region}, or fewer frames ("
                + (f"--every {every}" if every else "--every K") + ")")

    limits.check(f"the {kind} '{name}' ({' x '.join(limits.count_text(n) for n in shape)} points; "
                 f"{', '.join(fields)})", size_of(shape), len(frames), advice)
    if args.box:
        probe = grid_probe(lo, hi, run.dim, None, shape, name)
    else:
        probe = plane_probe(o, u, v, shape, 3, name)
    return sample_run(run, [probe], fields, _out_dir(args, run, "grid"), args.correction, frames,
                      progress)


def _surface(args, run, progress) -> list:
    from . import limits
    from .surface import (DEFAULT_SPACING, surface_estimate, surface_gauges, surface_run,
                          surface_size)

    if args.spacing is not None and not (args.spacing > 0 and math.isfinite(args.spacing)):
        raise InputError(f"--spacing {args.spacing}: expected a positive length in m")
    if args.no_line and not args.gauge:
        raise InputError("--no-line leaves nothing to do: give --gauge X")
    if (args.plot or args.reference) and not args.gauge:
        raise InputError("--plot draws the gauges against time; give --gauge X")
    if args.reference and not args.plot:
        raise InputError("--reference is for --plot")
    gauges = [parse_point(t, run.dim - 1, "--gauge position") for t in args.gauge]
    out_dir = _out_dir(args, run, "surface")
    frames = run.select(args.every)
    spacing = args.spacing or DEFAULT_SPACING * run.dx
    # the contouring grid of every frame covers the fluid plus one support: estimated from all the
    # particles (the tank) of the first frame before any grid is built; each frame's is checked too
    first = run.frame(frames[0]) if not args.no_line else None

    def size_at(s: float):
        return surface_size(surface_estimate(first, s) if first else [], run.dim, len(gauges))

    def advice(excess) -> str:
        s = limits.coarsest_spacing(size_at, spacing, len(frames), 1e3 * spacing) if first else None
        every = limits.every_for(size_at(spacing), len(frames), args.every, run.select)
        return ((f"Use a larger spacing: --spacing {s:g} m fits" if s else "Use a larger --spacing")
                + " (the default, dx/2, resolves the surface), or fewer frames ("
                + (f"--every {every}" if every else "--every K") + ")")

    counts = surface_estimate(first, spacing) if first else []
    limits.check("the free surface" + (f" (a contouring grid of about "
                                        f"{' x '.join(limits.count_text(n) for n in counts)} points "
                                        f"at spacing {spacing:g} m)" if first else ""),
                 size_at(spacing), len(frames), advice)
    made = []
    if gauges:
        made.append(surface_gauges(run, [g[0] for g in gauges] if run.dim == 2 else gauges,
                                   out_dir / "gauges.csv", frames, progress))
        if args.plot:
            from .render import plot_timeseries

            made.append(plot_timeseries(made[-1], out_dir / "gauges.png", reference=args.reference,
                                        title=f"{run.name}: free-surface gauges"))
    if not args.no_line:
        if gauges:
            progress.close()
        made.append(surface_run(run, out_dir, frames, args.spacing, not args.keep_walls, progress))
    return made


def _integrate(args, run, progress) -> list:
    from . import limits
    from .integrals import FLUX_CELL, FORCE_CELL, Box, Segment, integrals_size, integrate_run

    dim = run.dim

    def segment(text, what):
        if dim == 2:
            p0, p1 = parse_points(text, 2, 2, what)
            return Segment.line(p0, p1)
        o, u, v = parse_points(text, 3, 3, what + " (3D: origin and two edge vectors O:U:V)")
        return Segment(o, [u, v])

    boxes = [Box(*parse_points(t, dim, 2, "--volume box")) for t in args.volume]
    fluxes = [segment(t, "--flux line") for t in args.flux]
    forces = [segment(t, "--force segment") for t in args.force]
    if not (boxes or fluxes or forces):
        raise InputError("integrate needs --volume, --flux or --force")
    if args.reference and not args.plot:
        raise InputError("--reference is for --plot")
    frames = run.select(args.every)
    n = len(fluxes) + len(forces)
    limits.check(f"the quadrature of {n} --flux/--force segment{'s' * (n != 1)} (cells of at "
                 f"most {FLUX_CELL:g} dx and {FORCE_CELL:g} dx)",
                 integrals_size(run, boxes, fluxes, forces), len(frames),
                 "Use shorter --flux lines and --force segments (one support past the water is "
                 "enough), or fewer frames (--every K)")
    out_dir = _out_dir(args, run, "integrate")
    csv = integrate_run(run, out_dir / f"{args.name}.csv", boxes, fluxes, forces, frames,
                        args.correction, progress)
    made = [csv]
    if args.plot:
        from .render import plot_timeseries

        made.append(plot_timeseries(csv, csv.with_suffix(".png"), reference=args.reference,
                                    title=f"{run.name}: integrals"))
    return made


def _render(args, run, progress) -> list:
    from .render import (ANIMATION_DPI, ANIMATION_WIDTH, SNAPSHOT_DPI, SNAPSHOT_WIDTH, animate,
                         check_image, snapshot, view)

    if args.gif and args.mp4:
        raise InputError("choose --gif or --mp4")
    if not (args.fps > 0 and math.isfinite(args.fps)):
        raise InputError(f"--fps {args.fps}: expected a positive number of frames per second")
    if args.time is not None and not math.isfinite(args.time):
        raise InputError(f"--time {args.time}: expected a time in s")
    vmin = vmax = None
    if args.range:
        vmin, vmax = parse_point(args.range, 2, "--range")
        if not vmax > vmin:
            raise InputError(f"--range {args.range}: HI must exceed LO")
    frames = run.select(args.every, args.time)
    first = run.frame(frames[0])
    first.check_fields(["Velocity" if args.field == "Speed" else args.field])
    # sized from the first frame's view before a figure is made (an animation's view, the union
    # over the frames, is checked again by animate)
    anim = "gif" if args.gif else "mp4" if args.mp4 else None
    width, dpi = (ANIMATION_WIDTH, ANIMATION_DPI) if anim else (SNAPSHOT_WIDTH, SNAPSHOT_DPI)
    check_image(*view(first), width, dpi, len(frames), anim,
                what=f"rendering {len(frames)} frame{'s' * (len(frames) != 1)}",
                advice="fewer frames (--every K), or one (--time T)")
    out_dir = _out_dir(args, run, "render")
    if args.gif or args.mp4:
        out = out_dir / f"{args.field}.{'gif' if args.gif else 'mp4'}"
        return [animate(run, out, args.field, frames, fps=args.fps, vmin=vmin, vmax=vmax,
                        cmap=args.cmap, surface=args.surface, progress=progress)]
    made = []
    for done, k in enumerate(frames, 1):
        state = first if k == frames[0] else run.frame(k)
        made.append(snapshot(state, out_dir / f"{args.field}_{k:05d}.png", args.field, vmin, vmax,
                             args.cmap, surface=args.surface))
        progress(done, len(frames))
    return made


_RUNNERS = {"probe": _probe, "grid": _grid, "surface": _surface, "integrate": _integrate,
            "render": _render}


def run_post_command(args) -> int:
    """Run one post-processing subcommand from parsed arguments; returns the exit code."""
    from .results import ResultsError
    from .rundata import open_run

    progress = FrameProgress(args.command)
    try:
        if args.every < 1:
            raise InputError(f"--every {args.every}: expected a positive number of frames")
        run = open_run(args.run_dir)
        made = _RUNNERS[args.command](args, run, progress)
    except (InputError, ResultsError, ValueError) as e:
        progress.close()
        print(f"error: {_one_line(e)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as e:
        progress.close()
        where = f" {e.filename}" if e.filename else ""
        print(f"error: could not write{where}: {e.strerror or e}", file=sys.stderr)
        return EXIT_OUTPUT_FAILED
    except KeyboardInterrupt:
        progress.close()
        print("interrupted: the files written so far are complete (the .pvd lists them)",
              file=sys.stderr)
        return EXIT_INTERRUPTED
    progress.close()
    for m in made:
        print(m)
    return EXIT_OK


def _one_line(e) -> str:
    return " ".join(str(e).split())

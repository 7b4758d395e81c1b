"""ParaView (pvpython) view of a pysphysics run directory: fluid particles coloured by a field,
walls grey, and the post-processing outputs of ``pysphysics surface`` / ``pysphysics probe`` when
they exist. Written against the ``paraview.simple`` API of ParaView 5.10 and later; run with
Debian's ParaView 5.11.

    pvpython paraview/pysphysics_view.py runs/dambreak_2d \\
        [--field Pressure] [--time 0.4] [--screenshot view.png] [--size 1600 900] [--range LO HI]
    pvpython paraview/pysphysics_view.py runs/dambreak_2d --interact     # a window to rotate/zoom
    xvfb-run -a -s "-screen 0 1280x1024x24 -noreset" pvpython paraview/pysphysics_view.py RUNDIR

The last line is for a machine without a display: Debian's pvpython renders through X only, and
``--force-offscreen-rendering`` alone crashes there (SIGSEGV); ``-noreset`` keeps Xvfb from
resetting between pvpython's display check and its render window (docs/paraview.md).

What it opens (see docs/paraview.md):

* ``RUNDIR/particles.pvd``: the particle frames (PVD ``timestep`` = physical time). Two
  ``Threshold`` filters on the point array ``Type`` split fluid (0) from boundary (1); the fluid is
  drawn as points coloured by ``--field``, the boundary in grey.
* ``RUNDIR/post/surface/surface.pvd`` (``pysphysics surface RUNDIR``): the free surface, a line in
  2D, a triangle mesh in 3D (drawn see-through), in red.
* ``RUNDIR/post/probe/*.pvd`` (``pysphysics probe RUNDIR ...``): probe points and lines, coloured by
  the same field, white where the probe did not sample it.

The grid of ``pysphysics grid`` (``post/grid/grid.pvd``) is not drawn: it would hide the particles.
The colour range is the fluid particles' range of ``--field`` at the frame shown (``--range``
overrides it): the walls' pressure, a numerical device of the dynamic boundary, would otherwise
take most of the map. The script prints the range it used.

Without ``--interact`` it saves a screenshot (default ``RUNDIR/post/paraview_<field>.png``) at the
frame nearest to ``--time`` (default: the last frame), prints its path and exits. ParaView's own
Slice / Probe / Plot Over Line filters must not be used on the particles (they sample cells, and a
particle file has only vertex cells); the probe and grid outputs of ``pysphysics probe`` /
``pysphysics grid`` are the SPH interpolation to use instead.
"""

import argparse
import glob
import os
import sys

from paraview.simple import (ColorBy, GetActiveViewOrCreate, GetAnimationScene,
                             GetColorTransferFunction, GetOpacityTransferFunction, Interact,
                             PVDReader, Render, SaveScreenshot, Show, Threshold)


def parse_args(argv=None, defaults=None):
    d = dict(run_dir=None, field="Pressure", time=None, size=(1600, 900), point_size=3.0,
             color_range=None)
    d.update(defaults or {})
    p = argparse.ArgumentParser(description="ParaView view of a pysphysics run directory")
    p.add_argument("run_dir", nargs="?" if d["run_dir"] else None, default=d["run_dir"],
                   help="run directory (holds particles.pvd)")
    p.add_argument("--field", default=d["field"], help="point array to colour the fluid by")
    p.add_argument("--time", type=float, default=d["time"],
                   help="time to show (s); default: the last frame")
    p.add_argument("--screenshot", help="PNG to save (default RUNDIR/post/paraview_<field>.png)")
    p.add_argument("--size", type=int, nargs=2, default=list(d["size"]), metavar=("W", "H"))
    p.add_argument("--point-size", type=float, default=d["point_size"],
                   help="particle size in pixels")
    p.add_argument("--range", type=float, nargs=2, default=d["color_range"], metavar=("LO", "HI"),
                   help="colour range (default: the fluid particles' range at the frame shown)")
    p.add_argument("--interact", action="store_true", help="open an interactive window instead")
    return p.parse_args(argv)


def type_threshold(source, value):
    """Keep the particles whose point array ``Type`` equals ``value`` (one vertex cell each)."""
    t = Threshold(Input=source)
    t.Scalars = ["POINTS", "Type"]
    try:  # ParaView >= 5.10
        t.LowerThreshold = value
        t.UpperThreshold = value
        t.ThresholdMethod = "Between"
    except AttributeError:  # older: a range property
        t.ThresholdRange = [value, value]
    return t


def nearest_time(times, wanted):
    if not times:
        return None
    if wanted is None:
        return times[-1]
    return min(times, key=lambda t: abs(t - wanted))


def place_camera(view, bounds):
    """2D runs lie in the x-z plane (y = 0): look along +y with z up; 3D: an oblique view."""
    x0, x1, y0, y1, z0, z1 = bounds
    c = [(x0 + x1) / 2, (y0 + y1) / 2, (z0 + z1) / 2]
    size = max(x1 - x0, y1 - y0, z1 - z0, 1e-6)
    view.CameraFocalPoint = c
    view.CameraViewUp = [0.0, 0.0, 1.0]
    if y1 - y0 <= 1e-9 * size:
        view.CameraPosition = [c[0], c[1] - 4 * size, c[2]]
        view.CameraParallelProjection = 1
    else:
        view.CameraPosition = [c[0] + 1.2 * size, c[1] - 2.0 * size, c[2] + 1.2 * size]
    view.ResetCamera(False)


def solid_colour(display, rgb):
    """Draw ``display`` in one colour, whatever Show() chose to colour it by.

    Not ``ColorBy(display, None)``: that looks up the association of the array the display is
    coloured by, and a display that Show() coloured by nothing (the surface of ``pysphysics
    surface`` has no point arrays) has the association 'NONE', on which ParaView 5.11 raises
    "invalid association string 'NONE'". Setting the property directly works in both cases."""
    display.ColorArrayName = ["POINTS", ""]
    display.AmbientColor = display.DiffuseColor = list(rgb)


def point_arrays(source, time):
    """Names of the point arrays of ``source``'s output at ``time``."""
    source.UpdatePipeline(time)
    return list(source.PointData.keys())


def data_range(source, field, time):
    """(lo, hi) of the point array ``field`` in ``source``'s output at ``time``: of its magnitude for
    a vector (what ColorBy colours by), None where the output has no points or no such array."""
    if field not in point_arrays(source, time) or source.GetDataInformation().GetNumberOfPoints() == 0:
        return None
    array = source.PointData[field]
    lo, hi = array.GetRange(-1 if array.GetNumberOfComponents() > 1 else 0)
    return float(lo), float(hi)


def main(argv=None, defaults=None):
    args = parse_args(argv, defaults)
    run_dir = os.path.abspath(args.run_dir)
    pvd = os.path.join(run_dir, "particles.pvd")
    if not os.path.isfile(pvd):
        sys.exit(f"error: {pvd} not found: give a pysphysics run directory")

    particles = PVDReader(FileName=pvd)
    times = list(particles.TimestepValues) if hasattr(particles.TimestepValues, "__len__") \
        else [particles.TimestepValues]
    t = nearest_time(times, args.time)
    scene = GetAnimationScene()
    scene.UpdateAnimationUsingDataTimeSteps()
    if t is not None:
        scene.AnimationTime = t
    t = 0.0 if t is None else t
    arrays = point_arrays(particles, t)
    if args.field not in arrays:
        sys.exit(f"error: no point array '{args.field}' in {pvd}; it has {', '.join(arrays)}")

    view = GetActiveViewOrCreate("RenderView")
    view.ViewSize = list(args.size)
    view.OrientationAxesVisibility = 1
    bounds = particles.GetDataInformation().GetBounds()
    three_d = bounds[3] - bounds[2] > 1e-9 * max(bounds[1] - bounds[0], bounds[5] - bounds[4], 1e-6)

    fluid = type_threshold(particles, 0)
    walls = type_threshold(particles, 1)
    fd = Show(fluid, view)
    fd.SetRepresentationType("Points")
    fd.PointSize = args.point_size
    ColorBy(fd, ("POINTS", args.field))
    fd.SetScalarBarVisibility(view, True)

    # Show() colours the walls by the files' active scalars (Pressure), which grows the shared
    # colour map to the walls' range; the range is set once all displays exist (below)
    wd = Show(walls, view)
    wd.SetRepresentationType("Points")
    wd.PointSize = args.point_size
    solid_colour(wd, [0.55, 0.55, 0.55])

    post = os.path.join(run_dir, "post")
    surface = os.path.join(post, "surface", "surface.pvd")
    if os.path.isfile(surface):
        sd = Show(PVDReader(FileName=surface), view)
        sd.SetRepresentationType("Surface")
        solid_colour(sd, [0.85, 0.1, 0.2])
        sd.LineWidth = 3.0
        if three_d:  # a mesh over the fluid: let the particles show through
            sd.Opacity = 0.4
    for probe in sorted(glob.glob(os.path.join(post, "probe", "*.pvd"))):
        src = PVDReader(FileName=probe)
        pd = Show(src, view)
        pd.SetRepresentationType("Surface")  # vertices as points of PointSize, lines as lines
        pd.PointSize = 3 * args.point_size
        pd.LineWidth = 2.0
        if args.field in point_arrays(src, t):
            ColorBy(pd, ("POINTS", args.field))  # rescales the shared map to the probe's values
        else:  # the probe did not sample this field
            solid_colour(pd, [1.0, 1.0, 1.0])

    # the colour range: --range, or the fluid's at the frame shown. Not the whole frame's: the
    # walls' pressure (a numerical device of the dynamic boundary) would take most of the map.
    # Automatic rescaling off, so that no later display or change of time moves it.
    lut = GetColorTransferFunction(args.field)
    lut.AutomaticRescaleRangeMode = "Never"
    fluid_range = data_range(fluid, args.field, t)
    if args.range:
        (lo, hi), origin = args.range, "--range"
    elif fluid_range:
        (lo, hi), origin = fluid_range, f"fluid particles at t = {t:g} s"
    else:  # no water left in this frame
        (lo, hi), origin = data_range(particles, args.field, t), f"no fluid at t = {t:g} s: all particles"
    lut.RescaleTransferFunction(lo, hi)
    GetOpacityTransferFunction(args.field).RescaleTransferFunction(lo, hi)
    print(f"{args.field} range {lo:.9g} .. {hi:.9g} ({origin})")

    place_camera(view, bounds)
    Render(view)
    if args.interact:
        Interact(view)
        return
    shot = args.screenshot or os.path.join(post, f"paraview_{args.field}.png")
    os.makedirs(os.path.dirname(os.path.abspath(shot)), exist_ok=True)
    SaveScreenshot(shot, view, ImageResolution=list(args.size))
    print(shot)


if __name__ == "__main__":
    main()

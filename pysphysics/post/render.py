"""Pictures of a run with matplotlib: particle snapshots (PNG), animations (GIF, MP4), time-series
plots of post-processing CSVs against a reference.

* :func:`snapshot`: the particles of one frame in the x–z plane (3D runs: projected along y),
  fluid coloured by a field (a vector by its magnitude), boundary particles grey; markers sized to
  the particle spacing, equal aspect, colour bar with the unit, the time in the title.
  With ``surface`` the free surface (the 0.5 level of the fluid fraction) is drawn over them.
* :func:`animate`: the same for a series of frames, one colour scale for all (the 1st–99th
  percentile of the field over up to 12 frames spread over the run, unless given); a ``.gif`` via
  matplotlib's ``PillowWriter`` (pillow is a matplotlib dependency), an ``.mp4`` only where ffmpeg
  is installed.
* :func:`plot_timeseries`: columns of a wide CSV (``time [s]`` first: the probe, surface-gauge and
  integral CSVs of :mod:`pysphysics.post`, or the run's own ``gauges/*.csv``) against time,
  optionally with a reference CSV of two columns (time, value), '#' comments and an optional
  header line allowed.
"""

from __future__ import annotations

import math
import os
import re
import shutil
from pathlib import Path
from typing import Callable, Iterable, Sequence

import numpy as np

from pysphysics.post import limits
from pysphysics.post.rundata import FrameState, Run, unit_of

__all__ = ["snapshot", "animate", "plot_timeseries", "read_reference", "frame_values",
           "figure_size", "image_pixels", "render_size", "check_image", "view",
           "SNAPSHOT_DPI", "SNAPSHOT_WIDTH", "ANIMATION_DPI", "ANIMATION_WIDTH"]

#: Snapshots (PNG): 9 inches wide at 120 dpi, 1080 pixels; animations 8 inches at 90 dpi, 720.
SNAPSHOT_DPI, SNAPSHOT_WIDTH = 120, 9.0
ANIMATION_DPI, ANIMATION_WIDTH = 90, 8.0


def _pyplot():
    import matplotlib

    if matplotlib.get_backend().lower() not in ("agg", "pdf", "svg", "ps"):
        matplotlib.use("Agg")  # files only, never a window (also on a machine with a display)
    import matplotlib.pyplot as plt

    return plt


def frame_values(state: FrameState, field: str) -> np.ndarray:
    """Per-particle colour values of ``field`` for all particles: a scalar, or the magnitude of a
    vector (``"Speed"`` = magnitude of ``Velocity``)."""
    name = "Velocity" if field == "Speed" else field
    state.check_fields([name])
    a = np.asarray(state.arrays[name], dtype=float)
    if a.ndim == 2:
        return np.linalg.norm(a, axis=1)
    return a


def _xz(state: FrameState) -> tuple[np.ndarray, np.ndarray]:
    return state.pos[0], state.pos[-1]


def _marker_size(ax, fig, dx: float) -> float:
    """Scatter marker area (points^2) whose diameter is ``dx`` in data units at the axes' scale."""
    fig.canvas.draw()
    x0, x1 = ax.get_xlim()
    width_in = ax.get_window_extent().width / fig.dpi
    d_pt = dx / (x1 - x0) * width_in * 72.0
    return max(d_pt, 0.3) ** 2


def _label(field: str, dim: int) -> str:
    name = {"Speed": "|Velocity|", "Velocity": "|Velocity|"}.get(field, field)
    return f"{name} [{unit_of(field, dim)}]"


def _limits(state_bounds, run: Run):
    lo, hi = state_bounds
    pad = 2 * run.dx
    return (lo[0] - pad, hi[0] + pad), (lo[1] - pad, hi[1] + pad)


def _draw(ax, fig, state: FrameState, field: str, vmin, vmax, cmap, xlim, zlim, title_prefix,
          surface: bool = False):
    x, z = _xz(state)
    vals = frame_values(state, field)
    ax.clear()
    ax.set_aspect("equal")
    ax.set_xlim(*xlim)
    ax.set_ylim(*zlim)
    s = _marker_size(ax, fig, state.run.dx)
    wall = ~state.fluid
    ax.scatter(x[wall], z[wall], s=s, c="0.55", marker="s", linewidths=0, label="boundary")
    xf, zf, vf = x[state.fluid], z[state.fluid], vals[state.fluid]
    if state.dim == 3:
        order = np.argsort(-state.pos[1][state.fluid])  # projected along y: nearest (small y) on top
        xf, zf, vf = xf[order], zf[order], vf[order]
    sc = ax.scatter(xf, zf, s=s, c=vf, cmap=cmap, vmin=vmin, vmax=vmax, linewidths=0)
    if surface:
        _draw_surface(ax, state)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("z [m]")
    ax.set_title(f"{title_prefix}t = {state.time:.3f} s")
    return sc


def _draw_surface(ax, state: FrameState) -> None:
    """Overlay the free surface (:func:`pysphysics.post.surface.free_surface`; 3D: not drawn)."""
    if state.dim != 2:
        return
    from pysphysics.post.surface import free_surface

    surf = free_surface(state)
    for k, line in enumerate(surf.lines):
        ax.plot(surf.points[line, 0], surf.points[line, 1], color="crimson", lw=1.6,
                label="free surface (phi = 0.5)" if k == 0 else None)
    if surf.lines:
        ax.legend(loc="upper right", fontsize=8)


def figure_size(xlim, zlim, width_in: float) -> tuple[float, float]:
    """Figure (width, height) in inches for the view ``xlim`` x ``zlim`` at equal aspect: the
    height follows the view's aspect (at least 2.5 in), plus room for the title and labels."""
    aspect = (zlim[1] - zlim[0]) / (xlim[1] - xlim[0])
    return width_in, max(2.5, width_in * 0.8 * aspect + 0.8)


def image_pixels(xlim, zlim, width_in: float, dpi: float) -> tuple:
    """(width, height) in pixels of the image of that view (``math.inf`` where it overflows)."""
    def px(inches):
        v = inches * dpi
        return math.ceil(v) if math.isfinite(v) else math.inf
    return tuple(px(v) for v in figure_size(xlim, zlim, width_in))


def render_size(shape, animation: str | None = None, frames: int = 1) -> limits.Size:
    """What rendering costs (see :mod:`pysphysics.post.limits`): images of ``shape`` pixels, one
    file per frame or one animation (``"gif"``: PillowWriter keeps every frame in memory until the
    file is written, ``"mp4"``: streamed to ffmpeg)."""
    w, h = shape
    pixels = math.inf if math.inf in (w, h) else w * h
    work = pixels * limits.IMAGE_WORK_BYTES_PER_PIXEL
    if animation == "gif":
        work += frames * pixels * limits.GIF_BYTES_PER_PIXEL
    return limits.Size(points=pixels, file_bytes=pixels * limits.IMAGE_FILE_BYTES_PER_PIXEL,
                       work_bytes=work, max_points=limits.MAX_IMAGE_PIXELS)


def view(state: FrameState) -> tuple:
    """(xlim, zlim) of a frame's picture: the particles' extent plus 2 dx on every side."""
    return _limits(_bounds(state), state.run)


def check_image(xlim, zlim, width_in, dpi, frames: int | None = None, animation: str | None = None,
                what: str = "the picture", advice: str = "") -> None:
    """Refuse (:class:`~pysphysics.post.limits.TooBig`) an image, series or animation of the view
    ``xlim`` x ``zlim`` beyond the limits, before a figure is made."""
    shape = image_pixels(xlim, zlim, width_in, dpi)
    size = render_size(shape, animation, frames or 1)
    where = (f"the view x = {xlim[0]:.4g}..{xlim[1]:.4g} m, z = {zlim[0]:.4g}..{zlim[1]:.4g} m "
             f"(the particles' extent plus 2 dx) at {width_in:g} in x {dpi:g} dpi")

    def fix(excess) -> str:
        far = ("An image this tall or wide comes from particles far from the water (a frame's "
               "extent shows them in ParaView)" if "points" in excess else "")
        more = f"render {advice}" if advice and set(excess) - {"points"} else ""
        text = "; ".join(t for t in (far, more) if t) or "render fewer frames"
        return text[0].upper() + text[1:]

    limits.check(f"{what} ({' x '.join(limits.count_text(n) for n in shape)} pixels: {where})",
                 size, frames, fix, unit="pixels")


def _bounds(state: FrameState):
    x, z = _xz(state)
    return (float(x.min()), float(z.min())), (float(x.max()), float(z.max()))


def snapshot(state: FrameState, out_png: str | os.PathLike, field: str = "Pressure",
             vmin: float | None = None, vmax: float | None = None, cmap: str = "viridis",
             dpi: int = SNAPSHOT_DPI, width_in: float = SNAPSHOT_WIDTH, surface: bool = False) -> Path:
    """PNG of one frame's particles coloured by ``field`` (see the module docstring); with
    ``surface`` (2D) the free surface is drawn over them."""
    xlim, zlim = view(state)
    check_image(xlim, zlim, width_in, dpi, what=f"the picture of t = {state.time:g} s")
    plt = _pyplot()
    vals = frame_values(state, field)[state.fluid]
    if vmin is None or vmax is None:
        lo, hi = _robust_range([vals])
        vmin = lo if vmin is None else vmin
        vmax = hi if vmax is None else vmax
    fig, ax = plt.subplots(figsize=figure_size(xlim, zlim, width_in))
    sc = _draw(ax, fig, state, field, vmin, vmax, cmap, xlim, zlim, f"{state.run.name}: ", surface)
    fig.colorbar(sc, ax=ax, label=_label(field, state.dim), shrink=0.9)
    fig.tight_layout()
    out_png = Path(out_png)
    out_png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_png, dpi=dpi)
    plt.close(fig)
    return out_png


def _robust_range(samples: Sequence[np.ndarray]) -> tuple[float, float]:
    v = np.concatenate([np.asarray(s, float).ravel() for s in samples])
    v = v[np.isfinite(v)]
    if v.size == 0:
        return 0.0, 1.0
    lo, hi = np.percentile(v, [1, 99])
    if not hi > lo:
        lo, hi = lo - 0.5 * max(abs(lo), 1.0), hi + 0.5 * max(abs(hi), 1.0)
    return float(lo), float(hi)


def animate(run: Run, out: str | os.PathLike, field: str = "Pressure",
            frames: Iterable[int] | None = None, fps: float = 8.0, vmin: float | None = None,
            vmax: float | None = None,
            cmap: str = "viridis", dpi: int = ANIMATION_DPI, width_in: float = ANIMATION_WIDTH,
            surface: bool = False, progress: Callable[[int, int], None] | None = None) -> Path:
    """Animation of the selected frames: ``.gif`` (pillow) or ``.mp4`` (needs ffmpeg)."""
    from matplotlib.animation import FFMpegWriter, PillowWriter

    plt = _pyplot()
    out = Path(out)
    frames = list(run.select() if frames is None else frames)
    if not (fps > 0 and math.isfinite(fps)):
        raise ValueError(f"fps {fps}: expected a positive number of frames per second")
    if out.suffix.lower() == ".mp4":
        if shutil.which("ffmpeg") is None:
            raise ValueError("an MP4 needs ffmpeg, which is not installed: write a .gif instead")
        writer = FFMpegWriter(fps=fps)
    elif out.suffix.lower() == ".gif":
        writer = PillowWriter(fps=fps)
    else:
        raise ValueError(f"animation file '{out}': use a .gif or .mp4 name")
    # one colour scale and one view for the whole animation, from frames spread over the run
    probe = sorted(set(frames[:: max(1, len(frames) // 12)] + [frames[-1]]))
    samples, lo, hi = [], np.array([np.inf, np.inf]), np.array([-np.inf, -np.inf])
    for k in probe:
        st = run.frame(k)
        samples.append(frame_values(st, field)[st.fluid])
        (a, b), (c, d) = _bounds(st)
        lo, hi = np.minimum(lo, [a, b]), np.maximum(hi, [c, d])
    r_lo, r_hi = _robust_range(samples)
    vmin = r_lo if vmin is None else vmin
    vmax = r_hi if vmax is None else vmax
    xlim, zlim = _limits((lo, hi), run)
    check_image(xlim, zlim, width_in, dpi, len(frames), out.suffix.lower()[1:],
                what=f"the animation '{out.name}'", advice="fewer frames")
    fig, ax = plt.subplots(figsize=figure_size(xlim, zlim, width_in))
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name("." + out.stem + ".part" + out.suffix)  # the finished file appears at once
    cbar = None
    with writer.saving(fig, str(tmp), dpi):
        for done, k in enumerate(frames, 1):
            sc = _draw(ax, fig, run.frame(k), field, vmin, vmax, cmap, xlim, zlim, f"{run.name}: ",
                       surface)
            if cbar is None:
                cbar = fig.colorbar(sc, ax=ax, label=_label(field, run.dim), shrink=0.9)
                fig.tight_layout()
            writer.grab_frame()
            if progress:
                progress(done, len(frames))
    plt.close(fig)
    os.replace(tmp, out)
    return out


def read_reference(path: str | os.PathLike) -> tuple[np.ndarray, np.ndarray, str | None]:
    """A reference series: the first two columns of a CSV (comma, semicolon or blank separated),
    lines starting with '#' skipped. Returns (time, value, the second column's name from a
    non-numeric header line, or None)."""
    t, v, label = [], [], None
    with open(path, encoding="utf-8") as f:
        for line in f:
            s = line.strip()
            if not s or s.startswith("#"):
                continue
            # comma / semicolon / tab separated, else blank separated
            parts = [p.strip() for p in re.split(r"[,;\t]", s)] if re.search(r"[,;\t]", s) else s.split()
            try:
                a, b = float(parts[0]), float(parts[1])
            except (ValueError, IndexError):
                if t:
                    raise ValueError(f"reference '{path}': cannot read the line {s[:60]!r} as "
                                     "two numbers") from None
                if label is None and len(parts) >= 2:
                    label = parts[1]  # a header line
                continue
            t.append(a)
            v.append(b)
    if not t:
        raise ValueError(f"reference '{path}' has no rows of two numbers (time, value)")
    return np.array(t), np.array(v), label


def plot_timeseries(csv_path: str | os.PathLike, out_png: str | os.PathLike,
                    columns: Sequence[str] | None = None, reference: str | os.PathLike | None = None,
                    reference_label: str | None = None, title: str = "", dpi: int = 120) -> Path:
    """Plot ``columns`` (default: all but ``fluid_fraction`` ones) of a wide CSV against time; with
    ``reference``, its (time, value) on the same axes, labelled ``reference_label`` (default: the
    name of its second column, or "reference"). Columns are matched by their full name or
    by a unique substring."""
    from pysphysics.io.gauges import read_gauges

    plt = _pyplot()
    g = read_gauges(csv_path)
    names = list(g.columns)
    if columns:
        chosen = []
        for c in columns:
            hits = [n for n in names if n == c] or [n for n in names if c in n]
            if len(hits) != 1:
                what = "matches no column" if not hits else f"matches {len(hits)} columns"
                raise ValueError(f"column {c!r} {what} of '{csv_path}'; its columns: {'; '.join(names)}")
            chosen.append(hits[0])
    else:
        chosen = [n for n in names if not n.startswith("fluid_fraction")] or names
    # one axis per unit
    units = []
    for n in chosen:
        u = n.split("[", 1)[1].split("]", 1)[0] if "[" in n else ""
        if u not in units:
            units.append(u)
    fig, axes = plt.subplots(len(units), 1, figsize=(9, 1.2 + 2.4 * len(units)), sharex=True,
                             squeeze=False)
    for n in chosen:
        u = n.split("[", 1)[1].split("]", 1)[0] if "[" in n else ""
        ax = axes[units.index(u), 0]
        ax.plot(g.time, g[n], lw=1.2, marker="." if len(g.time) < 60 else None, label=n)
        ax.set_ylabel(f"[{u}]" if u else "")
    if reference is not None:
        rt, rv, name = read_reference(reference)
        axes[0, 0].plot(rt, rv, "k--", lw=1.0, marker="o", ms=3,
                        label=reference_label or name or "reference")
    for ax in axes[:, 0]:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="best")
    axes[-1, 0].set_xlabel("time [s]")
    axes[0, 0].set_title(title or Path(csv_path).name)
    fig.tight_layout()
    out_png = Path(out_png)
    out_png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_png, dpi=dpi)
    plt.close(fig)
    return out_png

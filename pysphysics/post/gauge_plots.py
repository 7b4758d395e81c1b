"""Plots of the gauge records of a run (``pysphysics plot RUNDIR``), with matplotlib."""

from __future__ import annotations

import re
from pathlib import Path


from ..io.gauges import BODIES_FILE, PROBES_FILE, SENSORS_FILE, SURFACE_FILE, read_gauges


def _still_level(comments) -> float | None:
    for c in comments:
        m = re.search(r"still-water level z = ([-+0-9.eE]+) m", c)
        if m:
            return float(m.group(1))
    return None


def plot_surface(path, out, title=""):
    """One panel per surface gauge: elevation above the still-water level against time."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    g = read_gauges(path)
    level = _still_level(g.comments) or 0.0
    names = list(g.columns)
    fig, axes = plt.subplots(len(names), 1, figsize=(9, 1.0 + 1.3 * len(names)), sharex=True,
                             squeeze=False)
    for ax, name in zip(axes[:, 0], names):
        ax.plot(g.time, g[name] - level, lw=0.9)
        ax.axhline(0.0, color="0.6", lw=0.5)
        where = name.split(" at ", 1)[-1]
        ax.set_ylabel("eta [m]")
        ax.text(0.01, 0.85, where, transform=ax.transAxes, fontsize=8)
    axes[-1, 0].set_xlabel("time [s]")
    axes[0, 0].set_title(title or f"free-surface elevation above z = {level:g} m")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def plot_probes(path, out, title=""):
    """Per probe: the velocity components and the pressure against time."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    g = read_gauges(path)
    points = []
    for name in g.columns:
        where = name.split(" at ", 1)[-1]
        if where not in points:
            points.append(where)
    fig, axes = plt.subplots(len(points), 2, figsize=(11, 1.2 + 1.8 * len(points)), sharex=True,
                             squeeze=False)
    for row, where in zip(axes, points):
        for name, series in g.columns.items():
            if not name.endswith(where):
                continue
            if name.startswith("p "):
                row[1].plot(g.time, series, lw=0.9, color="C3")
                row[1].set_ylabel("p [Pa]")
            else:
                row[0].plot(g.time, series, lw=0.9, label=name.split(" ", 1)[0])
        row[0].set_ylabel("velocity [m/s]")
        row[0].legend(fontsize=7, loc="upper right")
        row[0].text(0.01, 0.85, where, transform=row[0].transAxes, fontsize=8)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    return _save(fig, out, title)


def _save(fig, out, title=""):
    """Title, lay out, write and close a figure; returns ``out``."""
    import matplotlib.pyplot as plt

    if title:
        fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def plot_sensors(path, out, title=""):
    """The wall pressure sensors' records (kPa) against time, one panel each."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    g = read_gauges(path)
    fig, axes = plt.subplots(len(g.columns), 1, figsize=(9, 1.2 + 1.6 * len(g.columns)),
                             sharex=True, squeeze=False)
    for ax, (name, series) in zip(axes[:, 0], g.columns.items()):
        ax.plot(g.time, series * 1e-3, lw=0.9, color="C3")
        ax.set_ylabel("p [kPa]")
        ax.text(0.01, 0.85, name.split(" at ", 1)[-1], transform=ax.transAxes, fontsize=8)
    axes[-1, 0].set_xlabel("time [s]")
    return _save(fig, out, title)


def plot_bodies(path, out, title=""):
    """The floating bodies' record: sway (x - x0), heave (z - z0), roll and the fluid's vertical
    force against time, one colour per body."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    g = read_gauges(path)
    bodies = sorted({name.split(" ", 1)[0] for name in g.columns})
    if f"{bodies[0]} theta [deg]" in g.columns:  # 2D
        panels = [("x [m]", "sway x - x0 [m]", True), ("z [m]", "heave z - z0 [m]", True),
                  ("theta [deg]", "roll [deg]", False), ("Fz [N/m]", "fluid Fz [N/m]", False)]
    else:
        panels = [("x [m]", "surge x - x0 [m]", True), ("z [m]", "heave z - z0 [m]", True),
                  ("rotation y [deg]", "rotation about y [deg]", False),
                  ("Fz [N]", "fluid Fz [N]", False)]
    fig, axes = plt.subplots(len(panels), 1, figsize=(9, 7.5), sharex=True)
    for ax, (column, label, relative) in zip(axes, panels):
        for k, body in enumerate(bodies):
            series = g[f"{body} {column}"]
            ax.plot(g.time, series - (series[0] if relative else 0.0), lw=0.9, color=f"C{k}",
                    label=body)
        ax.set_ylabel(label)
        ax.axhline(0.0, color="0.6", lw=0.5)
    axes[0].legend(fontsize=8, loc="upper right")
    axes[-1].set_xlabel("time [s]")
    return _save(fig, out, title)


def plot_run_gauges(run_dir, out_dir=None) -> list[Path]:
    """PNG plots of every gauge file of a run; returns their paths."""
    run_dir = Path(run_dir)
    gdir = run_dir / "gauges"
    out_dir = Path(out_dir) if out_dir else gdir
    out_dir.mkdir(parents=True, exist_ok=True)
    made = []
    if (gdir / SURFACE_FILE).exists():
        made.append(plot_surface(gdir / SURFACE_FILE, out_dir / "surface.png",
                                 f"{run_dir.name}: free-surface elevation"))
    if (gdir / PROBES_FILE).exists():
        made.append(plot_probes(gdir / PROBES_FILE, out_dir / "probes.png",
                                f"{run_dir.name}: probes"))
    if (gdir / SENSORS_FILE).exists():
        made.append(plot_sensors(gdir / SENSORS_FILE, out_dir / "sensors.png",
                                 f"{run_dir.name}: wall pressure sensors"))
    if (gdir / BODIES_FILE).exists():
        made.append(plot_bodies(gdir / BODIES_FILE, out_dir / "bodies.png",
                                f"{run_dir.name}: floating bodies"))
    return made


__all__ = ["plot_surface", "plot_probes", "plot_sensors", "plot_bodies", "plot_run_gauges"]

"""Speed/accuracy study: run a matrix of case variants and plot error against cost.

    pysphysics study cases/dambreak_2d.toml --vary dx=0.04,0.02 --vary kernel=wendland_c2,cubic_spline

Every combination (cartesian product) of the ``--vary`` values is one *member*: the case with
``--set`` overrides, then the member's values, applied as ``KEY=VALUE`` overrides and validated by
:func:`~pysphysics.io.casefile.load_case` -- all members before anything runs, so a bad value fails
in a second, not after an hour of the members before it. Each member runs with
:func:`~pysphysics.runner.run_case` into ``<out>/<member>/`` and is compared with the reference of
its case generator (:data:`REFERENCES`). ``<out>/study.csv`` (rewritten after every member, so an
interrupted study keeps what it measured) and ``<out>/study.png`` (error vs run time and vs
particle-steps) are the result. A member that diverges or fails is recorded with its status and
the study goes on.

Run time: the figure uses the run time *after start-up* (``wall_time_s - startup_s``): the first
member of a study (or the first with a new kernel / term set) pays numba's compilation (10-15 s),
which says nothing about the speed of that member's settings. Both are in the CSV.
"""

from __future__ import annotations

import argparse
import csv
import itertools
import json
import math
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from .derived import smoothing_length

EXIT_OK = 0
EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130

__all__ = ["add_study_parser", "run_study_command", "main", "resolve_key", "parse_vary",
           "hydrostatic_fit", "hydrostatic_bed_pressure_error", "REFERENCES", "Reference"]


class StudyError(ValueError):
    """Bad study input (key, value, option); ``str(err)`` is the user message (exit 2)."""


# --------------------------------------------------------------------------
# references: one entry per case generator
# --------------------------------------------------------------------------
def _lattice(length: float, dx: float) -> float:
    """A length as the generators snap it to the particle lattice."""
    from .cases.geometry import lattice_count

    return lattice_count(length, dx) * dx


def hydrostatic_fit(frame, case) -> dict:
    """Linear fit ``p(z) = slope z + p_bed`` of a still-water frame's interior fluid pressure.

    Interior: fluid particles more than 2h below the free surface and 2h from the side walls
    (there the kernel is truncated or meets the wall particles, and the pressure is not the bulk's),
    as in ``tests/test_still_water.py``. ``frame`` is a :class:`pysphysics.post.results.Frame`
    (points stored (x, 0, z) in 2D, so the vertical is always column 2). Returns ``p_bed`` (Pa, the
    fit at z = 0), ``slope`` (Pa/m), ``rms`` (residual RMS, Pa), ``H`` (m, the water depth on the
    lattice), ``p_ref`` = rho0 g H and ``n`` (particles fitted).
    """
    dx, dim = case.resolution.dx, case.case.dimensions
    h = smoothing_length(case)
    sw = case.still_water
    H = _lattice(sw.water_depth, dx)
    pts = np.asarray(frame.points, dtype=float)
    fluid = np.asarray(frame.arrays["Type"]) == 0
    z = pts[fluid, 2]
    p = np.asarray(frame.arrays["Pressure"], dtype=float)[fluid]
    interior = z < H - 2 * h
    widths = [_lattice(sw.tank_length, dx)] + ([_lattice(sw.tank_width, dx)] if dim == 3 else [])
    for axis, width in enumerate(widths):
        interior &= (pts[fluid, axis] > 2 * h) & (pts[fluid, axis] < width - 2 * h)
    if interior.sum() < 3:
        raise ValueError(f"only {int(interior.sum())} interior fluid particles to fit p(z); refine dx")
    slope, p_bed = np.polyfit(z[interior], p[interior], 1)
    resid = p[interior] - (slope * z[interior] + p_bed)
    return {"p_bed": float(p_bed), "slope": float(slope), "rms": float(np.sqrt(np.mean(resid**2))),
            "H": H, "p_ref": case.fluid.rho0 * case.fluid.gravity * H, "n": int(interior.sum())}


def hydrostatic_bed_pressure_error(frame, case) -> float:
    """``|p_bed - rho0 g H| / (rho0 g H)`` of a still-water frame: does the tank carry its weight?"""
    fit = hydrostatic_fit(frame, case)
    return abs(fit["p_bed"] - fit["p_ref"]) / fit["p_ref"]


def _still_water_errors(run_dir: Path, case) -> dict:
    from .post.results import read_frame, series_index

    t, path = series_index(run_dir)[-1]
    fit = hydrostatic_fit(read_frame(path, time=t), case)
    return {"bed_pressure_error": abs(fit["p_bed"] - fit["p_ref"]) / fit["p_ref"],
            "bed_pressure_pa": fit["p_bed"], "hydrostatic_pa": fit["p_ref"]}


def _front_geometry(case):
    a = case.dambreak.column_width
    return a, case.dambreak.column_height / a


def _dambreak_errors(run_dir: Path, case) -> dict:
    from .post.martin_moyce import compare_front, front_series_from_run

    a, n2 = _front_geometry(case)
    t, x = front_series_from_run(run_dir)
    r = compare_front(t, x, a=a, n2=n2, g=case.fluid.gravity, fit="mean")
    return {"front_mean_error": r.mean_rel_error, "front_max_error": r.max_rel_error,
            "front_shift": r.shift, "front_shift_s": r.shift_seconds,
            "front_mean_error_unshifted": r.mean_rel_error_unshifted,
            "front_max_error_unshifted": r.max_rel_error_unshifted}


def _dambreak_end_time(case) -> float:
    """Last time the Martin & Moyce comparison reads (table T <= 3 plus the largest shift, 0.3),
    rounded up to the 0.01 s frame interval."""
    from .post.martin_moyce import load_front_table

    a, n2 = _front_geometry(case)
    T, _ = load_front_table()
    need = (T[T <= 3.0].max() + 0.3) / math.sqrt(n2 * case.fluid.gravity / a)
    return math.ceil(need / 0.01 - 1e-9) * 0.01


@dataclass(frozen=True)
class Reference:
    """How a generator's runs are scored: ``errors(run_dir, case) -> {column: value}``.

    ``primary`` is the column plotted and printed; ``interval(case, end)`` the output interval the
    comparison needs for a run to ``end`` (used unless ``output.interval`` is set or varied);
    ``end_time(case)`` the simulated time the comparison needs (the default end of every member,
    and the shortest ``--end-time`` accepted), or None: the default is then ``case.end_time``.
    """

    title: str
    columns: tuple[str, ...]
    primary: str
    errors: Callable[[Path, object], dict]
    interval: Callable[[object, float], float]
    end_time: Callable[[object], float] | None = None


REFERENCES: dict[str, Reference] = {
    "dambreak": Reference(
        "Martin & Moyce front, mean rel. error (mean-fitted time shift)",
        ("front_mean_error", "front_max_error", "front_shift", "front_shift_s",
         "front_mean_error_unshifted", "front_max_error_unshifted"),
        "front_mean_error", _dambreak_errors, interval=lambda case, end: 0.01,
        end_time=_dambreak_end_time),
    "still_water": Reference(
        "hydrostatic bed pressure error |p_bed - rho0 g H| / (rho0 g H)",
        ("bed_pressure_error", "bed_pressure_pa", "hydrostatic_pa"),
        "bed_pressure_error", _still_water_errors,
        interval=lambda case, end: end / 10),  # only the last frame is read
}


# --------------------------------------------------------------------------
# the matrix
# --------------------------------------------------------------------------
def resolve_key(name: str) -> str:
    """Full dotted key for ``name``: a full key, or a unique short name or dotted tail
    (``dx`` -> ``resolution.dx``, ``fourtakas.delta`` -> ``physics.fourtakas.delta``)."""
    from .io.schema import iter_keys

    paths = [k.path for k in iter_keys()]
    if name in paths:
        return name
    hits = [p for p in paths if p.endswith("." + name)]
    if len(hits) == 1:
        return hits[0]
    if hits:
        raise StudyError(f"--vary {name}: the short name {name!r} is ambiguous, it matches "
                         f"{', '.join(hits)}; write the full key")
    import difflib

    near = difflib.get_close_matches(name, paths + sorted({p.rsplit('.', 1)[-1] for p in paths}), n=1)
    raise StudyError(f"--vary {name}: no case key {name!r}" +
                     (f"; did you mean {near[0]!r}?" if near else "") +
                     " (keys are listed in docs/case_reference.md)")


def _split_values(text: str) -> list[str]:
    """Split ``V1,V2,...`` on commas outside brackets and quotes (so ``[1, 2],[3, 4]`` is 2 values)."""
    out, cur, depth, quote = [], [], 0, None
    for ch in text:
        if quote:
            quote = None if ch == quote else quote
        elif ch in "\"'":
            quote = ch
        elif ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
        elif ch == "," and depth == 0:
            out.append("".join(cur).strip())
            cur = []
            continue
        cur.append(ch)
    out.append("".join(cur).strip())
    return out


@dataclass
class Axis:
    """One ``--vary``: the key as typed (``label``), its full ``path`` and the value texts."""

    label: str
    path: str
    values: list[str]


def parse_vary(spec: str) -> Axis:
    """``"dx=0.04,0.02"`` -> ``Axis("dx", "resolution.dx", ["0.04", "0.02"])``."""
    if "=" not in spec:
        raise StudyError(f"--vary {spec}: expected KEY=V1,V2,..., e.g. --vary dx=0.04,0.02")
    label, text = (s.strip() for s in spec.split("=", 1))
    values = _split_values(text)
    if not label or any(v == "" for v in values):
        raise StudyError(f"--vary {spec}: expected KEY=V1,V2,... with no empty values")
    if len(set(values)) != len(values):
        raise StudyError(f"--vary {spec}: a value is listed twice")
    return Axis(label, resolve_key(label), values)


@dataclass
class Member:
    """One combination: its name (directory), label (for humans), values and resolved case."""

    index: int
    name: str
    label: str
    values: dict[str, str]  # axis label -> value text
    case: object
    end_time: float
    row: dict = field(default_factory=dict)


def _safe(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9._+-]+", "_", text).strip("_") or "v"


def build_members(case_path, axes: list[Axis], overrides: list[str], end_time=None) -> list[Member]:
    """Resolve and validate every member (raises StudyError naming the member)."""
    from .io.casefile import CaseError, load_case, parse_override

    paths = [a.path for a in axes]
    for p in set(paths):
        if paths.count(p) > 1:
            raise StudyError(f"--vary: {p} is varied twice; give all its values in one --vary")
    try:
        set_keys = {parse_override(o).key for o in overrides}
        base = load_case(case_path, overrides)
    except CaseError as e:
        raise StudyError(str(e)) from None
    for p in paths:
        if p in set_keys:
            raise StudyError(f"{p} is both --set and --vary; drop one")
    if "case.generator" in paths:
        raise StudyError("--vary case.generator: a study compares members against one reference; "
                         "run one study per generator")
    ref = REFERENCES.get(base.case.generator)
    if ref is None:
        raise StudyError(f"no reference for generator {base.case.generator!r} (known: "
                         f"{', '.join(REFERENCES)})")
    auto_interval = "output.interval" not in set_keys | set(paths)
    explicit_end = "case.end_time" in set_keys | set(paths)
    members = []
    combos = list(itertools.product(*[a.values for a in axes]))
    width = len(str(len(combos)))
    for i, combo in enumerate(combos, 1):
        vals = {a.label: v for a, v in zip(axes, combo)}
        label = " ".join(f"{k}={v}" for k, v in vals.items()) or "base"
        name = f"{i:0{width}d}_" + ("__".join(f"{_safe(k)}-{_safe(v)}" for k, v in vals.items()) or "base")
        extra = [f"{a.path}={v}" for a, v in zip(axes, combo)]
        try:
            case = load_case(case_path, [*overrides, *extra])
            end = end_time if end_time is not None else (
                case.case.end_time if explicit_end or ref.end_time is None else ref.end_time(case))
            if auto_interval:
                case = case.with_overrides([f"output.interval={ref.interval(case, end)!r}"])
        except CaseError as e:
            raise StudyError(f"member [{i}/{len(combos)}] {label}: {e}") from None
        need = ref.end_time(case) if ref.end_time else None
        if need is not None and end < need - 1e-9:
            raise StudyError(f"member [{i}/{len(combos)}] {label}: end time {end:g} s is too short "
                             f"for the reference comparison, which needs t >= {need:.4g} s")
        members.append(Member(i, name, label, vals, case, end))
    return members


# --------------------------------------------------------------------------
# running, recording, plotting
# --------------------------------------------------------------------------
BASE_COLUMNS = ("member",)
RUN_COLUMNS = ("particles", "steps", "particle_steps", "wall_time_s", "startup_s", "run_time_s",
               "particle_steps_per_s", "status")


def _columns(axes, ref) -> list[str]:
    return [*BASE_COLUMNS, *[a.label for a in axes], *RUN_COLUMNS, *ref.columns]


def _fill_run(row: dict, data: dict):
    row["particles"] = data["particles"]
    row["steps"] = data["steps"]
    row["particle_steps"] = data["particles"] * data["steps"]
    row["wall_time_s"] = data["wall_time"]
    row["startup_s"] = data["startup_time"]
    row["run_time_s"] = data["wall_time"] - data["startup_time"]
    row["particle_steps_per_s"] = data["particle_steps_per_second"]


def run_member(m: Member, out: Path, threads, ref: Reference) -> dict:
    """Run one member and score it; never raises except KeyboardInterrupt."""
    from .runner import run_case
    from .solver import SimulationDiverged

    run_dir = out / m.name
    row = {"member": m.name, **m.values}
    try:
        summary = run_case(m.case, out=run_dir, threads=threads, end_time=m.end_time)
        _fill_run(row, {k: getattr(summary, k) for k in
                        ("particles", "steps", "wall_time", "startup_time", "particle_steps_per_second")})
    except SimulationDiverged as e:
        row["status"] = f"diverged: {e}"
    except Exception as e:  # noqa: BLE001 - a failed member is data, the study goes on
        row["status"] = f"error: {type(e).__name__}: {e}"
    else:
        try:
            row.update(ref.errors(run_dir, m.case))
            row["status"] = "ok"
        except Exception as e:  # noqa: BLE001
            row["status"] = f"error: reference comparison: {e}"
    if "particles" not in row:  # run_case writes summary.json even when the run fails
        try:
            _fill_run(row, json.loads((run_dir / "summary.json").read_text()))
        except (OSError, ValueError, KeyError):
            pass
    return row


def write_csv(path: Path, columns: list[str], rows: list[dict]):
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=columns, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})
    tmp.replace(path)


def plot_study(path: Path, members: list[Member], ref: Reference, title: str) -> Path:
    """Two panels, one labelled point per successful member: error (%) vs run time after start-up
    and vs particle-steps, both log x. Matplotlib object API + Agg: no display needed."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.ticker import NullFormatter

    ok = [m for m in members if m.row.get("status") == "ok"
          and math.isfinite(m.row.get(ref.primary, math.nan))]
    fig = Figure(figsize=(11, 4.6), dpi=120)
    FigureCanvasAgg(fig)
    panels = (("run_time_s", "run time after start-up (s)"), ("particle_steps", "particle-steps"))
    for i, (col, xlabel) in enumerate(panels):
        ax = fig.add_subplot(1, 2, i + 1)
        for m in ok:
            x, y = max(m.row[col], 1e-12), 100 * m.row[ref.primary]
            ax.plot(x, y, "o", color="tab:blue")
            ax.annotate(m.label, (x, y), textcoords="offset points", xytext=(4, 4), fontsize=7)
        ax.set_xscale("log")
        ax.xaxis.set_minor_formatter(NullFormatter())  # short ranges: minor labels overlap
        ax.margins(x=0.35, y=0.12)  # room for the labels, right of each point
        ax.set_xlabel(xlabel)
        ax.set_ylabel(f"{ref.primary.replace('_', ' ')} (%)")
        ax.set_ylim(bottom=0)
        ax.grid(True, which="both", alpha=0.3)
        if not ok:
            ax.text(0.5, 0.5, "no successful member", ha="center", transform=ax.transAxes)
    failed = len(members) - len(ok)
    fig.suptitle(f"{title}: {ref.title}" + (f"  ({failed} member(s) failed, not shown)" if failed else ""),
                 fontsize=9)
    fig.tight_layout()
    fig.savefig(path, format="png")
    return path


def _describe(row: dict, ref: Reference) -> str:
    if row.get("status") != "ok":
        return row.get("status", "?")
    return (f"ok, {row['wall_time_s']:.1f} s, {ref.primary.replace('_', ' ')} "
            f"{100 * row[ref.primary]:.3g} %")


def study(case_path, axes: list[Axis], overrides=(), out=None, end_time=None, threads=None,
          stream=None) -> list[Member]:
    """Validate, run and record the whole matrix; returns the members with their CSV rows.

    Raises StudyError on bad input (before anything runs)."""
    from .jit import set_threads

    stream = stream or sys.stderr
    if end_time is not None and not end_time > 0:
        raise StudyError(f"--end-time {end_time}: expected a positive time in seconds")
    members = build_members(case_path, axes, list(overrides), end_time)
    for w in dict.fromkeys(w for m in members for w in m.case.warnings):
        stream.write(f"warning: {w}\n")
    try:
        set_threads(threads)
    except ValueError as e:
        raise StudyError(str(e)) from None
    base = members[0].case
    ref = REFERENCES[base.case.generator]
    out = Path(out) if out else Path("runs") / f"study_{base.case.name}"
    out.mkdir(parents=True, exist_ok=True)
    columns = _columns(axes, ref)
    for m in members:
        stream.write(f"[{m.index}/{len(members)}] {m.label} ... ")
        stream.flush()
        m.row = run_member(m, out, threads, ref)
        stream.write(_describe(m.row, ref) + "\n")
        stream.flush()
        write_csv(out / "study.csv", columns, [x.row for x in members if x.row])
    plot_study(out / "study.png", members, ref, f"{base.case.name} study")
    stream.write(f"study: {out / 'study.csv'}, {out / 'study.png'}\n")
    return members


# --------------------------------------------------------------------------
# command line
# --------------------------------------------------------------------------
def add_study_parser(subparsers) -> argparse.ArgumentParser:
    """Register ``study`` on an argparse ``add_subparsers()`` object; returns its parser."""
    p = subparsers.add_parser(
        "study", help="run a matrix of case variants; error vs runtime",
        description="Run every combination of the --vary values, compare each with the case's "
                    "reference, write <out>/study.csv and <out>/study.png. Exit 0 when the study "
                    "completed (failed members are recorded), 2 on bad input.")
    p.add_argument("case", help="case file (TOML), e.g. cases/dambreak_2d.toml")
    p.add_argument("--vary", action="append", default=[], metavar="KEY=V1,V2,...",
                   help="values of one key (full dotted key or unique short name, e.g. "
                        "dx=0.04,0.02); repeat for more keys, the matrix is their product")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a case key for every member (repeatable)")
    p.add_argument("--out", help="study directory (default runs/study_<case name>)")
    p.add_argument("--end-time", type=float, help="simulated end time of every member (s); default: "
                   "what the reference needs (dam break), else case.end_time")
    p.add_argument("--threads", type=int, help="numba threads (default: all cores)")
    return p


def run_study_command(args) -> int:
    """Run ``pysphysics study`` from parsed arguments; returns the exit code (0, 2 or 130)."""
    try:
        axes = [parse_vary(s) for s in args.vary]
        study(args.case, axes, args.overrides, args.out, args.end_time, args.threads)
    except StudyError as e:
        print(f"error: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("\ninterrupted: study.csv holds the members finished so far", file=sys.stderr)
        return EXIT_INTERRUPTED
    return EXIT_OK


def main(argv=None) -> int:
    """``python -m pysphysics.study CASE ...`` (same options as ``pysphysics study``)."""
    parser = argparse.ArgumentParser(prog="pysphysics")
    add_study_parser(parser.add_subparsers(dest="command", required=True))
    return run_study_command(parser.parse_args(["study", *(sys.argv[1:] if argv is None else argv)]))


if __name__ == "__main__":
    sys.exit(main())

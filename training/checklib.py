"""Helpers shared by the exercise checks (``training/NN_name/check.py``).

A check reads one or more run directories (or the directory of a ``pysphysics study``, which
stands for its members), measures something, compares it with what the physics predicts and
prints one line per comparison:

    PASS  front, mean error after the time shift: 1.58 % (expected < 3 %: ...)

It exits 0 when every comparison passes, 1 when one fails and 2 when the input is not usable (no
run directory, a run still going, a particle frame or gauge file that is missing, truncated,
corrupt or not written by pysphysics, ...), with one message naming the file and what is wrong.
``--quick`` selects the looser tolerances of the shortened exercise (coarse dx, short end time);
each check says what they are and why.

Unusable files: the package's readers raise :class:`pysphysics.post.results.ResultsError` with a
message naming the file (missing, empty, truncated, corrupt, not an UnstructuredGrid), and
:func:`read_frame` / :func:`particle_frames` add the point arrays a check reads (a valid VTU from
another program has none of them); :func:`run_main` turns both that and :class:`InputError` into
the message and exit code 2.

Nothing here is part of the solver: it only reads what ``pysphysics run`` wrote, with the
package's own readers (``pysphysics.post.results``, ``pysphysics.io.gauges``).
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from pathlib import Path

try:
    import numpy as np

    import pysphysics  # noqa: F401  (the checks read runs with the package's own readers)

    del pysphysics
except ImportError as _e:  # run with a Python that does not have pysphysics installed
    sys.stderr.write(
        f"error: {_e.name or _e} is not importable from this Python ({sys.executable}). Run the "
        "check with the Python of the environment where you installed pysphysics, e.g. activate "
        "it (. .venv/bin/activate) and use `python training/...`, or "
        "`.venv/bin/python training/...`.\n")
    raise SystemExit(2) from None

EXIT_PASS, EXIT_FAIL, EXIT_BAD_INPUT = 0, 1, 2


class InputError(Exception):
    """The run directories given cannot be checked; the message says why."""


class Checker:
    """Collects PASS/FAIL lines and turns them into an exit code."""

    def __init__(self, title: str, quick: bool, stream=None):
        self.title = title
        self.quick = quick
        self.stream = stream or sys.stdout
        self.results: list[tuple[bool, str]] = []
        mode = "quick (shortened form, loose tolerances)" if quick else "full exercise"
        self.say(f"== {title} -- {mode}")

    def say(self, text: str = ""):
        self.stream.write(text + "\n")
        self.stream.flush()

    def info(self, text: str):
        self.say(f"      {text}")

    def check(self, name: str, ok: bool, measured: str, expected: str, why: str = "") -> bool:
        ok = bool(ok)
        self.results.append((ok, name))
        line = f"{'PASS' if ok else 'FAIL'}  {name}: {measured} (expected {expected}"
        self.say(line + (f"; {why})" if why else ")"))
        return ok

    def finish(self) -> int:
        failed = [n for ok, n in self.results if not ok]
        if not self.results:
            self.say("nothing was checked")
            return EXIT_FAIL
        if failed:
            self.say(f"== {len(failed)} of {len(self.results)} checks FAILED: {', '.join(failed)}")
            return EXIT_FAIL
        self.say(f"== all {len(self.results)} checks PASSED")
        return EXIT_PASS


def parser(description: str, min_runs: int = 1) -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=description)
    p.add_argument("run_dirs", nargs="+" if min_runs else "*", metavar="RUNDIR",
                   help="run directories written by `pysphysics run` (or a `pysphysics study` "
                        "directory, which stands for all its members)")
    p.add_argument("--quick", action="store_true",
                   help="the shortened form of the exercise: coarse particles, short end time, "
                        "looser tolerances (what tests/test_training.py runs)")
    return p


def expand_run_dirs(paths) -> list[Path]:
    """Run directories, a study directory replaced by its members (in study.csv order)."""
    out = []
    for p in map(Path, paths):
        if (p / "study.csv").is_file():
            with open(p / "study.csv", newline="") as f:
                members = [row["member"] for row in csv.DictReader(f)]
            if not members:
                raise InputError(f"{p}/study.csv lists no members (has the study started?)")
            out += [p / m for m in members]
        else:
            out.append(p)
    for p in out:
        if not p.is_dir():
            raise InputError(f"{p}: no such directory (give the run directory that "
                             "`pysphysics run ... --out DIR` wrote)")
        if not (p / "case.toml").is_file():
            raise InputError(f"{p}: not a run directory (it has no case.toml)")
        if not (p / "summary.json").is_file():
            raise InputError(f"{p}: the run has not finished yet (no summary.json); wait for it, "
                             "or check a finished run")
    return out


def load_run(run_dir: Path):
    """The resolved case (``case.toml``) and ``summary.json`` of a run directory."""
    from pysphysics.io.casefile import CaseError, load_case

    try:
        case = load_case(run_dir / "case.toml")
    except CaseError as e:
        raise InputError(f"{run_dir}/case.toml: {e}") from None
    try:
        summary = json.loads((run_dir / "summary.json").read_text())
    except (OSError, ValueError) as e:
        raise InputError(f"{run_dir}/summary.json cannot be read: {e}") from None
    if "outcome" not in summary:  # written by an older pysphysics
        end = case.case.end_time
        reached = summary.get("simulated_time", 0.0)
        summary["outcome"] = "done" if reached >= end * (1 - 1e-9) else f"stopped at t = {reached:g} s"
    return case, summary


def one_run(run_dirs, *generators):
    """(run_dir, case, summary) of the single run directory an exercise checks, made by one of
    ``generators``."""
    runs = expand_run_dirs(run_dirs)
    if len(runs) != 1:
        raise InputError("give one run directory")
    run = runs[0]
    case, summary = load_run(run)
    require_generator(case, run, *generators)
    return run, case, summary


def require_generator(case, run_dir, *generators):
    if case.case.generator not in generators:
        raise InputError(f"{run_dir} is a {case.case.generator!r} run; this exercise checks "
                         f"{' or '.join(repr(g) for g in generators)} runs")


def loglog_slope(x, y) -> float:
    """Least-squares slope of log y against log x (the exponent p of y ~ x^p)."""
    lx = [math.log(v) for v in x]
    ly = [math.log(v) for v in y]
    n = len(lx)
    mx, my = sum(lx) / n, sum(ly) / n
    sxx = sum((a - mx) ** 2 for a in lx)
    return sum((a - mx) * (b - my) for a, b in zip(lx, ly)) / sxx


def pct(x: float) -> str:
    return f"{100 * x:.2f} %"


def check_hydrostatic_line(chk: "Checker", name: str, z, p, h: float, depth: float, rho0: float,
                           g: float, source: str, more: str = ""):
    """The pressure along a vertical line at t = 0 against rho0 g (depth - z), within 1 % of
    rho0 g depth, at the points more than 2h from the bed and the surface (where Shepard's
    interpolation is one-sided); an InputError naming ``source`` (and suggesting ``more``) when
    fewer than 3 points are there. ``depth`` is the column's 2a in the exercises."""
    z, p = np.asarray(z, float), np.asarray(p, float)
    inner = (z >= 2 * h) & (z <= depth - 2 * h) & np.isfinite(p)
    if inner.sum() < 3:
        raise InputError(f"{source}: fewer than 3 line points between 2h and 2a - 2h{more}")
    err = np.abs(p[inner] - rho0 * g * (depth - z[inner])) / (rho0 * g * depth)
    return chk.check(f"{name} at t = 0: hydrostatic pressure", err.max() < 0.01,
                     f"largest |p - rho0 g (2a - z)| = {pct(err.max())} of rho0 g 2a over "
                     f"{int(inner.sum())} points", "< 1.00 %", "the run starts from rest, "
                     "hydrostatic; Shepard is one-sided only within 2h of the bed and of the surface")


def read_frame(path, time: float | None = None, need=()):
    """One particle frame (:func:`pysphysics.post.results.read_frame`) with the point arrays
    ``need`` checked: a ResultsError naming the file if it is unreadable or lacks one of them."""
    from pysphysics.post.results import read_frame as read
    from pysphysics.post.results import require_arrays

    frame = read(path, time=time)
    require_arrays(frame, need)
    return frame


def particle_frames(run_dir, need=()):
    """The frames of a run one by one (:func:`pysphysics.post.results.iter_series`), each with the
    point arrays ``need`` checked as in :func:`read_frame`."""
    from pysphysics.post.results import iter_series, require_arrays

    for frame in iter_series(run_dir):
        require_arrays(frame, need)
        yield frame


def run_main(fn, argv=None) -> int:
    """Call ``fn(argv)``, turning an InputError, or a ResultsError (a result file that cannot be
    used; the message names it), into a message and exit code 2."""
    from pysphysics.post.results import ResultsError

    try:
        return fn(argv)
    except (InputError, ResultsError) as e:
        print(f"error: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT


# --------------------------------------------------------------------------------------------------
# waves (exercises 05 and 06)


def local_depth(case, x: float) -> float:
    """Still-water depth at x of a wave-tank case: the flat bed, then the beach (m)."""
    wt = case.wavetank
    if wt.beach_slope > 0 and x > wt.beach_toe:
        return wt.depth - wt.beach_slope * (x - wt.beach_toe)
    return wt.depth


def arrival_time(case, x: float) -> float:
    """When the fully ramped wave train reaches x: the end of the paddle's ramp plus the travel
    time at the linear group velocity over the local depth, integral of dx / c_g(h(x))."""
    from pysphysics.waves import group_velocity

    wm = case.wavemaker
    xs = np.linspace(0.0, x, 400)
    hs = np.array([max(local_depth(case, v), 0.25 * case.resolution.dx) for v in xs])
    cg = np.asarray(group_velocity(wm.period, hs, case.fluid.gravity))
    inv = 1.0 / cg
    travel = float(np.sum(0.5 * (inv[1:] + inv[:-1]) * np.diff(xs)))
    return wm.ramp_periods * wm.period + travel


def surface_gauges(run_dir: Path):
    """``[(x, time, z_surface), ...]`` of a run's surface gauges (gauges/surface.csv)."""
    from pysphysics.io.gauges import SURFACE_FILE, read_gauges

    path = Path(run_dir) / "gauges" / SURFACE_FILE
    if not path.is_file():
        raise InputError(f"{run_dir} has no gauges/{SURFACE_FILE}: the case named no surface "
                         "gauges ([gauges] surface_x)")
    try:
        series = read_gauges(path)
        return [(float(name.rsplit("=", 1)[1]), series.time, z) for name, z in series.columns.items()]
    except OSError as e:
        raise InputError(f"{path} cannot be read: {e.strerror or e}") from None
    except (ValueError, IndexError) as e:  # not numbers, a row cut short, not our header
        raise InputError(f"{path} is not a readable gauge record (truncated, or not written by "
                         f"pysphysics?): {e}") from None


def measured_waves(case, run_dir: Path, periods: float | None):
    """Zero up-crossing waves at every surface gauge, in the window from one period after the
    fully ramped train arrives, over ``periods`` periods (None: to the end of the record)."""
    from pysphysics.post.wave_analysis import zero_upcrossing_waves

    T = case.wavemaker.period
    out = []
    for x, t, z in surface_gauges(run_dir):
        t0 = arrival_time(case, x) + T
        t1 = t0 + periods * T + 0.25 * T if periods else float(t[-1])
        st = zero_upcrossing_waves(t, z, t0, t1)
        out.append({"x": x, "h": local_depth(case, x), "t0": t0, "t1": t1, "H": st.height,
                    "T": st.period, "n": st.count, "heights": st.heights})
    return out

"""Exercise 04 check: the Courant number at which the run blows up, and what the guard said.

    python training/04_stability/check.py runs/ex04_cfl0.2 runs/ex04_cfl1.0 runs/ex04_cfl3.0
    python training/04_stability/check.py runs/ex04_quick_* --quick      # the shortened form

For every run directory it reads the Courant number (time.cfl of case.toml), the outcome
(summary.json) and, for a run a guard stopped, the guard's message in run.log and the two files
it wrote: failure_last_good.vtu (the state before the failing step) and failure_offending.vtu
(the particles that failed). It prints which guard stopped the run, the exit code that
`pysphysics run` returned for it (3: diverged -- "density", "non-finite", "dt collapse";
4: particles lost -- "escaped", "penetrated"), when, and where the offending particles were.

Checks (the same in the quick form: nothing here depends on the resolution):
  * at least one run was stopped by a guard, and each such run has its message in run.log and
    both failure files, readable;
  * at least one run finished, and every run that finished has a smaller CFL than every run
    that failed: there is one stability limit, and the check brackets it;
  * the default CFL = 0.2 (or any CFL <= 0.3 you ran) finished.
Why a limit exists: the explicit time step must resolve the fastest signal, sound at c0 = 10
sqrt(gH), over a fraction of the smoothing length: dt = CFL h / (c0 + ...) (Monaghan & Kos 1999).
Past the scheme's limit (measured between CFL 1.0 and 1.5 for this dam break at dx = a/50,
between 1.5 and 2 at a/10) an error grows every step instead of decaying, and within a few steps
the density leaves its band. The check also prints the range of the water pressure of every
finished run at t = 0.3 s: close to the limit a run can finish with a pressure field full of
spikes (measured at a/50: -0.3..15.7 kPa at CFL 0.2, -53..52 kPa at CFL 1.0).
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from checklib import Checker, expand_run_dirs, load_run, parser, read_frame, run_main  # noqa: E402

import numpy as np  # noqa: E402

EXIT_CODE = {"density": 3, "non-finite": 3, "dt collapse": 3, "escaped": 4, "penetrated": 4}


def inspect(run):
    case, summary = load_run(run)
    outcome = summary["outcome"]
    r = {"run": run, "cfl": case.time.cfl, "outcome": outcome, "steps": summary["steps"],
         "time": summary["simulated_time"], "end": case.case.end_time, "failed": False}
    m = re.match(r"failed \((.+)\)", outcome)
    if m:
        r.update(failed=True, guard=m.group(1))
        log = (run / "run.log").read_text(errors="replace") if (run / "run.log").exists() else ""
        lines = [ln for ln in log.splitlines() if ln.startswith("guard failed:")]
        r["message"] = lines[-1][len("guard failed: "):] if lines else None
        r["files"] = {}
        from pysphysics.post.results import ResultsError

        # an unreadable failure file is a finding of this check (the guard's diagnosis is not
        # there to look at): it becomes a FAIL line naming the file, not a refusal
        need = {"failure_last_good.vtu": (), "failure_offending.vtu": ("Density",)}
        for name in ("failure_last_good.vtu", "failure_offending.vtu"):
            try:
                r["files"][name] = read_frame(run / name, need=need[name])
            except ResultsError as e:
                r["files"][name] = e
    return r


def main(argv=None) -> int:
    args = parser(__doc__.splitlines()[0]).parse_args(argv)
    runs = sorted((inspect(r) for r in expand_run_dirs(args.run_dirs)), key=lambda r: r["cfl"])
    chk = Checker("Exercise 04: stability and the guards", args.quick)
    for r in runs:
        state = r["outcome"] if not r["failed"] else f"STOPPED by guard '{r['guard']}'"
        chk.say(f"  CFL {r['cfl']:<5g} {state:<32} {r['steps']:6d} steps, reached t = {r['time']:.4g} s   ({r['run']})")
    failed = [r for r in runs if r["failed"]]
    done = [r for r in runs if r["outcome"] == "done"]
    if not chk.check("a guard stopped a run", failed, f"{len(failed)} of {len(runs)} run(s) stopped",
                     "at least one", "raise time.cfl until one does (README)"):
        return chk.finish()
    for r in failed:
        g = r["guard"]
        chk.say(f"- CFL {r['cfl']:g}: guard '{g}' -> `pysphysics run` exited with code "
                f"{EXIT_CODE.get(g, '?')} ({'diverged' if EXIT_CODE.get(g) == 3 else 'particles lost'})")
        if r["message"]:
            chk.info(f"message: {r['message']}")
        good = r["files"]["failure_last_good.vtu"]
        bad = r["files"]["failure_offending.vtu"]
        readable = not isinstance(good, Exception) and not isinstance(bad, Exception)
        chk.check(f"CFL {r['cfl']:g}: diagnosis written", bool(r["message"]) and readable,
                  "message in run.log, failure_last_good.vtu and failure_offending.vtu "
                  + ("readable" if readable else f"NOT readable: {good if isinstance(good, Exception) else bad}"),
                  "all three", "what a guard leaves for you to look at")
        if readable and len(bad.points):
            pts = np.asarray(bad.points)
            rho = np.asarray(bad["Density"])
            chk.info(f"{len(pts)} offending particle(s) around x = {pts[:, 0].mean():.3f} m, "
                     f"z = {pts[:, 2].mean():.3f} m; density {rho.min():.1f} .. {rho.max():.1f} kg/m^3; "
                     f"last good state at t = {good.time:.4g} s")
    if done:
        worst_ok = max(r["cfl"] for r in done)
        best_bad = min(r["cfl"] for r in failed)
        chk.check("one stability limit", worst_ok < best_bad,
                  f"finished up to CFL {worst_ok:g}, stopped from CFL {best_bad:g}",
                  "every finished run below every stopped one",
                  "the explicit scheme is stable below a limit and unstable above it")
        if worst_ok < best_bad:
            chk.info(f"the limit lies between CFL {worst_ok:g} and {best_bad:g}: bisect it with one "
                     f"more run at CFL {0.5 * (worst_ok + best_bad):g}")
    else:
        chk.check("one stability limit", False, "no run finished", "a finished run to compare with",
                  "run the default CFL = 0.2 too")
    # A run that finishes is not yet a run that is right: the pressure near the limit.
    from pysphysics.post.results import ResultsError, series_index

    for r in done:
        try:
            frames = series_index(r["run"])
        except ResultsError:
            continue
        t_show = min(0.3, frames[-1][0])
        t, path = min(frames, key=lambda f: abs(f[0] - t_show))
        f = read_frame(path, t, need=("Pressure", "Type"))  # unusable: exit 2, naming the file
        p = np.asarray(f["Pressure"])[np.asarray(f["Type"]) == 0]
        if not p.size:
            chk.info(f"CFL {r['cfl']:g}: no water particles in {path} (t = {t:.2f} s)")
            continue
        chk.info(f"CFL {r['cfl']:g}: water pressure at t = {t:.2f} s from {p.min() / 1e3:.1f} to "
                 f"{p.max() / 1e3:.1f} kPa")
    small = [r for r in runs if r["cfl"] <= 0.3]
    if small:
        chk.check("the default CFL is safe", all(r["outcome"] == "done" for r in small),
                  ", ".join(f"CFL {r['cfl']:g}: {r['outcome']}" for r in small), "done",
                  "0.1-0.3 is the usual range")
    else:
        chk.info("no run with CFL <= 0.3: add the default (time.cfl = 0.2) as the reference")
    return chk.finish()


if __name__ == "__main__":
    sys.exit(run_main(main))

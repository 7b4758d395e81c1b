"""Command line: ``pysphysics run CASE``, ``pysphysics check CASE``, ``pysphysics study CASE``,
``pysphysics plot RUNDIR``.

Exit codes: 0 success; 2 bad input (case file, options, run directory, checkpoint); 3 the
simulation diverged (non-finite state, density out of its band, collapsing time step); 4 particles
lost (left the domain or crossed a wall); 5 an output file could not be written (disk full, file
system error; everything written before stays readable); 130 / 143 stopped by SIGINT (Ctrl-C) /
SIGTERM after writing a final frame and a checkpoint (continue with ``--restart``).
No physics here: the CLI reads options, calls :mod:`pysphysics.runner` and reports.
"""

from __future__ import annotations

import argparse
import math
import os
import sys

EXIT_OK = 0
EXIT_BAD_INPUT = 2
EXIT_DIVERGED = 3
EXIT_PARTICLES_LOST = 4
EXIT_OUTPUT_FAILED = 5
EXIT_SIGINT = 130
EXIT_SIGTERM = 143


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="pysphysics", description="Weakly-compressible SPH for "
                                "free-surface flows. Exit codes: 0 ok, 2 bad input, 3 diverged, "
                                "4 particles lost, 5 output not writable, 130/143 stopped by SIGINT/SIGTERM "
                                "(restartable).")
    sub = p.add_subparsers(dest="command", required=True)
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("case", help="case file (TOML), e.g. cases/dambreak_2d.toml")
    common.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="override a case key, e.g. --set resolution.dx=0.01 (repeatable)")
    from .backends import BACKENDS

    common.add_argument("--backend", metavar="{" + ",".join(BACKENDS.names) + "}",
                        help="where the steps run, overriding the case's run.backend (default: "
                        f"the case's, else {BACKENDS.default}); physics.precision follows it "
                        "unless the case sets it")
    r = sub.add_parser("run", parents=[common], help="run a case")
    r.add_argument("--end-time", type=float, help="stop at this simulated time (s)")
    r.add_argument("--out", help="run directory (default: output.directory or runs/<name>)")
    r.add_argument("--threads", type=int, help="numba threads (default: all cores)")
    r.add_argument("--restart", metavar="RUNDIR", help="continue the run in RUNDIR from its checkpoint")
    r.add_argument("--overwrite", action="store_true",
                   help="replace an earlier run in the run directory (refused otherwise)")
    sub.add_parser("check", parents=[common], help="validate a case and print derived values")
    from .study import add_study_parser

    add_study_parser(sub)
    from .post.commands import add_post_parsers

    add_post_parsers(sub)
    pl = sub.add_parser("plot", help="plot the gauge records (gauges/*.csv) of a run directory")
    pl.add_argument("run_dir", metavar="RUNDIR", help="a run directory, e.g. runs/wavetank_piston")
    pl.add_argument("--out", help="folder for the PNG files (default: RUNDIR/gauges)")
    return p


def _plot(args) -> int:
    from pathlib import Path

    from .post.gauge_plots import plot_run_gauges

    run_dir = Path(args.run_dir)
    if not (run_dir / "gauges").is_dir():
        print(f"error: {run_dir} has no gauges/ folder: the case named no [gauges] (surface_x, "
              "probe_x), or this is not a run directory", file=sys.stderr)
        return EXIT_BAD_INPUT
    try:
        made = plot_run_gauges(run_dir, args.out)
    except (OSError, ValueError) as e:
        print(f"error: cannot plot the gauges of {run_dir}: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    for m in made:
        print(m)
    return EXIT_OK


def _overrides(args) -> list:
    """The case overrides of the command line: the ``--set``'s, then ``--backend`` (which names
    itself in messages; the loader checks its value like any key's)."""
    from .io.casefile import Override

    extra = [] if args.backend is None else [Override.from_option("--backend", "run.backend",
                                                                  args.backend)]
    return list(args.overrides) + extra


def _load(args):
    from .io.casefile import load_case

    case = load_case(args.case, _overrides(args))
    for w in case.warnings:
        print(f"warning: {w}", file=sys.stderr)
    return case


def main(argv=None) -> int:
    from .parallel.comm import launched_rank, launched_size

    args = _parser().parse_args(argv)
    if launched_size() > 1 and launched_rank() != 0:
        # one of several MPI ranks: rank 0 speaks for them all (they meet the same errors)
        sys.stdout = sys.stderr = open(os.devnull, "w")
    if args.command == "study":
        from .study import run_study_command

        return run_study_command(args)
    if args.command in ("probe", "grid", "surface", "integrate", "render"):
        from .post.commands import run_post_command

        return run_post_command(args)
    if args.command == "plot":
        return _plot(args)
    from .io.casefile import CaseError

    try:
        case = _load(args)
        if args.command == "run" and args.end_time is not None and not 0 < args.end_time < math.inf:
            raise CaseError(f"--end-time {args.end_time}: expected a positive, finite time in seconds")
    except CaseError as e:
        print(f"error: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    if args.command == "check":
        from .assemble import build, describe

        try:
            derived = describe(build(case))
        except CaseError as e:  # refused by the build: a backend this machine lacks; once the
            # scene is built, the run length, gauges, dt
            print(f"error: {e}", file=sys.stderr)
            return EXIT_BAD_INPUT
        print(case.to_toml())
        print("# derived values")
        print(derived)
        return EXIT_OK
    return _run(case, args)


def restart_command(args, run_dir) -> str:
    """The command that continues the run of ``args`` from its checkpoint in ``run_dir``: the same
    case, the same ``--set`` overrides (the checkpoint holds the case they made), the same end."""
    import shlex

    words = ["pysphysics", "run", args.case]
    for o in args.overrides:
        words += ["--set", o]
    if args.backend is not None:
        words += ["--backend", args.backend]
    words += ["--restart", str(run_dir)]
    if args.end_time is not None:
        words += ["--end-time", repr(args.end_time)]
    return " ".join(shlex.quote(w) for w in words)


def _run_options_error(args) -> str | None:
    """Options of ``run`` that contradict each other or are out of range (checked before the run
    announces itself)."""
    from pathlib import Path

    from .jit import threads_error

    if problem := threads_error(args.threads):
        return problem
    if args.restart is not None:
        if args.overwrite:
            return ("--overwrite and --restart contradict each other: --restart continues the run "
                    f"in {args.restart}, --overwrite would replace it")
        if args.out is not None and Path(args.out).resolve() != Path(args.restart).resolve():
            return (f"--out {args.out} with --restart {args.restart}: a restart continues the run "
                    "in its own directory (its frames, gauges and checkpoint are there); leave "
                    "--out out, or copy the run directory first and restart the copy")
    return None


def _output_failure_message(e, args) -> str:
    """What a user must know when a file could not be written: which file, the OS's reason, where
    the run stopped, what is on disk to restart from (and only what is), the key that sets it."""
    s = e.summary
    f = s.failure or {}
    lines = [f"error: could not write {e.error.filename or 'an output file'}: "
             f"{e.error.strerror or e.error}. The run stopped at t = {s.simulated_time:.6g} s, "
             f"step {s.steps}."]
    if s.checkpoint_time is not None:
        when = ("at the stop" if s.checkpoint_time == s.simulated_time
                else f"at t = {s.checkpoint_time:.6g} s")
        lines.append(f"The checkpoint {s.run_dir / 'checkpoint.npz'} holds the state {when}; once "
                     f"there is space, continue with: {restart_command(args, s.run_dir)}")
    else:
        lines.append("No checkpoint could be written, so the run cannot be continued: free space "
                     "and run it again (output.checkpoint_every = N writes a checkpoint every N "
                     "frames during a run; 0 writes one only at the end).")
    if "checkpoint_error" in f and s.checkpoint_time is not None:
        lines.append(f"(A checkpoint at the stop could not be written: {f['checkpoint_error']}.)")
    lines.append(f"The frames listed in {s.run_dir / 'particles.pvd'} stay readable.")
    if not e.summary_written:
        lines.append(f"{s.run_dir / 'summary.json'} could not be written either.")
    return " ".join(lines)


def _run(case, args) -> int:
    from .parallel.comm import abort, launched_size

    if launched_size() <= 1:
        return _run_on_ranks(case, args)
    try:  # an error only this rank met stops them all, rather than leave them waiting for it
        return _run_on_ranks(case, args)
    except Exception:
        import traceback

        traceback.print_exc(file=sys.__stderr__)
        abort(1)
        raise


def _run_on_ranks(case, args) -> int:
    from .guards import GuardFailure
    from .io.checkpoint import CheckpointError
    from .observers import Progress
    from .parallel.comm import MpiUnavailable
    from .rundir import RunDirectoryError, run_directory
    from .runner import OutputFailure, run_case

    problem = _run_options_error(args)
    if problem:
        print(f"error: {problem}", file=sys.stderr)
        return EXIT_BAD_INPUT
    end = args.end_time if args.end_time is not None else case.case.end_time
    run_dir = args.restart if args.restart is not None else run_directory(case, args.out)
    observers = []
    progress = None
    if sys.stderr.isatty():
        # The particle count is only known after the build; the bar picks it up on its first step.
        progress = Progress(end)
        observers.append(progress)

    def announce():
        print(f"pysphysics: running {args.case} to t = {end:g} s (the first run compiles the "
              "solver, about 30 s; later runs load it from the cache)", file=sys.stderr)

    try:
        summary = run_case(case, out=args.out, threads=args.threads, observers=observers,
                           end_time=end, restart=args.restart, overwrite=args.overwrite,
                           restart_hint=restart_command(args, run_dir), announce=announce)
    except (RunDirectoryError, CheckpointError, ValueError, MpiUnavailable) as e:
        # ValueError: bad --threads, a case a parallel run refuses
        print(f"error: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except GuardFailure as e:
        if progress:
            progress.close()
        print(f"error: the run stopped, guard '{e.check}' failed: {e}", file=sys.stderr)
        return e.exit_code
    except OutputFailure as e:
        if progress:
            progress.close()
        print(_output_failure_message(e, args), file=sys.stderr)
        return EXIT_OUTPUT_FAILED
    except OSError as e:  # before the run began: the log, the case copy
        if progress:
            progress.close()
        where = f" {e.filename}" if e.filename else ""
        print(f"error: could not write{where}: {e.strerror or e}. The run did not start.",
              file=sys.stderr)
        return EXIT_OUTPUT_FAILED
    if progress:
        progress.close()
    print(summary.text())
    if summary.outcome.startswith("interrupted"):
        print(f"restart with: {restart_command(args, summary.run_dir)}", file=sys.stderr)
        return EXIT_SIGTERM if "SIGTERM" in summary.outcome else EXIT_SIGINT
    return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())

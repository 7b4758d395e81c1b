"""What a run says when its environment fails it, and that what it says is true: a full disk, file
permissions, restart hints and options, ``--overwrite``, the frames' times, option order."""

import errno
import json
import os
import shlex
import stat

import pytest

from pysphysics.cli import EXIT_BAD_INPUT, EXIT_OUTPUT_FAILED, main
from pysphysics.io import checkpoint as ckpt
from pysphysics.io import files
from pysphysics.post.results import read_series

SETS = ["--set", "resolution.dx=0.05", "--set", "output.interval=0.01"]


def run_args(repo, out, end="0.06", extra=()):
    return ["run", str(repo / "cases" / "dambreak_2d.toml"), "--out", str(out),
            "--end-time", end] + SETS + list(extra)


class FullDisk:
    """The operating system's side of a full disk: once ``full`` is set, every ``write()`` into a
    file whose name matches ``which`` fails with ENOSPC and, as the OS does, names no file."""

    def __init__(self, monkeypatch, which=lambda name: True, after_frames=4):
        self.which, self.after_frames, self.frames, self.full = which, after_frames, 0, False
        real_fdopen, real_open = files.os.fdopen, open
        disk = self

        class File:
            def __init__(self, f, name):
                self.f, self.name = f, name

            def write(self, data):
                if disk.full and disk.which(self.name):
                    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
                return self.f.write(data)

            def writelines(self, lines):
                for line in lines:
                    self.write(line)

            def __getattr__(self, attr):
                return getattr(self.f, attr)

            def __enter__(self):
                return self

            def __exit__(self, *exc):
                self.f.close()

        def fdopen(fd, mode, **kw):
            name = os.readlink(f"/proc/self/fd/{fd}")
            if name.endswith(".vtu.tmp") or ".particles_" in name:
                disk.frames += 1
                disk.full = disk.full or disk.frames > disk.after_frames
            return File(real_fdopen(fd, mode, **kw), name)

        def open_(path, mode="r", **kw):
            f = real_open(path, mode, **kw)
            return File(f, str(path)) if "w" in mode or "a" in mode else f

        monkeypatch.setattr(files.os, "fdopen", fdopen)
        monkeypatch.setattr(files, "open", open_, raising=False)


def test_disk_full_everywhere_is_reported_as_it_is(repo, tmp_path, monkeypatch, capsys):
    """Every write fails from the fifth frame on: exit 5, the frame's own name and the OS's reason,
    the checkpoint promised is the one on disk (written two frames before), the summary that could
    not be written is said to be missing, and the key named exists."""
    FullDisk(monkeypatch, after_frames=4)
    rc = main(run_args(repo, tmp_path, extra=["--set", "output.checkpoint_every=2"]))
    err = capsys.readouterr().err
    monkeypatch.undo()
    assert rc == EXIT_OUTPUT_FAILED, err
    assert "Traceback" not in err
    assert "particles/particles_00004.vtu: No space left on device" in err
    assert ".tmp" not in err
    assert "checkpoint_interval" not in err
    _, meta = ckpt.read_checkpoint(tmp_path)
    assert meta["time"] == pytest.approx(0.02)
    assert "holds the state at t = 0.02 s" in err
    assert "summary.json could not be written" in err
    assert [round(f.time, 6) for f in read_series(tmp_path)] == [0.0, 0.01, 0.02, 0.03]


def test_disk_full_without_a_checkpoint_promises_none(repo, tmp_path, monkeypatch, capsys):
    FullDisk(monkeypatch, after_frames=2)
    rc = main(run_args(repo, tmp_path, extra=["--set", "output.checkpoint_every=0"]))
    err = capsys.readouterr().err
    monkeypatch.undo()
    assert rc == EXIT_OUTPUT_FAILED
    assert not (tmp_path / "checkpoint.npz").exists()
    assert "No checkpoint could be written" in err and "output.checkpoint_every" in err
    assert "continue with" not in err


def test_a_frame_that_does_not_fit_is_recorded_and_the_restart_fills_it(repo, tmp_path,
                                                                       monkeypatch, capsys):
    """Only the large frame files fail (the small ones still fit): the summary records the
    failure (outcome, time, step, file, OS error), a checkpoint of the state reached is written,
    the restart command printed works and writes the frame that was missing."""
    FullDisk(monkeypatch, which=lambda name: ".particles_" in name, after_frames=3)
    rc = main(run_args(repo, tmp_path))
    err = capsys.readouterr().err
    monkeypatch.undo()
    assert rc == EXIT_OUTPUT_FAILED, err
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["outcome"] == "failed (output)"
    failure = summary["failure"]
    assert failure["file"].endswith("particles/particles_00003.vtu")
    assert failure["errno"] == "ENOSPC" and failure["error"] == "No space left on device"
    assert failure["time"] == pytest.approx(0.03) and failure["step"] == summary["steps"] > 0
    assert summary["checkpoint_time"] == pytest.approx(0.03)
    hint = err.split("continue with: ")[1].split(" The frames")[0].rstrip(".")
    words = shlex.split(hint)
    assert words[:2] == ["pysphysics", "run"] and "--restart" in words
    assert main(words[1:]) == 0
    times = [round(f.time, 6) for f in read_series(tmp_path)]
    assert times == [0.0, 0.01, 0.02, 0.03, 0.04, 0.05, 0.06]
    assert json.loads((tmp_path / "summary.json").read_text())["outcome"] == "done"


def test_run_files_are_readable_by_others(repo, tmp_path):
    old = os.umask(0o022)
    try:
        assert main(run_args(repo, tmp_path, end="0.02",
                             extra=["--set", "gauges.probe_x=[0.5]", "--set", "gauges.probe_z=[0.2]"])) == 0
    finally:
        os.umask(old)
    written = [p for p in tmp_path.rglob("*") if p.is_file()]
    assert {p.name for p in written} >= {"particles.pvd", "particles_00000.vtu", "checkpoint.npz",
                                          "summary.json", "run.log", "case.toml", "probes.csv"}
    for p in written:
        assert stat.S_IMODE(p.stat().st_mode) == 0o644, p


def test_atomic_writes_follow_the_umask(tmp_path):
    old = os.umask(0o027)
    try:
        files.atomic_write_text(tmp_path / "a.txt", "x")
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "a.txt").stat().st_mode) == 0o640


def interrupted_run(repo, out, extra, capsys, monkeypatch):
    """A run stopped by SIGINT after a few steps; returns the restart command it printed."""
    import signal

    from pysphysics import solver

    real_run = solver.Simulation.run

    def run(self, end_time, output_times=(), observers=(), stop=None):
        class Interrupt:
            def on_step(self, sim, info):
                if info.step == 20:
                    os.kill(os.getpid(), signal.SIGINT)

            def on_output(self, sim):
                pass

        return real_run(self, end_time, output_times, [*observers, Interrupt()], stop)

    monkeypatch.setattr(solver.Simulation, "run", run)
    rc = main(run_args(repo, out, end="0.04", extra=extra))
    monkeypatch.undo()
    err = capsys.readouterr().err
    assert rc == 130, err
    return err.split("restart with: ")[1].strip().splitlines()[0]


def test_the_restart_hint_after_a_stop_is_a_command_that_works(repo, tmp_path, capsys,
                                                               monkeypatch):
    hint = interrupted_run(repo, tmp_path, ["--set", "physics.artificial.alpha=0.08"], capsys,
                           monkeypatch)
    words = shlex.split(hint)
    assert "physics.artificial.alpha=0.08" in words and "resolution.dx=0.05" in words
    assert words[words.index("--end-time") + 1] == "0.04"
    assert main(words[1:]) == 0, capsys.readouterr().err
    assert read_series(tmp_path)[-1].time == pytest.approx(0.04)
    assert f"restart with: {hint}" in (tmp_path / "run.log").read_text()


def test_restart_options_that_would_be_ignored_are_refused(repo, tmp_path, capsys):
    assert main(run_args(repo, tmp_path, end="0.02")) == 0
    capsys.readouterr()
    case = str(repo / "cases" / "dambreak_2d.toml")
    restart = ["run", case, "--restart", str(tmp_path)] + SETS
    before = (tmp_path / "particles.pvd").read_bytes()
    for extra, says in ((["--out", str(tmp_path / "elsewhere")], "--out"),
                        (["--overwrite"], "--overwrite"),
                        (["--end-time", "0.02"], "nothing is left to run"),
                        (["--end-time", "0.01"], "nothing is left to run")):
        rc = main(restart + extra)
        err = capsys.readouterr().err
        assert rc == EXIT_BAD_INPUT and says in err and "Traceback" not in err, (extra, err)
        assert "running" not in err  # refused before the run announces itself
    assert (tmp_path / "particles.pvd").read_bytes() == before
    assert not (tmp_path / "elsewhere").exists()
    # the run's own directory named again with --out is no contradiction
    assert main(restart + ["--out", str(tmp_path), "--end-time", "0.03"]) == 0
    assert read_series(tmp_path)[-1].time == pytest.approx(0.03)


def test_restart_of_a_finished_run_says_there_is_nothing_to_run(repo, tmp_path, capsys):
    extra = ["--set", "case.end_time=0.02"]
    args = ["run", str(repo / "cases" / "dambreak_2d.toml"), "--out", str(tmp_path)] + SETS + extra
    assert main(args) == 0
    rc = main(["run", str(repo / "cases" / "dambreak_2d.toml"), "--restart", str(tmp_path)]
              + SETS + extra)
    err = capsys.readouterr().err
    assert rc == EXIT_BAD_INPUT and "nothing is left to run" in err and "0.02" in err


def test_overwrite_clears_post_processing_and_gauges(repo, tmp_path, capsys):
    gauges = ["--set", "gauges.probe_x=[0.5]", "--set", "gauges.probe_z=[0.2]"]
    assert main(run_args(repo, tmp_path, end="0.02", extra=gauges)) == 0
    assert main(["probe", str(tmp_path), "--point", "0.5,0.2"]) == 0
    assert (tmp_path / "post" / "probe").is_dir() and (tmp_path / "gauges" / "probes.csv").exists()
    (tmp_path / "particles" / "particles_00099.vtu").write_text("stale")
    assert main(run_args(repo, tmp_path, end="0.01", extra=["--overwrite"])) == 0
    assert not (tmp_path / "post").exists()
    assert not (tmp_path / "gauges").exists()
    assert sorted(p.name for p in (tmp_path / "particles").iterdir()) == [
        "particles_00000.vtu", "particles_00001.vtu"]


def test_frame_times_are_written_as_the_user_wrote_them(repo, tmp_path):
    assert main(run_args(repo, tmp_path, end="0.15", extra=["--set", "output.interval=0.05"])) == 0
    text = (tmp_path / "particles.pvd").read_text()
    for t in ("0.0", "0.05", "0.1", "0.15"):
        assert f'timestep="{t}"' in text
    assert "0000000" not in text


def test_a_bad_thread_count_is_refused_before_the_run_is_announced(repo, tmp_path, capsys):
    assert main(run_args(repo, tmp_path, extra=["--threads", "999"])) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert "--threads 999" in err and "running" not in err
    assert not tmp_path.exists() or not any(tmp_path.iterdir())


def test_check_refuses_a_run_of_years_with_exit_2(repo, capsys):
    rc = main(["check", str(repo / "cases" / "dambreak_2d.toml"), "--set", "case.end_time=1e7"])
    err = capsys.readouterr().err
    assert rc == EXIT_BAD_INPUT and "the run is too long" in err and "Traceback" not in err


def test_the_run_length_is_checked_to_the_end_time_the_run_uses(repo, tmp_path, capsys):
    """--end-time decides the run's length: a short --end-time on a case whose end_time is years
    away runs; a --end-time of years on a short case is refused, and the refused run leaves the
    earlier run in its directory as it was."""
    years = ["--set", "case.end_time=1e7"]
    assert main(run_args(repo, tmp_path, end="0.01", extra=years)) == 0
    before = (tmp_path / "particles.pvd").read_bytes()
    rc = main(run_args(repo, tmp_path, end="1e7", extra=["--overwrite"]))
    err = capsys.readouterr().err
    assert rc == EXIT_BAD_INPUT and "the run is too long" in err and "1e+07 s" in err
    assert (tmp_path / "particles.pvd").read_bytes() == before

"""Faults a long unattended run meets: disk full, an unwritable directory, SIGTERM, kill -9.
Each gives a clear message and its exit code, and keeps everything written before readable."""

import errno
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from pysphysics.cli import EXIT_OUTPUT_FAILED, EXIT_SIGTERM, main
from pysphysics.io import checkpoint as ckpt
from pysphysics.io.vtk_output import ParticleSeriesWriter
from pysphysics.post.results import read_series

COARSE = ["--set", "resolution.dx=0.05", "--set", "output.interval=0.01",
          "--set", "output.checkpoint_every=2"]


def args(repo, out, end="0.1"):
    return ["run", str(repo / "cases" / "dambreak_2d.toml"), "--out", str(out), "--end-time", end] + COARSE


def test_disk_full_stops_cleanly_and_keeps_earlier_output(repo, tmp_path, monkeypatch, capsys):
    real_write = ParticleSeriesWriter.write
    calls = {"n": 0}

    def write(self, t, points, arrays):
        calls["n"] += 1
        if calls["n"] > 4:
            target = self.run_dir / "particles" / f"particles_{calls['n'] - 1:05d}.vtu"
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(target))
        return real_write(self, t, points, arrays)

    monkeypatch.setattr(ParticleSeriesWriter, "write", write)
    rc = main(args(repo, tmp_path))
    err = capsys.readouterr().err
    assert rc == EXIT_OUTPUT_FAILED
    assert "No space left on device" in err and "particles_00004.vtu" in err
    assert "Traceback" not in err
    monkeypatch.undo()
    frames = read_series(tmp_path)
    assert [round(f.time, 6) for f in frames] == [0.0, 0.01, 0.02, 0.03]
    ckpt.read_checkpoint(tmp_path)  # the checkpoint written before is intact


def test_unwritable_run_directory(repo, tmp_path, capsys):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a directory")
    rc = main(args(repo, blocker / "run"))
    err = capsys.readouterr().err
    assert rc == 2 and "cannot write to run directory" in err and "Traceback" not in err


def spawn(repo, out, end):
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    return subprocess.Popen([sys.executable, "-m", "pysphysics.cli"] + args(repo, out, end),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)


def wait_for_frames(out, n, proc, timeout=120):
    t0 = time.time()
    while time.time() - t0 < timeout:
        if len(list((out / "particles").glob("particles_*.vtu"))) >= n:
            return
        if proc.poll() is not None:
            pytest.fail(f"run ended early: {proc.communicate()}")
        time.sleep(0.05)
    pytest.fail("no frames appeared")


def test_sigterm_stops_with_its_code_and_the_run_restarts(repo, tmp_path):
    proc = spawn(repo, tmp_path, "2.0")
    wait_for_frames(tmp_path, 4, proc)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == EXIT_SIGTERM, err
    assert "--restart" in err
    arrays, meta = ckpt.read_checkpoint(tmp_path)
    t_stop = meta["time"]
    assert read_series(tmp_path)[-1].time == pytest.approx(t_stop)
    end = f"{t_stop + 0.02:.6f}"
    assert main(["run", str(repo / "cases" / "dambreak_2d.toml"), "--restart", str(tmp_path),
                 "--end-time", end] + COARSE) == 0
    assert read_series(tmp_path)[-1].time == pytest.approx(float(end))


def test_kill_9_leaves_every_listed_file_readable(repo, tmp_path):
    proc = spawn(repo, tmp_path, "5.0")
    wait_for_frames(tmp_path, 6, proc)
    time.sleep(0.37)  # land somewhere inside the writing of later frames
    proc.kill()
    proc.wait(timeout=30)
    frames = read_series(tmp_path)  # every frame the PVD names is complete
    assert len(frames) >= 6
    for f in frames:
        assert np.all(np.isfinite(f.arrays["Density"]))
    arrays, meta = ckpt.read_checkpoint(tmp_path)
    assert meta["time"] <= frames[-1].time + 1e-12


def test_bad_command_line_arguments_exit_2_without_traceback(repo, tmp_path, capsys):
    case = str(repo / "cases" / "dambreak_2d.toml")
    bad = [
        ["run", case, "--end-time", "inf"], ["run", case, "--end-time", "nan"],
        ["run", case, "--end-time", "-1"], ["run", case, "--threads", "0"],
        ["run", case, "--threads", "99"], ["run", str(tmp_path / "missing.toml")],
        ["check", case, "--set", "no_equals_sign"], ["check", case, "--set", "=1"],
        ["study", case, "--vary", "dx="], ["study", case, "--vary", "nonsense=1,2"],
    ]
    for argv in bad:
        rc = main(argv + ["--out", str(tmp_path / "o")] if argv[0] == "run" else argv)
        err = capsys.readouterr().err
        assert rc == 2, (argv, err)
        assert "Traceback" not in err and "error" in err, argv
    with pytest.raises(SystemExit) as e:  # argparse's own errors
        main(["run", case, "--bogus"])
    assert e.value.code == 2


def test_fuzzed_command_lines_never_crash(repo, capsys):
    from hypothesis import HealthCheck, given, settings
    from hypothesis import strategies as st

    case = str(repo / "cases" / "dambreak_2d.toml")
    token = st.one_of(st.sampled_from(["--set", "--vary", "--end-time", "--threads", "--out", "=",
                                       "resolution.dx=", "physics.kernel=x", "dx=0.1,0.2", "-1",
                                       "1e400", "nan", case]),
                      st.text(max_size=12))

    @settings(max_examples=60, deadline=None, suppress_health_check=list(HealthCheck))
    @given(st.lists(token, max_size=6))
    def check(extra):
        try:
            rc = main(["check", case] + extra)
        except SystemExit as e:  # argparse rejects the command line: usage message, code 2
            assert e.code == 2
            return
        assert rc in (0, 2)
        assert "Traceback" not in capsys.readouterr().err

    check()

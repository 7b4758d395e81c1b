"""Checkpoints and restarts: a stopped and restarted run ends in the same state as an
uninterrupted one (identical arrays), and a killed checkpoint write keeps the previous one."""

import os
import signal

import numpy as np
import pytest

from pysphysics.cli import main
from pysphysics.io import checkpoint as ckpt
from pysphysics.io.casefile import load_case
from pysphysics.post.results import read_series
from pysphysics.rundir import RunDirectoryError
from pysphysics.runner import run_case

COARSE = ["resolution.dx=0.05", "output.interval=0.02", "output.checkpoint_every=1"]


def final_state(run_dir):
    arrays, meta = ckpt.read_checkpoint(run_dir)
    order = np.argsort(arrays["pid"])
    return {k: (v[..., order] if v.ndim else v) for k, v in arrays.items()}, meta


_REFERENCE = {}


def settings(integrator, walls, search):
    return COARSE + [f"time.integrator={integrator}", f"boundaries.model={walls}",
                     f"run.neighbour_search={search}"]


def reference_run(repo, tmp_path_factory, integrator="symplectic", walls="dynamic",
                  search="cell_rows"):
    """The uninterrupted run to t = 0.1 s (computed once per integrator, wall model and
    neighbour search)."""
    if (integrator, walls, search) not in _REFERENCE:
        out = tmp_path_factory.mktemp(f"full_{integrator}_{walls}_{search}")
        case = load_case(repo / "cases" / "dambreak_2d.toml", settings(integrator, walls, search))
        run_case(case, out=out, end_time=0.1)
        _REFERENCE[integrator, walls, search] = final_state(out)
    return _REFERENCE[integrator, walls, search]


@pytest.fixture(scope="module")
def uninterrupted(repo, tmp_path_factory):
    return reference_run(repo, tmp_path_factory)


# With neighbour lists, both runs rebuild them at each checkpoint: the restarted run from the
# state it reads, the uninterrupted one before it writes it.
@pytest.mark.parametrize("integrator, walls, search", [
    ("symplectic", "dynamic", "cell_rows"), ("leapfrog", "dynamic", "cell_rows"),
    ("verlet", "dynamic", "cell_rows"), ("leapfrog", "mdbc", "cell_rows"),
    ("symplectic", "dynamic", "verlet_list"), ("leapfrog", "mdbc", "verlet_list")])
def test_stop_and_restart_gives_identical_arrays(repo, tmp_path, tmp_path_factory, integrator,
                                                 walls, search):
    uninterrupted = reference_run(repo, tmp_path_factory, integrator, walls, search)
    case = load_case(repo / "cases" / "dambreak_2d.toml", settings(integrator, walls, search))
    run_case(case, out=tmp_path, end_time=0.06)
    mid, meta = final_state(tmp_path)
    assert meta["time"] == pytest.approx(0.06)
    summary = run_case(case, end_time=0.1, restart=tmp_path)
    assert summary.outcome == "done"
    end, meta = final_state(tmp_path)
    ref, ref_meta = uninterrupted
    assert meta["step"] == ref_meta["step"] and meta["time"] == ref_meta["time"]
    for k in ("pos", "vel", "rho", "pid"):
        np.testing.assert_array_equal(end[k], ref[k], err_msg=k)
    # the PVD lists every frame once, in order, with the restart's frames appended
    times = [f.time for f in read_series(tmp_path)]
    np.testing.assert_allclose(times, np.arange(0, 0.1 + 1e-9, 0.02), atol=1e-12)


def test_sigint_stops_cleanly_and_restarts_to_the_same_state(repo, tmp_path, uninterrupted):
    case = load_case(repo / "cases" / "dambreak_2d.toml", COARSE)

    class Interrupt:
        def on_step(self, sim, info):
            if info.step == 57:
                os.kill(os.getpid(), signal.SIGINT)

        def on_output(self, sim):
            pass

    summary = run_case(case, out=tmp_path, end_time=0.1, observers=[Interrupt()])
    assert summary.outcome == "interrupted by SIGINT" and summary.steps == 57
    frames = read_series(tmp_path)
    assert frames[-1].time == pytest.approx(summary.simulated_time)  # final frame written
    run_case(case, end_time=0.1, restart=tmp_path)
    end, meta = final_state(tmp_path)
    ref, ref_meta = uninterrupted
    assert meta["step"] == ref_meta["step"]
    for k in ("pos", "vel", "rho"):
        np.testing.assert_array_equal(end[k], ref[k], err_msg=k)


def test_killed_checkpoint_write_keeps_the_previous_checkpoint(tmp_path, monkeypatch):
    arrays = {"pos": np.arange(6.0).reshape(2, 3)}
    ckpt.write_checkpoint(tmp_path, arrays, {"time": 1.0})

    def dying_savez(f, **payload):
        f.write(b"PK\x03\x04 half a zip")
        raise KeyboardInterrupt  # the process dies in the middle of the write

    monkeypatch.setattr(ckpt.np, "savez", dying_savez)
    with pytest.raises(KeyboardInterrupt):
        ckpt.write_checkpoint(tmp_path, {"pos": np.zeros((2, 3))}, {"time": 2.0})
    monkeypatch.undo()
    again, meta = ckpt.read_checkpoint(tmp_path)
    assert meta["time"] == 1.0
    np.testing.assert_array_equal(again["pos"], arrays["pos"])


def test_restart_refuses_a_changed_case_and_a_missing_checkpoint(repo, tmp_path, capsys):
    case_file = str(repo / "cases" / "dambreak_2d.toml")
    assert main(["run", case_file, "--restart", str(tmp_path)]) == 2
    assert "no checkpoint" in capsys.readouterr().err
    assert main(["run", case_file, "--end-time", "0.02", "--out", str(tmp_path)] +
                sum([["--set", c] for c in COARSE], [])) == 0
    rc = main(["run", case_file, "--restart", str(tmp_path), "--set", "resolution.dx=0.04"])
    assert rc == 2 and "resolution.dx" in capsys.readouterr().err


def test_restart_of_an_older_versions_checkpoint_names_the_new_keys(repo, tmp_path, capsys):
    case_file = str(repo / "cases" / "dambreak_2d.toml")
    assert main(["run", case_file, "--end-time", "0.02", "--out", str(tmp_path)] +
                sum([["--set", c] for c in COARSE], [])) == 0
    arrays, meta = ckpt.read_checkpoint(tmp_path)
    del meta["case"]["gauges"]["surface_walls"]  # as written before the key existed
    meta.pop("format")
    ckpt.write_checkpoint(tmp_path, arrays, meta)
    assert main(["run", case_file, "--restart", str(tmp_path)] +
                sum([["--set", c] for c in COARSE], [])) == 2
    err = capsys.readouterr().err
    assert "older pysphysics" in err and "gauges.surface_walls" in err


def test_run_directory_is_not_clobbered(repo, tmp_path, capsys):
    case_file = str(repo / "cases" / "dambreak_2d.toml")
    args = ["run", case_file, "--end-time", "0.01", "--out", str(tmp_path), "--set", COARSE[0]]
    assert main(args) == 0
    first = (tmp_path / "particles.pvd").read_bytes()
    assert main(args) == 2
    assert "--overwrite" in capsys.readouterr().err
    assert (tmp_path / "particles.pvd").read_bytes() == first
    assert main(args + ["--overwrite"]) == 0
    with pytest.raises(RunDirectoryError):
        run_case(load_case(case_file, COARSE), out=tmp_path, end_time=0.01)

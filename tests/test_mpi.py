"""Domain decomposition over MPI (pysphysics.parallel): the same runs serially and under
``mpiexec -n 2``, compared particle by particle (by id) in the float64 checkpoints.

Why the tolerances: a rank sums a particle's neighbours in another order than the serial run
(its cell list holds halos and migrated particles elsewhere), so the rates differ in the last
bits, and a dam break amplifies such differences as it goes. Measured over the 834 steps of the
2D run: positions within 6e-15 m, velocities 2e-13 m/s, densities 5e-12 kg/m^3 (with mDBC, the
Shepard filter and the SPS stress alike; 3D 1e-15 m); the tolerances are about a thousand times
that. A halo left stale at one rate evaluation of each step put particles 5e-4 m apart.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pysphysics.io.checkpoint import read_checkpoint
from pysphysics.parallel.decomposition import (
    Slabs,
    balanced_cuts,
    cut_axis,
    histogram,
    imbalance,
)
from pysphysics.parallel.distributed import DecompositionError, _check_widths

ROOT = Path(__file__).resolve().parents[1]
CASE_2D = ROOT / "cases" / "dambreak_2d.toml"
CASE_3D = ROOT / "cases" / "dambreak_3d.toml"
MPIEXEC = shutil.which("mpiexec", path=str(Path(sys.executable).parent)) or shutil.which("mpiexec")
#: positions of the same particle, serial against 2 ranks (module docstring)
POSITION_TOLERANCE = 1e-11  # m
VELOCITY_TOLERANCE = 1e-10  # m/s
DENSITY_TOLERANCE = 1e-8  # kg/m^3


def _env():
    env = dict(os.environ)
    for k in ("PMI_SIZE", "PMI_RANK", "OMPI_COMM_WORLD_SIZE", "OMPI_COMM_WORLD_RANK"):
        env.pop(k, None)
    return env


def pysphysics(args, ranks=1, check=True, env=None):
    """Run ``pysphysics run ARGS`` serially (ranks 1) or under ``mpiexec -n ranks``, one thread
    a rank."""
    cmd = [sys.executable, "-m", "pysphysics.cli", "run", *map(str, args), "--threads", "1"]
    if ranks > 1:
        if MPIEXEC is None:
            pytest.fail("mpiexec not found: pip install '.[test]' installs mpi4py and mpich")
        cmd = [MPIEXEC, "-n", str(ranks), *cmd]
    done = subprocess.run(cmd, capture_output=True, text=True, env=env or _env(), timeout=300,
                          check=False)
    if check and done.returncode != 0:
        pytest.fail(f"{' '.join(cmd)} exited {done.returncode}:\n{done.stdout}\n{done.stderr}")
    return done


def by_id(run_dir):
    """The checkpoint's arrays, ordered by particle id."""
    arrays, meta = read_checkpoint(run_dir)
    order = np.argsort(arrays["pid"])
    return {k: v[..., order] for k, v in arrays.items()}, meta


def assert_same_state(a_dir, b_dir, initial):
    a, ma = by_id(a_dir)
    b, mb = by_id(b_dir)
    assert ma["step"] == mb["step"]
    assert ma["time"] == pytest.approx(mb["time"], abs=1e-12)
    assert np.array_equal(a["pid"], b["pid"]) and np.array_equal(a["kind"], b["kind"])
    assert ma["n_fluid"] == mb["n_fluid"]
    assert np.abs(a["pos"] - b["pos"]).max() < POSITION_TOLERANCE
    assert np.abs(a["vel"] - b["vel"]).max() < VELOCITY_TOLERANCE
    assert np.abs(a["rho"] - b["rho"]).max() < DENSITY_TOLERANCE
    # the flow went somewhere: the comparison is not of a state at rest
    assert np.abs(a["pos"] - initial).max() > 0.05


def _log(run_dir):
    return (Path(run_dir) / "run.log").read_text()


GAUGES_2D = ["--set", "gauges.surface_x=[0.3, 0.62, 0.63, 1.5]",
             "--set", "gauges.probe_x=[0.5, 0.626]", "--set", "gauges.probe_z=[0.1, 0.05]",
             "--set", "gauges.interval=0.02"]


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """The serial and 2-rank runs the tests compare (started once for the module)."""
    base = tmp_path_factory.mktemp("mpi")
    out = {}
    common = [CASE_2D, "--set", "resolution.dx=0.05", *GAUGES_2D, "--end-time", "0.3"]
    pysphysics([*common, "--out", base / "serial"])
    pysphysics([*common, "--out", base / "ranks2"], ranks=2)
    out["serial"], out["ranks2"] = base / "serial", base / "ranks2"
    # a restart from 2 ranks on 1, then on 2 again, against the serial run
    pysphysics([*common[:-1], "0.1", "--out", base / "restarts"], ranks=2)
    pysphysics([*common[:-1], "0.2", "--restart", base / "restarts"])
    pysphysics([*common[:-1], "0.3", "--restart", base / "restarts"], ranks=2)
    out["restarts"] = base / "restarts"
    common3 = [CASE_3D, "--set", "resolution.dx=0.1", "--end-time", "0.15"]
    pysphysics([*common3, "--out", base / "serial3"])
    pysphysics([*common3, "--out", base / "ranks2_3d"], ranks=2)
    out["serial3"], out["ranks2_3d"] = base / "serial3", base / "ranks2_3d"
    # the passes that read neighbours besides the pair loop: mDBC's wall pass, the Shepard
    # filter, the SPS stress and the Antuono diffusion's density gradients (a halo two
    # supports wide)
    passes = [CASE_2D, "--set", "resolution.dx=0.05", "--set", "boundaries.model=mdbc",
              "--set", "physics.density_filter=shepard", "--set", "physics.viscosity=laminar_sps",
              "--set", "physics.density_diffusion=antuono", "--end-time", "0.2"]
    pysphysics([*passes, "--out", base / "serial_passes"])
    pysphysics([*passes, "--out", base / "ranks2_passes"], ranks=2)
    out["serial_passes"], out["ranks2_passes"] = base / "serial_passes", base / "ranks2_passes"
    # a moving paddle and the damping zone
    wave = [ROOT / "cases" / "wavetank_piston.toml", "--set", "resolution.dx=0.025",
            "--end-time", "0.6"]
    pysphysics([*wave, "--out", base / "serial_wave"])
    pysphysics([*wave, "--out", base / "ranks2_wave"], ranks=2)
    out["serial_wave"], out["ranks2_wave"] = base / "serial_wave", base / "ranks2_wave"
    # SPHERIC Benchmark 2 in 3D: mDBC walls, the leapfrog, wire gauges and wall pressure sensors
    # in float64, for which the tolerances are set (module docstring): in the case's float32
    # the two runs ended 4.9e-9 m apart
    spheric = [ROOT / "cases" / "spheric_test2.toml", "--set", "resolution.dx=0.04",
               "--set", "physics.precision=float64", "--end-time", "0.04"]
    pysphysics([*spheric, "--out", base / "serial_spheric"])
    pysphysics([*spheric, "--out", base / "ranks2_spheric"], ranks=2)
    out["serial_spheric"], out["ranks2_spheric"] = base / "serial_spheric", base / "ranks2_spheric"
    return out


def _initial_positions(case, dx):
    from pysphysics.assemble import build
    from pysphysics.io.casefile import load_case

    p = build(load_case(case, [f"resolution.dx={dx}"])).particles
    order = np.argsort(p.pid)
    return p.pos[:, order]


def test_2d_dam_break_on_two_ranks_matches_the_serial_run(runs):
    assert_same_state(runs["serial"], runs["ranks2"], _initial_positions(CASE_2D, 0.05))
    log = _log(runs["ranks2"])
    assert "MPI: 2 ranks, slabs along x" in log
    migrations = int(log.split("MPI: ")[-1].split(" migrations")[0])
    assert migrations > 50  # the surge carried particles across the cut, with their state
    recuts = int(re.search(r"(\d+) re-cuts", log).group(1))
    assert recuts >= 1  # and the slabs followed it
    summary = json.loads((runs["ranks2"] / "summary.json").read_text())
    serial = json.loads((runs["serial"] / "summary.json").read_text())
    assert summary["particles"] == serial["particles"] and summary["steps"] == serial["steps"]
    assert summary["environment"]["mpi_ranks"] == 2


def test_gauges_of_two_ranks_read_what_the_serial_run_reads(runs):
    """Gauges on both sides of the cut (x = 0.625 m at the start) and a probe just past it."""
    for name in ("surface.csv", "probes.csv"):
        a = _csv(runs["serial"] / "gauges" / name)
        b = _csv(runs["ranks2"] / "gauges" / name)
        assert a.shape == b.shape and a.shape[0] > 10
        assert np.array_equal(np.isnan(a), np.isnan(b))
        ok = ~np.isnan(a)
        assert np.abs(a[ok] - b[ok]).max() <= 1e-6 * max(1.0, np.abs(a[ok]).max())


def _csv(path):
    lines = [ln for ln in Path(path).read_text().splitlines() if ln and not ln.startswith("#")]
    return np.array([[float(v) for v in ln.split(",")] for ln in lines[1:]])


def test_restart_from_two_ranks_on_one_and_back_matches_the_serial_run(runs):
    assert_same_state(runs["serial"], runs["restarts"], _initial_positions(CASE_2D, 0.05))
    log = _log(runs["restarts"])
    assert re.search(r"restart from the checkpoint at t = 0.1 s, step \d+ \(written by 2 ranks\)", log)
    assert "restart from the checkpoint at t = 0.2 s" in log
    # the frames of all three legs are in the one PVD: .pvtu, .vtu, .pvtu
    pvd = (runs["restarts"] / "particles.pvd").read_text()
    assert ".pvtu" in pvd and "particles_00003.vtu" in pvd and "particles_00005.pvtu" in pvd


def test_3d_dam_break_on_two_ranks_matches_the_serial_run(runs):
    assert_same_state(runs["serial3"], runs["ranks2_3d"], _initial_positions(CASE_3D, 0.1))


def test_wall_passes_filter_and_sps_on_two_ranks_match_the_serial_run(runs):
    assert_same_state(runs["serial_passes"], runs["ranks2_passes"],
                      _initial_positions(CASE_2D, 0.05))
    # two supports (2h = 0.17 m) and the skin (0.3 supports): the SPS and gradient passes
    assert "halo 0.391 m wide" in _log(runs["ranks2_passes"])


@pytest.mark.parametrize("name, records", [
    # the paddle's particles placed by each rank from their rest positions, the damping zone
    ("wave", ("surface.csv", "probes.csv")),
    # mDBC walls, the leapfrog, wire gauges and wall pressure sensors, in 3D
    ("spheric", ("surface.csv", "sensors.csv"))])
def test_case_on_two_ranks_matches_the_serial_run_and_its_gauges(runs, name, records):
    a, ma = by_id(runs[f"serial_{name}"])
    b, mb = by_id(runs[f"ranks2_{name}"])
    assert ma["step"] == mb["step"]
    assert np.abs(a["pos"] - b["pos"]).max() < POSITION_TOLERANCE
    assert np.abs(a["vel"] - b["vel"]).max() < VELOCITY_TOLERANCE
    assert np.abs(a["rho"] - b["rho"]).max() < DENSITY_TOLERANCE
    for record in records:  # 7 significant digits in the CSV
        sa = _csv(runs[f"serial_{name}"] / "gauges" / record)
        sb = _csv(runs[f"ranks2_{name}"] / "gauges" / record)
        assert sa.shape == sb.shape and sa.shape[0] > 2
        assert np.allclose(sa, sb, rtol=1e-6, atol=1e-9, equal_nan=True)


def test_parallel_frames_read_like_serial_ones(runs):
    from pysphysics.post.results import read_series

    a, b = read_series(runs["serial"])[-1], read_series(runs["ranks2"])[-1]
    assert b.path.suffix == ".pvtu" and a.time == b.time
    ia, ib = np.argsort(a.arrays["Id"]), np.argsort(b.arrays["Id"])
    assert np.array_equal(a.arrays["Id"][ia], b.arrays["Id"][ib])
    assert np.abs(a.points[ia] - b.points[ib]).max() < 1e-6  # float32 on disk


def test_a_guard_on_one_rank_stops_every_rank_with_one_message(tmp_path):
    """The surge's impact on the right wall compresses the fluid there, on rank 1 only."""
    run = tmp_path / "guard"
    done = pysphysics([CASE_2D, "--set", "resolution.dx=0.05", "--set", "guards.density_max=1.012",
                       "--end-time", "0.9", "--out", run], ranks=2, check=False)
    assert done.returncode == 3, done.stderr
    errors = [ln for ln in done.stderr.splitlines() if ln.startswith("error:")]
    assert len(errors) == 1 and "guard 'density' failed" in errors[0]
    assert "(MPI: on rank 1 of 2)" in errors[0]
    failure = json.loads((run / "summary.json").read_text())["failure"]
    assert failure["check"] == "density" and failure["ranks"] == [1] and failure["particles"] >= 1
    from pysphysics.post.results import read_frame

    offending = read_frame(run / "failure_offending.vtu")
    assert offending.points.shape[0] == failure["particles"]
    assert np.all(offending.arrays["Density"] > 1012.0)
    assert read_frame(run / "failure_last_good.vtu").points.shape[0] == 1792


def test_mpiexec_without_mpi4py_says_how_to_install_it(tmp_path):
    fake = tmp_path / "fake" / "mpi4py"
    fake.mkdir(parents=True)
    (fake / "__init__.py").write_text("raise ImportError('no mpi4py in this test')\n")
    env = _env()
    env.update(PMI_SIZE="2", PMI_RANK="0", PYTHONPATH=str(fake.parent))
    done = pysphysics([CASE_2D, "--end-time", "0.01", "--out", tmp_path / "run"], check=False,
                      env=env)
    assert done.returncode == 2
    assert "mpi4py cannot be imported" in done.stderr and 'pip install "pysphysics[mpi]"' in done.stderr
    assert not (tmp_path / "run").exists()


# --- the decomposition itself (no MPI) -----------------------------------------------------------
def test_balanced_cuts_split_the_particles_evenly():
    rng = np.random.default_rng(3)
    x = np.concatenate([rng.uniform(0.0, 1.0, 30000), rng.uniform(1.0, 4.0, 10000)])
    for ranks in (2, 3, 7):
        slabs = Slabs.balanced(histogram(x, 0.0, 4.0), 0, 0.0, 4.0, ranks)
        counts = np.bincount(slabs.owner(x), minlength=ranks)
        assert counts.size == ranks and imbalance(counts) < 0.01
        assert np.all(np.diff(slabs.cuts) > 0)
    assert balanced_cuts(np.zeros(8), 0.0, 1.0, 4) == pytest.approx([0.25, 0.5, 0.75])
    # by cost: rank A's 100 particles in [0, 1) cost 3 times rank B's 100 in [1, 2)
    a, b = np.linspace(0.0, 1.0, 100, endpoint=False), np.linspace(1.0, 2.0, 100, endpoint=False)
    hist = histogram(a, 0.0, 2.0, weights=3.0) + histogram(b, 0.0, 2.0, weights=1.0)
    (cut,) = balanced_cuts(hist, 0.0, 2.0, 2)
    assert cut == pytest.approx(2.0 / 3.0, abs=0.01)  # 3 (2/3) = 3 (1/3) + 1, to a spacing
    assert imbalance([10, 10]) == 0.0 and imbalance([15, 5]) == pytest.approx(0.5)


def test_slabs_cut_the_longest_horizontal_axis_and_refuse_slabs_thinner_than_the_halo():
    assert cut_axis([0, 0], [4, 9]) == 0  # 2D: x, even in a tall tank
    assert cut_axis([0, 0, 0], [1, 3, 2]) == 1
    slabs = Slabs(0, np.array([1.0, 1.1, 3.0]), 0.0, 4.0)
    assert list(slabs.owner([0.5, 1.0, 1.05, 2.0, 3.5])) == [0, 1, 1, 2, 3]
    with pytest.raises(DecompositionError, match="narrow as 0.1 m"):
        _check_widths(slabs, 0.2)
    _check_widths(slabs, 0.05)


def test_scenes_that_need_the_whole_body_are_refused_naming_the_key():
    from types import SimpleNamespace

    from pysphysics.parallel.run import ParallelCaseError, check_case

    world = SimpleNamespace(size=2)
    with pytest.raises(ParallelCaseError, match=r"\[floating\]"):
        check_case(SimpleNamespace(bodies=object(), tank_motion=None), world)
    with pytest.raises(ParallelCaseError, match=r"\[tank_motion\]"):
        check_case(SimpleNamespace(bodies=None, tank_motion=object()), world)
    check_case(SimpleNamespace(bodies=None, tank_motion=None), world)


def test_the_pair_loop_skips_passive_rows_and_only_them():
    """The halo rows a rank does not evaluate: 0 written, every other row unchanged."""
    from pysphysics.assemble import build
    from pysphysics.io.casefile import load_case

    sim = build(load_case(CASE_2D, ["resolution.dx=0.05", "boundaries.model=dynamic"])).simulation
    p = sim.particles
    p.vel[:, : p.n_fluid] = np.random.default_rng(5).normal(0.0, 0.1, (p.dim, p.n_fluid))
    sim.update_pressure()

    def rates(passive):
        drho, acc, vmax = np.zeros(p.n), np.zeros((p.dim, p.n)), np.zeros(p.n)
        sim.scheme.rates(p, sim.cells, sim.p_over_rho2, sim.sound, drho, acc, vmax, sim.gravity,
                         passive)
        return drho, acc, vmax

    full = rates(None)
    passive = np.zeros(p.n, dtype=np.uint8)
    passive[::3] = 1  # fluid and walls
    masked = rates(passive)
    on = passive == 0
    assert np.abs(full[0]).max() > 0 and np.abs(full[0][p.n_fluid:]).max() > 0
    for a, b in zip(full, masked):
        assert np.array_equal(a[..., on], b[..., on])
        assert not np.any(b[..., ~on])

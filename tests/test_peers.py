"""The pieces of benchmarks/peers.py (pysphysics against PySPH) on tiny inputs: the neighbour counter,
the start-up-cancelling arithmetic, the median of the rounds' ratios and the parsing of both codes'
output. No simulation runs and nothing is compiled."""

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]


def _load_peers():
    spec = importlib.util.spec_from_file_location("peers", REPO / "benchmarks" / "peers.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up
    spec.loader.exec_module(module)
    return module


peers = _load_peers()


def brute_force_counts(pts, radius, is_fluid=None):
    d2 = ((pts[:, None, :] - pts[None, :, :]) ** 2).sum(axis=2)
    near = d2 < radius * radius
    np.fill_diagonal(near, False)
    if is_fluid is not None:
        near &= is_fluid[:, None] | is_fluid[None, :]
    return near.sum(axis=1)


@pytest.mark.parametrize("dim", [2, 3])
def test_neighbour_counts_match_brute_force(dim):
    rng = np.random.default_rng(7 + dim)
    pts = rng.uniform(-1.0, 2.0, size=(400, dim))
    radius = 0.45
    fluid = rng.random(400) < 0.6
    expected = brute_force_counts(pts, radius)
    assert expected.sum() > 0
    np.testing.assert_array_equal(peers.neighbour_counts(pts, radius), expected)
    # small chunks: the chunked expansion of candidate ranges gives the same counts
    np.testing.assert_array_equal(peers.neighbour_counts(pts, radius, chunk=7), expected)
    walls_from_fluid = brute_force_counts(pts, radius, fluid)
    assert walls_from_fluid.sum() < expected.sum()
    np.testing.assert_array_equal(peers.neighbour_counts(pts, radius, fluid), walls_from_fluid)


def test_neighbour_counts_on_a_lattice_are_the_disc_count():
    # a 2D lattice of spacing 1 with radius 3.4 (h = 1.7 dx, support 2h): an inner point has the
    # lattice points with i^2 + j^2 < 11.56, i.e. <= 11, less itself
    g = np.arange(15.0)
    pts = np.stack(np.meshgrid(g, g, indexing="ij"), axis=-1).reshape(-1, 2)
    inner = np.flatnonzero((pts[:, 0] == 7) & (pts[:, 1] == 7))[0]
    disc = sum(1 for i in range(-4, 5) for j in range(-4, 5) if 0 < i * i + j * j <= 11)
    assert peers.neighbour_counts(pts, 3.4)[inner] == disc == 36


def test_steps_per_second_cancels_the_start_up():
    per_step, startup = 0.02, 7.3
    short = peers.Timed(50, wall_s=startup + 50 * per_step, stepping_s=49 * per_step,
                        stepping_steps=49)
    long = peers.Timed(900, wall_s=startup + 900 * per_step, stepping_s=899 * per_step,
                       stepping_steps=899)
    assert peers.steps_per_second(short, long) == pytest.approx(1.0 / per_step)
    # the long run's own steps over its wall time would count the start-up
    assert long.steps / long.wall_s < 0.75 / per_step
    with pytest.raises(ValueError):
        peers.steps_per_second(long, short)
    with pytest.raises(ValueError):
        peers.steps_per_second(short, peers.Timed(900, short.wall_s, 1.0, 899))


def test_neighbour_evaluations_per_second():
    assert peers.neighbour_evaluations_per_second(1e6, 30.5, 2) == pytest.approx(6.1e7)
    assert peers.neighbour_evaluations_per_second(1e6, 30.5) == pytest.approx(6.1e7)


def test_median_of_the_rounds_ratios_not_ratio_of_medians():
    ours, theirs = [2.0, 4.0, 6.0], [1.0, 1.0, 2.0]
    assert peers.median_ratio(ours, theirs) == pytest.approx(3.0)  # ratios 2, 4, 3
    assert np.median(ours) / np.median(theirs) == pytest.approx(4.0)
    assert peers.median_ratio([3.0, 5.0], [1.0, 1.0]) == pytest.approx(4.0)
    with pytest.raises(ValueError):
        peers.median_ratio([1.0], [1.0, 2.0])


def test_parse_our_result():
    out = "numba warming\nPEERS-OURS {\"n\": 20962, \"steps\": 120, \"stepping_s\": 1.5}\n"
    assert peers.parse_our_result(out) == {"n": 20962, "steps": 120, "stepping_s": 1.5}
    with pytest.raises(ValueError):
        peers.parse_our_result("nothing here\n")


PYSPH_STDOUT = """Using h = 0.018700
Generating output in /tmp/out
----------------------------------------------------------------------
No of particles:
  fluid: 16562
  boundary: 4420
  Total: 20982
----------------------------------------------------------------------
Setup took: 24.55414 secs
Run took: 3.04272 secs
"""


def test_parse_pysph_stdout():
    assert peers.parse_pysph_run_took(PYSPH_STDOUT) == pytest.approx(3.04272)
    assert peers.parse_pysph_particle_counts(PYSPH_STDOUT) == {
        "fluid": 16562, "boundary": 4420, "Total": 20982}
    with pytest.raises(ValueError):
        peers.parse_pysph_run_took("Setup took: 2 secs\n")
    with pytest.raises(ValueError):
        peers.parse_pysph_particle_counts("Using h = 0.1\n")


def test_parse_pysph_profile_and_log():
    profile = ("rank,level,function,calls,time\n"
               "0,0,Integrator.initial_acceleration,1,0.067\n"
               "0,0,Integrator.stage2,100,0.0305\n"
               "0,0,Integrator.stage1,100,0.0298\n"
               "0,0,Integrator.update_domain,200,0.0084\n")
    assert peers.parse_pysph_steps(profile) == 100
    with pytest.raises(ValueError):
        peers.parse_pysph_steps("rank,level,function,calls,time\n0,0,Solver.dump_output,2,0.1\n")
    log = ("INFO|2026-12-20 22:33:53,039|pysph.solver.application|Using integrator:\n"
           "----------------------------------------------------------------------\n"
           "  EPECIntegrator(fluid=WCSPHStep(), boundary=WCSPHStep())\n"
           "INFO|2026-12-20 22:33:53,040|pysph.solver.application|Pre-step callbacks:\n")
    assert peers.parse_pysph_integrator(log) == "EPECIntegrator"
    assert peers.parse_pysph_integrator(log.replace("EPEC", "PEC")) == "PECIntegrator"
    assert peers.parse_pysph_integrator(log.replace("-" * 70 + "\n", "")) == "EPECIntegrator"
    with pytest.raises(ValueError):
        peers.parse_pysph_integrator(log.replace("Using integrator", "Using kernel"))


def test_read_pysph_particles(tmp_path):
    def block(x, y, z, h):
        return {"arrays": {"x": np.asarray(x), "y": np.asarray(y), "z": np.asarray(z),
                           "h": np.full(len(x), h), "m": np.full(len(x), 0.5)},
                "properties": {}, "constants": {}, "output_property_arrays": []}

    particles = {"fluid": block([0.0, 1.0], [0.0, 0.5], [0.0, 0.0], 0.2),
                 "boundary": block([2.0], [3.0], [1.0], 0.2),
                 "obstacle": block([4.0, 5.0], [6.0, 7.0], [2.0, 3.0], 0.2)}
    path = tmp_path / "dam_break_3d_00000.npz"
    np.savez(path, version=2, particles=particles, solver_data={"t": 0, "count": 0})
    pos, fluid, h, m = peers.read_pysph_particles(path, 3)
    np.testing.assert_array_equal(pos, [[0, 0, 0], [1, 0.5, 0], [2, 3, 1], [4, 6, 2], [5, 7, 3]])
    np.testing.assert_array_equal(fluid, [True, True, False, False, False])
    np.testing.assert_array_equal(h, 0.2)
    np.testing.assert_array_equal(m, 0.5)
    assert peers.read_pysph_particles(path, 2)[0].shape == (5, 2)
    np.savez(path, version=1, particles=particles)
    with pytest.raises(ValueError):
        peers.read_pysph_particles(path, 3)


def test_parse_lscpu():
    text = ("Architecture:  x86_64\nCPU(s):  2\nModel name:  AMD EPYC\nCPU family:  25\n"
            "Model:  1\nFlags:  fpu sse2 fma avx2 bmi2\n")
    info = peers.parse_lscpu(text)
    assert info == {"model_name": "AMD EPYC", "family": "25", "model": "1", "cpus": "2",
                    "avx2": True, "avx512f": False}
    assert peers.parse_lscpu(text.replace("avx2", "avx2 avx512f"))["avx512f"]


def test_drivers_are_python():
    for source in (peers.DRIVER_2D, peers.DRIVER_3D):
        compile(source, "driver", "exec")

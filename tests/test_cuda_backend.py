"""The CUDA backend (pysphysics.backends.cuda) against the CPU backend, in numba's CUDA simulator.

tests/conftest.py sets ``NUMBA_ENABLE_CUDASIM=1``: the kernels run on the CPU as Python (8
simulated threads striding over the particles, ``cuda_kernels.MAX_BLOCKS``), calling the same
``@njit`` functions as the CPU kernels (compiled for the CPU there). Python per particle and
pair is slow, so the cases are tiny (a 1 m tank at dx = 0.1 m: ~150 particles in 2D, a few
hundred in 3D and in the 2 m wave flumes) and run a few steps.

What the comparisons may differ by, and why:

- float64: the simulator evaluates each kernel in IEEE double, one operation at a time; the CPU
  kernels are compiled with fastmath (the vectoriser reorders sums). Both round each operation in
  double, so after a few steps they agree to round-off (measured after 3 steps: 2e-14 to 1e-13 of
  each array's scale on the dam breaks, up to 9e-13 with moving walls, whose affine maps round
  otherwise than the CPU's motion laws); the tolerance is 1e-10 of the scale.
- float32 (the GPU's default precision): both evaluate the pair loop in float32 and sum ~30
  neighbours per particle, in different orders. Measured at the start of the 2D dam break: the
  device's acceleration differs from the CPU's float32 loop by 2e-7 of its scale (float32
  round-off; float32 itself differs from float64 by 1e-7 there), its density rate by 2e-4 (the
  precision's own error: 1e-3). The test asks for each rate to be within 1e-6 of its scale (the
  round-off of a float32 sum) or within half the precision's own error, and never above 1e-3.

Compiled-for-the-device checks (the kernels lower to PTX for an H100) are in
tests/test_cuda_ptx.py.
"""

import dataclasses

import numpy as np
import pytest

from pysphysics.assemble import build
from pysphysics.backends import BackendUnavailable
from pysphysics.guards import GuardFailure
from pysphysics.io.casefile import load_case

# numba-cuda is in the test extra: a failed import fails the file, it does not skip it
from pysphysics.backends import cuda as cuda_backend  # noqa: E402

#: a 1 m tank with a 0.4 m x 0.6 m column, ~150 particles at dx = 0.1 m
TINY_2D = ["resolution.dx=0.1", "dambreak.tank_length=1.0", "dambreak.tank_height=1.0",
           "dambreak.column_width=0.4", "dambreak.column_height=0.6"]
TINY_3D = ["resolution.dx=0.1", "dambreak.tank_length=0.8", "dambreak.tank_width=0.4",
           "dambreak.tank_height=0.6", "dambreak.column_width=0.4", "dambreak.column_depth=0.4",
           "dambreak.column_height=0.4"]


def pair(repo, case="dambreak_2d.toml", sets=()):
    """The same case as a CPU and a CUDA simulation."""
    base = {"dambreak_2d.toml": TINY_2D, "dambreak_3d.toml": TINY_3D}.get(case, [])
    path = repo / "cases" / case
    cpu = build(load_case(path, [*base, *sets])).simulation
    gpu = build(load_case(path, [*base, *sets])).simulation
    gpu = dataclasses.replace(gpu, backend=cuda_backend.CudaBackend())
    return cpu, gpu


def advance(sims, steps):
    for _ in range(steps):
        for sim in sims:
            sim.advance(1.0)


def arrays(sim) -> dict:
    sim.to_host()
    out = {k: a.copy() for k, a in sim.particles.state_arrays().items()}
    out.update({k: getattr(sim, k).copy() for k in ("acc", "drho", "pressure", "sound",
                                                    "visc_max")})
    out["cells.cell"] = sim.cells.cell.copy()
    out["cells.fluid_start"] = sim.cells.fluid_start.copy()
    out["time, dt"] = np.array([sim.time, sim._last_dt])
    return out


def worst(a: dict, b: dict) -> dict:
    """Per array: the largest difference over the array's scale (max |a|); ints exact."""
    assert a.keys() == b.keys()
    out = {}
    for k in a:
        assert a[k].shape == b[k].shape and a[k].dtype == b[k].dtype, k
        if a[k].dtype.kind in "iub":
            out[k] = 0.0 if np.array_equal(a[k], b[k]) else np.inf
        else:
            scale = max(float(np.abs(b[k]).max(initial=0.0)), 1e-300)
            out[k] = float(np.abs(a[k] - b[k]).max(initial=0.0)) / scale
    return out


CONFIGS = {
    # integrator, viscosity, diffusion, kernel: every update kernel and every term on the device
    "symplectic": [],
    "leapfrog, laminar, Molteni-Colagrossi": ["time.integrator=leapfrog",
                                              "physics.viscosity=laminar",
                                              "physics.density_diffusion=molteni_colagrossi"],
    "verlet, inviscid, no diffusion, cubic": ["time.integrator=verlet", "physics.viscosity=none",
                                              "physics.density_diffusion=none",
                                              "physics.kernel=cubic_spline"],
    "predictor-corrector, quintic": ["time.integrator=predictor_corrector",
                                     "physics.kernel=quintic_spline"],
    "mDBC walls": ["boundaries.model=mdbc"],
    # the renormalised density gradients' kernel and the pair loop that reads them
    "Antuono diffusion": ["physics.density_diffusion=antuono"],
    "SPS, Shepard filter": ["physics.viscosity=laminar_sps", "physics.density_filter=shepard",
                            "physics.shepard.every=2"],
    "MLS filter": ["physics.density_filter=mls", "physics.mls.every=1"],
}

#: a 2 m wave flume with a beach, mDBC walls, the paddle moving from t = 0.3 s of its ramp
FLUME = ["resolution.dx=0.05", "wavetank.length=2.0", "wavetank.beach_toe=1.2",
         "wavetank.beach_slope=0.2", "boundaries.model=mdbc", "gauges.surface_x=[0.75]",
         "gauges.probe_x=[]", "gauges.probe_z=[]"]
MOVING = {
    "piston, damping zone": ("wavetank_piston.toml", [*FLUME, "wavetank.damping_length=0.6"]),
    "flap": ("wavetank_flap.toml", FLUME),
    "sloshing tank": ("sloshing_2d.toml", ["resolution.dx=0.05"]),
    "floating box": ("floating_box_2d.toml", ["resolution.dx=0.05", "boundaries.model=mdbc"]),
}


#: configurations the default suite leaves to ``-m slow`` (for its time: in the simulator each
#: configuration compiles the shared functions for the CPU again, 20-45 s from an empty cache):
#: the other integrators' updates, the other kernels, SPS, the filters, a rotating paddle, a
#: moving tank. The default suite keeps the symplectic scheme with artificial viscosity and
#: Fourtakas diffusion, laminar viscosity with Molteni-Colagrossi under leapfrog, Antuono's
#: diffusion, mDBC, float32,
#: 3D, a piston with its damping zone and a floating body.
SLOW = {"predictor-corrector, quintic", "MLS filter", "flap", "sloshing tank",
        "SPS, Shepard filter", "verlet, inviscid, no diffusion, cubic"}


def cases(configs):
    return [pytest.param(k, marks=pytest.mark.slow) if k in SLOW else k for k in configs]


@pytest.mark.parametrize("config", cases(CONFIGS))
def test_the_device_gives_the_cpus_arrays_in_float64(repo, config):
    cpu, gpu = pair(repo, sets=[*CONFIGS[config], "physics.precision=float64"])
    advance((cpu, gpu), 3)
    errors = worst(arrays(gpu), arrays(cpu))
    assert max(errors.values()) < 1e-10, {k: v for k, v in errors.items() if v >= 1e-10}
    assert gpu.step_count == cpu.step_count == 3


@pytest.mark.parametrize("config", cases(MOVING))
def test_moving_walls_on_the_device_give_the_cpus_arrays(repo, config):
    """Wavemakers (with mDBC's moving ghosts), the damping zone and a moving tank: the motions
    as affine maps on the device against the CPU's own (module docstring: the maps reproduce the
    motion to ~1e-16 of the coordinates, so the tolerance is that of float64)."""
    case, sets = MOVING[config]
    cpu, gpu = pair(repo, case, [*sets, "physics.precision=float64"])
    assert gpu.motions is not None
    for sim in (cpu, gpu):  # into the paddle's ramp, where it moves, the walls placed there
        sim.time = 0.4
        sim.move_boundaries(sim.time)
    advance((cpu, gpu), 2)
    errors = worst(arrays(gpu), arrays(cpu))
    assert max(errors.values()) < 1e-10, {k: v for k, v in errors.items() if v >= 1e-10}
    moving = cpu.particles.extras["motion_id"] >= 0
    assert np.ptp(cpu.particles.vel[:, moving]) > 0  # the walls did move


def test_the_device_gives_the_cpus_arrays_in_3d(repo):
    cpu, gpu = pair(repo, "dambreak_3d.toml", ["physics.precision=float64", "boundaries.model=mdbc",
                                               "time.integrator=leapfrog"])
    advance((cpu, gpu), 2)
    errors = worst(arrays(gpu), arrays(cpu))
    assert max(errors.values()) < 1e-10, {k: v for k, v in errors.items() if v >= 1e-10}


def test_float32_rates_agree_within_the_precisions_own_error(repo):
    """The GPU's default precision: the device's float32 rates against the CPU's float32 loop,
    and both against float64 (module docstring)."""
    cpu32, gpu32 = pair(repo, sets=["physics.precision=float32"])
    cpu64, _ = pair(repo, sets=["physics.precision=float64"])
    assert gpu32.scheme.precision == "float32"
    for sim in (cpu32, gpu32, cpu64):
        sim.evaluate_rates()
    a, b, c = arrays(gpu32), arrays(cpu32), arrays(cpu64)
    for rate in ("acc", "drho"):
        device_error = worst({rate: a[rate]}, {rate: b[rate]})[rate]
        precision_error = worst({rate: b[rate]}, {rate: c[rate]})[rate]
        assert device_error < 1e-3, rate
        assert device_error < 0.5 * precision_error or device_error < 1e-6, (
            rate, device_error, precision_error)


def test_the_comparison_sees_a_kernel_that_computes_otherwise(repo, monkeypatch):
    """The float64 comparison can fail: a device whose pressure kernel writes a 1e-6 larger
    sound speed is caught."""
    cpu, gpu = pair(repo, sets=["physics.precision=float64"])
    kernels = gpu.backend._k
    real_kernel = kernels.pressure_kernel

    class Louder:
        def __getitem__(self, launch):
            def run(rho, rho0, b, gamma, c0, p, pr2, sound):
                real_kernel[launch](rho, rho0, b, gamma, c0 * (1 + 1e-6), p, pr2, sound)
            return run

    monkeypatch.setattr(kernels, "pressure_kernel", Louder())
    advance((cpu, gpu), 2)
    errors = worst(arrays(gpu), arrays(cpu))
    assert max(errors.values()) > 1e-10


def test_a_restart_on_the_device_continues_bit_for_bit(repo):
    _, straight = pair(repo, sets=["time.integrator=leapfrog"])
    _, first = pair(repo, sets=["time.integrator=leapfrog"])
    _, second = pair(repo, sets=["time.integrator=leapfrog"])
    advance((straight,), 3)
    advance((first,), 1)
    saved, meta = first.checkpoint_state()
    second.restore({k: v.copy() for k, v in saved.items()}, dict(meta))
    advance((second,), 2)
    a, b = arrays(second), arrays(straight)
    for k in a:
        assert np.array_equal(a[k], b[k]), k


def test_a_guard_on_the_device_stops_the_run_as_on_the_cpu(repo):
    """A fluid particle put far above the domain: the same guard, the same particle, the host
    state current for the diagnosis."""
    failures = []
    for sim in pair(repo, sets=["guards.on_escape=stop"]):
        sim.to_host()
        sim.particles.pos[:, 3] = (0.5, 50.0)
        sim.backend.to_device(sim)
        sim.backend.sort(sim, boundary=True)
        with pytest.raises(GuardFailure) as caught:
            advance((sim,), 1)
        failures.append(caught.value)
    cpu_failure, gpu_failure = failures
    assert gpu_failure.check == cpu_failure.check
    assert np.array_equal(gpu_failure.offending, cpu_failure.offending)


def test_non_finite_rates_on_the_device_are_caught(repo):
    _, gpu = pair(repo)
    gpu.to_host()
    gpu.particles.rho[2] = np.nan
    gpu.backend.to_device(gpu)
    gpu.backend.sort(gpu, boundary=True)
    with pytest.raises(GuardFailure, match="non-finite|NaN"):
        advance((gpu,), 1)


def test_what_the_device_does_not_run_is_refused(repo):
    """Halo copies of a parallel run (the distributed backend wraps the cpu's only)."""
    setup = build(load_case(repo / "cases" / "dambreak_2d.toml", TINY_2D))
    sim = setup.simulation
    sim.passive = np.zeros(sim.particles.n, dtype=np.uint8)
    with pytest.raises(BackendUnavailable, match="MPI"):
        dataclasses.replace(sim, backend=cuda_backend.CudaBackend())


def test_a_run_on_the_device_writes_what_a_cpu_run_writes(repo, tmp_path):
    """``pysphysics run --backend cuda``: the same frames, gauges, checkpoint and summary as the
    cpu's, read by the same post-processing (here in the simulator, float64 so the frames can be
    compared to round-off)."""
    import json

    from pysphysics.cli import main
    from pysphysics.post.results import read_frame

    sets = [*TINY_2D, "case.end_time=0.012", "output.interval=0.006", "gauges.interval=0.003",
            "gauges.surface_x=[0.2, 0.6]", "gauges.probe_x=[0.2]", "gauges.probe_z=[0.1]",
            "physics.precision=float64"]
    runs = {}
    for backend in ("cpu", "cuda"):
        out = tmp_path / backend
        argv = ["run", str(repo / "cases" / "dambreak_2d.toml"), "--backend", backend, "--out",
                str(out)]
        for s in sets:
            argv += ["--set", s]
        assert main(argv) == 0
        runs[backend] = out
    summary = json.loads((runs["cuda"] / "summary.json").read_text())
    assert summary["backend"] == "cuda" and summary["precision"] == "float64"
    assert "simulator" in (runs["cuda"] / "run.log").read_text()
    frames = {b: sorted((r / "particles").glob("*.vtu")) for b, r in runs.items()}
    assert len(frames["cuda"]) == len(frames["cpu"]) >= 3
    last = {b: read_frame(f[-1]) for b, f in frames.items()}
    assert last["cuda"].time == last["cpu"].time
    np.testing.assert_allclose(last["cuda"].points, last["cpu"].points, rtol=0, atol=1e-12)
    for field in last["cpu"].arrays:
        np.testing.assert_allclose(last["cuda"].arrays[field], last["cpu"].arrays[field],
                                   rtol=1e-10, atol=1e-10, err_msg=field)
    csvs = sorted((runs["cpu"] / "gauges").glob("*.csv"))
    assert len(csvs) >= 2  # the surface gauges and the probe
    for csv in csvs:
        a = np.genfromtxt(csv, delimiter=",", skip_header=1)
        b = np.genfromtxt(runs["cuda"] / "gauges" / csv.name, delimiter=",", skip_header=1)
        np.testing.assert_allclose(b, a, rtol=1e-9, atol=1e-9, err_msg=csv.name)
    assert (runs["cuda"] / "checkpoint.npz").exists()
    assert main(["probe", str(runs["cuda"]), "--point", "0.2,0.1"]) == 0

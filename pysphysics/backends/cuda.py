"""The CUDA backend: the step loop's operations on an NVIDIA GPU, through numba-cuda.

Chosen by ``run.backend = "cuda"`` or ``pysphysics run --backend cuda``. The state lives on the
device between outputs: :meth:`CudaBackend.to_device` uploads every host array the step loop holds
(the particles and their extras, the rates, the integrators' work arrays, the guards' bounds) and
the operations work on these device twins only (the cell sort, :mod:`.cuda_sort`; the pair loop,
the equation of state, the integrators' updates, the guards' classification and the time step's
reductions, :mod:`.cuda_kernels`: the same term functions as the CPU, compiled for the device).
What comes back each step are the scalars the step loop decides on (the time step's maxima and
the guards' counts); the host arrays are made current by :meth:`CudaBackend.to_host`, which the
step loop calls at output times, for gauges, checkpoints and failures (the seam's rules,
:mod:`pysphysics.backends`).

Refused (:func:`unsupported`, exit 2): a run over several MPI ranks. Two checks read state on
the host after every step: the floating bodies' (their particles' positions and motion ids are
copied back; their loads are summed on the device, :meth:`CudaBackend.body_loads`) and a moving
tank's guards, which work in the tank's frame (:class:`pysphysics.guards.Guards`: the whole
state is copied back).

The pair loop runs in ``physics.precision``, float32 unless the case chooses float64 (the state
and the integration stay float64, as on the CPU).
"""

from __future__ import annotations

import importlib.util

import numpy as np

from . import Backend, BackendUnavailable, IntegrationKernels

#: how to get the backend's packages, in every message that says they are missing
INSTALL = ('pip install "pysphysics[cuda]" (from a clone: pip install ".[cuda]"), which brings '
           "numba-cuda with the CUDA 12 compiler and runtime wheels; a CUDA 13 driver "
           '(nvidia-smi) takes pip install "numba-cuda[cu13]" instead')


def simulated() -> bool:
    """True when numba's CUDA simulator stands in for a device (``NUMBA_ENABLE_CUDASIM=1``, as
    numba read it: the kernels run on the CPU as Python; for tests, not for speed)."""
    from numba.core import config

    return bool(config.ENABLE_CUDASIM)


def problem() -> str | None:
    """Why this machine cannot run the CUDA backend (what is missing and how to get it), or None
    when it can (a usable GPU, or the simulator)."""
    if importlib.util.find_spec("numba_cuda") is None:
        return f"the cuda backend needs the package numba-cuda, which is not installed: {INSTALL}"
    from numba import cuda

    if cuda.is_available():
        return None
    try:
        cuda.current_context()
    except Exception as exc:  # the driver's own words: no driver, no device, a too old driver
        reason = " ".join(str(exc).split()).rstrip(": .")
    else:
        reason = "numba-cuda finds no usable device"
    return (f"the cuda backend found no usable NVIDIA GPU: {reason}. Check that nvidia-smi lists "
            "a device; run on the CPU with --backend cpu (or run.backend = \"cpu\")")


def describe() -> str:
    """The device a run uses, for the run's log and summary."""
    if simulated():
        return "numba's CUDA simulator on the CPU (no device; kernels checked, not timed)"
    from numba import cuda

    dev = cuda.get_current_device()
    name = dev.name.decode() if isinstance(dev.name, bytes) else str(dev.name)
    cc = ".".join(str(v) for v in dev.compute_capability)
    return f"{name} (compute capability {cc})"


def unsupported(sim) -> list[str]:
    """The case's choices that the CUDA backend does not run yet (the keys, for the message)."""
    out = []
    if sim.passive is not None:
        out.append("several MPI ranks")
    return out


class CudaBackend(Backend):
    """The state on one NVIDIA GPU between outputs (module docstring).

    Every host array the step loop passes (a handle, :mod:`pysphysics.backends`) has a device
    twin, made on first sight and kept with a reference to its host array (so its ``id`` stays
    its key); :meth:`to_device` drops them all and uploads the state again."""

    name = "cuda"
    problem = staticmethod(problem)
    describe = staticmethod(describe)

    def __init__(self):
        from numba import cuda

        from . import cuda_kernels

        self._cuda = cuda
        self._k = cuda_kernels
        self._twins: dict[int, tuple] = {}
        self._work: dict[str, object] = {}
        self._sorter = None
        self._good = None  # device copies of the state before the step in progress
        self._maps = None  # the motions' affine maps at the last apply_motions
        self._integrate = IntegrationKernels(**{
            name: self._launcher(getattr(cuda_kernels, name), size_arg)
            for name, size_arg in (("symplectic_predictor", 2), ("symplectic_corrector", 2),
                                   ("predictor_corrector_final", 2), ("leapfrog_predict", 2),
                                   ("leapfrog_correct", 1), ("verlet_update", 2),
                                   ("update_boundary_density", 0))})

    def __repr__(self) -> str:
        return "CudaBackend()"

    @property
    def integrate(self) -> IntegrationKernels:
        return self._integrate

    # --- device twins ---------------------------------------------------------------------------
    def dev(self, host):
        """The device twin of host array ``host`` (uploaded the first time it is seen)."""
        twin = self._twins.get(id(host))
        if twin is None or twin[0] is not host:
            twin = self._twins[id(host)] = (host, self._cuda.to_device(np.ascontiguousarray(host)))
        return twin[1]

    def _scratch(self, name, shape, dtype):
        """A device work array, zero when (re)made (its shape or type changed): the rates of
        the walls' rows, which the pair loop leaves alone, stay 0 as on the CPU."""
        a = self._work.get(name)
        if a is None or a.shape != tuple(shape) or a.dtype != np.dtype(dtype):
            a = self._work[name] = self._cuda.to_device(np.zeros(shape, dtype))
        return a

    def _filled(self, name, values):
        """A small device array kept between uses and set to ``values`` for each (no device
        allocation per step)."""
        values = np.ascontiguousarray(values)
        a = self._scratch(name, values.shape, values.dtype)
        a.copy_to_device(values)
        return a

    def _zeroed(self, name, size, dtype):
        """:meth:`_filled` with zeros: the step's reductions."""
        return self._filled(name, np.zeros(size, dtype))

    def _launcher(self, kernel, size_arg):
        """A :class:`IntegrationKernels` entry: the CPU kernel's arguments (host handles and
        scalars), launched with one thread per particle of argument ``size_arg``'s array."""
        def run(*args):
            n = args[size_arg].shape[-1]
            dev_args = [self.dev(a) if isinstance(a, np.ndarray) else a for a in args]
            kernel[self._k.launch(n)](*dev_args)
        run.__name__ = kernel.__name__ if hasattr(kernel, "__name__") else "kernel"
        return run

    # --- where the state lives --------------------------------------------------------------------
    def to_device(self, sim) -> None:
        problems = unsupported(sim)
        if problems:
            raise BackendUnavailable(
                "the cuda backend does not run " + ", ".join(problems) + " (the CPU does: "
                'run.backend = "cpu" or --backend cpu)')
        from .cuda_sort import DeviceCellSort

        self._twins.clear()
        self._good = None
        self._maps = None
        p = sim.particles
        for a in (*p.vector_arrays(), *p.scalar_arrays(), sim.acc, sim.drho, sim.pressure,
                  sim.p_over_rho2, sim.sound, sim.visc_max):
            self.dev(a)
        self._sorter = DeviceCellSort(sim.cells)

    def to_host(self, sim, names=None) -> None:
        if names is not None:  # only these particle arrays (a check after each step)
            arrays = sim.particles.state_arrays()
            for name in names:
                self.dev(arrays[name]).copy_to_host(arrays[name])
            return
        for host, twin in list(self._twins.values()):
            if host.flags.writeable:
                twin.copy_to_host(host)
        cells, s = sim.cells, self._sorter
        if s is not None and s.cell is not None:
            if cells.cell.size != s.cell.size:
                cells.cell = np.zeros(s.cell.size, dtype=np.int64)
            s.cell.copy_to_host(cells.cell)
            s.fluid_start.copy_to_host(cells.fluid_start)
            s.boundary_start.copy_to_host(cells.boundary_start)
        if self._good is not None:
            for name, twin in self._good.items():
                twin.copy_to_host(sim.last_good[2][name])

    def copy(self, dst, src) -> None:
        self.dev(dst).copy_to_device(self.dev(src))

    # --- the operations of a step -----------------------------------------------------------------
    def snapshot(self, sim) -> None:
        arrays = sim.particles.state_arrays()
        good = sim.last_good
        if (good is None or self._good is None or set(good[2]) != set(arrays)
                or any(good[2][k].shape != a.shape for k, a in arrays.items())):
            good = (None, None, {k: np.empty_like(a) for k, a in arrays.items()})
            self._good = {k: self._cuda.device_array(a.shape, a.dtype) for k, a in arrays.items()}
        for k, a in arrays.items():
            self._good[k].copy_to_device(self.dev(a))
        sim.last_good = (sim.time, sim.step_count, good[2])

    def sort(self, sim, boundary: bool) -> None:
        p = sim.particles
        self._sorter.sort(self.dev(p.pos), [self.dev(a) for a in p.vector_arrays()],
                          [self.dev(a) for a in p.scalar_arrays()], p.n_fluid, fluid=True,
                          boundary=boundary)

    def apply_walls(self, sim) -> None:
        from ..boundaries.mdbc import MIN_FIT_RATIO, MIN_KERNEL_SUM
        from ..boundaries.motion import MOTION_ID

        walls, p, cells, s, k = sim.walls, sim.particles, sim.cells, self._sorter, self._k
        if walls.moving:  # the moving walls' ghosts carried with the motion, as the CPU fits it
            maps = self._maps if self._maps is not None else self._motion_maps(sim, sim.time)
            moving = np.zeros(len(sim.motions.motions), dtype=np.uint8)
            moving[list(walls.moving)] = 1
            k.ghost_motion_kernel[k.launch(p.n - p.n_fluid)](
                self.dev(walls.ghost), self.dev(walls.ghost_rest), self.dev(p.pid),
                self.dev(p.extras[MOTION_ID]), self._cuda.to_device(moving), p.n_fluid, maps)
        volume = self._scratch("mdbc_volume", (p.n,), np.float64)  # the fluid's m/rho read
        k.volume_kernel[k.launch(p.n)](self.dev(p.mass), self.dev(p.rho), volume)
        kernel = self._k.mdbc_kernel(walls.kernel_id, p.dim)
        kernel[self._k.launch(p.n - p.n_fluid)](
            self.dev(p.pos), self.dev(p.rho), volume, self.dev(p.mass), self.dev(p.pid),
            self.dev(walls.ghost), p.n_fluid, s.ncell, s.reach, self._const(cells.origin),
            float(cells.inv_cell), s.fluid_start, 1.0 / walls.h, walls.kernel_alpha, walls.rho0,
            MIN_KERNEL_SUM, MIN_FIT_RATIO)

    def update_pressure(self, sim) -> None:
        rho = sim.particles.rho
        self._k.pressure_kernel[self._k.launch(rho.size)](
            self.dev(rho), sim.rho0, sim.tait_b, sim.gamma, sim.c0, self.dev(sim.pressure),
            self.dev(sim.p_over_rho2), self.dev(sim.sound))

    def _in_precision(self, name, src, dtype):
        """``src`` (a device array) in the pair loop's precision: itself in float64, else a cast
        copy (the CPU's float32 loop takes float32 copies of the same arrays)."""
        if src.dtype == dtype:
            return src
        out = self._scratch(name, src.shape, dtype)
        self._cast(src, out)
        return out

    def _cast(self, src, dst):
        """``dst[...] = src`` in ``dst``'s type, on the device."""
        kernel = self._k.cast_kernel if len(src.shape) == 1 else self._k.cast_rows_kernel
        kernel[self._k.launch(src.shape[len(src.shape) - 1])](src, dst)

    def pair_rates(self, sim) -> None:
        from ..scheme import PRECISIONS

        scheme, p, k = sim.scheme, sim.particles, self._k
        real = PRECISIONS[scheme.precision].data["dtype"]
        n, dim = p.n, p.dim
        (h, support, kernel_alpha, eta2, alpha, beta, wall_factor, nu0, delta_h_c0), rest = (
            scheme.loop_constants[:9], scheme.loop_constants[9:])
        hydrostatic_coef, wall_blocks = rest
        vel = self._in_precision("vel", self.dev(p.vel), real)
        rho = self._in_precision("rho", self.dev(p.rho), real)
        mass = self._in_precision("mass", self.dev(p.mass), real)
        pr2 = self._in_precision("p_over_rho2", self.dev(sim.p_over_rho2), real)
        sound = self._in_precision("sound", self.dev(sim.sound), real)
        if scheme.diffusion != "none":
            volume = self._scratch("volume", (n,), real)
            k.volume_kernel[k.launch(n)](self.dev(p.mass), self.dev(p.rho), volume)
        else:
            volume = self._scratch("no_volume", (1,), real)
        if scheme.viscosity == "laminar_sps":
            sps = self._scratch("sps", (6, n), np.float64)
            s = self._sorter
            k.sps_kernel(scheme.kernel_id, dim)[k.launch(n)](
                self.dev(p.pos), self.dev(p.vel), self.dev(p.rho), self.dev(p.mass), p.n_fluid,
                s.cell, s.ncell, s.reach, s.fluid_start, s.boundary_start, scheme.h,
                scheme.kernel_alpha, scheme.sps_delta, scheme.smagorinsky, scheme.blin, sps)
            sps = self._in_precision("sps32", sps, real)
        else:
            sps = self._scratch("no_sps", (6, 1), real)
        if scheme.diffusion == "antuono":
            s = self._sorter
            volume64 = volume  # the float64 loop's m/rho, else its own
            if volume.dtype != np.float64:
                volume64 = self._scratch("volume64", (n,), np.float64)
                k.volume_kernel[k.launch(n)](self.dev(p.mass), self.dev(p.rho), volume64)
            grad_rho = self._scratch("grad_rho", (dim, n), np.float64)
            k.gradient_kernel(scheme.kernel_id, dim)[k.launch(n)](
                self.dev(p.pos), self.dev(p.rho), volume64, p.n_fluid, s.cell, s.ncell, s.reach,
                s.fluid_start, scheme.h, scheme.kernel_alpha, grad_rho)
            grad_rho = self._in_precision("grad32", grad_rho, real)
        else:
            grad_rho = self._scratch("no_grad", (dim, 1), real)
        passive = self._scratch("no_passive", (0,), np.uint8)
        gravity = self._gravity(sim.gravity, real)
        outs64 = (self.dev(sim.drho), self.dev(sim.acc), self.dev(sim.visc_max))
        if real == np.float64:
            outs = outs64
        else:
            outs = (self._scratch("drho", (n,), real), self._scratch("acc", (dim, n), real),
                    self._scratch("visc_max", (n,), real))
        s = self._sorter
        kernel = k.pair_kernel(scheme.kernel_id, scheme.viscosity_id, scheme.diffusion_id, dim)
        kernel[k.launch(n)](
            self.dev(p.pos), vel, rho, mass, volume, pr2, sound, sps, grad_rho, p.n_fluid, passive,
            s.cell,
            s.ncell, s.reach, s.fluid_start, s.boundary_start, h, kernel_alpha, eta2,
            real(support) * real(support), alpha, beta, wall_factor, nu0, delta_h_c0,
            hydrostatic_coef, wall_blocks, gravity, *outs)
        if outs is not outs64:
            for src, dst in zip(outs, outs64):
                self._cast(src, dst)

    def _gravity(self, g, dtype):
        key = ("gravity", np.dtype(dtype).name, tuple(np.asarray(g, dtype=float)))
        out = self._work.get(key)
        if out is None:
            out = self._work[key] = self._cuda.to_device(np.asarray(g, dtype=dtype))
        return out

    def body_loads(self, sim) -> None:
        from ..boundaries.motion import MOTION_ID

        p, k, s, bodies = sim.particles, self._k, self._sorter, sim.bodies
        n_bodies = len(bodies.bodies)
        motions = self._filled("body_motions",
                               np.array([b.motion_id for b in bodies.bodies], dtype=np.int64))
        centres = self._filled("body_centres", np.array(
            [np.asarray(b.position, dtype=float) for b in bodies.bodies]))
        force = self._scratch("body_force", (p.dim, p.n), np.float64)
        sc = bodies.scheme
        kernel = k.body_force_kernel(sc.kernel_id, sc.viscosity_id, p.dim)
        kernel[k.launch(p.n - p.n_fluid)](
            self.dev(p.pos), self.dev(p.vel), self.dev(p.rho), self.dev(p.mass),
            self.dev(sim.p_over_rho2), self.dev(sim.sound), s.cell, s.ncell, s.reach,
            s.fluid_start, p.n_fluid, self.dev(p.extras[MOTION_ID]), motions,
            *bodies.force_constants, force)
        torques = 1 if p.dim == 2 else 3
        out = self._scratch("body_sums", (n_bodies, p.dim + torques), np.float64)
        k.body_sum_kernel[n_bodies, k.THREADS](self.dev(p.pos), force,
                                                self.dev(p.extras[MOTION_ID]), p.n_fluid,
                                                motions, centres, out)
        sums = out.copy_to_host()
        for body, row in zip(bodies.bodies, sums):
            body.set_loads(row[: p.dim], float(row[p.dim]) if p.dim == 2 else row[p.dim:])

    def step_maxima(self, sim) -> tuple:
        p, k = sim.particles, self._k
        out = self._zeroed("maxima", 4, np.float64)
        count = self._zeroed("nonfinite", 1, np.int64)
        k.maxima_kernel[k.launch(p.n)](self.dev(sim.acc), self.dev(p.vel), self.dev(p.rho),
                                        self.dev(sim.sound), self.dev(sim.visc_max), p.n_fluid,
                                        out, count)
        a2, v2, cmax, mu = out.copy_to_host()
        return (float(np.sqrt(a2)), float(np.sqrt(v2)), float(cmax), float(mu),
                int(count.copy_to_host()[0]))

    def _motion_maps(self, sim, t: float):
        """Each motion's law at time ``t`` as an affine map of the rest position, on the device:
        ``maps[k] = ([A | b], [C | d])`` with ``pos = A ref + b``, ``vel = C ref + d``, from its
        ``place`` at the origin and the unit points (rigid motions are affine in ``ref``; the
        map reproduces them to round-off, ~1e-16 of the coordinates)."""
        dim = sim.particles.dim
        basis = np.zeros((dim, dim + 1))
        basis[:, 1:] = np.eye(dim)
        maps = np.zeros((len(sim.motions.motions), 2, dim, dim + 1))
        for k, motion in enumerate(sim.motions.motions):
            for q, field in enumerate(motion.place(basis, t)):
                maps[k, q, :, dim] = field[:, 0]
                maps[k, q, :, :dim] = field[:, 1:] - field[:, :1]
        self._maps = self._cuda.to_device(maps)
        return self._maps

    def apply_motions(self, sim, t: float) -> None:
        from ..boundaries.motion import MOTION_ID, MOTION_REF

        p, k = sim.particles, self._k
        maps = self._motion_maps(sim, t)
        k.motion_kernel[k.launch(p.n - p.n_fluid)](
            self.dev(p.pos), self.dev(p.vel), self.dev(p.extras[MOTION_ID]),
            self.dev(p.extras[MOTION_REF]), p.n_fluid, maps)

    def apply_damping(self, sim, dt: float) -> None:
        p, zone, k = sim.particles, sim.damping, self._k
        extra = p.extras.get("vel_prev")
        extra = self.dev(extra) if extra is not None else self._scratch("no_vel_prev", (1, 0),
                                                                          np.float64)
        k.damping_kernel[k.launch(p.n_fluid)](self.dev(p.pos), self.dev(p.vel), p.n_fluid,
                                              zone.x0, 1.0 / (zone.x1 - zone.x0), zone.rate, dt,
                                              extra)

    def filter_density(self, sim, step: int) -> bool:
        scheme, p, s, k = sim.scheme, sim.particles, self._sorter, self._k
        if scheme.density_filter == "none" or step % scheme.filter_every:
            return False
        out = self._scratch("filtered", (p.n_fluid,), np.float64)
        kernel = k.filter_kernel(scheme.density_filter, scheme.kernel_id, p.dim)
        kernel[k.launch(p.n_fluid)](self.dev(p.pos), self.dev(p.rho), self.dev(p.mass), p.n_fluid,
                                    s.cell, s.ncell, s.reach, s.fluid_start, s.boundary_start,
                                    scheme.h, scheme.kernel_alpha, out)
        self._cast(out, self.dev(p.rho)[: p.n_fluid])  # every particle read the old densities
        return True

    def classify(self, sim, guards) -> tuple:
        p, b, k = sim.particles, guards.bounds, self._k
        floor_x = np.asarray(b.floor_x, dtype=float)
        floor = floor_x.size > 0
        x0 = float(floor_x[0]) if floor else 0.0
        inv_step = 1.0 / float(floor_x[1] - floor_x[0]) if floor else 0.0
        counts = self._zeroed("guard_counts", 3, np.int64)
        flags = self.dev(guards._flags)
        k.classify_kernel[k.launch(p.n_fluid)](
            self.dev(p.pos), self.dev(p.rho), p.n_fluid, self._const(b.domain_lower),
            self._const(b.domain_upper), self._const(b.wall_lower), self._const(b.wall_upper),
            float(b.wall_top), float(b.tolerance), float(guards.rho_lo), float(guards.rho_hi),
            floor, x0, inv_step, self._const(floor_x), self._const(b.floor_z),
            self._cuda.to_device(np.asarray(guards._face, dtype=float)),
            self._const(np.asarray(b.solids, dtype=float).reshape(-1, 2, p.dim)), flags, counts)
        n_rho, n_out, n_pen = (int(c) for c in counts.copy_to_host())
        if n_rho or n_out or n_pen:  # the guard diagnoses on the host
            flags.copy_to_host(guards._flags)
            self.to_host(sim)
        return n_rho, n_out, n_pen

    def _const(self, a):
        """A device copy of a fixed input (the guards' bounds), made once per value."""
        a = np.ascontiguousarray(a, dtype=float)
        key = ("const", a.shape, a.tobytes())
        out = self._work.get(key)
        if out is None:
            out = self._work[key] = self._cuda.to_device(a)
        return out

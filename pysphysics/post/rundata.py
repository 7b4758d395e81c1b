"""A run directory opened for post-processing: its case, its frames, and per-frame SPH state.

:func:`open_run` reads ``<run_dir>/case.toml`` (the resolved case the solver wrote, for the kernel,
h = h_factor dx, the dimension, rho0, g) and the index of ``particles.pvd``. Frames are read one at
a time (:meth:`Run.frame`), so memory stays at one frame, and a run that stopped midway (or is still
running: the ``.pvd`` is rewritten after each frame) is processed up to its last complete frame.

:class:`FrameState` splits one frame into the solver's layout: positions ``(dim, n)`` with the
vertical last (a 2D frame is stored as ``(x, 0, z)``; the zero column is dropped), the fluid and
boundary masks (``Type`` 0 / 1) and the particle volumes ``V_j = m_j / rho_j``. Only fluid
particles enter the interpolation of fields (:meth:`FrameState.interpolator`); the boundary
particles' own interpolator (:meth:`FrameState.wall_interpolator`) is used only to tell wetted
walls from a free surface.

Every problem (missing directory, no ``case.toml``, a corrupt frame, an unknown field) raises
:class:`~pysphysics.post.results.ResultsError` with one sentence naming it.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pysphysics.derived import smoothing_length
from pysphysics.post.results import Frame, ResultsError, read_frame, series_index
from pysphysics.post.sph_numpy import RunParameters

__all__ = ["Run", "FrameState", "open_run", "UNITS", "unit_of", "NOT_FIELDS"]

#: point arrays of the particle files that are labels, not fields to interpolate
NOT_FIELDS = ("Type", "Id")

#: units of the particle arrays (2D: per metre of width for Mass), for CSV headers and colour bars
UNITS = {"Pressure": "Pa", "Density": "kg/m^3", "Velocity": "m/s", "Mass": "kg",
         "fluid_fraction": "-", "Speed": "m/s"}


def unit_of(name: str, dim: int = 2) -> str:
    """Unit text of a field name (``"?"`` if unknown); 2D masses are per metre of width."""
    base = name.split("_", 1)[0] if name not in UNITS else name
    unit = UNITS.get(base, "?")
    if base == "Mass" and dim == 2:
        unit = "kg/m"
    return unit


@dataclass
class Run(RunParameters):
    """An opened run directory (see the module docstring): the parameters the numpy core reads
    (:class:`pysphysics.post.sph_numpy.RunParameters`) with the validated case and the frames."""

    case: object = None  # pysphysics.io.casefile.Case
    index: list = field(default_factory=list)  # [(time, vtu path), ...] from particles.pvd

    @property
    def times(self) -> np.ndarray:
        return np.array([t for t, _ in self.index])

    def select(self, every: int = 1, time: float | None = None) -> list[int]:
        """Frame numbers to process: every ``every``-th frame (always including the last one), or
        only the frame nearest to ``time``."""
        n = len(self.index)
        if time is not None:
            return [int(np.argmin(np.abs(self.times - time)))]
        if every < 1:
            raise ResultsError(f"--every {every}: expected a positive number of frames")
        sel = list(range(0, n, every))
        if sel[-1] != n - 1:
            sel.append(n - 1)
        return sel

    def frame(self, k: int) -> "FrameState":
        t, f = self.index[k]
        return FrameState.from_frame(read_frame(f, time=t), self)

    def still_level(self) -> float | None:
        """Still-water level of the case (m), if its generator has one (still water, wave tank)."""
        gen = getattr(self.case.case, "generator", None)
        where = {"still_water": ("still_water", "water_depth"), "wavetank": ("wavetank", "depth")}
        if gen in where:
            section, key = where[gen]
            value = getattr(getattr(self.case, section, None), key, None)
            if value is not None:
                return float(value)
        return None


def open_run(run_dir: str | os.PathLike) -> Run:
    """Open ``run_dir`` for post-processing (raises ResultsError with a one-line reason)."""
    from pysphysics.io.casefile import CaseError, load_case

    p = Path(run_dir)
    if not p.exists():
        raise ResultsError(f"run directory '{p}' does not exist.")
    if not p.is_dir():
        raise ResultsError(f"'{p}' is not a directory (give the run directory, e.g. runs/dambreak_2d).")
    case_file = p / "case.toml"
    if not case_file.is_file():
        raise ResultsError(f"'{p}' has no case.toml: not a pysphysics run directory (the kernel and h "
                           "are read from it).")
    try:
        case = load_case(case_file)
    except CaseError as e:
        raise ResultsError(f"the case file of run '{p}' is invalid: {e}") from None
    except OSError as e:
        raise ResultsError(f"cannot read '{case_file}': {e.strerror or e}.") from None
    index = series_index(p)
    dx = float(case.resolution.dx)
    return Run(path=p, case=case, name=str(case.case.name), dim=int(case.case.dimensions),
               kernel=str(case.physics.kernel), dx=dx, h=float(smoothing_length(case)),
               rho0=float(case.fluid.rho0), gravity=float(case.fluid.gravity), index=index)


@dataclass
class FrameState:
    """One frame in solver layout (see the module docstring)."""

    time: float
    dim: int
    pos: np.ndarray  # (dim, n) all particles, vertical last
    fluid: np.ndarray  # (n,) bool, Type == 0
    volume: np.ndarray  # (n,) m/rho
    arrays: dict  # the frame's point arrays as read (vectors with 3 components)
    run: Run
    path: Path | None = None

    @classmethod
    def from_frame(cls, frame: Frame, run: Run) -> "FrameState":
        pts = np.asarray(frame.points, dtype=np.float64)
        cols = [0, 2] if run.dim == 2 else [0, 1, 2]
        pos = np.ascontiguousarray(pts[:, cols].T)
        kind = frame.arrays.get("Type")
        fluid = np.ones(pts.shape[0], bool) if kind is None else np.asarray(kind).ravel() == 0
        for need in ("Mass", "Density"):
            if need not in frame.arrays:
                raise ResultsError(f"frame '{frame.path}' has no {need} array: the particle volumes "
                                   "m/rho cannot be formed.")
        with np.errstate(divide="ignore", invalid="ignore"):
            mass = np.asarray(frame.arrays["Mass"], float).ravel()
            vol = mass / np.asarray(frame.arrays["Density"], float).ravel()
        bad = ~np.isfinite(vol) | ~np.isfinite(pos).all(axis=0)
        if bad.any():
            # a damaged particle (NaN written by a diverging run) must not poison every probe
            fluid = fluid & ~bad
            vol = np.where(bad, 0.0, vol)
            pos = np.where(bad[None, :], 0.0, pos)
        return cls(float(frame.time), run.dim, pos, fluid, vol, frame.arrays, run, frame.path)

    @property
    def n_fluid(self) -> int:
        return int(self.fluid.sum())

    def field_names(self) -> list[str]:
        """Names of the interpolable point arrays of this frame (all but Type and Id)."""
        return [k for k in self.arrays if k not in NOT_FIELDS]

    def check_fields(self, names) -> None:
        known = self.field_names()
        for n in names:
            if n not in known:
                raise ResultsError(f"unknown field {n!r}: this run has {', '.join(known)}.")

    def field(self, name: str, mask: np.ndarray | None = None) -> np.ndarray:
        """Particle values of ``name``: (n,) for scalars, (dim, n) for vectors (2D: x and z
        components of the padded (x, 0, z) array), restricted to ``mask`` (default: fluid)."""
        self.check_fields([name])
        a = np.asarray(self.arrays[name], dtype=np.float64)
        mask = self.fluid if mask is None else mask
        if a.ndim == 2 and a.shape[1] == 3:
            cols = [0, 2] if self.dim == 2 else [0, 1, 2]
            return np.ascontiguousarray(a[mask][:, cols].T)
        if a.ndim == 2 and a.shape[1] == 1:
            a = a[:, 0]
        if a.ndim != 1:
            raise ResultsError(f"field {name!r} has {a.shape[1]} components; only scalars and "
                               "3-component vectors are interpolated.")
        return a[mask]

    def interpolator(self):
        """:class:`~pysphysics.interpolation.Interpolator` of the fluid particles (volumes m/rho)."""
        from pysphysics.interpolation import Interpolator

        return Interpolator(self.pos[:, self.fluid], self.volume[self.fluid], self.run.kernel,
                            self.run.h, self.dim)

    def wall_interpolator(self):
        """Interpolator of the boundary particles (their kernel-summed volume marks the walls)."""
        from pysphysics.interpolation import Interpolator

        wall = ~self.fluid & (self.volume > 0)
        return Interpolator(self.pos[:, wall], self.volume[wall], self.run.kernel, self.run.h, self.dim)

    def fields(self, names) -> dict:
        """``{name: fluid values}`` for :meth:`Interpolator.interpolate` (dict of (n,)/(dim, n))."""
        self.check_fields(names)
        return {n: self.field(n) for n in names}


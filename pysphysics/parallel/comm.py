"""The MPI world of a run: found from the launcher's environment, so that a serial run never
imports mpi4py, and a run started by ``mpiexec`` without mpi4py says how to install it.

MPICH's Hydra (the ``mpich`` wheel's ``mpiexec``) sets ``PMI_SIZE``/``PMI_RANK``, Open MPI
``OMPI_COMM_WORLD_SIZE``, MVAPICH ``MV2_COMM_WORLD_SIZE``, Slurm's ``srun --mpi=pmi2`` also
``PMI_SIZE``; any of them above 1 means this process is one rank of several.
"""

from __future__ import annotations

import os

import numpy as np

SIZE_VARIABLES = ("PMI_SIZE", "OMPI_COMM_WORLD_SIZE", "MV2_COMM_WORLD_SIZE")
RANK_VARIABLES = ("PMI_RANK", "OMPI_COMM_WORLD_RANK", "MV2_COMM_WORLD_RANK")

INSTALL_HINT = ('pip install "pysphysics[mpi]" (mpi4py and the MPICH wheel; on a cluster, build '
                'mpi4py against the site MPI instead: MPICC=mpicc pip install --no-binary '
                'mpi4py mpi4py)')


class MpiUnavailable(RuntimeError):
    """The process was started as one of several MPI ranks but mpi4py cannot be imported."""


def _launcher_number(names, default: int) -> int:
    for name in names:
        value = os.environ.get(name)
        if value and value.isdigit():
            return int(value)
    return default


def launched_size() -> int:
    """The number of ranks the launcher started (1 without a launcher)."""
    return _launcher_number(SIZE_VARIABLES, 1)


def launched_rank() -> int:
    """This process's rank as the launcher numbered it (0 without a launcher)."""
    return _launcher_number(RANK_VARIABLES, 0)


def abort(code: int) -> None:
    """End every rank of the run (after an error on this one that the others cannot know of:
    they would wait for it in the next exchange)."""
    if launched_size() > 1:
        try:
            from mpi4py import MPI

            MPI.COMM_WORLD.Abort(code)
        except ImportError:
            pass


class World:
    """The communicator of a run and the few collective operations the solver needs, on numpy
    buffers (no pickling on the per-step path)."""

    def __init__(self, comm):
        from mpi4py import MPI

        self.MPI = MPI
        self.comm = comm
        self.rank = comm.Get_rank()
        self.size = comm.Get_size()
        #: ranks on this node (shared memory), to share its cores between them
        self.local_size = comm.Split_type(MPI.COMM_TYPE_SHARED).Get_size()

    @property
    def root(self) -> bool:
        return self.rank == 0

    def barrier(self) -> None:
        self.comm.Barrier()

    def max(self, values) -> np.ndarray:
        a = np.ascontiguousarray(values, dtype=np.float64)
        out = np.empty_like(a)
        self.comm.Allreduce(a, out, op=self.MPI.MAX)
        return out

    def sum(self, values) -> np.ndarray:
        a = np.ascontiguousarray(values)
        out = np.empty_like(a)
        self.comm.Allreduce(a, out, op=self.MPI.SUM)
        return out

    def allgather(self, value):
        return self.comm.allgather(value)

    def gather(self, value, root: int = 0):
        return self.comm.gather(value, root=root)

    def bcast(self, value, root: int = 0):
        return self.comm.bcast(value, root=root)

    def alltoall(self, values: list) -> list:
        return self.comm.alltoall(values)


def world() -> World | None:
    """The MPI world when this process is one rank of several, else None (a serial run).

    Raises :class:`MpiUnavailable` when a launcher started several ranks and mpi4py is missing."""
    if launched_size() <= 1:
        return None
    try:
        from mpi4py import MPI
    except ImportError as e:
        raise MpiUnavailable(
            f"this process is one of {launched_size()} MPI ranks (started by mpiexec or srun) but "
            f"mpi4py cannot be imported ({e}); install it with: {INSTALL_HINT}") from None
    w = World(MPI.COMM_WORLD)
    return w if w.size > 1 else None

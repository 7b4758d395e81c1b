"""Domain decomposition over MPI: one run spread over many processes (``mpiexec -n N pysphysics
run CASE``).

- :mod:`.comm`: whether this process was started by an MPI launcher, and the communicator (mpi4py
  is imported only then: a serial run needs no MPI installed);
- :mod:`.decomposition`: the slabs along the longest horizontal axis, balanced by particle count
  (numpy only);
- :mod:`.distributed`: :class:`~.distributed.DistributedBackend`, which wraps the backend of the
  step loop from outside: migration and halo exchange at each sort, halo refresh before each
  pass that reads neighbours, the time step and guards reduced over the ranks. The terms, the
  scheme and the integrators do not know that they run on a piece of the domain.

docs/parallel.md says how to run it, on a laptop and on a cluster.
"""

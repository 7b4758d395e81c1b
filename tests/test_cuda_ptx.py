"""The CUDA backend's kernels compile for the device: PTX for an H100 (sm_90), without a GPU.

numba-cuda compiles a kernel and the ``@njit`` functions it calls (the term functions shared with
the CPU) through NVVM, which the ``[cuda]`` extra installs (``numba-cuda[cu12]``); no driver is
needed to compile. One step of the compilation asks the driver for the device's compute
capability (for the device functions); the check runs in a child process without the simulator,
where that question is answered with sm_90 instead. Marked slow (one pair-loop specialisation
takes ~6 s to compile; the NVVM wheel is not in the test extra):

    python -m pytest -m slow tests/test_cuda_ptx.py
"""

import os
import subprocess
import sys
import textwrap

import pytest

pytestmark = pytest.mark.slow

SCRIPT = textwrap.dedent("""
    import sys, types as T
    from numba.cuda import dispatcher
    dispatcher.get_current_device = lambda: T.SimpleNamespace(compute_capability=(9, 0))
    from numba import cuda, types
    from pysphysics.backends import cuda_kernels, cuda_sort
    n = 0
    for dim, real in ((2, types.float64), (3, types.float32)):
        # every pair loop of the default smoothing kernel (each viscosity and diffusion); the
        # other kernels' gradients are the same code with other constants
        for fn, sig in (cuda_kernels.ptx_signatures(dim, real, ["wendland_c2"])
                        + cuda_sort.ptx_signatures(dim)):
            ptx, _ = cuda.compile_ptx(fn, sig, cc=(9, 0), fastmath=True)
            assert ".target sm_90" in ptx and ".entry" in ptx, fn.__name__
            n += 1
    print("compiled", n)
""")


def test_every_kernel_compiles_to_ptx_for_sm90(repo):
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_ENABLE_CUDASIM"}
    probe = subprocess.run([sys.executable, "-c", "from numba.cuda.cudadrv import nvvm; "
                            "nvvm.NVVM()"], env=env, capture_output=True, text=True)
    if probe.returncode:
        pytest.skip("NVVM is not installed (pip install '.[cuda]')")
    run = subprocess.run([sys.executable, "-c", SCRIPT], env=env, capture_output=True, text=True,
                         cwd=repo, timeout=1800)
    assert run.returncode == 0, run.stderr[-3000:]
    assert int(run.stdout.split()[-1]) > 40

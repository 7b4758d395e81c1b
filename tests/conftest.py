import os
from pathlib import Path

# The CUDA backend's tests run its kernels in numba's CUDA simulator (on the CPU, no device
# needed), for every test of the session and the runs they start: set before numba.cuda is first
# imported, which reads it once. PYSPHYSICS_TEST_DEVICE=1 runs them on a real GPU instead.
if os.environ.get("PYSPHYSICS_TEST_DEVICE", "0") == "0":
    os.environ["NUMBA_ENABLE_CUDASIM"] = "1"

import pytest

REPO = Path(__file__).resolve().parents[1]
# The reference data the default suite compares with, shipped in the repository (tests/data); the
# slow validation runs read the full collection beside the repository (shared/refdata).
TEST_DATA = REPO / "tests" / "data"


@pytest.fixture(scope="session")
def refdata():
    return TEST_DATA


@pytest.fixture(scope="session")
def repo():
    return REPO


def block_pyvista(monkeypatch):
    """Make ``import pyvista`` fail for the rest of the test (the readers' meshio path)."""
    import builtins

    real_import = builtins.__import__

    def no_pyvista(name, *a, **k):
        if name == "pyvista" or name.startswith("pyvista."):
            raise ImportError("blocked for test")
        return real_import(name, *a, **k)

    monkeypatch.setattr(builtins, "__import__", no_pyvista)

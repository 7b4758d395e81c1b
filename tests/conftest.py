from pathlib import Path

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

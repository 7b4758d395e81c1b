"""Slow validation (issue 24): the first natural period of the swayed tank of
cases/sloshing_2d.toml, measured from its free oscillation after the sway stops, against linear
theory T1 = 2 pi / sqrt(g k tanh(k h)), k = pi / L: within 3 %. About 5 min on 2 cores.

    pytest -m slow tests/test_validation_sloshing.py
"""

import json

import pytest

from pysphysics.post.validate_sloshing import run_validation

pytestmark = pytest.mark.slow


def test_first_natural_period_within_3_percent_of_linear_theory(tmp_path):
    result = run_validation(tmp_path / "sloshing")
    saved = json.loads((tmp_path / "sloshing" / "sloshing_validation.json").read_text())
    assert saved["measured_period"] == result["measured_period"]
    assert result["half_periods"] >= 6
    assert abs(result["relative_error"]) < 0.03, result
    # a small amplitude: the linear regime the theory describes (k a < 0.1)
    assert result["amplitude_mm"] * 1e-3 * 3.1416 / result["length"] < 0.1

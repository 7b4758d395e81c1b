"""Slow validation (issue 24): a box and a cylinder of half the water's density, released 2 cm
above their floating positions in still water (cases/floating_box_2d.toml with a cylinder beside
the box), float at the draft Archimedes gives within 2 % at the case's resolution. About 6 min on
2 cores.

    pytest -m slow tests/test_validation_floating.py
"""

import pytest

from pysphysics.post.validate_floating import run_validation

pytestmark = pytest.mark.slow


def test_floating_bodies_settle_at_the_archimedes_draft(tmp_path):
    result = run_validation(tmp_path / "floating")
    assert [b["body"] for b in result["bodies"]] == ["body 1 (box)", "body 2 (cylinder)"]
    for body in result["bodies"]:
        assert abs(body["relative_error"]) < 0.02, body
    # the box is stable in roll (metacentric height B^2 / (12 d) + d / 2 - H / 2 = 4.2 cm > 0):
    # rocked by the waves the tank reflects, it stays upright (3.6 deg measured); a cylinder has
    # no restoring moment in roll and is free to turn
    assert result["bodies"][0]["max_roll_deg"] < 10.0

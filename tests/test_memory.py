"""The memory a case reports before it runs (``pysphysics check``) is what the run holds."""

import pytest

from pysphysics.io.casefile import load_case
from pysphysics.memory import add_arrays, run_bytes
from pysphysics.assemble import build


@pytest.mark.parametrize("overrides", [
    [], ["physics.precision=float32"], ["time.integrator=leapfrog"],
    ["physics.viscosity=laminar_sps", "physics.precision=float32"],
    ["physics.density_filter=shepard", "physics.shepard.every=1"], ["boundaries.model=mdbc"]])
def test_reported_memory_is_what_the_stepping_run_holds(repo, overrides):
    setup = build(load_case(repo / "cases" / "dambreak_2d.toml", ["resolution.dx=0.05"] + overrides))
    sim = setup.simulation
    before = run_bytes(sim)
    assert setup.derived["memory_MiB"] == pytest.approx(before / 2**20)
    sim.advance(1.0)
    sim.advance(1.0)
    held = {}
    for part in (setup.particles.state_arrays(), sim, sim.cells, sim.integrator, setup.scheme._work,
                 sim.walls):  # the wall model's ghosts and work arrays (mDBC; None otherwise)
        add_arrays(part, held)
    assert sum(held.values()) == pytest.approx(before, rel=0.002)  # (mDBC's m/rho alone is 1.1 %)
    assert before / setup.particles.n < 400  # the bound for 2D, buffers included

"""Stability guards: each failure stops cleanly with its exit code, message and failure files."""

import numpy as np
import pytest

from pysphysics.cli import main
from pysphysics.guards import EXIT_DIVERGED, EXIT_PARTICLES_LOST, GuardFailure
from pysphysics.io.casefile import load_case
from pysphysics.post.results import read_series
from pysphysics.runner import build

COARSE = ["resolution.dx=0.05"]


def coarse_setup(repo, *extra):
    return build(load_case(repo / "cases" / "dambreak_2d.toml", COARSE + list(extra)))


def test_too_soft_fluid_stops_with_the_density_guard(repo, tmp_path, capsys):
    rc = main(["run", str(repo / "cases" / "dambreak_2d.toml"), "--out", str(tmp_path),
               "--end-time", "0.5", "--set", "resolution.dx=0.05", "--set", "fluid.c0_coefficient=1.5",
               "--set", "output.interval=0.01"])
    err = capsys.readouterr().err
    assert rc == EXIT_DIVERGED
    assert "density" in err and "c0_coefficient" in err and "Traceback" not in err
    assert (tmp_path / "failure_last_good.vtu").is_file()
    assert (tmp_path / "failure_offending.vtu").is_file()
    frames = read_series(tmp_path)  # what was written before stays viewable
    assert len(frames) >= 2 and all(np.all(np.isfinite(f.arrays["Pressure"])) for f in frames)
    assert "guard failed" in (tmp_path / "run.log").read_text()


def test_non_finite_state_is_caught(repo):
    s = coarse_setup(repo)
    s.particles.vel[0, 10] = np.nan
    culprit = s.particles.pid[10]
    with pytest.raises(GuardFailure) as e:
        s.simulation.advance(1.0)
    assert e.value.check == "non-finite" and e.value.exit_code == EXIT_DIVERGED
    assert culprit in set(s.particles.pid[e.value.offending])


def test_escaped_particles_stop_the_run_or_are_dropped(repo):
    s = coarse_setup(repo)
    s.particles.pos[-1, :3] = 100.0  # far above the domain
    with pytest.raises(GuardFailure) as e:
        s.simulation.advance(1.0)
    assert e.value.check == "escaped" and e.value.exit_code == EXIT_PARTICLES_LOST
    assert len(e.value.offending) == 3

    s = coarse_setup(repo, "guards.on_escape=drop")
    nf, n = s.particles.n_fluid, s.particles.n
    s.particles.pos[-1, :3] = 100.0
    s.simulation.advance(1.0)
    assert s.particles.n_fluid == nf - 3 and s.particles.n == n - 3
    assert s.simulation.guards.dropped == 3
    s.simulation.run(0.02)  # and the run goes on
    assert np.all(np.isfinite(s.particles.pos))


def test_wall_penetration_is_detected(repo):
    s = coarse_setup(repo)
    s.particles.pos[0, 5] = -0.1  # inside the left wall, below its top
    with pytest.raises(GuardFailure) as e:
        s.simulation.advance(1.0)
    assert e.value.check == "penetrated" and e.value.exit_code == EXIT_PARTICLES_LOST

"""Size limits of the post-processing commands (pysphysics.post.limits): a request too big for its
limits -- points of one geometry, output of all frames, working memory -- is refused with exit 2
and one paragraph giving the sizes and what fits, within seconds and before anything is allocated.

The requests that the code before the limits tried to allocate (a grid spacing 1000x too fine: 10^9
points, tens of GB) run in a child process under an address-space limit of 4 GiB, so a regression
fails with a MemoryError there instead of swapping the machine; the child measures each command's
wall time and the growth of its peak memory (``ru_maxrss``). The other tests lower a limit
(monkeypatch) to reach it with small requests.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from pysphysics.post.commands import add_post_parsers, run_post_command

from test_post_sample import DX, hydrostatic_arrays, make_run, still_water_run, tank_particles

REPO = Path(__file__).resolve().parents[1]


def post(*argv) -> int:
    """``pysphysics <command> ...`` through the post-processing parsers (as pysphysics.cli does)."""
    p = argparse.ArgumentParser(prog="pysphysics")
    add_post_parsers(p.add_subparsers(dest="command"))
    return run_post_command(p.parse_args([str(a) for a in argv]))


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("limits")
    r2 = still_water_run(root / "2d", H=0.5, times=(0.0, 0.1, 0.2))
    pos, kind = tank_particles(L=0.4, H=0.2, dim=3, width=0.1)
    r3 = make_run(root / "3d" / "run", [(t, pos, hydrostatic_arrays(pos, kind, 0.2)) for t in (0.0, 0.1)],
                  dim=3)
    # a particle 10 km above the water: a picture of that view would be 1080 x 1.9e7 pixels
    pos, kind = tank_particles(L=0.4, H=0.2, walls=False)
    pos[:, -1] = [0.2, 1e4]
    tall = make_run(root / "tall" / "run", [(0.0, pos, hydrostatic_arrays(pos, kind, 0.2))])
    return {"2d": r2, "3d": r3, "tall": tall}


# --------------------------------------------------------------------------------------------------
# the requests that used to allocate: in a child process with an address-space limit

CHILD = textwrap.dedent('''
    import argparse, io, json, resource, sys, time
    from contextlib import redirect_stderr
    resource.setrlimit(resource.RLIMIT_AS, (4 << 30, 4 << 30))  # a regression: MemoryError, not swap
    from pysphysics.post.commands import add_post_parsers, run_post_command
    import pysphysics.post.sample, pysphysics.post.surface, pysphysics.post.integrals  # noqa
    import pysphysics.post.render, pysphysics.kernels  # noqa  (numba's import: ~100 MB)
    from pysphysics.post.rundata import open_run
    for run in json.loads(sys.argv[2]):  # the reader's own start-up (VTK: ~150 MB) is not the request's
        open_run(run).frame(0)
    results = {}
    for name, argv in json.loads(sys.argv[1]).items():
        p = argparse.ArgumentParser(prog="pysphysics")
        add_post_parsers(p.add_subparsers(dest="command"))
        args = p.parse_args(argv)
        before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        err = io.StringIO()
        t0 = time.perf_counter()
        try:
            with redirect_stderr(err):
                rc = run_post_command(args)
        except BaseException as e:  # what the old code did: MemoryError, OverflowError
            rc = f"{type(e).__name__}: {e}"
        wall = time.perf_counter() - t0
        grew = (resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before) * 1024
        results[name] = {"rc": rc, "err": err.getvalue(), "wall": wall, "grew": grew}
    print(json.dumps(results))
''')

#: name -> (argv with {2d}/{3d}/{tall} for the runs, texts the message must contain)
HUGE = {
    # the user's report: 1.6e9 points. 1 m x 0.5 m at 2.2e-5 m: 45,456 x 22,729 points
    "grid spacing": (["grid", "{2d}", "--box", "0,0:1,0.5", "--spacing", "2.2e-5"],
                     ["1,033,169,424 points per frame", "more than the 20,000,000 allowed",
                      "Use a larger spacing: --spacing", "fits", "--every", "Size limits"]),
    "grid --n": (["grid", "{2d}", "--box", "0,0:1,0.5", "--n", "100000,100000"],
                 ["10,000,000,000 points per frame", "fewer points per axis: --n", "fits"]),
    "plane": (["grid", "{3d}", "--plane", "0,0,0:0.4,0,0:0,0,0.2", "--spacing", "2e-6"],
              ["200,001 x 100,001 points", "--spacing", "a smaller --plane"]),
    "surface": (["surface", "{2d}", "--spacing", "1e-5"],
                ["contouring grid", "points per frame", "Use a larger spacing: --spacing", "fits"]),
    "probe line": (["probe", "{2d}", "--line", "0,0:1,0.5", "--n", "1000000000000"],
                   ["1e+12 points per frame", "Use fewer points per line: --n ", "fits"]),
    "flux line": (["integrate", "{2d}", "--flux", "0,0:1e300,0"],
                  ["points per frame", "more than the 20,000,000 allowed", "shorter --flux"]),
    "tall picture": (["render", "{tall}"],
                     ["pixels", "more than the 30,000,000 allowed", "far from the water"]),
}


@pytest.fixture(scope="module")
def huge(runs):
    cases = {name: [a.format(**{k: str(v) for k, v in runs.items()}) for a in argv]
             for name, (argv, _) in HUGE.items()}
    r = subprocess.run([sys.executable, "-c", CHILD, json.dumps(cases),
                        json.dumps([str(v) for v in runs.values()])], cwd=REPO,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    return json.loads(r.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("name", list(HUGE))
def test_too_big_is_refused_at_once_without_allocating(name, huge):
    res = huge[name]
    assert res["rc"] == 2, res
    err = res["err"]
    assert err.startswith("error: ") and len(err.strip().splitlines()) == 1, err
    for text in HUGE[name][1]:
        assert text in err, f"{text!r} not in: {err}"
    assert res["wall"] < 5.0, res  # seconds, not minutes of allocation
    assert res["grew"] < 100e6, res  # bytes: nothing of the size asked for was allocated


def test_the_suggested_spacing_fits(runs, monkeypatch, capsys):
    """The spacing the message proposes fits, and is not much coarser than needed (the points
    limit binds here; the memory check is left out so the answer does not depend on the machine)."""
    from pysphysics.post import limits

    monkeypatch.setattr(limits, "available_memory", lambda: None)
    assert post("grid", runs["2d"], "--box", "0,0:1,0.5", "--spacing", "2.2e-5", "--every", "2") == 2
    err = capsys.readouterr().err
    proposed = float(err.split("--spacing ", 1)[1].split(" m")[0])
    assert limits.product(limits.axis_counts([1.0, 0.5], proposed)) <= limits.MAX_POINTS
    assert limits.product(limits.axis_counts([1.0, 0.5], 0.9 * proposed)) > 0.7 * limits.MAX_POINTS


# --------------------------------------------------------------------------------------------------
# each limit reached with small requests


def test_working_memory_is_checked_against_the_available_memory(runs, monkeypatch, capsys):
    from pysphysics.post import limits

    monkeypatch.setattr(limits, "available_memory", lambda: 50 * 2**20)
    # 1001 x 501 points, Pressure + Velocity: ~ 84 MB of working memory (168 bytes a point)
    assert post("grid", runs["2d"], "--box", "0,0:1,0.5", "--n", "1001,501") == 2
    err = capsys.readouterr().err
    assert "of memory, but only 50 MiB is available here" in err and "--n " in err, err
    # the free-surface grid and a GIF (which keeps every frame) too
    assert post("surface", runs["2d"], "--spacing", "0.0005") == 2
    assert "but only 50 MiB is available here" in capsys.readouterr().err
    monkeypatch.setattr(limits, "available_memory", lambda: 3 * 2**20)
    assert post("render", runs["2d"], "--gif") == 2
    err = capsys.readouterr().err
    assert "pixels" in err and "but only 3 MiB is available here" in err, err


def test_total_output_is_limited_and_every_k_fits(runs, monkeypatch, capsys, tmp_path):
    from pysphysics.post import limits

    # 201 x 101 points x 5 values x 8 bytes = 0.81 MB per frame, 2.4 MB for the 3 frames
    monkeypatch.setattr(limits, "MAX_OUTPUT_BYTES", 2 * 2**20)
    argv = ["grid", runs["2d"], "--box", "0,0:1,0.5", "--n", "201,101", "--out", tmp_path / "g"]
    assert post(*argv) == 2
    err = capsys.readouterr().err
    assert "of output for 3 frames, more than the 2 MiB one command may write" in err, err
    assert "--every 2" in err, err
    assert not (tmp_path / "g").exists()  # refused before anything was written
    assert post(*argv, "--every", "2") == 0  # what the message proposed: frames 0 and 2
    capsys.readouterr()
    monkeypatch.undo()
    assert post(*argv) == 0  # within the real limits
    assert len(list((tmp_path / "g" / "grid").glob("*.vti"))) == 3


def test_animation_and_time_options_are_checked_first(runs, capsys, tmp_path):
    """--fps 0 wrote the whole GIF, then divided by zero; --time nan rendered frame 0."""
    for argv, text in ((["--gif", "--fps", "0"], "--fps 0.0"), (["--gif", "--fps", "nan"], "--fps nan"),
                       (["--time", "nan"], "--time nan")):
        assert post("render", runs["2d"], *argv, "--out", tmp_path / "r") == 2, argv
        assert text in capsys.readouterr().err
    assert not (tmp_path / "r").exists()


@pytest.mark.parametrize("command", ["probe", "grid", "surface", "integrate", "render"])
def test_help_states_the_limits(command, capsys):
    from pysphysics.post import limits

    with pytest.raises(SystemExit):
        post(command, "--help")
    text = " ".join(capsys.readouterr().out.split())
    assert "Size limits" in text and "docs/postprocessing.md" in text, text
    assert "exit 2" in text
    number = limits.count_text(limits.MAX_IMAGE_PIXELS if command == "render" else limits.MAX_POINTS)
    assert number in text, text


def test_library_builders_refuse_before_allocating(runs):
    """The Python API guards itself too (the old code raised MemoryError or OverflowError)."""
    from pysphysics.post import limits
    from pysphysics.post.integrals import Segment
    from pysphysics.post.rundata import open_run
    from pysphysics.post.sample import grid_probe, line_probe, plane_probe
    from pysphysics.post.surface import free_surface

    with pytest.raises(limits.TooBig, match="points, more than the 20,000,000 allowed"):
        grid_probe((0, 0), (1, 0.5), 2, spacing=1e-7)
    with pytest.raises(limits.TooBig):
        line_probe((0, 0), (1, 0.5), 10**12, 2)
    with pytest.raises(limits.TooBig):
        plane_probe((0, 0, 0), (1, 0, 0), (0, 0, 1), (10**6, 10**6))
    with pytest.raises(limits.TooBig):
        Segment.line((0, 0), (1e300, 0)).quadrature(DX)
    state = open_run(runs["2d"]).frame(0)
    with pytest.raises(limits.TooBig, match="contouring grid"):
        free_surface(state, spacing=1e-6)
    assert issubclass(limits.TooBig, ValueError)  # the commands' exit 2
    np.testing.assert_equal(limits.axis_counts([1.0, -1.0, float("inf")], 0.1), [11, 2, np.inf])

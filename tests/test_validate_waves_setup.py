"""The validation flume of ``pysphysics.post.validate_waves``: where the gauges and the damping
zone stand, how long it runs, and that every documented run is the flume docs/waves.md reports."""

import math

import pytest

from pysphysics.io.casefile import load_case
from pysphysics.post import validate_waves as vw
from pysphysics.assemble import build
from pysphysics.waves import group_velocity, period_from_kh


def overrides_dict(items):
    return dict(item.split("=", 1) for item in items)


@pytest.mark.parametrize("gap", [1.0, 2.5])
def test_gauges_gap_and_damping_zone_are_where_the_docs_say(repo, gap):
    dx, depth_particles, kh = 0.02, 10, 0.5
    h = dx * depth_particles
    L = 2 * math.pi * h / kh
    items = vw.validation_overrides("flap", kh, dx, depth_particles, gap=gap)
    o = overrides_dict(items)
    gauges = [float(v) for v in o["gauges.surface_x"].strip("[]").split(",")]
    assert gauges[0] == pytest.approx(3 * h, abs=1e-4)
    assert gauges[-1] == pytest.approx(3 * h + L / 4, abs=1e-4)
    assert float(o["wavetank.length"]) == pytest.approx(gauges[-1] + gap * L + L, abs=1e-3)
    # the run covers 4 waves after the ramped train has passed the last gauge
    T = float(period_from_kh(kh, h, 9.81))
    cg = float(group_velocity(T, h, 9.81))
    assert float(o["case.end_time"]) >= 2 * T + gauges[-1] / cg + 6 * T
    # and the flume built from them has its damping zone gap wavelengths after the last gauge
    setup = build(load_case(repo / "cases" / "wavetank_flap.toml", items))
    zone = setup.simulation.damping
    assert zone.x0 == pytest.approx(gauges[-1] + gap * L, abs=2 * dx)
    assert zone.x1 - zone.x0 == pytest.approx(L, abs=2 * dx)


def test_the_reflection_of_the_damping_zone_reaches_the_gauges_late_in_the_documented_flap():
    # kh = 0.5 flap: 2.5 wavelengths from the last gauge to the zone. What the zone reflects of
    # the fully ramped train gets back to the last gauge more than 4 periods into its 4-wave
    # window (with one wavelength it came back 1.2 periods in).
    depth_particles, _, gap = vw.DOCUMENTED_RUNS[("flap", 0.5)]
    h = 0.005 * depth_particles
    T = float(period_from_kh(0.5, h, 9.81))
    cg = float(group_velocity(T, h, 9.81))
    L = 2 * math.pi * h / 0.5
    back = 2 * gap * L / cg  # to the zone and back to the last gauge
    window_start = T  # after the ramp's end has passed the gauge
    assert (back - window_start) / T > 4.0
    assert (2 * 1.0 * L / cg - window_start) / T < 1.2


def test_documented_runs_cover_both_paddles_at_each_kh():
    assert set(vw.DOCUMENTED_RUNS) == {(p, k) for p in ("piston", "flap") for k in (2.0, 1.0, 0.5)}
    for (paddle, kh), (depth, overrides, gap) in vw.DOCUMENTED_RUNS.items():
        assert depth >= 20 and gap >= 1.0  # the minimum resolution; gauges a wavelength clear
        assert all("=" in o for o in overrides)


def test_documented_flag_rejects_an_undocumented_kh(capsys):
    with pytest.raises(SystemExit):
        vw.main(["--paddle", "flap", "--kh", "0.7", "--documented"])
    assert "docs/waves.md has kh" in capsys.readouterr().err

"""The SPHERIC Benchmark 2 comparison: a run that reproduced the experiment scores zero error, a
shifted one scores the shift; and (slow) the shipped case against the MARIN experiment."""

import numpy as np
import pytest

from pysphysics.post import validate_spheric as vs


def fake_run(tmp_path, shift=0.0, dt=0.001):
    """A run directory whose gauges hold the experiment, delayed by ``shift`` seconds."""
    te, exp = vs.experiment()
    t = np.arange(0.0, 2.0 + 1e-9, dt)
    g = tmp_path / "gauges"
    g.mkdir(parents=True)
    heights = [np.interp(t - shift, te, exp[n]) for n in vs.H_NAMES]
    names = ["time [s]"] + [f"z_surface [m] at x={x} y=0.5" for x in (0.496, 0.992, 1.488, 2.638)]
    _write(g / "surface.csv", names, [t] + heights)
    cols, names = [t], ["time [s]"]
    for n in vs.P_NAMES:
        cols += [np.zeros_like(t)] * 3 + [np.interp(t - shift, te, exp[n])]
        names += [f"{c} [m/s] at {n}" for c in "uvw"] + [f"p [Pa] at {n}"]
    _write(g / "probes.csv", names, cols)
    return tmp_path


def _write(path, names, cols):
    rows = "\n".join(",".join(f"{v:.7g}" for v in row) for row in np.column_stack(cols))
    path.write_text("# written by the test\n" + ",".join(names) + "\n" + rows + "\n")


def test_the_experiment_itself_scores_no_error(tmp_path):
    r = vs.compare(fake_run(tmp_path))
    assert r["rms_over_depth"]["H4"] < 1e-3 and r["rms_over_depth"]["H2"] < 1e-3
    for n in ("H1", "H2", "H3"):
        assert abs(r["arrival"][n]["simulation"] - r["arrival"][n]["experiment"]) <= 0.001
    p1 = r["P1"]
    assert p1["arrival_experiment"] == pytest.approx(0.394, abs=0.002)  # shared summary: 0.394 s
    assert p1["peak_experiment"] == pytest.approx(11239.4, rel=1e-6)
    assert p1["peak_experiment_2ms"] < p1["peak_experiment"]
    assert abs(p1["arrival_simulation"] - p1["arrival_experiment"]) <= 0.001
    assert len(vs.plot(tmp_path, r)) == 2 and "RMS(H4)" in vs.table(r)
    assert set(r["rms_every_gauge"]) == {"H1", "H2", "H3", "H4"}
    assert max(r["rms_every_gauge"].values()) < 1e-3
    for n in vs.LOAD_SENSORS:
        assert [m["window"] for m in r["load_means"][n]] == [[0.6, 0.9], [0.9, 1.2]]
        for m in r["load_means"][n]:
            assert m["simulation"] == pytest.approx(m["experiment"], rel=1e-3, abs=1.0)
    assert "P3 mean: " in vs.table(r)


def test_every_gauge_and_the_loads_see_a_late_run(tmp_path):
    """The extra figures are the run's, not the experiment's: a delayed record misses H1 and H3
    and carries other mean loads (the experiment's windows still read the experiment)."""
    exact, late = vs.compare(fake_run(tmp_path / "exact")), vs.compare(
        fake_run(tmp_path / "late", shift=0.1))
    assert min(late["rms_every_gauge"][n] for n in ("H1", "H3")) > 0.01
    m_exact, m_late = exact["load_means"]["P1"][0], late["load_means"]["P1"][0]
    assert m_late["experiment"] == m_exact["experiment"]
    assert abs(m_late["simulation"] - m_exact["simulation"]) > 10.0  # Pa


def test_a_late_run_is_scored_late(tmp_path):
    r = vs.compare(fake_run(tmp_path, shift=0.1))
    for n in ("H1", "H2", "H3"):
        assert r["arrival"][n]["simulation"] - r["arrival"][n]["experiment"] == pytest.approx(0.1, abs=0.002)
    assert r["P1"]["arrival_simulation"] - r["P1"]["arrival_experiment"] == pytest.approx(0.1, abs=0.002)
    assert r["rms_over_depth"]["H4"] > 0.01
    # the draw-down diagnostic finds the delay of the whole record
    assert r["lag_H4"]["lag_s"] == pytest.approx(0.1, abs=0.001)
    assert r["lag_H4"]["rms_at_lag"] < 1e-3 < r["lag_H4"]["rms_unshifted"]


def test_the_lag_diagnostic_sees_early_runs_and_none(tmp_path):
    r = vs.compare(fake_run(tmp_path / "early", shift=-0.03))
    assert r["lag_H4"]["lag_s"] == pytest.approx(-0.03, abs=0.001)
    assert vs.compare(fake_run(tmp_path / "exact"))["lag_H4"]["lag_s"] == pytest.approx(0, abs=0.001)
    assert "draw-down" in vs.table(r)


def analog_run(tmp_path, shift=0.0, dt=0.001):
    """A run directory laid out as the 2D analog's (cases/spheric_test2_2d.toml) whose gauges hold
    the experiment delayed by ``shift``: surface gauges at H2, H3, a gauge halfway from the door
    (no experimental counterpart: a constant) and H4; wall sensors P1, P2, 3 mm above the bed."""
    te, exp = vs.experiment()
    t = np.arange(0.0, 0.5 + 1e-9, dt)
    g = tmp_path / "gauges"
    g.mkdir(parents=True)
    cols = [np.interp(t - shift, te, exp["H2"]), np.interp(t - shift, te, exp["H3"]),
            np.full_like(t, 0.3), np.interp(t - shift, te, exp["H4"])]
    _write(g / "surface.csv", ["time [s]"] + [f"z_surface [m] at x={x}" for x in
                                              (0.992, 1.488, 1.74, 2.638)], [t] + cols)
    low = 2.0 * np.interp(t - shift, te, exp["P1"])
    _write(g / "sensors.csv", ["time [s]"] + [f"p [Pa] at x=0.8245 z={z} +x" for z in
                                              (0.021, 0.061, 0.003)],
           [t, np.interp(t - shift, te, exp["P1"]), np.interp(t - shift, te, exp["P2"]), low])
    return tmp_path


def test_the_2d_analogs_gauges_are_named_by_where_they_stand(tmp_path):
    heights, pressures = vs.simulation(analog_run(tmp_path))
    assert sorted(heights) == ["H2", "H3", "H4"]  # not H1-H4 in the file's order
    assert sorted(pressures) == sorted(["P1", "P2", vs.LOW_SENSOR])
    r = vs.compare(tmp_path, t_end=0.5)
    assert "H1" not in r["arrival"] and sorted(r["rms_over_depth"]) == ["H2", "H4"]
    assert r["rms_over_depth"]["H4"] < 1e-3
    for n in ("H2", "H3"):
        assert abs(r["arrival"][n]["simulation"] - r["arrival"][n]["experiment"]) <= 0.001
    assert r["P1"]["peak_simulation"] == pytest.approx(r["P1"]["peak_experiment"], rel=0.01)
    assert r[vs.LOW_SENSOR]["peak_simulation"] == pytest.approx(2 * r["P1"]["peak_experiment"],
                                                              rel=0.01)
    assert r["lag_H4"]["lag_s"] == pytest.approx(0, abs=0.001)
    assert r["lag_H4"]["window"] == [0.2, 0.45]  # ends 0.05 s before the record does
    assert len(vs.plot(tmp_path, r)) == 2
    assert "H1" not in vs.table(r) and "arrival at H3" in vs.table(r)


def test_a_delayed_2d_analog_is_scored_late_from_its_own_record(tmp_path):
    r = vs.compare(analog_run(tmp_path, shift=0.03), t_end=0.5)
    assert r["lag_H4"]["lag_s"] == pytest.approx(0.03, abs=0.001)
    for n in ("H2", "H3"):
        a = r["arrival"][n]
        assert a["simulation"] - a["experiment"] == pytest.approx(0.03, abs=0.002)
        assert a["simulation_origin_from_H4"] == pytest.approx(a["experiment"], abs=0.002)


def test_gauges_in_another_order_are_still_the_experiments(tmp_path):
    """The surface gauges written right to left: each is found by its x, not by its column."""
    run = fake_run(tmp_path)
    path = run / "gauges" / "surface.csv"
    lines = path.read_text().splitlines()
    flipped = [",".join([row.split(",")[0]] + row.split(",")[1:][::-1]) for row in lines[1:]]
    path.write_text("\n".join([lines[0]] + flipped) + "\n")
    r = vs.compare(run)
    assert r["rms_over_depth"]["H4"] < 1e-3 and r["rms_over_depth"]["H2"] < 1e-3
    assert abs(r["arrival"]["H1"]["simulation"] - r["arrival"]["H1"]["experiment"]) <= 0.001


def test_the_command_compares_over_the_runs_own_record(tmp_path, capsys):
    vs.main([str(analog_run(tmp_path))])
    out = capsys.readouterr().out
    assert "arrival at H2" in out and "P1 peak" in out and "H1" not in out
    assert (tmp_path / "spheric.json").exists()


def test_the_analog_studys_row_reads_a_finished_run_without_running_it(tmp_path, monkeypatch):
    """benchmarks/spheric_analog_study.py: a variant whose run directory holds a finished run is
    not run again, and its table row carries the run's figures in the header's columns."""
    import json
    import subprocess
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    import spheric_analog_study as study

    run = analog_run(tmp_path / "base_18", shift=0.02)
    (run / "summary.json").write_text(json.dumps({"outcome": "done", "particles": 1460,
                                                  "wall_time": 2.0}))
    monkeypatch.setattr(subprocess, "run", lambda *a, **k: pytest.fail("ran a finished run"))
    assert study.run_variant("base", [], 18, tmp_path, 1) == run
    r = vs.compare(run, study.T_END)
    cells = [c.strip() for c in study.row("base", 18, r, json.loads(
        (run / "summary.json").read_text())).strip("|").split("|")]
    assert len(cells) == study.HEADER.splitlines()[0].count("|") - 1
    h3 = r["arrival"]["H3"]
    assert cells[4] == f"{h3['simulation']:.3f} / {h3['simulation_origin_from_H4']:.3f}"
    assert cells[7] == "20.0"  # the H4 lag in ms


def test_a_run_with_none_of_the_experiments_gauges_is_told_so(tmp_path, capsys):
    """Gauges elsewhere (another case's run): a clear error and exit 2, not an empty table."""
    g = tmp_path / "gauges"
    g.mkdir()
    t = np.arange(0.0, 0.5, 0.001)
    _write(g / "surface.csv", ["time [s]", "z_surface [m] at x=3.1"], [t, np.zeros_like(t)])
    _write(g / "sensors.csv", ["time [s]", "p [Pa] at x=2.0 z=0.5 +x"], [t, np.zeros_like(t)])
    assert vs.main([str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "no gauge stands where the experiment's do" in err and "x = 0.496" in err
    assert not (tmp_path / "spheric.json").exists()


def test_gauge_columns_carry_their_coordinates():
    from pysphysics.io.gauges import _coord_text, column_coordinate

    name = f"p [Pa] at {_coord_text((0.8245, 0.471, 0.021), 'xyz')} +x"
    assert [column_coordinate(name, a) for a in "xyz"] == [0.8245, 0.471, 0.021]
    assert np.isnan(column_coordinate("p [Pa] at P1", "x"))

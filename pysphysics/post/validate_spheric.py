"""SPHERIC Benchmark 2 (Kleefsman et al. 2005) against the MARIN experiment.

Reads the live gauges of a run of ``cases/spheric_test2.toml`` (water heights H1-H4 on vertical
lines, pressures P1-P8 on the box's faces: the wall pressure sensors of ``gauges/sensors.csv``,
or in older runs the point probes of ``probes.csv`` 0.02 m in front of the faces) and compares
them with the experiment (``pysphysics/data/spheric_test2_kleefsman2005_exp_0-3s.csv``, geometry
labels for H: see its header) over 0 <= t <= t_end:

- RMS difference of H4 (reservoir) and H2, as a fraction of the initial depth 0.55 m;
- first arrival of the water at H3, H2, H1 (first t with h > 0.01 m, the experiment's definition
  in ``shared/refdata/spheric_test2_summary.csv``);
- P1: first impact arrival (first t > 0.3 s with p > 1 kPa) and peak over 0.3 s < t < t_end, raw
  and after a 2 ms moving average (impact peaks are resolution- and sampling-sensitive);
- the time lag of the reservoir's draw-down at H4 (the shift of the simulated record that best
  matches the experiment over 0.2-0.6 s, before the water returns), which separates a delay of
  the whole flow from errors at the front; the arrivals are also given with the time origin taken
  from it (each simulated time minus the lag: the experiment's t = 0 put where the simulated
  release is, docs/spheric.md "The time origin").

``python -m pysphysics.post.validate_spheric RUNDIR`` prints the table and writes
``spheric.json``, ``spheric_heights.png`` and ``spheric_pressures.png`` into RUNDIR.
"""

from __future__ import annotations

import argparse
import json
import sys
from importlib import resources
from pathlib import Path

import numpy as np

from ..io.gauges import (PROBES_FILE, SENSORS_FILE, SURFACE_FILE, column_coordinate,
                         read_gauges)

DEPTH = 0.55  # m, initial water depth
ARRIVAL_HEIGHT = 0.01  # m
IMPACT_PRESSURE = 1000.0  # Pa
IMPACT_AFTER = 0.3  # s
SMOOTHING = 0.002  # s, moving-average window for the impact peak
LAG_WINDOW = (0.2, 0.6)  # s, H4 draw-down window of the lag diagnostic
LAG_MARGIN = 0.05  # s, kept between the lag window's end and the end of the comparison
H_NAMES = ("H1", "H2", "H3", "H4")
P_NAMES = tuple(f"P{k}" for k in range(1, 9))
LOW_SENSOR = "P1_low"  # not in the experiment: the front face 3 mm above the bed
#: the front face's sensors, and the windows after the impact over which their mean load is read
#: (the flow against the face settles from about 0.6 s; the return wave comes over the box at
#: about 1.5 s)
LOAD_SENSORS = ("P1", "P2", "P3", "P4")
LOAD_WINDOWS = ((0.6, 0.9), (0.9, 1.2))
_DATA = "spheric_test2_kleefsman2005_exp_0-3s.csv"


def experiment() -> tuple[np.ndarray, dict]:
    """Time (s) and the measured series by sensor name (P1..P8 in Pa, H1..H4 in m)."""
    text = resources.files("pysphysics").joinpath("data", _DATA).read_text(encoding="utf-8")
    lines = [ln for ln in text.splitlines() if ln and not ln.startswith("#")]
    header = lines[0].split(",")
    data = np.array([[float(v) for v in ln.split(",")] for ln in lines[1:]])
    cols = {}
    for k, name in enumerate(header[1:], 1):
        cols[name.split("_")[0]] = data[:, k]
    return data[:, 0], cols


#: where the experiment's gauges stand (shared/refdata/spheric_test2_geometry.csv): the wave
#: probes' x (m) and the pressure sensors' (x, z) (m), P1-P4 on the box's front face, P5-P8 on its
#: top; :data:`LOW_SENSOR` is the case's own, 3 mm above the bed on the front face
GAUGE_X = {"H1": 0.496, "H2": 0.992, "H3": 1.488, "H4": 2.638}
SENSOR_XZ = {"P1": (0.8245, 0.021), "P2": (0.8245, 0.061), "P3": (0.8245, 0.101),
             "P4": (0.8245, 0.141), "P5": (0.8035, 0.161), "P6": (0.7635, 0.161),
             "P7": (0.7235, 0.161), "P8": (0.6835, 0.161), LOW_SENSOR: (0.8245, 0.003)}
POSITION_TOL = 0.005  # m: a gauge within this of an experiment's gauge is that gauge


def _by_position(columns: dict, places: dict, axes: str) -> dict | None:
    """{experiment name: column} for the columns whose position (the ``axes`` of their names) is
    within :data:`POSITION_TOL` of a gauge of ``places``; None when a name carries no position."""
    found = {}
    for column, values in columns.items():
        at = np.array([column_coordinate(column, a) for a in axes])
        if not np.isfinite(at).all():
            return None
        for name, where in places.items():
            if np.all(np.abs(at - np.atleast_1d(where)) <= POSITION_TOL):
                found[name] = values
    return found


def simulation(run_dir) -> tuple[dict, dict]:
    """The run's gauge series: ({H1..H4: (t, h)}, {P1..P8: (t, p)}). Each gauge is named by where
    it stands (:data:`GAUGE_X`, :data:`SENSOR_XZ`): a case with fewer gauges, or others in
    another order (the 2D analog, ``cases/spheric_test2_2d.toml``: H2, H3, a gauge halfway from
    the door, H4; P1, P2 and the face 3 mm above the bed), gets only those it has, and gauges that
    stand nowhere in the experiment are left out. Point probes 0.02 m in front of the faces
    (``probes.csv`` of older runs) are P1..P8 in the case's order."""
    run_dir = Path(run_dir)
    s = read_gauges(run_dir / "gauges" / SURFACE_FILE)
    heights = _by_position(s.columns, GAUGE_X, "x")
    if heights is None:
        heights = dict(zip(H_NAMES, s.columns.values()))
    heights = {n: (s.time, heights[n]) for n in H_NAMES if n in heights}
    sensors = run_dir / "gauges" / SENSORS_FILE
    p = read_gauges(sensors if sensors.exists() else run_dir / "gauges" / PROBES_FILE)
    columns = {name: col for name, col in p.columns.items() if name.startswith("p ")}
    found = _by_position(columns, SENSOR_XZ, "xz") if sensors.exists() else None
    if found is None:
        pres = list(columns.values())
        found = dict(zip(P_NAMES, pres))
        if len(pres) > len(P_NAMES):  # the case's sensor 3 mm above the bed on the front face
            found[LOW_SENSOR] = pres[len(P_NAMES)]
    pressures = {n: (p.time, found[n]) for n in (*P_NAMES, LOW_SENSOR) if n in found}
    if not heights and not pressures:
        raise ValueError(f"{run_dir}: no gauge stands where the experiment's do (wave probes at "
                         f"x = {', '.join(f'{x:g}' for x in GAUGE_X.values())} m, sensors on the "
                         "box's faces): is it a run of cases/spheric_test2.toml?")
    return heights, pressures


def first_time(t, y, above: float, after: float = 0.0, below: bool = False) -> float:
    """First t >= after with y > above (or y < above when ``below``); NaN if never."""
    ok = (t >= after) & np.isfinite(y) & ((y < above) if below else (y > above))
    idx = np.flatnonzero(ok)
    return float(t[idx[0]]) if idx.size else float("nan")


def moving_average(t, y, window: float):
    """Centred moving average over ``window`` seconds on a (nearly) uniform record."""
    dt = float(np.median(np.diff(t)))
    n = max(1, int(round(window / dt)))
    if n == 1:
        return np.asarray(y, float)
    k = np.ones(n) / n
    return np.convolve(np.nan_to_num(y), k, mode="same")


def _rms_fraction(t_exp, y_exp, t_sim, y_sim, t_end):
    sel = (t_exp >= 0) & (t_exp <= t_end) & (t_exp <= t_sim[-1])
    ys = np.interp(t_exp[sel], t_sim, np.nan_to_num(y_sim))
    return float(np.sqrt(np.mean((ys - y_exp[sel]) ** 2)) / DEPTH)


def best_lag(t_exp, y_exp, t_sim, y_sim, window=LAG_WINDOW, max_lag: float = 0.1,
             step: float = 0.0005) -> dict:
    """The lag L (s) for which the simulated record y_sim(t + L) best matches y_exp(t) over
    ``window`` (least RMS, searched in ``step`` over |L| <= ``max_lag``; positive: the simulation is
    late), with the RMS at L and unshifted, as fractions of the depth."""
    t = t_exp[(t_exp >= window[0]) & (t_exp <= window[1])]
    ye = np.interp(t, t_exp, y_exp)
    lags = np.arange(-max_lag, max_lag + 0.5 * step, step)
    ys = np.nan_to_num(y_sim)
    rms = np.array([np.sqrt(np.mean((np.interp(t + lag, t_sim, ys) - ye) ** 2)) for lag in lags])
    k = int(np.argmin(rms))
    return {"lag_s": float(lags[k]), "rms_at_lag": float(rms[k] / DEPTH), "window": list(window),
            "rms_unshifted": float(np.sqrt(np.mean((np.interp(t, t_sim, ys) - ye) ** 2)) / DEPTH)}


def compare(run_dir, t_end: float = 2.0) -> dict:
    """The measured figures of the run against the experiment (see module docstring), for the
    gauges the run has (:func:`simulation`): the 3D case's H1-H4 and P1-P8, the 2D analog's H2,
    H3, H4, P1. The lag of the draw-down at H4 is fitted over 0.2 s to ``min(t_end - 0.05, 0.6)``
    s, when that reaches 0.4 s."""
    te, exp = experiment()
    heights, pressures = simulation(run_dir)
    out = {"t_end": t_end, "rms_over_depth": {}, "arrival": {}}
    for n in ("H4", "H2"):
        if n in heights:
            ts, ys = heights[n]
            out["rms_over_depth"][n] = _rms_fraction(te, exp[n], ts, ys, t_end)
    for n in ("H3", "H2", "H1"):
        if n in heights:
            ts, ys = heights[n]
            out["arrival"][n] = {"experiment": first_time(te, exp[n], ARRIVAL_HEIGHT),
                                 "simulation": first_time(ts, ys, ARRIVAL_HEIGHT)}
    # a lag up to LAG_MARGIN is then read from the run's own record, not from its last value
    lag_end = min(t_end - LAG_MARGIN, LAG_WINDOW[1])
    if "H4" in heights and lag_end >= 0.4:
        ts, ys = heights["H4"]
        out["lag_H4"] = best_lag(te, exp["H4"], ts, ys, window=(LAG_WINDOW[0], lag_end))
        lag = out["lag_H4"]["lag_s"]
        for fig in out["arrival"].values():
            fig["simulation_origin_from_H4"] = fig["simulation"] - lag
    if "P1" in pressures:
        ts, ps = pressures["P1"]
        win_s = (ts > IMPACT_AFTER) & (ts <= t_end)
        win_e = (te > IMPACT_AFTER) & (te <= t_end)
        smooth_s = moving_average(ts, ps, SMOOTHING)
        smooth_e = moving_average(te, exp["P1"], SMOOTHING)
        out["P1"] = {
            "arrival_experiment": first_time(te, exp["P1"], IMPACT_PRESSURE, IMPACT_AFTER),
            "arrival_simulation": first_time(ts, ps, IMPACT_PRESSURE, IMPACT_AFTER),
            "peak_experiment": float(np.nanmax(exp["P1"][win_e])),
            "peak_simulation": float(np.nanmax(ps[win_s])),
            "peak_experiment_2ms": float(np.nanmax(smooth_e[win_e])),
            "peak_simulation_2ms": float(np.nanmax(smooth_s[win_s])),
        }
        if "lag_H4" in out:
            out["P1"]["arrival_simulation_origin_from_H4"] = (out["P1"]["arrival_simulation"]
                                                              - out["lag_H4"]["lag_s"])
    # every wave probe, and the front face's mean loads after the impact: what a user reads
    # beside the goals' figures (docs/spheric.md, "The time step and the precision")
    out["rms_every_gauge"] = {n: _rms_fraction(te, exp[n], *heights[n], t_end)
                              for n in H_NAMES if n in heights}
    out["load_means"] = {}
    for n in LOAD_SENSORS:
        if n in pressures:
            ts, ps = pressures[n]
            out["load_means"][n] = [
                {"window": [a, b], "experiment": float(np.nanmean(exp[n][(te >= a) & (te < b)])),
                 "simulation": float(np.nanmean(ps[(ts >= a) & (ts < b)]))}
                for a, b in LOAD_WINDOWS if b <= t_end]
    if LOW_SENSOR in pressures:
        ts, ps = pressures[LOW_SENSOR]
        win = (ts > IMPACT_AFTER) & (ts <= t_end)
        out[LOW_SENSOR] = {"arrival_simulation": first_time(ts, ps, IMPACT_PRESSURE, IMPACT_AFTER),
                           "peak_simulation": float(np.nanmax(ps[win])),
                           "peak_simulation_2ms": float(np.nanmax(moving_average(ts, ps,
                                                                                 SMOOTHING)[win]))}
    return out


def plot(run_dir, result: dict, out_dir=None):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir = Path(out_dir or run_dir)
    te, exp = experiment()
    heights, pressures = simulation(run_dir)
    t_end = result["t_end"]
    made = []
    for names, series, unit, scale, fname in (
            ([n for n in H_NAMES if n in heights], heights, "h [m]", 1.0, "spheric_heights.png"),
            ([n for n in P_NAMES if n in pressures], pressures, "p [kPa]", 1e-3,
             "spheric_pressures.png")):
        if not names:
            continue
        rows = (len(names) + 1) // 2
        fig, axes = plt.subplots(rows, 2, figsize=(11, 1.2 + 1.9 * rows), sharex=True,
                                 squeeze=False)
        for ax, n in zip(axes.ravel(), names):
            sel = te <= t_end
            ax.plot(te[sel], exp[n][sel] * scale, color="k", lw=0.8, label="experiment (MARIN)")
            ts, ys = series[n]
            ax.plot(ts, ys * scale, color="C3", lw=0.9, label="pysphysics")
            ax.set_ylabel(f"{n}: {unit}")
            ax.set_xlim(0, t_end)
        axes[0, 0].legend(fontsize=8)
        for ax in axes[-1]:
            ax.set_xlabel("time [s]")
        fig.suptitle("SPHERIC Benchmark 2 (Kleefsman et al. 2005)", fontsize=10)
        fig.tight_layout()
        fig.savefig(out_dir / fname, dpi=110)
        plt.close(fig)
        made.append(out_dir / fname)
    return made


def table(result: dict) -> str:
    """The figures of :func:`compare` as lines of text, those the run has."""
    a, rms = result["arrival"], result["rms_over_depth"]
    rows = []
    if rms:
        rows.append("   ".join(f"RMS({n}) / 0.55 m = {v:.3f}" for n, v in rms.items())
                    + "   (limit 0.15)")

    def shifted(fig, t_exp):
        key = ("simulation_origin_from_H4" if "simulation_origin_from_H4" in fig
               else "arrival_simulation_origin_from_H4")
        if key not in fig:
            return ""
        return f"; origin from H4: {fig[key]:.3f} s ({fig[key] - t_exp:+.3f} s)"

    for n in ("H3", "H2", "H1"):
        if n in a:
            rows.append(f"arrival at {n}: {a[n]['simulation']:.3f} s, experiment "
                        f"{a[n]['experiment']:.3f} s (diff {a[n]['simulation'] - a[n]['experiment']:+.3f}"
                        " s, limit 0.05)" + shifted(a[n], a[n]["experiment"]))
    if "P1" in result:
        p1 = result["P1"]
        rows.append(f"P1 first impact: {p1['arrival_simulation']:.3f} s, experiment "
                    f"{p1['arrival_experiment']:.3f} s (limit 0.03)"
                    + shifted(p1, p1["arrival_experiment"]))
        rows.append(f"P1 peak: {p1['peak_simulation'] / 1e3:.2f} kPa raw, "
                    f"{p1['peak_simulation_2ms'] / 1e3:.2f} kPa 2 ms average; experiment "
                    f"{p1['peak_experiment'] / 1e3:.2f} / {p1['peak_experiment_2ms'] / 1e3:.2f} kPa "
                    "(limit 40 % of 11.24)")
    if LOW_SENSOR in result:
        low = result[LOW_SENSOR]
        rows.append(f"front face 3 mm above the bed (no experimental sensor): first impact "
                    f"{low['arrival_simulation']:.3f} s, peak {low['peak_simulation'] / 1e3:.2f} kPa "
                    f"raw, {low['peak_simulation_2ms'] / 1e3:.2f} kPa 2 ms average")
    every = result.get("rms_every_gauge", {})
    if every:
        rows.append("every wave probe: " + "   ".join(
            f"RMS({n}) / 0.55 m = {v:.3f}" for n, v in every.items()))
    for n, means in result.get("load_means", {}).items():
        if means:
            rows.append(f"{n} mean: " + "; ".join(
                f"{m['simulation'] / 1e3:.2f} kPa over {m['window'][0]:g}-{m['window'][1]:g} s "
                f"(experiment {m['experiment'] / 1e3:.2f})" for m in means))
    if "lag_H4" in result:
        lag = result["lag_H4"]
        rows.append(f"diagnostic: the H4 draw-down over {lag['window'][0]:g}-{lag['window'][1]:g} s"
                    f" is {lag['lag_s'] * 1e3:+.1f} ms late (RMS/0.55 m {lag['rms_unshifted']:.4f} "
                    f"unshifted, {lag['rms_at_lag']:.4f} shifted)")
    return "\n".join(rows)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run_dir")
    ap.add_argument("--t-end", type=float, default=None,
                    help="compare over 0..T_END s (default: the run's record, at most 2 s)")
    a = ap.parse_args(argv)
    try:
        heights, pressures = simulation(a.run_dir)
    except (OSError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    t_end = a.t_end
    if t_end is None:
        t_end = min(2.0, max(float(t[-1]) for t, _ in {**heights, **pressures}.values()))
    r = compare(a.run_dir, t_end)
    (Path(a.run_dir) / "spheric.json").write_text(json.dumps(r, indent=2) + "\n")
    plot(a.run_dir, r)
    print(table(r))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

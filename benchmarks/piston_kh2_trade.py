"""The piston at kh = 2: the height it makes against linear theory, over wall models and
resolutions, with the wall time of each run (docs/waves.md, "mDBC on the paddle").

    python benchmarks/piston_kh2_trade.py [--only NAME ...] [--threads 1] [--out runs/piston_kh2]

The validation flume of :func:`pysphysics.post.validate_waves.validation_overrides` (h = 0.2 m,
H = h/4, gauges from 3 h to 3 h + L/4) shortened to what the comparison needs: half a wavelength
from the last gauge to the damping zone and 2 waves measured per gauge, Verlet in float32 for
every run. Each variant is (wall model, particles per depth, physics: the wave cases' earlier
physics or their own now); a variant whose run directory
holds a result.json is not run again. The table (markdown) goes to stdout and ``OUT/trade.md``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

#: name -> (boundaries.model, particles per depth, physics): "earlier", what the wave cases had
#: when the first six were measured (``EARLIER_WAVE_PHYSICS``), or "case", the cases' own now
VARIANTS = {f"{model}_{n}": (model, n, "earlier") for n in (20, 30, 40)
            for model in ("dynamic", "mdbc")}
VARIANTS.update({f"case_{n}": ("dynamic", n, "case") for n in (20, 30, 40)})
DEPTH = 0.2  # m
FAST = ("time.integrator=verlet", "physics.precision=float32")


def run_variant(name, out_root, threads) -> dict:
    from pysphysics.post.validate_waves import EARLIER_WAVE_PHYSICS, run_validation

    model, n, physics = VARIANTS[name]
    physics = EARLIER_WAVE_PHYSICS if physics == "earlier" else ()
    out = Path(out_root) / name
    done = out / "waves_piston_kh2" / "result.json"
    if done.exists():
        return json.loads(done.read_text())
    return run_validation("piston", 2.0, out, threads, dx=DEPTH / n, depth_particles=n,
                          extra_overrides=physics + FAST + (f"boundaries.model={model}",),
                          gap=0.5,
                          measure_periods=2, height_particles=n // 4)


def table(results, names) -> str:
    rows = [("| physics | wall model | h / dx | H / dx | particles | steps | wall time | "
             "H / H_target | 2 a1 / H_target | heights at the 5 gauges (mm) |"),
            "|---|---|---|---|---|---|---|---|---|---|"]
    for name, r in zip(names, results):
        dx = r["dx"]
        heights = ", ".join(f"{1e3 * g['height']:.1f}" for g in r["gauges"])
        rows.append(
            f"| {VARIANTS[name][2]} | {r['boundary_model']} | {r['depth'] / dx:.0f} | "
            f"{r['target_height'] / dx:.0f} | "
            f"{r['particles']} | {r['steps']} | {r['wall_time_s'] / 60:.1f} min | "
            f"{r['height_ratio']:.3f} | {r['first_harmonic_ratio']:.3f} | "
            f"{heights} |")
    return "\n".join(rows)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="*", choices=sorted(VARIANTS))
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--out", default="runs/piston_kh2")
    a = ap.parse_args(argv)
    names = a.only or list(VARIANTS)
    results = [run_variant(name, a.out, a.threads) for name in names]
    text = table(results, names)
    Path(a.out).mkdir(parents=True, exist_ok=True)
    (Path(a.out) / "trade.md").write_text(text + "\n")
    print(text)


if __name__ == "__main__":
    main()

"""Domain decomposition on this machine: strong scaling from 1 to 2 MPI ranks, the exchanges'
share of the step, the halo against its model, and the model's communication per step for
1e7-1e8 particles on 64-1024 ranks.

    python benchmarks/mpi.py [--rounds 3] [--quick] [--no-3d] [--json FILE]

Strong scaling: the same case run serially (one process, 1 thread), under ``mpiexec -n 2``
(two processes, 1 thread each) and serially on 2 threads (what the same two cores give without
MPI), interleaved in rounds, each run a subprocess of ``pysphysics run``;
the rate is ``summary.json``'s particle-steps per second after the first step (so numba's start-up
is not in it). The ratio is taken per round, the median printed.

The exchanges' share: the 2-rank run's log line ``MPI: ... exchange share of the step per rank``
(migration, halo rebuild, refreshes: every second the wrapper spends outside the inner backend,
Python included), and the halo particles each rank holds at the end.

The halo model: a rank's halo is the particles within the halo width W of its cut,
``n_halo = W * A / dx**dim`` for a cross-section A of particles at the cut (the water and the wall
layers there), counted on the case's initial lattice; printed beside the count the run logged at
its start (``MPI: ... halos [...]``).

Communication per step (docs/performance.md, "MPI"): per rank and neighbour, a halo rebuild (the
whole state of each halo particle, ``STATE_BYTES``) every so many steps (as measured here) and
``refreshes`` + 1 refreshes of position, velocity and density (``(2 dim + 1) 8`` bytes each) per
step (1 + 1 with dynamic walls, 3 + 1 with mDBC), each a message of latency alpha, bytes at
bandwidth beta; the compute per step from the serial rate measured here, over the rank's own
particles and its halo (whose rows the pair loop skips: a halo particle costs what a particle's
step costs outside the pair loop, its sort, equation of state and updates, the share measured
here). The efficiency is the share of a rank's time that advances its own particles. Beside it, the halo of a recursive bisection
into blocks, which pysphysics does not do: where the slabs' halo outgrows the slab.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from divider_floor import cpu_model  # benchmarks/, the script's folder

from pysphysics.parallel.distributed import HALO_SKIN

CASES = {
    # name: (case file, dx, end time): runs of 15-30 s of stepping on one core
    "2D dam break": (ROOT / "cases" / "dambreak_2d.toml", 0.008, 0.12),
    "3D SPHERIC 2": (ROOT / "cases" / "spheric_test2.toml", 0.028, 0.06),
}
QUICK = {
    "2D dam break": (ROOT / "cases" / "dambreak_2d.toml", 0.02, 0.1),
    "3D SPHERIC 2": (ROOT / "cases" / "spheric_test2.toml", 0.04, 0.05),
}
#: bytes of one particle's whole state in a halo rebuild: pos, vel (3 + 3 float64), rho, mass
#: (float64), pid (int64), kind (1 byte), the motion id and reference (int64 + 3 float64), the
#: integrator's extras (up to 4 float64): about 16 words
STATE_BYTES = 16 * 8
#: a cluster's interconnect: 2 microseconds a message, 10 GB/s (100 Gb/s InfiniBand HDR-class)
ALPHA_S = 2e-6
BETA_BYTES_S = 10e9


def mpiexec() -> str:
    found = shutil.which("mpiexec", path=str(Path(sys.executable).parent)) or shutil.which("mpiexec")
    if found is None:
        sys.exit("mpiexec not found: pip install '.[mpi]'")
    return found


def run(case, dx, end, out: Path, ranks: int, threads: int = 1) -> dict:
    cmd = [sys.executable, "-m", "pysphysics.cli", "run", str(case), "--set",
           f"resolution.dx={dx}", "--end-time", str(end), "--out", str(out), "--overwrite",
           "--threads", str(threads)]
    if ranks > 1:
        cmd = [mpiexec(), "-n", str(ranks), *cmd]
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PMI_", "OMPI_"))}
    done = subprocess.run(cmd, capture_output=True, text=True, env=env, check=False)
    if done.returncode != 0:
        sys.exit(f"{' '.join(cmd)} failed:\n{done.stderr[-2000:]}")
    summary = json.loads((out / "summary.json").read_text())
    log = (out / "run.log").read_text()
    t = summary["timings"]
    result = {"rate": summary["particle_steps_per_second"], "particles": summary["particles"],
              "steps": summary["steps"], "wall_s": summary["wall_time"],
              "outside_pair_loop": 1.0 - t["pair_loop"] / t["step"] if t["step"] else 0.0}
    if ranks > 1:
        start = re.search(r"MPI: \d+ ranks.*halos \[([\d, ]+)\]", log)
        rebuilds = re.search(r"(\d+) halo rebuilds in (\d+) steps", log)
        result["steps_per_rebuild"] = int(rebuilds.group(2)) / max(1, int(rebuilds.group(1)))
        end_line = re.search(r"particles per rank now \[([\d, ]+)\], halos \[([\d, ]+)\]; "
                             r"share of the step per rank: halo rebuild and migration ([\d., %]+), "
                             r"halo refreshes ([\d., %]+)", log)
        result["halo_start"] = [int(v) for v in start.group(1).split(",")]
        result["owned_end"] = [int(v) for v in end_line.group(1).split(",")]
        result["halo_end"] = [int(v) for v in end_line.group(2).split(",")]
        result["rebuild_share_pct"] = [float(v) for v in re.findall(r"[\d.]+", end_line.group(3))]
        result["refresh_share_pct"] = [float(v) for v in re.findall(r"[\d.]+", end_line.group(4))]
    return result


def halo_model(case, dx) -> dict:
    """The halo of each side of the first cut, from the case's initial lattice: the particles
    within W of the cut (the model's cross-section A times W over dx^dim, counted)."""
    import numpy as np

    from pysphysics.assemble import build
    from pysphysics.io.casefile import load_case
    from pysphysics.parallel.decomposition import Slabs, cut_axis, histogram
    from pysphysics.parallel.distributed import halo_width

    setup = build(load_case(case, [f"resolution.dx={dx}"]))
    sim, p = setup.simulation, setup.particles
    lower = sim.cells.origin
    upper = lower + sim.cells.ncell * sim.cells.cell_size
    axis = cut_axis(lower, upper)
    slabs = Slabs.balanced(histogram(p.pos[axis, :p.n_fluid], lower[axis], upper[axis]), axis,
                           lower[axis], upper[axis], 2)
    cut, w = float(slabs.cuts[0]), halo_width(sim)[0]
    x = p.pos[axis]
    # the cross-section at the cut: the particles in one dx-thick sheet there
    sheet = int(np.count_nonzero(np.abs(x - cut) < 0.5 * dx))
    area = sheet * dx ** (p.dim - 1)
    return {"cut": cut, "W": w, "dim": p.dim, "cross_section": area,
            "model_per_side": w * area / dx ** p.dim,
            "counted": [int(np.count_nonzero((x >= cut) & (x < cut + w))),
                        int(np.count_nonzero((x < cut) & (x >= cut - w)))],
            "refreshes_per_step": 3 if setup.simulation.walls is not None else 1}


def cluster_model(rate_per_core: float, rebuild_every: float, halo_cost: float,
                  dim: int = 3) -> list[dict]:
    """Communication and compute per step for a 3D flume 50 L x 2 L x 1 L, cut in slabs along
    its length, h = 1.7 dx, W = (1 + skin) 2h (one support and the skin), one rank per core
    computing at ``rate_per_core`` particle-steps/s, a halo rebuild every ``rebuild_every``
    steps."""
    rows = []
    for n in (1e7, 1e8):
        dx = (50 * 2 * 1 / n) ** (1 / 3)  # L = 1
        w = (1 + HALO_SKIN) * 2 * 1.7 * dx
        for ranks in (64, 256, 1024):
            slab = 50.0 / ranks
            per_rank = n / ranks
            # cross-section 2 L x 1 L; the end slabs have one neighbour: 2 (P - 1) / P sides
            halo_side = (ranks - 1) / ranks * w * 2 * 1 / dx ** 3
            ok = slab >= w
            for refreshes in (1, 3):
                # refreshes per step; the sort's refresh when there is no rebuild, the rebuild
                # (whole state, both sides, the allgather and the migration's alltoall) else
                per_step = (refreshes + 1 - 1 / rebuild_every) * (2 * dim + 1) * 8 \
                    + STATE_BYTES / rebuild_every
                bytes_step = 2 * halo_side * per_step
                messages = 2 * (refreshes + 1) + 3 / rebuild_every * math.log2(ranks)
                t_comm = messages * ALPHA_S + bytes_step / BETA_BYTES_S
                t_comp = (per_rank + halo_cost * 2 * halo_side) / rate_per_core
                rows.append({"N": n, "ranks": ranks, "dx": dx, "slab_m": slab, "slab_ok": ok,
                             "bisection_halo": bisection_halo(ranks, w, dx),
                             "per_rank": per_rank, "halo_per_rank": 2 * halo_side,
                             "halo_fraction": 2 * halo_side / per_rank, "refreshes": refreshes,
                             "MB_per_step": bytes_step / 1e6, "t_comm_ms": 1e3 * t_comm,
                             "t_comp_ms": 1e3 * t_comp, "comm_share": t_comm / (t_comm + t_comp),
                             # the share of a rank's time that advances its own particles
                             "efficiency": per_rank / rate_per_core / (t_comm + t_comp)})
    return rows


def bisection_halo(ranks: int, w: float, dx: float, extent=(50.0, 2.0, 1.0)) -> float:
    """The halo of one block of a recursive bisection (model only: pysphysics cuts slabs): the
    longest side halved until there are ``ranks`` blocks, ``w`` deep on every face that has a
    neighbour (averaged over the blocks)."""
    block = list(extent)
    for _ in range(round(math.log2(ranks))):
        k = block.index(max(block))
        block[k] /= 2
    areas = (block[1] * block[2], block[0] * block[2], block[0] * block[1])
    # m blocks along an axis have 2 (m - 1) inner faces between them: 2 (m - 1) / m a block
    faces = 0.0
    for axis in range(3):
        m = round(extent[axis] / block[axis])
        faces += 2 * (m - 1) / m * areas[axis]
    return w * faces / dx ** 3


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="small cases (a check of the script)")
    ap.add_argument("--no-3d", action="store_true")
    ap.add_argument("--json", help="write the results here too")
    args = ap.parse_args()
    cases = QUICK if args.quick else CASES
    if args.no_3d:
        cases = {k: v for k, v in cases.items() if not k.startswith("3D")}
    print(f"CPU: {cpu_model()}, {os.cpu_count()} cores")
    print(f"load average before: {os.getloadavg()}")
    results = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name, (case, dx, end) in cases.items():
            rounds = []
            for r in range(args.rounds):
                one = run(case, dx, end, Path(tmp) / f"serial{r}", 1)
                two = run(case, dx, end, Path(tmp) / f"ranks{r}", 2)
                threads = run(case, dx, end, Path(tmp) / f"threads{r}", 1, threads=2)
                rounds.append((one, two, threads))
            ratios = [b["rate"] / a["rate"] for a, b, _ in rounds]
            thread_ratios = [c["rate"] / a["rate"] for a, _, c in rounds]
            model = halo_model(case, dx)
            results[name] = {"dx": dx, "end_time": end, "rounds": rounds, "ratios": ratios,
                             "median_ratio": statistics.median(ratios),
                             "thread_ratios": thread_ratios, "halo_model": model}
            last = rounds[-1][1]
            print(f"\n{name}: {rounds[0][0]['particles']} particles, dx = {dx} m, "
                  f"{rounds[0][0]['steps']} steps to t = {end} s")
            for k, (a, b, c) in enumerate(rounds):
                print(f"  round {k + 1}: 1 rank {a['rate'] / 1e6:.3f} M particle-steps/s, "
                      f"2 ranks {b['rate'] / 1e6:.3f} M  -> {b['rate'] / a['rate']:.2f}x; "
                      f"1 rank on 2 threads {c['rate'] / 1e6:.3f} M -> {c['rate'] / a['rate']:.2f}x")
            print(f"  median 2 ranks / 1 rank: {statistics.median(ratios):.2f}x; 2 threads / 1 "
                  f"thread: {statistics.median(thread_ratios):.2f}x")
            print(f"  share of the step per rank (last round): halo rebuild and migration "
                  f"{last['rebuild_share_pct']} %, halo refreshes {last['refresh_share_pct']} %; "
                  f"halos at the end {last['halo_end']}, particles per rank {last['owned_end']}")
            print(f"  halo at the start: logged {last['halo_start']} (rank 0, rank 1); counted on "
                  f"the lattice {model['counted']}; model W A / dx^{model['dim']} = "
                  f"{model['model_per_side']:.0f} per side (W = {model['W']:.4g} m, cut at "
                  f"x = {model['cut']:.4g} m)")
    print(f"load average after: {os.getloadavg()}")
    three = results.get("3D SPHERIC 2")
    rate = three["rounds"][-1][0]["rate"] if three else 1e6
    every = (three or results[next(iter(results))])["rounds"][-1][1]["steps_per_rebuild"]
    outside = (three or results[next(iter(results))])["rounds"][-1][0]["outside_pair_loop"]
    print(f"\nModel, 3D flume 50 x 2 x 1, slabs, {rate / 1e6:.2f} M particle-steps/s per rank "
          f"(the 3D serial rate measured above), a halo rebuild every {every:.0f} steps (measured "
          f"above), alpha = {ALPHA_S * 1e6:.0f} us, beta = {BETA_BYTES_S / 1e9:.0f} GB/s:")
    print(f"A halo particle costs {outside:.2f} of an owned one: the share of the serial step "
          "outside the pair loop, measured above (the loop skips the halos' rows)")
    print("| particles | ranks | slab / halo | particles per rank | halo per rank | refreshes | "
          "MB per step | comm ms | compute ms | comm share | efficiency | bisection's halo |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for row in cluster_model(rate, every, outside):
        print(f"| {row['N']:.0e} | {row['ranks']} | {row['slab_m'] / ((1 + HALO_SKIN) * 2 * 1.7 * row['dx']):.1f}"
              f"{'' if row['slab_ok'] else ' (too thin)'} | {row['per_rank']:.3g} | "
              f"{row['halo_per_rank']:.3g} ({100 * row['halo_fraction']:.0f} %) | "
              f"{row['refreshes']} | {row['MB_per_step']:.2f} | {row['t_comm_ms']:.2f} | "
              f"{row['t_comp_ms']:.1f} | {100 * row['comm_share']:.1f} % | "
              f"{100 * row['efficiency']:.0f} % | {row['bisection_halo']:.3g} "
              f"({100 * row['bisection_halo'] / row['per_rank']:.0f} %) |")
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=1, default=float))


if __name__ == "__main__":
    main()

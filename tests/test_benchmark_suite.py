"""benchmarks/suite.py in --quick mode: the CSVs it writes hold what the performance issue asks
for (counted neighbour evaluations, the step split, memory per particle, the term variants), and
it writes nowhere but where it is told. No timing is asserted: the machine may be loaded."""

import csv
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
SUITE = REPO / "benchmarks" / "suite.py"
sys.path.insert(0, str(SUITE.parent))

import suite  # noqa: E402


def repo_files():
    """Files of the repository outside the numba/pytest/hypothesis caches and the run folders (the
    other test worker and other jobs write there), plus whatever is in runs/benchmarks (the
    suite's default output folder)."""
    skip = {"__pycache__", ".pytest_cache", ".hypothesis", "runs"}
    files = {p for p in REPO.rglob("*")
             if p.is_file() and not skip & set(p.relative_to(REPO).parts)}
    bench = REPO / "runs" / "benchmarks"
    if bench.is_dir():
        files |= {(p, p.stat().st_mtime_ns) for p in bench.rglob("*")}
    return files


def read(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("suite")
    before = repo_files()
    res = subprocess.run([sys.executable, str(SUITE), "--quick", "--csv", str(out / "suite.csv")],
                         cwd=out, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    assert repo_files() == before, "the suite wrote into the repository"
    return out, res.stdout


def test_table_rows_and_columns(quick):
    out, stdout = quick
    rows = read(out / "suite.csv")
    assert rows and set(suite.COLUMNS) <= set(rows[0])
    assert {(r["case"], r["precision"], r["threads"]) for r in rows} == {
        ("dambreak_2d", "float64", "1"), ("dambreak_3d", "float64", "1")}
    assert len(rows) == 3  # 2D ~2k and ~8k, 3D ~11k
    for word in ("p-steps/s", "load average", "threading layer", "memory", "term"):
        assert word in stdout


def test_counted_neighbours_are_plausible(quick):
    for r in read(quick[0] / "suite.csv"):
        n, nf, pairs = int(r["n"]), int(r["n_fluid"]), int(r["pairs"])
        assert 0 < nf < n and pairs > 0
        assert float(r["neighbour_evals_per_s"]) > 0
        assert float(r["evals_per_thread_s"]) == pytest.approx(float(r["neighbour_evals_per_s"]))
        assert int(r["evaluations_per_step"]) == 2  # symplectic
        per_fluid = float(r["neighbours_per_fluid_particle"])
        # h = 1.7 dx, support 2h: a full 2D disc holds ~36 lattice neighbours, a 3D ball ~160;
        # the free surface and the walls' edges hold fewer.
        if r["dim"] == "2":
            assert 20 < per_fluid < 40
        else:
            assert 80 < per_fluid < 175
        assert 0 < float(r["neighbours_per_particle"]) < per_fluid  # walls gather fluid only


def test_step_split_and_output(quick):
    for r in read(quick[0] / "suite.csv"):
        parts = [float(r[k]) for k in ("sort_pct", "rates_pct", "boundaries_pct", "rest_pct")]
        assert all(p >= 0 for p in parts) and sum(parts) == pytest.approx(100.0)
        assert 0 < float(r["pair_loop_pct"]) <= float(r["rates_pct"])
        assert float(r["boundaries_pct"]) == 0.0  # dam breaks: no moving walls, no damping
        assert float(r["vtu_ms"]) > 0 and float(r["step_ms"]) > 0
        assert float(r["particle_steps_per_s"]) * float(r["ns_per_particle_step"]) == \
            pytest.approx(1e9)
    # the CSV holds the costs normalised by the smallest N of each case, precision and thread
    # count (the arithmetic: test_flatness_is_relative_to_the_smallest_size; a larger N may well
    # be cheaper per particle-step, so no bound on the others)
    smallest = {}
    for r in sorted(read(quick[0] / "suite.csv"), key=lambda r: int(r["n"])):
        smallest.setdefault((r["case"], r["precision"], r["threads"]), r)
    for r in smallest.values():
        assert float(r["cost_vs_smallest"]) == pytest.approx(1.0)
        assert float(r["eval_cost_vs_smallest"]) == pytest.approx(1.0)


def test_memory_per_particle(quick):
    for r in read(quick[0] / "suite.csv"):
        dim = int(r["dim"])
        state = (2 * dim + 1) * 8  # pos, vel and rho alone, float64
        per = float(r["bytes_per_particle"])
        assert per > state
        parts = sum(float(r[f"bytes_{k}"]) for k in ("particles", "simulation", "cells",
                                                       "scheme", "integrator"))
        assert parts / int(r["n"]) == pytest.approx(per)
        assert float(r["bytes_particles"]) / int(r["n"]) >= state
        # measured, and no leak of the size of the state per step: the peak resident set grows by
        # build transients (the previous stop reported ~6 400 B/particle at 30k in 3D), far below
        # this
        rss = float(r["rss_bytes_per_particle"])
        assert np.isfinite(rss) and rss < 100_000, rss


def test_term_variants(quick):
    rows = read(quick[0] / "suite_terms.csv")
    names = [v for v, _ in suite.term_variants(int(rows[0]["steps"])) if v in suite.QUICK_TERMS]
    assert [r["variant"] for r in rows] == names
    assert float(rows[0]["ratio_vs_baseline"]) == 1.0
    assert all(float(r["particle_steps_per_s"]) > 0 for r in rows)
    evals = {r["variant"]: int(r["evaluations_per_step"]) for r in rows}
    assert evals["time.integrator=verlet"] == evals["time.integrator=leapfrog"] == 1 and evals["baseline (default case)"] == 2
    assert not (quick[0] / "suite_startup.csv").exists()  # --quick skips the cold start


def test_arrays_are_counted_once():
    a = np.zeros((2, 100))

    class Holder:
        def __init__(self):
            self.a, self.view, self.more = a, a[0], {"b": np.zeros(10, np.float32)}
            self.snapshot = (0.0, 1, {"c": np.zeros(5)})
            self.scalar = 3.0

    seen = {}
    suite.add_arrays(Holder(), seen)
    assert sum(seen.values()) == a.nbytes + 40 + 40


def test_flatness_is_relative_to_the_smallest_size():
    rows = [dict(case="c", precision="p", threads=1, n=n, ns_per_particle_step=ns,
                 neighbour_evals_per_s=ev)
            for n, ns, ev in ((400, 300.0, 2e7), (100, 200.0, 4e7), (200, 250.0, 5e7))]
    suite.add_flatness(rows)
    assert [r["cost_vs_smallest"] for r in rows] == [1.5, 1.0, 1.25]
    assert [r["eval_cost_vs_smallest"] for r in rows] == [2.0, 1.0, 0.8]


def test_divider_floor_reports_every_body_in_both_precisions():
    """benchmarks/divider_floor.py runs and gives a positive time for each loop body; the sums it
    times are the ones it names (checked against numpy), so the figures are of the work stated."""
    import divider_floor

    rows = divider_floor.main(["--n", "64", "--repeat", "3"])
    assert [name for name, _ in rows] == ["float64", "float32"]
    for _, per in rows:
        assert set(per) == set(divider_floor.BODIES) and all(v > 0 for v in per.values())
    a = np.linspace(0.5, 4.0, 64)
    b = np.linspace(1.9, 2.1, 64)
    assert divider_floor._sqrt_div_sum(a, b) == pytest.approx(np.sqrt(a).sum() + (1 / (a * b)).sum())
    assert divider_floor._fma_sum(a, b) == pytest.approx(((a * b + a) * b).sum())


def test_thread_ceiling_bodies_sum_what_they_say_on_any_thread_count():
    """benchmarks/thread_ceiling.py: each thread's share of the sums adds up to the whole, on 1
    and 2 threads, and a round's ratio is a positive number."""
    import thread_ceiling

    a = np.linspace(0.1, 1.0, 37)
    want = sum((np.sqrt(a + r) / (a + r + 1.0)).sum() for r in range(3))
    want_fma = sum(((a * (1.0 + 1e-9 * r) + a) * (1.0 + 1e-9 * r)).sum() for r in range(3))
    for threads in (1, 2):
        assert thread_ceiling._sqrt_div(a, threads, 3) == pytest.approx(want, rel=1e-12)
        assert thread_ceiling._fma(a, threads, 3) == pytest.approx(want_fma, rel=1e-12)
    r = thread_ceiling.ratios(thread_ceiling._fma, 1, rounds=2, repeat=2, n=64)
    assert len(r) == 2 and all(x > 0 for x in r)


def test_in_process_ab_exports_a_baseline_package_of_its_own(tmp_path):
    """benchmarks/ab_in_process.py: the baseline revision's solver imports as a package of its own
    (its modules from the export, not the tree's), and the rates' comparison tells identical from
    different arrays."""
    import importlib

    import ab_in_process

    if subprocess.run(["git", "-C", str(SUITE.parents[1]), "rev-parse", "HEAD"],
                      capture_output=True).returncode:
        pytest.skip("not a git checkout")
    ab_in_process.export_baseline("HEAD", tmp_path)
    sys.path.insert(0, str(tmp_path))
    try:
        scheme = importlib.import_module(f"{ab_in_process.BASELINE_NAME}.scheme")
        assert Path(scheme.__file__).is_relative_to(tmp_path)
        assert Path(sys.modules[f"{ab_in_process.BASELINE_NAME}.jit"].__file__).is_relative_to(tmp_path)
    finally:
        sys.path.remove(str(tmp_path))
        for name in [m for m in sys.modules if m.split(".")[0] == ab_in_process.BASELINE_NAME]:
            del sys.modules[name]
    a = {"acc": np.array([1.0, -2.0])}
    assert ab_in_process.difference(a, {"acc": a["acc"].copy()}) == "bit-identical"
    assert "1.0e-01" in ab_in_process.difference(a, {"acc": np.array([1.0, -1.8])})


class _FakeSimulation:
    """What race_to_time.race reads of a simulation: time, step_count and advance(until), with a
    fixed step."""

    def __init__(self, dt):
        self.time, self.step_count, self.dt = 0.0, 0, dt

    def advance(self, until):
        self.time = min(until, self.time + self.dt)
        self.step_count += 1


def test_race_to_time_takes_turns_to_the_end_and_splits_the_wall_time_into_fifths():
    """benchmarks/race_to_time.py: both sides reach t_end in alternating slices, the first slice
    (compilation) is kept apart, the steps after it are counted per side, and the fifths of the
    run add up to its slices' wall time."""
    import race_to_time

    sims = {"baseline": _FakeSimulation(0.003), "tree": _FakeSimulation(0.007)}
    out = race_to_time.race(sims, t_end=0.1, slice_s=0.02)
    assert all(abs(s.time - 0.1) < 1e-12 for s in sims.values())
    for side, sim in sims.items():
        r = out[side]
        assert [t for t, _ in r["slices"]] == pytest.approx([0.04, 0.06, 0.08, 0.1])
        assert r["steps"] == sim.step_count - r["steps1"] > 0
    assert out["baseline"]["steps"] > out["tree"]["steps"]  # the smaller step takes more of them
    parts = race_to_time.fifths([(0.02, 1.0), (0.04, 2.0), (0.1, 4.0)], 0.1)
    assert parts == [1.0, 2.0, 0.0, 0.0, 4.0] and sum(parts) == 7.0


def test_race_to_time_names_the_keys_where_two_case_files_differ(tmp_path):
    """--own-cases prints what the baseline's case file and the tree's set differently: a
    changed value, a key only one of them sets, and nothing for the keys they share."""
    import race_to_time

    old, new = tmp_path / "old.toml", tmp_path / "new.toml"
    old.write_text('[case]\nname = "a"\n[time]\ncfl = 0.2\nintegrator = "leapfrog"\n')
    new.write_text('[case]\nname = "a"\n[time]\ncfl = 0.3\nintegrator = "leapfrog"\n'
                   '[physics]\nprecision = "float32"\n')
    assert race_to_time.case_differences(old, new) == (
        "physics.precision (unset) -> float32, time.cfl 0.2 -> 0.3")
    assert race_to_time.case_differences(old, old) == ""


def test_the_mdbc_pass_ab_counts_the_ghosts_candidates_and_those_within_the_support(repo):
    """benchmarks/mdbc_pass_ab.py: the wet ghosts' candidates in the rows of cells hold every
    fluid particle within 2h of a ghost, as many as an O(N^2) count finds, among more."""
    import mdbc_pass_ab

    from pysphysics.assemble import build
    from pysphysics.io.casefile import load_case

    sim = build(load_case(repo / "cases" / "spheric_test2.toml",
                          ["resolution.dx=0.04", "physics.precision=float64"])).simulation
    sim.advance(sim.time + 1e-3)  # sorted cells, as the pass reads them
    p, walls = sim.particles, sim.walls
    nf = p.n_fluid
    wet, cand, inside = mdbc_pass_ab.candidates(p.pos, p.pid, walls.ghost, nf, sim.cells,
                                                walls.h)
    ghosts = walls.ghost[:, p.pid[nf:]]
    ghosts = ghosts[:, np.isfinite(ghosts[0])]
    fluid = p.pos[:, :nf]
    near = 0
    for k in range(0, ghosts.shape[1], 512):  # |x_j - g|^2 < (2h)^2, 512 ghosts at a time
        g = ghosts[:, k:k + 512]
        d2 = (g * g).sum(0)[:, None] + (fluid * fluid).sum(0)[None, :] - 2.0 * g.T @ fluid
        near += int((d2 < 4.0 * walls.h**2).sum())
    assert inside == near > 0 and cand > inside and 0 < wet <= p.n - nf


def test_the_neighbour_list_prototype_lists_every_pair_within_its_radius_in_row_order():
    """benchmarks/neighbour_list_prototype.py: the CSR list of each fluid particle's candidates
    within a radius holds exactly the pairs an O(N^2) search finds, of the block it was built
    from, and tells when its array is too small."""
    import neighbour_list_prototype as proto
    from test_neighbours import random_set

    from pysphysics.neighbours import CellList

    ps = random_set(3, 120, 200, seed=7)
    h = 0.09
    cells = CellList(np.full(3, -0.2), np.full(3, 1.2), 2.0 * h)
    cells.sort(ps, fluid=True, boundary=True)
    nf, radius = ps.n_fluid, 2.2 * h
    for start, lo, hi in ((cells.fluid_start, 0, nf), (cells.boundary_start, nf, ps.n)):
        offsets = np.zeros(nf + 1, np.int64)
        neighbours = np.empty(nf * 200, np.int32)
        count = proto.build_list(ps.pos, nf, cells.cell, cells.ncell, cells.reach, start,
                                 radius**2, offsets, neighbours)
        assert count == offsets[nf] > 0
        for i in range(nf):
            listed = set(neighbours[offsets[i]:offsets[i + 1]].tolist())
            d2 = np.sum((ps.pos[:, lo:hi] - ps.pos[:, i:i + 1]) ** 2, axis=0)
            assert listed == set((lo + np.flatnonzero(d2 < radius**2)).tolist())
        assert proto.build_list(ps.pos, nf, cells.cell, cells.ncell, cells.reach, start,
                                radius**2, offsets, neighbours[:count - 1]) == -1


def test_vector_width_ab_asks_for_256_bits_on_top_of_the_hosts_features_and_divides_per_round():
    import vector_width_ab

    features = vector_width_ab.features_256()
    assert features.endswith(",+prefer-256-bit") and "+sse2" in features
    rounds = [{"native": {"1": 0.3, "2": 0.2}, "256": {"1": 0.2, "2": 0.25}},
              {"native": {"1": 0.1, "2": 0.1}, "256": {"1": 0.1, "2": 0.2}}]
    got = vector_width_ab.ratios(rounds, [1, 2])
    assert list(got) == [1, 2]
    assert got[1] == pytest.approx([1.5, 1.0]) and got[2] == pytest.approx([0.8, 0.5])


def test_neighbour_search_ab_times_each_side_per_step_and_races_every_search():
    import neighbour_search_ab

    from pysphysics.neighbour_lists import NEIGHBOUR_SEARCHES

    class Sim:
        steps = 0

        def advance(self, until):
            self.steps += 1

    sim = Sim()
    assert neighbour_search_ab.timed_steps(sim, 7) >= 0.0 and sim.steps == 7
    assert set(neighbour_search_ab.SIDES) == set(NEIGHBOUR_SEARCHES.names)

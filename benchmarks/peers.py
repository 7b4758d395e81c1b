"""pysphysics against PySPH 1.0b2 on the same machine in the same run: particle-steps per second,
in-support neighbours per particle and the ratio of neighbour evaluations per second, per round.

    python benchmarks/peers.py [--rounds 5] [--quick] [--large] [--no-3d] [--csv FILE]
                               [--precision float64 [float32]] [--threads 1 [2]]
                               [--rebuild] [--ours-worktree] [--target-s 18]

PySPH. Version 1.0b2 from the package index, installed once into its own virtual environment,
``runs/peers/pysph-venv`` (reused when present; ``--rebuild`` deletes and redoes it), with
``pip install --no-cache-dir pysph==1.0b2``: pip's build isolation fetches what the build needs
(Cython, numpy, compyle, cyarray, mako, pytools, Beaker, setuptools, wheel; ``pip freeze`` of the
result goes to ``runs/peers/pysph-freeze.txt``). The build's wall time is kept in
``runs/peers/pysph-build.json`` and printed with every table. PySPH compiles its extensions and,
at run time, the Cython module of each simulation's equations with Python's CFLAGS plus ``-O3``
and no ``-march``: gcc's default target, generic x86-64 (SSE2; no AVX2, no FMA contraction).
pysphysics' numba code is compiled for the host CPU (AVX2 and FMA here) with ``fastmath``. That is
part of what is compared: each code as it is built by default. The PySPH processes run with
``HOME=runs/peers/home`` so that its compiled-equation caches (``~/.pysph``, ``~/.compyle``) stay
under ``runs/peers`` and no user ``~/.compyle/config.py`` changes its flags; OpenMP is off (PySPH's
default; ``OMP_NUM_THREADS=1`` as well): one thread.

pysphysics. Run from a snapshot of ``pysphysics/`` at git ``HEAD`` (``git archive``) unpacked into
``runs/peers/ours-<commit>`` and put first on ``PYTHONPATH``, so that edits made to the working tree
while the benchmark runs cannot change the code being timed half-way (``--ours-worktree`` runs the
working tree instead); ``NUMBA_CACHE_DIR=runs/peers/numba-cache``. Threads: ``NUMBA_NUM_THREADS``
and ``pysphysics.jit.set_threads`` (1 by default; ``--threads 1 2`` adds a 2-thread row, which
gives our thread scaling: the per-core ratio is the 1-thread one).

Cases, at the same dx and h = 1.7 dx in both codes, Wendland C2 kernels of support 2h in both
(PySPH's ``WendlandQuintic``, ``radius_scale`` 2; our ``wendland_c2``):

* 2D dam break: PySPH's ``pysph.examples.dam_break_2d`` (WCSPH scheme) against our
  ``cases/dambreak_2d.toml``, dx = 0.011 m (about 21 000 particles in each; ``--large``: also
  dx = 0.0037 m, about 160 000).
* 3D: PySPH's ``pysph.examples.dam_break_3d`` (the SPHERIC Benchmark 2 tank, WCSPH) against our
  ``cases/spheric_test2.toml``, dx = 0.028 m (about 100 000 particles in each).

Both integrators evaluate the rates twice per step: PySPH's ``EPECIntegrator`` (evaluate, predict
a half step, evaluate, correct) and our ``time.integrator = "predictor_corrector"`` (SPHysics'
predictor-corrector, the same sequence; set with ``--set`` on both our cases: ``dambreak_2d``'s
default is the symplectic scheme, also two evaluations; ``spheric_test2``'s is the one-evaluation
leapfrog). Nothing else of our cases is changed: ``spheric_test2`` keeps its mDBC walls (an extra
wall pass per evaluation) and Fourtakas density diffusion, which PySPH's example does not have;
PySPH's WCSPH adds XSPH to the fluid's fluid-fluid loop and recomputes h each step in 2D
(``update_h``). Neither code lets a wall particle look at other walls: PySPH's solids take the
continuity equation from the fluid only, our walls gather from the fluid block only.

The patches to PySPH's examples: subclasses in driver scripts the harness writes to
``runs/peers/drivers/`` (PySPH's files are not changed, nor copied here):

* ``dam_break_2d``: (1) ``create_particles`` sets the fluid's and the walls' ``h`` and ``m`` from the
  module constants ``h = 1.3 * 0.03`` and ``m = 0.03**2 * 1000``, whatever ``--dx`` and ``--hdx``
  say (the scheme gets ``h0 = hdx * dx`` and the lattice is built at ``--dx``; with ``update_h`` h
  then follows the wrong mass). The driver sets the module's ``h`` to ``hdx * dx`` and ``m`` to
  ``dx**2 * rho0`` before calling the example's ``create_particles``. (2) The example integrates
  with ``PECIntegrator``, one rate evaluation per step (it reuses the accelerations of the previous
  corrector); the driver replaces the ``integrator_cls`` its ``configure_scheme`` passes by
  ``EPECIntegrator``. The harness checks both: h and m in PySPH's initial output file, the
  integrator's name in its log.
* ``dam_break_3d``: the example builds its walls with ``nboundary_layers = 1``: the lattice points
  at x <= 0, etc., of a lattice starting one dx outside, i.e. 2 layers, 0.03 m for a support of
  2h = 0.095 m. The driver sets the module's ``nboundary_layers`` to 3 (4 layers, 3 dx behind the
  inner face) before the example reads it, as many layers as our walls have at h = 1.7 dx (ours: 4,
  enough to cover 2h).

Method. Start-up (imports, compilation or cache loading, case build) is cancelled by running each
solver as two fresh processes per round, a short one and a long one, and taking
(steps_long - steps_short) / (wall_long - wall_short) from the processes' wall times as seen from
here. The long run is sized for ``--target-s`` seconds of stepping (default 18 s, within the
14-22 s below which the figure swung 2x between rounds on this machine) from a calibration run
made first, which also compiles (PySPH's generated module, our numba cache) and writes the initial
particles; the short run has a tenth of its steps. Each round runs PySPH short, ours short, PySPH
long, ours long, the first solver alternating from round to round, so load drift hits both alike.
Default 5 rounds. PySPH's steps are counted from its ``profile_info.csv`` (calls of
``Integrator.stage1``), ours reported by the process; both processes also report their own
in-process stepping time (PySPH's "Run took", ours around the step loop), printed as a check of the
start-up cancellation.

Neighbours. Counted the same way for both, by :func:`neighbour_counts` here (numpy cells of the
support radius, the candidates of the 3^dim cells tested with |r_ij| < 2h, j != i), on each code's
initial particles: PySPH's from the initial ``.npz`` output of the calibration run, ours dumped by
the calibration process after the case build. Two counts: all pairs, and the evaluated pairs
(a wall particle counts only its fluid neighbours, as both codes evaluate them). Neighbour
evaluations/s = particle-steps/s x evaluated neighbours per particle x 2 rate evaluations per step;
the ratio ours/PySPH is formed per round and the median of the rounds' ratios is reported (the
particle counts differ by a fraction of a per cent; neighbours per particle by more, because of
the different walls and fluid offsets).

Printed: the CPU (``lscpu`` model name, family/model, AVX2/AVX-512), the core count, the load
average before and after, each round's figures and the medians; ``--csv`` (default
``runs/peers/peers.csv``) gets one row per solver, case, variant and round. ``--quick`` is a smoke
run: one round of the 2D case at dx = 0.04 m, 2 s long runs (the PySPH build is still needed).
"""

from __future__ import annotations

import argparse
import csv
import itertools
import json
import os
import re
import shutil
import statistics
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
RUNS = REPO / "runs" / "peers"
PYSPH_VENV = RUNS / "pysph-venv"
PYSPH_HOME = RUNS / "home"
PYSPH_REQUIREMENT = "pysph==1.0b2"
BUILD_RECORD = RUNS / "pysph-build.json"
DEFAULT_CSV = RUNS / "peers.csv"

H_FACTOR = 1.7
OUR_INTEGRATOR = "predictor_corrector"
EVALUATIONS_PER_STEP = 2  # PySPH's EPECIntegrator and our predictor_corrector
PYSPH_INTEGRATOR = "EPECIntegrator"
PYSPH_RADIUS_SCALE = 2.0  # WendlandQuintic's support in units of h (both examples)
PYSPH_WALL_ARRAYS = ("boundary", "obstacle")
OUR_TAG = "PEERS-OURS "
SHORT_FRACTION = 0.1
CALIBRATION_STEPS = 20
LONG_WINDOW_S = (14.0, 22.0)

DRIVER_2D = '''"""PySPH's dam_break_2d with h and m from --dx/--hdx and the EPEC integrator
(written by benchmarks/peers.py; see its docstring)."""
from pysph.examples import dam_break_2d as example
from pysph.sph.integrator import EPECIntegrator


class DamBreak2DSameDx(example.DamBreak2D):
    def configure_scheme(self):
        configure_solver = self.scheme.configure_solver

        def with_epec(**kw):
            kw["integrator_cls"] = EPECIntegrator  # the example passes PECIntegrator
            return configure_solver(**kw)

        self.scheme.configure_solver = with_epec
        try:
            super().configure_scheme()
        finally:
            del self.scheme.configure_solver

    def create_particles(self):
        # the example's create_particles reads the module's h and m (set for dx = 0.03)
        example.h = self.h
        example.m = self.dx ** 2 * example.ro
        return super().create_particles()


if __name__ == "__main__":
    DamBreak2DSameDx(fname="dam_break_2d").run()
'''

DRIVER_3D = '''"""PySPH's dam_break_3d with 4 wall layers instead of 2
(written by benchmarks/peers.py; see its docstring)."""
from pysph.examples import dam_break_3d as example


class DamBreak3DWalls(example.DamBreak3D):
    def consume_user_options(self):
        example.nboundary_layers = 3  # the lattice's layers at x <= 0: 3 + 1
        super().consume_user_options()


if __name__ == "__main__":
    DamBreak3DWalls(fname="dam_break_3d").run()
'''

OUR_RUN = r"""
import json, os, sys, time
t_start = time.perf_counter()
cfg = json.loads(sys.argv[1])
import numpy as np
import pysphysics
from pysphysics.jit import set_threads
from pysphysics.io.casefile import load_case
from pysphysics.assemble import build
from pysphysics.kernels import support_radius
threads = set_threads(cfg["threads"])
setup = build(load_case(cfg["case"], cfg["overrides"]))
sim = setup.simulation
p = setup.particles
if cfg.get("dump"):
    np.savez(cfg["dump"], pos=p.pos.T, n_fluid=p.n_fluid, h=setup.derived["h"],
             support=support_radius(setup.case.physics.kernel) * setup.derived["h"])
t0 = time.perf_counter()
if cfg["steps"] > 0:
    sim.advance(1e9)  # the first step compiles, or loads the cached code
t1 = time.perf_counter()
for _ in range(cfg["steps"] - 1):
    sim.advance(1e9)
t2 = time.perf_counter()
print("PEERS-OURS " + json.dumps(dict(
    n=int(p.n), n_fluid=int(p.n_fluid), steps=int(sim.step_count), threads=int(threads),
    evaluations_per_step=int(sim.integrator.evaluations_per_step), stepping_s=t2 - t1,
    stepping_steps=max(int(sim.step_count) - 1, 0), first_step_s=t1 - t0,
    build_s=t0 - t_start, time=float(sim.time), module=os.path.dirname(pysphysics.__file__))))
"""


@dataclass(frozen=True)
class Case:
    key: str
    dim: int
    dx: float
    our_case: str
    pysph_example: str
    pysph_driver: str


CASE_2D = Case("dambreak_2d", 2, 0.011, "cases/dambreak_2d.toml", "dam_break_2d", DRIVER_2D)
CASE_2D_LARGE = Case("dambreak_2d_large", 2, 0.0037, "cases/dambreak_2d.toml", "dam_break_2d",
                     DRIVER_2D)
CASE_3D = Case("spheric_test2", 3, 0.0275, "cases/spheric_test2.toml", "dam_break_3d", DRIVER_3D)
CASE_QUICK = Case("dambreak_2d_quick", 2, 0.04, "cases/dambreak_2d.toml", "dam_break_2d",
                  DRIVER_2D)


@dataclass
class Timed:
    """One process: its steps and wall time as seen from here, and its in-process time of
    ``stepping_steps`` of the steps (PySPH: all, from its "Run took"; ours: all but the first,
    which loads the compiled code)."""
    steps: int
    wall_s: float
    stepping_s: float
    stepping_steps: int


@dataclass
class Variant:
    solver: str  # "pysph" or "pysphysics"
    precision: str = "float64"
    threads: int = 1

    @property
    def label(self):
        if self.solver == "pysph":
            return "PySPH 1.0b2, float64, 1 thread"
        return f"pysphysics, {self.precision}, {self.threads} thread{'s' if self.threads > 1 else ''}"


@dataclass
class Calibration:
    n: int
    seconds_per_step: float
    neighbours_all: float
    neighbours_evaluated: float
    long_steps: int = 0
    short_steps: int = 0
    extra: dict = field(default_factory=dict)


# --- pieces (tested in tests/test_peers.py) ----------------------------------------------------
def neighbour_counts(points, radius, is_fluid=None, chunk=20_000):
    """Per particle, the number of other particles j with |r_ij| < ``radius``. With ``is_fluid``
    (a boolean per particle), a non-fluid (wall) particle counts only fluid neighbours, as the pair
    loops of both codes evaluate them. ``points`` is (n, dim). Cells of side ``radius``; each
    particle tests the particles of its 3^dim neighbouring cells, ``chunk`` particles at a time."""
    pts = np.asarray(points, dtype=np.float64)
    n, dim = pts.shape
    counts = np.zeros(n, dtype=np.int64)
    if n == 0:
        return counts
    cell = np.floor((pts - pts.min(axis=0)) / radius).astype(np.int64)
    ncell = cell.max(axis=0) + 1
    key = np.ravel_multi_index(cell.T, ncell)
    order = np.argsort(key, kind="stable")
    sorted_key = key[order]
    r2 = radius * radius
    fluid = None if is_fluid is None else np.asarray(is_fluid, dtype=bool)
    for offset in itertools.product((-1, 0, 1), repeat=dim):
        other = cell + np.asarray(offset)
        inside = np.all((other >= 0) & (other < ncell), axis=1)
        idx = np.nonzero(inside)[0]
        for c0 in range(0, idx.size, chunk):
            i_part = idx[c0:c0 + chunk]
            okey = np.ravel_multi_index(other[i_part].T, ncell)
            lo = np.searchsorted(sorted_key, okey, side="left")
            hi = np.searchsorted(sorted_key, okey, side="right")
            length = hi - lo
            total = int(length.sum())
            if total == 0:
                continue
            i = np.repeat(i_part, length)
            first = np.repeat(lo - (np.cumsum(length) - length), length)
            j = order[first + np.arange(total)]
            d = pts[i] - pts[j]
            hit = (np.einsum("ij,ij->i", d, d) < r2) & (i != j)
            if fluid is not None:
                hit &= fluid[i] | fluid[j]
            counts += np.bincount(i[hit], minlength=n)
    return counts


def steps_per_second(short: Timed, long: Timed) -> float:
    """Start-up cancelled: the steps the long process made beyond the short one, over the extra
    wall time it took."""
    extra_steps = long.steps - short.steps
    extra_s = long.wall_s - short.wall_s
    if extra_steps <= 0 or extra_s <= 0:
        raise ValueError(f"the long run must take more steps and more time than the short one "
                         f"(steps {short.steps} -> {long.steps}, wall {short.wall_s:.2f} -> "
                         f"{long.wall_s:.2f} s)")
    return extra_steps / extra_s


def neighbour_evaluations_per_second(particle_steps_per_s, neighbours_per_particle,
                                     evaluations_per_step=EVALUATIONS_PER_STEP):
    return particle_steps_per_s * neighbours_per_particle * evaluations_per_step


def median_ratio(ours, theirs):
    """The median of the per-round ratios ours[k] / theirs[k] (not the ratio of the medians)."""
    if len(ours) != len(theirs) or not ours:
        raise ValueError("one figure per round for each solver")
    return statistics.median(a / b for a, b in zip(ours, theirs))


def parse_our_result(stdout: str) -> dict:
    """The JSON line the pysphysics process prints after its steps."""
    for line in stdout.splitlines():
        if line.startswith(OUR_TAG):
            return json.loads(line[len(OUR_TAG):])
    raise ValueError("no result line from the pysphysics process")


def parse_pysph_run_took(stdout: str) -> float:
    """PySPH's in-process solve time, its line ``Run took: 12.3 secs``."""
    m = re.search(r"^Run took:\s*([0-9.eE+-]+)\s*secs", stdout, re.MULTILINE)
    if m is None:
        raise ValueError("no 'Run took' line in PySPH's output")
    return float(m.group(1))


def parse_pysph_particle_counts(stdout: str) -> dict:
    """The block PySPH prints before it runs: ``No of particles:`` then ``  name: count`` lines
    and ``  Total: count``."""
    block = stdout.split("No of particles:", 1)
    if len(block) != 2:
        raise ValueError("no particle counts in PySPH's output")
    counts = {}
    for line in block[1].splitlines()[1:]:
        m = re.match(r"^\s+(\w+):\s+(\d+)\s*$", line)
        if m is None:
            break
        counts[m.group(1)] = int(m.group(2))
    if "Total" not in counts:
        raise ValueError("no total in PySPH's particle counts")
    return counts


def parse_pysph_steps(profile_csv: str) -> int:
    """Steps taken, from PySPH's ``profile_info.csv``: the calls of ``Integrator.stage1`` (once per
    step for its two-stage integrators)."""
    for row in csv.DictReader(profile_csv.splitlines()):
        if row["function"] == "Integrator.stage1":
            return int(row["calls"])
    raise ValueError("no Integrator.stage1 row in PySPH's profile")


def parse_pysph_integrator(log_text: str) -> str:
    """The integrator's class name, from PySPH's log line ``Using integrator:``, a line of dashes
    and ``  EPECIntegrator(fluid=..., ...)``."""
    m = re.search(r"Using integrator:[ \t]*\n(?:-+[ \t]*\n)?[ \t]*(\w+)\(", log_text)
    if m is None:
        raise ValueError("no integrator in PySPH's log")
    return m.group(1)


def read_pysph_particles(npz_path, dim: int):
    """Positions (n, dim), fluid flags and h of all arrays in a PySPH .npz output (format version
    2: a pickled dict ``particles`` of ``{name: {"arrays": {"x": ..., "h": ...}, ...}}``)."""
    with np.load(npz_path, allow_pickle=True) as data:
        if int(data["version"]) != 2:
            raise ValueError(f"PySPH output version {data['version']}, expected 2")
        arrays = data["particles"].item()
    pos, fluid, h, m = [], [], [], []
    for name, info in arrays.items():
        a = info["arrays"]
        pos.append(np.stack([a[c] for c in "xyz"[:dim]], axis=1))
        fluid.append(np.full(len(a["x"]), name not in PYSPH_WALL_ARRAYS))
        h.append(a["h"])
        m.append(a["m"])
    return (np.concatenate(pos), np.concatenate(fluid), np.concatenate(h), np.concatenate(m))


def parse_lscpu(text: str) -> dict:
    fields = {}
    for line in text.splitlines():
        if ":" in line:
            k, v = line.split(":", 1)
            fields[k.strip()] = v.strip()
    flags = set(fields.get("Flags", "").split())
    return {"model_name": fields.get("Model name", "?"), "family": fields.get("CPU family", "?"),
            "model": fields.get("Model", "?"), "cpus": fields.get("CPU(s)", "?"),
            "avx2": "avx2" in flags, "avx512f": "avx512f" in flags}


# --- the machine --------------------------------------------------------------------------------
def cpu_info() -> dict:
    try:
        text = subprocess.run(["lscpu"], capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        text = ""
    info = parse_lscpu(text)
    info["cores"] = os.cpu_count()
    return info


def load_average() -> str:
    return " ".join(f"{v:.2f}" for v in os.getloadavg())


# --- PySPH's side venv ----------------------------------------------------------------------------
def pysph_python() -> Path:
    return PYSPH_VENV / "bin" / "python"


def ensure_pysph(rebuild: bool) -> dict:
    """The side venv with PySPH 1.0b2, built once; returns the build record."""
    if rebuild and PYSPH_VENV.exists():
        shutil.rmtree(PYSPH_VENV)
    if pysph_python().exists() and BUILD_RECORD.exists() and not rebuild:
        record = json.loads(BUILD_RECORD.read_text())
        record["reused"] = True
        return record
    RUNS.mkdir(parents=True, exist_ok=True)
    log = RUNS / "pysph-build.log"
    print(f"building PySPH ({PYSPH_REQUIREMENT}) into {PYSPH_VENV} (log: {log}) ...", flush=True)
    load_before = load_average()
    t0 = time.perf_counter()
    with open(log, "w") as out:
        for cmd in ([sys.executable, "-m", "venv", "--clear", str(PYSPH_VENV)],
                    [str(pysph_python()), "-m", "pip", "install", "--no-cache-dir",
                     PYSPH_REQUIREMENT]):
            out.write("$ " + " ".join(cmd) + "\n")
            out.flush()
            res = subprocess.run(cmd, stdout=out, stderr=subprocess.STDOUT)
            if res.returncode != 0:
                tail = "".join(log.read_text().splitlines(keepends=True)[-40:])
                raise SystemExit(f"PySPH build failed ({' '.join(cmd)}: exit {res.returncode}); "
                                 f"last lines of {log}:\n{tail}")
    build_s = time.perf_counter() - t0
    freeze = subprocess.run([str(pysph_python()), "-m", "pip", "freeze"], capture_output=True,
                            text=True).stdout
    (RUNS / "pysph-freeze.txt").write_text(freeze)
    cflags = subprocess.run([str(pysph_python()), "-c",
                             "import sysconfig; print(sysconfig.get_config_var('CFLAGS'))"],
                            capture_output=True, text=True).stdout.strip()
    record = {"requirement": PYSPH_REQUIREMENT, "build_s": round(build_s, 1),
              "built": time.strftime("%Y-%m-%d %H:%M:%S"), "load_before": load_before,
              "load_after": load_average(),
              "cflags": cflags + " -O3", "packages": freeze.split()}
    BUILD_RECORD.write_text(json.dumps(record, indent=1))
    record["reused"] = False
    return record


def gcc_default_march() -> str:
    try:
        text = subprocess.run(["gcc", "-Q", "--help=target"], capture_output=True,
                              text=True).stdout
    except OSError:
        return "?"
    m = re.search(r"^\s*-march=\s+(\S+)", text, re.MULTILINE)
    return m.group(1) if m else "?"


# --- our snapshot -------------------------------------------------------------------------------
def our_source(worktree: bool) -> tuple[Path, str]:
    """The directory to put first on PYTHONPATH for our processes, and what it holds."""
    if worktree:
        dirty = subprocess.run(["git", "status", "--porcelain", "pysphysics"], cwd=REPO,
                               capture_output=True, text=True).stdout.strip()
        return REPO, "working tree" + (" (with uncommitted changes)" if dirty else "")
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=REPO, capture_output=True,
                            text=True, check=True).stdout.strip()
    dest = RUNS / f"ours-{commit}"
    if not (dest / "pysphysics" / "__init__.py").exists():
        dest.mkdir(parents=True, exist_ok=True)
        archive = subprocess.run(["git", "archive", "HEAD", "pysphysics"], cwd=REPO,
                                 capture_output=True, check=True).stdout
        subprocess.run(["tar", "-x", "-C", str(dest)], input=archive, check=True)
    return dest, f"git HEAD {commit}"


# --- running one process --------------------------------------------------------------------------
def run_pysph(case: Case, steps: int, out_dir: Path, output: bool) -> tuple[Timed, str]:
    drivers = RUNS / "drivers"
    drivers.mkdir(parents=True, exist_ok=True)
    driver = drivers / f"{case.pysph_example}_peers.py"
    if not driver.exists() or driver.read_text() != case.pysph_driver:
        driver.write_text(case.pysph_driver)
    if out_dir.exists():
        shutil.rmtree(out_dir)
    PYSPH_HOME.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ, HOME=str(PYSPH_HOME), OMP_NUM_THREADS="1")
    env.pop("PYTHONPATH", None)
    cmd = [str(pysph_python()), str(driver), "--dx", repr(case.dx), "--hdx", repr(H_FACTOR),
           "--max-steps", str(steps), "-d", str(out_dir)]
    if not output:
        cmd.append("--disable-output")
    t0 = time.perf_counter()
    res = subprocess.run(cmd, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if res.returncode != 0:
        raise RuntimeError(f"PySPH failed ({' '.join(cmd)}):\n{res.stdout[-3000:]}\n"
                           f"{res.stderr[-3000:]}")
    done = parse_pysph_steps((out_dir / "profile_info.csv").read_text())
    return Timed(done, wall, parse_pysph_run_took(res.stdout), done), res.stdout


def run_ours(case: Case, variant: Variant, steps: int, source: Path, dump: Path | None = None):
    cfg = {"case": str(REPO / case.our_case), "steps": steps, "threads": variant.threads,
           "dump": str(dump) if dump else None,
           "overrides": [f"resolution.dx={case.dx}", f"resolution.h_factor={H_FACTOR}",
                         f"time.integrator={OUR_INTEGRATOR}",
                         f"physics.precision={variant.precision}"]}
    env = dict(os.environ, NUMBA_NUM_THREADS=str(variant.threads),
               NUMBA_CACHE_DIR=str(RUNS / "numba-cache"),
               PYTHONPATH=os.pathsep.join([str(source)] + ([os.environ["PYTHONPATH"]]
                                                          if os.environ.get("PYTHONPATH") else [])))
    t0 = time.perf_counter()
    res = subprocess.run([sys.executable, "-c", OUR_RUN, json.dumps(cfg)], env=env, cwd=RUNS,
                         capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if res.returncode != 0:
        raise RuntimeError(f"pysphysics failed:\n{res.stdout[-3000:]}\n{res.stderr[-3000:]}")
    result = parse_our_result(res.stdout)
    return (Timed(result["steps"], wall, result["stepping_s"], result["stepping_steps"]),
            result)


# --- calibration: compile, initial particles, neighbours, run lengths ------------------------------
def calibrate_pysph(case: Case, steps: int) -> Calibration:
    out = RUNS / "out" / f"pysph_{case.key}_calibration"
    timed, stdout = run_pysph(case, steps, out, output=True)
    integrator = parse_pysph_integrator(next(out.glob("*.log")).read_text())
    if integrator != PYSPH_INTEGRATOR:
        raise RuntimeError(f"PySPH ran {integrator}, expected {PYSPH_INTEGRATOR}")
    first = sorted(out.glob("*_00000.npz"))
    if not first:
        raise RuntimeError(f"no initial output file in {out}")
    pos, fluid, h, m = read_pysph_particles(first[0], case.dim)
    if not (np.allclose(h, H_FACTOR * case.dx) and np.allclose(m, 1000.0 * case.dx ** case.dim)):
        raise RuntimeError(f"PySPH's initial h ({h.min()}..{h.max()}) or m ({m.min()}..{m.max()})"
                           f" is not h = {H_FACTOR} dx, m = rho0 dx^{case.dim}: the patch failed")
    counts = parse_pysph_particle_counts(stdout)
    if counts["Total"] != len(pos):
        raise RuntimeError(f"PySPH printed {counts['Total']} particles, its output holds {len(pos)}")
    radius = PYSPH_RADIUS_SCALE * float(h[0])
    return Calibration(
        n=len(pos), seconds_per_step=timed.stepping_s / max(timed.stepping_steps, 1),
        neighbours_all=float(neighbour_counts(pos, radius).mean()),
        neighbours_evaluated=float(neighbour_counts(pos, radius, fluid).mean()),
        extra={"n_fluid": int(fluid.sum()), "support": radius, "counts": counts})


def calibrate_ours(case: Case, variant: Variant, steps: int, source: Path) -> Calibration:
    dump = RUNS / "out" / f"ours_{case.key}_initial.npz"
    dump.parent.mkdir(parents=True, exist_ok=True)
    timed, result = run_ours(case, variant, steps, source, dump=dump)
    if result["evaluations_per_step"] != EVALUATIONS_PER_STEP:
        raise RuntimeError(f"our integrator evaluates {result['evaluations_per_step']} times a step")
    if result["threads"] != variant.threads:
        raise RuntimeError(f"asked for {variant.threads} threads, ran {result['threads']}")
    with np.load(dump) as d:
        pos, n_fluid, support = d["pos"], int(d["n_fluid"]), float(d["support"])
    fluid = np.arange(len(pos)) < n_fluid
    return Calibration(
        n=len(pos), seconds_per_step=timed.stepping_s / max(timed.stepping_steps, 1),
        neighbours_all=float(neighbour_counts(pos, support).mean()),
        neighbours_evaluated=float(neighbour_counts(pos, support, fluid).mean()),
        extra={"n_fluid": n_fluid, "support": support, "module": result["module"]})


def size_runs(cal: Calibration, target_s: float):
    cal.long_steps = max(10, round(target_s / cal.seconds_per_step))
    cal.short_steps = max(1, round(SHORT_FRACTION * cal.long_steps))


# --- the rounds -----------------------------------------------------------------------------------
def measure(cases, variants, rounds, target_s, source):
    rows = []
    for case in cases:
        print(f"\n== {case.key}: dx = {case.dx} m, h = {H_FACTOR} dx", flush=True)
        cals = {}
        # 20 steps each: both compile here (or load their caches), the step cost sizes the runs
        pysph_cal = calibrate_pysph(case, steps=CALIBRATION_STEPS)
        size_runs(pysph_cal, target_s)
        cals["pysph"] = pysph_cal
        for v in variants[1:]:
            cal = calibrate_ours(case, v, steps=CALIBRATION_STEPS, source=source)
            size_runs(cal, target_s)
            cals[v.label] = cal
        for v in variants:
            c = cals["pysph" if v.solver == "pysph" else v.label]
            print(f"   {v.label:34s} N = {c.n:7d} (fluid {c.extra['n_fluid']}), neighbours per "
                  f"particle {c.neighbours_evaluated:.2f} evaluated / {c.neighbours_all:.2f} all,"
                  f" {c.seconds_per_step * 1e3:.1f} ms/step -> runs of {c.short_steps} and "
                  f"{c.long_steps} steps", flush=True)
        for r in range(rounds):
            order = variants if r % 2 == 0 else variants[1:] + variants[:1]
            timed = {}
            for length in ("short", "long"):
                for v in order:
                    c = cals["pysph" if v.solver == "pysph" else v.label]
                    steps = c.short_steps if length == "short" else c.long_steps
                    if v.solver == "pysph":
                        t, _ = run_pysph(case, steps, RUNS / "out" / f"pysph_{case.key}_{length}",
                                         output=False)
                    else:
                        t, _ = run_ours(case, v, steps, source)
                    timed[(v.label, length)] = t
            base = None
            for v in variants:
                c = cals["pysph" if v.solver == "pysph" else v.label]
                short, long = timed[(v.label, "short")], timed[(v.label, "long")]
                sps = steps_per_second(short, long)
                pss = sps * c.n
                nes = neighbour_evaluations_per_second(pss, c.neighbours_evaluated)
                row = dict(case=case.key, dim=case.dim, dx=case.dx, round=r + 1,
                           solver=v.solver, precision=v.precision, threads=v.threads,
                           n=c.n, n_fluid=c.extra["n_fluid"], short_steps=short.steps,
                           long_steps=long.steps, short_wall_s=round(short.wall_s, 3),
                           long_wall_s=round(long.wall_s, 3),
                           long_stepping_s=round(long.stepping_s, 3),
                           in_process_particle_steps_per_s=round(
                               c.n * long.stepping_steps / long.stepping_s),
                           particle_steps_per_s=round(pss), neighbours_evaluated=round(
                               c.neighbours_evaluated, 3), neighbours_all=round(c.neighbours_all, 3),
                           evaluations_per_step=EVALUATIONS_PER_STEP,
                           neighbour_evals_per_s=round(nes),
                           ratio_vs_pysph="", load=load_average())
                if v.solver == "pysph":
                    base = nes
                else:
                    row["ratio_vs_pysph"] = round(nes / base, 4)
                if not LONG_WINDOW_S[0] <= long.stepping_s <= LONG_WINDOW_S[1]:
                    row["note"] = f"long run stepped {long.stepping_s:.1f} s"
                rows.append(row)
                print(f"   round {r + 1}: {v.label:34s} {pss:10.3e} particle-steps/s  "
                      f"{nes:10.3e} neighbour evals/s  (long run stepping {long.stepping_s:.1f} s)"
                      + (f"  ratio {row['ratio_vs_pysph']:.2f}" if row["ratio_vs_pysph"] else ""),
                      flush=True)
    return rows


def summary(rows, variants):
    """One line per case and variant: medians over the rounds, and the median of the ratios."""
    out = []
    for case in dict.fromkeys(r["case"] for r in rows):
        pysph = [r for r in rows if r["case"] == case and r["solver"] == "pysph"]
        for v in variants:
            mine = [r for r in rows if r["case"] == case and r["solver"] == v.solver
                    and r["precision"] == v.precision and r["threads"] == v.threads]
            line = dict(case=case, variant=v.label, n=mine[0]["n"],
                        neighbours=mine[0]["neighbours_evaluated"],
                        neighbours_all=mine[0]["neighbours_all"],
                        rounds=[r["particle_steps_per_s"] for r in mine],
                        median_particle_steps_per_s=statistics.median(
                            r["particle_steps_per_s"] for r in mine),
                        median_neighbour_evals_per_s=statistics.median(
                            r["neighbour_evals_per_s"] for r in mine))
            if v.solver != "pysph":
                line["ratios"] = [r["ratio_vs_pysph"] for r in mine]
                line["median_ratio"] = median_ratio([r["neighbour_evals_per_s"] for r in mine],
                                                    [r["neighbour_evals_per_s"] for r in pysph])
                one = [r for r in rows if r["case"] == case and r["solver"] == v.solver
                       and r["precision"] == v.precision and r["threads"] == 1]
                if v.threads > 1 and one:  # our thread scaling, round by round
                    line["median_vs_1_thread"] = median_ratio(
                        [r["particle_steps_per_s"] for r in mine],
                        [r["particle_steps_per_s"] for r in one])
            out.append(line)
    return out


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rounds", type=int, default=5)
    p.add_argument("--quick", action="store_true", help="smoke run: 1 round, small 2D, 2 s runs")
    p.add_argument("--large", action="store_true", help="also the 2D case at ~160k particles")
    p.add_argument("--no-3d", action="store_true", help="skip the 3D case")
    p.add_argument("--precision", nargs="+", default=["float64"], choices=["float64", "float32"],
                   help="our precisions (PySPH runs float64)")
    p.add_argument("--threads", nargs="+", type=int, default=[1],
                   help="our thread counts (PySPH runs 1); the per-core ratio is the 1-thread one")
    p.add_argument("--target-s", type=float, default=18.0, help="stepping time of a long run")
    p.add_argument("--csv", type=Path, default=DEFAULT_CSV)
    p.add_argument("--rebuild", action="store_true", help="rebuild PySPH's side venv")
    p.add_argument("--ours-worktree", action="store_true",
                   help="run pysphysics from the working tree instead of a snapshot of HEAD")
    args = p.parse_args(argv)

    cpu = cpu_info()
    load_before = load_average()
    build = ensure_pysph(args.rebuild)
    source, source_text = our_source(args.ours_worktree)
    if args.quick:
        cases, rounds, target_s = [CASE_QUICK], 1, 2.0
    else:
        cases = [CASE_2D] + ([CASE_2D_LARGE] if args.large else []) + ([] if args.no_3d
                                                                         else [CASE_3D])
        rounds, target_s = args.rounds, args.target_s
    variants = [Variant("pysph")] + [Variant("pysphysics", pr, th) for pr in args.precision
                                     for th in args.threads]
    print(f"CPU: {cpu['model_name']} (family {cpu['family']} model {cpu['model']}), "
          f"{cpu['cores']} cores, AVX2 {'yes' if cpu['avx2'] else 'no'}, AVX-512 "
          f"{'yes' if cpu['avx512f'] else 'no'}")
    print(f"load average before: {load_before}")
    print(f"PySPH: {build['requirement']} in {PYSPH_VENV} ({'reused; ' if build['reused'] else ''}"
          f"built in {build['build_s']:.0f} s on {build['built']}), CFLAGS {build['cflags']}, "
          f"gcc default -march={gcc_default_march()}")
    print(f"pysphysics: {source_text}, integrator {OUR_INTEGRATOR}")
    rows = measure(cases, variants, rounds, target_s, source)
    load_after = load_average()

    print(f"\nmedians over {rounds} round(s); ratio = median of the rounds' ratios of neighbour "
          f"evaluations/s (ours / PySPH)")
    print(f"{'case':18s} {'solver':34s} {'N':>7s} {'nb/particle':>11s} {'particle-steps/s':>16s} "
          f"{'nb evals/s':>10s} {'ratio':>6s}  rounds (particle-steps/s; ratios)")
    for line in summary(rows, variants):
        ratio = f"{line['median_ratio']:6.2f}" if "median_ratio" in line else f"{'':6s}"
        per_round = " ".join(f"{v:.3g}" for v in line["rounds"])
        if "ratios" in line:
            per_round += "; " + " ".join(f"{v:.2f}" for v in line["ratios"])
        if "median_vs_1_thread" in line:
            per_round += f" (x{line['median_vs_1_thread']:.2f} our 1 thread)"
        print(f"{line['case']:18s} {line['variant']:34s} {line['n']:7d} {line['neighbours']:11.2f} "
              f"{line['median_particle_steps_per_s']:16.3e} "
              f"{line['median_neighbour_evals_per_s']:10.3e} {ratio}  {per_round}")
    print(f"load average before: {load_before}, after: {load_after}")

    args.csv.parent.mkdir(parents=True, exist_ok=True)
    columns = list(dict.fromkeys(k for r in rows for k in r))
    with open(args.csv, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=columns + ["load_before", "load_after", "cpu"])
        w.writeheader()
        for r in rows:
            w.writerow(dict(r, load_before=load_before, load_after=load_after,
                            cpu=f"{cpu['model_name']} family {cpu['family']} model {cpu['model']}"))
    print(f"CSV: {args.csv}")


if __name__ == "__main__":
    main()

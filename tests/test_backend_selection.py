"""Choosing the backend: the case key ``run.backend``, ``--backend`` on the command line, the
precision that follows the backend unless the case sets it, the refusals (exit 2, one message
naming the key or the option) when this machine cannot run the backend or a parallel run asks for
one it does not wrap, and a cpu run that imports no GPU package.

The test session runs in numba's CUDA simulator (``tests/conftest.py``), where the cuda backend's
``problem()`` is None; the refusals are tested in child processes that see numba-cuda missing (a
``sitecustomize`` that hides it from the import system) or no simulator and no driver
(``NUMBA_ENABLE_CUDASIM=0`` on this machine without a GPU).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from conftest import REPO
from pysphysics import assemble, cli
from pysphysics.backends import BACKENDS, default_precision
from pysphysics.backends.cpu import CpuBackend
from pysphysics.io import keys
from pysphysics.io.casefile import CaseError, Override, load_case, value_origin
from pysphysics.io.checkpoint import CheckpointError, check_same_case
from pysphysics.io.schema import find_key

CASE = REPO / "cases" / "dambreak_2d.toml"
SMALL = ["resolution.dx=0.05"]
#: a machine with an NVIDIA driver, where "no GPU" cannot be shown
HAS_DRIVER = Path("/dev/nvidiactl").exists() or shutil.which("nvidia-smi") is not None

#: makes ``importlib.util.find_spec("numba_cuda")`` None in a child process, as when numba-cuda is
#: not installed: the path finder stops finding the package (the rest of the import system is the
#: interpreter's own)
HIDE_NUMBA_CUDA = textwrap.dedent("""\
    import importlib.machinery
    import sys

    class _WithoutNumbaCuda(importlib.machinery.PathFinder):
        @classmethod
        def find_spec(cls, name, path=None, target=None):
            if name.split(".")[0] == "numba_cuda":
                return None
            return super().find_spec(name, path, target)

    sys.meta_path[:] = [_WithoutNumbaCuda if f is importlib.machinery.PathFinder else f
                        for f in sys.meta_path]
    """)


def case_file(tmp_path, run_table="", physics=""):
    """The shipped dam break with a ``[run]`` table (and ``[physics]`` lines) added."""
    text = CASE.read_text()
    if physics:
        text = text.replace("[physics]\n", f"[physics]\n{physics}\n", 1)
    path = tmp_path / "case.toml"
    path.write_text(text + (f"\n[run]\n{run_table}\n" if run_table else ""))
    return path


def child_env(**changes):
    env = {k: v for k, v in os.environ.items()
           if k not in ("PMI_SIZE", "PMI_RANK", "OMPI_COMM_WORLD_SIZE", "OMPI_COMM_WORLD_RANK")}
    env.update(changes)
    return env


def pysphysics(args, env, launcher=()):
    return subprocess.run([*launcher, sys.executable, "-m", "pysphysics.cli", *map(str, args)],
                          capture_output=True, text=True, env=env, cwd=REPO, timeout=120)


def assert_one_error(stderr, *words):
    """One message line naming ``words``, no traceback."""
    assert "Traceback" not in stderr, stderr
    errors = [line for line in stderr.splitlines() if line.startswith("error: ")]
    assert len(errors) == 1, stderr
    for w in words:
        assert w in errors[0], (w, errors[0])
    return errors[0]


# --- the key -------------------------------------------------------------------------------------
def test_run_backend_is_a_case_key_with_the_registry_choices():
    k = find_key("run.backend")
    assert tuple(k.choices) == BACKENDS.names and k.default == BACKENDS.default == "cpu"
    assert load_case(CASE, SMALL).run.backend == "cpu"
    assert load_case(CASE, [*SMALL, "run.backend=cuda"]).run.backend == "cuda"


def test_unknown_backend_gets_did_you_mean(tmp_path):
    with pytest.raises(CaseError, match=r"--set run.backend=cdua .*run.backend = \"cdua\" is not "
                       r"a valid choice: expected one of \"cpu\", \"cuda\"; did you mean 'cuda'"):
        load_case(CASE, ["run.backend=cdua"])
    path = case_file(tmp_path, 'backend = "CUDA"')
    with pytest.raises(CaseError, match=rf"case file '{path}'.*run.backend = \"CUDA\".*did you "
                       "mean 'cuda'"):
        load_case(path)
    with pytest.raises(CaseError, match=r"unknown key 'run.backnd'.*did you mean 'run.backend'"):
        load_case(CASE, ["run.backnd=cuda"])


def test_the_option_is_checked_like_the_key(capsys):
    assert cli.main(["check", str(CASE), "--backend", "cdua"]) == cli.EXIT_BAD_INPUT
    assert_one_error(capsys.readouterr().err, "--backend cdua", "run.backend", "did you mean 'cuda'")


# --- the option overrides the key ----------------------------------------------------------------
def test_backend_option_comes_after_the_sets():
    args = cli._parser().parse_args(["run", str(CASE), "--set", "run.backend=cuda",
                                     "--backend", "cpu"])
    case = load_case(args.case, cli._overrides(args))
    assert case.run.backend == "cpu"
    assert value_origin(case, "run.backend").source == "--backend cpu"
    args.restart, args.end_time = None, None
    assert "--backend cpu" in cli.restart_command(args, "runs/x")


def test_check_with_backend_option_overrides_the_case_key(tmp_path, capsys):
    path = case_file(tmp_path, 'backend = "cuda"')
    assert load_case(path).run.backend == "cuda"
    assert cli.main(["check", str(path), "--set", "resolution.dx=0.05", "--backend", "cpu"]) == 0
    out = capsys.readouterr().out
    assert 'backend = "cpu"' in out and 'precision = "float64"' in out
    assert ("backend          cpu (from --backend cpu); pair loop in float64 (the default on cpu)"
            in out)
    assert "# overrides: --set resolution.dx=0.05 --backend cpu" in out


# --- the precision follows the backend, the case wins --------------------------------------------
@pytest.mark.parametrize("backend", BACKENDS.names)
def test_precision_default_follows_the_backend(backend):
    case = load_case(CASE, [*SMALL, Override.from_option("--backend", "run.backend", backend)])
    assert case.physics.precision == default_precision(backend)
    assert value_origin(case, "physics.precision") == "default"
    assert {b: default_precision(b) for b in BACKENDS.names} == {"cpu": "float64",
                                                                 "cuda": "float32"}


@pytest.mark.parametrize("backend,precision", [("cuda", "float64"), ("cpu", "float32")])
def test_precision_set_by_the_case_wins(tmp_path, backend, precision):
    path = case_file(tmp_path, f'backend = "{backend}"', f'precision = "{precision}"')
    case = load_case(path)
    assert (case.run.backend, case.physics.precision) == (backend, precision)
    assert value_origin(case, "physics.precision") == "file"
    other = "cpu" if backend == "cuda" else "cuda"
    switched = load_case(path, [Override.from_option("--backend", "run.backend", other)])
    assert switched.physics.precision == precision  # the file's, whatever the backend
    by_set = load_case(CASE, [f"physics.precision={precision}", f"run.backend={backend}"])
    assert by_set.physics.precision == precision
    # the resolved case (case.toml of the run directory) loads back to the same case
    resolved = tmp_path / "resolved.toml"
    resolved.write_text(case.to_toml())
    assert load_case(resolved) == case


def test_a_default_that_follows_a_key_is_checked_when_declared():
    def schema(rule, default="p"):
        return keys.assemble(keys.section(
            "", "root", keys.section(
                "a", "a", keys.key("sel", str, "x", doc="selector", choices=["x", "y"]),
                keys.key("dep", str, default, doc="follower", choices=["p", "q"],
                         default_from=("a.sel", rule)))))

    schema({"x": "p", "y": "q"}.get)
    with pytest.raises(ValueError, match="gives 'r' for a.sel = \"y\""):
        schema({"x": "p", "y": "r"}.get)
    with pytest.raises(ValueError, match="not what default_from gives"):
        schema({"x": "p", "y": "q"}.get, default="q")


# --- assembly ------------------------------------------------------------------------------------
def test_cpu_is_made_as_before_and_another_backend_through_make_backend(monkeypatch):
    def refuse(name):
        raise AssertionError(f"make_backend({name!r}) on the cpu path")

    monkeypatch.setattr(assemble, "make_backend", refuse)
    setup = assemble.build(load_case(CASE, SMALL))
    assert type(setup.simulation.backend) is CpuBackend
    assert (setup.derived["backend"], setup.derived["precision"]) == ("cpu", "float64")
    assert "device" not in setup.derived

    class Device(CpuBackend):  # stands in for the cuda backend, still in the making
        describe = staticmethod(lambda: "a test device")

    made = []
    monkeypatch.setattr(assemble, "make_backend", lambda name: made.append(name) or Device())
    setup = assemble.build(load_case(CASE, [*SMALL, "run.backend=cuda"]))  # the simulator's
    assert made == ["cuda"] and isinstance(setup.simulation.backend, Device)
    assert setup.derived["device"] == "a test device"
    assert setup.scheme.precision == setup.derived["precision"] == "float32"
    assert ("backend          cuda on a test device (from --set run.backend=cuda); pair loop in "
            "float32 (the default on cuda)") in assemble.describe(setup)


# --- refusals ------------------------------------------------------------------------------------
@pytest.mark.parametrize("command", ["check", "run"])
def test_missing_numba_cuda_exits_2_naming_the_option_and_how_to_install(tmp_path, command):
    (tmp_path / "shim").mkdir()
    (tmp_path / "shim" / "sitecustomize.py").write_text(HIDE_NUMBA_CUDA)
    env = child_env(PYTHONPATH=os.pathsep.join(
        [str(tmp_path / "shim"), *filter(None, [os.environ.get("PYTHONPATH")])]))
    probe = subprocess.run([sys.executable, "-c", "import importlib.util; "
                            "print(importlib.util.find_spec('numba_cuda'))"],
                           capture_output=True, text=True, env=env, timeout=60)
    assert probe.stdout.strip() == "None", probe  # the shim works: numba-cuda looks uninstalled
    out = tmp_path / "run"
    args = [command, CASE, *(["--out", out] if command == "run" else []), "--backend", "cuda"]
    done = pysphysics(args, env)
    assert done.returncode == cli.EXIT_BAD_INPUT, done.stderr
    assert_one_error(done.stderr, "--backend cuda", 'run.backend = "cuda"',
                     "needs the package numba-cuda, which is not installed",
                     'pip install "pysphysics[cuda]"')
    assert "running" not in done.stderr and not out.exists()  # refused before anything started


@pytest.mark.skipif(HAS_DRIVER, reason="this machine has an NVIDIA driver")
def test_no_gpu_exits_2_naming_the_key(tmp_path):
    path = case_file(tmp_path, 'backend = "cuda"')
    done = pysphysics(["run", path, "--out", tmp_path / "run", "--threads", "1"],
                      child_env(NUMBA_ENABLE_CUDASIM="0"))
    assert done.returncode == cli.EXIT_BAD_INPUT, done.stderr
    assert_one_error(done.stderr, f"case file '{path}'", 'run.backend = "cuda"',
                     "found no usable NVIDIA GPU", "--backend cpu")
    assert "running" not in done.stderr and not (tmp_path / "run").exists()


def test_a_parallel_run_on_cuda_is_refused(tmp_path):
    mpiexec = (shutil.which("mpiexec", path=str(Path(sys.executable).parent))
               or shutil.which("mpiexec"))
    if mpiexec is None:
        pytest.skip("no mpiexec (pip install '.[test]')")
    done = pysphysics(["run", CASE, "--set", "resolution.dx=0.05", "--out", tmp_path / "run",
                       "--threads", "1", "--backend", "cuda"],
                      child_env(), launcher=(mpiexec, "-n", "2"))
    assert done.returncode == cli.EXIT_BAD_INPUT, done.stderr
    assert_one_error(done.stderr, 'run.backend = "cuda" (from --backend cuda)', "MPI ranks",
                     "cpu backend only")
    assert not (tmp_path / "run").exists()


# --- a cpu run -----------------------------------------------------------------------------------
def test_a_cpu_run_imports_no_gpu_package_and_records_its_backend(tmp_path):
    out = tmp_path / "run"
    script = textwrap.dedent(f"""\
        import json, sys
        from pysphysics.cli import main
        code = main(["run", {str(CASE)!r}, "--set", "resolution.dx=0.05", "--end-time", "0.005",
                     "--threads", "1", "--out", {str(out)!r}])
        print(json.dumps([code, sorted(sys.modules)]))
        """)
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          env=child_env(), cwd=REPO, timeout=120)
    assert done.returncode == 0, done.stderr
    code, modules = json.loads(done.stdout.splitlines()[-1])
    assert code == 0
    gpu = [m for m in modules if m == "numba.cuda" or m.startswith("numba.cuda.")
           or m.split(".")[0] == "numba_cuda" or m == "pysphysics.backends.cuda"]
    assert not gpu, gpu
    assert "pysphysics.backends.cpu" in modules  # the check above looks at the right list
    summary = json.loads((out / "summary.json").read_text())
    assert (summary["backend"], summary["precision"]) == ("cpu", "float64")
    assert (summary["derived"]["backend"], summary["derived"]["precision"]) == ("cpu", "float64")
    assert "(cpu, pair loop in float64)" in done.stdout
    log = (out / "run.log").read_text()
    assert "backend          cpu (the default); pair loop in float64 (the default on cpu)" in log


# --- restarts ------------------------------------------------------------------------------------
def test_a_restart_may_change_the_backend_not_the_precision(tmp_path):
    saved = load_case(CASE, SMALL).to_dict()
    older = {k: v for k, v in saved.items() if k != "run"}  # written before run.backend existed
    check_same_case(load_case(CASE, SMALL).to_dict(), older, tmp_path)
    cuda64 = load_case(CASE, [*SMALL, "run.backend=cuda", "physics.precision=float64"])
    check_same_case(cuda64.to_dict(), saved, tmp_path)
    with pytest.raises(CheckpointError, match="physics.precision"):
        check_same_case(load_case(CASE, [*SMALL, "run.backend=cuda"]).to_dict(), saved, tmp_path)

"""The training exercises (training/NN_name/): their files, every command their pages quote, and
each exercise's shortened form run end to end with its check.

The shortened form of an exercise is the bash block under the heading "## Shortened form" of its
README: the test runs those lines exactly as written -- `pysphysics ...` in this process through
:func:`pysphysics.cli.main`, `python training/...` as a subprocess with this interpreter -- with
every `runs/...` path moved into a temporary directory. A line ending in `# exit code N` must
exit with N, every other line with 0, and the check must print "all N checks PASSED". So the
commands a student copies cannot rot.

Every `pysphysics ...` command quoted anywhere in the training pages (and in the user docs that
point to them) is parsed with the real argument parser, its case file loaded with its `--set`
overrides, and a study's members resolved -- nothing is run.

Budget: the ten shortened forms take about two minutes on 2 cores (one thread each:
tiny runs are faster on one thread, and do not fight the other tests for the cores); 07 (the
dam break and the five post-processing commands) and 08 (73 steps of the 3D SPHERIC case, 45 000
particles) take about 15 s each.
"""

from __future__ import annotations

import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
TRAINING = REPO / "training"
EXERCISES = sorted(p for p in TRAINING.glob("[0-9][0-9]_*") if p.is_dir())
PAGES = [TRAINING / "README.md", *(e / "README.md" for e in EXERCISES),
         *(REPO / "docs" / name for name in ("training.md", "getting_started.md"))]

FENCE = re.compile(r"^```([A-Za-z]*)\n(.*?)^```", re.S | re.M)
EXIT = re.compile(r"#\s*exit code (\d+)\s*$")


def shell_blocks(text: str) -> list[str]:
    return [body for lang, body in FENCE.findall(text) if lang in ("", "bash", "sh", "console")]


def command_lines(text: str) -> list[str]:
    out = []
    for block in shell_blocks(text):
        for line in block.splitlines():
            line = line.strip()
            if line.startswith("pysphysics ") or line.startswith("python training/"):
                out.append(line)
    return out


def shortened_form(readme: Path) -> list[str]:
    text = readme.read_text(encoding="utf-8")
    m = re.search(r"^## Shortened form\s*$(.*?)(?=^## |\Z)", text, re.S | re.M)
    assert m, f"{readme} has no '## Shortened form' section"
    lines = command_lines(m.group(1))
    assert lines, f"{readme}: the shortened form quotes no command"
    return lines


def _quoted_commands():
    for page in PAGES:
        if page.exists():
            for line in command_lines(page.read_text(encoding="utf-8")):
                yield pytest.param(line, id=f"{page.relative_to(REPO)}: {line[:70]}")


# --------------------------------------------------------------------------------------------------
# the folders and pages


def test_there_are_ten_exercises():
    assert [e.name[:2] for e in EXERCISES] == ["01", "02", "03", "04", "05", "06", "07", "08",
                                                "09", "10"]


@pytest.mark.parametrize("exercise", EXERCISES, ids=lambda p: p.name)
def test_exercise_folder_is_complete(exercise):
    from pysphysics.io.casefile import load_case

    assert (exercise / "README.md").is_file()
    assert (exercise / "check.py").is_file()
    cases = sorted(exercise.glob("*.toml"))
    assert cases, f"{exercise} has no case file"
    for case in cases:
        load_case(case)  # raises CaseError on any problem
    text = (exercise / "README.md").read_text(encoding="utf-8")
    for needed in ("**Goal.**", "**Time.**", "## 5. Check", "## Shortened form",
                   f"python training/{exercise.name}/check.py"):
        assert needed in text, f"{exercise}/README.md lacks {needed!r}"


@pytest.mark.parametrize("page", [p for p in PAGES if p.exists()], ids=lambda p: str(p.relative_to(REPO)))
def test_pages_have_no_unfilled_placeholders(page):
    assert "@@" not in page.read_text(encoding="utf-8")


_HELP: dict[Path, str] = {}


def check_help(script: Path) -> str:
    if script not in _HELP:
        r = subprocess.run([sys.executable, str(script), "--help"], cwd=REPO, capture_output=True,
                           text=True, timeout=120)
        assert r.returncode == 0, r.stderr
        _HELP[script] = r.stdout
    return _HELP[script]


@pytest.mark.parametrize("line", list(_quoted_commands()))
def test_quoted_command_parses(line):
    """Parse with the real parser, load the case with its overrides, resolve a study's members."""
    argv = shlex.split(line, comments=True)
    if argv[0] == "python":
        script = REPO / argv[1]
        assert script.is_file(), f"{argv[1]} does not exist"
        text = check_help(script)
        for opt in (a.split("=")[0] for a in argv[2:] if a.startswith("--")):
            assert opt in text, f"{argv[1]} has no option {opt}"
        return
    from pysphysics.cli import _parser

    try:
        args = _parser().parse_args(argv[1:])
    except SystemExit as e:  # argparse's way of refusing (or of printing --help)
        if e.code == 0 and "--help" in argv:
            return
        pytest.fail(f"`{line}` does not parse (exit {e.code})")
    if args.command in ("run", "check"):
        from pysphysics.io.casefile import load_case

        assert (REPO / args.case).is_file(), f"no case file {args.case}"
        load_case(REPO / args.case, args.overrides)
    elif args.command == "study":
        from pysphysics.study import build_members, parse_vary

        assert (REPO / args.case).is_file(), f"no case file {args.case}"
        build_members(REPO / args.case, [parse_vary(v) for v in args.vary], args.overrides,
                      args.end_time)


@pytest.mark.parametrize("exercise", EXERCISES, ids=lambda p: p.name)
def test_check_refuses_what_is_not_a_run(exercise, tmp_path):
    r = subprocess.run([sys.executable, str(exercise / "check.py"), str(tmp_path / "nothing")],
                       cwd=REPO, capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "error:" in r.stderr, r.stdout + r.stderr


# --------------------------------------------------------------------------------------------------
# the shortened forms


@pytest.fixture
def restore_threads():
    import numba

    n = numba.get_num_threads()
    yield
    numba.set_num_threads(n)


def relocate(argv: list[str], tmp: Path) -> list[str]:
    return [str(tmp / a) if a.startswith("runs/") else a for a in argv]


@pytest.mark.parametrize("exercise", EXERCISES, ids=lambda p: p.name)
def test_shortened_form_runs_and_passes_its_check(exercise, tmp_path, monkeypatch, restore_threads):
    from pysphysics.cli import main

    if exercise.name.startswith("09"):
        from test_paraview import _pvpython

        _pvpython()  # 09 drives ParaView: skipped without it, failed under CI
    monkeypatch.chdir(REPO)  # the commands name their case files relative to the repository
    checked = False
    for line in shortened_form(exercise / "README.md"):
        m = EXIT.search(line)
        expected = int(m.group(1)) if m else 0
        argv = relocate(shlex.split(line, comments=True), tmp_path)
        if argv[0] == "pysphysics":
            assert main(argv[1:]) == expected, line
        else:
            r = subprocess.run([sys.executable, *argv[1:]], cwd=REPO, capture_output=True,
                               text=True, timeout=300)
            out = r.stdout + r.stderr
            assert r.returncode == expected, f"`{line}` exited {r.returncode}:\n{out}"
            if "check.py" in argv[1]:
                assert re.search(r"all \d+ checks PASSED", r.stdout), out
                checked = True
    assert checked, f"{exercise}: the shortened form runs no check"

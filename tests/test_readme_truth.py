"""The README and the docs say what the code does: every exit code the program can return is in
the README's table (5 was missing), and the number of training exercises is the number of
exercise folders (the README said six when there were eight)."""

import re

from conftest import REPO
from pysphysics import cli

WORDS = "zero one two three four five six seven eight nine ten eleven twelve".split()


def test_every_exit_code_is_in_the_readme_table():
    codes = {v for k, v in vars(cli).items() if k.startswith("EXIT_")}
    readme = (REPO / "README.md").read_text()
    table = set()
    for row in re.findall(r"^\| (`\d+`(?: / `\d+`)*) \|", readme, flags=re.M):
        table |= {int(c) for c in re.findall(r"\d+", row)}
    assert table == codes


def test_the_exercise_count_is_the_number_of_exercise_folders():
    n = len([d for d in (REPO / "training").iterdir() if d.is_dir() and re.match(r"\d\d_", d.name)])
    for doc in ("README.md", "docs/getting_started.md", "docs/training.md", "training/README.md"):
        text = (REPO / doc).read_text().lower()
        counts = re.findall(r"\b(" + "|".join(WORDS) + r")\b (?:hands-on )?exercises", text)
        assert counts, f"{doc} does not say how many exercises there are"
        assert {WORDS.index(c) for c in counts} == {n}, (doc, counts)

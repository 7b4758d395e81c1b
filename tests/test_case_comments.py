"""The comments in the shipped case files that list a method key's options list all of them: the
options come from the schema, the comments are written by hand, and they drifted (the kernel lines
named two of the three kernels)."""

import re
import tomllib

import pytest

from conftest import REPO
from pysphysics.io.schema import find_key

CASE_FILES = sorted(REPO.glob("cases/*.toml")) + sorted(REPO.glob("training/*/*.toml"))
LINE = re.compile(r'^\s*(?P<key>[a-z_0-9]+)\s*=\s*"(?P<value>[^"]*)"\s*#(?P<comment>.*)$')
TABLE = re.compile(r"^\s*\[(?P<name>[^\]]+)\]")


def choice_comments(path):
    """(key path, quoted names in the comment) for every string key whose comment quotes one of
    the key's options."""
    table = ""
    for number, line in enumerate(path.read_text().splitlines(), 1):
        if m := TABLE.match(line):
            table = m["name"].strip()
            continue
        m = LINE.match(line)
        if not m:
            continue
        k = find_key(f"{table}.{m['key']}" if table else m["key"])
        if k is None or k.choices is None:
            continue
        named = set(re.findall(r'"([^"]*)"', m["comment"]))
        if named & set(k.choices):
            yield f"{path.relative_to(REPO)}:{number}", k, named | {m["value"]}


def test_case_files_parse():
    for path in CASE_FILES:
        tomllib.loads(path.read_text())


@pytest.mark.parametrize("path", CASE_FILES, ids=lambda p: str(p.relative_to(REPO)))
def test_a_comment_listing_options_lists_them_all(path):
    wrong = [f"{where}: the comment on {k.name} leaves out {sorted(set(k.choices) - named)}"
             for where, k, named in choice_comments(path) if set(k.choices) - named]
    assert not wrong, "\n".join(wrong)

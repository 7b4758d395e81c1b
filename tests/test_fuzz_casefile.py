"""Property-based fuzzing of the case loader: no input crashes it.

Property: ``load_case(path, overrides)`` either returns a :class:`Case` (whose resolved TOML loads
back to the same case) or raises :class:`CaseError` with a one-paragraph message naming the case
file or the ``--set`` at fault -- never any other exception.

Inputs: random TOML documents (random tables, keys and values: unicode strings, integers of any
size, floats including huge, tiny, negative, nan and inf, booleans, dates, arrays, inline and
nested tables, deep nesting, empty tables), random text that is mostly not TOML, random mutations
of the shipped cases (a value replaced by one of another type or an extreme magnitude, a key
deleted, a misspelt key added, an empty table added, an option switched), and random
``--set KEY=VALUE`` strings.

The default budget is small (a few hundred examples per test, well under a minute in all). For a
long run set the number of examples per test::

    PYSPHYSICS_FUZZ_EXAMPLES=5000 python -m pytest tests/test_fuzz_casefile.py
"""

from __future__ import annotations

import datetime as dt
import math
import os
import re
from pathlib import Path

try:
    import tomllib
except ImportError:  # Python < 3.11
    import tomli as tomllib

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pysphysics.io import rules, schema
from pysphysics.io.casefile import Case, CaseError, load_case

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = {name: tomllib.loads((ROOT / "cases" / name).read_text(encoding="utf-8"))
           for name in ("dambreak_2d.toml", "still_water_2d.toml")}

EXAMPLES = int(os.environ.get("PYSPHYSICS_FUZZ_EXAMPLES", "0")) or None
FUZZ = settings(
    max_examples=EXAMPLES or 150,
    deadline=None,
    database=None,  # no .hypothesis/ folder in the repository
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow,
                           HealthCheck.data_too_large],
)

# --------------------------------------------------------------------------
# writing TOML (tomllib reads only)
# --------------------------------------------------------------------------
_BARE = re.compile(r"^[A-Za-z0-9_-]+$")


def toml_string(s: str) -> str:
    out = ['"']
    for ch in s:
        if ch in '"\\':
            out.append("\\" + ch)
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:
            out.append(f"\\u{ord(ch):04x}")
        else:
            out.append(ch)
    out.append('"')
    return "".join(out)


def toml_key(k: str) -> str:
    return k if _BARE.match(k) else toml_string(k)


def toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        if abs(v) >= 10**4000:  # Python refuses str() of > 4300 digits; TOML hex has no such limit
            return hex(v) if v > 0 else "-1"
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        return ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
    if isinstance(v, str):
        return toml_string(v)
    if isinstance(v, (dt.datetime, dt.date, dt.time)):
        return v.isoformat()
    if isinstance(v, (list, tuple)):  # tuples: the defaults of array keys
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{toml_key(k)} = {toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(type(v))


def toml_document(doc: dict) -> str:
    """Tables as [headers] (recursively), everything else as key = value."""
    lines: list[str] = []

    def emit(table: dict, prefix: list[str]) -> None:
        subs = {k: v for k, v in table.items() if isinstance(v, dict)}
        for k, v in table.items():
            if not isinstance(v, dict):
                lines.append(f"{toml_key(k)} = {toml_value(v)}")
        for k, v in subs.items():
            lines.append("")
            lines.append("[" + ".".join(toml_key(p) for p in prefix + [k]) + "]")
            emit(v, prefix + [k])

    emit(doc, [])
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------
# strategies
# --------------------------------------------------------------------------
SCHEMA_NAMES = sorted({k.name for k in schema.iter_keys()} | {s.name for s in schema.iter_sections() if s.name})
KEY_PATHS = sorted(k.path for k in schema.iter_keys())
CHOICES = sorted({c for k in schema.iter_keys() if k.choices for c in k.choices if isinstance(c, str)})

text = st.text(st.characters(exclude_categories=("Cs",)), max_size=12)  # any unicode but surrogates
names = st.one_of(st.sampled_from(SCHEMA_NAMES), text, st.from_regex(r"[a-z_]{1,10}", fullmatch=True))

extreme_floats = st.sampled_from([0.0, -0.0, 5e-324, 2.2e-308, 1e-300, 1e-9, 1e-6, 1e-3, 0.5, 1.0,
                                  3.0, 1e9, 1e300, 1.7976931348623157e308, -1.0, -1e300,
                                  math.inf, -math.inf, math.nan])
extreme_ints = st.sampled_from([0, 1, -1, 2, 3, 4, 40, 2**31 - 1, 2**31, 2**63 - 1, 2**63, -(2**63) - 1,
                                2**64, 10**30, 2**1000, 16**1500])
scalars = st.one_of(
    st.booleans(),
    st.integers(),
    extreme_ints,
    st.floats(allow_nan=True, allow_infinity=True),
    extreme_floats,
    text,
    st.sampled_from(CHOICES),
    st.dates(),
    st.datetimes(),
    st.times(),
)
values = st.recursive(
    scalars,
    lambda inner: st.one_of(st.lists(inner, max_size=4),
                            st.dictionaries(names, inner, max_size=3)),
    max_leaves=8,
)
tables = st.recursive(  # kept small: drawing big nested documents costs more than loading them
    st.dictionaries(names, values, max_size=4),
    lambda inner: st.dictionaries(names, st.one_of(values, inner), max_size=4),
    max_leaves=10,
)


def check(path: Path, overrides=(), scratch: Path | None = None) -> Case | None:
    """The property: a Case (whose resolved TOML, written in ``scratch`` or next to ``path``, loads
    back to the same case) or a one-paragraph CaseError naming the file or the --set."""
    try:
        case = load_case(path, overrides)
    except CaseError as exc:
        message = str(exc)
        assert message.strip(), "empty CaseError message"
        assert len(message.splitlines()) == 1, f"CaseError message is not one paragraph: {message!r}"
        assert str(path) in message or "--set" in message or "overrides" in message, (
            f"CaseError names neither the file nor the --set: {message!r}")
        return None
    assert isinstance(case, Case)
    resolved = (scratch or path.parent) / "resolved.toml"
    resolved.write_text(case.to_toml(), encoding="utf-8")
    again = load_case(resolved)
    assert again == case, "the resolved case does not load back to the same case"
    return case


# --------------------------------------------------------------------------
# random documents
# --------------------------------------------------------------------------
@FUZZ
@given(doc=tables)
def test_random_documents(tmp_path, doc):
    path = tmp_path / "case.toml"
    path.write_text(toml_document(doc), encoding="utf-8")
    check(path)


@FUZZ
@given(raw=st.one_of(st.text(max_size=200), st.binary(max_size=200),
                     st.lists(st.sampled_from(["[", "]", "[[", "]]", "{", "}", "=", "a", "\"", "'",
                                               ".", ",", "\n", " ", "1", "0x", "e", "nan", "#",
                                               "[case]", "dx", "true", "\\u", "\"\"\""]),
                              max_size=60).map("".join)))
def test_random_text(tmp_path, raw):
    path = tmp_path / "case.toml"
    path.write_bytes(raw if isinstance(raw, bytes) else raw.encode("utf-8", errors="surrogatepass"))
    check(path)


@pytest.mark.parametrize("depth", [40, 400, 5000])
def test_deep_nesting(tmp_path, depth):
    path = tmp_path / "case.toml"
    for body in ("[resolution]\ndx = " + "[" * depth + "]" * depth,
                 "x = " + "{a = " * depth + "1" + "}" * depth,
                 ".".join(["a"] * depth) + " = 1",
                 "[" + ".".join(["case"] * depth) + "]"):
        path.write_text(body, encoding="utf-8")
        check(path)
        check(ROOT / "cases" / "dambreak_2d.toml", ["resolution.dx=" + body.split("= ", 1)[-1]], tmp_path)


def test_huge_integers(tmp_path):
    path = tmp_path / "case.toml"
    for body in ("[resolution]\ndx = 0x" + "F" * 3000, "[resolution]\ndx = " + "1" * 5000,
                 "[boundaries]\nlayers = 1" + "0" * 400, "[fluid]\ngamma = -9" + "9" * 30):
        path.write_text(body, encoding="utf-8")
        assert check(path) is None


# --------------------------------------------------------------------------
# mutations of the shipped cases
# --------------------------------------------------------------------------
def _paths(doc: dict, prefix=()) -> list[tuple]:
    out = []
    for k, v in doc.items():
        out.append(prefix + (k,))
        if isinstance(v, dict):
            out.extend(_paths(v, prefix + (k,)))
    return out


def _misspell(draw, name: str) -> str:
    i = draw(st.integers(0, max(len(name) - 1, 0)))
    how = draw(st.sampled_from(["drop", "swap", "case", "add"]))
    if how == "drop" and len(name) > 1:
        return name[:i] + name[i + 1:]
    if how == "swap" and len(name) > 2:
        j = min(i + 1, len(name) - 1)
        lst = list(name)
        lst[i], lst[j] = lst[j], lst[i]
        return "".join(lst)
    if how == "case":
        return name.upper()
    return name[:i] + draw(st.sampled_from("abcxyz_-é")) + name[i:]


@st.composite
def mutated_cases(draw):
    doc = tomllib.loads(toml_document(SHIPPED[draw(st.sampled_from(sorted(SHIPPED)))]))  # deep copy
    for _ in range(draw(st.integers(1, 3))):
        paths = _paths(doc)
        op = draw(st.sampled_from(["replace", "extreme", "delete", "misspell", "empty_table",
                                   "schema_key", "schema_key", "choice", "number", "number", "number"]))
        if op in ("replace", "extreme", "delete", "misspell") and paths:
            path = draw(st.sampled_from(paths))
            parent = doc
            for p in path[:-1]:
                parent = parent[p]
            if op == "replace":
                parent[path[-1]] = draw(values)
            elif op == "extreme":
                parent[path[-1]] = draw(st.one_of(extreme_floats, extreme_ints))
            elif op == "delete":
                del parent[path[-1]]
            else:
                parent[_misspell(draw, path[-1])] = parent.pop(path[-1])
        elif op == "empty_table":
            tables_ = [()] + [p for p in paths if isinstance(_get(doc, p), dict)]
            where = _get(doc, draw(st.sampled_from(tables_)))
            where[draw(names)] = {}
        else:  # set a schema key (anywhere, applicable or not) to a plausible or extreme value
            kpath = draw(st.sampled_from(KEY_PATHS)).split(".")
            parent = doc
            for p in kpath[:-1]:
                nxt = parent.setdefault(p, {})
                if not isinstance(nxt, dict):
                    break
                parent = nxt
            else:
                k = schema.find_key(".".join(kpath))
                if op == "choice" and k.choices:
                    parent[kpath[-1]] = draw(st.sampled_from(list(k.choices)))
                elif op == "number" and k.type in (int, float):  # plausible: reaches the cross-field rules
                    x = 10.0 ** draw(st.floats(-7, 7)) * draw(st.sampled_from([1, 1, 1, -1]))
                    parent[kpath[-1]] = x if k.type is float else int(min(max(x, -50), 50))
                else:
                    parent[kpath[-1]] = draw(st.one_of(extreme_floats, extreme_ints, scalars,
                                                       st.just(k.default)))
    return doc


def _get(doc, path):
    for p in path:
        doc = doc[p]
    return doc


@FUZZ
@given(doc=mutated_cases())
def test_mutated_shipped_cases(tmp_path, doc):
    path = tmp_path / "case.toml"
    path.write_text(toml_document(doc), encoding="utf-8")
    check(path)


# --------------------------------------------------------------------------
# --set KEY=VALUE
# --------------------------------------------------------------------------
override_keys = st.one_of(st.sampled_from(KEY_PATHS),
                          st.sampled_from(KEY_PATHS).map(lambda p: p.rsplit(".", 1)[0]),  # a table
                          st.sampled_from(KEY_PATHS).map(lambda p: p.upper()),
                          st.sampled_from(KEY_PATHS).map(lambda p: p.replace(".", "", 1)),
                          text, st.from_regex(r"[a-z_.]{0,20}", fullmatch=True))
override_values = st.one_of(values.map(toml_value), text, st.sampled_from(CHOICES),
                            st.sampled_from(["", "=", "[", "]", "1e", "0x", "inf", "-nan", "\"", "'x'",
                                             "1" * 5000, "[" * 3000, "{a=1}", "  0.01  "]))
key_value = st.tuples(override_keys, override_values).map(lambda kv: f"{kv[0]}={kv[1]}")
override_strings = st.one_of(key_value, key_value, key_value, text)  # text: often no '='



@FUZZ
@given(case=st.sampled_from(sorted(SHIPPED)), overrides=st.lists(override_strings, max_size=4))
def test_random_overrides(tmp_path, case, overrides):
    check(ROOT / "cases" / case, overrides, tmp_path)


@FUZZ
@given(doc=mutated_cases(), overrides=st.lists(override_strings, max_size=3))
def test_mutated_cases_with_overrides(tmp_path, doc, overrides):
    path = tmp_path / "case.toml"
    path.write_text(toml_document(doc), encoding="utf-8")
    check(path, overrides)


@pytest.mark.parametrize("overrides", [5, 1.5, None, b"resolution.dx=0.01", {"a": 1}, [5], [None],
                                       "resolution.dx=0.01", ["a\nb=1"], ["case.name=x\u2028y"]])
def test_odd_override_objects(tmp_path, overrides):
    check(ROOT / "cases" / "dambreak_2d.toml", overrides, tmp_path)


@pytest.mark.parametrize("bad", ["a\x00b.toml", "", ".", "/", "x" * 5000, "cases/", "nonexistent/dir/c.toml"])
def test_odd_paths(bad):
    with pytest.raises(CaseError) as info:
        load_case(bad)
    assert len(str(info.value).splitlines()) == 1


# --------------------------------------------------------------------------
# cases too big for the machine are refused before anything is allocated
# --------------------------------------------------------------------------
DAMBREAK = ROOT / "cases" / "dambreak_2d.toml"
STILL = ROOT / "cases" / "still_water_2d.toml"


def test_particle_estimate_matches_the_generators():
    from pysphysics.cases.dambreak import dambreak
    from pysphysics.cases.still_water import still_water

    for dim, dx, layers in ((2, 0.02, 4), (2, 0.0125, 3), (3, 0.1, 4)):
        scene = dambreak(dim, dx, layers, 4.0, 4.0, 1.0, 2.0, tank_width=1.0, column_depth=0.6)
        tank = (4.0, 1.0, 4.0) if dim == 3 else (4.0, 4.0)
        water = (1.0, 0.6, 2.0) if dim == 3 else (1.0, 2.0)
        assert rules.estimate_particles(dx, layers, tank, water) == (len(scene.fluid), len(scene.boundary))
        scene = still_water(dim, dx, layers, 1.0, 0.7, 0.5, tank_width=0.8)
        tank = (1.0, 0.8, 0.7) if dim == 3 else (1.0, 0.7)
        water = (1.0, 0.8, 0.5) if dim == 3 else (1.0, 0.5)
        assert rules.estimate_particles(dx, layers, tank, water) == (len(scene.fluid), len(scene.boundary))


def size_error(path, overrides=()) -> str:
    with pytest.raises(CaseError) as info:
        load_case(path, overrides)
    msg = str(info.value)
    assert len(msg.splitlines()) == 1
    return msg


def test_small_memory_limit_refuses_the_default_case(monkeypatch):
    # the default dam break: 5,000 fluid + 2,432 wall particles = 7,432 (README), ~2.8 MiB at 400 B
    monkeypatch.setattr(rules, "available_memory_bytes", lambda: 2 * 2**20)
    msg = size_error(DAMBREAK)
    assert str(DAMBREAK) in msg
    assert "7,432 particles" in msg and "5,000 fluid" in msg and "2,432" in msg
    assert "2 MiB is available" in msg and "2.84 MiB of memory" in msg
    suggestion = float(re.search(r"resolution\.dx = ([0-9.e-]+) m \(about", msg).group(1))
    assert suggestion > 0.02
    load_case(DAMBREAK, [f"resolution.dx={suggestion}"])  # the suggested dx fits
    monkeypatch.setattr(rules, "available_memory_bytes", lambda: 2**20)
    msg = size_error(STILL)
    assert str(STILL) in msg and "4,000 particles" in msg
    monkeypatch.setattr(rules, "available_memory_bytes", lambda: 100)  # nothing fits
    assert "even the coarsest" in size_error(STILL)
    monkeypatch.setattr(rules, "available_memory_bytes", lambda: None)  # unknown: no memory check
    load_case(DAMBREAK)


def test_absurd_dx_is_refused():
    msg = size_error(DAMBREAK, ["resolution.dx=1e-6"])
    assert "--set resolution.dx=1e-6" in msg and "2e+12 particles" in msg
    assert "of memory" in msg and "larger particle spacing" in msg
    for dx in ("5e-324", "1e-300"):
        assert "particles" in size_error(DAMBREAK, [f"resolution.dx={dx}"])
    assert "particles" in size_error(STILL, ["case.dimensions=3", "resolution.dx=1e-6"])


def test_int32_particle_ids(monkeypatch):
    monkeypatch.setattr(rules, "available_memory_bytes", lambda: 10**18)
    msg = size_error(DAMBREAK, ["resolution.dx=2e-5"])  # 5e9 fluid particles
    assert "int32" in msg and "2,147,483,647" in msg
    suggestion = float(re.search(r"resolution\.dx = ([0-9.e-]+) m \(about", msg).group(1))
    case = load_case(DAMBREAK, [f"resolution.dx={suggestion}"])
    d = case.dambreak
    assert sum(rules.estimate_particles(suggestion, 4, (d.tank_length, d.tank_height),
                                         (d.column_width, d.column_height))) <= 2**31 - 1


def test_available_memory_is_positive():
    avail = rules.available_memory_bytes()
    assert avail is None or avail > 0

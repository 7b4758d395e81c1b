"""Loading, validating and writing case files.

    >>> case = load_case("cases/dambreak_2d.toml", ["resolution.dx=0.01"])
    >>> case.resolution.dx, case.physics.artificial.alpha
    (0.01, 0.05)

Every problem with the input raises :class:`CaseError` with a one-paragraph
message naming the source (file and/or ``--set``), the full dotted key, the
value given and what was expected.  The keys themselves are declared in
:mod:`pysphysics.io.schema`.
"""

from __future__ import annotations

import copy
import difflib
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable

try:
    import tomllib
except ImportError:  # Python < 3.11
    import tomli as tomllib

from . import schema as _schema
from .keys import Key, RuleViolation, Section, TypeMismatch, describe_value, format_value
from .schema import SCHEMA

__all__ = ["CaseError", "Case", "Node", "Override", "load_case", "parse_override", "value_ref",
           "value_origin", "case_error"]


class CaseError(ValueError):
    """A case file or override is invalid.  ``str(err)`` is the user message.

    The message is always one paragraph: line breaks and other control
    characters from the input (a quoted TOML key, a --set text) are shown
    escaped, as in TOML (``\\n``).
    """

    def __init__(self, message: str = "invalid case"):
        super().__init__(_one_line(str(message)))


#: characters that break a line (str.splitlines) or are invisible controls
_BREAKS = re.compile("[\x00-\x1f\x7f-\x9f\u2028\u2029]")


def _one_line(text: str) -> str:
    """``text`` with control characters and line breaks escaped (\\n, \\t, \\u2028 ...)."""
    named = {"\n": "\\n", "\r": "\\r", "\t": "\\t"}
    return _BREAKS.sub(lambda m: named.get(m.group(), f"\\u{ord(m.group()):04x}"), text)


#: deepest nesting of tables and arrays accepted (a case needs 3: [physics.artificial] keys)
MAX_DEPTH = 32


def _depth_exceeds(value: Any, limit: int = MAX_DEPTH) -> bool:
    """True if tables/arrays in ``value`` nest deeper than ``limit`` (iterative: no recursion)."""
    stack = [(value, 0)]
    while stack:
        item, depth = stack.pop()
        if isinstance(item, dict):
            children = item.values()
        elif isinstance(item, (list, tuple)):
            children = item
        else:
            continue
        if depth >= limit:
            return True
        stack.extend((c, depth + 1) for c in children)
    return False


# --------------------------------------------------------------------------
# overrides
# --------------------------------------------------------------------------
@dataclass(frozen=True)
class Override:
    """One ``--set KEY=VALUE``.  ``value`` is VALUE read as TOML (or the raw
    text when that fails); ``text`` is VALUE as typed. ``option``: the command-line option that
    sets the key instead of ``--set`` (``--backend`` for ``run.backend``), named in messages."""

    key: str
    value: Any
    text: str
    option: str | None = None

    @classmethod
    def from_option(cls, option: str, key: str, text: str) -> "Override":
        """The override that a command-line option (``--backend cuda``) makes of the case key
        ``key``: validated like ``--set``, its messages name the option."""
        return cls(key, text, text, option)

    @property
    def source(self) -> str:
        if self.option is not None:
            return _one_line(f"{self.option} {self.text}")
        return _one_line(f"--set {self.key}={self.text}")

    def __str__(self) -> str:
        return _one_line(f"{self.key}={self.text}")


_KEY_RE = re.compile(r"^[A-Za-z0-9_-]+(\.[A-Za-z0-9_-]+)*$")


def _as_list(overrides) -> list:
    if overrides is None:
        return []
    if isinstance(overrides, (str, Override)):  # a single "KEY=VALUE", not its characters
        return [overrides]
    if isinstance(overrides, (bytes, bytearray, dict)):
        raise CaseError(f"overrides must be a list of 'KEY=VALUE' strings (--set), got {overrides!r:.80}")
    try:
        return list(overrides)
    except TypeError:
        raise CaseError(f"overrides must be a list of 'KEY=VALUE' strings (--set), "
                        f"got {overrides!r:.80}") from None


def parse_override(spec: str | Override) -> Override:
    """Parse ``"section.key=VALUE"``.

    VALUE is read as a TOML value (``0.01``, ``40``, ``true``, ``"text"``,
    ``[1, 2]``); if it is not valid TOML it is kept as a bare string, so
    ``physics.kernel=cubic_spline`` works without quotes.  Only the syntax is
    checked here; the key and value are validated by :func:`load_case`.
    """
    if isinstance(spec, Override):
        return spec
    if not isinstance(spec, str):
        raise CaseError(f"--set {spec!r}: an override must be a string KEY=VALUE, "
                        f"e.g. --set resolution.dx=0.01")
    if "=" not in spec:
        raise CaseError(f"--set {spec}: expected KEY=VALUE with the full dotted key, "
                        f"e.g. --set resolution.dx=0.01")
    name, text = spec.split("=", 1)
    name, text = name.strip(), text.strip()
    if not _KEY_RE.match(name):
        raise CaseError(f"--set {spec}: {name!r} is not a dotted key like 'resolution.dx' "
                        f"(table names and key separated by dots, no spaces or quotes)")
    value: Any = text
    if "\n" not in text and "\r" not in text:
        try:
            parsed = tomllib.loads(f"v = {text}")
        except tomllib.TOMLDecodeError:
            pass
        except RecursionError:
            raise CaseError(f"--set {spec}: the value is nested too deeply "
                            f"(at most {MAX_DEPTH} levels of arrays/tables)") from None
        except ValueError as exc:  # e.g. an integer of more than 4300 digits
            raise CaseError(f"--set {spec}: the value cannot be read: {str(exc).split(';')[0]}") from None
        else:
            if list(parsed) == ["v"]:
                value = parsed["v"]
                if _depth_exceeds(value):
                    raise CaseError(f"--set {spec}: the value is nested too deeply "
                                    f"(at most {MAX_DEPTH} levels of arrays/tables)")
    return Override(name, value, text)


# --------------------------------------------------------------------------
# the Case object
# --------------------------------------------------------------------------
class Node:
    """A frozen table of resolved values with attribute access.

    ``node.dx``, ``node["dx"]``, ``node.to_dict()``; sub-tables are Nodes,
    tables of options that are not selected are ``None``.
    """

    __slots__ = ("_path", "_values")

    def __init__(self, path: str, values: dict[str, Any]):
        object.__setattr__(self, "_path", path)
        object.__setattr__(self, "_values", values)

    def __getattr__(self, name: str) -> Any:
        if name.startswith("_"):
            raise AttributeError(name)
        try:
            return self._values[name]
        except KeyError:
            where = f"[{self._path}]" if self._path else "the case"
            hint = difflib.get_close_matches(name, list(self._values), n=1)
            more = f"; did you mean {hint[0]!r}?" if hint else f"; it has {', '.join(self._values)}"
            raise AttributeError(f"{where} has no key {name!r}{more}") from None

    def __getitem__(self, name: str) -> Any:
        return self._values[name]

    def __setattr__(self, name: str, value: Any) -> None:
        raise AttributeError("case values are read-only; use Case.with_overrides([...])")

    __delattr__ = __setattr__

    def __dir__(self):
        return list(super().__dir__()) + list(self._values)

    def __iter__(self):
        return iter(self._values)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Node):
            return NotImplemented
        return self._path == other._path and self._values == other._values

    def __hash__(self) -> int:
        return hash((self._path, tuple(self._values.items())))

    def __repr__(self) -> str:
        inner = ", ".join(f"{k}={v!r}" for k, v in self._values.items())
        return f"{self._path.rsplit('.', 1)[-1] or 'Node'}({inner})"

    def __reduce__(self):
        return (Node, (self._path, self._values))

    def to_dict(self) -> dict[str, Any]:
        """Nested plain dict; tables that do not apply are left out; vectors are lists."""
        out: dict[str, Any] = {}
        for k, v in self._values.items():
            if isinstance(v, Node):
                out[k] = v.to_dict()
            elif v is None:
                continue
            else:
                out[k] = list(v) if isinstance(v, tuple) else v
        return out


def case_path(value: str, source) -> Path:
    """``value``, a path written in a case file (``source``; None for a case built from a dict),
    as a path: ``~`` expanded, relative ones against the case file's folder."""
    p = Path(value).expanduser()
    return p if p.is_absolute() or source is None else Path(source).parent / p


class Case(Node):
    """A validated case: ``case.resolution.dx``, ``case.physics.artificial.alpha``.

    Extra attributes: ``source`` (Path of the case file, or None), ``overrides``
    (tuple of :class:`Override`), ``warnings`` (tuple of str: non-fatal remarks
    the CLI should print).  Equality compares the values only.
    """

    __slots__ = ("source", "overrides", "warnings", "_raw")

    def __init__(self, values, source, overrides, warnings, raw):
        super().__init__("", values)
        object.__setattr__(self, "source", source)
        object.__setattr__(self, "overrides", tuple(overrides))
        object.__setattr__(self, "warnings", tuple(warnings))
        object.__setattr__(self, "_raw", raw)

    def __reduce__(self):
        return (Case, (self._values, self.source, self.overrides, self.warnings, self._raw))

    def __repr__(self) -> str:
        return f"<Case {self.case.name!r} from {str(self.source) if self.source else 'dict'}>"

    def path(self, value: str) -> Path:
        """A file path the case gives (a motion file, a mesh), resolved against the case file's
        folder, as its rules read it."""
        return case_path(value, self.source)

    # ----------------------------------------------------------- creation
    @classmethod
    def from_dict(cls, data: dict, source: str | Path | None = None,
                  overrides: Iterable[str | Override] = ()) -> "Case":
        """Validate a nested dict (as read from TOML) like a case file."""
        src = Path(source) if source is not None else None
        if isinstance(data, dict) and _depth_exceeds(data):  # before deepcopy, which recurses
            return _build(data, src, [])  # raises the CaseError
        return _build(copy.deepcopy(data), src, [parse_override(o) for o in _as_list(overrides)])

    def with_overrides(self, overrides: Iterable[str | Override]) -> "Case":
        """A new Case with more ``KEY=VALUE`` overrides applied (after the existing ones)."""
        new = self.overrides + tuple(parse_override(o) for o in _as_list(overrides))
        return _build(copy.deepcopy(self._raw), self.source, list(new))

    # ------------------------------------------------------------- access
    def get(self, path: str) -> Any:
        """Value of a dotted key (``"resolution.dx"``) or table (``"physics.artificial"``)."""
        node: Any = self
        done = []
        for part in path.split("."):
            if not isinstance(node, Node):
                raise KeyError(f"{'.'.join(done)!r} is a value, not a table")
            if part not in node._values:
                cands = [k.path for k in _schema.iter_keys()] + [s.path for s in _schema.iter_sections()]
                hint = difflib.get_close_matches(path, cands, n=1)
                raise KeyError(f"no case key {path!r}" + (f"; did you mean {hint[0]!r}?" if hint else ""))
            node = node._values[part]
            done.append(part)
            if node is None:
                sec = _schema.find_section(".".join(done))
                raise KeyError(f"{path!r} does not apply to this case: [{sec.path}] is used only when "
                               f"{sec.when[0]} = {format_value(sec.when[1])}")
        return node

    # ------------------------------------------------------------- output
    def to_toml(self) -> str:
        """The resolved case as TOML text: every key that applies, with its value."""
        lines = ["# Resolved pysphysics case: every key with its effective value.",
                 _one_line(f"# source: {self.source if self.source else '(none)'}")]
        if self.overrides:
            lines.append("# overrides: " + " ".join(o.source for o in self.overrides))
        for w in self.warnings:
            lines.append(_one_line(f"# warning: {w}"))

        def emit(node: Node, sec: Section) -> None:
            lines.append("")
            lines.append(f"[{sec.path}]")
            rows = [(f"{k.name} = {format_value(node._values[k.name])}", k) for k in sec.keys.values()]
            width = max((len(r) for r, _ in rows), default=0)
            for text, k in rows:
                unit = f"[{k.unit}] " if k.unit != "-" else ""
                opts = f" ({' | '.join(format_value(c) for c in k.choices)})" if k.choices else ""
                lines.append(f"{text.ljust(width)}  # {unit}{k.doc}{opts}")
            for sub in sec.sections.values():
                child = node._values[sub.name]
                if child is not None:
                    emit(child, sub)

        for sec in SCHEMA.sections.values():
            child = self._values[sec.name]
            if child is not None:
                emit(child, sec)
        return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------
# loading
# --------------------------------------------------------------------------
def load_case(path: str | Path, overrides: Iterable[str | Override] = ()) -> Case:
    """Read, validate and resolve a case file.

    ``overrides`` are ``"section.key=VALUE"`` strings (``--set``) or
    :class:`Override` objects, applied in order after the file.  Raises
    :class:`CaseError` for every problem with the file or the overrides.
    """
    try:
        path = Path(path)
    except TypeError:
        raise CaseError(f"case file path must be a string or Path, got {path!r}") from None
    parsed = [parse_override(o) for o in _as_list(overrides)]
    return _build(_read_toml(path), path, parsed)


def _read_toml(path: Path) -> dict:
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise CaseError(_missing_file_message(path)) from None
    except IsADirectoryError:
        raise CaseError(f"case file '{path}' is a directory; give the path of a .toml file") from None
    except OSError as exc:
        raise CaseError(f"cannot read case file '{path}': {exc.strerror or exc}") from None
    except ValueError as exc:  # e.g. an embedded NUL character in the path
        raise CaseError(f"cannot read case file {str(path)!r}: {exc}") from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        raise CaseError(f"case file '{path}' is not UTF-8 text (bad byte at line {line}); "
                        f"TOML files must be UTF-8") from None
    try:
        return tomllib.loads(text)
    except RecursionError:
        raise CaseError(f"case file '{path}' is nested too deeply (arrays or inline tables inside "
                        f"each other); a case file needs at most 3 levels") from None
    except tomllib.TOMLDecodeError as exc:
        msg = str(exc).splitlines()[0] if str(exc) else "syntax error"
        lineno = getattr(exc, "lineno", None)
        m = re.search(r"at line (\d+), column (\d+)", msg)
        if lineno is None and m:
            lineno = int(m.group(1))
        shown = ""
        if lineno is not None:
            src_lines = text.splitlines()
            if 1 <= lineno <= len(src_lines):
                shown = f"; line {lineno} reads: {src_lines[lineno - 1].strip()!r}"
        raise CaseError(f"case file '{path}' is not valid TOML: {msg}{shown}") from None
    except ValueError as exc:  # not a TOMLDecodeError: e.g. an integer of more than 4300 digits
        raise CaseError(f"case file '{path}' cannot be read as TOML: {str(exc).split(';')[0]}") from None


def _missing_file_message(path: Path) -> str:
    msg = f"case file '{path}' does not exist"
    parent = path.parent
    if not parent.is_dir():
        return f"{msg} (folder '{parent}' does not exist either)"
    candidates = sorted(p.name for p in parent.glob("*.toml"))
    guess = None
    if path.suffix != ".toml" and path.with_suffix(".toml").name in candidates:
        guess = path.with_suffix(".toml").name
    else:
        stems = {Path(c).stem: c for c in candidates}
        close = difflib.get_close_matches(path.stem, list(stems), n=1)
        guess = stems[close[0]] if close else None
    if guess:
        return f"{msg}; did you mean '{parent / guess}'?"
    if candidates:
        shown = ", ".join(candidates[:8]) + (", ..." if len(candidates) > 8 else "")
        return f"{msg}; case files in '{parent}': {shown}"
    return msg


# --------------------------------------------------------------------------
# validation
# --------------------------------------------------------------------------
_FILE = "file"  # origin of a value read from the case file
_DEFAULT = "default"


class _Ctx:
    """Where values came from, for messages."""

    def __init__(self, source: Path | None):
        self.source = source
        self.origins: dict[str, Any] = {}  # dotted key -> _FILE | Override

    @property
    def file_label(self) -> str:
        return f"case file '{self.source}'" if self.source is not None else "case data"

    def label(self, origin: Any) -> str:
        if isinstance(origin, Override):
            return f"{origin.source} (applied to {self.file_label})"
        return self.file_label

    def error(self, origin: Any, text: str) -> CaseError:
        return CaseError(f"{self.label(origin)}: {text}")


def _did_you_mean(word: str, candidates: Iterable[str]) -> str | None:
    cands = list(candidates)
    low = {str(c).lower(): c for c in cands}
    if str(word).lower() in low:  # case only
        return low[str(word).lower()]
    close = difflib.get_close_matches(str(word), [str(c) for c in cands], n=1, cutoff=0.6)
    if close:
        return close[0]
    prefixed = [c for c in cands if str(c).startswith(str(word)) and str(word)]
    return prefixed[0] if len(prefixed) == 1 else None


def _join(prefix: str, name: str) -> str:
    return f"{prefix}.{name}" if prefix else name


def _unknown_name_message(sec: Section, name: str, value: Any) -> str:
    full = _join(sec.path, name)
    is_table = isinstance(value, dict)
    what = f"table [{full}]" if is_table else f"key '{full}'"
    given = "" if is_table else f" ({describe_value(value)})"
    local = _did_you_mean(name, sec.names())
    hint = None
    if local is not None:
        hint = _join(sec.path, local)
    else:
        # the same name elsewhere in the schema, e.g. 'dx' at the top level or in [fluid]
        pool = list(_schema.iter_sections()) if is_table else list(_schema.iter_keys())
        same = [x.path for x in pool if x.path and x.name == name]
        if not same:
            close = difflib.get_close_matches(name, sorted({x.name for x in pool if x.path}), n=1)
            same = [x.path for x in pool if close and x.path and x.name == close[0]]
        if len(same) == 1:
            hint = same[0]
    where = f"in {sec.title}" if sec.path else "at the top level"
    text = f"unknown {what}{given} {where}"
    if hint is not None:
        shown = f"[{hint}]" if _schema.find_section(hint) is not None else hint
        text += f"; did you mean '{shown}'?"
    else:
        text += "."
    valid = [f"[{_join(sec.path, s)}]" for s in sec.sections] if (is_table or not sec.path) else []
    valid += [k for k in sec.keys]
    if valid:
        text += f" Valid names {where}: {', '.join(valid)}."
    return text


def _key_problem(k: Key, value: Any) -> tuple[Any, str | None]:
    """(coerced value, None) or (None, message-without-source)."""
    desc = f" ({k.doc})" if k.doc else ""
    try:
        v = k.coerce(value)
    except TypeMismatch as exc:
        return None, f"{k.path} has the wrong type: expected {k.expected_type()}{desc}, {exc}"
    bad = k.violation(v)
    if bad is None:
        implausible = k.implausibility(v)
        if implausible is None:
            return v, None
        return None, (f"{k.path} = {format_value(v)} is physically implausible: expected "
                      f"{k.type_word()} {implausible}{desc}; pysphysics models water-like liquids "
                      f"under Earth-like gravity (the plausible ranges are listed in "
                      f"docs/case_reference.md)")
    if bad == "choice":
        opts = ", ".join(format_value(c) for c in k.choices)
        guess = _did_you_mean(v, list(k.choices)) if isinstance(v, str) else None
        text = f"{k.path} = {format_value(v)} is not a valid choice: expected one of {opts}"
        if guess is not None:
            text += f"; did you mean '{guess}'?"
        return None, text
    what = "is not allowed" if k.type is str else "is out of range"
    return None, f"{k.path} = {format_value(v)} {what}: expected {k.type_word()} {bad}{desc}"


def _walk_file(ctx: _Ctx, sec: Section, table: dict, given: dict[str, Any],
               replaced: frozenset[str] = frozenset()) -> None:
    """Check the file's tables and keys; ``replaced`` keys are overridden by
    --set, so their file values only need to be in the right place."""
    for name, value in table.items():
        full = _join(sec.path, name)
        if name in sec.keys and full in replaced and not isinstance(value, dict):
            continue
        if name in sec.keys:
            k = sec.keys[name]
            if isinstance(value, dict):
                raise ctx.error(_FILE, f"{full} must be a value ({k.expected_type()}), "
                                       f"not a table: write {full.rsplit('.', 1)[-1]} = ... inside [{sec.path}]")
            v, problem = _key_problem(k, value)
            if problem:
                raise ctx.error(_FILE, problem)
            given[full] = v
            ctx.origins[full] = _FILE
        elif name in sec.sections:
            sub = sec.sections[name]
            if not isinstance(value, dict):
                kind = "an array of tables [[...]]" if isinstance(value, list) and value and all(
                    isinstance(x, dict) for x in value) else describe_value(value)
                raise ctx.error(_FILE, f"[{full}] must be a table (with keys "
                                       f"{', '.join(sub.names())}), got {kind}")
            _walk_file(ctx, sub, value, given, replaced)
        else:
            raise ctx.error(_FILE, _unknown_name_message(sec, name, value))


def _apply_override(ctx: _Ctx, ov: Override, given: dict[str, Any]) -> None:
    k = _schema.find_key(ov.key)
    if k is None:
        sec = _schema.find_section(ov.key)
        if sec is not None:
            example = next(iter(sec.keys), None)
            hint = f", e.g. --set {ov.key}.{example}=..." if example else ""
            raise ctx.error(ov, f"'{ov.key}' is a table, not a key; set one of its keys{hint}")
        leafs = [x.path for x in _schema.iter_keys()]
        guess = difflib.get_close_matches(ov.key, leafs, n=1, cutoff=0.6)
        if not guess:
            last = ov.key.rsplit(".", 1)[-1]
            same = [p for p in leafs if p.rsplit(".", 1)[-1] == last]
            guess = same[:1] if len(same) == 1 else []
        text = f"unknown key '{ov.key}' (value {format_value(ov.value)})"
        text += f"; did you mean '{guess[0]}'?" if guess else "; keys are full dotted paths like 'resolution.dx'"
        raise ctx.error(ov, text)
    value = ov.value
    if k.type is str and not isinstance(value, str):
        value = ov.text  # --set case.name=2024 means the string "2024"
    v, problem = _key_problem(k, value)
    if problem:
        raise ctx.error(ov, problem)
    given[ov.key] = v
    ctx.origins[ov.key] = ov


class _Values:
    """What a cross-field rule sees."""

    def __init__(self, ctx: _Ctx, values: dict[str, Any]):
        self._ctx, self._values = ctx, values
        self.warnings: list[str] = []

    def __getitem__(self, path: str) -> Any:
        return self._values[path]

    def ref(self, path: str) -> str:
        k = _schema.find_key(path)
        unit = f" {k.unit}" if k is not None and k.unit != "-" else ""
        origin = self._ctx.origins.get(path, _DEFAULT)
        return (f"{path} = {format_value(self._values[path])}{unit}"
                f"{_origin_note(k, origin, self._values.__getitem__)}")

    def fail(self, message: str, *keys: str) -> None:
        raise RuleViolation(message, keys)

    def path(self, value: str) -> Path:
        """A file path given in the case, resolved against the case file's folder."""
        return case_path(value, self._ctx.source)

    def warn(self, message: str) -> None:
        self.warnings.append(message)


def _build(raw: Any, source: Path | None, overrides: list[Override]) -> Case:
    ctx = _Ctx(source)
    if not isinstance(raw, dict):
        raise CaseError(f"{ctx.file_label}: expected a table of case sections, got {describe_value(raw)}")
    if _depth_exceeds(raw):
        raise CaseError(f"{ctx.file_label}: tables or arrays are nested more than {MAX_DEPTH} levels "
                        f"deep; a case file needs at most 3")
    given: dict[str, Any] = {}
    _walk_file(ctx, SCHEMA, raw, given, frozenset(o.key for o in overrides))
    for ov in overrides:
        _apply_override(ctx, ov, given)

    values = {k.path: k.default for k in _schema.iter_keys()}
    values.update(given)
    for k in _schema.iter_keys():  # defaults that follow another key (physics.precision)
        if k.default_from is not None and k.path not in given:
            values[k.path] = k.default_for(values)

    # which tables apply (parents come before children in iter_sections)
    active: dict[str, bool] = {}
    reason: dict[str, Section] = {}  # inactive section -> the section whose `when` failed
    for sec in _schema.iter_sections():
        parent = sec.path.rsplit(".", 1)[0] if "." in sec.path else ""
        if not sec.path:
            active[""] = True
            continue
        if not active[parent]:
            active[sec.path] = False
            reason[sec.path] = reason[parent]
        elif sec.when is not None and values[sec.when[0]] != sec.when[1]:
            active[sec.path] = False
            reason[sec.path] = sec
        else:
            active[sec.path] = True

    warnings: list[str] = []
    ignored_tables: set[str] = set()
    for path in list(given):
        sec_path = path.rsplit(".", 1)[0]
        if active[sec_path]:
            continue
        why = reason[sec_path]
        sel, opt = why.when
        sel_origin = ctx.origins.get(sel, _DEFAULT)
        origin = ctx.origins[path]
        sel_text = f"{sel} = {format_value(values[sel])}"
        if sel_origin == _DEFAULT:
            sel_text += " (the default)"
        elif isinstance(sel_origin, Override):
            sel_text += f" (from {sel_origin.source})"
        if origin == _FILE and isinstance(sel_origin, Override):
            if why.path not in ignored_tables:
                ignored_tables.add(why.path)
                warnings.append(f"table [{why.path}] of {ctx.file_label} is ignored because "
                                f"{sel_origin.source} selects {format_value(values[sel])}")
            del given[path]
            continue
        if origin == _FILE:
            text = (f"table [{why.path}] is used only when {sel} = {format_value(opt)}, but this case has "
                    f"{sel_text}, so '{path}' = {format_value(given[path])} would have no effect; remove "
                    f"the [{why.path}] table or set {sel} = {format_value(opt)}")
        else:
            text = (f"'{path}' would have no effect: [{why.path}] is used only when {sel} = "
                    f"{format_value(opt)}, but this case has {sel_text}; also give --set {sel}={opt}")
        raise ctx.error(origin, text)

    # cross-field rules of the tables that apply
    view = _Values(ctx, values)
    for sec in _schema.iter_sections():
        if not active[sec.path]:
            continue
        for rule in sec.rules:
            try:
                rule(view)
            except RuleViolation as exc:
                ovs = [ctx.origins[k] for k in exc.keys if isinstance(ctx.origins.get(k), Override)]
                if ovs:
                    # dedupe by text: an Override holding an array value is not hashable
                    label = (", ".join(dict.fromkeys(o.source for o in ovs))
                             + f" (applied to {ctx.file_label})")
                else:
                    label = ctx.file_label
                raise CaseError(f"{label}: {exc.message}") from None
    warnings.extend(view.warnings)

    def node(sec: Section) -> Node:
        vals: dict[str, Any] = {k.name: values[k.path] for k in sec.keys.values()}
        for sub in sec.sections.values():
            vals[sub.name] = node(sub) if active[sub.path] else None
        return Node(sec.path, vals)

    top = {sec.name: (node(sec) if active[sec.path] else None) for sec in SCHEMA.sections.values()}
    return Case(top, source, overrides, warnings, raw)


# --------------------------------------------------------------------------
# errors found after loading (checks that need the built scene)
# --------------------------------------------------------------------------
def _origin(case: Case, path: str) -> Any:
    """Where the value of ``path`` in a loaded case came from: the last ``--set`` of it (an
    :class:`Override`), the case file (``"file"``) or the default (``"default"``)."""
    for ov in reversed(case.overrides):
        if ov.key == path:
            return ov
    table: Any = case._raw
    for part in path.split("."):
        if not isinstance(table, dict) or part not in table:
            return _DEFAULT
        table = table[part]
    return _FILE


def value_origin(case: Case, path: str) -> Any:
    """Where the value of key ``path`` of a loaded case came from: ``"default"`` (the case does
    not set it: the schema's default, or the one its ``default_from`` key gives), ``"file"`` (the
    case file) or the :class:`Override` that set it last (``--set``, ``--backend``)."""
    return _origin(case, path)


def _origin_note(k: Key | None, origin: Any, value_of) -> str:
    """`` (the default)``, `` (the default with run.backend = "cuda")``, `` (from --set ...)``
    or ``""`` (the case file) for a key whose value came from ``origin``; ``value_of(path)``
    reads the case's values."""
    if origin == _DEFAULT:
        if k is not None and k.default_from is not None:
            selector = k.default_from[0]
            return f" (the default with {selector} = {format_value(value_of(selector))})"
        return " (the default)"
    if isinstance(origin, Override):
        return f" (from {origin.source})"
    return ""


def value_ref(case: Case, path: str) -> str:
    """``'resolution.dx = 0.02 m (the default)'``: a key of a loaded case, its value, its unit and
    where it came from, as the loader's own messages write it."""
    k = _schema.find_key(path)
    unit = f" {k.unit}" if k is not None and k.unit != "-" else ""
    return (f"{path} = {format_value(case.get(path))}{unit}"
            f"{_origin_note(k, _origin(case, path), case.get)}")


def case_error(case: Case, message: str, *keys: str) -> CaseError:
    """A :class:`CaseError` about a loaded case, labelled like the loader's: the ``--set``
    overrides among ``keys`` (the keys the message is about) and the case file, e.g.
    ``"--set time.cfl=1e-9 (applied to case file 'cases/dambreak_2d.toml'): <message>"``."""
    ctx = _Ctx(Path(case.source) if case.source is not None else None)
    ovs = [o for o in (_origin(case, k) for k in keys) if isinstance(o, Override)]
    if ovs:
        label = (", ".join(dict.fromkeys(o.source for o in ovs)) + f" (applied to {ctx.file_label})")
    else:
        label = ctx.file_label
    return CaseError(f"{label}: {message}")

"""The meta-schema of case files: what a key and a table are, how values are typed, checked and
written, and how a tree of declarations is walked and checked.

:class:`Key` (a key with its type, unit, default, doc, bounds, plausible range and choices) and
:class:`Section` (a table of keys and sub-tables, with its cross-field rules and the option that
selects it) are declared with :func:`key` and :func:`section`; :func:`assemble` gives every node its
dotted path and checks the declarations are consistent. Nothing here knows a pysphysics key: the
declarations are :mod:`pysphysics.io.schema`, the domain rules :mod:`pysphysics.io.rules`.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Any, Callable, Iterator

from ..registry import Registry

#: TOML integers are 64-bit (the parser accepts more; the loader does not)
INT64_MIN, INT64_MAX = -(2**63), 2**63 - 1

_NAME_RE = re.compile(r"^[a-z][a-z0-9_]*$")


# --------------------------------------------------------------------------
# value types
# --------------------------------------------------------------------------
@dataclass(frozen=True)
class FloatVector:
    """Type of a key holding an array of floats (optionally of fixed length)."""

    length: int | None = None

    def __str__(self) -> str:
        return f"float[{self.length}]" if self.length else "float[]"


_TYPE_NAMES = {str: "str", int: "int", float: "float", bool: "bool"}


class TypeMismatch(Exception):
    """Raised by :meth:`Key.coerce` when a value has the wrong type."""


class RuleViolation(Exception):
    """Raised by a cross-field rule; ``keys`` are the dotted keys involved."""

    def __init__(self, message: str, keys: tuple[str, ...] = ()):
        super().__init__(message)
        self.message = message
        self.keys = tuple(keys)


def format_value(value: Any) -> str:
    """Render a value the way it is written in TOML (strings double-quoted)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        out = ['"']
        for ch in value:
            if ch == '"':
                out.append('\\"')
            elif ch == "\\":
                out.append("\\\\")
            elif ch == "\n":
                out.append("\\n")
            elif ch == "\t":
                out.append("\\t")
            elif ord(ch) < 0x20 or ord(ch) == 0x7F:
                out.append(f"\\u{ord(ch):04x}")
            else:
                out.append(ch)
        out.append('"')
        return "".join(out)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, int):
        if value.bit_length() > 256:  # str() refuses > 4300 digits; messages need no more than this
            digits = int(value.bit_length() * math.log10(2)) + 1
            return f"{'-' if value < 0 else ''}<integer of about {digits} digits>"
        return str(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(format_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k} = {format_value(v)}" for k, v in value.items()) + "}"
    return str(value)  # dates and times


def describe_value(value: Any) -> str:
    """'the string "abc"', 'the integer 3', ... for error messages."""
    shown = format_value(value)
    if len(shown) > 60:
        shown = shown[:57] + "..."
    if isinstance(value, bool):
        kind = "the boolean"
    elif isinstance(value, str):
        kind = "the string"
    elif isinstance(value, int):
        kind = "the integer"
    elif isinstance(value, float):
        kind = "the float"
    elif isinstance(value, (list, tuple)):
        kind = "the array"
    elif isinstance(value, dict):
        kind = "the table"
    else:
        kind = "the date/time"
    return f"{kind} {shown}"


def format_number(x: float) -> str:
    """Compact number for messages: 2.0 -> '2', 0.068 -> '0.068'."""
    if isinstance(x, int) and not isinstance(x, bool):
        return str(x)
    return f"{x:.6g}"


# --------------------------------------------------------------------------
# declarations
# --------------------------------------------------------------------------
@dataclass
class Key:
    """One case key.  Build it with :func:`key`."""

    name: str
    type: Any  # str, int, float, bool or FloatVector
    default: Any
    unit: str = "-"
    doc: str = ""
    choices: dict[Any, str] | None = None  # option -> one-line description
    gt: float | None = None
    ge: float | None = None
    lt: float | None = None
    le: float | None = None
    pattern: str | None = None
    pattern_doc: str = ""
    only_3d: bool = False
    #: (low, high) physically plausible range, inclusive, either end None: tighter than the hard
    #: bounds above (which say what the arithmetic needs); the ranges are declared before SCHEMA
    plausible: tuple[float | None, float | None] | None = None
    #: a default that follows another key: ``(that key's dotted path, function of its value)``;
    #: ``default`` is then the default when that key keeps its own (see :meth:`default_for`)
    default_from: tuple[str, Callable[[Any], Any]] | None = None
    path: str = ""  # full dotted path, set when the schema is assembled

    # ------------------------------------------------------------- default
    def default_for(self, values: dict[str, Any]) -> Any:
        """The default of this key in a case whose values (dotted path -> value) are ``values``:
        ``default``, or what ``default_from`` makes of the value of the key it follows."""
        if self.default_from is None:
            return self.default
        selector, rule = self.default_from
        return rule(values[selector])

    # ---------------------------------------------------------------- type
    @property
    def type_name(self) -> str:
        return _TYPE_NAMES.get(self.type, None) or str(self.type)

    def expected_type(self) -> str:
        """'a number (float) in m', 'an integer', ... for messages."""
        unit = "" if self.unit == "-" else f" in {self.unit}"
        if self.type is float:
            return f"a number (float){unit}"
        if self.type is int:
            return "an integer"
        if self.type is bool:
            return "true or false"
        if self.type is str:
            return "a string in double quotes"
        n = f"{self.type.length} " if self.type.length else ""
        return f"an array of {n}numbers{unit}"

    def type_word(self) -> str:
        """'a number', 'an integer', ... (prefix of range expectations)."""
        if self.type is int:
            return "an integer"
        if self.type is str:
            return "a string of"
        if isinstance(self.type, FloatVector):
            return "numbers"
        return "a number"

    def coerce(self, value: Any) -> Any:
        """Return ``value`` converted to this key's type or raise TypeMismatch.

        Integers are accepted for floats (1 -> 1.0); floats are never accepted
        for integers; booleans are never numbers.  The TypeMismatch text starts
        with 'got <value>'.
        """
        t = self.type
        got = f"got {describe_value(value)}"
        if t is bool:
            if isinstance(value, bool):
                return value
        elif t is str:
            if isinstance(value, str):
                return value
        elif t is int:
            if isinstance(value, int) and not isinstance(value, bool):
                if not INT64_MIN <= value <= INT64_MAX:
                    raise TypeMismatch(f"{got}, outside the 64-bit integer range of TOML")
                return value
            if isinstance(value, float) and value.is_integer():
                raise TypeMismatch(f"{got}; write {int(value)} (no decimal point)")
        elif t is float:
            if isinstance(value, int) and not isinstance(value, bool):
                if not INT64_MIN <= value <= INT64_MAX:
                    raise TypeMismatch(f"{got}, outside the 64-bit integer range of TOML")
                return float(value)
            if isinstance(value, float):
                if not math.isfinite(value):
                    raise TypeMismatch(f"{got}; the value must be finite")
                return value
        elif isinstance(t, FloatVector):
            if isinstance(value, (list, tuple)):
                out = []
                for item in value:
                    if isinstance(item, bool) or not isinstance(item, (int, float)):
                        raise TypeMismatch(f"{got}, whose element {describe_value(item)} is not a number")
                    if isinstance(item, int) and not INT64_MIN <= item <= INT64_MAX:
                        raise TypeMismatch(f"{got}, whose element {describe_value(item)} is outside "
                                           f"the 64-bit integer range of TOML")
                    if not math.isfinite(item):
                        raise TypeMismatch(f"{got}; all elements must be finite")
                    out.append(float(item))
                if t.length is not None and len(out) != t.length:
                    raise TypeMismatch(f"{got} with {len(out)} elements; {t.length} are required")
                return tuple(out)
        hint = ""
        if isinstance(value, str) and (t in (int, float) or isinstance(t, FloatVector)):
            hint = "; write numbers without quotes"
        elif isinstance(value, bool) and t in (int, float):
            hint = "; true/false are not numbers"
        raise TypeMismatch(f"{got}{hint}")

    # ---------------------------------------------------------- constraints
    def allowed(self, with_unit: bool = True) -> str:
        """Human description of the allowed values ('> 0 m', '1 to 3', ...)."""
        if self.choices is not None:
            return ", ".join(format_value(c) for c in self.choices)
        parts = []
        lo = (">", self.gt) if self.gt is not None else (">=", self.ge) if self.ge is not None else None
        hi = ("<", self.lt) if self.lt is not None else ("<=", self.le) if self.le is not None else None
        if lo and hi and lo[0] == ">=" and hi[0] == "<=":
            parts.append(f"{format_number(lo[1])} to {format_number(hi[1])}")
        else:
            if lo:
                parts.append(f"{lo[0]} {format_number(lo[1])}")
            if hi:
                parts.append(f"{hi[0]} {format_number(hi[1])}")
        if self.pattern is not None:
            parts.append(self.pattern_doc or f"matching {self.pattern}")
        if isinstance(self.type, FloatVector) and self.type.length:
            parts.append(f"{self.type.length} elements")
        text = " and ".join(parts)
        if text and with_unit and self.unit != "-" and self.choices is None and self.pattern is None:
            text += f" {self.unit}"
        return text

    def violation(self, value: Any) -> str | None:
        """None if ``value`` (already coerced) satisfies the constraints, else
        the expectation it breaks ('a number > 0 m')."""
        if self.choices is not None:
            return None if value in self.choices else "choice"
        items = value if isinstance(value, tuple) else (value,)
        for x in items:
            if isinstance(x, (int, float)) and not isinstance(x, bool):
                if (self.gt is not None and not x > self.gt) or (
                    self.ge is not None and not x >= self.ge) or (
                    self.lt is not None and not x < self.lt) or (
                    self.le is not None and not x <= self.le):
                    return self.allowed()
        if self.pattern is not None and isinstance(value, str):
            if not re.fullmatch(self.pattern, value):
                return self.allowed()
        return None

    def plausible_range(self, with_unit: bool = True) -> str:
        """The plausible range as text ('1 to 100000 kg/m^3', '<= 10'), '' when none is declared."""
        if self.plausible is None:
            return ""
        lo, hi = self.plausible
        if lo is not None and hi is not None:
            text = f"{format_number(lo)} to {format_number(hi)}"
        elif lo is not None:
            text = f">= {format_number(lo)}"
        else:
            text = f"<= {format_number(hi)}"
        return text + (f" {self.unit}" if with_unit and self.unit != "-" else "")

    def implausibility(self, value: Any) -> str | None:
        """None if ``value`` (already coerced, within the hard bounds) lies in the plausible range,
        else that range as text (the expectation it breaks)."""
        if self.plausible is None:
            return None
        lo, hi = self.plausible
        for x in value if isinstance(value, tuple) else (value,):
            if isinstance(x, (int, float)) and not isinstance(x, bool):
                if (lo is not None and x < lo) or (hi is not None and x > hi):
                    return self.plausible_range()
        return None


def key(name: str, type_: Any, default: Any, unit: str | None = None, doc: str = "",
        **constraints) -> Key:
    """Declare a key.  ``constraints``: choices, gt, ge, lt, le, pattern,
    pattern_doc, only_3d, plausible, default_from.

    ``gt/ge/lt/le`` are the hard bounds, what the arithmetic needs (a density > 0);
    ``plausible=(low, high)`` (either may be None) the physically plausible range inside them,
    for the water-like free-surface flows the solver is made for (a density of 1 to 1e5 kg/m^3).
    The loader refuses a value outside either, with its own message; both appear in the
    reference documentation.

    ``default_from=("run.backend", rule)``: when the case does not set the key, its value is
    ``rule(value of run.backend)`` (a choice-key selector; ``default`` must be what ``rule`` gives
    for the selector's own default). A value the case gives always wins.

    A number key (float or array of floats) must state its unit, "-" when it is dimensionless: a
    missing unit is a declaration error, so no physical quantity reaches the reference unitless.
    """
    if unit is None:
        if type_ is float or isinstance(type_, FloatVector):
            raise ValueError(f"schema: key {name!r} is a number: declare its unit (\"-\" if it "
                             f"is dimensionless)")
        unit = "-"
    if not doc:
        raise ValueError(f"schema: key {name!r} needs a one-line description")
    choices = constraints.pop("choices", None)
    if choices is not None and not isinstance(choices, dict):
        choices = {c: "" for c in choices}
    return Key(name, type_, default, unit, doc, choices=choices, **constraints)


def method_key(registry: Registry, **constraints) -> Key:
    """The key that selects a method of ``registry`` (``physics.kernel``): its name is the last part
    of the registry's key, its choices the registry's methods with their summaries
    (``constraints``: more of :func:`key`'s, e.g. ``default_from``)."""
    return key(registry.key.rsplit(".", 1)[-1], str, registry.default, doc=registry.doc,
               choices=registry.choices(), **constraints)


def method_tables(registry: Registry) -> list[Section]:
    """The parameter tables of ``registry``'s methods (``[physics.artificial]``), each used only
    when its method is selected; the keys, defaults, units and bounds are the methods' own."""
    return [section(m.name, m.table_doc,
                    *(key(p.name, p.type, p.default, p.unit, p.doc, **p.bounds)
                      for p in m.parameters),
                    when=(registry.key, m.name))
            for m in registry if m.parameters]


Rule = Callable[[Any], None]


@dataclass
class Section:
    """A TOML table.  Build it with :func:`section`."""

    name: str
    doc: str
    keys: dict[str, Key]
    sections: dict[str, "Section"]
    when: tuple[str, Any] | None = None  # (selector key path, option)
    rules: tuple[Rule, ...] = ()
    path: str = ""  # dotted path, "" for the root

    @property
    def title(self) -> str:
        return f"[{self.path}]" if self.path else "the top level"

    def names(self) -> list[str]:
        return list(self.keys) + list(self.sections)


def section(name: str, doc: str, *children: Key | Section, when: tuple[str, Any] | None = None,
            rules: tuple[Rule, ...] | list[Rule] = ()) -> Section:
    """Declare a table holding ``children`` (keys and sub-tables, in order).

    ``when=("physics.viscosity", "artificial")`` makes the table apply only
    when that key has that value (a method's parameter table, a generator's
    geometry).  ``rules`` are cross-field checks run when the table applies.
    """
    keys: dict[str, Key] = {}
    subs: dict[str, Section] = {}
    for child in children:
        target = keys if isinstance(child, Key) else subs
        if child.name in keys or child.name in subs:
            raise ValueError(f"schema: duplicate name {child.name!r} in section {name!r}")
        target[child.name] = child
    return Section(name, doc, keys, subs, when=when, rules=tuple(rules))


# --------------------------------------------------------------------------
# walking and self-check
# --------------------------------------------------------------------------
def iter_sections(root: Section) -> Iterator[Section]:
    """All sections depth-first, parents before children (root first)."""
    yield root
    for sub in root.sections.values():
        yield from iter_sections(sub)


def iter_keys(root: Section) -> Iterator[Key]:
    for sec in iter_sections(root):
        yield from sec.keys.values()


def find_key(path: str, root: Section) -> Key | None:
    *secs, name = path.split(".")
    sec = find_section(".".join(secs), root)
    return None if sec is None else sec.keys.get(name)


def find_section(path: str, root: Section) -> Section | None:
    sec = root
    for part in path.split(".") if path else []:
        sec = sec.sections.get(part)
        if sec is None:
            return None
    return sec


#: attribute names of the Case object that sections must not shadow
RESERVED_NAMES = frozenset({"source", "overrides", "warnings", "get", "to_dict", "to_toml",
                            "with_overrides", "from_dict", "path"})


def assemble(root: Section) -> Section:
    """Set dotted paths and check the declarations are consistent."""

    def walk(sec: Section, prefix: str) -> None:
        sec.path = prefix
        for k in sec.keys.values():
            k.path = f"{prefix}.{k.name}" if prefix else k.name
        for sub in sec.sections.values():
            walk(sub, f"{prefix}.{sub.name}" if prefix else sub.name)

    walk(root, "")
    if root.keys:
        raise ValueError("schema: keys must be inside a section")
    for sec in iter_sections(root):
        if sec.path and sec.path.split(".")[0] in RESERVED_NAMES:
            raise ValueError(f"schema: section name {sec.name!r} is reserved")
        for name in sec.names():
            if not _NAME_RE.match(name):
                raise ValueError(f"schema: {name!r} is not a bare lower-case TOML key")
        for k in sec.keys.values():
            try:
                if k.coerce(k.default) != k.default or type(k.coerce(k.default)) is not type(k.default):
                    raise TypeMismatch("default is not of the key's type")
            except TypeMismatch as exc:
                raise ValueError(f"schema: bad default for {k.path}: {exc}") from None
            if k.violation(k.default) is not None:
                raise ValueError(f"schema: default of {k.path} breaks its constraints")
            if k.implausibility(k.default) is not None:
                raise ValueError(f"schema: default of {k.path} is outside its plausible range")
            if k.plausible is not None and (len(k.plausible) != 2 or k.plausible == (None, None)):
                raise ValueError(f"schema: plausible of {k.path} must be (low, high), one may be None")
            if k.default_from is not None:
                _check_default_from(k, root)
        if sec.when is not None:
            sel = find_key(sec.when[0], root)
            if sel is None or sel.choices is None or sec.when[1] not in sel.choices:
                raise ValueError(f"schema: [{sec.path}] when={sec.when!r} is not a choice of a key")
    return root


def _check_default_from(k: Key, root: Section) -> None:
    """A key whose default follows another: that key is a choice key with a fixed default, and
    every one of its choices gives this key a valid default (its own for the selector's)."""
    selector, rule = k.default_from
    sel = find_key(selector, root)
    if sel is None or sel.choices is None or sel.default_from is not None:
        raise ValueError(f"schema: default_from of {k.path} names {selector!r}, which is not a "
                         f"choice key with a fixed default")
    if rule(sel.default) != k.default:
        raise ValueError(f"schema: the default of {k.path} is not what default_from gives for "
                         f"{selector} = {format_value(sel.default)}")
    for choice in sel.choices:
        value = rule(choice)
        try:
            ok = k.coerce(value) == value and k.violation(value) is None
        except TypeMismatch:
            ok = False
        if not ok:
            raise ValueError(f"schema: default_from of {k.path} gives {value!r} for {selector} = "
                             f"{format_value(choice)}, not a valid value")


def markdown_cell(text: str) -> str:
    """``text`` safe inside a Markdown table cell."""
    return text.replace("|", "\\|").replace("<", "&lt;")

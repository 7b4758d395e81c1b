"""Declaration of every key of a pysphysics case file.

This module is THE one place where case keys live.  Each key is declared
once, with its type, unit, default, one-line description and constraints;
the loader (:mod:`pysphysics.io.casefile`), the resolved-case writer and the
reference documentation (``docs/case_reference.md``) are all derived from
these declarations.

Adding things
-------------
* A new key: add a :func:`key` line to its :func:`section`.
* A new method with parameters (a new viscosity model, integrator, ...):
  add the option to the ``choices`` of the selecting key and declare its
  parameter table right after it, as a sub-section with
  ``when=("physics.viscosity", "my_model")``.
* A new case generator: add it to ``case.generator`` and declare a top-level
  section with ``when=("case.generator", "my_generator")``, plus its
  cross-field rules (``rules=[...]``).
* A cross-field rule is a function ``rule(v)`` that reads resolved values
  with ``v["section.key"]``, formats references with ``v.ref("section.key")``
  and calls ``v.fail(message, *keys)`` (error) or ``v.warn(message)``.  Its
  docstring's first line appears in the reference documentation.

Regenerate the documentation with::

    python -m pysphysics.io.schema > docs/case_reference.md
"""

from __future__ import annotations

import math
import os
import re
import sys
from dataclasses import dataclass
from typing import Any, Callable, Iterator

from ..kernel_support import SUPPORT_RADIUS

__all__ = [
    "Key",
    "Section",
    "FloatVector",
    "RuleViolation",
    "SCHEMA",
    "MIN_PARTICLES_ACROSS",
    "key",
    "section",
    "iter_sections",
    "iter_keys",
    "find_key",
    "find_section",
    "format_value",
    "describe_value",
    "min_wall_layers",
    "available_memory_bytes",
    "estimate_particles",
    "BYTES_PER_PARTICLE",
    "MAX_PARTICLES",
    "MAX_PARTICLE_STEPS",
    "THROUGHPUT",
    "reference_markdown",
]

#: a water dimension must span at least this many particle spacings
MIN_PARTICLES_ACROSS = 4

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


def _num(x: float) -> str:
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
    path: str = ""  # full dotted path, set when the schema is assembled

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
            parts.append(f"{_num(lo[1])} to {_num(hi[1])}")
        else:
            if lo:
                parts.append(f"{lo[0]} {_num(lo[1])}")
            if hi:
                parts.append(f"{hi[0]} {_num(hi[1])}")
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
            text = f"{_num(lo)} to {_num(hi)}"
        elif lo is not None:
            text = f">= {_num(lo)}"
        else:
            text = f"<= {_num(hi)}"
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
    pattern_doc, only_3d, plausible.

    ``gt/ge/lt/le`` are the hard bounds, what the arithmetic needs (a density > 0);
    ``plausible=(low, high)`` (either may be None) the physically plausible range inside them,
    for the water-like free-surface flows the solver is made for (a density of 1 to 1e5 kg/m^3).
    The loader refuses a value outside either, with its own message; both appear in the
    reference documentation.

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
# cross-field rules
# --------------------------------------------------------------------------
def _rule_dambreak_fits(v) -> None:
    """The water column must fit inside the tank: column_width <= tank_length, column_height < tank_height, and in 3D column_depth <= tank_width."""
    if v["dambreak.column_x"] + v["dambreak.column_width"] > v["dambreak.tank_length"] * (1 + 1e-12):
        where = ("the column stands against the left wall" if v["dambreak.column_x"] == 0 else
                 f"the column starts at {v.ref('dambreak.column_x')}")
        v.fail(f"the water column is longer than the tank: {v.ref('dambreak.column_width')} is greater "
               f"than {v.ref('dambreak.tank_length')}; {where} and must fit inside the tank",
               "dambreak.column_width", "dambreak.tank_length", "dambreak.column_x")
    if v["dambreak.column_height"] >= v["dambreak.tank_height"]:
        v.fail(f"the water column is not lower than the tank walls: {v.ref('dambreak.column_height')} "
               f"must be less than {v.ref('dambreak.tank_height')}",
               "dambreak.column_height", "dambreak.tank_height")
    if v["case.dimensions"] == 3 and v["dambreak.column_depth"] > v["dambreak.tank_width"]:
        v.fail(f"in this 3D case the water column is wider than the tank: "
               f"{v.ref('dambreak.column_depth')} is greater than {v.ref('dambreak.tank_width')}",
               "dambreak.column_depth", "dambreak.tank_width")


def _rule_dambreak_obstacles(v) -> None:
    """Obstacles come as 4 (2D) or 6 (3D) numbers per box, each min < max, inside the tank, not overlapping the water column, and each side at least as thick as the wall layers (layers * dx), so fluid on one side does not feel the other through it."""
    obs = v["dambreak.obstacles"]
    if not obs:
        return
    dim = v["case.dimensions"]
    per = 2 * dim
    names = ["x", "y", "z"] if dim == 3 else ["x", "z"]
    if len(obs) % per:
        v.fail(f"{v.ref('dambreak.obstacles')} has {len(obs)} values: each box takes {per} "
               f"({', '.join(f'{n}min, {n}max' for n in names)}) in {dim}D", "dambreak.obstacles",
               "case.dimensions")
    tank = [v["dambreak.tank_length"]] + ([v["dambreak.tank_width"]] if dim == 3 else []) + [
        v["dambreak.tank_height"]]
    col_lo = [v["dambreak.column_x"]] + [0.0] * (dim - 1)
    col_hi = [v["dambreak.column_x"] + v["dambreak.column_width"]] + (
        [v["dambreak.column_depth"]] if dim == 3 else []) + [v["dambreak.column_height"]]
    hf, dx = v["resolution.h_factor"], v["resolution.dx"]
    thick = (v["boundaries.layers"] or min_wall_layers(hf, v["physics.kernel"])) * dx
    for b in range(len(obs) // per):
        box = obs[b * per:(b + 1) * per]
        lo, hi = box[0::2], box[1::2]
        label = f"obstacle {b + 1} of {v.ref('dambreak.obstacles')}"
        for n, a, c, t in zip(names, lo, hi, tank):
            if not a < c:
                v.fail(f"{label}: {n}min = {_num(a)} must be less than {n}max = {_num(c)}",
                       "dambreak.obstacles")
            if a < 0 or c > t * (1 + 1e-12):
                v.fail(f"{label} reaches outside the tank along {n} (0 to {_num(t)} m)",
                       "dambreak.obstacles")
            if c - a < thick * (1 - 1e-9):
                v.fail(f"{label} is {_num(c - a)} m thick along {n}, thinner than the wall layers "
                       f"({_num(thick)} m = layers * dx): fluid on one side would feel the fluid on "
                       f"the other through it; make it thicker or refine resolution.dx",
                       "dambreak.obstacles", "resolution.dx")
        if all(a < ch and c > cl for a, c, cl, ch in zip(lo, hi, col_lo, col_hi)):
            v.fail(f"{label} overlaps the water column", "dambreak.obstacles",
                   "dambreak.column_x", "dambreak.column_width")


def _check_resolved(v, paths: list[str]) -> None:
    dx = v["resolution.dx"]
    for p in paths:
        n = v[p] / dx
        if n < MIN_PARTICLES_ACROSS * (1.0 - 1e-9):
            v.fail(f"{v.ref('resolution.dx')} is too coarse for the geometry: {v.ref(p)} is only "
                   f"{n:.3g} particle spacings, at least {MIN_PARTICLES_ACROSS} are needed; use "
                   f"resolution.dx <= {_num(v[p] / MIN_PARTICLES_ACROSS)} m", "resolution.dx", p)


def _rule_dambreak_resolution(v) -> None:
    """dx must resolve the water: column_width, column_height (and column_depth in 3D) must each span at least 4 particle spacings."""
    paths = ["dambreak.column_width", "dambreak.column_height"]
    if v["case.dimensions"] == 3:
        paths.append("dambreak.column_depth")
    _check_resolved(v, paths)


def _rule_still_water_fits(v) -> None:
    """The water must stay below the top of the walls: water_depth < tank_height."""
    if v["still_water.water_depth"] >= v["still_water.tank_height"]:
        v.fail(f"the water is not lower than the tank walls: {v.ref('still_water.water_depth')} must "
               f"be less than {v.ref('still_water.tank_height')}",
               "still_water.water_depth", "still_water.tank_height")


def _rule_still_water_resolution(v) -> None:
    """dx must resolve the water: water_depth, tank_length (and tank_width in 3D) must each span at least 4 particle spacings."""
    paths = ["still_water.water_depth", "still_water.tank_length"]
    if v["case.dimensions"] == 3:
        paths.append("still_water.tank_width")
    _check_resolved(v, paths)


def min_wall_layers(h_factor: float, kernel: str = "wendland_c2") -> int:
    """Fewest wall layers (of spacing dx) covering the kernel support (2h, or 3h for the quintic
    spline) = radius * h_factor * dx. This is also the number used when ``boundaries.layers = 0``.
    """
    return max(1, math.ceil(SUPPORT_RADIUS.get(kernel, 2.0) * h_factor - 1e-9))


def _rule_wall_layers(v) -> None:
    """With boundaries.layers > 0, the walls (layers * dx thick) must cover the kernel support 2h = 2 * h_factor * dx."""
    layers = v["boundaries.layers"]
    if layers == 0:
        return
    hf, dx = v["resolution.h_factor"], v["resolution.dx"]
    kernel = v["physics.kernel"]
    need = min_wall_layers(hf, kernel)
    if layers < need:
        v.fail(f"walls thinner than the kernel support: {v.ref('boundaries.layers')} with "
               f"{v.ref('resolution.dx')} gives walls {_num(layers * dx)} m thick, less than the kernel "
               f"support {SUPPORT_RADIUS.get(kernel, 2.0):g}h = "
               f"{_num(SUPPORT_RADIUS.get(kernel, 2.0) * hf * dx)} m of {v.ref('physics.kernel')} "
               f"with {v.ref('resolution.h_factor')}; use at least "
               f"{need} layers, or 0 to choose automatically", "boundaries.layers",
               "resolution.dx", "resolution.h_factor", "physics.kernel")


def _rule_wall_model(v) -> None:
    """boundaries.model = "mdbc" needs static walls made of boxes: not a wave tank (its paddle moves
    and its beach slopes)."""
    if v["boundaries.model"] == "mdbc" and v["case.generator"] == "wavetank":
        v.fail(f"{v.ref('boundaries.model')}: mDBC is implemented for static walls made of "
               f"axis-aligned boxes (generators dambreak and still_water), not for "
               f"{v.ref('case.generator')}, whose paddle moves and whose beach slopes; use "
               f"boundaries.model = \"dynamic\" for a wave tank",
               "boundaries.model", "case.generator")


# --------------------------------------------------------------------------
# size of the case: refuse what cannot be allocated, before allocating it
# --------------------------------------------------------------------------
#: memory assumed per particle by the size check: a deliberate upper bound (the solver's float64
#: arrays plus its work buffers take about 200-300 bytes per particle)
BYTES_PER_PARTICLE = 400

#: particle Ids are written to disk as int32
MAX_PARTICLES = 2**31 - 1

#: default of guards.max_particle_steps, the longest run (particles x steps) accepted without being
#: asked for: about 28 h at THROUGHPUT; the slowest documented run (the flap at kh = 0.5 of
#: docs/waves.md, ~2 h of one core) is well inside it, a case that would run for years is not
MAX_PARTICLE_STEPS = 1e11

#: particle-steps per second assumed when a run's wall time is estimated before it starts: what
#: the default symplectic scheme reaches on 2 cores (0.9-1.3e6, docs/performance.md)
THROUGHPUT = 1e6


def available_memory_bytes() -> int | None:
    """Memory this machine can give a new run, in bytes: ``MemAvailable`` of /proc/meminfo, else
    the total physical memory (``os.sysconf``), else None (unknown: no memory check).

    Module-level so that tests can monkeypatch the limit.
    """
    try:
        with open("/proc/meminfo", encoding="ascii", errors="replace") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024  # kB
    except (OSError, ValueError, IndexError):
        pass
    try:
        return int(os.sysconf("SC_PAGE_SIZE")) * int(os.sysconf("SC_PHYS_PAGES"))
    except (AttributeError, ValueError, OSError):
        return None


def _lattice(extent: float, dx: float) -> float | int:
    n = extent / dx
    return round(n) if math.isfinite(n) else math.inf


def estimate_particles(dx: float, layers: int, tank: tuple[float, ...],
                       water: tuple[float, ...]) -> tuple[float | int, float | int]:
    """``(fluid, wall)`` particle counts of a box of water in an open-topped tank, both given by
    their inner extents per dimension (vertical last), with ``layers`` wall layers of spacing dx.

    The counts are those of the lattice the generators build: ``round(extent/dx)`` particles per
    water dimension, and the wall lattice around the tank (bed and side walls, corners filled, no
    lid) minus its inside, i.e. about ``layers * (bed + side walls) / dx^(dim-1)``.  Exact Python
    integers, or ``math.inf`` when ``extent/dx`` overflows.
    """
    nw = [_lattice(e, dx) for e in water]
    nt = [_lattice(e, dx) for e in tank]
    if math.inf in nw or math.inf in nt:
        return math.inf, math.inf
    fluid = math.prod(nw)
    outer = math.prod(n + 2 * layers for n in nt[:-1]) * (nt[-1] + layers)
    return fluid, outer - math.prod(nt)


def _count_text(n: float | int) -> str:
    """7432 -> '7,432'; 12345678901234 -> '1.2e+13'; inf -> 'more than 1e+308'."""
    if n == math.inf:
        return "more than 1e+308"
    if n < 10**12:
        return f"{int(n):,}"
    lg = math.log10(n)  # exact enough for huge Python integers too
    e = math.floor(lg)
    return f"{10 ** (lg - e):.2g}e+{e:02d}"


def _bytes_text(b: float | int) -> str:
    """Bytes as '3.2 MiB', '1.5 TiB', '8.7e+12 EiB'."""
    if b == math.inf:
        return "more than 1e+308 bytes"
    for unit, size in (("EiB", 2**60), ("PiB", 2**50), ("TiB", 2**40), ("GiB", 2**30),
                       ("MiB", 2**20), ("KiB", 2**10)):
        if b >= size:
            q = b // size
            return f"{_count_text(q)} {unit}" if q >= 10**9 else f"{b / size:.3g} {unit}"
    return f"{int(b)} bytes"


def _round_up(x: float) -> float:
    """Up to two significant digits: 0.003124 -> 0.0032."""
    if not (math.isfinite(x) and x > 0):
        return x
    e = math.floor(math.log10(x)) - 1
    up = math.ceil(x / 10.0**e - 1e-9) * 10.0**e
    return float(f"{up:.2g}")


def _check_size(v, tank_paths: list[str], water_paths: list[str], what: str) -> None:
    dx, hf = v["resolution.dx"], v["resolution.h_factor"]
    layers = v["boundaries.layers"] or min_wall_layers(hf, v["physics.kernel"])
    tank = tuple(v[p] for p in tank_paths)
    water = tuple(v[p] for p in water_paths)
    fluid, wall = estimate_particles(dx, layers, tank, water)
    total = fluid + wall
    avail = available_memory_bytes()
    need = total * BYTES_PER_PARTICLE
    too_big_for_memory = avail is not None and need > avail
    if not too_big_for_memory and total <= MAX_PARTICLES:
        return
    limit = MAX_PARTICLES if not too_big_for_memory else min(MAX_PARTICLES, avail // BYTES_PER_PARTICLE)

    def fits(s: float) -> bool:
        f, w = estimate_particles(s, layers, tank, water)
        return f + w <= limit

    # the coarsest dx the resolution rule allows: each water extent >= MIN_PARTICLES_ACROSS * dx
    coarsest = min(water) / MIN_PARTICLES_ACROSS
    keys = ("resolution.dx", "resolution.h_factor", "boundaries.layers", "case.dimensions",
            *tank_paths, *water_paths)
    about = "" if total == math.inf else "about "
    counts = (f"{about}{_count_text(total)} particles ({_count_text(fluid)} fluid, {_count_text(wall)} "
              f"in {layers} wall layers)")
    if too_big_for_memory:
        head = (f"the case is too big for this machine: {what} with {v.ref('resolution.dx')} needs "
                f"{counts}, which at {BYTES_PER_PARTICLE} bytes per particle is "
                f"{about}{_bytes_text(need)} of memory, but only {_bytes_text(avail)} is available here")
    else:
        head = (f"the case has too many particles: {what} with {v.ref('resolution.dx')} needs "
                f"{counts}, more than the {MAX_PARTICLES:,} that the int32 particle "
                f"Ids of the output files can number")
    if limit < 1 or not fits(coarsest):
        v.fail(f"{head}; even the coarsest allowed spacing, resolution.dx = {_num(coarsest)} m, "
               f"does not fit: make the tank or the water smaller"
               + (", or use fewer boundaries.layers" if v["boundaries.layers"] > min_wall_layers(hf, v["physics.kernel"]) else ""),
               *keys)
    lo, hi = dx, coarsest  # fits(hi) and not fits(lo): bisect in log space
    for _ in range(200):
        if hi <= lo * (1 + 1e-3):
            break
        mid = math.exp(0.5 * (math.log(lo) + math.log(hi)))
        lo, hi = (lo, mid) if fits(mid) else (mid, hi)
    suggest = _round_up(hi)
    if not fits(suggest) or suggest > coarsest:
        suggest = hi
    v.fail(f"{head}; use a larger particle spacing, e.g. resolution.dx = {_num(suggest)} m "
           f"({'about ' + _count_text(sum(estimate_particles(suggest, layers, tank, water)))} particles)",
           *keys)


def _rule_dambreak_size(v) -> None:
    """The particles (water column + walls, estimated from the geometry and dx before anything is allocated) must fit in the machine's available memory at 400 bytes per particle, and number at most 2**31 - 1 (int32 Ids)."""
    d3 = v["case.dimensions"] == 3
    tank = ["dambreak.tank_length"] + (["dambreak.tank_width"] if d3 else []) + ["dambreak.tank_height"]
    water = (["dambreak.column_width"] + (["dambreak.column_depth"] if d3 else [])
             + ["dambreak.column_height"])
    _check_size(v, tank, water, "the dam break")


def _rule_still_water_size(v) -> None:
    """The particles (water layer + walls, estimated from the geometry and dx before anything is allocated) must fit in the machine's available memory at 400 bytes per particle, and number at most 2**31 - 1 (int32 Ids)."""
    d3 = v["case.dimensions"] == 3
    horiz = ["still_water.tank_length"] + (["still_water.tank_width"] if d3 else [])
    _check_size(v, horiz + ["still_water.tank_height"],
                horiz + ["still_water.water_depth"], "the still-water tank")


def _rule_wavetank_geometry(v) -> None:
    """The wave tank is 2D; depth < tank_height; a beach toe (beach_slope > 0) and an obstacle (x_a <= x_b <= x_c <= x_d, x_a < x_d, obstacle_height > 0) lie inside the flume; the damping zone is shorter than the flume."""
    if v["case.dimensions"] != 2:
        v.fail(f"the wave tank generator builds 2D flumes: {v.ref('case.dimensions')} must be 2",
               "case.dimensions")
    length, depth = v["wavetank.length"], v["wavetank.depth"]
    if depth >= v["wavetank.tank_height"]:
        v.fail(f"the water is not lower than the tank walls: {v.ref('wavetank.depth')} must be less "
               f"than {v.ref('wavetank.tank_height')}", "wavetank.depth", "wavetank.tank_height")
    if v["wavetank.beach_slope"] > 0 and not 0 < v["wavetank.beach_toe"] < length:
        v.fail(f"the beach toe must lie inside the flume: {v.ref('wavetank.beach_toe')} must be "
               f"between 0 and {v.ref('wavetank.length')}", "wavetank.beach_toe", "wavetank.length")
    obs = v["wavetank.obstacle"]
    if obs:
        if len(obs) != 4:
            v.fail(f"{v.ref('wavetank.obstacle')} needs 4 x values [x_a, x_b, x_c, x_d] (toe, top "
                   f"start, top end, back toe; x_a = x_b and x_c = x_d for a rectangle), or [] for "
                   f"no obstacle", "wavetank.obstacle")
        if not (obs[0] <= obs[1] <= obs[2] <= obs[3] and obs[0] < obs[3]):
            v.fail(f"{v.ref('wavetank.obstacle')}: the x values must be in order, x_a <= x_b <= x_c "
                   f"<= x_d, with x_a < x_d", "wavetank.obstacle")
        if not (0 < obs[0] and obs[3] < length):
            v.fail(f"{v.ref('wavetank.obstacle')} must lie inside the flume, between 0 and "
                   f"{v.ref('wavetank.length')}", "wavetank.obstacle", "wavetank.length")
        if not 0 < v["wavetank.obstacle_height"] < v["wavetank.tank_height"]:
            v.fail(f"{v.ref('wavetank.obstacle_height')} must be above 0 and below "
                   f"{v.ref('wavetank.tank_height')}", "wavetank.obstacle_height")
        if v["wavetank.obstacle_height"] >= depth:
            v.warn(f"{v.ref('wavetank.obstacle_height')} is not below {v.ref('wavetank.depth')}: "
                   f"the obstacle is not submerged")
    if v["wavetank.damping_length"] >= length:
        v.fail(f"{v.ref('wavetank.damping_length')} must be shorter than {v.ref('wavetank.length')}",
               "wavetank.damping_length", "wavetank.length")


def _rule_wavetank_resolution(v) -> None:
    """dx must resolve the water: depth and length must each span at least 4 particle spacings."""
    _check_resolved(v, ["wavetank.depth", "wavetank.length"])


def _rule_wavetank_size(v) -> None:
    """The particles (water + walls, estimated before anything is allocated) must fit in the available memory at 400 bytes per particle, and number at most 2**31 - 1."""
    _check_size(v, ["wavetank.length", "wavetank.tank_height"], ["wavetank.length", "wavetank.depth"],
                "the wave tank")


def _rule_wavemaker(v) -> None:
    """Regular waves need a period and exactly one of wave_height and stroke, a wave height H below twice the depth (a trough above the bed) and a paddle stroke shorter than the flume; motion = "file" needs a readable file of (time, value) rows, for a piston displacements below half the flume length. Warns when the wave breaks or leaves the validity of the theory used (steepness, H/h, Ursell number), or the tank is too short to measure it."""
    from ..waves import transfer_function, wave_warnings, wavenumber

    paddle, motion = v["wavemaker.paddle"], v["wavemaker.motion"]
    depth = v["wavetank.depth"]
    if motion == "file":
        if not v["wavemaker.file"]:
            v.fail(f"{v.ref('wavemaker.motion')} needs wavemaker.file: a file of (time, "
                   + ("displacement in m" if paddle == "piston" else "angle in degrees")
                   + ") rows", "wavemaker.motion", "wavemaker.file")
        from ..boundaries.motion import MotionFileError, TabulatedSignal

        try:
            signal = TabulatedSignal.read(v.path(v["wavemaker.file"]))
        except MotionFileError as e:
            v.fail(f"{v.ref('wavemaker.file')}: {e}", "wavemaker.file")
        reach = max(abs(x) for x in signal.extent)
        if paddle == "piston" and reach >= 0.5 * v["wavetank.length"]:
            v.fail(f"{v.ref('wavemaker.file')} moves the piston {_num(reach)} m from its rest "
                   f"position, half or more of {v.ref('wavetank.length')}: the paddle would sweep "
                   f"the flume (and the bed behind it would be built as long); is the displacement "
                   f"column in m?", "wavemaker.file", "wavetank.length")
        return
    height, stroke = v["wavemaker.wave_height"], v["wavemaker.stroke"]
    if (height > 0) == (stroke > 0):
        v.fail(f"regular waves need exactly one of wavemaker.wave_height (the target height H) and "
               f"wavemaker.stroke (the paddle stroke S, peak to peak at the still-water level); "
               f"got {v.ref('wavemaker.wave_height')} and {v.ref('wavemaker.stroke')}",
               "wavemaker.wave_height", "wavemaker.stroke")
    period, g = v["wavemaker.period"], v["fluid.gravity"]
    k = float(wavenumber(period, depth, g))
    kh = k * depth
    ratio = float(transfer_function(kh, paddle, v["wavemaker.hinge_depth"] / depth))
    given = "wavemaker.wave_height" if height > 0 else "wavemaker.stroke"
    if height <= 0:
        height = stroke * ratio
    else:
        stroke = height / ratio
    if height >= 2 * depth:
        v.fail(f"{v.ref(given)} asks for a wave of height H = {_num(height)} m in water "
               f"{_num(depth)} m deep ({v.ref('wavetank.depth')}): its trough, H/2 below the "
               f"still-water level, would lie below the bed (H >= 2h), and real waves break long "
               f"before, from H/h = 0.78 (McCowan); the paddle would only throw the water about",
               given, "wavetank.depth", "wavemaker.period")
    if stroke >= v["wavetank.length"]:
        v.fail(f"{v.ref(given)} at {v.ref('wavemaker.period')} needs a paddle stroke of "
               f"{_num(stroke)} m (H/S = {_num(ratio)} at kh = {_num(kh)}, Biesel), not shorter "
               f"than the flume ({v.ref('wavetank.length')}): the paddle would sweep the flume; "
               f"lower the height or the period", given, "wavemaker.period", "wavetank.length")
    for w in wave_warnings(height, period, depth, order=v["wavemaker.order"], g=g):
        v.warn(w)
    wavelength = 2 * math.pi / k
    room = v["wavetank.length"] - v["wavetank.damping_length"]
    if v["wavetank.beach_slope"] > 0:
        room = min(room, v["wavetank.beach_toe"])
    if room < 3 * depth + wavelength:
        v.warn(f"the flat part of the flume before the damping zone or beach ({_num(room)} m) is "
               f"shorter than 3 depths plus one wavelength ({_num(3 * depth + wavelength)} m, "
               f"L = {_num(wavelength)} m): there is no stretch where the wave is clear of the "
               f"paddle's evanescent modes and of the end's reflection")
    if 0 < v["wavetank.damping_length"] < 0.5 * wavelength:
        v.warn(f"{v.ref('wavetank.damping_length')} is shorter than half a wavelength "
               f"({_num(0.5 * wavelength)} m): the zone will reflect a good part of the wave")


def _rule_gauges(v) -> None:
    """Each probe needs its x and z (and y in 3D); in 3D each surface gauge its x and y."""
    n = len(v["gauges.probe_x"])
    need = ["gauges.probe_z"] + (["gauges.probe_y"] if v["case.dimensions"] == 3 else [])
    for p in need:
        if len(v[p]) != n:
            v.fail(f"{v.ref(p)} must have one value per probe, as many as {v.ref('gauges.probe_x')}",
                   p, "gauges.probe_x")
    if v["case.dimensions"] == 3 and len(v["gauges.surface_y"]) != len(v["gauges.surface_x"]):
        v.fail(f"{v.ref('gauges.surface_y')} must have one value per surface gauge, as many as "
               f"{v.ref('gauges.surface_x')}", "gauges.surface_y", "gauges.surface_x")


def _rule_output_interval(v) -> None:
    """(warning) An output.interval longer than case.end_time writes only the initial frame."""
    if v["output.interval"] > v["case.end_time"]:
        v.warn(f"{v.ref('output.interval')} is longer than {v.ref('case.end_time')}: "
               f"only the initial frame will be written")


# --------------------------------------------------------------------------
# plausible ranges (key(..., plausible=(low, high)))
# --------------------------------------------------------------------------
#: extents of tanks and of water: from 1 mm (below the capillary length of water, 2.7 mm, surface
#: tension -- absent from the model -- rules the flow) to 10 km (beyond any tank or harbour an SPH
#: run resolves; far beyond it squared distances overflow floating point)
EXTENT = (1e-3, 1e4)
#: positions and lengths that may be 0 (a column against the wall, no damping zone): at most 10 km
LENGTH = (None, 1e4)
#: liquids from liquefied gases (~400 kg/m^3) to mercury (13 546 kg/m^3), with a wide margin
RHO0 = (1.0, 1e5)
#: Tait exponent: 1 (a linear equation of state) to 10 (water: 7)
GAMMA = (1.0, 10.0)
#: from small moons (0.1 m/s^2; the Moon: 1.62) to a 100 g geotechnical centrifuge (Earth: 9.81)
GRAVITY = (0.1, 1000.0)
#: kinematic viscosity from liquid metals (1e-7 m^2/s) to very viscous oils, honey and glycerine
#: mixtures (water: 1e-6; 1 m^2/s is a million times water)
VISCOSITY = (1e-8, 1.0)
#: artificial viscosity coefficients: usual 0.01-0.1 (alpha), 0 (beta); 1 and 2 are Monaghan's
#: (1992) values for shocks; beyond 10 the "viscosity" is alpha h c0 / 8, over a million times water
ARTIFICIAL = (None, 10.0)
#: wave period: 0.1 s (a 1.6 cm deep-water wave, where surface tension starts to matter) to 1000 s
#: (a tsunami-like long wave)
PERIOD = (0.1, 1000.0)


# --------------------------------------------------------------------------
# THE schema
# --------------------------------------------------------------------------
SCHEMA = section(
    "", "A pysphysics case file.",
    section(
        "case", "What is simulated and for how long.",
        key("name", str, "dambreak_2d", doc="run name, used for the default output folder",
            pattern=r"[A-Za-z0-9][A-Za-z0-9._-]*",
            pattern_doc="letters, digits, '.', '_', '-' (not starting with '.', '_', '-')"),
        key("generator", str, "dambreak", doc="which case generator builds the particles",
            choices={"dambreak": "water column against the left wall of a tank, see [dambreak]",
                     "still_water": "tank with water at rest (hydrostatic test), see [still_water]",
                     "wavetank": "2D wave flume with a piston or flap wavemaker, see [wavetank] "
                                 "and [wavemaker]"}),
        key("dimensions", int, 2, doc="number of space dimensions; vertical is the last coordinate",
            choices={2: "x-z plane", 3: "x-y-z"}),
        key("end_time", float, 1.5, "s", "simulated time to stop at", gt=0.0),
    ),
    section(
        "dambreak",
        "Geometry of generator \"dambreak\": a water column against the left wall of a tank "
        "(Martin & Moyce 1952).",
        key("tank_length", float, 4.0, "m", "inner length of the tank, along x", gt=0.0, plausible=EXTENT),
        key("tank_height", float, 4.0, "m", "inner height of the tank walls, along z (vertical)", gt=0.0, plausible=EXTENT),
        key("tank_width", float, 1.0, "m", "inner width of the tank, along y; 3D only", gt=0.0, only_3d=True, plausible=EXTENT),
        key("column_width", float, 1.0, "m", "water column length along x, Martin & Moyce's a", gt=0.0, plausible=EXTENT),
        key("column_height", float, 2.0, "m", "water column height, along z", gt=0.0, plausible=EXTENT),
        key("column_depth", float, 1.0, "m", "water column extent along y, at most tank_width; 3D only",
            gt=0.0, only_3d=True, plausible=EXTENT),
        key("column_x", float, 0.0, "m", "x of the water column's left side (0: against the left "
            "wall)", ge=0.0, plausible=LENGTH),
        key("obstacles", FloatVector(), (), "m", "solid boxes on the water's way, each as xmin, xmax, "
            "[ymin, ymax (3D),] zmin, zmax, one after the other in one list; [] = none"),
        when=("case.generator", "dambreak"),
        rules=[_rule_dambreak_fits, _rule_dambreak_resolution, _rule_dambreak_obstacles,
               _rule_dambreak_size],
    ),
    section(
        "still_water", "Geometry of generator \"still_water\": a tank with water at rest.",
        key("tank_length", float, 1.0, "m", "inner length of the tank, along x", gt=0.0, plausible=EXTENT),
        key("tank_height", float, 1.2, "m", "inner height of the tank walls, along z (vertical)", gt=0.0, plausible=EXTENT),
        key("tank_width", float, 1.0, "m", "inner width of the tank, along y; 3D only", gt=0.0, only_3d=True, plausible=EXTENT),
        key("water_depth", float, 0.6, "m", "depth of the water at rest", gt=0.0, plausible=EXTENT),
        when=("case.generator", "still_water"),
        rules=[_rule_still_water_fits, _rule_still_water_resolution, _rule_still_water_size],
    ),
    section(
        "wavetank", "Geometry of generator \"wavetank\": a 2D flume with a wavemaker paddle at "
        "x = 0 (see [wavemaker]), a flat bed, optionally a submerged obstacle and a sloping beach, "
        "and a vertical wall at x = length.",
        key("length", float, 6.0, "m", "flume length from the paddle's rest position to the end wall",
            gt=0.0, plausible=EXTENT),
        key("depth", float, 0.3, "m", "still-water depth h over the flat bed", gt=0.0, plausible=EXTENT),
        key("tank_height", float, 0.6, "m", "height of the paddle and the walls above the bed",
            gt=0.0, plausible=EXTENT),
        key("beach_slope", float, 0.0, "-", doc="beach slope, rise over run (0.1 for 1:10); 0 = no "
            "beach, the flume ends at a vertical wall", ge=0.0, le=10.0),
        key("beach_toe", float, 0.0, "m", "x where the beach starts to rise from the bed", ge=0.0, plausible=LENGTH),
        key("obstacle", FloatVector(), (), "m", "a submerged obstacle on the bed: [x_a, x_b, x_c, "
            "x_d], toe, start and end of the top, back toe (x_a = x_b and x_c = x_d: a rectangle); "
            "[] = none"),
        key("obstacle_height", float, 0.0, "m", "height of the obstacle's top above the bed", ge=0.0, plausible=LENGTH),
        key("damping_length", float, 0.0, "m", "length of the damping zone that ends at the end "
            "wall (velocities relaxed, see docs/waves.md); 0 = none", ge=0.0, plausible=LENGTH),
        key("damping_rate", float, 0.0, "1/s", "peak relaxation rate at the end of the damping zone; "
            "0 = the wave's angular frequency 2 pi / T", ge=0.0),
        when=("case.generator", "wavetank"),
        rules=[_rule_wavetank_geometry, _rule_wavetank_resolution, _rule_wavetank_size],
    ),
    section(
        "wavemaker", "The paddle at x = 0 of generator \"wavetank\" and its motion.",
        key("paddle", str, "piston", doc="kind of wavemaker",
            choices={"piston": "a vertical plate translating along x",
                     "flap": "a plate rotating about a hinge at or below the bed (hinge_depth)"}),
        key("motion", str, "regular", doc="what drives the paddle",
            choices={"regular": "regular waves of period T, from a stroke or a target wave height "
                                "(linear wavemaker theory, Biesel & Suquet 1951)",
                     "file": "a file of (time, value) rows: piston displacement in m, or flap "
                             "angle in degrees (positive towards the water)"}),
        key("period", float, 1.0, "s", "wave period T (motion = \"regular\")", gt=0.0, plausible=PERIOD),
        key("wave_height", float, 0.0, "m", "target wave height H; the stroke follows from the "
            "Biesel transfer function (give this or stroke)", ge=0.0, plausible=LENGTH),
        key("stroke", float, 0.0, "m", "paddle stroke S, peak-to-peak displacement at the "
            "still-water level (give this or wave_height)", ge=0.0, plausible=LENGTH),
        key("order", int, 1, doc="wave generation order",
            choices={1: "linear (first-order) paddle signal",
                     2: "second-order piston or flap signal (full second-order wavemaker "
                        "theory, Schaffer 1996), which suppresses the spurious free second "
                        "harmonic"}),
        key("ramp_periods", float, 2.0, "-", doc="length of the smooth start, in periods (the signal is "
            "multiplied by (1 - cos(pi t / T_ramp)) / 2)", ge=0.0),
        key("hinge_depth", float, 0.0, "m", "flap only: depth of the hinge below the bed (0 = at "
            "the bed)", ge=0.0, plausible=LENGTH),
        key("file", str, "", doc="motion = \"file\": path of the motion file, relative to the case "
            "file"),
        when=("case.generator", "wavetank"),
        rules=[_rule_wavemaker],
    ),
    section(
        "resolution", "Particle spacing and smoothing length.",
        key("dx", float, 0.02, "m", "initial particle spacing", gt=0.0),
        key("h_factor", float, 1.7, "-", doc="smoothing length h = h_factor * dx", ge=1.0, le=3.0),
    ),
    section(
        "fluid", "Weakly-compressible fluid (Tait equation of state) and gravity.",
        key("rho0", float, 1000.0, "kg/m^3", "reference density", gt=0.0, plausible=RHO0),
        key("gamma", float, 7.0, "-", doc="Tait exponent", gt=0.0, plausible=GAMMA),
        key("c0_coefficient", float, 10.0, "-",
            doc="speed of sound c0 = c0_coefficient * sqrt(g * H), H = initial water height",
            ge=1.0, le=100.0),
        key("gravity", float, 9.81, "m/s^2", "magnitude of gravity, acting along -z, the last coordinate",
            gt=0.0, plausible=GRAVITY),
    ),
    section(
        "physics", "SPH kernel, viscosity and density diffusion.",
        key("kernel", str, "wendland_c2", doc="smoothing kernel",
            choices={"wendland_c2": "Wendland (1995) C2 kernel, support 2h",
                     "cubic_spline": "Monaghan & Lattanzio (1985) cubic B-spline, support 2h",
                     "quintic_spline": "Morris et al. (1997) quintic spline, support 3h (wider, "
                                       "~2.2x the neighbours)"}),
        key("viscosity", str, "artificial", doc="viscosity model",
            choices={"artificial": "Monaghan (1992) artificial viscosity, see [physics.artificial]",
                     "laminar": "laminar viscosity of Lo & Shao (2002) / Morris (1997), see "
                                "[physics.laminar]",
                     "laminar_sps": "laminar viscosity plus sub-particle-scale turbulence "
                                    "(Dalrymple & Rogers 2006), see [physics.laminar_sps]",
                     "none": "inviscid"}),
        section(
            "laminar_sps", "Parameters of viscosity = \"laminar_sps\" (Dalrymple & Rogers 2006; "
            "the SPS filter width is the particle spacing dx).",
            key("kinematic_viscosity", float, 1e-6, "m^2/s", "kinematic viscosity nu0 "
                "(water at 20 C: 1e-6)", gt=0.0, plausible=VISCOSITY),
            key("smagorinsky", float, 0.12, "-", doc="Smagorinsky constant Cs", gt=0.0, le=1.0),
            key("blin", float, 0.0066, "-", doc="constant C_I of the isotropic SPS stress", ge=0.0,
                le=1.0),
            when=("physics.viscosity", "laminar_sps"),
        ),
        section(
            "laminar", "Parameters of viscosity = \"laminar\" (Lo & Shao 2002).",
            key("kinematic_viscosity", float, 1e-6, "m^2/s", "kinematic viscosity nu0 "
                "(water at 20 C: 1e-6)", gt=0.0, plausible=VISCOSITY),
            when=("physics.viscosity", "laminar"),
        ),
        section(
            "artificial", "Parameters of viscosity = \"artificial\" (Monaghan 1992).",
            key("alpha", float, 0.05, "-", doc="linear artificial viscosity coefficient", ge=0.0, plausible=ARTIFICIAL),
            key("beta", float, 0.0, "-", doc="quadratic artificial viscosity coefficient", ge=0.0, plausible=ARTIFICIAL),
            when=("physics.viscosity", "artificial"),
        ),
        key("precision", str, "float64", doc="floating-point precision of the pair loop (the "
            "state and the time integration stay float64)",
            choices={"float64": "double precision",
                     "float32": "single precision: faster; positions are differenced in float64 "
                                "first, so a tank far from the origin keeps its accuracy"}),
        key("density_filter", str, "none", doc="density re-initialisation every few steps "
            "(SPHysics), an alternative or complement to density diffusion",
            choices={"none": "no filter",
                     "shepard": "Shepard (zeroth-order) filter, see [physics.shepard]",
                     "mls": "moving-least-squares (first-order) filter, see [physics.mls]"}),
        section(
            "shepard", "Parameters of density_filter = \"shepard\".",
            key("every", int, 30, doc="steps between filter passes", ge=1),
            when=("physics.density_filter", "shepard"),
        ),
        section(
            "mls", "Parameters of density_filter = \"mls\" (Colagrossi & Landrini 2003).",
            key("every", int, 30, doc="steps between filter passes", ge=1),
            when=("physics.density_filter", "mls"),
        ),
        key("density_diffusion", str, "fourtakas", doc="density diffusion term in the continuity "
            "equation (smooths the pressure noise of weakly-compressible SPH)",
            choices={"fourtakas": "Fourtakas et al. (2019) delta-SPH with the hydrostatic part "
                                  "removed, see [physics.fourtakas]",
                     "molteni_colagrossi": "Molteni & Colagrossi (2009) delta-SPH, see "
                                           "[physics.molteni_colagrossi]",
                     "none": "no diffusion"}),
        section(
            "fourtakas", "Parameters of density_diffusion = \"fourtakas\" (Fourtakas et al. 2019).",
            key("delta", float, 0.1, "-", doc="diffusion coefficient delta", ge=0.0, le=1.0),
            when=("physics.density_diffusion", "fourtakas"),
        ),
        section(
            "molteni_colagrossi", "Parameters of density_diffusion = \"molteni_colagrossi\" "
            "(Molteni & Colagrossi 2009).",
            key("delta", float, 0.1, "-", doc="diffusion coefficient delta", ge=0.0, le=1.0),
            when=("physics.density_diffusion", "molteni_colagrossi"),
        ),
    ),
    section(
        "time", "Time integration with a variable time step.",
        key("integrator", str, "symplectic", doc="time integration scheme",
            choices={"symplectic": "symplectic position-Verlet (Leimkuhler 1996), 2nd order",
                     "leapfrog": "kick-drift-kick leapfrog, 2nd order, 1 rate evaluation per step "
                     "(about twice as fast as symplectic)",
                     "verlet": "Verlet with periodic Euler steps, see [time.verlet]",
                     "predictor_corrector": "predictor-corrector of SPHysics (Monaghan 1989)"}),
        key("cfl", float, 0.2, "-", doc="Courant number of the variable time step (0.1-0.3 is usual; "
            "values past the scheme's stability limit are allowed, and the guards stop the run "
            "when it blows up)", gt=0.0, le=10.0),
        key("dt_min", float, 1e-8, "s", "a time step below this is a collapse and stops the run", gt=0.0),
        section(
            "verlet", "Parameters of integrator = \"verlet\".",
            key("euler_every", int, 40, doc="steps between the Euler steps of the Verlet scheme", ge=1),
            when=("time.integrator", "verlet"),
        ),
    ),
    section(
        "boundaries", "Solid walls.",
        key("model", str, "dynamic", doc="wall model",
            choices={"dynamic": "dynamic boundary particles (Crespo et al. 2007)",
                     "mdbc": "modified dynamic boundary conditions (English et al. 2022): wall "
                             "density from a linear fit of the fluid at each wall particle's "
                             "mirror point; static box walls (dambreak, still_water)"}),
        key("layers", int, 0, doc="wall particle layers; 0 = auto, enough to cover the kernel support",
            ge=0),
        rules=[_rule_wall_layers, _rule_wall_model],
    ),
    section(
        "output", "Result files.",
        key("directory", str, "",
            doc="run folder; \"\" means runs/<case.name> relative to the current directory"),
        key("interval", float, 0.05, "s", "simulated time between VTU frames", gt=0.0),
        key("checkpoint_every", int, 10, doc="output frames between checkpoints (checkpoint.npz, "
            "replaced atomically; one is also written when the run ends or is stopped); 0 = only then",
            ge=0),
        rules=[_rule_output_interval],
    ),
    section(
        "gauges", "Wave gauges and probes sampled during the run into CSV files under gauges/ of "
        "the run folder (SPH interpolation of the fluid, see docs/waves.md).",
        key("interval", float, 0.01, "s", "simulated time between samples", gt=0.0),
        key("surface_x", FloatVector(), (), "m", "x of the free-surface elevation gauges (vertical "
            "lines); [] = none"),
        key("surface_y", FloatVector(), (), "m", "y of the free-surface gauges, one per surface_x; "
            "3D only", only_3d=True),
        key("surface_walls", bool, True, doc="find the surface from the fraction of the space not "
            "taken by walls that holds water (sees a film one particle thick on the bed, unbiased "
            "beside walls); false: from the fluid fraction alone, which misses films thinner than "
            "about 1.5 dx"),
        key("probe_x", FloatVector(), (), "m", "x of the point probes of velocity and pressure; [] = "
            "none"),
        key("probe_y", FloatVector(), (), "m", "y of the point probes, one per probe_x; 3D only",
            only_3d=True),
        key("probe_z", FloatVector(), (), "m", "z of the point probes, one per probe_x"),
        rules=[_rule_gauges],
    ),
    section(
        "guards", "Checks made before a run (its estimated length) and every step of it; a failed "
        "check stops the run with a diagnosis of what was measured.",
        key("density_min", float, 0.7, "-", doc="lowest fluid density allowed, as a fraction of rho0",
            gt=0.0, lt=1.0),
        key("density_max", float, 1.3, "-", doc="highest fluid density allowed, as a fraction of rho0",
            gt=1.0),
        key("on_escape", str, "stop", doc="what to do with fluid particles that leave the domain "
            "or cross a wall",
            choices={"stop": "stop the run (exit code 4) and write the offending particles",
                     "drop": "remove them and continue, counting them in the log (DualSPHysics "
                             "behaviour)"}),
        key("max_particle_steps", float, MAX_PARTICLE_STEPS, "-", doc="longest run accepted, in "
            "particle-steps: the particles times the steps to case.end_time at the first time step "
            "(the estimate pysphysics check prints). The default, 1e11, is about 28 h at 1e6 "
            "particle-steps/s (2 cores, docs/performance.md); raise it deliberately for a longer run",
            gt=0.0),
    ),
)


# --------------------------------------------------------------------------
# walking and self-check
# --------------------------------------------------------------------------
def iter_sections(root: Section = SCHEMA) -> Iterator[Section]:
    """All sections depth-first, parents before children (root first)."""
    yield root
    for sub in root.sections.values():
        yield from iter_sections(sub)


def iter_keys(root: Section = SCHEMA) -> Iterator[Key]:
    for sec in iter_sections(root):
        yield from sec.keys.values()


def find_key(path: str, root: Section = SCHEMA) -> Key | None:
    *secs, name = path.split(".")
    sec = find_section(".".join(secs), root)
    return None if sec is None else sec.keys.get(name)


def find_section(path: str, root: Section = SCHEMA) -> Section | None:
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
        if sec.when is not None:
            sel = find_key(sec.when[0], root)
            if sel is None or sel.choices is None or sec.when[1] not in sel.choices:
                raise ValueError(f"schema: [{sec.path}] when={sec.when!r} is not a choice of a key")
    return root


assemble(SCHEMA)


# --------------------------------------------------------------------------
# reference documentation
# --------------------------------------------------------------------------
_INTRO = """\
A case file is a [TOML](https://toml.io) file describing one simulation. Every key is
optional: a missing key takes the default listed below. `Case.to_toml()` writes the
resolved case (every key that applies, with its effective value) for the run folder; it
loads back to the same case. The shipped examples are in `cases/`.

Rules of the loader (`pysphysics.io.load_case`):

* Unknown tables and keys are errors, with a "did you mean" suggestion.
* Types are strict: an integer is accepted where a float is expected (`1` means `1.0`),
  but a float where an integer is expected is an error, `true`/`false` are never numbers,
  and numbers must not be quoted.
* A table that belongs to an option that is not selected (for example `[still_water]`
  when `case.generator = "dambreak"`, or `[time.verlet]` when `time.integrator =
  "symplectic"`) is an error, because its values would silently do nothing. Exception:
  when the option is switched on the command line with `--set` (e.g.
  `--set case.generator=still_water`), the file's tables for the old option are ignored
  and a warning is recorded in `Case.warnings`.
* Numbers must lie within their *Allowed* bounds. Where a *plausible* range is given as
  well, a value outside it is refused too: pysphysics models water-like liquids under
  Earth-like gravity, and a value far outside these ranges (a density of 1e-300 kg/m^3, an
  artificial viscosity of 1e300) would only make a run that fails with a misleading
  diagnosis, or means nothing. The ranges are wide enough for real use; units as listed.
* Keys marked *3D only* are accepted in a 2D case (so one file can switch with
  `--set case.dimensions=3`) but are then not used; their own limits still apply.
* `--set KEY=VALUE` overrides one key (full dotted path). VALUE is read as a TOML value
  (`--set resolution.dx=0.01`, `--set time.verlet.euler_every=50`); text that is not
  valid TOML, or any text given for a string key, is taken as a plain string, so
  `--set physics.kernel=cubic_spline` needs no quotes. Overrides are validated exactly
  like the file.
* Vertical is the last coordinate (z); gravity acts along -z.
"""


def _md(text: str) -> str:
    return text.replace("|", "\\|").replace("<", "&lt;")


def reference_markdown(root: Section = SCHEMA) -> str:
    """The case file reference (docs/case_reference.md), generated from the schema."""
    out = [
        "# Case file reference",
        "",
        "<!-- GENERATED from pysphysics/io/schema.py by "
        "`python -m pysphysics.io.schema > docs/case_reference.md`; do not edit by hand. -->",
        "",
        _INTRO,
    ]
    for sec in iter_sections(root):
        if not sec.path:
            continue
        out.append(f"## `[{sec.path}]`")
        out.append("")
        out.append(sec.doc)
        if sec.when is not None:
            out.append("")
            out.append(f"Used only when `{sec.when[0]} = {format_value(sec.when[1])}`.")
        out.append("")
        if sec.keys:
            out.append("| Key | Type | Unit | Default | Allowed | Description |")
            out.append("|---|---|---|---|---|---|")
            for k in sec.keys.values():
                allowed = k.allowed(with_unit=False)
                if k.plausible is not None:
                    allowed = f"{allowed}; plausible: {k.plausible_range(with_unit=False)}"
                doc = k.doc[0].upper() + k.doc[1:] if k.doc else ""
                if k.only_3d and "3D only" not in doc:
                    doc += "; 3D only"
                out.append(f"| `{k.name}` | {k.type_name} | {_md(k.unit)} | `{_md(format_value(k.default))}` "
                           f"| {_md(allowed) or 'any'} | {_md(doc)} |")
            out.append("")
            for k in sec.keys.values():
                if k.choices and any(k.choices.values()):
                    out.append(f"Options of `{k.name}`:")
                    out.append("")
                    for opt, text in k.choices.items():
                        out.append(f"* `{format_value(opt)}`: {text}" if text else f"* `{format_value(opt)}`")
                    out.append("")
    out.append("## Cross-field rules")
    out.append("")
    out.append("Checked after every key is valid on its own; a rule of a table applies only when")
    out.append("the table is used.")
    out.append("")
    for sec in iter_sections(root):
        for rule in sec.rules:
            first = (rule.__doc__ or rule.__name__).strip().splitlines()[0]
            out.append(f"* `[{sec.path}]`: {first}")
    out.append("")
    from .. import plausibility  # imported here: it imports the loader, which imports this module

    out.append("## Checks of the built case")
    out.append("")
    out.append("Made by `pysphysics check` and `pysphysics run` once the particles are generated")
    out.append("and the first time step is known (`pysphysics.plausibility`), before any step:")
    out.append("")
    for check in plausibility.CHECKS:
        text = " ".join(check.__doc__.strip().split("\n\n")[0].split())
        out.append(f"* {_md(text)}")
    out.append("")
    return "\n".join(out)


if __name__ == "__main__":  # python -m pysphysics.io.schema > docs/case_reference.md
    sys.stdout.write(reference_markdown())

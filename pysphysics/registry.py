"""Registries of the methods a case chooses by name: one entry per method, declared once.

A case selects its kernel, viscosity, density diffusion, density filter, integrator, wall model and
wavemaker paddle by a readable name (``[physics] viscosity = "artificial"``), and gives each method's
parameters in a table of its own (``[physics.artificial] alpha = 0.05``). Each choice is a
:class:`Registry` that lives beside the code of its methods (``KERNELS`` in
:mod:`pysphysics.kernels`, ``VISCOSITIES`` in :mod:`pysphysics.terms`, ...); each method is one
:class:`Method` that declares, once:

- its ``name`` and a one-line ``summary`` (the case reference's list of choices);
- its ``parameters`` (name, type, default, unit, doc, bounds), which become the table
  ``[<table of the selecting key>.<method name>]`` of the case schema;
- its ``code``, the compile-time constant that specialises the pair loop (``numba.literally``),
  so that a method the case does not select is not in the compiled loop;
- whatever else its users need (``data``: a kernel's support radius, an integrator's class).

The case schema (:mod:`pysphysics.io.schema`), the generated case reference and the compiled
specialisation all read these registries, so a method's name is spelled once and a default lives in
one place: adding a kernel touches :mod:`pysphysics.kernels` only. (SPlisHSPlasH registers its
methods and their parameters by name the same way; SPHysics' and DualSPHysics' integer codes are
what this replaces.)

This module is pure data: it imports nothing of the package, so every layer may import it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any


@dataclass(frozen=True)
class Parameter:
    """One parameter of a method: ``bounds`` are the schema's constraints (``gt``, ``ge``, ``lt``,
    ``le``, ``plausible``, ...), checked when the case is loaded."""

    name: str
    type: type
    default: Any
    unit: str | None
    doc: str
    bounds: dict = field(default_factory=dict)


@dataclass(frozen=True)
class Method:
    """One method of a choice (see the module docstring)."""

    name: str
    summary: str
    code: int | None = None
    parameters: tuple[Parameter, ...] = ()
    table_doc: str = ""  # the doc of its parameter table; "" when it has no parameters
    data: dict = field(default_factory=dict)

    def defaults(self) -> dict:
        """``{parameter name: default}``."""
        return {p.name: p.default for p in self.parameters}


class Registry:
    """The methods of one choice, selected by the case key ``key`` (``"physics.kernel"``): its
    ``doc`` and ``default`` are the key's; a method's parameter table is ``<table>.<method name>``
    where ``<table>`` is the key's table (``physics``)."""

    def __init__(self, key: str, doc: str, default: str, methods):
        self.key, self.doc, self.default = key, doc, default
        self.methods = {m.name: m for m in methods}
        if default not in self.methods:
            raise ValueError(f"{key}: default {default!r} is not one of {list(self.methods)}")
        codes = [m.code for m in methods if m.code is not None]
        if len(codes) != len(set(codes)):
            raise ValueError(f"{key}: two methods share a compile-time code")

    @property
    def table(self) -> str:
        """The case table that holds the selecting key (``"physics"``)."""
        return self.key.rsplit(".", 1)[0]

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self.methods)

    def choices(self) -> dict[str, str]:
        """``{name: summary}``, in declaration order (the schema's choices)."""
        return {name: m.summary for name, m in self.methods.items()}

    def __getitem__(self, name: str) -> Method:
        try:
            return self.methods[name]
        except KeyError:
            raise ValueError(f"unknown {self.key} {name!r}; expected one of "
                             f"{', '.join(self.methods)}") from None

    def __contains__(self, name) -> bool:
        return name in self.methods

    def __iter__(self):
        return iter(self.methods.values())

    def code(self, name: str) -> int:
        """The compile-time constant of ``name``."""
        return self[name].code

    def parameters_of(self, case, name: str | None = None) -> dict:
        """The parameters of the method the case selects (or of ``name``) as the case gives them,
        ``{}`` for a method without parameters."""
        if name is None:
            name = _lookup(case, self.key)
        method = self[name]
        if not method.parameters:
            return {}
        table = _lookup(case, f"{self.table}.{name}")
        return {p.name: getattr(table, p.name) for p in method.parameters}


def _lookup(case, path: str):
    node = case
    for part in path.split("."):
        node = getattr(node, part)
    return node

"""The case-file reference (``docs/case_reference.md``), generated from the declarations.

    python -m pysphysics.case_reference > docs/case_reference.md

Every table and key of :mod:`pysphysics.io.schema` with its type, unit, default, bounds, plausible
range and options, the cross-field rules of :mod:`pysphysics.io.rules` and the checks of the built
case (:mod:`pysphysics.plausibility`), each from its own docstring. ``tests/test_casefile.py``
fails when the committed file is stale.
"""

from __future__ import annotations

import sys

from . import plausibility
from .io.keys import Section, find_key, format_value, iter_sections, markdown_cell
from .io.schema import SCHEMA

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


def _default_cell(k, root: Section) -> str:
    """The Default cell: the value in code style, or, for a default that follows another key,
    each choice's value (``default_from``)."""
    if k.default_from is None:
        return f"`{markdown_cell(format_value(k.default))}`"
    selector, rule = k.default_from
    return ", ".join(f"`{markdown_cell(format_value(rule(c)))}` with `{selector} = "
                     f"{markdown_cell(format_value(c))}`" for c in find_key(selector, root).choices)


def reference_markdown(root: Section = SCHEMA) -> str:
    """The case file reference (docs/case_reference.md), generated from the schema."""
    out = [
        "# Case file reference",
        "",
        "<!-- GENERATED from pysphysics/io/schema.py by "
        "`python -m pysphysics.case_reference > docs/case_reference.md`; do not edit by hand. -->",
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
                out.append(f"| `{k.name}` | {k.type_name} | {markdown_cell(k.unit)} | {_default_cell(k, root)} "
                           f"| {markdown_cell(allowed) or 'any'} | {markdown_cell(doc)} |")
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
    out.append("## Checks of the built case")
    out.append("")
    out.append("Made by `pysphysics check` and `pysphysics run` once the particles are generated")
    out.append("and the first time step is known (`pysphysics.plausibility`), before any step:")
    out.append("")
    for check in plausibility.CHECKS:
        text = " ".join(check.__doc__.strip().split("\n\n")[0].split())
        out.append(f"* {markdown_cell(text)}")
    out.append("")
    return "\n".join(out)


if __name__ == "__main__":
    sys.stdout.write(reference_markdown())

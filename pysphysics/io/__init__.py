"""Input/output: case files (:mod:`.casefile`, keys declared in :mod:`.schema`).

``load_case``, ``CaseError`` and ``Case`` are imported lazily so that
``python -m pysphysics.io.schema`` does not import the schema twice.
"""

__all__ = ["load_case", "CaseError", "Case", "parse_override"]


def __getattr__(name):
    if name in __all__:
        from . import casefile

        return getattr(casefile, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

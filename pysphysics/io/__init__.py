"""Input/output: case files (:mod:`.casefile`, keys declared in :mod:`.schema`).

``load_case``, ``CaseError`` and ``Case`` are imported lazily, so that importing one of the
submodules (the meta-schema, the writers) does not load the loader.
"""

__all__ = ["load_case", "CaseError", "Case", "parse_override"]


def __getattr__(name):
    if name in __all__:
        from . import casefile

        return getattr(casefile, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

"""Imports only downward: the package's import graph, drawn from the sources, has no circle and no
arrow from a room to a room of a higher level (docs/developer_guide.md, "The rooms").

Every import counts, at module level or inside a function: a deferred import is still an arrow.
"""

import ast

from conftest import REPO

PACKAGE = REPO / "pysphysics"

#: the level of each room (docs/developer_guide.md); a module may import from its level and below
LEVELS = {
    6: ["cli"],
    5: ["runner", "study", "case_reference", "post.validate_dambreak", "post.validate_waves",
        "post.validate_second_order", "post.validate_sloshing",
        "post.validate_sloshing_experiment", "post.validate_floating",
        "post.validate_ship_section"],
    4: ["assemble", "plausibility", "observers", "rundir", "post",
        # a run spread over MPI ranks: what the runner does differently
        "parallel.run"],
    3: ["io"],
    2: ["boundaries", "cases",
        # the GPU backend compiles the boundary passes' per-particle functions (mDBC, damping,
        # the motions) for the device, so it sits beside them, above the seam it implements
        "backends.cuda", "backends.cuda_kernels", "backends.cuda_sort"],
    1: ["solver", "integrators", "scheme", "filters", "sps", "gradients", "guards", "backends",
        "bodies",
        # the backend over one slab: wraps a backend from outside
        "parallel.distributed"],
    0: ["kernels", "terms", "eos", "neighbours", "neighbour_lists", "reductions", "linalg",
        "interpolation", "waves", "particles", "derived", "memory", "registry", "jit",
        "__init__",
        # the MPI world (mpi4py imported only under a launcher) and the slabs (numpy only)
        "parallel",
        # numpy only, no pysphysics module: what ParaView's Python imports (the SPH filters)
        "post.sph_numpy",
        # numpy only: the linear 2D radiation theory of floating sections
        "post.radiation2d"],
}


def module_name(path) -> str:
    rel = path.relative_to(PACKAGE).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__" and len(parts) > 1:
        parts = parts[:-1]
    return ".".join(parts)


def level_of(module: str) -> int:
    """The level of the most specific room that holds ``module``."""
    best, best_len = None, -1
    for level, rooms in LEVELS.items():
        for room in rooms:
            if (module == room or module.startswith(room + ".")) and len(room) > best_len:
                best, best_len = level, len(room)
    assert best is not None, f"pysphysics.{module} is in no room of LEVELS: add it"
    return best


def imports_of(path, module: str) -> set[str]:
    """The pysphysics modules ``path`` imports (relative imports resolved)."""
    tree = ast.parse(path.read_text())
    package = module.split(".") if path.name == "__init__.py" else module.split(".")[:-1]
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - node.level + 1] if node.level > 1 else package
                target = ".".join(base + ([node.module] if node.module else []))
            elif node.module and node.module.startswith("pysphysics"):
                target = node.module[len("pysphysics."):] if node.module != "pysphysics" else ""
            else:
                continue
            names = [a.name for a in node.names]
            for name in names:  # "from . import schema" imports a module
                candidate = f"{target}.{name}" if target else name
                if (PACKAGE / candidate.replace(".", "/")).with_suffix(".py").exists() or (
                        PACKAGE / candidate.replace(".", "/") / "__init__.py").exists():
                    out.add(candidate)
                elif target:
                    out.add(target)
        elif isinstance(node, ast.Import):
            for a in node.names:
                if a.name.startswith("pysphysics."):
                    out.add(a.name[len("pysphysics."):])
    return {m for m in out if m and m != module}


def graph() -> dict[str, set[str]]:
    return {module_name(p): imports_of(p, module_name(p)) for p in PACKAGE.rglob("*.py")}


def test_no_import_goes_up():
    upward = []
    for module, targets in graph().items():
        for t in targets:
            if level_of(t) > level_of(module):
                upward.append(f"pysphysics.{module} (level {level_of(module)}) imports "
                              f"pysphysics.{t} (level {level_of(t)})")
    assert not upward, "\n".join(sorted(upward))


def test_no_import_circle():
    g = graph()
    state, stack, circles = {}, [], []

    def visit(m):
        state[m] = "open"
        stack.append(m)
        for t in sorted(g.get(m, ())):
            t = t if t in g else t.rsplit(".", 1)[0]
            if state.get(t) == "open":
                circles.append(" -> ".join(stack[stack.index(t):] + [t]))
            elif t in g and t not in state:
                visit(t)
        stack.pop()
        state[m] = "done"

    for m in sorted(g):
        if m not in state:
            visit(m)
    assert not circles, "\n".join(circles)


def test_the_check_sees_an_upward_import(tmp_path):
    """The graph is read from the sources: an arrow that goes up is found (so the tests above can
    fail)."""
    f = PACKAGE / "kernels.py"
    assert "runner" not in imports_of(f, "kernels")
    fake = tmp_path / "kernels.py"
    fake.write_text(f.read_text() + "\nfrom .runner import run_case\n")
    assert "runner" in imports_of(fake, "kernels") and level_of("runner") > level_of("kernels")

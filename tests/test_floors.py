"""The four floors (DESIGN.md "Layout"): engine, geometry, verification, application.

Every module's imports are read with ``ast`` (nothing is imported). The test fails on
* an upward import (a floor importing one above it; the engine importing anything of ours but
  itself; the engine importing ``rodmag.app``);
* a circle among module-level imports of our modules;
* an import inside a function that dodges a circle (the imported module reaches the importing
  one through module-level imports);
* a third-party package imported at module level by the engine other than numpy, scipy, numba.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("rodmag", "lattices", "validation")
ENGINE_THIRD_PARTY = {"numpy", "scipy", "numba"}


def floor(module: str) -> int:
    """1 engine, 2 geometry, 3 verification, 4 application."""
    if module == "rodmag.app" or module.startswith("rodmag.app."):
        return 4
    top = module.split(".")[0]
    return {"rodmag": 1, "lattices": 2, "validation": 3}[top]


def modules() -> dict[str, Path]:
    out = {}
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            rel = path.relative_to(ROOT).with_suffix("")
            parts = list(rel.parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join(parts)] = path
    return out


MODULES = modules()


def _resolve(module: str, is_package: bool, node: ast.ImportFrom) -> str:
    if node.level == 0:
        return node.module or ""
    base = module.split(".") if is_package else module.split(".")[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def _ours(name: str) -> str | None:
    """The module of ours that ``name`` refers to (longest existing prefix), or None."""
    if name.split(".")[0] not in PACKAGES:
        return None
    parts = name.split(".")
    while parts:
        cand = ".".join(parts)
        if cand in MODULES:
            return cand
        parts.pop()
    return None


class _Imports(ast.NodeVisitor):
    def __init__(self, module: str, is_package: bool):
        self.module, self.is_package = module, is_package
        self.depth = 0  # > 0 inside a function body
        self.type_checking = 0
        self.found: list[tuple[str, bool, int]] = []  # (imported name, in function, line)

    def visit_FunctionDef(self, node):
        self.depth += 1
        self.generic_visit(node)
        self.depth -= 1

    visit_AsyncFunctionDef = visit_FunctionDef

    def visit_If(self, node):
        test = ast.unparse(node.test)
        if "TYPE_CHECKING" in test:  # annotations only, never executed
            return
        self.generic_visit(node)

    def visit_Import(self, node):
        for alias in node.names:
            self.found.append((alias.name, self.depth > 0, node.lineno))

    def visit_ImportFrom(self, node):
        base = _resolve(self.module, self.is_package, node)
        for alias in node.names:
            full = f"{base}.{alias.name}" if base else alias.name
            # "from pkg import submodule" imports the submodule; else the name is in base
            self.found.append((full if _ours(full) == full else base, self.depth > 0,
                               node.lineno))


def _imports():
    table = {}
    for mod, path in MODULES.items():
        v = _Imports(mod, path.name == "__init__.py")
        v.visit(ast.parse(path.read_text(), filename=str(path)))
        table[mod] = v.found
    return table


IMPORTS = _imports()


def _module_graph() -> dict[str, set[str]]:
    graph = {m: set() for m in MODULES}
    for mod, found in IMPORTS.items():
        for name, in_function, _ in found:
            target = _ours(name)
            if target is not None and target != mod and not in_function:
                graph[mod].add(target)
                # importing a submodule runs its package's __init__ first
                parent = target.rsplit(".", 1)[0] if "." in target else None
                while parent:
                    if parent in MODULES and parent != mod and not mod.startswith(parent + "."):
                        graph[mod].add(parent)
                    parent = parent.rsplit(".", 1)[0] if "." in parent else None
    return graph


GRAPH = _module_graph()


def _reaches(src: str, dst: str) -> bool:
    seen, stack = set(), [src]
    while stack:
        m = stack.pop()
        if m == dst:
            return True
        if m in seen:
            continue
        seen.add(m)
        stack.extend(GRAPH[m])
    return False


def test_the_tree_is_what_the_floors_expect():
    for name in ("rodmag", "rodmag.app", "rodmag.app.cli", "lattices", "lattices.problems",
                 "lattices.supports", "lattices.measures", "validation", "validation.paper",
                 "validation.convergence", "validation.fem", "validation.report"):
        assert name in MODULES, name


@pytest.mark.parametrize("module", sorted(MODULES))
def test_no_upward_import(module):
    mine = floor(module)
    for name, _, line in IMPORTS[module]:
        target = _ours(name)
        if target is None:
            continue
        assert floor(target) <= mine, (
            f"{module} (floor {mine}) imports {target} (floor {floor(target)}) at line {line}")


@pytest.mark.parametrize("module", sorted(m for m in MODULES if floor(m) == 1))
def test_engine_imports_only_numpy_scipy_numba(module):
    for name, in_function, line in IMPORTS[module]:
        top = name.split(".")[0]
        if top in PACKAGES or top in sys.stdlib_module_names or in_function:
            continue  # ours is checked above; lazy optional imports live inside functions
        assert top in ENGINE_THIRD_PARTY, f"{module} imports {name} at line {line}"


def test_no_import_circle():
    index, low, on_stack, stack, sccs = {}, {}, set(), [], []
    counter = [0]

    def strongconnect(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        for w in GRAPH[v]:
            if w not in index:
                strongconnect(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                sccs.append(sorted(comp))

    for v in sorted(GRAPH):
        if v not in index:
            strongconnect(v)
    assert not sccs, f"import circles: {sccs}"


@pytest.mark.parametrize("module", sorted(MODULES))
def test_no_function_import_that_dodges_a_circle(module):
    for name, in_function, line in IMPORTS[module]:
        target = _ours(name)
        if not in_function or target is None or target == module:
            continue
        assert not _reaches(target, module), (
            f"{module} imports {target} inside a function (line {line}) to dodge a circle: "
            f"{target} imports {module} at module level")


def test_the_checker_catches_an_upward_import_and_a_circle():
    """The checker itself can fail: a made-up engine module importing lattices, and a circle."""
    tree = ast.parse("import lattices\nfrom rodmag import app\n")
    v = _Imports("rodmag.fake", False)
    v.visit(tree)
    targets = {_ours(n) for n, _, _ in v.found}
    assert "lattices" in targets and "rodmag.app" in targets
    assert any(floor(t) > floor("rodmag.fake") for t in targets if t)
    saved = {k: set(s) for k, s in GRAPH.items()}
    try:
        GRAPH["rodmag.so3"].add("rodmag.solver")
        GRAPH["rodmag.solver"].add("rodmag.so3")
        assert _reaches("rodmag.so3", "rodmag.solver") and _reaches("rodmag.solver", "rodmag.so3")
    finally:
        GRAPH.clear()
        GRAPH.update(saved)

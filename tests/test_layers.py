"""The import graph of ``had_lightning``: floors, no circles, who may import Lightning.

Every ``import`` in every module is read from its source (``ast``), at module level and
inside functions alike (a lazy import is still an edge: it only moves the circle to run
time). ``FLOORS`` is the one place the layering is written down: a module may import its
own floor and the floors below it, never above, and the graph has no circle at all, between
modules or between the top-level packages.
"""

from __future__ import annotations

import ast
from functools import cache
from pathlib import Path

import pytest

PACKAGE = "had_lightning"
ROOT = Path(__file__).resolve().parents[1] / PACKAGE

#: The floors, lowest first: a unit (a top-level module or subpackage of ``had_lightning``)
#: imports only units on its own floor or below. "" is ``had_lightning/__init__`` (the lazy
#: API facade over ``apps.api``).
FLOORS: dict[str, int] = {
    # 0: plain building blocks, no knowledge of the task's data or networks.
    "version": 0, "roots": 0, "threads": 0, "stops": 0, "geometry": 0, "metrics": 0, "diffusion": 0,
    # 1: data, the plain networks (and their losses), the protocol's evaluation loop, paths.
    "data": 1, "models": 1, "evaluation": 1, "paths": 1, "provenance": 1,
    # 2: the one composed experiment config.
    "config": 2,
    # 3: Lightning-free inference: checkpoint files -> networks -> sampling plan -> denoisers
    #    -> predictor -> backend -> ONNX export.
    "inference": 3,
    # 4: Lightning: the module (built from a checkpoint), the data module, fit/test.
    "training": 4,
    # 5: what a user runs: commands, file formats, rendering, streaming, the Python API.
    "apps": 5,
    # 6: measurements and sweeps over trained runs.
    "bench": 6, "sweeps": 6,
    # 7: the command line and the package facade.
    "cli": 7, "__main__": 7, "": 7,
}

#: Packages that must not import these, directly or through any module of ours they import.
FORBIDDEN: dict[str, tuple[str, ...]] = {
    "inference": ("lightning", "pytorch_lightning"),
    "config": ("lightning", "pytorch_lightning"),
    "models": ("lightning", "pytorch_lightning"),
    "diffusion": (f"{PACKAGE}.models", f"{PACKAGE}.data", "lightning"),
    # What a user runs needs no Lightning: the wheel's inference install has none (issue 25).
    "apps": ("lightning", "pytorch_lightning", f"{PACKAGE}.training"),
}

#: Packages whose ``__init__`` docstring says what they own and what they may import.
DOCUMENTED = ("inference", "training", "apps", "bench", "sweeps")


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


@cache
def all_modules() -> dict[str, Path]:
    return {module_name(p): p for p in sorted(ROOT.rglob("*.py"))}


def imported(path: Path, modules: dict[str, Path]) -> set[str]:
    """Every name ``path`` imports (module level and inside functions), made absolute.

    ``from pkg import name`` is an edge to ``pkg.name`` when that is a module of ours, else
    to ``pkg`` itself (its ``__init__`` runs and hands out ``name``)."""
    me = module_name(path)
    package = me if path.name == "__init__.py" else me.rpartition(".")[0]
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                source = ".".join(base + ([node.module] if node.module else []))
            else:
                source = node.module or ""
            for alias in node.names:
                full = f"{source}.{alias.name}"
                out.add(full if full in modules else source)
    return out


@cache
def graph() -> dict[str, set[str]]:
    """Our modules -> the modules of ours they import."""
    modules = all_modules()
    return {name: {n for n in imported(path, modules) if n in modules and n != name} for name, path in modules.items()}


def unit(module: str) -> str:
    """``had_lightning.apps.online`` -> ``apps``; ``had_lightning`` -> ""."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else ""


def cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    """One circle per strongly connected component of more than one node (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    components: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(edges.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                components.append(component)

    for v in sorted(edges):
        if v not in index:
            visit(v)
    circles = []  # a shortest circle through each member of each component, each circle once
    for component in components:
        for start in sorted(component):
            circle = _circle(edges, set(component), start)
            if set(circle) not in [set(c) for c in circles]:
                circles.append(circle)
    return circles


def _circle(edges: dict[str, set[str]], component: set[str], start: str) -> list[str]:
    """A shortest path from ``start`` back to it inside ``component``: a -> b -> ... -> a."""
    paths = {start: [start]}
    frontier = [start]
    while frontier:
        nxt = []
        for v in frontier:
            for w in sorted(edges.get(v, ())):
                if w == start:
                    return paths[v] + [start]
                if w in component and w not in paths:
                    paths[w] = paths[v] + [w]
                    nxt.append(w)
        frontier = nxt
    return sorted(component)


def test_every_unit_has_a_floor():
    missing = sorted({unit(m) for m in all_modules()} - set(FLOORS))
    assert not missing, f"add these to FLOORS in tests/test_layers.py: {missing}"


def test_no_import_circle_between_modules():
    found = cycles(graph())
    assert not found, "import circles:\n" + "\n".join(" -> ".join(c) for c in found)


def test_no_import_circle_between_packages():
    edges: dict[str, set[str]] = {}
    for a, targets in graph().items():
        edges.setdefault(unit(a) or "<top>", set()).update(unit(b) or "<top>" for b in targets if unit(b) != unit(a))
    found = cycles(edges)
    assert not found, "package circles:\n" + "\n".join(" -> ".join(c) for c in found)


def test_no_import_from_a_higher_floor():
    bad = sorted(f"{a} (floor {FLOORS[unit(a)]}) imports {b} (floor {FLOORS[unit(b)]})"
                 for a, targets in graph().items() for b in targets
                 if unit(a) in FLOORS and unit(b) in FLOORS and FLOORS[unit(b)] > FLOORS[unit(a)])
    assert not bad, "imports from a higher floor:\n" + "\n".join(bad)


@pytest.mark.parametrize("package", sorted(FORBIDDEN))
def test_forbidden_imports(package):
    """Checked through everything the package imports of ours, not only its own files: an
    ``inference`` that reached Lightning through ``config`` would still import Lightning."""
    modules, edges = all_modules(), graph()
    reached, todo = set(), [m for m in modules if unit(m) == package]
    while todo:
        m = todo.pop()
        if m not in reached:
            reached.add(m)
            todo.extend(edges[m])
    bad = sorted(f"{name} imports {target}" for name in reached for target in imported(modules[name], modules)
                 for banned in FORBIDDEN[package] if target == banned or target.startswith(banned + "."))
    assert not bad, f"{package}/ reaches what it must not:\n" + "\n".join(bad)


@pytest.mark.parametrize("package", DOCUMENTED)
def test_package_docstring_names_what_it_owns_and_may_import(package):
    init = ROOT / package / "__init__.py"
    assert init.exists(), f"{package}/ has no __init__.py"
    doc = ast.get_docstring(ast.parse(init.read_text())) or ""
    assert "owns" in doc.lower(), f"{package}/__init__.py: its docstring should say what it owns"
    assert "may import" in doc.lower(), f"{package}/__init__.py: its docstring should say what it may import"
    below = sorted(u for u, floor in FLOORS.items() if u and floor < FLOORS[package])
    allowed = doc.lower().split("may import", 1)[1]
    unnamed = [u for u in below if f"``{u}``" not in allowed and u not in allowed.split()]
    used = {unit(b) for a, targets in graph().items() if unit(a) == package for b in targets} - {package, ""}
    missing = sorted(set(unnamed) & used)
    assert not missing, f"{package}/__init__.py imports {missing} but its 'may import' sentence does not name them"

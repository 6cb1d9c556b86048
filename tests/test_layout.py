"""The layout rules of docs/ARCHITECTURE.md, checked on the source tree (AST, no imports run
except the packages' front doors).

A concept per module, a package per concept: every package has a front door (`__init__.py`
with a docstring and an `__all__` that it really binds), no module is split into prefix-named
siblings, no import cycle (lazy imports included), no two public classes share a name, and the
ground station imports nothing from the emulator.
"""

from __future__ import annotations

import ast
import importlib
from collections import defaultdict
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
HOST = ROOT / "firmware" / "host"
TREES = {"groundstation": ROOT, "firmware_emu": ROOT, "qlcore": HOST, "fwdiff": HOST}


def _modules() -> dict[str, Path]:
    out: dict[str, Path] = {}
    for top, base in TREES.items():
        for f in sorted((base / top).rglob("*.py")):
            parts = list(f.relative_to(base).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join(parts)] = f
    return out


MODULES = _modules()
TREES_AST = {m: ast.parse(f.read_text(), str(f)) for m, f in MODULES.items()}
PACKAGES = sorted(m for m, f in MODULES.items() if f.name == "__init__.py")


def _imports(module: str) -> set[str]:
    """Our modules that importing `module` runs, lazy (function-level) imports included."""
    out: set[str] = set()
    for node in ast.walk(TREES_AST[module]):
        targets: list[str] = []
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            targets = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
        elif isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        for t in targets:
            if t not in MODULES or module.startswith(t + "."):
                continue  # not ours, or the importer's own package (already running)
            out.add(t)
            # importing a.b.c runs a and a.b first, unless the importer is inside them
            parts = t.split(".")
            for i in range(1, len(parts)):
                parent = ".".join(parts[:i])
                if not (module == parent or module.startswith(parent + ".")):
                    out.add(parent)
    out.discard(module)
    return out


GRAPH = {m: _imports(m) for m in MODULES}


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one node (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_no_import_cycle_between_modules() -> None:
    assert _cycles(GRAPH) == []


def test_packages_depend_on_each_other_without_cycles() -> None:
    """groundstation.station → groundstation.protocol is fine; and back would be a cycle."""

    def pkg(m: str) -> str:
        return ".".join(m.split(".")[:2])

    graph: dict[str, set[str]] = defaultdict(set)
    for m, targets in GRAPH.items():
        for t in targets:
            if pkg(m) != pkg(t) and "." in m and "." in t:
                graph[pkg(m)].add(pkg(t))
    assert _cycles(dict(graph)) == []


def test_the_ground_station_imports_nothing_from_the_emulator() -> None:
    bad = {
        m: sorted(t for t in ts if t.startswith("firmware_emu"))
        for m, ts in GRAPH.items()
        if m.startswith("groundstation")
    }
    assert {m: ts for m, ts in bad.items() if ts} == {}


@pytest.mark.parametrize("package", PACKAGES)
def test_every_package_has_a_front_door(package: str) -> None:
    """A docstring that says what the package is for, an `__all__` that is bound, and imports
    from the package's own modules only (a front door, not a hub for other packages)."""
    tree = TREES_AST[package]
    doc = ast.get_docstring(tree)
    assert doc and len(doc) > 20, f"{package}: no docstring"
    names = [
        n
        for n in tree.body
        if isinstance(n, (ast.Assign, ast.AnnAssign))
        and any(
            isinstance(t, ast.Name) and t.id == "__all__"
            for t in (n.targets if isinstance(n, ast.Assign) else [n.target])
        )
    ]
    assert names, f"{package}: no __all__"
    for node in tree.body:
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            top = node.module.split(".")[0]
            if top in TREES:
                assert node.module.startswith(package + "."), (
                    f"{package} re-exports {node.module}: import it where it is defined"
                )
    if package.split(".")[0] in ("qlcore", "fwdiff"):
        return  # importing them builds the C library; their names are checked by their tests
    mod = importlib.import_module(package)
    missing = [n for n in mod.__all__ if not hasattr(mod, n)]
    assert missing == [], f"{package}.__all__ names unbound {missing}"


def test_only_front_doors_have_an_all() -> None:
    """`__all__` in an ordinary module is how a re-export hub starts."""
    bad = []
    for m, tree in TREES_AST.items():
        if MODULES[m].name == "__init__.py":
            continue
        for n in tree.body:
            if isinstance(n, ast.Assign) and any(
                isinstance(t, ast.Name) and t.id == "__all__" for t in n.targets
            ):
                bad.append(m)
    assert bad == []


def test_no_module_is_split_into_prefix_named_siblings() -> None:
    """`runtime.py` beside `runtime_core.py`, or `autopilot_types.py` beside
    `autopilot_params.py`: a concept that outgrew a module becomes a package instead."""
    bad = []
    for package in PACKAGES:
        d = MODULES[package].parent
        names = sorted(
            p.stem if p.is_file() else p.name
            for p in d.iterdir()
            if (p.suffix == ".py" and p.stem != "__init__") or (p / "__init__.py").exists()
        )
        by_prefix: dict[str, list[str]] = defaultdict(list)
        for n in names:
            if "_" in n.strip("_"):
                by_prefix[n.strip("_").split("_")[0]].append(n)
        for prefix, group in by_prefix.items():
            if prefix in names or len(group) > 1:
                bad.append(f"{package}: {sorted(set(group) | ({prefix} & set(names)))}")
    assert bad == []


def test_no_two_public_classes_share_a_name() -> None:
    where: dict[str, list[str]] = defaultdict(list)
    for m, tree in TREES_AST.items():
        for n in tree.body:
            if isinstance(n, ast.ClassDef) and not n.name.startswith("_"):
                where[n.name].append(m)
    assert {k: v for k, v in where.items() if len(v) > 1} == {}


def test_every_package_has_one_error_root() -> None:
    """Exceptions a package defines live in its `errors` module, under one root class."""
    bad = []
    for package in PACKAGES:
        for m, tree in TREES_AST.items():
            if m.rpartition(".")[0] != package or m.endswith(".errors"):
                continue
            for n in tree.body:
                if isinstance(n, ast.ClassDef) and not n.name.startswith("_"):
                    bases = {ast.unparse(b) for b in n.bases}
                    if n.name.endswith("Error") and not bases & {"AssertionError"}:
                        bad.append(f"{m}.{n.name}: define it in {package}.errors")
        errors = f"{package}.errors"
        if errors in TREES_AST:
            classes = [n for n in TREES_AST[errors].body if isinstance(n, ast.ClassDef)]
            local = {c.name for c in classes}
            roots = [c.name for c in classes if not {ast.unparse(b) for b in c.bases} & local]
            assert len(roots) == 1, f"{errors}: roots {roots}"
    assert bad == []

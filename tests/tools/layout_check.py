"""Every top-level definition that moved in the layout change (issue 11) is unchanged.

    python tests/tools/layout_check.py [BASE_COMMIT] [--at COMMIT]

For each module of the tree at BASE_COMMIT (default `layout_moves.BASE_COMMIT`), every
top-level function, class and assignment is looked up where `layout_moves` says it went and
compared as an AST (`ast.dump`, so comments and formatting do not count), after applying the
renames of `layout_moves.RENAMES` to the old one. Imports are not compared (their paths are
what the move changed). Prints one line per module and the definitions that differ, if any,
and exits 1 if any differs or is missing; `--allow NAME` lists definitions changed on purpose.
"""

from __future__ import annotations

import argparse
import ast
import re
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from layout_moves import BASE_COMMIT, DEF_MOVES, MOVES, RENAMES

ROOT = Path(__file__).resolve().parents[2]
HOST_PREFIXES = ("qlcore", "fwdiff")


def git(*args: str) -> str:
    return subprocess.check_output(
        ["git", "-C", str(ROOT), *args], text=True, stderr=subprocess.DEVNULL
    )


def module_of(path: str) -> str | None:
    parts = list(Path(path).with_suffix("").parts)
    if parts[:2] == ["firmware", "host"]:
        parts = parts[2:]
    elif parts[0] not in ("groundstation", "firmware_emu"):
        return None
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def new_source(module: str, at: str | None) -> str | None:
    """The module's text in the working tree (at=None) or at commit `at`; None if absent."""
    parts = module.split(".")
    base = Path("firmware/host") if parts[0].startswith(HOST_PREFIXES) else Path()
    p = base.joinpath(*parts)
    for cand in (p / "__init__.py", p.with_suffix(".py")):
        if at is None:
            if (ROOT / cand).exists():
                return (ROOT / cand).read_text()
        else:
            try:
                return git("show", f"{at}:{cand.as_posix()}")
            except subprocess.CalledProcessError:
                continue
    return None


def top_level(tree: ast.Module) -> dict[str, ast.stmt]:
    out: dict[str, ast.stmt] = {}
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            out[node.name] = node
        elif isinstance(node, (ast.Assign, ast.AnnAssign)):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            for t in targets:
                if isinstance(t, ast.Name) and t.id != "__all__":
                    out[t.id] = node
    return out


_DOTTED = {k: v for k, v in MOVES.items() if k != v}
_DOTTED_RE = re.compile(
    r"(?<![\w.])(" + "|".join(re.escape(k) for k in sorted(_DOTTED, key=len, reverse=True)) + r")\b"
)


class Renamer(ast.NodeTransformer):
    def __init__(self, names: dict[str, str]) -> None:
        self.names = names

    def visit_Name(self, node: ast.Name) -> ast.Name:
        node.id = self.names.get(node.id, node.id)
        return node

    def visit_FunctionDef(self, node: ast.FunctionDef) -> ast.AST:
        node.name = self.names.get(node.name, node.name)
        return self.generic_visit(node)

    def visit_ClassDef(self, node: ast.ClassDef) -> ast.AST:
        node.name = self.names.get(node.name, node.name)
        return self.generic_visit(node)

    def visit_Attribute(self, node: ast.Attribute) -> ast.AST:
        """`qlcore.Firmware`: a renamed name reached through its module."""
        self.generic_visit(node)
        if isinstance(node.value, ast.Name):
            node.attr = self.names.get(f"{node.value.id}.{node.attr}", node.attr)
        return node

    def visit_alias(self, node: ast.alias) -> ast.alias:
        node.name = self.names.get(node.name, node.name)
        return node

    def visit_Constant(self, node: ast.Constant) -> ast.Constant:
        """Module names and paths in strings (subprocess `-m`, messages) read with the new ones."""
        if isinstance(node.value, str):
            v = _PATH_RE.sub(lambda m: _PATHS[m.group(1)], node.value)
            node.value = _DOTTED_RE.sub(lambda m: _DOTTED[m.group(1)], v)
        return node


def rename_map(module: str, tree: ast.Module, old_source: dict[str, ast.Module]) -> dict[str, str]:
    """Local names of `module` that now have another name: its own renamed definitions and
    the renamed names it imports (directly or through one re-exporting module)."""
    out = {old: new for (m, old), new in RENAMES.items() if m == module}
    for node in ast.walk(tree):
        if not isinstance(node, ast.ImportFrom) or not node.module:
            continue
        for a in node.names:
            src = node.module
            if (src, a.name) not in RENAMES and src in old_source:
                for sub in ast.walk(old_source[src]):  # one level of re-export
                    if (
                        isinstance(sub, ast.ImportFrom)
                        and sub.module
                        and any(x.name == a.name for x in sub.names)
                    ):
                        src = sub.module
            if (src, a.name) in RENAMES:
                out[a.asname or a.name] = RENAMES[(src, a.name)]
    for node in ast.walk(tree):  # `import qlcore` … `qlcore.Firmware`
        if isinstance(node, ast.Import):
            for a in node.names:
                for (m, old), new in RENAMES.items():
                    if m.startswith(a.name + "_"):
                        out[f"{a.asname or a.name}.{old}"] = new
    return out


def strip_docstrings(node: ast.AST) -> None:
    """Docstrings name modules by path, and those paths moved: compare code, not prose."""
    for n in ast.walk(node):
        body = getattr(n, "body", None)
        if (
            isinstance(body, list)
            and body
            and isinstance(body[0], ast.Expr)
            and isinstance(body[0].value, ast.Constant)
            and isinstance(body[0].value.value, str)
        ):
            body[0].value.value = ""


_PATHS = {
    (k if k.startswith(HOST_PREFIXES) else k.replace(".", "/")) + ".py": v.replace(".", "/") + ".py"
    for k, v in _DOTTED.items()
}
_PATH_RE = re.compile(
    r"(?<![\w/])(" + "|".join(re.escape(k) for k in sorted(_PATHS, key=len, reverse=True)) + r")"
)


class Normaliser(ast.NodeTransformer):
    """Imports inside bodies become the set of names they bind (their paths are what moved)."""

    def __init__(self) -> None:
        self.imported: set[str] = set()

    def visit_ImportFrom(self, node: ast.ImportFrom) -> None:
        self.imported.update(a.asname or a.name for a in node.names)
        return None

    def visit_Import(self, node: ast.Import) -> None:
        self.imported.update(a.asname or a.name for a in node.names)
        return None


def dump(node: ast.AST) -> str:
    strip_docstrings(node)
    norm = Normaliser()
    node = norm.visit(node)
    ast.fix_missing_locations(node)
    return ast.dump(node, include_attributes=False) + repr(sorted(norm.imported))


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("base", nargs="?", default=BASE_COMMIT)
    ap.add_argument("--at", help="compare with this commit instead of the working tree")
    ap.add_argument("--allow", action="append", default=[], help="MODULE.NAME changed on purpose")
    args = ap.parse_args(argv)
    def_moves = {(m, n): t for m, names, t in DEF_MOVES for n in names}
    new_trees: dict[str, dict[str, ast.stmt]] = {}
    moved = same = 0
    bad: list[str] = []
    old_source: dict[str, ast.Module] = {}
    for path in git("ls-tree", "-r", "--name-only", args.base).split():
        module = module_of(path) if path.endswith(".py") else None
        if module is not None:
            old_source[module] = ast.parse(git("show", f"{args.base}:{path}"))
    for module, tree in sorted(old_source.items()):
        old = top_level(tree)
        renames = rename_map(module, tree, old_source)
        for name, node in old.items():
            target = def_moves.get((module, name), MOVES.get(module, module))
            new_name = RENAMES.get((module, name), name)
            for where in (target, module):  # a later move may not have happened at --at
                if where not in new_trees:
                    text = new_source(where, args.at)
                    new_trees[where] = top_level(ast.parse(text)) if text is not None else {}
                new = new_trees[where].get(new_name)
                if new is not None:
                    break
            if target != module:
                moved += 1
            key = f"{module}.{name} -> {target}.{new_name}"
            if new is None:
                bad.append(f"missing: {key}")
                continue
            # names used inside the old body that were renamed (imports of renamed names)
            old_node = Renamer(renames).visit(ast.parse(ast.unparse(node)).body[0])
            if dump(old_node) == dump(ast.parse(ast.unparse(new)).body[0]):
                same += 1
            elif f"{module}.{name}" in args.allow:
                same += 1
                print(f"allowed change: {key}")
            else:
                bad.append(f"changed: {key}")
    print(f"{same} definitions unchanged ({moved} of them moved module), {len(bad)} not")
    for b in bad:
        print("  " + b)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

"""The package's layout rules: dependencies point one way, no private names across packages, small modules."""

from __future__ import annotations

import ast
from collections import defaultdict
from pathlib import Path

import lfdkit

ROOT = Path(lfdkit.__file__).resolve().parent
MAX_LINES = 620  # the guide is "about 600"


def _modules():
    return sorted(ROOT.rglob("*.py"))


def _package(path: Path) -> str:
    rel = path.relative_to(ROOT)
    return rel.parts[0] if len(rel.parts) > 1 else rel.stem


def _imports(path: Path):
    """(target module, imported names) of every ``lfdkit`` import in a file."""
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module and node.module.split(".")[0] == "lfdkit":
            yield node.module, [a.name for a in node.names]
        elif isinstance(node, ast.Import):
            for a in node.names:
                if a.name.split(".")[0] == "lfdkit":
                    yield a.name, []


def _graph() -> dict:
    edges = defaultdict(set)
    for path in _modules():
        pkg = _package(path)
        for module, _ in _imports(path):
            parts = module.split(".")
            if len(parts) > 1 and parts[1] != pkg:
                edges[pkg].add(parts[1])
    return edges


def test_top_level_packages_import_without_cycles():
    edges = _graph()

    def reachable(start: str) -> set:
        seen, stack = set(), [start]
        while stack:
            for nxt in edges.get(stack.pop(), ()):
                if nxt not in seen:
                    seen.add(nxt)
                    stack.append(nxt)
        return seen

    cycles = sorted(p for p in list(edges) if p in reachable(p))
    assert cycles == [], f"packages on an import cycle: {cycles} ({ {p: sorted(edges[p]) for p in cycles} })"
    # the foundations depend on nothing above them
    assert edges.get("core", set()) == set()
    assert edges.get("stats", set()) <= {"core"}


def test_no_private_name_is_imported_from_another_package():
    bad = []
    for path in _modules():
        pkg = _package(path)
        for module, names in _imports(path):
            parts = module.split(".")
            if len(parts) < 2 or parts[1] == pkg:
                continue
            private = [n for n in names if n.startswith("_") and not (n.startswith("__") and n.endswith("__"))]
            private += [p for p in parts[2:] if p.startswith("_") and not p.startswith("__")]
            if private:
                bad.append(f"{path.relative_to(ROOT)}: {module} {private}")
    assert bad == []


def test_no_module_is_much_over_600_lines():
    long = {str(p.relative_to(ROOT)): n for p in _modules() if (n := len(p.read_text(encoding="utf-8").splitlines())) > MAX_LINES}
    assert long == {}

"""The layers of docs/design.md §1: imports run one way, and no module imports itself round.

Every import statement of every module is read (function-level ones too: hiding a cycle in a
function does not remove it; only ``if TYPE_CHECKING:`` blocks, which never run, are left out).
``from package import name`` is an edge to the submodule ``name`` when there is one, else to the
package.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
LAYERS = {"alloc": 0, "feasibility": 1, "sim": 2, "cli": 3}  # lower never imports higher


def modules() -> dict[str, Path]:
    out = {}
    for folder in LAYERS:
        for path in sorted((ROOT / folder).glob("*.py")):
            name = f"hoverkit.{folder}" + ("" if path.stem == "__init__" else f".{path.stem}")
            out[name] = path
    return out


def _type_checking_lines(tree: ast.AST) -> set[int]:
    lines = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            for child in node.body:
                lines.update(range(child.lineno, (child.end_lineno or child.lineno) + 1))
    return lines


def edges() -> dict[str, set[str]]:
    mods = modules()
    graph: dict[str, set[str]] = {m: set() for m in mods}
    for name, path in mods.items():
        tree = ast.parse(path.read_text(encoding="utf-8"))
        skip = _type_checking_lines(tree)
        package = name if path.stem == "__init__" else name.rsplit(".", 1)[0]
        for node in ast.walk(tree):
            if getattr(node, "lineno", None) in skip:
                continue
            targets = []
            if isinstance(node, ast.ImportFrom):
                if node.level:
                    parts = package.split(".")
                    base = ".".join(parts[: len(parts) - node.level + 1])
                    source = f"{base}.{node.module}" if node.module else base
                else:
                    source = node.module or ""
                subs = [f"{source}.{a.name}" for a in node.names if f"{source}.{a.name}" in mods]
                rest = [a for a in node.names if f"{source}.{a.name}" not in mods]
                targets = subs + ([source] if rest else [])
            elif isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            graph[name].update(t for t in targets if t in mods and t != name)
    return graph


def layer(module: str) -> int:
    return LAYERS[module.split(".")[1]]


def test_imports_run_one_way():
    wrong = [f"{a} imports {b}" for a, bs in edges().items() for b in bs if layer(b) > layer(a)]
    assert wrong == []


def test_no_import_cycle():
    graph = edges()
    state: dict[str, int] = {}
    cycles = []

    def visit(node: str, stack: list[str]) -> None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                cycles.append(" -> ".join(stack[stack.index(nxt) :] + [nxt]))
            elif nxt not in state:
                visit(nxt, stack)
        stack.pop()
        state[node] = 2

    for node in sorted(graph):
        if node not in state:
            visit(node, [])
    assert cycles == []


def test_the_graph_sees_the_imports():
    """The test reads real edges (a guard against a parser that finds none)."""
    graph = edges()
    assert "hoverkit.alloc.qp_backends" in graph["hoverkit.feasibility.hover_polytope"]
    assert "hoverkit.alloc.allocation_result" in graph["hoverkit.alloc.tilt_allocation"]
    assert "hoverkit.alloc.tilt_allocation" in graph["hoverkit.alloc.allocation"]

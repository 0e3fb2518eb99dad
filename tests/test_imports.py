"""The layers of docs/design.md §1: imports run one way, and no module imports itself round.

Inside ``feasibility`` the sub-packages are layers too (``FEASIBILITY``).  Project code imports
each name from the module that defines it (no re-export hubs, no second import path), never a
private name of another module, and never from a package ``__init__`` (those are the public
faces for users).

Every import statement of every module is read (function-level ones too: hiding a cycle in a
function does not remove it; only ``if TYPE_CHECKING:`` blocks, which never run, are left out).
``from package import name`` is an edge to the submodule ``name`` when there is one, else to the
package.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
#: the top-level packages in import order: lower never imports higher
LAYERS = {
    "api": 0,  # the root modules: errors, results and the status words (not the package face)
    "numerics": 1,
    "model": 2,
    "formats": 3,
    "alloc": 3,
    "export": 4,
    "feasibility": 5,
    "sim": 6,
    "study": 7,
    "figures": 8,
    "report": 9,
    "cli": 10,
    "bench": 11,
}
#: feasibility's sub-packages in import order: a module imports only its own rank or lower
FEASIBILITY = {
    "static": 0,
    "relaxed": 0,
    "force_sets": 1,
    "tiltable": 2,
    "authority": 3,
    "audit": 4,
    "assumption_effects": 4,
    "vocabulary": 0,  # pure data: imports nothing of the layer
    "": 5,  # the package's own __init__
}


def modules(root: Path = ROOT) -> dict[str, Path]:
    out = {}
    for folder in LAYERS:
        for path in sorted((root / folder).rglob("*.py")):
            parts = path.relative_to(root / folder).with_suffix("").parts
            parts = tuple(p for p in parts if p != "__init__")
            if folder == "api":  # api/ is the package hoverkit itself; its face is no layer
                if parts:
                    out[".".join(("hoverkit", *parts))] = path
                continue
            out[".".join(("hoverkit", folder, *parts))] = path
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


def layer(module: str) -> tuple[int, int]:
    parts = module.split(".")
    if parts[1] not in LAYERS:  # a root module (hoverkit.errors, ...)
        return LAYERS["api"], 0
    sub = FEASIBILITY[parts[2] if len(parts) > 2 else ""] if parts[1] == "feasibility" else 0
    return LAYERS[parts[1]], sub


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
    assert "hoverkit.numerics.solvers.solve" in graph["hoverkit.feasibility.static.hover_polytope"]
    assert "hoverkit.alloc.allocation_result" in graph["hoverkit.alloc.tilt_allocation"]
    assert "hoverkit.alloc.tilt_allocation" in graph["hoverkit.alloc.allocation"]


def _defined(tree: ast.Module) -> set[str]:
    names = set()
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            names.add(node.name)
        elif isinstance(node, (ast.Assign, ast.AnnAssign)):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            names.update(n.id for t in targets for n in ast.walk(t) if isinstance(n, ast.Name))
    return names


def import_problems(root: Path = ROOT) -> list[str]:
    mods = modules(root)
    defined = {m: _defined(ast.parse(p.read_text(encoding="utf-8"))) for m, p in mods.items()}
    problems = []
    for name, path in mods.items():
        tree = ast.parse(path.read_text(encoding="utf-8"))
        package = name if path.stem == "__init__" else name.rsplit(".", 1)[0]
        for node in ast.walk(tree):
            if not isinstance(node, ast.ImportFrom):
                continue
            if node.level:
                parts = package.split(".")
                source = ".".join(parts[: len(parts) - node.level + 1])
                source = f"{source}.{node.module}" if node.module else source
            else:
                source = node.module or ""
            if source not in mods or source == name:
                continue
            where = f"{path.relative_to(root)}:{node.lineno}"
            is_package = mods[source].stem == "__init__"
            for alias in node.names:
                if f"{source}.{alias.name}" in mods:
                    continue  # a submodule
                if alias.name.startswith("_"):
                    problems.append(f"{where} imports the private {source}.{alias.name}")
                elif is_package and path.stem != "__init__":
                    problems.append(f"{where} imports {alias.name} from the package {source}")
                elif not is_package and alias.name not in defined[source]:
                    problems.append(f"{where} imports {alias.name} from {source}, not its home")
    return problems


def test_names_come_from_their_home_module():
    assert import_problems() == []


def test_the_import_rules_see_a_hub(tmp_path):
    """A module re-exporting a sibling's name, and one importing it from there, is caught."""
    fake = tmp_path / "alloc"
    fake.mkdir()
    (fake / "__init__.py").write_text("")
    (fake / "home.py").write_text("def thing():\n    return 1\n\n_secret = 2\n")
    (fake / "hub.py").write_text("from hoverkit.alloc.home import thing\n")
    (fake / "user.py").write_text(
        "from hoverkit.alloc.hub import thing\nfrom hoverkit.alloc.home import _secret\n"
    )
    for folder in ("feasibility", "sim", "cli"):
        (tmp_path / folder).mkdir()
    problems = import_problems(tmp_path)
    assert any("imports thing from hoverkit.alloc.hub, not its home" in p for p in problems)
    assert any("imports the private hoverkit.alloc.home._secret" in p for p in problems)


def test_no_package_exports_a_name_of_its_own_submodule():
    """``import pkg.mod as m`` would bind the exported function, not the module."""
    clashes = []
    for name, path in modules().items():
        if path.stem != "__init__":
            continue
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in tree.body:
            if isinstance(node, ast.ImportFrom):
                clashes += [
                    f"{name} exports {a.asname or a.name}"
                    for a in node.names
                    if f"{name}.{a.asname or a.name}" in modules()
                ]
    assert clashes == []


def test_only_figures_draw():
    """Every drawing is in ``figures/`` (docs/design.md §1): no other module imports matplotlib
    (function-level imports included); the command line and the report take their figures
    from there."""
    drawing = []
    for name, path in modules().items():
        if name.startswith("hoverkit.figures."):
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom):
                found = [node.module or ""]
            elif isinstance(node, ast.Import):
                found = [a.name for a in node.names]
            else:
                continue
            if any(m.split(".")[0] in ("matplotlib", "mpl_toolkits") for m in found):
                drawing.append(f"{path.relative_to(ROOT)}:{node.lineno}")
    assert drawing == []

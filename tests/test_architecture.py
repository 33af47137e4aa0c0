"""The one-way flow of docs/architecture.md: scene -> relations -> solvers -> pddl -> output; physics is handed what it needs.

Every import of a relscene module, at the top of a file or inside a function, is read from the source with ast, so a
lazy import that goes against the flow fails here as surely as a top-level one.
"""

from __future__ import annotations

import ast
from pathlib import Path

import networkx as nx
import pytest

ROOT = Path(__file__).resolve().parent.parent
# the folder of each subpackage (pyproject.toml's package-dir), and what it may import besides itself
FOLDERS = {"relations": "relations", "solvers": "solvers", "pddl": "pddl", "domains": "domains", "physics": "physics", "": "app"}
ALLOWED = {
    "relations": set(),
    "domains": set(),
    "solvers": {"relations"},
    "pddl": {"relations", "solvers", "domains"},
    "physics": {"relations", "solvers"},
}


def _modules():
    for layer, folder in FOLDERS.items():
        for path in sorted((ROOT / folder).glob("*.py")):
            stem = path.stem
            name = "relscene" + (f".{layer}" if layer else "") + ("" if stem == "__init__" else f".{stem}")
            yield layer, name, path


def _imports(path: Path) -> set[str]:
    out = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names if a.name.split(".")[0] == "relscene")
        elif isinstance(node, ast.ImportFrom) and node.module and node.module.split(".")[0] == "relscene":
            out.add(node.module)
    return out


def _layer(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 and parts[1] in ALLOWED else ""


MODULES = list(_modules())


def test_the_packages_are_all_found():
    layers = {layer for layer, _, _ in MODULES}
    assert layers == set(FOLDERS) and len(MODULES) > 30


@pytest.mark.parametrize(("layer", "name", "path"), [m for m in MODULES if m[0]], ids=[m[1] for m in MODULES if m[0]])
def test_imports_follow_the_flow(layer, name, path):
    against = sorted(m for m in _imports(path) if _layer(m) not in ALLOWED[layer] | {layer})
    assert not against, f"{name} imports {against}, against the flow of docs/architecture.md"


def test_no_module_imports_itself_round_a_circle():
    graph = nx.DiGraph()
    names = {name for _, name, _ in MODULES}
    for _, name, path in MODULES:
        graph.add_node(name)
        for m in _imports(path):
            target = m if m in names else m.rsplit(".", 1)[0]  # "from relscene.x import y": y may be a name in x
            if target in names and target != name and not target.endswith("relscene"):
                graph.add_edge(name, target)
    cycles = list(nx.simple_cycles(graph))
    assert not cycles, f"import circles: {cycles[:3]}"


def test_the_check_sees_a_wrong_import(tmp_path):
    """The rule itself can fail: a solver importing the planner side is against the flow."""
    bad = tmp_path / "bad.py"
    bad.write_text("def f():\n    from relscene.pddl.task import UnloadingTask\n")
    assert any(_layer(m) not in ALLOWED["solvers"] | {"solvers"} for m in _imports(bad))

"""Draw docs/architecture.png: relscene's packages and the imports between them, read from the source.

    python docs/architecture.py

The same reading of imports (ast, top-level and function-local) backs tests/test_architecture.py.
"""

from __future__ import annotations

import ast
import collections
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.patches import FancyArrowPatch, FancyBboxPatch  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
FOLDERS = {"relations": "relations", "solvers": "solvers", "pddl": "pddl", "domains": "domains", "physics": "physics", "app": "app"}
# where each package is drawn, and its one line
PLACE = {
    "relations": (0.0, 1.0, "scene, file format,\ncontacts (CPSN), ACT"),
    "solvers": (1.25, 1.0, "equilibrium programs,\nSUPP, support sets"),
    "pddl": (2.5, 1.0, "unloading task, PDDL,\nplanners"),
    "domains": (2.5, 2.1, "the domain files"),
    "physics": (1.25, -0.25, "MuJoCo: generation,\ntruth, replay, check"),
    "app": (3.75, -0.25, "CLI, pipeline, profiles,\nvalidation, batch,\nbench, pictures"),
}
# arcs for the arrows that would cross a box on a straight line
BEND = {("pddl", "relations"): 0.35, ("app", "relations"): -0.32, ("app", "solvers"): -0.12}


def package_imports() -> collections.Counter:
    edges = collections.Counter()
    for layer, folder in FOLDERS.items():
        for path in (ROOT / folder).glob("*.py"):
            for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
                names = []
                if isinstance(node, ast.ImportFrom) and node.module:
                    names = [node.module]
                elif isinstance(node, ast.Import):
                    names = [a.name for a in node.names]
                for name in names:
                    parts = name.split(".")
                    if parts[0] != "relscene":
                        continue
                    target = parts[1] if len(parts) > 1 and parts[1] in FOLDERS and parts[1] != "app" else "app"
                    if target != layer:
                        edges[(layer, target)] += 1
    return edges


def draw(out: Path) -> None:
    edges = package_imports()
    fig, ax = plt.subplots(figsize=(10, 4.6), dpi=100)
    ax.set_xlim(-0.55, 4.3)
    ax.set_ylim(-0.75, 2.55)
    ax.axis("off")
    boxes = {}
    for name, (x, y, text) in PLACE.items():
        boxes[name] = FancyBboxPatch((x - 0.45, y - 0.3), 0.9, 0.6, boxstyle="round,pad=0.02", fc="#eef3fb", ec="#34495e", lw=1.4)
        ax.add_patch(boxes[name])
        label = "relscene (app/)" if name == "app" else f"relscene.{name}"
        ax.text(x, y + 0.16, label, ha="center", va="center", fontsize=10, weight="bold")
        ax.text(x, y - 0.08, text, ha="center", va="center", fontsize=8)
    for (a, b), n in sorted(edges.items()):
        (xa, ya, _), (xb, yb, _) = PLACE[a], PLACE[b]
        arrow = FancyArrowPatch(
            (xa, ya), (xb, yb), arrowstyle="-|>", mutation_scale=14, color="#c0392b", lw=1.0 + 0.15 * min(n, 12),
            patchA=boxes[a], patchB=boxes[b], connectionstyle=f"arc3,rad={BEND.get((a, b), 0.0)}", alpha=0.85, zorder=3,
        )  # fmt: skip
        ax.add_patch(arrow)
    ax.set_title("relscene's packages: an arrow A -> B is 'A imports B' (read from the source; width: how often)", fontsize=10)
    fig.tight_layout()
    fig.savefig(out)


if __name__ == "__main__":
    draw(ROOT / "docs" / "architecture.png")

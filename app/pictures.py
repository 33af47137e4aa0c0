"""Pictures for people: the scene in 3-D and the ACT/SUPP relation graph (matplotlib, headless)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import networkx as nx  # noqa: E402
import numpy as np  # noqa: E402
from mpl_toolkits.mplot3d.art3d import Poly3DCollection  # noqa: E402

from relscene.analysis import Analysis  # noqa: E402
from relscene.relations.scene import id_key  # noqa: E402

FIGSIZE = (8.0, 6.0)
DPI = 100  # so a picture is 800 x 600 pixels
_FACES = [[0, 1, 3, 2], [4, 5, 7, 6], [0, 1, 5, 4], [2, 3, 7, 6], [0, 2, 6, 4], [1, 3, 7, 5]]


def support_depth(a: Analysis) -> dict[str, int]:
    """Longest chain of SUPP edges ending at each block (0: no movable block supports it)."""
    g = nx.DiGraph()
    g.add_nodes_from(a.scene.movable_ids)
    g.add_edges_from(a.supp.supp if a.supp else ())
    if not nx.is_directed_acyclic_graph(g):
        g = nx.condensation(g)
        members = nx.get_node_attributes(g, "members")
        depth_c = {n: 0 for n in g}
        for n in nx.topological_sort(g):
            for m in g.successors(n):
                depth_c[m] = max(depth_c[m], depth_c[n] + 1)
        return {b: depth_c[n] for n, bs in members.items() for b in bs}
    depth = {n: 0 for n in g}
    for n in nx.topological_sort(g):
        for m in g.successors(n):
            depth[m] = max(depth[m], depth[n] + 1)
    return depth


_ARROWS = {"top": "\u2191", "door": "\u2192"}  # the corridor a step takes: lifted up, out through the door


def draw_scene(a: Analysis, path: str, order=None, steps=None) -> None:
    """3-D boxes, coloured by support depth, or numbered by unloading order (first removed = 1).

    steps: the plan's ((blocks, corridor), ...): numbered by step (a group's blocks share
    a number), each with its corridor's arrow (up: top, right: door).
    """
    via = {}
    if steps is not None:
        order = [b for g, _ in steps for b in g]
        via = {b: (k + 1, _ARROWS.get(c, "")) for k, (g, c) in enumerate(steps) for b in g}
    fig = plt.figure(figsize=FIGSIZE, dpi=DPI)
    ax = fig.add_subplot(projection="3d")
    depth = support_depth(a)
    cmap = plt.get_cmap("viridis")
    top = max(depth.values(), default=0) or 1
    rank = {b: i + 1 for i, b in enumerate(order or ())}
    for b in a.scene.blocks:
        V = b.vertices_W
        if b.static:
            color, alpha = "#bbbbbb", 0.25
        elif order is not None:
            color, alpha = (cmap(1 - (rank[b.id] - 1) / max(len(rank), 1)) if b.id in rank else "#d62728"), 0.85
        else:
            color, alpha = cmap(depth.get(b.id, 0) / top), 0.85
        ax.add_collection3d(Poly3DCollection([V[f] for f in _FACES], facecolor=color, edgecolor="k", linewidth=0.4, alpha=alpha))
        if not b.static:
            label = str(rank.get(b.id, "x")) if order is not None else b.id
            if b.id in via:
                label = f"{via[b.id][0]}{via[b.id][1]}"
            ax.text(*b.p_WB, label, fontsize=7, ha="center", va="center", zorder=10)
    corners = np.vstack([b.vertices_W for b in a.scene.blocks])
    lo, hi = corners.min(axis=0), corners.max(axis=0)
    span = (hi - lo).max() / 2
    mid = (hi + lo) / 2
    ax.set_xlim(mid[0] - span, mid[0] + span)
    ax.set_ylim(mid[1] - span, mid[1] + span)
    ax.set_zlim(max(0.0, mid[2] - span), max(0.0, mid[2] - span) + 2 * span)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    if order is not None:
        ax.set_title(
            f"{a.scene.name}: unloading order (1 = first removed; x = cannot be removed safely)"
            + ("\n\u2191 lifted by the top, \u2192 out through the door" if via else "")
        )
    else:
        ax.set_title(f"{a.scene.name}: colour = support depth (0 .. {top})")
        sm = plt.cm.ScalarMappable(cmap=cmap, norm=plt.Normalize(0, top))
        fig.colorbar(sm, ax=ax, shrink=0.6, label="support depth")
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


def draw_graph(a: Analysis, path: str) -> None:
    """The relation graph as in the paper's Fig. 7 j-l: ACT edges grey, SUPP edges red and dashed."""
    fig, ax = plt.subplots(figsize=FIGSIZE, dpi=DPI)
    blocks = sorted(a.scene.all_blocks(), key=lambda b: id_key(b.id))
    g = nx.MultiDiGraph()
    g.add_nodes_from(b.id for b in blocks)
    # layered layout: height in the scene upwards, spread sideways within a layer
    heights = {b.id: (-0.1 if b.static else b.p_WB[2]) for b in blocks}  # static blocks in the bottom row
    order = sorted(heights, key=lambda i: (heights[i], id_key(i)))
    layer = {}
    for i in order:
        layer.setdefault(round(heights[i], 1), []).append(i)
    pos = {}
    for z, members in layer.items():
        for k, i in enumerate(members):
            pos[i] = ((k - (len(members) - 1) / 2) * 1.0, z * 6)
    static = [b.id for b in blocks if b.static]
    movable = [b.id for b in blocks if not b.static]
    nx.draw_networkx_nodes(g, pos, nodelist=movable, node_color="#9ecae1", edgecolors="k", node_size=500, ax=ax)
    nx.draw_networkx_nodes(g, pos, nodelist=static, node_color="#cccccc", edgecolors="k", node_shape="s", node_size=700, ax=ax)
    nx.draw_networkx_labels(g, pos, font_size=8, ax=ax)
    nx.draw_networkx_edges(g, pos, edgelist=list(a.act), edge_color="#555555", arrows=True, arrowsize=14, node_size=600, ax=ax)
    supp = list(a.supp.supp) if a.supp else []
    nx.draw_networkx_edges(
        g,
        pos,
        edgelist=supp,
        edge_color="#d62728",
        style="dashed",
        width=2,
        arrows=True,
        arrowsize=16,
        connectionstyle="arc3,rad=0.25",
        node_size=600,
        ax=ax,
    )
    ax.plot([], [], color="#555555", label="ACT(a, b): a acts on b")
    ax.plot([], [], color="#d62728", linestyle="--", linewidth=2, label="SUPP(z, x): z supports x")
    ax.scatter([], [], marker="s", color="#cccccc", edgecolors="k", label="static")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, 0.0), ncol=3, fontsize=8, frameon=False)
    ax.margins(0.12)
    ax.set_title(f"{a.scene.name}: relations ({a.model} model)")
    ax.axis("off")
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)

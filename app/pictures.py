"""Pictures for people: the scene in 3-D and the ACT/SUPP relation graph (matplotlib, headless)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import networkx as nx  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402
from matplotlib.ticker import MaxNLocator  # noqa: E402
from mpl_toolkits.mplot3d import proj3d  # noqa: E402
from mpl_toolkits.mplot3d.art3d import Poly3DCollection  # noqa: E402

from relscene.analysis import Analysis  # noqa: E402
from relscene.relations.scene import Scene, id_key  # noqa: E402
from relscene.report import support_depth  # noqa: E402

FIGSIZE = (8.0, 6.0)
DPI = 100  # so a picture is 800 x 600 pixels
_FACES = [[0, 1, 3, 2], [4, 5, 7, 6], [0, 1, 5, 4], [2, 3, 7, 6], [0, 2, 6, 4], [1, 3, 7, 5]]


LABEL_LIMIT = 80  # movable blocks up to which a picture labels each (a 300-carton container's labels were unreadable)


def label_anchors(scene: Scene, view_W: np.ndarray) -> dict[str, np.ndarray | None]:
    """Movable block -> where its label shows (centre of a face turned to the viewer, seen by no other block), or None.

    view_W : (3,) unit vector from the scene towards the viewer (orthographic).
    A face centre is seen when the ray from it towards the viewer meets no other
    movable block (static blocks are drawn see-through). Faces are tried
    largest on screen first.
    """
    movable = [scene.block(i) for i in scene.movable_ids]
    if not movable:
        return {}
    p = np.array([b.p_WB for b in movable])  # (m, 3)
    R = np.array([b.R_WB for b in movable])  # (m, 3, 3)
    h = np.array([b.half for b in movable])  # (m, 3)
    span = float(np.ptp(np.vstack([b.vertices_W for b in movable]), axis=0).max())
    out = {}
    for n, b in enumerate(movable):
        faces = []
        for k in range(3):
            for s in (-1.0, 1.0):
                normal = s * b.R_WB[:, k]
                facing = float(normal @ view_W)
                if facing > 0.05:
                    area = b.size[(k + 1) % 3] * b.size[(k + 2) % 3] * facing
                    faces.append((-area, k, s, normal))
        out[b.id] = None
        for _, k, s, normal in sorted(faces, key=lambda f: f[:3]):
            q = b.p_WB + s * b.half[k] * b.R_WB[:, k] + normal * 1e-3 * span
            # slab test of the ray q + t view_W (t > 0) against every other block, in each block's frame
            o = np.einsum("mji,mj->mi", R, q - p)  # origin in block frames
            d = np.einsum("mji,j->mi", R, view_W)
            with np.errstate(divide="ignore", invalid="ignore"):
                t1, t2 = (-h - o) / d, (h - o) / d
            lo = np.where(np.abs(d) < 1e-12, np.where(np.abs(o) <= h, -np.inf, np.inf), np.minimum(t1, t2)).max(axis=1)
            hi = np.where(np.abs(d) < 1e-12, np.where(np.abs(o) <= h, np.inf, -np.inf), np.maximum(t1, t2)).min(axis=1)
            hit = (hi >= np.maximum(lo, 0.0)) & (hi > 0)
            hit[n] = False
            if not hit.any():
                out[b.id] = q
                break
    return out


ELEV, AZIM = 28.0, -58.0  # degrees: the camera of draw_scene, from the front left and above


def view_W(elev: float, azim: float) -> np.ndarray:
    """(3,) unit vector from the scene towards a camera at elevation elev and azimuth azim (degrees, matplotlib's)."""
    e, z = np.radians(elev), np.radians(azim)
    return np.array([np.cos(e) * np.cos(z), np.cos(e) * np.sin(z), np.sin(e)])


_ARROWS = {"top": "\u2191", "door": "\u2192"}  # the corridor a step takes: lifted up, out through the door


def draw_scene(a: Analysis, path: str, order=None, steps=None) -> tuple:
    """3-D boxes coloured by support depth (an integer legend), labelled by id, or by unloading step ("#1" first removed).

    steps: the plan's ((blocks, corridor), ...): labelled by step (a group's blocks share a number), each with its
    corridor's arrow (up: top, right: door). Labels sit on a face the viewer sees; a block hidden behind others is
    labelled in a column beside the scene with a leader line to it. 800 x 600 pixels. Returns the extent of the
    box with its ticks and axis labels, (x0, y0, x1, y1) in figure fractions (_fit_box).
    """
    via = {}
    if steps is not None:
        order = [b for g, _ in steps for b in g]
        via = {b: (k + 1, _ARROWS.get(c, "")) for k, (g, c) in enumerate(steps) for b in g}
    fig = plt.figure(figsize=FIGSIZE, dpi=DPI)
    ax = fig.add_axes((0.08, 0.05, 0.74, 0.83), projection="3d", computed_zorder=True)
    ax.set_proj_type("ortho")
    ax.view_init(ELEV, AZIM)
    depth = support_depth(a)
    top = max(depth.values(), default=0)
    cmap = plt.get_cmap("viridis")
    colours = {d: cmap(0.15 + 0.75 * d / top) if top else cmap(0.5) for d in range(top + 1)}
    rank = {b: i + 1 for i, b in enumerate(order or ())}
    for b in a.scene.blocks:
        V = b.vertices_W
        if b.static:
            color, alpha = "#bbbbbb", 0.18
        elif order is not None and b.id not in rank:
            color, alpha = "#d62728", 0.9
        else:
            color, alpha = colours[depth.get(b.id, 0)], 0.9
        ax.add_collection3d(Poly3DCollection([V[f] for f in _FACES], facecolor=color, edgecolor="k", linewidth=0.5, alpha=alpha))
    corners = np.vstack([b.vertices_W for b in a.scene.blocks])
    lo, hi = corners.min(axis=0), corners.max(axis=0)
    lo[2] = min(lo[2], a.scene.ground_z if a.scene.ground_z is not None else lo[2])
    ext = np.maximum(hi - lo, 0.25 * (hi - lo).max())
    ax.set_xlim(lo[0], lo[0] + ext[0])
    ax.set_ylim(lo[1], lo[1] + ext[1])
    ax.set_zlim(lo[2], lo[2] + ext[2])
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
        axis.set_major_locator(MaxNLocator(4))
    ax.set_xlabel("x (m)", labelpad=6)
    ax.set_ylabel("y (m)", labelpad=6)
    ax.set_zlabel("z (m)", labelpad=6)
    ax.tick_params(labelsize=8)
    extent = _fit_box(fig, ax, ext)

    labels = {b: (f"#{rank[b]}" if b in rank else "left") if order is not None else b for b in a.scene.movable_ids}
    labels.update({b: f"#{k}{arrow}" for b, (k, arrow) in via.items()})
    many = len(labels) > 30
    size = 8 if many else 10
    unlabelled = len(labels) > LABEL_LIMIT  # hundreds of labels hide the scene and one another: none, and a note
    anchors = {} if unlabelled else label_anchors(a.scene, view_W(ELEV, AZIM))
    box = {"boxstyle": "round,pad=0.15", "facecolor": "white", "edgecolor": "none", "alpha": 0.8}
    hidden = []
    for b, q in anchors.items():
        if q is not None:
            ax.text(*q, labels[b], fontsize=size, ha="center", va="center", zorder=10_000, bbox=box)
        else:
            hidden.append(b)
    # hidden blocks: labels in a column on the side they are nearest, leader lines to their centroids (the projection
    # is of _fit_box's last draw: the labels since do not move the box)
    M = ax.get_proj()
    to_fig = ax.transData + fig.transFigure.inverted()
    sides = {"left": [], "right": []}
    for b in hidden:
        x2, y2, _ = proj3d.proj_transform(*a.scene.block(b).p_WB, M)
        fx, fy = to_fig.transform((x2, y2))
        sides["left" if fx < 0.5 else "right"].append((fy, fx, x2, y2, b))
    for side, items in sides.items():
        items.sort(reverse=True)
        y0, y1 = (0.05, 0.88) if side == "left" else (0.05, 0.66)  # the right column stays below the legend
        gap = min(0.045, (y1 - y0) / max(len(items), 1))
        for n, (_, _, x2, y2, b) in enumerate(items):
            ty = (y0 + y1) / 2 + gap * ((len(items) - 1) / 2 - n)
            tx = 0.01 if side == "left" else 0.99
            ax.annotate(
                labels[b], xy=(x2, y2), xycoords="data", xytext=(tx, ty), textcoords="figure fraction", fontsize=size,
                ha="left" if side == "left" else "right", va="center", bbox=box, zorder=10_000,
                arrowprops={"arrowstyle": "-", "color": "#555555", "linewidth": 0.6, "shrinkA": 0, "shrinkB": 0},
            )  # fmt: skip
    handles = [Patch(facecolor=colours[d], edgecolor="k", label=f"support depth {d}") for d in range(top + 1)]
    if any(b.static for b in a.scene.blocks):
        handles.append(Patch(facecolor="#bbbbbb", edgecolor="k", alpha=0.4, label="static"))
    if order is not None and len(rank) < len(labels):
        handles.append(Patch(facecolor="#d62728", edgecolor="k", label="left: cannot be removed safely"))
    fig.legend(handles=handles, loc="upper right", bbox_to_anchor=(0.995, 0.935), fontsize=9, frameon=False,
               ncol=1 if len(handles) <= 6 else 2)  # fmt: skip
    if order is not None:
        title = f"{a.scene.name}: unloading order (#1 = first removed" + ("; \u2191 by the top, \u2192 through the door)" if via else ")")
    else:
        title = f"{a.scene.name}: colour = support depth, label = block id"
    fig.suptitle(title, x=0.01, y=0.985, ha="left", va="top", fontsize=12)
    if hidden:
        fig.text(0.01, 0.935, "labels beside the scene: blocks hidden behind others", fontsize=8, color="#555555", va="top")
    if unlabelled:
        note = f"no labels above {LABEL_LIMIT} blocks ({len(labels)} here): relscene show --html names each on hover"
        fig.text(0.01, 0.935, note, fontsize=8, color="#555555", va="top")
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return extent


BOX_TOP = 0.93  # figure fraction: the title and the note under it are above this
ZOOMS = (1.1, 1.0, 0.9, 0.8, 0.7, 0.6)


def _fit_box(fig, ax, ext) -> tuple[float, float, float, float]:
    """Zoom the 3-D box in as far as its ticks and axis labels stay in the figure, below the title; their extent.

    A fixed zoom put a tall wall's x ticks and a wide scene's y label off the
    picture's edge. Returns (x0, y0, x1, y1) in figure fractions.
    """
    width, height = fig.get_size_inches() * fig.dpi
    for zoom in ZOOMS:
        ax.set_box_aspect(ext, zoom=zoom)
        fig.canvas.draw()
        bb = ax.get_tightbbox(fig.canvas.get_renderer())
        extent = (float(bb.x0 / width), float(bb.y0 / height), float(bb.x1 / width), float(bb.y1 / height))
        if extent[0] >= 0 and extent[1] >= 0 and extent[2] <= 1 and extent[3] <= BOX_TOP:
            break
    return extent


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

"""The scene, its relations and its plan as a Plotly figure, and the step model that the page's script plays.

figure(analysis, plan_doc) is pure: the same scene gives the same figure (trace
uids are set here, nothing random). relscene.viewer_page writes it as one
self-contained HTML page (docs/viewer.md).

Each kind of thing is one trace, never one per block: the boxes of one colour
(support depth) are one Mesh3d, all box edges one line trace, all SUPP edges
another, all contact polygons another. Every such trace is a *pool*: its
entries (boxes, polylines or points), each tagged with a step number, and a
*role* that says which entries it shows at step k of the plan:

    all:     every entry (a page without a plan, static blocks)
    present: t > k     (still there, not the next one)
    next:    t == k    (taken at this step: highlighted, with its corridor)
    gone:    t < k     (removed before this step: ghosted)
    there:   t >= k    (box edges, relations and contacts of blocks not yet removed)

A block's tag is its removal step (1 = first removed); blocks never removed get
NEVER. The figure shows step 1 (or everything, without a plan); the page keeps
the pools in a compact form and its script redraws the pooled traces at each
step of the slider.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from html import escape

import numpy as np
import plotly.graph_objects as go
from plotly.colors import sample_colorscale

from relscene.analysis import Analysis
from relscene.relations.scene import id_key
from relscene.report import support_depth
from relscene.viewer_geometry import arrows, box_edges, box_faces, corridor, polylines
from relscene.viewer_text import hover_texts, left_reasons, plan_steps, title_text

__all__ = [
    "figure",
    "pool_view",
    "step_labels",
    "LONG_PLAN",
    "support_depth",
    "plan_steps",
    "left_reasons",
    "hover_texts",
    "NEVER",
    "EDGES_SHOWN",
]

NEVER = 1_000_000_000  # the tag of a block no step removes
LONG_PLAN = 100  # past this many steps the slider is a plain range input: Plotly's slider redraws a mark per step at every step
EDGES_SHOWN = 300  # box edges are on at first up to this many movable blocks; past it they cost most of a frame in software WebGL

KEEP = {
    "all": lambda t, k: True,
    "present": lambda t, k: t > k,
    "next": lambda t, k: t == k,
    "gone": lambda t, k: t < k,
    "there": lambda t, k: t >= k,
}  # the page's script has the same five

BOX_OPACITY = 0.6  # see-through, so that relations between centroids show; a button makes the boxes opaque
STATIC_COLOUR = "#9e9e9e"
NEXT_COLOUR = "#ff7f0e"
GONE_COLOUR = "#bdbdbd"
CORRIDOR_COLOUR = "#ff7f0e"
LEFT_COLOUR = "#d62728"
ACT_COLOUR = "#555555"
SUPP_COLOUR = "#d62728"
SETS_COLOUR = "#9467bd"
CONTACT_COLOUR = "#17becf"


@dataclass
class _Traces:
    """The traces of a figure as they are added, and their pools (the figure's step model)."""

    traces: list = field(default_factory=list)
    pools: list = field(default_factory=list)

    def add(self, trace, pool: dict | None = None) -> None:
        trace.uid = f"t{len(self.traces)}"
        if pool is not None:
            pool = {"trace": len(self.traces), **pool, "tags": [int(t) for t in pool["tags"]]}
            self.pools.append(pool)
            trace.update(pool_view(pool, 1))
        self.traces.append(trace)


def pool_view(pool: dict, k: int) -> dict:
    """The trace arrays of a pool at step k (the page's script computes the same): faces, lines or points of the entries kept.

    A pool is {"kind": "boxes" | "edges" | "paths" | "points", "role", "tags" (one per
    entry), "data"}: boxes and edges have data["corners"] (m, 8, 3), boxes also
    data["hover"] (m texts or None); paths data["points"] (n, 3) and data["counts"]
    (rows per entry, NaN row included); points data["values"] (m, d) and data["keys"].
    A pool of blocks also has data["blocks"]: their numbers in the model's block
    table, which the page writes instead of their corners and texts.
    """
    keep = np.array([KEEP[pool["role"]](t, k) for t in pool["tags"]], dtype=bool)
    data = pool["data"]
    if pool["kind"] == "boxes":
        V = data["corners"].reshape(-1, 3)
        F = box_faces(np.flatnonzero(keep))
        if len(F) == 0:
            F = np.zeros((1, 3), dtype=np.int32)  # one degenerate triangle: empty i/j/k would make Plotly triangulate the corners
        view = {"x": V[:, 0], "y": V[:, 1], "z": V[:, 2], "i": F[:, 0], "j": F[:, 1], "k": F[:, 2]}
        if data.get("hover") is not None:
            view["hovertext"] = [h for h in data["hover"] for _ in range(8)]
        return view
    if pool["kind"] == "edges":
        P = box_edges(data["corners"][keep])
    elif pool["kind"] == "paths":
        P = data["points"][np.repeat(keep, data["counts"])]
    else:
        P = data["values"][keep]
        return {key: P[:, n] for n, key in enumerate(data["keys"])}
    if len(P) == 0:
        P = np.full((1, 3), np.nan)  # one NaN row: it draws nothing and keeps the trace (an empty one leaves the legend)
    return {"x": P[:, 0], "y": P[:, 1], "z": P[:, 2]}


def _box_mesh(**kw) -> go.Mesh3d:
    return go.Mesh3d(flatshading=True, **kw)


def _lines(**kw) -> go.Scatter3d:
    return go.Scatter3d(mode="lines", hoverinfo="skip", **kw)


def _cones(size: float, colour: str, **kw) -> go.Cone:
    return go.Cone(anchor="tip", sizemode="absolute", sizeref=size, colorscale=[[0, colour], [1, colour]], showscale=False,
                   hoverinfo="skip", showlegend=False, **kw)  # fmt: skip


def _f32(a) -> np.ndarray:
    return np.asarray(a, dtype=np.float32)


def figure(a: Analysis, plan_doc: dict | None = None, *, profile: str | None = None) -> tuple[go.Figure, dict]:
    """(the figure at step 1, its step model) of an analysis and, optionally, a plan document.

    The step model: {"pools", "labels" (of the blocks taken, by step), "never", "blocks"
    (the block table: "ids", "corners" (n, 8, 3), "hover" (n texts)), "steps" (the label of
    each step)}. A plan of more than LONG_PLAN steps gets no Plotly slider: the page makes one.
    """
    scene = a.scene
    steps = plan_steps(plan_doc)
    step_of = {b: k for k, s in enumerate(steps, 1) for b in s.remove}

    def tag(block_id: str) -> int:
        return step_of.get(block_id, NEVER)

    def role(r: str) -> str:
        return r if steps else "all"

    texts = hover_texts(a, plan_doc)
    depth = support_depth(a)
    top = max(depth.values(), default=0)
    corners = np.vstack([b.vertices_W for b in scene.blocks]) if scene.blocks else np.zeros((1, 3))
    lo, hi = corners.min(axis=0), corners.max(axis=0)
    sizes = np.array([b.size for b in scene.blocks if not b.static] or [[0.3, 0.3, 0.3]])
    typical = float(np.median(sizes.min(axis=1)))
    out = _Traces()
    labels: list = []  # per block taken: where its "#k id" label goes, and its step

    # every block once: its corners and hover text; a pool of blocks names them by their number here
    table = {"ids": [b.id for b in scene.blocks], "corners": _f32([b.vertices_W for b in scene.blocks]).reshape(-1, 8, 3)}
    table["hover"] = [texts[b] for b in table["ids"]]
    number = {b: n for n, b in enumerate(table["ids"])}

    def boxes(bs, r, tags=None, hover=True, kind="boxes"):
        rows = np.array([number[b.id] for b in bs], dtype=np.int32)
        tags = tags if tags is not None else [tag(b.id) for b in bs]
        data = {"blocks": rows, "corners": table["corners"][rows], "hover": [table["hover"][n] for n in rows] if hover else None}
        return {"kind": kind, "role": r, "tags": tags, "data": data}

    if scene.ground_z is not None:
        g = np.array([[lo[0] - 0.3, lo[1] - 0.3], [hi[0] + 0.3, lo[1] - 0.3], [hi[0] + 0.3, hi[1] + 0.3], [lo[0] - 0.3, hi[1] + 0.3]])
        out.add(
            go.Mesh3d(
                x=g[:, 0], y=g[:, 1], z=np.full(4, scene.ground_z), i=[0, 0], j=[1, 2], k=[2, 3], color="#d9d9d9", opacity=0.35,
                name="ground", hoverinfo="skip", showlegend=True, legendgroup="blocks",
            )
        )  # fmt: skip
    static = [b for b in scene.blocks if b.static]
    if static:
        out.add(_box_mesh(color=STATIC_COLOUR, opacity=0.25, name="static", hoverinfo="text", showlegend=True, legendgroup="blocks"),
                boxes(static, "all", tags=[NEVER] * len(static)))  # fmt: skip
    palette = sample_colorscale("Viridis", [d / top if top else 0.0 for d in range(top + 1)])
    movable = [scene.block(i) for i in scene.movable_ids]
    for d in range(top + 1):
        members = [b for b in movable if depth[b.id] == d]
        if members:
            out.add(
                _box_mesh(color=palette[d], opacity=BOX_OPACITY, name=f"support depth {d}", hoverinfo="text", showlegend=True,
                          legendgroup="blocks", legendgrouptitle_text="blocks (colour: support depth)" if d == 0 else None),
                boxes(members, role("present")),
            )  # fmt: skip
    if steps:
        known = set(scene.movable_ids)
        taken = [scene.block(b) for s in steps for b in s.remove if b in known]
        ghosts, nexts = boxes(taken, "gone", hover=False), boxes(taken, "next")
        nexts["data"]["blocks"] = ghosts["data"]["blocks"]  # one array, written once in the page
        out.add(_box_mesh(color=GONE_COLOUR, opacity=0.12, name="removed (ghost)", hoverinfo="skip", legendgroup="plan",
                          legendgrouptitle_text="plan"), ghosts)  # fmt: skip
        out.add(_box_mesh(color=NEXT_COLOUR, opacity=BOX_OPACITY, name="taken at this step", hoverinfo="text", legendgroup="plan"), nexts)
        # corridor hook (issue 18): drawn only for steps whose plan document gives "via"
        ways = [(scene.block(b), s.via, k) for k, s in enumerate(steps, 1) for b in s.remove if s.via and b in known]
        if ways:
            C = _f32([corridor(b.vertices_W, via, lo, hi, scene.open_side) for b, via, _ in ways])
            out.add(
                _box_mesh(color=CORRIDOR_COLOUR, opacity=0.18, name="corridor of the block taken", hoverinfo="skip", legendgroup="plan"),
                {"kind": "boxes", "role": "next", "tags": [k for _, _, k in ways], "data": {"corners": C, "hover": None}},
            )  # fmt: skip
        # the label of the block taken: a 3-D annotation (drawn as SVG; text in a Scatter3d costs a mesh per string)
        for b in taken:
            labels.append({"x": float(b.p_WB[0]), "y": float(b.p_WB[1]), "z": float(b.vertices_W[:, 2].max()),
                           "text": f"#{tag(b.id)} {escape(b.id)}", "step": tag(b.id)})  # fmt: skip
    # box edges, so that neighbours of one colour stay apart (off at first in a large scene: see EDGES_SHOWN)
    if movable:
        out.add(
            _lines(line={"color": "#222222", "width": 2}, name="box edges", visible=True if len(movable) <= EDGES_SHOWN else "legendonly",
                   legendgroup="blocks"),
            boxes(movable, role("there"), hover=False, kind="edges"),
        )  # fmt: skip
    _relations(a, out, tag, role, typical)
    _contacts(a, out, tag, role)
    # blocks the plan leaves, one legend item per reason
    reasons = left_reasons(a, plan_doc)
    for reason in sorted(set(reasons.values())):
        bs = [scene.block(b) for b in scene.movable_ids if reasons.get(b) == reason]
        P = _f32([[*b.p_WB[:2], b.vertices_W[:, 2].max() + 0.03] for b in bs])
        out.add(
            go.Scatter3d(
                x=P[:, 0], y=P[:, 1], z=P[:, 2], mode="markers+text" if len(reasons) <= 40 else "markers", text=[b.id for b in bs],
                textposition="top center",
                marker={"symbol": "x", "size": 7, "color": LEFT_COLOUR}, textfont={"color": LEFT_COLOUR, "size": 14},
                name=f"left: {reason}", hovertext=[texts[b.id] for b in bs], hoverinfo="text", legendgroup="plan",
            )
        )  # fmt: skip
    fig = go.Figure(out.traces)
    _layout(fig, a, plan_doc, profile, steps, labels, lo, hi)
    return fig, {"pools": out.pools, "never": NEVER, "labels": labels, "blocks": table, "steps": step_labels(steps)}


def _relations(a: Analysis, out: _Traces, tag, role, typical: float) -> None:
    """ACT and SUPP edges (lines between centroids, as the paper's Fig. 7 j-l, with a cone at the head) and support sets."""
    static_ids = a.scene.static_ids
    act = [(x, y) for x, y in a.act if x not in static_ids and y not in static_ids] + [
        (x, y) for x, y in a.act if (x in static_ids) != (y in static_ids)
    ]
    relations = [
        ("ACT (a acts on b)", act, ACT_COLOUR, "legendonly", "dot"),
        ("SUPP (z supports x)", a.supp.supp if a.supp else (), SUPP_COLOUR, True, "solid"),
    ]
    centre = {b.id: np.asarray(b.p_WB, dtype=float) for b in a.scene.all_blocks()}
    for n, (name, pairs, colour, visible, dash) in enumerate(relations):
        pairs = sorted((p for p in pairs if not np.array_equal(centre[p[0]], centre[p[1]])), key=lambda p: (id_key(p[0]), id_key(p[1])))
        tags = [min(tag(z), tag(x)) for z, x in pairs]
        pts, heads = arrows(np.array([centre[z] for z, _ in pairs]), np.array([centre[x] for _, x in pairs]), typical * 0.25)
        out.add(
            _lines(line={"color": colour, "width": 5, "dash": dash}, name=name, visible=visible, legendgroup=name,
                   legendgrouptitle_text="relations" if n == 0 else None),
            {"kind": "paths", "role": role("there"), "tags": tags, "data": {"points": _f32(pts), "counts": np.full(len(pairs), 3)}},
        )  # fmt: skip
        out.add(
            _cones(typical * 0.2, colour, name=name, visible=visible, legendgroup=name),
            {"kind": "points", "role": role("there"), "tags": tags, "data": {"values": _f32(heads).reshape(-1, 6), "keys": list("xyzuvw")}},
        )  # fmt: skip
    if a.supp and a.supp.sets:
        paths, tags, counts = [], [], []
        for members, x in a.supp.sets:
            q = centre[x]
            joint = np.mean([centre[m] for m in members], axis=0) * 0.5 + q * 0.5
            mine = [np.vstack([centre[m], joint]) for m in members] + [np.vstack([joint, q])]
            paths += mine
            tags.append(min([tag(x)] + [tag(m) for m in members]))
            counts.append(3 * len(mine))
        pts, _ = polylines(paths)
        out.add(
            _lines(line={"color": SETS_COLOUR, "width": 4, "dash": "dash"}, name="support sets (all of them support x)", visible=True,
                   legendgroup="sets"),
            {"kind": "paths", "role": role("there"), "tags": tags, "data": {"points": _f32(pts), "counts": np.array(counts)}},
        )  # fmt: skip


def _contacts(a: Analysis, out: _Traces, tag, role) -> None:
    """The contact sets, one trace per kind (polygons, segments, points), off at first."""
    kinds = {"polygons": [], "segments": [], "points": []}
    for c in a.contacts:
        P = np.asarray(c.p_WC, dtype=float)
        kind = "points" if len(P) == 1 else "segments" if len(P) == 2 else "polygons"
        kinds[kind].append((np.vstack([P, P[:1]]) if kind == "polygons" else P, min(tag(c.a), tag(c.b))))
    first = True
    for kind, items in kinds.items():
        if not items:
            continue
        tags = [t for _, t in items]
        style = {"name": f"contact {kind}", "visible": "legendonly", "legendgroup": f"contact {kind}"}
        if first:
            style["legendgrouptitle_text"] = "contact sets"
            first = False
        if kind == "points":
            trace = go.Scatter3d(mode="markers", marker={"size": 4, "color": CONTACT_COLOUR}, hoverinfo="skip", **style)
            values = _f32([p[0] for p, _ in items])
            pool = {"kind": "points", "role": role("there"), "tags": tags, "data": {"values": values, "keys": list("xyz")}}
        else:
            pts, counts = polylines([p for p, _ in items])
            trace = _lines(line={"color": CONTACT_COLOUR, "width": 4}, **style)
            pool = {"kind": "paths", "role": role("there"), "tags": tags, "data": {"points": _f32(pts), "counts": counts}}
        out.add(trace, pool)


def _layout(fig: go.Figure, a: Analysis, plan_doc, profile, steps, labels, lo, hi) -> None:
    """Title, buttons, camera and axes, legend, and with a plan the slider and the label of the block taken first."""
    boxes = [n for n, t in enumerate(fig.data) if isinstance(t, go.Mesh3d) and t.opacity == BOX_OPACITY]
    buttons = [("see-through boxes", BOX_OPACITY), ("opaque boxes", 1.0), ("faint boxes", 0.2)]
    span = hi - lo
    aspect = span / max(span.max(), 1e-9)
    fig.update_layout(
        updatemenus=[{"type": "buttons", "direction": "right", "x": 0.0, "xanchor": "left", "y": 1.0, "yanchor": "top",
                      "pad": {"l": 10}, "font": {"size": 12},
                      "buttons": [{"label": t, "method": "restyle", "args": [{"opacity": o}, boxes]} for t, o in buttons]}],
        template="plotly_white",
        title={"text": title_text(a, plan_doc, profile), "x": 0.01, "xanchor": "left", "y": 1.0, "yanchor": "top", "pad": {"t": 12},
               "font": {"size": 16}},
        scene={"xaxis_title": "x (m)", "yaxis_title": "y (m)", "zaxis_title": "z (m)", "aspectmode": "manual",
               "aspectratio": {"x": float(aspect[0]), "y": float(aspect[1]), "z": float(max(aspect[2], 0.2))},
               "camera": {"eye": {"x": 1.15, "y": -0.95, "z": 0.6}}},
        legend={"groupclick": "toggleitem", "itemsizing": "constant", "font": {"size": 13}},
        margin={"l": 0, "r": 0, "t": 100, "b": 0},
        hoverlabel={"font": {"size": 13}},
    )  # fmt: skip
    if not steps:
        return
    fig.update_layout(margin={"b": 90}, scene_annotations=annotations(labels, 1))
    if len(steps) > LONG_PLAN:
        return  # the page's script puts a range input under the figure (relscene.viewer_page)
    slider = {
        "active": 0, "x": 0.03, "len": 0.94, "pad": {"t": 10, "b": 10},
        "currentvalue": {"prefix": "step ", "font": {"size": 15, "color": "#222222"}},
        "font": {"size": 11, "color": "#444444" if len(steps) <= 15 else "rgba(0,0,0,0)"},  # past 15, ticks only
        "steps": [{"label": label, "method": "skip", "value": str(k), "args": []} for k, label in enumerate(step_labels(steps), 1)],
    }  # fmt: skip
    fig.update_layout(sliders=[slider])


def step_labels(steps) -> list[str]:
    """The slider's label of each step: "#k: ids" and the corridor, "#3: 12 via door"."""
    return [f"#{k}: " + ", ".join(s.remove) + (f" via {s.via}" if s.via else "") for k, s in enumerate(steps, 1)]


def annotations(labels: list, k: int) -> list[dict]:
    """The scene's 3-D annotations at step k: the label of each block taken then (the page's script does the same)."""
    return [
        {"x": d["x"], "y": d["y"], "z": d["z"], "text": d["text"], "showarrow": True, "arrowhead": 0, "ax": 0, "ay": -40,
         "font": {"size": 15, "color": "#000000"}, "bgcolor": "rgba(255,255,255,0.85)", "bordercolor": NEXT_COLOUR}
        for d in labels if d["step"] == k
    ]  # fmt: skip

"""The scene, its relations and its plan as one self-contained HTML page (Plotly, its JavaScript embedded).

figure(analysis, plan_doc) builds the Plotly figure, page(...) its HTML text;
both are pure, and the same scene gives the same bytes (trace uids and the div
id are set here, nothing random). Blocks are drawn as boxes in their poses with
one Mesh3d trace per colour, not per block, so that a 2000-carton container
stays a page of a few megabytes (docs/viewer.md).

With a plan, a slider steps through the removals. Each trace whose content
depends on the step is a *pool* (every box or point of it, each tagged with a
step number) with a *role*; at step k the page's script keeps the pool entries
whose tag t passes the role's test and restyles the trace:

    present: t > k     (still there, not the next one)
    next:    t == k    (taken at this step: highlighted, with its corridor)
    gone:    t < k     (removed before this step: ghosted)
    there:   t >= k    (box edges, relations and contacts of blocks not yet removed)

A block's tag is its removal step (1 = first removed); blocks never removed get
NEVER. The slider's steps are the plan document's "steps" where it has them
({"remove": [...], "via": "door" | "top"}, drawn with a corridor) and otherwise
one step per block of "plan".
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from html import escape

import numpy as np
import plotly.graph_objects as go
from plotly.colors import sample_colorscale

from relscene.analysis import Analysis
from relscene.relations.scene import Block, id_key
from relscene.report import support_depth

NEVER = 1_000_000_000  # the tag of a block no step removes
DENSITY = 200.0  # kg/m^3, the mass of a block whose scene gives none (physics.mjcf.DENSITY)
DIV_ID = "relscene-view"

# corner i of a box has sign bit k of i set for +x_k (relations.scene.Block.vertices_W)
CUBE_TRIANGLES = np.array(
    [
        [[0, 2, 6], [0, 6, 4]],  # -x
        [[1, 5, 7], [1, 7, 3]],  # +x
        [[0, 4, 5], [0, 5, 1]],  # -y
        [[2, 3, 7], [2, 7, 6]],  # +y
        [[0, 1, 3], [0, 3, 2]],  # -z
        [[4, 6, 7], [4, 7, 5]],  # +z
    ]
).reshape(12, 3)
CUBE_EDGES = np.array([(i, i | 1 << k) for k in range(3) for i in range(8) if not i >> k & 1])  # (12, 2)

# which pool entries (tag t) a role keeps at step k; the page's script has the same four
KEEP = {
    "present": lambda t, k: t > k,
    "next": lambda t, k: t == k,
    "gone": lambda t, k: t < k,
    "there": lambda t, k: t >= k,
}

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


@dataclass(frozen=True)
class Step:
    """One step of a plan: the blocks it removes, and the corridor they leave through ("door", "top" or None)."""

    remove: tuple[str, ...]
    via: str | None = None


def plan_steps(plan_doc: dict | None) -> tuple[Step, ...]:
    """The plan document's steps: its "steps" where given (issue 18's corridors), else one per block of "plan"."""
    if not plan_doc:
        return ()
    if plan_doc.get("steps"):
        return tuple(Step(tuple(str(b) for b in s["remove"]), s.get("via")) for s in plan_doc["steps"])
    return tuple(Step((str(b),)) for b in plan_doc.get("plan", ()))


def left_reasons(a: Analysis, plan_doc: dict | None) -> dict[str, str]:
    """Movable block -> why the plan leaves it: in a support cycle, holding one up, refused by the checks, or not asked for."""
    if not plan_doc:
        return {}
    taken = {b for s in plan_steps(plan_doc) for b in s.remove}
    in_cycle = {b: " <-> ".join(c) for c in plan_doc.get("cycles", ()) for b in c}
    blocked = set(plan_doc.get("blocked", ()))
    refused = set(plan_doc.get("refused", ()))
    checks = " and ".join(n for n, k in (("pile check", "pile_check"), ("physics check", "physics_check")) if k in plan_doc) or "checks"
    reasons = {}
    for b in a.scene.movable_ids:
        if b in taken:
            continue
        if b in in_cycle:
            reasons[b] = f"in the support cycle {in_cycle[b]}"
        elif b in blocked:
            reasons[b] = "kept so that the others can go (support sets)" if a.support_sets > 1 else "holds up a support cycle"
        elif b in refused:
            reasons[b] = f"refused by the {checks}"
        else:
            reasons[b] = "not needed for the goal"
    return reasons


def _fmt(v: float) -> str:
    return f"{v:.3g}"


def _ids(ids) -> str:
    return ", ".join(escape(i) for i in sorted(ids, key=id_key)) or "none"


def hover_texts(a: Analysis, plan_doc: dict | None = None) -> dict[str, str]:
    """Block id -> its hover text: id, size, mass, supports / supported by, support sets, depth, removal step."""
    supp = a.supp.supp if a.supp else ()
    supports: dict[str, set] = {}
    supported_by: dict[str, set] = {}
    for z, x in supp:
        supports.setdefault(z, set()).add(x)
        supported_by.setdefault(x, set()).add(z)
    sets: dict[str, list] = {}
    for members, x in a.supp.sets if a.supp else ():
        sets.setdefault(x, []).append("{" + ", ".join(members) + "}")
    depth = support_depth(a)
    steps = plan_steps(plan_doc)
    step_of = {b: (k, s) for k, s in enumerate(steps, 1) for b in s.remove}
    reasons = left_reasons(a, plan_doc)
    texts = {}
    for b in a.scene.blocks:
        mass = b.mass if b.mass else DENSITY * b.volume
        lines = [
            f"<b>block {escape(b.id)}</b>" + (" (static)" if b.static else ""),
            "size " + " x ".join(_fmt(v) for v in b.size) + " m",
            f"mass {_fmt(mass)} kg" + ("" if b.mass else " (default density)"),
        ]
        if not b.static:
            lines.append(f"supports: {_ids(supports.get(b.id, ()))}")
            lines.append(f"supported by: {_ids(supported_by.get(b.id, ()))}")
            if b.id in sets:
                lines.append("falls without all of: " + "; ".join(sets[b.id]))
            lines.append(f"support depth {depth[b.id]}")
            if b.id in step_of:
                k, s = step_of[b.id]
                lines.append(f"removal step #{k} of {len(steps)}" + (f" (via {s.via})" if s.via else ""))
            elif b.id in reasons:
                lines.append(f"not removed: {reasons[b.id]}")
        texts[b.id] = "<br>".join(lines)
    return texts


# ---- pools: geometry tagged by step ----------------------------------------------------------------------------


def _box_mesh(V: np.ndarray, **kw) -> go.Mesh3d:
    """One Mesh3d of m boxes; V : (m, 8, 3) corners in the world."""
    m = len(V)
    faces = (CUBE_TRIANGLES[None] + 8 * np.arange(m)[:, None, None]).reshape(-1, 3).astype(np.int32)
    P = V.reshape(-1, 3).astype(np.float32)
    return go.Mesh3d(x=P[:, 0], y=P[:, 1], z=P[:, 2], i=faces[:, 0], j=faces[:, 1], k=faces[:, 2], flatshading=True, **kw)


def _polylines(paths: list[np.ndarray]) -> np.ndarray:
    """(n, 3) points of polylines separated by NaN rows (one NaN row after each)."""
    if not paths:
        return np.zeros((0, 3), dtype=np.float32)
    gap = np.full((1, 3), np.nan)
    return np.vstack([np.vstack([p, gap]) for p in paths]).astype(np.float32)


def _lines(P: np.ndarray, **kw) -> go.Scatter3d:
    return go.Scatter3d(x=P[:, 0], y=P[:, 1], z=P[:, 2], mode="lines", **kw)


def _corridor(b: Block, via: str, lo: np.ndarray, hi: np.ndarray, open_side: str | None) -> np.ndarray:
    """(8, 3) corners of the box a block sweeps on its way out: up above the scene ("top"), or out of the door ("door")."""
    blo, bhi = b.vertices_W.min(axis=0), b.vertices_W.max(axis=0)
    clo, chi = blo.copy(), bhi.copy()
    if via == "top":
        chi[2] = hi[2] + (bhi[2] - blo[2])
    else:
        side = open_side or "+x"
        axis = "xyz".index(side[1])
        if side[0] == "+":
            chi[axis] = hi[axis] + (bhi[axis] - blo[axis])
        else:
            clo[axis] = lo[axis] - (bhi[axis] - blo[axis])
    signs = np.array([[i >> k & 1 for k in range(3)] for i in range(8)], dtype=bool)
    return np.where(signs, chi, clo)


def _centre(a: Analysis, block_id: str) -> np.ndarray:
    return np.asarray(a.scene.block(block_id).p_WB, dtype=float)


def _arrows(pairs, a: Analysis, tag_of, shrink: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Lines between centroids (as the paper's Fig. 7 j-l), shortened at the head, and each line's tag, per point.

    Returns (points (3n, 3) with NaN gaps, their tags (3n,), heads (n, 6): tip and unit direction).
    """
    paths, tags, heads = [], [], []
    for z, x in pairs:
        p, q = _centre(a, z), _centre(a, x)
        d = q - p
        n = np.linalg.norm(d)
        if n == 0:
            continue
        tip = q - d / n * min(shrink, n / 3)
        paths.append(np.vstack([p, tip]))
        t = min(tag_of(z), tag_of(x))
        tags.extend([t] * 3)
        heads.append(np.concatenate([tip, d / n]))
    return _polylines(paths), np.array(tags, dtype=np.int64), np.array(heads).reshape(-1, 6)


def _cones(heads: np.ndarray, size: float, colour: str, **kw) -> go.Cone:
    H = heads.astype(np.float32)
    return go.Cone(
        x=H[:, 0],
        y=H[:, 1],
        z=H[:, 2],
        u=H[:, 3],
        v=H[:, 4],
        w=H[:, 5],
        anchor="tip",
        sizemode="absolute",
        sizeref=size,
        colorscale=[[0, colour], [1, colour]],
        showscale=False,
        hoverinfo="skip",
        showlegend=False,
        **kw,
    )


def title_text(a: Analysis, plan_doc: dict | None, profile: str | None = None) -> str:
    """The title line: scene name, profile and settings, counts, plan status."""
    movable = len(a.scene.movable_ids)
    static = sum(1 for b in a.scene.blocks if b.static)
    settings = [f"{a.model} model", f"mu_max {a.mu_max:.3g}"]
    if a.support_sets > 1:
        settings.append(f"support sets up to {a.support_sets}")
    if a.friction_margin:
        settings.append(f"friction margin {a.friction_margin:g}")
    head = f"<b>{a.scene.name}</b>" + (f" · profile {profile}" if profile else "") + " · " + ", ".join(settings)
    counts = (
        f"{movable} movable + {static} static blocks"
        + (", ground" if a.scene.ground_z is not None else "")
        + f" · {len(a.contacts)} contacts · ACT {len(a.act)} · SUPP {len(a.supp.supp) if a.supp else 0}"
        + (f" · support sets {len(a.supp.sets)}" if a.supp and a.support_sets > 1 else "")
    )
    if plan_doc:
        n = len(plan_steps(plan_doc))
        left = len(left_reasons(a, plan_doc))
        counts += f" · plan: {plan_doc.get('status')}, {n} steps" + (f", {left} left" if left else "")
    return f"{head}<br><span style='font-size:12px'>{counts}</span>"


def figure(a: Analysis, plan_doc: dict | None = None, *, profile: str | None = None) -> tuple[go.Figure, dict]:
    """(the figure, the step model its page script uses) of an analysis and, optionally, a plan document.

    The figure shows the whole scene; with a plan, the page applies the
    slider's active step when it loads. The step model lists the pooled traces
    as [trace index, role, tags (one per box of a Mesh3d, per point of any
    other trace), the per-point keys].
    """
    scene = a.scene
    steps = plan_steps(plan_doc)
    step_of = {b: k for k, s in enumerate(steps, 1) for b in s.remove}

    def tag(block_id: str) -> int:
        return step_of.get(block_id, NEVER)

    texts = hover_texts(a, plan_doc)
    depth = support_depth(a)
    top = max(depth.values(), default=0)
    corners = np.vstack([b.vertices_W for b in scene.blocks]) if scene.blocks else np.zeros((1, 3))
    lo, hi = corners.min(axis=0), corners.max(axis=0)
    sizes = np.array([b.size for b in scene.blocks if not b.static] or [[0.3, 0.3, 0.3]])
    typical = float(np.median(sizes.min(axis=1)))
    traces: list = []
    model: list = []
    labels: list = []  # per block taken: where its "#k id" label goes, and its step

    def add(trace, role=None, tags=None, keys=()):
        trace.uid = f"t{len(traces)}"
        if role is not None:
            model.append([len(traces), role, [int(t) for t in tags], list(keys)])
            if not keys:  # a Mesh3d of boxes starts at step 1, as the page's script would draw it
                shown = [m for m, t in enumerate(tags) if KEEP[role](int(t), 1)] or None
                F = (CUBE_TRIANGLES[None] + 8 * np.array(shown)[:, None, None]).reshape(-1, 3) if shown else np.zeros((1, 3))
                trace.update(i=F[:, 0].astype(np.int32), j=F[:, 1].astype(np.int32), k=F[:, 2].astype(np.int32))
        traces.append(trace)

    def texts8(bs):
        return [texts[b.id] for b in bs for _ in range(8)]

    if scene.ground_z is not None:
        g = np.array([[lo[0] - 0.3, lo[1] - 0.3], [hi[0] + 0.3, lo[1] - 0.3], [hi[0] + 0.3, hi[1] + 0.3], [lo[0] - 0.3, hi[1] + 0.3]])
        add(
            go.Mesh3d(
                x=g[:, 0], y=g[:, 1], z=np.full(4, scene.ground_z), i=[0, 0], j=[1, 2], k=[2, 3], color="#d9d9d9", opacity=0.35,
                name="ground", hoverinfo="skip", showlegend=True, legendgroup="blocks",
            )
        )  # fmt: skip
    static = [b for b in scene.blocks if b.static]
    if static:
        add(
            _box_mesh(
                np.array([b.vertices_W for b in static]), color=STATIC_COLOUR, opacity=0.25, name="static", hovertext=texts8(static),
                hoverinfo="text", showlegend=True, legendgroup="blocks",
            )
        )  # fmt: skip
    palette = sample_colorscale("Viridis", [d / top if top else 0.0 for d in range(top + 1)])
    movable = [scene.block(i) for i in scene.movable_ids]
    for d in range(top + 1):
        members = [b for b in movable if depth[b.id] == d]
        if not members:
            continue
        add(
            _box_mesh(
                np.array([b.vertices_W for b in members]), color=palette[d], opacity=BOX_OPACITY, name=f"support depth {d}",
                hovertext=texts8(members), hoverinfo="text", showlegend=True, legendgroup="blocks",
                legendgrouptitle_text="blocks (colour: support depth)" if d == 0 else None,
            ),
            "present" if steps else None, [tag(b.id) for b in members],
        )  # fmt: skip
    if steps:
        known = set(scene.movable_ids)
        taken = [scene.block(b) for s in steps for b in s.remove if b in known]
        V = np.array([b.vertices_W for b in taken]).reshape(-1, 8, 3)
        add(
            _box_mesh(V, color=GONE_COLOUR, opacity=0.12, name="removed (ghost)", hoverinfo="skip", legendgroup="plan",
                      legendgrouptitle_text="plan"),
            "gone", [tag(b.id) for b in taken],
        )  # fmt: skip
        add(
            _box_mesh(V, color=NEXT_COLOUR, opacity=BOX_OPACITY, name="taken at this step", hovertext=texts8(taken), hoverinfo="text",
                      legendgroup="plan"),
            "next", [tag(b.id) for b in taken],
        )  # fmt: skip
        # corridor hook (issue 18): drawn only for steps whose plan document gives "via"
        ways = [(scene.block(b), s.via, k) for k, s in enumerate(steps, 1) for b in s.remove if s.via and b in known]
        if ways:
            C = np.array([_corridor(b, via, lo, hi, scene.open_side) for b, via, _ in ways])
            add(
                _box_mesh(C, color=CORRIDOR_COLOUR, opacity=0.18, name="corridor of the block taken", hoverinfo="skip",
                          legendgroup="plan"),
                "next", [k for _, _, k in ways],
            )  # fmt: skip
        # the label of the block taken: a 3-D annotation (drawn as SVG; text in a Scatter3d costs a mesh per string)
        for b in taken:
            top_W = b.vertices_W[:, 2].max()
            labels.append(
                {"x": float(b.p_WB[0]), "y": float(b.p_WB[1]), "z": float(top_W), "text": f"#{tag(b.id)} {escape(b.id)}", "step": tag(b.id)}
            )
    # box edges, so that neighbours of one colour stay apart
    if scene.blocks:
        E = [b.vertices_W[CUBE_EDGES].reshape(-1, 2, 3) for b in movable]
        pts = _polylines([e for es in E for e in es])
        etags = np.repeat([tag(b.id) for b in movable], 12 * 3)
        add(
            _lines(pts, line={"color": "#222222", "width": 2}, name="box edges", hoverinfo="skip", showlegend=False),
            "there" if steps else None, etags, ("x", "y", "z"),
        )  # fmt: skip
    # relations: lines between centroids, toggled from the legend
    static_ids = scene.static_ids
    act = [(x, y) for x, y in a.act if x not in static_ids and y not in static_ids] + [
        (x, y) for x, y in a.act if (x in static_ids) != (y in static_ids)
    ]
    relations = [
        ("ACT (a acts on b)", sorted(act, key=lambda p: (id_key(p[0]), id_key(p[1]))), ACT_COLOUR, "legendonly", "dot"),
        (
            "SUPP (z supports x)",
            sorted(a.supp.supp if a.supp else (), key=lambda p: (id_key(p[0]), id_key(p[1]))),
            SUPP_COLOUR,
            True,
            "solid",
        ),
    ]
    for k, (name, pairs, colour, visible, dash) in enumerate(relations):
        pts, tags, heads = _arrows(pairs, a, tag, typical * 0.25)
        hover = [f"{name.split()[0]} {z} -> {x}" for z, x in pairs for _ in range(3)][: len(pts)]
        add(
            _lines(pts, line={"color": colour, "width": 5, "dash": dash}, name=name, visible=visible, legendgroup=name, hovertext=hover,
                   hoverinfo="text", legendgrouptitle_text="relations" if k == 0 else None),
            "there" if steps else None, tags, ("x", "y", "z", "hovertext"),
        )  # fmt: skip
        htags = tags[::3]
        add(_cones(heads, typical * 0.2, colour, name=name, visible=visible, legendgroup=name), "there" if steps else None, htags,
            ("x", "y", "z", "u", "v", "w"))  # fmt: skip
    if a.supp and a.supp.sets:
        paths, tags, hover = [], [], []
        for members, x in a.supp.sets:
            q = _centre(a, x)
            joint = np.mean([_centre(a, m) for m in members], axis=0) * 0.5 + q * 0.5
            t = min([tag(x)] + [tag(m) for m in members])
            text = "{" + ", ".join(members) + "} together support " + x
            for m in members:
                paths.append(np.vstack([_centre(a, m), joint]))
            paths.append(np.vstack([joint, q]))
            n = len(members) + 1
            tags.extend([t] * 3 * n)
            hover.extend([text] * 3 * n)
        pts = _polylines(paths)
        add(
            _lines(pts, line={"color": SETS_COLOUR, "width": 4, "dash": "dash"}, name="support sets (all of them support x)",
                   visible=True, legendgroup="sets", hovertext=hover, hoverinfo="text"),
            "there" if steps else None, tags, ("x", "y", "z", "hovertext"),
        )  # fmt: skip
    # contact sets: polygons, segments, points
    kinds = {"polygons": [], "segments": [], "points": []}
    for c in a.contacts:
        P = np.asarray(c.p_WC, dtype=float)
        kind = "points" if len(P) == 1 else "segments" if len(P) == 2 else "polygons"
        path = np.vstack([P, P[:1]]) if kind == "polygons" else P
        kinds[kind].append((path, min(tag(c.a), tag(c.b)), f"contact {c.a} - {c.b}: {c.type.value}"))
    for k, (kind, items) in enumerate(kinds.items()):
        if not items:
            continue
        if kind == "points":
            pts = np.array([p[0] for p, _, _ in items], dtype=np.float32)
            tags = [t for _, t, _ in items]
            hover = [h for _, _, h in items]
            trace = go.Scatter3d(x=pts[:, 0], y=pts[:, 1], z=pts[:, 2], mode="markers", marker={"size": 4, "color": CONTACT_COLOUR})
        else:
            pts = _polylines([p for p, _, _ in items])
            tags = [t for p, t, _ in items for _ in range(len(p) + 1)]
            hover = [h for p, _, h in items for _ in range(len(p) + 1)]
            trace = _lines(pts, line={"color": CONTACT_COLOUR, "width": 4})
        trace.update(name=f"contact {kind}", visible="legendonly", legendgroup=f"contact {kind}", hovertext=hover, hoverinfo="text")
        if k == 0 or not any(kinds[n] for n in list(kinds)[:k]):
            trace.update(legendgrouptitle_text="contact sets")
        add(trace, "there" if steps else None, tags, ("x", "y", "z", "hovertext"))
    # blocks the plan leaves, one legend item per reason
    reasons = left_reasons(a, plan_doc)
    for reason in sorted(set(reasons.values())):
        bs = [scene.block(b) for b in scene.movable_ids if reasons.get(b) == reason]
        P = np.array([[*b.p_WB[:2], b.vertices_W[:, 2].max() + 0.03] for b in bs], dtype=np.float32)
        add(
            go.Scatter3d(
                x=P[:, 0], y=P[:, 1], z=P[:, 2], mode="markers+text" if len(reasons) <= 40 else "markers", text=[b.id for b in bs],
                textposition="top center",
                marker={"symbol": "x", "size": 7, "color": LEFT_COLOUR}, textfont={"color": LEFT_COLOUR, "size": 14},
                name=f"left: {reason}", hovertext=[texts[b.id] for b in bs], hoverinfo="text", legendgroup="plan",
            )
        )  # fmt: skip
    fig = go.Figure(traces)
    boxes = [n for n, t in enumerate(traces) if isinstance(t, go.Mesh3d) and t.opacity == BOX_OPACITY]
    fig.update_layout(
        updatemenus=[
            {
                "type": "buttons",
                "direction": "right",
                "x": 0.0,
                "xanchor": "left",
                "y": 1.0,
                "yanchor": "top",
                "pad": {"l": 10},
                "font": {"size": 12},
                "buttons": [
                    {"label": "see-through boxes", "method": "restyle", "args": [{"opacity": BOX_OPACITY}, boxes]},
                    {"label": "opaque boxes", "method": "restyle", "args": [{"opacity": 1.0}, boxes]},
                    {"label": "faint boxes", "method": "restyle", "args": [{"opacity": 0.2}, boxes]},
                ],
            }
        ]
    )
    span = hi - lo
    aspect = span / max(span.max(), 1e-9)
    fig.update_layout(
        template="plotly_white",
        title={
            "text": title_text(a, plan_doc, profile),
            "x": 0.01,
            "xanchor": "left",
            "y": 1.0,
            "yanchor": "top",
            "pad": {"t": 12},
            "font": {"size": 16},
        },
        scene={
            "xaxis_title": "x (m)",
            "yaxis_title": "y (m)",
            "zaxis_title": "z (m)",
            "aspectmode": "manual",
            "aspectratio": {"x": float(aspect[0]), "y": float(aspect[1]), "z": float(max(aspect[2], 0.2))},
            "camera": {"eye": {"x": 1.15, "y": -0.95, "z": 0.6}},
        },
        legend={"groupclick": "toggleitem", "itemsizing": "constant", "font": {"size": 13}},
        margin={"l": 0, "r": 0, "t": 100, "b": 0},
        hoverlabel={"font": {"size": 13}},
    )
    if steps:
        fig.update_layout(
            sliders=[
                {
                    "active": 0,
                    "x": 0.03,
                    "len": 0.94,
                    "currentvalue": {"prefix": "step ", "font": {"size": 15, "color": "#222222"}},
                    "pad": {"t": 10, "b": 10},
                    "font": {"size": 11, "color": "#444444" if len(steps) <= 15 else "rgba(0,0,0,0)"},  # past 15, ticks only
                    "steps": [
                        {
                            "label": f"#{k}: " + ", ".join(s.remove) + (f" via {s.via}" if s.via else ""),
                            "method": "skip",
                            "value": str(k),
                            "args": [],
                        }
                        for k, s in enumerate(steps, 1)
                    ],
                }
            ]
        )
        fig.update_layout(margin={"b": 90})
        fig.update_layout(scene_annotations=_annotations(labels, 1))
    return fig, {"pools": model, "never": NEVER, "labels": labels}


def _annotations(labels: list, k: int) -> list[dict]:
    """The scene's 3-D annotations at step k: the label of each block taken then (the page's script does the same)."""
    return [
        {"x": d["x"], "y": d["y"], "z": d["z"], "text": d["text"], "showarrow": True, "arrowhead": 0, "ax": 0, "ay": -40,
         "font": {"size": 15, "color": "#000000"}, "bgcolor": "rgba(255,255,255,0.85)", "bordercolor": NEXT_COLOUR}
        for d in labels if d["step"] == k
    ]  # fmt: skip


_STEP_SCRIPT = """
(function () {
  var gd = document.getElementById('{plot_id}');
  var model = __MODEL__;
  var tri = __TRIANGLES__;
  var keep = {
    present: function (t, k) { return t > k; },
    next: function (t, k) { return t === k; },
    gone: function (t, k) { return t < k; },
    there: function (t, k) { return t >= k; }
  };
  var full = model.pools.map(function (p) {  // the whole pool of each point trace, decoded, as the figure has it
    var tr = gd._fullData[p[0]], arrays = {};
    p[3].forEach(function (key) { arrays[key] = Array.prototype.slice.call(tr[key]); });
    return arrays;
  });
  function show(k) {
    model.pools.forEach(function (p, n) {
      var role = keep[p[1]], tags = p[2], tr = gd.data[p[0]];
      if (p[3].length === 0) {  // a Mesh3d of boxes: the triangles of the boxes that pass
        var I = [], J = [], K = [];
        for (var m = 0; m < tags.length; m++) {
          if (!role(tags[m], k)) continue;
          for (var f = 0; f < 12; f++) { I.push(8 * m + tri[f][0]); J.push(8 * m + tri[f][1]); K.push(8 * m + tri[f][2]); }
        }
        if (I.length === 0) { I = [0]; J = [0]; K = [0]; }  // empty i/j/k would make Plotly triangulate the vertices itself
        tr.i = I; tr.j = J; tr.k = K;
      } else {  // points: the points that pass
        p[3].forEach(function (key) {
          var src = full[n][key], out = [];
          for (var q = 0; q < tags.length; q++) if (role(tags[q], k)) out.push(src[q]);
          tr[key] = out;
        });
      }
    });
    var template = (gd.layout.scene.annotations || [])[0];
    if (template) {
      gd.layout.scene.annotations = model.labels.filter(function (d) { return d.step === k; }).map(function (d) {
        return Object.assign({}, template, {x: d.x, y: d.y, z: d.z, text: d.text});
      });
    }
    return Plotly.redraw(gd).then(function () { gd.setAttribute('data-step', String(k)); });
  }
  // hover texts travel once per box in the file; every vertex of a box gets its box's
  model.hover.forEach(function (h) {
    var out = new Array(8 * h[1].length);
    for (var m = 0; m < h[1].length; m++) for (var c = 0; c < 8; c++) out[8 * m + c] = h[1][m];
    gd.data[h[0]].hovertext = out;
  });
  gd.relsceneShow = show;  // show(k): draw step k (tests and other scripts)
  var s = gd.layout.sliders && gd.layout.sliders[0];
  if (s) {
    gd.on('plotly_sliderchange', function (e) { show(parseInt(e.step.value, 10)); });
    show(parseInt(s.steps[s.active || 0].value, 10));
  } else {
    Plotly.redraw(gd).then(function () { gd.setAttribute('data-step', 'none'); });
  }
})();
"""


def page(a: Analysis, plan_doc: dict | None = None, *, profile: str | None = None) -> str:
    """The self-contained HTML page: Plotly's JavaScript embedded, nothing fetched, the same bytes for the same input."""
    fig, model = figure(a, plan_doc, profile=profile)
    return html_of(fig, model, a.scene.name)


def html_of(fig: go.Figure, model: dict, name: str) -> str:
    """The page of a figure and its step model (figure); the figure's Mesh3d hover texts move into the page's script."""
    fig = go.Figure(fig)
    model = dict(model)
    model["hover"] = []
    for n, t in enumerate(fig.data):
        if isinstance(t, go.Mesh3d) and t.hovertext is not None and len(t.hovertext) == len(t.x):
            model["hover"].append([n, list(t.hovertext[::8])])  # the same for a box's 8 corners (texts8)
            t.hovertext = None
    text = json.dumps(model, separators=(",", ":"), ensure_ascii=False).replace("</", "<\\/")  # no "</script>" inside
    script = _STEP_SCRIPT.replace("__MODEL__", text).replace("__TRIANGLES__", json.dumps(CUBE_TRIANGLES.tolist(), separators=(",", ":")))
    html = fig.to_html(
        include_plotlyjs=True,
        full_html=True,
        div_id=DIV_ID,
        post_script=script,
        config={"displaylogo": False, "responsive": True},
        default_width="100%",
        default_height="100vh",
    )
    return html.replace("<head>", f"<head>\n    <title>relscene: {escape(name)}</title>", 1)

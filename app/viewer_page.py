"""The viewer's HTML page: the figure of relscene.viewer, Plotly's JavaScript embedded, and the script that plays the steps.

page(analysis, plan_doc) returns the text of one self-contained page: it opens
offline, fetches nothing, and the same scene gives the same bytes. The pooled
traces travel in a compact form: each array once, as little-endian float32 or
int32 in base64 (a box is its 8 corners; its 12 triangles, its 12 edges and the
hover text of each corner are made by the script), and the figure written into
the page holds them empty. The script fills them at the slider's step and
redraws once; a later slider step changes only the arrays of the pools, and
of those only the traces switched on (a trace switched on later is filled then).
"""

from __future__ import annotations

import base64
import json
from html import escape

import numpy as np
import plotly.graph_objects as go

from relscene.analysis import Analysis
from relscene.viewer import annotations, figure
from relscene.viewer_geometry import CUBE_EDGES, CUBE_TRIANGLES

DIV_ID = "relscene-view"
_RATIO = '"plotGlPixelRatio": 1'  # in the page's Plotly config, then made the screen's pixel ratio

_SCRIPT = """
(function () {
  var gd = document.getElementById('{plot_id}');
  var model = __MODEL__, tri = __TRIANGLES__, edges = __EDGES__;
  var keep = {
    all: function () { return true; },
    present: function (t, k) { return t > k; },
    next: function (t, k) { return t === k; },
    gone: function (t, k) { return t < k; },
    there: function (t, k) { return t >= k; }
  };
  var arrays = model.arrays.map(function (a) {  // [type, base64 of little-endian bytes]
    var s = atob(a[1]), u = new Uint8Array(s.length);
    for (var n = 0; n < s.length; n++) u[n] = s.charCodeAt(n);
    return a[0] === 'f4' ? new Float32Array(u.buffer) : new Int32Array(u.buffer);
  });
  function column(A, width, c, rows) {
    var out = new Float32Array(rows);
    for (var r = 0; r < rows; r++) out[r] = A[r * width + c];
    return out;
  }
  var table = arrays[model.blocks.corners];  // 24 numbers a block: its 8 corners
  model.pools.forEach(function (p) {
    var d = p.data, tr = gd.data[p.trace];
    if (d.blocks !== undefined) {  // a pool of blocks: their corners and texts from the block table
      var rows = arrays[d.blocks];
      p.V = new Float32Array(24 * rows.length);
      for (var b = 0; b < rows.length; b++) p.V.set(table.subarray(24 * rows[b], 24 * rows[b] + 24), 24 * b);
      d.hover = d.hover ? Array.prototype.map.call(rows, function (n) { return model.blocks.hover[n]; }) : null;
    } else if (p.kind === 'boxes') p.V = arrays[d.corners];
    if (p.kind === 'points') p.P = arrays[d.values];
    if (p.kind === 'paths') {
      var c = arrays[d.counts];
      p.P = arrays[d.points];
      p.off = new Int32Array(c.length + 1);
      for (var e = 0; e < c.length; e++) p.off[e + 1] = p.off[e] + c[e];
    }
    if (p.kind === 'boxes') {  // the corners once; the triangles change with the step
      var rows = p.V.length / 3;
      tr.x = column(p.V, 3, 0, rows); tr.y = column(p.V, 3, 1, rows); tr.z = column(p.V, 3, 2, rows);
      if (d.hover) {  // a box's text on each of its 8 corners
        var h = new Array(rows);
        for (var r = 0; r < rows; r++) h[r] = d.hover[r >> 3];
        tr.hovertext = h;
      }
    }
  });
  var current = null;
  function show(k) {
    current = k;
    model.pools.forEach(function (p) {
      var role = keep[p.role], tags = p.tags, tr = gd.data[p.trace], sel = [], n = 0, c, q, e, m, r;
      if (p.step !== undefined && (tr.visible === 'legendonly' || tr.visible === false)) return;  // filled when switched on
      p.step = k;
      for (e = 0; e < tags.length; e++) if (role(tags[e], k)) sel.push(e);
      if (p.kind === 'boxes') {
        var I = new Int32Array(Math.max(12 * sel.length, 1)), J = new Int32Array(I.length), K = new Int32Array(I.length);
        sel.forEach(function (m) {  // none kept: one degenerate triangle (empty i/j/k would make Plotly triangulate the corners)
          for (var f = 0; f < 12; f++, n++) { I[n] = 8 * m + tri[f][0]; J[n] = 8 * m + tri[f][1]; K[n] = 8 * m + tri[f][2]; }
        });
        tr.i = I; tr.j = J; tr.k = K;
        return;
      }
      if (p.kind === 'points') {
        p.data.keys.forEach(function (key, c) {
          var w = p.data.keys.length, out = new Float32Array(sel.length);
          for (var s = 0; s < sel.length; s++) out[s] = p.P[sel[s] * w + c];
          tr[key] = out;
        });
        return;
      }
      var rows = 0;
      if (p.kind === 'edges') rows = 36 * sel.length;
      else sel.forEach(function (e) { rows += p.off[e + 1] - p.off[e]; });
      // none kept: one NaN row, which draws nothing and keeps the trace (an empty one leaves the legend)
      var X = new Float32Array(rows || 1).fill(NaN), Y = new Float32Array(X.length).fill(NaN), Z = new Float32Array(X.length).fill(NaN);
      var out = [X, Y, Z];
      if (p.kind === 'edges') {  // 12 edges a box, each followed by a NaN row
        sel.forEach(function (m) {
          for (q = 0; q < 12; q++, n += 3) for (c = 0; c < 3; c++) {
            out[c][n] = p.V[(8 * m + edges[q][0]) * 3 + c];
            out[c][n + 1] = p.V[(8 * m + edges[q][1]) * 3 + c];
            out[c][n + 2] = NaN;
          }
        });
      } else {
        sel.forEach(function (e) {
          for (r = p.off[e]; r < p.off[e + 1]; r++, n++) for (c = 0; c < 3; c++) out[c][n] = p.P[3 * r + c];
        });
      }
      tr.x = X; tr.y = Y; tr.z = Z;
    });
    if (model.labels.length) {
      gd.layout.scene.annotations = model.labels.filter(function (d) { return d.step === k; }).map(function (d) {
        return Object.assign({}, model.note, {x: d.x, y: d.y, z: d.z, text: d.text});
      });
    }
    return Plotly.redraw(gd).then(function () { gd.setAttribute('data-step', String(k)); });
  }
  gd.relsceneShow = show;  // show(k): draw step k (tests and other scripts)
  gd.on('plotly_restyle', function () {  // a trace switched on in the legend: draw it at the current step
    var stale = model.pools.some(function (p) {
      var v = gd.data[p.trace].visible;
      return p.step !== current && (v === true || v === undefined);
    });
    if (stale && current !== null) show(current);
  });
  var s = gd.layout.sliders && gd.layout.sliders[0];
  if (s) {
    gd.on('plotly_sliderchange', function (e) { show(parseInt(e.step.value, 10)); });
    show(parseInt(s.steps[s.active || 0].value, 10));
  } else if (model.steps.length) {  // a long plan: a range input under the figure (arrow keys step by one)
    var bar = document.createElement('div'), text = document.createElement('div'), input = document.createElement('input');
    bar.style.cssText = 'position:absolute; left:3%; right:3%; bottom:12px; font:15px sans-serif; color:#222222';
    input.type = 'range'; input.min = 1; input.max = model.steps.length; input.step = 1; input.value = 1;
    input.style.width = '100%';
    bar.appendChild(text); bar.appendChild(input);
    gd.style.position = 'relative';
    gd.appendChild(bar);
    var busy = false, wanted = null;
    var go = function (k) {  // draw step k; steps asked for while one draws collapse into the last
      text.textContent = 'step ' + model.steps[k - 1];
      if (busy) { wanted = k; return Promise.resolve(); }
      busy = true;
      return show(k).then(function () {
        busy = false;
        if (wanted !== null) { var w = wanted; wanted = null; return go(w); }
      });
    };
    input.addEventListener('input', function () { go(parseInt(input.value, 10)); });
    gd.relsceneSlider = input;
    go(1);
  } else {
    show(0).then(function () { gd.setAttribute('data-step', 'none'); });
  }
})();
"""

_EMPTY = {"boxes": ("x", "y", "z", "i", "j", "k", "hovertext"), "edges": "xyz", "paths": "xyz"}


def page(a: Analysis, plan_doc: dict | None = None, *, profile: str | None = None) -> str:
    """The self-contained HTML page: Plotly's JavaScript embedded, nothing fetched, the same bytes for the same input."""
    fig, model = figure(a, plan_doc, profile=profile)
    return html_of(fig, model, a.scene.name)


def compact(model: dict) -> dict:
    """The step model as the page's script reads it: each array once, in base64 ("arrays"), referred to by its number."""
    arrays: list = []
    seen: dict[int, int] = {}

    def ref(a: np.ndarray) -> int:
        if id(a) not in seen:
            typed = np.asarray(a, dtype="<f4" if a.dtype.kind == "f" else "<i4")
            seen[id(a)] = len(arrays)
            arrays.append(["f4" if typed.dtype.kind == "f" else "i4", base64.b64encode(typed.tobytes()).decode("ascii")])
        return seen[id(a)]

    pools = []
    for p in model["pools"]:
        data = dict(p["data"])
        if "blocks" in data:  # the block table's rows instead of corners and texts
            data = {"blocks": data["blocks"], "hover": data["hover"] is not None}
        pools.append({**p, "data": {k: ref(v) if isinstance(v, np.ndarray) else v for k, v in data.items()}})
    note = annotations([{"x": 0.0, "y": 0.0, "z": 0.0, "text": "", "step": 0}], 0)[0]
    table = model["blocks"]
    blocks = {"corners": ref(table["corners"]), "hover": table["hover"]}
    return {"pools": pools, "blocks": blocks, "labels": model["labels"], "steps": model["steps"], "note": note, "never": model["never"],
            "arrays": arrays}  # fmt: skip


def html_of(fig: go.Figure, model: dict, name: str) -> str:
    """The page of a figure and its step model (relscene.viewer.figure): the pooled traces are written empty and filled by the script."""
    fig = go.Figure(fig)
    for p in model["pools"]:
        t = fig.data[p["trace"]]
        keys = p["data"]["keys"] if p["kind"] == "points" else _EMPTY[p["kind"]]
        t.update({k: None if k == "hovertext" else [] for k in keys})
    text = json.dumps(compact(model), separators=(",", ":"), ensure_ascii=False).replace("</", "<\\/")  # no "</script>" inside
    script = (
        _SCRIPT.replace("__MODEL__", text)
        .replace("__TRIANGLES__", json.dumps(CUBE_TRIANGLES.tolist(), separators=(",", ":")))
        .replace("__EDGES__", json.dumps(CUBE_EDGES.tolist(), separators=(",", ":")))
    )
    html = fig.to_html(
        include_plotlyjs=True,
        full_html=True,
        div_id=DIV_ID,
        post_script=script,
        config={"displaylogo": False, "responsive": True, "plotGlPixelRatio": 1},
        default_width="100%",
        default_height="100vh",
    )
    # WebGL at the screen's own resolution, not Plotly's default of twice it: a quarter of the pixels to shade on a
    # plain screen, which is most of a frame's cost in software WebGL (docs/viewer.md)
    assert html.count(_RATIO) == 1
    html = html.replace(_RATIO, '"plotGlPixelRatio": (window.devicePixelRatio || 1)')
    return html.replace("<head>", f"<head>\n    <title>relscene: {escape(name)}</title>", 1)

"""The HTML viewer: the figure built from an analysis and a plan, its page, and the page in headless Chromium."""

import base64
import json
import re

import numpy as np
import plotly.graph_objects as go
import pytest
import yaml
from conftest import EXAMPLES

from relscene.analysis import analyze
from relscene.browser import Chromium, chromium_path
from relscene.cli import main
from relscene.planning import plan_document, plan_of
from relscene.relations.loader import load_scene
from relscene.viewer import EDGES_SHOWN, LONG_PLAN, NEVER, figure, left_reasons, plan_steps, pool_view, support_depth
from relscene.viewer_page import DIV_ID, page


def _analysis(name, **kw):
    return analyze(load_scene(str(EXAMPLES / name)), jobs=1, **kw)


def _plan_doc(a):
    plan, checks = plan_of(a)
    return plan_document(a, plan, checks)


def _meshes(fig):
    return {t.name: t for t in fig.data if isinstance(t, go.Mesh3d)}


def test_support_depth_counts_a_cycle_once():
    # counterweight: SUPP A->B, B->A, D->B (README). A and B form one cycle, which D supports:
    # D has depth 0, the cycle {A, B} depth 1.
    assert support_depth(_analysis("counterweight.yaml")) == {"A": 1, "B": 1, "D": 0}
    # stack: SUPP 0->1, 1->2, a chain: depths 0, 1, 2
    assert support_depth(_analysis("stack.yaml")) == {"0": 0, "1": 1, "2": 2}


def test_one_mesh_per_colour_with_eight_corners_and_twelve_triangles_per_box():
    a = _analysis("stack.yaml")
    fig, model = figure(a)
    meshes = _meshes(fig)
    # the ground quad and one mesh per support depth 0, 1, 2, each holding one block of the stack
    assert sorted(meshes) == ["ground", "support depth 0", "support depth 1", "support depth 2"]
    for d, bid in enumerate("012"):
        m = meshes[f"support depth {d}"]
        P = np.column_stack([m.x, m.y, m.z])
        assert P.shape == (8, 3) and len(m.i) == 12
        b = a.scene.block(bid)
        np.testing.assert_allclose(P.min(axis=0), b.p_WB - b.size / 2, atol=1e-6)  # float32 corners
        np.testing.assert_allclose(P.max(axis=0), b.p_WB + b.size / 2, atol=1e-6)
        # the 12 triangles cover the box's surface: their areas add up to 2 (xy + yz + zx)
        T = P[np.column_stack([m.i, m.j, m.k])]
        area = 0.5 * np.linalg.norm(np.cross(T[:, 1] - T[:, 0], T[:, 2] - T[:, 0]), axis=1).sum()
        sx, sy, sz = b.size
        assert area == pytest.approx(2 * (sx * sy + sy * sz + sz * sx), rel=1e-5)
    assert {p["role"] for p in model["pools"]} == {"all"}  # no plan: every pool shows all its entries


def test_a_wall_of_any_size_has_as_many_box_meshes_as_colours():
    from relscene.wall import wall_scene

    for n in (12, 60):
        a = analyze(wall_scene(n, 0), jobs=1)
        meshes = [t for t in _meshes(figure(a)[0]).values() if t.name != "ground"]
        assert len(meshes) == len(set(support_depth(a).values()))
        assert sum(len(m.x) for m in meshes) == 8 * n


def test_hover_texts_say_what_a_block_supports_and_what_supports_it():
    a = _analysis("counterweight.yaml")
    fig, _ = figure(a, _plan_doc(a))
    texts = {t for m in _meshes(fig).values() if m.hovertext is not None for t in m.hovertext}
    by_id = {re.match(r"<b>block (\w+)</b>", t).group(1): t for t in texts}
    assert sorted(by_id) == ["A", "B", "D"]
    # SUPP A->B, B->A, D->B: A supports B and is supported by B; B is supported by A and D
    assert "supports: B<br>supported by: B" in by_id["A"]
    assert "supports: A<br>supported by: A, D" in by_id["B"]
    assert "supports: B<br>supported by: none" in by_id["D"]
    # A is 0.3 x 0.4 x 0.4 m without a mass (examples/counterweight.yaml): 200 kg/m^3 x 0.048 m^3 = 9.6 kg
    assert "size 0.3 x 0.4 x 0.4 m<br>mass 9.6 kg (default density)" in by_id["A"]
    assert "not removed: in the support cycle A <-> B" in by_id["A"]
    assert "not removed: holds up a support cycle" in by_id["D"]


def test_blocks_left_by_the_plan_are_marked_with_their_reason():
    a = _analysis("counterweight.yaml")
    doc = _plan_doc(a)
    # A <-> B is a cycle and D supports B: nothing can go (README, "Safe unloading")
    assert plan_steps(doc) == ()
    cycle = "in the support cycle A <-> B"
    assert left_reasons(a, doc) == {"A": cycle, "B": cycle, "D": "holds up a support cycle"}
    fig, _ = figure(a, doc)
    marks = {t.name: list(t.text) for t in fig.data if isinstance(t, go.Scatter3d) and t.name.startswith("left:")}
    assert marks == {"left: holds up a support cycle": ["D"], "left: in the support cycle A <-> B": ["A", "B"]}
    assert "plan: no-safe-sequence, 0 steps, 3 left" in fig.layout.title.text


def test_the_plan_steps_tag_each_block_by_its_removal_step():
    a = _analysis("stack.yaml")
    doc = _plan_doc(a)
    assert doc["plan"] == ["2", "1", "0"]  # top down: 2 rests on 1, which rests on 0
    fig, model = figure(a, doc)
    assert [s["label"] for s in fig.layout.sliders[0].steps] == [
        "#1: 2 via top",
        "#2: 1 via top",
        "#3: 0 via top",
    ]  # no open_side: only the top corridor
    assert [n.text for n in fig.layout.scene.annotations] == ["#1 2"]  # the block taken first, labelled at its top
    assert fig.layout.scene.annotations[0].z == pytest.approx(0.725 + 0.25 / 2)
    names = [t.name for t in fig.data]
    pools = {names[p["trace"]]: (p["role"], p["tags"]) for p in model["pools"] if p["kind"] == "boxes"}
    # block 0 (depth 0) goes at step 3, block 1 at step 2, block 2 at step 1
    assert pools["support depth 0"] == ("present", [3])
    assert pools["support depth 2"] == ("present", [1])
    assert pools["removed (ghost)"] == ("gone", [1, 2, 3])
    # at step 1 (the page's start) the block taken is drawn highlighted, none ghosted, block 2 not among the present
    meshes = _meshes(fig)
    assert len(meshes["taken at this step"].i) == 12 and list(meshes["taken at this step"].i[:1]) == [0]
    assert set(meshes["removed (ghost)"].i) == {0} and len(meshes["removed (ghost)"].i) == 1  # one degenerate triangle
    assert set(meshes["support depth 2"].i) == {0} and len(meshes["support depth 2"].i) == 1
    # the SUPP line 1 -> 2 is there until one of its blocks is gone: its tag is min(2, 1) = 1
    supp = next(p for p in model["pools"] if names[p["trace"]] == "SUPP (z supports x)" and p["kind"] == "paths")
    assert supp["tags"] == [2, 1]  # SUPP 0->1 (min(3, 2)) then 1->2 (min(2, 1))
    assert list(supp["data"]["counts"]) == [3, 3]  # tail, tip, NaN


def test_corridors_are_drawn_only_where_the_plan_document_gives_them():
    a = _analysis("stack.yaml")
    steps = [{"remove": ["2"], "via": "top"}, {"remove": ["1", "0"]}]
    doc = {"scene": "stack", "status": "solved", "plan": ["2", "1", "0"], "steps": steps}
    assert [s.remove for s in plan_steps(doc)] == [("2",), ("1", "0")]
    fig, model = figure(a, doc)
    corridor = _meshes(fig)["corridor of the block taken"]
    P = np.column_stack([corridor.x, corridor.y, corridor.z])
    # block 2: 0.3 x 0.3 x 0.25 at (-0.01, 0.02, 0.725), top at 0.85, the highest point of the scene.
    # Its corridor goes up from its bottom (0.6) to the scene's top plus its own height: 0.85 + 0.25 = 1.1.
    np.testing.assert_allclose(P.min(axis=0), [-0.16, -0.13, 0.6], atol=1e-6)
    np.testing.assert_allclose(P.max(axis=0), [0.14, 0.17, 1.1], atol=1e-6)
    assert [s["label"] for s in fig.layout.sliders[0].steps] == ["#1: 2 via top", "#2: 1, 0"]
    without = {"scene": "stack", "status": "solved", "plan": ["2", "1", "0"]}
    assert "corridor of the block taken" not in _meshes(figure(a, without)[0])


def test_the_page_is_self_contained_and_the_same_bytes_every_time():
    a = _analysis("plank-on-three.yaml", support_sets=2)
    doc = _plan_doc(a)
    first, second = page(a, doc), page(analyze(load_scene(str(EXAMPLES / "plank-on-three.yaml")), jobs=1, support_sets=2), doc)
    assert first == second
    assert f'id="{DIV_ID}"' in first
    assert not re.search(r"<script[^>]+src=", first)  # Plotly's JavaScript is inside, nothing is fetched
    assert "support sets (all of them support x)" in first


def test_cli_writes_the_page_and_refuses_a_bad_name(tmp_path, capsys):
    out = tmp_path / "stack.html"
    assert main(["show", str(EXAMPLES / "stack.yaml"), "--html", str(out), "--plan", "--jobs", "1"]) == 0
    assert capsys.readouterr().out == f"wrote {out}\n"
    assert out.read_text().startswith("<!doctype html>\n<html>\n<head>\n    <title>relscene: stack</title>")
    bad = tmp_path / "stack.png"
    assert main(["show", str(EXAMPLES / "stack.yaml"), "--html", str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "expected an .html file" in err and not bad.exists()


# ---- in a real browser ------------------------------------------------------------------------------------------

needs_chromium = pytest.mark.skipif(chromium_path() is None, reason="chromium is not installed (Debian: apt-get install chromium)")

GD = f"document.getElementById('{DIV_ID}')"
READY = f"(function (g) {{ return g && g._fullLayout && g.querySelector('canvas') && g.getAttribute('data-step'); }})({GD})"
HOVER_TEXTS = (
    "(function (g) { var out = [];"
    " g._fullData.forEach(function (t) { if (t.hovertext && t.hovertext.forEach) t.hovertext.forEach(function (h) { out.push(h); }); });"
    f" return out; }})({GD})"
)
OFFSITE = "performance.getEntriesByType('resource').filter(function (r) { return !r.name.startsWith('file:'); }).length"


@pytest.fixture(scope="module")
def browser():
    if chromium_path() is None:
        pytest.skip("chromium is not installed (Debian: apt-get install chromium)")
    with Chromium(width=1200, height=800) as c:
        yield c


def _coloured_share(png_path) -> float:
    """Share of the screenshot's pixels with a strong colour (the blocks; page, axes and text are grey)."""
    from PIL import Image

    rgb = np.asarray(Image.open(png_path).convert("RGB"), dtype=int)
    return float(((rgb.max(axis=2) - rgb.min(axis=2)) > 60).mean())


@needs_chromium
def test_every_block_is_in_the_rendered_page_and_the_slider_has_a_step_per_removal(browser, tmp_path, capsys):
    scene_file = EXAMPLES / "two-on-one.yaml"
    out = tmp_path / "two-on-one.html"
    assert main(["show", str(scene_file), "--html", str(out), "--plan", "--jobs", "1"]) == 0
    assert main(["plan", str(scene_file), "--json", "--jobs", "1"]) == 0
    planned = json.loads(capsys.readouterr().out.split("\n", 1)[1])["plan"]
    ids = [str(b["id"]) for b in yaml.safe_load(scene_file.read_text())["blocks"]]  # read apart from relscene's loader
    browser.open(out)
    browser.wait_for(READY)
    texts = browser.evaluate(HOVER_TEXTS)
    assert {i for i in ids if any(t.startswith(f"<b>block {i}</b>") for t in texts)} == set(ids)
    steps = browser.evaluate(f"document.getElementById('{DIV_ID}')._fullLayout.sliders[0].steps.map(function (s) {{ return s.label; }})")
    assert len(steps) == len(planned) == 4 and steps[0] == f"#1: {planned[0]} via top"
    # step 3 through the page's own script: two blocks ghosted, one highlighted (12 triangles a box)
    faces = browser.evaluate(
        f"document.getElementById('{DIV_ID}').relsceneShow(3).then(function () {{"
        f" var g = document.getElementById('{DIV_ID}'), n = {{}};"
        " g._fullData.forEach(function (t) { if (t.type === 'mesh3d') n[t.name] = t.i.length; }); return n; })"
    )
    assert faces["removed (ghost)"] == 24 and faces["taken at this step"] == 12
    notes = browser.evaluate(f"{GD}._fullLayout.scene.annotations.map(function (a) {{ return a.text; }})")
    assert notes == [f"#3 {planned[2]}"]
    assert browser.evaluate(f"document.getElementById('{DIV_ID}').getAttribute('data-step')") == "3"
    # nothing came from the network: every resource the page loaded is the page itself
    assert browser.evaluate(OFFSITE) == 0
    shot = tmp_path / "two-on-one.png"
    browser.screenshot(shot)
    assert _coloured_share(shot) > 0.01  # WebGL drew the boxes


@needs_chromium
def test_a_page_without_a_plan_has_no_slider_and_every_block(browser, tmp_path):
    a = _analysis("plank-on-three.yaml", support_sets=2)
    out = tmp_path / "plank.html"
    out.write_text(page(a))
    browser.open(out)
    browser.wait_for(READY)
    texts = browser.evaluate(HOVER_TEXTS)
    assert {t.split("</b>")[0] for t in texts if t.startswith("<b>block ")} == {f"<b>block {i}" for i in "LMRP"}
    assert browser.evaluate(f"(document.getElementById('{DIV_ID}')._fullLayout.sliders || []).length") == 0
    names = browser.evaluate(f"document.getElementById('{DIV_ID}')._fullData.map(function (t) {{ return t.name; }})")
    assert "support sets (all of them support x)" in names  # {L, M} and {M, R} support P (the scene's comment)
    assert NEVER > 10**6


def test_a_plan_that_stops_short_marks_only_the_blocks_it_leaves():
    a = _analysis("stack.yaml")
    # as a removal check would leave it: 2 taken, then 1 refused, and 0 under it never reached
    doc = {
        "scene": "stack",
        "status": "no-safe-sequence",
        "plan": ["2"],
        "blocked": [],
        "cycles": [],
        "refused": ["0", "1"],
        "pile_check": {},
    }
    assert left_reasons(a, doc) == {"0": "refused by the pile check", "1": "refused by the pile check"}
    fig, _ = figure(a, doc)
    marks = {t.name: list(t.text) for t in fig.data if isinstance(t, go.Scatter3d) and t.name.startswith("left:")}
    assert marks == {"left: refused by the pile check": ["0", "1"]}
    assert len(fig.layout.sliders[0].steps) == 1


def test_show_asks_for_one_output(tmp_path, capsys):
    scene = str(EXAMPLES / "stack.yaml")
    assert main(["show", scene]) == 2
    assert capsys.readouterr().err == "relscene: show: give -o PICTURE (.png, .svg or .pdf) or --html PAGE.html\n"
    assert main(["show", scene, "--html", str(tmp_path / "a.html"), "-o", str(tmp_path / "a.png")]) == 2
    assert capsys.readouterr().err.count("\n") == 1 and list(tmp_path.iterdir()) == []


def test_hover_is_on_the_blocks_only_and_box_edges_are_off_in_a_large_scene():
    from relscene.container import container_scene
    from relscene.wall import wall_scene

    fig, _ = figure(analyze(wall_scene(12, 0), jobs=1))
    hovered = {t.name for t in fig.data if t.hoverinfo != "skip"}
    assert hovered == {f"support depth {d}" for d in set(support_depth(analyze(wall_scene(12, 0), jobs=1)).values())}
    assert next(t for t in fig.data if t.name == "box edges").visible is True  # 12 blocks: on
    a = analyze(container_scene(EDGES_SHOWN + 1, 0), jobs=1)
    assert len(a.scene.movable_ids) == EDGES_SHOWN + 1
    assert next(t for t in figure(a)[0].data if t.name == "box edges").visible == "legendonly"


def test_the_page_writes_each_array_once_and_its_pooled_traces_empty():
    a = _analysis("stack.yaml")
    fig, model = figure(a, _plan_doc(a))
    text = page(a, _plan_doc(a))
    data = json.loads(re.search(r"var model = (\{.*?\}), tri = ", text).group(1))
    names = [t.name for t in fig.data]
    by_name = {names[p["trace"]]: p for p in data["pools"]}
    # the ghosts and the block taken are the same three blocks: one array of block numbers, referred to twice
    assert by_name["removed (ghost)"]["data"]["blocks"] == by_name["taken at this step"]["data"]["blocks"]

    def decoded(n, dtype):
        kind, blob = data["arrays"][n]
        assert kind == dtype[1:]
        return np.frombuffer(base64.b64decode(blob), dtype=dtype)

    rows = decoded(by_name["removed (ghost)"]["data"]["blocks"], "<i4")
    V = decoded(data["blocks"]["corners"], "<f4").reshape(-1, 8, 3)
    # stack.yaml, axis-aligned: corners are centre -/+ half the size; the blocks taken in removal order 2, 1, 0
    blocks = {str(b["id"]): b for b in yaml.safe_load((EXAMPLES / "stack.yaml").read_text())["blocks"]}
    for row, bid in zip(rows, "210", strict=True):
        b = blocks[bid]
        np.testing.assert_allclose(V[row].min(axis=0), np.subtract(b["position"], np.divide(b["size"], 2)), atol=1e-6)
        np.testing.assert_allclose(V[row].max(axis=0), np.add(b["position"], np.divide(b["size"], 2)), atol=1e-6)
        assert data["blocks"]["hover"][row].startswith(f"<b>block {bid}</b>")  # each text once, in the block table
    # the figure in the page holds the pooled traces empty: the script fills them
    start = text.index("[", text.index("Plotly.newPlot("))  # Plotly.newPlot("relscene-view", [traces], {layout}, ...)
    plotted = json.JSONDecoder().raw_decode(text[start:])[0]
    assert all(len(plotted[p["trace"]].get("x", [])) == 0 for p in data["pools"])


@needs_chromium
def test_the_page_script_draws_each_step_as_the_figure_model_says(browser, tmp_path):
    a = _analysis("two-on-one.yaml")
    doc = _plan_doc(a)
    fig, model = figure(a, doc)
    out = tmp_path / "two-on-one.html"
    out.write_text(page(a, doc))
    browser.open(out)
    browser.wait_for(READY)
    names = [t.name for t in fig.data]
    # every line trace is in the legend at first, those off at first too (an empty trace would leave it)
    legend = browser.evaluate(f"Array.prototype.map.call({GD}.querySelectorAll('.legendtext'), function (e) {{ return e.textContent; }})")
    assert {"box edges", "ACT (a acts on b)", "SUPP (z supports x)", "contact polygons"} <= set(legend)
    # a trace off while the slider moves is not refilled at each step, but when it is switched on
    act = next(p for p in model["pools"] if names[p["trace"]].startswith("ACT") and p["kind"] == "paths")
    act_rows = f"{GD}._fullData[{act['trace']}].x.length"
    browser.evaluate(f"{GD}.relsceneShow(3).then(function () {{ return 1; }})")
    assert browser.evaluate(act_rows) == len(pool_view(act, 1)["x"]) != len(pool_view(act, 3)["x"])
    browser.evaluate(f"Plotly.restyle({GD}, {{visible: true}}).then(function () {{ return 1; }})")
    browser.wait_for(f"{act_rows} === {len(pool_view(act, 3)['x'])}")
    sizes = (
        "(function (g) { var n = {}; g._fullData.forEach(function (t) {"
        " n[t.name + ':' + t.type] = [t.x ? t.x.length : 0, t.i ? t.i.length : 0]; }); return n; })"
    )
    for k in range(1, len(doc["plan"]) + 1):
        got = browser.evaluate(f"{GD}.relsceneShow({k}).then(function () {{ return {sizes}({GD}); }})")
        for p in model["pools"]:  # the page's script and relscene.viewer.pool_view keep the same entries
            want = pool_view(p, k)
            key = f"{names[p['trace']]}:{fig.data[p['trace']].type}"
            assert got[key] == [len(want.get("x", ())), len(want.get("i", ()))], (k, key)
    # at the last step only box 0 is left (the bottom one): its 12 edges, each two points and a NaN row
    assert doc["plan"][-1] == "0" and got["box edges:scatter3d"] == [36, 0]
    # and no SUPP edge, every one of them has a removed block: one NaN row keeps the trace in the legend
    assert got["SUPP (z supports x):scatter3d"] == [1, 0]


@pytest.mark.slow
@needs_chromium
def test_a_2000_carton_container_page_holds_every_block_and_a_step_per_removal(browser, tmp_path):
    from relscene.container import container_scene

    a = analyze(container_scene(2000, 0), jobs=1)
    doc = _plan_doc(a)
    out = tmp_path / "container2000.html"
    out.write_text(page(a, doc))
    assert out.stat().st_size < 20e6  # the bound
    browser.open(out)
    browser.wait_for(READY)
    texts = browser.evaluate(HOVER_TEXTS)
    ids = {t.split("</b>")[0].removeprefix("<b>block ") for t in texts if t.startswith("<b>block ")}
    assert ids == {b.id for b in a.scene.blocks} and len(ids) == 2000 + len(a.scene.static_ids - {"ground"})
    # past LONG_PLAN steps the slider is a range input from 1 to n, one step a plan step
    assert browser.evaluate(f"({GD}._fullLayout.sliders || []).length") == 0
    n = browser.evaluate(f"(function (r) {{ return [+r.min, +r.max, +r.step]; }})({GD}.relsceneSlider)")
    assert n == [1, len(plan_steps(doc)), 1] and len(doc["plan"]) == 2000  # the container generator's loads come out whole
    # moving it draws that step: the label of the block taken then, and the step's text above the input
    browser.evaluate(f"(function (r) {{ r.value = 1500; r.dispatchEvent(new Event('input')); return 1; }})({GD}.relsceneSlider)")
    browser.wait_for(f"{GD}.getAttribute('data-step') === '1500'")
    notes = browser.evaluate(f"{GD}._fullLayout.scene.annotations.map(function (a) {{ return a.text; }})")
    assert notes == [f"#1500 {plan_steps(doc)[1499].remove[0]}"]
    assert browser.evaluate(f"{GD}.relsceneSlider.previousSibling.textContent").startswith("step #1500: ")
    meshes = browser.evaluate(f"{GD}._fullData.filter(function (t) {{ return t.type === 'mesh3d'; }}).length")
    depth = support_depth(a)
    # ground, static walls, one mesh per support depth, ghosts, the block taken, its corridor
    assert meshes == 2 + len(set(depth.values())) + 3


def test_a_long_plan_gets_a_range_input_instead_of_plotlys_slider():
    from relscene.wall import wall_scene

    a = analyze(wall_scene(LONG_PLAN + 1, 0), jobs=1)
    doc = {"scene": a.scene.name, "status": "solved", "plan": list(a.scene.movable_ids)}  # any order: the viewer draws it as given
    fig, model = figure(a, doc)
    assert not fig.layout.sliders  # the page's script makes the input, with one step per label
    assert len(model["steps"]) == LONG_PLAN + 1 and model["steps"][0] == f"#1: {a.scene.movable_ids[0]}"
    short = {**doc, "plan": doc["plan"][:LONG_PLAN]}
    assert len(figure(a, short)[0].layout.sliders[0].steps) == LONG_PLAN

"""The PNG of `relscene show`: where labels go, and the picture's size."""

import numpy as np
import pytest
from conftest import EXAMPLES

from relscene.analysis import analyze
from relscene.pictures import AZIM, ELEV, draw_scene, label_anchors, view_W
from relscene.relations.loader import load_scene
from relscene.relations.scene import Block, Scene


def test_the_view_vector_is_matplotlibs_camera_direction():
    # elevation 0, azimuth 0: the camera sits on +x; elevation 90: straight above
    np.testing.assert_allclose(view_W(0, 0), [1, 0, 0], atol=1e-12)
    np.testing.assert_allclose(view_W(90, 0), [0, 0, 1], atol=1e-12)
    np.testing.assert_allclose(view_W(0, 90), [0, 1, 0], atol=1e-12)


def test_a_block_behind_a_larger_one_gets_no_label_on_its_faces():
    v = view_W(ELEV, AZIM)
    # A: a 1 m cube at the origin. B: a 0.2 m cube 1 m behind it along the line of sight. From B's faces
    # (0.1 m from its centre) the ray towards the viewer passes A's centre region after ~1 m: B is hidden.
    A = Block("A", [1.0, 1.0, 1.0], np.eye(3), [0.0, 0.0, 0.0])
    B = Block("B", [0.2, 0.2, 0.2], np.eye(3), -1.0 * v)
    # C: beside A, out of its shadow (2 m along +y is off the line of sight), is seen
    C = Block("C", [0.2, 0.2, 0.2], np.eye(3), [0.0, 2.0, 0.0])
    anchors = label_anchors(Scene((A, B, C), None), v)
    assert anchors["B"] is None
    assert anchors["A"] is not None and anchors["C"] is not None
    # A's label sits on the face that looks most at the viewer: v = (0.47, -0.75, 0.47), so the -y face (y = -0.5)
    assert anchors["A"][1] == pytest.approx(-0.5, abs=0.01) and abs(anchors["A"][0]) < 1e-9


def test_every_block_of_a_stack_is_seen():
    a = analyze(load_scene(str(EXAMPLES / "stack.yaml")), jobs=1)
    assert all(q is not None for q in label_anchors(a.scene, view_W(ELEV, AZIM)).values())


def test_a_wall_and_a_plan_are_drawn_at_800_by_600(tmp_path):
    from PIL import Image

    from relscene.wall import wall_scene

    a = analyze(wall_scene(12, 0), jobs=1)
    for order in (None, [str(i) for i in range(11, -1, -1)]):
        out = tmp_path / "wall.png"
        draw_scene(a, str(out), order)
        assert Image.open(out).size == (800, 600)


@pytest.mark.parametrize("scene", ["counterweight", "wall", "container"])
def test_ticks_and_axis_labels_stay_in_the_picture(scene, tmp_path, monkeypatch):
    """The box is zoomed so that its ticks and axis labels lie inside the 800 x 600 picture and below the title
    (a fixed zoom cut the counterweight's y label and a tall wall's x ticks at the bottom edge)."""
    from relscene import pictures
    from relscene.container import container_scene
    from relscene.pictures import BOX_TOP
    from relscene.wall import wall_scene

    made = {"counterweight": lambda: load_scene(str(EXAMPLES / "counterweight.yaml")), "wall": lambda: wall_scene(40, 1)}
    made["container"] = lambda: container_scene(60, 0)
    a = analyze(made[scene](), jobs=1)
    x0, y0, x1, y1 = draw_scene(a, str(tmp_path / "p.png"))
    assert 0 <= x0 < x1 <= 1 and 0 <= y0 < y1 <= BOX_TOP
    if scene == "wall":  # the zoom of before, kept whatever the scene: the tall wall's x ticks below the bottom edge
        monkeypatch.setattr(pictures, "ZOOMS", (1.1,))
        assert draw_scene(a, str(tmp_path / "p.png"))[1] < 0


def test_a_picture_of_hundreds_of_blocks_says_it_has_no_labels(tmp_path):
    """Above LABEL_LIMIT movable blocks a picture draws no labels (at 300 cartons they hid the scene and one another)
    and says so; up to it, each block is labelled. Read back from the SVG with its text kept as text (matplotlib's
    svg.fonttype 'none')."""
    import matplotlib

    from relscene.container import container_scene
    from relscene.pictures import LABEL_LIMIT

    def texts(a):
        out = tmp_path / "c.svg"
        with matplotlib.rc_context({"svg.fonttype": "none"}):
            draw_scene(a, str(out))
        return out.read_text()

    big = analyze(container_scene(LABEL_LIMIT + 20, 0), jobs=1)
    svg = texts(big)
    assert f"no labels above {LABEL_LIMIT} blocks ({LABEL_LIMIT + 20} here)" in svg
    assert ">57<" not in svg and ">0<" not in svg  # no block's id as a label
    small = analyze(container_scene(20, 0), jobs=1)
    svg = texts(small)
    assert "no labels above" not in svg and all(f">{b}<" in svg for b in small.scene.movable_ids)

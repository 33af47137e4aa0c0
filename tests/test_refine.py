"""Camera poses closed onto their contacts (relations.refine, --refine-poses)."""

import json
from dataclasses import replace

import numpy as np
import pytest

from relscene.analysis import analyze
from relscene.cli import main
from relscene.relations.cpsn import contact_network
from relscene.relations.loader import load_scene
from relscene.relations.refine import CLOSE, LET_GO, STEPS, refine_poses

CUBE = """name: cube
mu_max: 0.5
tolerance: 0.005
uncertainty: {position: 0.002, angle_deg: 0.5}
blocks:
  - {id: C, size: [0.4, 0.4, 0.4], position: [0.1, -0.2, 0.201]}
"""


def _cube(tmp_path, text=CUBE):
    path = tmp_path / "cube.yaml"
    path.write_text(text)
    return path


def _hand_height(g: float, sd: float = 0.002) -> float:
    """The cube's height above resting after STEPS Gauss-Newton steps, by hand: four corners each open by g, each
    row pulled with w / CLOSE, w = 1 / (1 + (g / LET_GO)^2); by symmetry only the height moves, and each step solves
    (4 s^2 + 1 / sd^2) dz = -4 s^2 g - y / sd^2 for the motion so far y (the prior is on the whole motion)."""
    y = 0.0  # downward motion so far
    for _ in range(STEPS):
        gap = g - y
        s = (1.0 / (1.0 + (gap / LET_GO) ** 2)) / CLOSE
        dz = (-4 * s * s * gap + y / sd**2) / (4 * s * s + 1 / sd**2)  # upward step
        y -= dz
    return g - y


def test_a_cube_seen_a_millimetre_high_is_set_down_on_the_ground(tmp_path):
    scene = load_scene(_cube(tmp_path))
    moved = refine_poses(scene, contact_network(scene))
    cube = moved.blocks[0]
    want = _hand_height(0.001)
    assert 0 < want < 2e-5  # from 1 mm to some micrometres: the corners nearly closed, the prior holds the rest
    assert cube.p_WB[2] == pytest.approx(0.2 + want, abs=1e-9)
    assert np.allclose(cube.p_WB[:2], [0.1, -0.2], atol=1e-12) and np.allclose(cube.R_WB, np.eye(3), atol=1e-12)


def test_exact_blocks_and_exact_scenes_do_not_move(tmp_path):
    exact = load_scene(_cube(tmp_path, CUBE.replace("[0.1, -0.2, 0.201]}", "[0.1, -0.2, 0.201], uncertainty: {position: 0}}")))
    assert exact.uncertainty_of("C").exact
    assert np.array_equal(refine_poses(exact, contact_network(exact)).blocks[0].p_WB, exact.blocks[0].p_WB)
    # a scene without uncertainty: --refine-poses changes nothing (the same document, no refine_poses key)
    plain = _cube(tmp_path, CUBE.replace("uncertainty: {position: 0.002, angle_deg: 0.5}\n", ""))
    with_option = analyze(load_scene(plain), refine_poses=0.001)
    assert with_option.refine_poses is None and with_option.scene.blocks[0].p_WB[2] == 0.201


def test_analyze_refines_then_takes_contacts_within_the_new_tolerance(tmp_path, capsys):
    path = _cube(tmp_path)
    assert main(["analyze", str(path), "--json", "--refine-poses", "0.001", "--samples", "4", "--jobs", "1"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["refine_poses"] == 0.001 and doc["tolerance"] == 0.001 and doc["settings"]["refine_poses"] == 0.001
    z = next(b for b in doc["refined_poses"] if b["id"] == "C")["position"][2]
    assert z == pytest.approx(0.2 + _hand_height(0.001), abs=1e-9)  # the refined pose is what the document holds
    # the same bytes again, and from two processes
    assert main(["analyze", str(path), "--json", "--refine-poses", "0.001", "--samples", "4", "--jobs", "2"]) == 0
    again = json.loads(capsys.readouterr().out)
    assert {k: v for k, v in again.items() if k != "timing"} == {k: v for k, v in doc.items() if k != "timing"}


@pytest.mark.parametrize("value", ["0", "-0.001", "0.2", "four", "nan"])
def test_bad_refine_poses_values_exit_2(tmp_path, capsys, value):
    with pytest.raises(SystemExit) as info:
        main(["analyze", str(_cube(tmp_path)), f"--refine-poses={value}"])
    assert info.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--refine-poses" in err[0] and "contact tolerance in metres" in err[0]


def test_a_tolerance_the_refined_poses_do_not_meet_is_a_scene_error(tmp_path, capsys):
    """Refined, the cube's corners are still some micrometres open (above): a tolerance below that leaves it touching
    nothing, which is refused in one line (exit 2), as a scene whose block floats."""
    assert main(["analyze", str(_cube(tmp_path)), "--refine-poses", "1e-7"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "touches nothing" in err[0] and err[0].endswith("once the poses are refined (refine_poses 1e-07 m)")


def test_a_sample_that_is_no_static_configuration_once_refined_says_nothing():
    """A sample whose refined poses fail the contact check (problems None) balances no block: every pair of the
    scene is left out of its share, so two samples that say SUPP and one that failed give p = 1."""
    from relscene.analysis import _outcome_of
    from relscene.relations.scene import Block, Scene
    from relscene.sampling import supp_probability
    from relscene.solvers.supp import Decision, SuppResult

    scene = Scene((Block("Z", np.eye(3), np.zeros(3), np.ones(3) * 0.1), Block("X", np.eye(3), np.ones(3), np.ones(3) * 0.1)))
    observed = SuppResult((("Z", "X"),), (), (Decision("Z", "X", True, "cone", "certificate", ""),), 0)
    supp = ((("Z", "X"),), (("Z", "X"),), 0, ((), ()))
    failed = _outcome_of(None, None, 3, scene)
    prob, cost = supp_probability(observed, [supp, failed, supp], 3)
    assert prob == (("Z", "X", 1.0),) and cost["undecided"] == 1 and cost["redraws"] == 3


def test_a_batch_and_a_session_take_refine_poses_as_analyze_does(tmp_path, capsys):
    from relscene.session import Session

    path = _cube(tmp_path)
    (tmp_path / "batch.yaml").write_text("scenes: [cube.yaml]\nsamples: 4\nrefine_poses: 0.001\n")
    assert main(["batch", str(tmp_path / "batch.yaml"), "-o", str(tmp_path / "out"), "--jobs", "1"]) == 0
    relations = json.loads((tmp_path / "out" / "cube" / "relations.json").read_text())
    assert relations["refine_poses"] == 0.001 and relations["tolerance"] == 0.001
    (tmp_path / "bad.yaml").write_text("scenes: [cube.yaml]\nrefine_poses: -1\n")
    assert main(["batch", str(tmp_path / "bad.yaml"), "-o", str(tmp_path / "out2")]) == 2
    assert "refine_poses" in capsys.readouterr().err and not (tmp_path / "out2").exists()
    a = analyze(load_scene(path), samples=4, refine_poses=0.001)
    s = Session(load_scene(path), samples=4, refine_poses=0.001).analysis()
    assert s.refine_poses == 0.001 and s.supp_probability == a.supp_probability
    assert np.array_equal(s.scene.blocks[0].p_WB, a.scene.blocks[0].p_WB)


def test_validate_says_it_judged_refined_poses(tmp_path, capsys):
    path = _cube(tmp_path)
    assert main(["validate", str(path), "--truth", str(path), "--refine-poses", "0.001", "--samples", "2", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["settings"]["refine_poses"] == 0.001


def _scene(tmp_path, blocks: str):
    return load_scene(_cube(tmp_path, CUBE.split("blocks:")[0] + "blocks:\n" + blocks))


def test_a_box_seen_above_a_static_box_comes_down_on_it_and_the_static_box_stays(tmp_path):
    """The free box is b of the contact here (n from the static box A up to B): o_new = o - n . v_b. Its four bottom
    corners are open by 1 mm, as the cube's on the ground, so it comes down by the same hand-derived height."""
    scene = _scene(
        tmp_path,
        "  - {id: A, size: [0.6, 0.6, 0.3], position: [0, 0, 0.15], static: true}\n"
        "  - {id: B, size: [0.4, 0.4, 0.2], position: [0.05, 0, 0.401]}\n",
    )
    (c,) = [c for c in contact_network(scene) if {c.a, c.b} == {"A", "B"}]
    assert (c.a, c.b) == ("A", "B") and c.n_W[2] > 0.99  # the free block on the b side
    moved = refine_poses(scene, contact_network(scene))
    a, b = moved.blocks
    assert np.array_equal(a.p_WB, scene.blocks[0].p_WB) and np.array_equal(a.R_WB, scene.blocks[0].R_WB)
    assert b.p_WB[2] == pytest.approx(0.4 + _hand_height(0.001), abs=1e-9)
    assert np.allclose(b.p_WB[:2], [0.05, 0], atol=1e-12) and np.allclose(b.R_WB, np.eye(3), atol=1e-12)


def test_a_box_beside_a_static_wall_moves_to_it_and_down_to_the_ground(tmp_path):
    """A side contact: the cube's face 1.5 mm from the wall's, its bottom 1 mm above the ground. The four points of
    each face are symmetric about the cube's centre, so no rotation couples in (sum of the arms' terms zero) and each
    direction closes as the cube's height does (_hand_height), the wall not moving."""
    scene = _scene(
        tmp_path,
        "  - {id: W, size: [0.1, 0.6, 0.6], position: [-0.2515, 0, 0.3], static: true}\n"
        "  - {id: C, size: [0.4, 0.4, 0.4], position: [0, 0, 0.201]}\n",
    )
    moved = refine_poses(scene, contact_network(scene))
    w, cube = moved.blocks
    assert np.array_equal(w.p_WB, scene.blocks[0].p_WB)
    assert cube.p_WB[0] == pytest.approx(-(0.0015 - _hand_height(0.0015)), abs=1e-9)  # towards the wall
    assert cube.p_WB[2] == pytest.approx(0.2 + _hand_height(0.001), abs=1e-9)
    assert cube.p_WB[1] == pytest.approx(0, abs=1e-12) and np.allclose(cube.R_WB, np.eye(3), atol=1e-9)


def test_a_box_tilted_on_a_static_box_is_turned_flat(tmp_path):
    """B tilted 0.3 deg about x on a static box, its lowest corners 0.8 mm above it. One Gauss-Newton step by hand, to
    first order: corner y = +-h has overlap o = -(c + y sin t - h cos t - top) and arm y cos t + h sin t; with
    s = w(o) / CLOSE the rows are s (1, arm) for (dz, dtheta_x) (v_z = dz + dtheta_x arm_y), solved with the prior
    diag(1 / sd^2). The torque's sign is what turns the box back, not further."""
    from relscene.relations.refine import CLOSE, LET_GO

    t, h, g = np.radians(0.3), 0.15, 0.0008
    cz = 0.3 + h * np.cos(t) + h * np.sin(t) + g
    scene = _scene(
        tmp_path,
        "  - {id: A, size: [0.6, 0.6, 0.3], position: [0, 0, 0.15], static: true}\n"
        f"  - {{id: B, size: [0.3, 0.3, 0.3], position: [0, 0, {float(cz)!r}], rpy: [{float(t)!r}, 0, 0]}}\n",
    )
    y = np.array([h, h, -h, -h])
    o = -(cz + y * np.sin(t) - h * np.cos(t) - 0.3)
    s = np.where(o >= 0, 1.0, 1.0 / (1.0 + (o / LET_GO) ** 2)) / CLOSE
    rows = np.stack([np.ones(4), y * np.cos(t) + h * np.sin(t)], axis=1) * s[:, None]
    dz, dtheta = np.linalg.solve(rows.T @ rows + np.diag([1 / 0.002**2, 1 / np.radians(0.5) ** 2]), rows.T @ (s * o))
    assert dtheta < 0 and dz < 0

    def tilt(block):
        return np.arctan2(block.R_WB[2, 1], block.R_WB[1, 1])

    one = refine_poses(scene, contact_network(scene), steps=1).blocks[1]
    assert tilt(one) == pytest.approx(t + dtheta, rel=1e-2) and one.p_WB[2] - cz == pytest.approx(dz, rel=1e-2)
    assert abs(tilt(refine_poses(scene, contact_network(scene)).blocks[1])) < abs(tilt(one)) < t / 5


@pytest.mark.parametrize("gap", [0.005, 0.007])
def test_a_wide_gap_is_pulled_less_only_at_first(tmp_path, gap):
    """The pull's weight is the current gap's, found again at each step: a box 5 mm (2.5 sd) from a wall, not touching
    it, is closed to it all the same, as the cube's height by hand (_hand_height: four symmetric points)."""
    scene = _scene(
        tmp_path,
        f"  - {{id: W, size: [0.1, 0.6, 0.6], position: [{-0.25 - gap!r}, 0, 0.3], static: true}}\n"
        "  - {id: C, size: [0.4, 0.4, 0.4], position: [0, 0, 0.2]}\n",
    )
    scene = replace(scene, tolerances=replace(scene.tolerances, distance=0.011))  # a camera's raised tolerance
    left = _hand_height(gap)
    assert left < 1e-4 if gap == 0.005 else 1e-3 < left < 2e-3  # 5 mm closed to 0.08 mm, 7 mm to 1.3 mm
    cube = refine_poses(scene, contact_network(scene)).blocks[1]
    assert cube.p_WB[0] == pytest.approx(-(gap - left), abs=1e-9)

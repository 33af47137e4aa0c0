"""Scene files: what loads, and every bad-input branch with its message."""

import math
import time

import numpy as np
import pytest

from relscene.relations.errors import SceneError
from relscene.relations.loader import dump_scene, load_scene, parse_yaml, scene_from_data

GOOD = """\
name: demo
mu_max: 0.4
tolerance: 0.001
compliance: 2.5e-06
ground: {z: 0.1}
blocks:
  - {id: 1, size: [0.4, 0.4, 0.4], position: [0, 0, 0.3], mass: 7.5}
  - {id: B, size: [0.2, 0.2, 0.2], position: [0, 0, 0.6], quat_wxyz: [2, 0, 0, 0], static: true}
  - {id: C, size: [0.2, 0.2, 0.2], position: [1, 0, 0.2], quat_xyzw: [0, 0, 0.7071068, 0.7071068]}
  - {id: D, size: [0.2, 0.2, 0.2], position: [2, 0, 0.2], rpy: [0, 0, 1.5707963]}
"""

BLOCK = "{id: A, size: [0.4, 0.4, 0.4], position: [0, 0, 0.2]}"


def test_good_scene_loads(write):
    sc = load_scene(write(GOOD))
    assert sc.name == "demo" and sc.mu_max == 0.4 and sc.tolerances.distance == 0.001 and sc.ground_z == 0.1
    assert sc.compliance == 2.5e-06
    assert [b.mass for b in sc.blocks] == [7.5, None, None, None]
    assert [b.id for b in sc.blocks] == ["1", "B", "C", "D"]
    assert sc.blocks[1].static and np.allclose(sc.blocks[1].R_WB, np.eye(3))  # normalised quaternion
    quarter_turn = np.array([[0, -1, 0], [1, 0, 0], [0, 0, 1]])
    assert np.allclose(sc.blocks[2].R_WB, quarter_turn, atol=1e-6)  # xyzw order
    assert np.allclose(sc.blocks[3].R_WB, quarter_turn, atol=1e-6)  # yaw
    assert sc.block("ground").static and sc.block("ground").p_WB[2] + 0.5 == pytest.approx(0.1)


def test_exponent_without_a_point_is_a_number(write):
    # YAML 1.1 (PyYAML) reads 2e-3 as the string '2e-3'; printf's %g and many tools write floats so
    text = "tolerance: 2e-3\ncompliance: 3e-6\nblocks:\n  - {id: A, size: [4e-1, 0.4, 0.4], position: [0, -1E-17, 2e-1]}\n"
    sc = load_scene(write(text))
    assert sc.tolerances.distance == 0.002 and sc.compliance == 3e-06
    assert sc.blocks[0].size[0] == 0.4 and sc.blocks[0].p_WB[1] == -1e-17 and sc.blocks[0].p_WB[2] == 0.2
    assert parse_yaml("a: 1e3\nb: '1e3'\nc: 12\nd: 1.5e+2\n", "t") == {"a": 1000.0, "b": "1e3", "c": 12, "d": 150.0}


def test_defaults_and_no_ground(write):
    sc = load_scene(write(f"ground: none\nblocks:\n  - {BLOCK}\n", "plain.yaml"))
    assert sc.name == "plain" and sc.mu_max == 0.5 and sc.tolerances.distance == 0.002 and sc.ground_z is None
    assert sc.compliance is None
    assert sc.ground_block() is None


def test_dump_round_trip(write):
    sc = load_scene(write(GOOD))
    again = load_scene(write(dump_scene(sc), "again.yaml"))
    assert again.compliance == sc.compliance
    assert [b.mass for b in again.blocks] == [b.mass for b in sc.blocks]
    for a, b in zip(sc.blocks, again.blocks, strict=True):
        assert a.id == b.id and a.static == b.static
        assert np.allclose(a.p_WB, b.p_WB) and np.allclose(a.size, b.size) and np.allclose(a.R_WB, b.R_WB, atol=1e-8)


UNCERTAIN = """\
uncertainty: {position: 0.002, angle_deg: 0.5}
blocks:
  - {id: A, size: [0.4, 0.4, 0.4], position: [0, 0, 0.2]}
  - {id: B, size: [0.4, 0.4, 0.4], position: [0, 0, 0.6], uncertainty: {position: 0.001}}
  - {id: W, size: [0.1, 2, 1], position: [1, 0, 0.5], static: true}
  - {id: V, size: [0.1, 2, 1], position: [-1, 0, 0.5], static: true, uncertainty: {angle_deg: 0.2}}
"""


def test_uncertainty_scene_level_and_per_block(write):
    sc = load_scene(write(UNCERTAIN))
    assert (sc.uncertainty.position, sc.uncertainty.angle_deg) == (0.002, 0.5)
    # A inherits the scene's; B's own overrides it (a missing angle_deg is 0); a static block is exact unless it says otherwise
    got = {b: (sc.uncertainty_of(b).position, sc.uncertainty_of(b).angle_deg) for b in ("A", "B", "W", "V")}
    assert got == {"A": (0.002, 0.5), "B": (0.001, 0.0), "W": (0.0, 0.0), "V": (0.0, 0.2)}
    assert sc.uncertain and not load_scene(write(GOOD, "exact.yaml")).uncertain


def test_uncertainty_round_trip(write):
    sc = load_scene(write(UNCERTAIN))
    text = dump_scene(sc)
    again = load_scene(write(text, "again.yaml"))
    assert again.uncertainty == sc.uncertainty
    assert [b.uncertainty for b in again.blocks] == [b.uncertainty for b in sc.blocks]
    assert "uncertainty" not in dump_scene(load_scene(write(GOOD, "exact.yaml")))


def blocks(*lines):
    return "blocks:\n" + "".join(f"  - {x}\n" for x in lines)


BAD = [
    ("", r": empty file: expected a mapping with a 'blocks' list"),
    ("blocks: [\n", r": line \d+, column \d+: invalid YAML"),
    ("- 1\n- 2\n", r": top level: expected a mapping"),
    ("name: x\n", r": blocks: missing: expected a list of blocks"),
    ("blocks: []\n", r": blocks: expected a non-empty list of blocks"),
    ("blokcs: []\n", r": blokcs: unknown key \(did you mean 'blocks'\?\)"),
    (blocks("{id: A, sise: [1, 1, 1], position: [0, 0, 0.5]}"), r": blocks\[0\]\.sise: unknown key \(did you mean 'size'\?\)"),
    (blocks("3"), r": blocks\[0\]: expected a mapping, got 3"),
    (blocks("{size: [1, 1, 1], position: [0, 0, 0.5]}"), r": blocks\[0\]\.id: missing"),
    (blocks("{id: A, position: [0, 0, 0.5]}"), r": blocks\[0\]\.size: missing"),
    (blocks("{id: true, size: [1, 1, 1], position: [0, 0, 0.5]}"), r": blocks\[0\]\.id: expected a non-empty string or an integer"),
    (blocks("{id: ground, size: [1, 1, 1], position: [0, 0, 0.5]}"), r": blocks\[0\]\.id: 'ground' is reserved"),
    (
        blocks(BLOCK, "{id: B, size: [0.1, -0.2], position: [0, 0, 0.5]}"),
        r"blocks\[1\]\.size: expected 3 positive numbers, got \[0\.1, -0\.2\]",
    ),
    (blocks("{id: A, size: [1, 1, 0], position: [0, 0, 0.5]}"), r"blocks\[0\]\.size: expected 3 positive numbers"),
    (blocks("{id: A, size: big, position: [0, 0, 0.5]}"), r"blocks\[0\]\.size: expected 3 positive numbers, got 'big'"),
    (blocks("{id: A, size: [1, 1, 1], position: [0, a, 0.5]}"), r"blocks\[0\]\.position: expected 3 numbers"),
    (blocks("{id: A, size: [1, 1, 1], position: [0, .nan, 0.5]}"), r"blocks\[0\]\.position: expected 3 numbers, got \[0, nan, 0\.5\]"),
    (blocks("{id: A, size: [1, .inf, 1], position: [0, 0, 0.5]}"), r"blocks\[0\]\.size: expected 3 positive numbers"),
    (
        blocks("{id: A, size: [1, 1, 1], position: [0, 0, 0.5], quat_wxyz: [0, 0, 0, 0]}"),
        r"blocks\[0\]\.quat_wxyz: expected a non-zero quaternion",
    ),
    (blocks("{id: A, size: [1, 1, 1], position: [0, 0, 0.5], quat_xyzw: [0, 0, 1]}"), r"blocks\[0\]\.quat_xyzw: expected 4 numbers"),
    (
        blocks("{id: A, size: [1, 1, 1], position: [0, 0, 0.5], rpy: [0, 0, 0], quat_wxyz: [1, 0, 0, 0]}"),
        r"blocks\[0\]\.rpy: give one orientation key at most, got quat_wxyz and rpy",
    ),
    (blocks("{id: A, size: [1, 1, 1], position: [0, 0, 0.5], static: yes please}"), r"blocks\[0\]\.static: expected true or false"),
    (
        blocks("{id: 1, size: [1, 1, 1], position: [0, 0, 0.5]}", "{id: '1', size: [1, 1, 1], position: [0, 0, 1.5]}"),
        r"blocks\[1\]\.id: duplicate id '1' \(also blocks\[0\]\)",
    ),
    ("mu_max: -1\n" + blocks(BLOCK), r": mu_max: expected a positive number, got -1"),
    ("mu_max: .nan\n" + blocks(BLOCK), r": mu_max: expected a finite number"),
    ("tolerance: -0.1\n" + blocks(BLOCK), r": tolerance: expected a number >= 0"),
    ("compliance: 0\n" + blocks(BLOCK), r": compliance: expected a positive number, got 0"),
    (blocks("{id: A, size: [0.4, 0.4, 0.4], position: [0, 0, 0.2], mass: -2}"), r": blocks\[0\]\.mass: expected a positive number, got -2"),
    ("ground: {z: low}\n" + blocks(BLOCK), r": ground\.z: expected a number, got 'low'"),
    ("uncertainty: 0.002\n" + blocks(BLOCK), r": uncertainty: expected a mapping, got 0\.002"),
    ("uncertainty: {}\n" + blocks(BLOCK), r": uncertainty: expected position \(m\) and/or angle_deg \(deg\)"),
    ("uncertainty: {positon: 0.002}\n" + blocks(BLOCK), r": uncertainty\.positon: unknown key \(did you mean 'position'\?\)"),
    ("uncertainty: {angle: 0.5}\n" + blocks(BLOCK), r": uncertainty\.angle: unknown key \(did you mean 'angle_deg'\?\)"),
    ("uncertainty: {position: -0.001}\n" + blocks(BLOCK), r": uncertainty\.position: expected a number >= 0, got -0\.001"),
    ("uncertainty: {position: .nan}\n" + blocks(BLOCK), r": uncertainty\.position: expected a finite number"),
    ("uncertainty: {angle_deg: half}\n" + blocks(BLOCK), r": uncertainty\.angle_deg: expected a number, got 'half'"),
    (
        "uncertainty: {position: 2}\n" + blocks(BLOCK),
        r": uncertainty\.position: expected a standard deviation in metres up to 0\.05, got 2",
    ),
    ("uncertainty: {angle_deg: 30}\n" + blocks(BLOCK), r": uncertainty\.angle_deg: expected a standard deviation in degrees up to 10"),
    (
        blocks("{id: A, size: [0.4, 0.4, 0.4], position: [0, 0, 0.2], uncertainty: {position: true}}"),
        r": blocks\[0\]\.uncertainty\.position: expected a number, got True",
    ),
    ("ground: {height: 0}\n" + blocks(BLOCK), r": ground\.height: unknown key"),
    ("!!python/object/apply:os.system ['echo hacked']\n", r": line \d+, column \d+: invalid YAML"),
    ("blocks: !!python/name:os.system\n", r"invalid YAML"),
    ("a: &x [1]\nblocks: *x\n", r"aliases \(\*name\) are not allowed"),
    # a key given twice: YAML keeps the last silently (the block would stand at x = 5, not 0)
    (
        blocks("{id: A, size: [0.4, 0.4, 0.4], position: [0, 0, 0.2], position: [5, 0, 0.2]}"),
        r": blocks\[0\]\.position: duplicate key \(line 2, column 59\)",
    ),
    ("mu_max: 0.5\nmu_max: 0.2\n" + blocks(BLOCK), r": mu_max: duplicate key \(line 2, column 1\)"),
    ("ground: {z: 0, z: 1}\n" + blocks(BLOCK), r": ground\.z: duplicate key \(line 1, column 16\)"),
    (
        blocks(BLOCK, "{id: B, size: [0.4, 0.4, 0.4], position: [0, 0, 0.59]}"),
        r": blocks\[0\], blocks\[1\]: blocks 'A' and 'B' interpenetrate by 10\.0 mm \(tolerance 2\.0 mm\)",
    ),
    (blocks(BLOCK, "{id: F, size: [0.4, 0.4, 0.4], position: [0, 0, 2]}"), r": blocks\[1\]: block 'F' touches nothing"),
    (
        blocks(BLOCK, "{id: F, size: [0.4, 0.4, 0.4], position: [2, 0, 0.8]}", "{id: G, size: [0.4, 0.4, 0.4], position: [2, 0, 1.2]}"),
        r": blocks\[1\]: blocks 'F', 'G' touch only each other, nothing static: movable blocks in the air cannot be static",
    ),
    ("name: [a, b]\n" + blocks(BLOCK), r": name: expected a string, got \['a', 'b'\]"),
    ("open_side: front\n" + blocks(BLOCK), r": open_side: expected one of \+x, -x, \+y, -y, got 'front'"),
    ("access: [side]\n" + blocks(BLOCK), r": access: expected a non-empty list of distinct corridors from door, top, got \['side'\]"),
    ("access: [door]\n" + blocks(BLOCK), r": access: the door corridor needs the scene's open_side"),
    # units (relations/units.py): millimetres and degrees by mistake
    (
        blocks("{id: A, size: [400, 400, 400], position: [0, 0, 0.2]}"),
        r": blocks\[0\]\.size: expected magnitudes up to 20 \(lengths are in metres",
    ),
    (
        blocks("{id: A, size: [0.4, 0.4, 0.4], position: [0, 0, 1200]}"),
        r": blocks\[0\]\.position: expected magnitudes up to 1000 \(lengths are in metres",
    ),
    (blocks("{id: A, size: [0.4, 0.4, 0.4], position: [0, 0, 0.2], rpy: [0, 45, 0]}"), r": blocks\[0\]\.rpy: .*angles are in radians"),
    ("ground: {z: -5000}\n" + blocks(BLOCK), r": ground\.z: expected magnitudes up to 1000 \(lengths are in metres"),
    # 2 mm written as 2: read as metres, every face would look inside its neighbour (it said "touches nothing")
    ("tolerance: 2\n" + blocks(BLOCK), r": tolerance: expected magnitudes up to 0\.05 \(lengths are in metres"),
]


def test_unit_bounds_are_inclusive_and_a_container_loads(write):
    """The bounds of relations.units: 12.2 m (a 40 ft container's length) and a full turn load; just beyond does not."""
    import math as m

    from relscene.relations.units import MAX_ANGLE_RAD, MAX_POSITION_M, MAX_SIZE_M

    assert MAX_SIZE_M >= 12.2 and MAX_ANGLE_RAD == 2 * m.pi
    ok = blocks(f"{{id: A, size: [{MAX_SIZE_M}, 2.35, 0.2], position: [0, 0, 0.1], rpy: [0, 0, {MAX_ANGLE_RAD!r}]}}")
    assert load_scene(write(ok)).blocks[0].size[0] == MAX_SIZE_M
    over = blocks(f"{{id: A, size: [{MAX_SIZE_M * (1 + 1e-9)!r}, 2.35, 0.2], position: [0, 0, 0.1]}}")
    with pytest.raises(SceneError, match="size"):
        load_scene(write(over))
    far = blocks(f"{{id: A, size: [1, 1, 1], position: [{-MAX_POSITION_M * (1 + 1e-9)!r}, 0, 0.5]}}")
    with pytest.raises(SceneError, match="position"):
        load_scene(write(far))


def load_checked(path):
    """Load and run the contact checks that need geometry (interpenetration, support)."""
    from relscene.relations.cpsn import contact_network

    sc = load_scene(path)
    contact_network(sc)
    return sc


@pytest.mark.parametrize("text,message", BAD, ids=[m[:40] for _, m in BAD])
def test_bad_scene_raises_scene_error_naming_file_and_key(write, text, message):
    path = write(text)
    with pytest.raises(SceneError, match=message) as info:
        load_checked(path)
    assert str(info.value).startswith(path + ": ")
    assert "\n" not in str(info.value)


def test_missing_file_and_directory(tmp_path):
    with pytest.raises(SceneError, match=r"nope\.yaml: no such file"):
        load_scene(str(tmp_path / "nope.yaml"))
    with pytest.raises(SceneError, match=r"is a directory"):
        load_scene(str(tmp_path))


def test_binary_file(tmp_path):
    p = tmp_path / "bin.yaml"
    p.write_bytes(b"\xff\xfe\x00blocks")
    with pytest.raises(SceneError, match=r"not a UTF-8 text file"):
        load_scene(str(p))


def test_alias_bomb_is_refused_fast(write):
    lines = ["a: &a [x, x, x, x, x, x, x, x, x, x]"]
    lines += [f"{chr(98 + i)}: &{chr(98 + i)} [{', '.join(['*' + chr(97 + i)] * 10)}]" for i in range(8)]
    text = "\n".join(lines) + "\nblocks: *i\n"
    assert len(text) < 600
    t0 = time.perf_counter()
    with pytest.raises(SceneError, match="aliases"):
        load_scene(write(text))
    assert time.perf_counter() - t0 < 1.0  # a refusal, not an expansion: far below any real limit


def test_scene_from_data_without_a_file():
    sc = scene_from_data({"blocks": [{"id": 7, "size": [1, 1, 1], "position": [0, 0, 0.5]}]}, "inline")
    assert sc.blocks[0].id == "7" and not math.isnan(sc.blocks[0].p_WB[2])
    with pytest.raises(SceneError, match=r"^inline: blocks\[0\]\.size"):
        scene_from_data({"blocks": [{"id": 7, "size": [1, 1], "position": [0, 0, 0.5]}]}, "inline")
    assert parse_yaml("x: 1", "t") == {"x": 1}

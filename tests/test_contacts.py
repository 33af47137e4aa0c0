"""Contacts and ACT on hand-computed scenes (exact, then jittered within the tolerance)."""

import math

import numpy as np
import pytest
from conftest import box, scene
from hypothesis import given, settings
from hypothesis import strategies as st

from relscene.relations.act import act_relations
from relscene.relations.contacts import ContactType, contact
from relscene.relations.cpsn import contact_network
from relscene.relations.errors import SceneError
from relscene.relations.rotation import rpy_to_matrix, skew

FACE, EDGE, VERTEX, CROSS = (ContactType.FACE_ON_FACE, ContactType.EDGE_ON_FACE, ContactType.VERTEX_ON_FACE, ContactType.EDGE_CROSS_EDGE)
H2 = 0.2 * math.sqrt(2)


def by_pair(sc):
    return {(c.a, c.b): c for c in contact_network(sc, require_support=False)}


def same_points(P, Q, tol=1e-6):
    """Point sets equal up to order (each point of P within tol of one of Q and back)."""
    P, Q = np.asarray(P, float), np.asarray(Q, float)
    d = np.linalg.norm(P[:, None] - Q[None], axis=2)
    return len(P) == len(Q) and d.min(axis=1).max() <= tol and d.min(axis=0).max() <= tol


def stack():
    return scene(box("A", [0.4] * 3, [0, 0, 0.2]), box("B", [0.4] * 3, [0, 0, 0.6]))


def offset_stack():
    return scene(box("A", [0.4] * 3, [0, 0, 0.2]), box("B", [0.4] * 3, [0.1, 0, 0.6]))


def octagon():
    return scene(box("A", [0.4] * 3, [0, 0, 0.2]), box("B", [0.4] * 3, [0, 0, 0.6], rpy_to_matrix([0, 0, math.pi / 4])))


def side_by_side():
    return scene(box("A", [0.4] * 3, [0, 0, 0.2]), box("B", [0.4, 0.4, 0.3], [0.4, 0.1, 0.15]))


def leaning_slab(theta=math.radians(30)):
    R = rpy_to_matrix([0, -theta, 0])
    x0 = 0.8 - 0.8 * math.cos(theta)
    return scene(box("C", [0.4] * 3, [1.0, 0, 0.2]), box("S", [1.0, 0.4, 0.05], np.array([x0, 0, 0]) + R @ [0.5, 0, 0.025], R))


def tilted_on_edge():
    R = rpy_to_matrix([0, math.radians(30), 0])
    return scene(box("A", [0.4] * 3, [0, 0, 0.2]), box("B", [0.2] * 3, np.array([0.2, 0, 0.4]) + R @ [0, 0, 0.1], R))


def crossed_edges():
    return scene(
        box("A", [0.4] * 3, [0, 0, H2], rpy_to_matrix([math.pi / 4, 0, 0])),
        box("B", [0.4] * 3, [0, 0, 3 * H2], rpy_to_matrix([0, math.pi / 4, 0])),
    )


def corner_down():
    """A cube standing on one corner on the ground (body diagonal vertical)."""
    d = np.array([1.0, 1.0, 1.0]) / math.sqrt(3)
    axis = np.cross(-d, [0, 0, -1.0])
    angle = math.acos(float(-d @ np.array([0, 0, -1.0])))
    axis /= np.linalg.norm(axis)
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    R = np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K
    return scene(box("A", [0.4] * 3, R @ [0.2, 0.2, 0.2], R))


SQUARE_TOP = [[0.2, 0.2, 0.4], [-0.2, 0.2, 0.4], [-0.2, -0.2, 0.4], [0.2, -0.2, 0.4]]
GROUND_SQUARE = [[0.2, 0.2, 0], [-0.2, 0.2, 0], [-0.2, -0.2, 0], [0.2, -0.2, 0]]

# scene, {pair: (type, points, normal from a to b)}, ACT set
CASES = {
    "stack": (
        stack,
        {("A", "B"): (FACE, SQUARE_TOP, [0, 0, 1]), ("A", "ground"): (FACE, GROUND_SQUARE, [0, 0, -1])},
        {("B", "A"), ("A", "ground")},
    ),
    "offset-stack": (
        offset_stack,
        {("A", "B"): (FACE, [[0.2, 0.2, 0.4], [-0.1, 0.2, 0.4], [-0.1, -0.2, 0.4], [0.2, -0.2, 0.4]], [0, 0, 1])},
        {("B", "A"), ("A", "ground")},
    ),
    "octagon": (
        octagon,
        {
            ("A", "B"): (
                FACE,
                [[0.2 * c, 0.2 * s, 0.4] for c, s in [(1, a), (a, 1), (-a, 1), (-1, a), (-1, -a), (-a, -1), (a, -1), (1, -a)]]
                if (a := math.sqrt(2) - 1)
                else None,
                [0, 0, 1],
            )
        },
        {("B", "A"), ("A", "ground")},
    ),
    "side-by-side": (
        side_by_side,
        {("A", "B"): (FACE, [[0.2, -0.1, 0], [0.2, 0.2, 0], [0.2, 0.2, 0.3], [0.2, -0.1, 0.3]], [1, 0, 0])},
        {("A", "ground"), ("B", "ground")},
    ),
    "leaning-slab": (
        leaning_slab,
        {
            ("C", "S"): (EDGE, [[0.8, -0.2, 0.4], [0.8, 0.2, 0.4]], [-0.5, 0, math.sqrt(3) / 2]),
            ("S", "ground"): (EDGE, [[0.8 - 0.8 * math.cos(math.radians(30)), y, 0] for y in (-0.2, 0.2)], [0, 0, -1]),
        },
        {("S", "C"), ("S", "ground"), ("C", "ground")},
    ),
    "tilted-on-edge": (
        tilted_on_edge,
        {("A", "B"): (EDGE, [[0.2, -0.1, 0.4], [0.2, 0.1, 0.4]], [0.5, 0, math.sqrt(3) / 2])},
        {("B", "A"), ("A", "ground")},
    ),
    "crossed-edges": (
        crossed_edges,
        {("A", "B"): (CROSS, [[0, 0, 2 * H2]], [0, 0, 1]), ("A", "ground"): (EDGE, [[-0.2, 0, 0], [0.2, 0, 0]], [0, 0, -1])},
        {("B", "A"), ("A", "ground")},
    ),
    "corner-down": (corner_down, {("A", "ground"): (VERTEX, [[0, 0, 0]], [0, 0, -1])}, {("A", "ground")}),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_hand_computed_contacts(name):
    make, expected, act = CASES[name]
    found = by_pair(make())
    for pair, (kind, points, normal) in expected.items():
        c = found[pair]
        assert c.type == kind, pair
        assert same_points(c.p_WC, points), (pair, c.p_WC)
        assert np.allclose(c.n_W, normal, atol=1e-9)
    assert set(act_relations(found.values())) == act


def test_octagon_vertices_are_in_order():
    c = by_pair(octagon())[("A", "B")]
    P = c.p_WC[:, :2]
    angles = np.unwrap(np.arctan2(P[:, 1], P[:, 0]))
    steps = np.diff(np.concatenate([angles, angles[:1] + 2 * np.pi]))
    assert len(P) == 8 and np.allclose(steps, np.pi / 4)


def jittered(sc, rng, amount):
    """The scene with each block moved by up to amount per axis and turned so no corner moves more."""
    blocks = []
    for b in sc.blocks:
        R = rpy_to_matrix(rng.uniform(-1, 1, 3) * amount / np.linalg.norm(b.half) / 2) @ b.R_WB
        blocks.append(box(b.id, b.size, b.p_WB + rng.uniform(-amount, amount, 3), R, b.static))
    return scene(*blocks, tol=sc.tolerances.distance)


@pytest.mark.parametrize("name", sorted(CASES))
@pytest.mark.parametrize("seed", range(5))
def test_jittered_poses_keep_types_and_act(name, seed):
    make, expected, act = CASES[name]
    exact = make()
    tol = exact.tolerances.distance
    noisy = jittered(exact, np.random.default_rng(seed), tol / 4)
    found = by_pair(noisy)
    for pair, (kind, points, _) in expected.items():
        c = found[pair]
        assert c.type == kind, pair
        if kind == FACE:  # a polygon's vertex count may change with tilt; its extent may not
            lo, hi = np.min(points, axis=0), np.max(points, axis=0)
            assert np.all(c.p_WC.min(axis=0) >= lo - 2 * tol) and np.all(c.p_WC.max(axis=0) <= hi + 2 * tol)
        else:
            assert same_points(c.p_WC, points, tol=2 * tol), (pair, c.p_WC)
    assert set(act_relations(found.values())) == act


@pytest.mark.parametrize("degrees", [0.3, 0.5, 0.9])
def test_faces_a_fraction_of_a_degree_off_parallel_are_face_on_face(degrees):
    R = rpy_to_matrix([math.radians(degrees), 0, 0])
    lowest = min((R @ np.array([0, y, -0.2]))[2] for y in (-0.2, 0.2))
    sc = scene(box("A", [0.4] * 3, [0, 0, 0.2]), box("B", [0.4] * 3, [0, 0, 0.4 - lowest], R))
    c = by_pair(sc)[("A", "B")]
    assert c.type == FACE and len(c.p_WC) == 4
    # the set lies on the mid-plane between the two faces: within the height the tilt spans
    assert np.abs(c.p_WC[:, 2] - 0.4).max() <= 0.4 * math.sin(math.radians(degrees)) / 2 + 1e-9
    assert set(act_relations([c])) == {("B", "A")}


def test_gap_within_tolerance_is_contact_and_beyond_is_not():
    near = scene(box("A", [0.4] * 3, [0, 0, 0.2]), box("B", [0.4] * 3, [0, 0, 0.6015]))
    far = scene(box("A", [0.4] * 3, [0, 0, 0.2]), box("B", [0.4] * 3, [0, 0, 0.603]))
    assert ("A", "B") in by_pair(near)
    assert ("A", "B") not in by_pair(far)
    assert contact(far.blocks[0], far.blocks[1], far.tolerances) is None


def test_vertex_on_vertex_is_ignored():
    sc = scene(box("A", [0.4] * 3, [0, 0, 0.2]), box("B", [0.4] * 3, [0.4, 0.4, 0.6]))
    assert ("A", "B") not in by_pair(sc)


def test_parallel_edges_touching_are_ignored():
    sc = scene(box("A", [0.4] * 3, [0, 0, 0.2]), box("B", [0.4] * 3, [0.4, 0, 0.6]))
    assert ("A", "B") not in by_pair(sc)


def test_interpenetration_names_both_blocks():
    sc = scene(box("A", [0.4] * 3, [0, 0, 0.2]), box("B", [0.4] * 3, [0, 0, 0.58]))
    with pytest.raises(SceneError, match=r"blocks\[0\], blocks\[1\].*'A' and 'B' interpenetrate by 20.0 mm"):
        contact_network(sc)


def test_block_in_the_air_is_named():
    sc = scene(box("A", [0.4] * 3, [0, 0, 0.2]), box("F", [0.4] * 3, [0, 0, 1.0]))
    with pytest.raises(SceneError, match=r"blocks\[1\]: block 'F' touches nothing"):
        contact_network(sc)


def test_a_group_in_the_air_is_named():
    """F and G (0.4 m cubes at x = 2, z 0.6-1.0 and 1.0-1.4) touch each other only: no chain of contacts to the ground
    or a static block, so they cannot be at rest, though each touches something. A stack with no ground is the same."""
    sc = scene(box("A", [0.4] * 3, [0, 0, 0.2]), box("F", [0.4] * 3, [2, 0, 0.8]), box("G", [0.4] * 3, [2, 0, 1.2]))
    with pytest.raises(SceneError, match=r"blocks\[1\]: blocks 'F', 'G' touch only each other, nothing static"):
        contact_network(sc)
    floating = scene(box("A", [0.4] * 3, [0, 0, 0.2]), box("B", [0.4] * 3, [0, 0, 0.6]), ground_z=None)
    with pytest.raises(SceneError, match=r"blocks\[0\]: blocks 'A', 'B' touch only each other"):
        contact_network(floating)
    # B rests on A, A on the static W, no ground: B reaches something static through A, so the scene is accepted
    held = scene(
        box("W", [0.4] * 3, [0, 0, 0.2], static=True), box("A", [0.4] * 3, [0, 0, 0.6]), box("B", [0.4] * 3, [0, 0, 1.0]), ground_z=None
    )
    assert {(c.a, c.b) for c in contact_network(held)} == {("A", "B"), ("A", "W")}


def test_no_ground():
    sc = scene(box("W", [0.4] * 3, [0, 0, 0.2], static=True), box("A", [0.4] * 3, [0, 0, 0.6]), ground_z=None)
    found = by_pair(sc)
    assert set(found) == {("A", "W")} and set(act_relations(found.values())) == {("A", "W")}


def relations_of(sc):
    cs = contact_network(sc, require_support=False)
    return {(c.a, c.b, c.type) for c in cs}, set(act_relations(cs, sc.tolerances)), cs


def moved(sc, yaw, t):
    """Scene under a rotation about z by yaw and a translation t (ground moves along)."""
    Rz = rpy_to_matrix([0, 0, yaw])
    blocks = [box(b.id, b.size, Rz @ b.p_WB + t, Rz @ b.R_WB, b.static) for b in sc.blocks]
    return scene(*blocks, ground_z=sc.ground_z + t[2], tol=sc.tolerances.distance)


@settings(max_examples=25, deadline=None)
@given(
    name=st.sampled_from(sorted(CASES)),
    yaw=st.floats(-math.pi, math.pi),
    t=st.tuples(st.floats(-5, 5), st.floats(-5, 5), st.floats(-1, 1)),
)
def test_relations_invariant_under_rigid_motion(name, yaw, t):
    sc = CASES[name][0]()
    base_pairs, base_act, base_cs = relations_of(sc)
    pairs, act, cs = relations_of(moved(sc, yaw, np.array(t)))
    assert pairs == base_pairs and act == base_act
    Rz = rpy_to_matrix([0, 0, yaw])
    for c0, c1 in zip(base_cs, cs, strict=True):
        assert same_points(c0.p_WC @ Rz.T + t, c1.p_WC, tol=1e-6)
        assert np.allclose(Rz @ c0.n_W, c1.n_W, atol=1e-6)


@settings(max_examples=25, deadline=None)
@given(name=st.sampled_from(sorted(CASES)), data=st.data())
def test_relations_invariant_under_block_order(name, data):
    sc = CASES[name][0]()
    order = data.draw(st.permutations(range(len(sc.blocks))))
    shuffled = scene(*[sc.blocks[i] for i in order], tol=sc.tolerances.distance)
    assert relations_of(shuffled)[:2] == relations_of(sc)[:2]


def test_overlap_at_each_contact_point_hand_computed():
    """B sinks 1 mm into A, tilted by t about y: its bottom face is x tan(t) deeper at x."""
    t = math.radians(0.5)
    R = rpy_to_matrix([0, t, 0])
    zc = 0.4 + 0.2 * math.cos(t) - 0.001
    sc = scene(box("A", [0.4] * 3, [0, 0, 0.2]), box("B", [0.4] * 3, [0, 0, zc], R), tol=0.004)
    c = by_pair(sc)[("A", "B")]
    assert c.type == FACE and len(c.p_WC) == 4
    # B's bottom face: points q with (q - p_B) . R e_z = -0.2; along the vertical line at (x, y) it is at
    # z = zc - 0.2 / cos(t) - x tan(t), so A (top at 0.4) overlaps it by 0.4 - z
    x = c.p_WC[:, 0]
    expected = 0.4 - (zc - 0.2 / math.cos(t) - x * math.tan(t))
    assert np.allclose(c.overlap, expected, atol=1e-12)
    # the deepest points are (within microns on the mid-plane) B's lowest corners
    assert c.overlap.max() == pytest.approx(0.4 - sc.blocks[1].vertices_W[:, 2].min(), abs=1e-7)
    assert np.array_equal(c.flipped().overlap, c.overlap)


@pytest.mark.parametrize("dz, depth", [(-0.002, 0.002), (0.0015, -0.0015)])
def test_overlap_of_a_vertex_and_of_a_gap(dz, depth):
    """A tilted cube with its lowest corner 2 mm into a fixed block, or 1.5 mm above it (a gap within tolerance)."""
    R = rpy_to_matrix([0.3, 0.4, 0.1])
    lowest = float((box("B", [0.4] * 3, [0, 0, 0], R).vertices_W[:, 2]).min())
    sc = scene(box("A", [1.0] * 3, [0, 0, -0.5], static=True), box("B", [0.4] * 3, [0, 0, -lowest + dz], R), ground_z=None, tol=0.004)
    c = by_pair(sc)[("A", "B")]
    assert c.type == VERTEX
    assert c.overlap == pytest.approx([depth], abs=1e-9)


_vec = st.tuples(*[st.floats(-10, 10)] * 3)


@given(r=st.lists(_vec, min_size=1, max_size=4), v=_vec)
def test_skew_is_the_cross_product_one_vector_or_many(r, v):
    r = np.array(r)
    assert np.allclose(skew(r) @ np.array(v), np.cross(r, v))
    assert np.array_equal(skew(r[0]), skew(r)[0]) and skew(r[0]).shape == (3, 3)

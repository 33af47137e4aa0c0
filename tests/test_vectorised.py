"""What branch speed4 computes at once or on integer ranks equals the per-item code it replaced."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from relscene.relations.act import act_of, act_relations
from relscene.relations.contacts import Contact, ContactType
from relscene.relations.scene import id_key
from relscene.relations.tolerances import Tolerances
from relscene.solvers.supp import Decision, _by_ids

# ids whose natural keys tie ("1", "01", "001" all give ((0, 1, ""),)), mix digits and letters, and repeat
IDS = st.sampled_from(["1", "01", "001", "2", "10", "9", "a", "a1", "a01", "a10", "b", "box2", "box10", "ground", "wall-left"])


@settings(max_examples=300, deadline=None)
@given(st.lists(st.tuples(IDS, IDS), max_size=60))
def test_decisions_by_ids_equal_the_id_key_sort(pairs):
    # detail numbers each decision: equal (supporter, target) keys must keep their input order (a stable sort)
    decisions = [Decision(z, x, None, "paper", "unknown", str(k)) for k, (z, x) in enumerate(pairs)]
    expected = sorted(decisions, key=lambda d: (id_key(d.supporter), id_key(d.target)))  # the sort _by_ids replaced
    assert [d.detail for d in _by_ids(decisions)] == [d.detail for d in expected]


def test_decisions_by_ids_by_hand():
    # natural order: "2" < "10" < "a"; "01" ties with "1" as a supporter, so their targets order them ("2" < "a")
    d = [
        Decision(z, x, None, "paper", "unknown", "") for z, x in [("a", "2"), ("10", "2"), ("2", "10"), ("1", "a"), ("01", "2"), ("2", "2")]
    ]
    got = [(e.supporter, e.target) for e in _by_ids(d)]
    assert got == [("01", "2"), ("1", "a"), ("2", "2"), ("2", "10"), ("10", "2"), ("a", "2")]


SIN_V = Tolerances().sin_vertical


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(IDS, IDS, st.one_of(st.floats(-1, 1), st.sampled_from([SIN_V, -SIN_V, 0.0, -0.0, 1.0, -1.0])))))
def test_act_relations_equal_act_of_each_contact(rows):
    # normals (sqrt(1 - z^2), 0, z): exactly at the vertical plane's bound, signed zeros, straight up and down
    contacts = [
        Contact(a, b, ContactType.FACE_ON_FACE, np.zeros((1, 3)), np.array([np.sqrt(1 - z * z), 0.0, z]), 0.0, np.zeros(1))
        for a, b, z in rows
    ]
    expected = tuple(r for r in (act_of(c) for c in contacts) if r is not None)  # the per-contact code it replaced
    assert act_relations(contacts) == expected
    assert act_relations(iter(contacts)) == expected  # any iterable, as before


def test_act_relations_by_hand():
    # A over B (normal from A to B points down): A acts on B; C beside D (horizontal normal): no ACT; E under F: F acts
    n = {"down": [0.0, 0.0, -1.0], "side": [1.0, 0.0, 0.0], "up": [0.0, 0.0, 1.0]}
    cs = [
        Contact(a, b, ContactType.FACE_ON_FACE, np.zeros((1, 3)), np.array(n[k]), 0.0, np.zeros(1))
        for a, b, k in [("A", "B", "down"), ("C", "D", "side"), ("E", "F", "up")]
    ]
    assert act_relations(cs) == (("A", "B"), ("F", "E"))


def test_target_problems_with_ids_of_equal_keys_equal_the_reference():
    # "01" and "1" (equal natural keys) stand side by side, touching, on "x", which stands on the ground: x's groups
    # are 01, 1 (a tie: the reference's stable sort keeps them in contact order) and the ground
    from relscene.relations.cpsn import contact_network
    from relscene.relations.scene import Block, Scene
    from relscene.solvers.problem import target_problems, target_problems_reference

    def box(i, x, z, size):
        return Block(i, np.array(size), np.eye(3), np.array([x, 0.0, z]))

    scene = Scene((box("x", 0.0, 0.1, [0.4, 0.2, 0.2]), box("1", 0.1, 0.3, [0.2, 0.2, 0.2]), box("01", -0.1, 0.3, [0.2, 0.2, 0.2])))
    contacts = contact_network(scene)
    act = act_relations(contacts, scene.tolerances)
    new, ref = target_problems(scene, contacts, act, "none"), target_problems_reference(scene, contacts, act, "none")
    assert [p.target for p in new] == [p.target for p in ref] == ["1", "01", "x"]  # sorted stably: "1" comes before "01" in the blocks
    assert [g.other for g in new[2].groups] == [g.other for g in ref[2].groups]
    assert sorted(g.other for g in new[2].groups) == ["01", "1", "ground"]
    for p, q in zip(new, ref, strict=True):
        for g, h in zip(p.groups, q.groups, strict=True):
            assert (g.other, g.kind, g.removable) == (h.other, h.kind, h.removable)
            assert g.r.tobytes() == h.r.tobytes() and g.n.tobytes() == h.n.tobytes() and g.preload.tobytes() == h.preload.tobytes()


def _clipped(seed: int, m: int):
    """m clipped pairs of random rectangles (turned, sized from 0.1 mm to 0.4 m, often barely overlapping), as the
    contact code clips them: ccw order, clip, clean."""
    from relscene.relations.polygon import ccw_order_batch, clean_batch, clip_batch

    rng = np.random.default_rng(seed)

    def rects():
        half = np.exp(rng.uniform(np.log(5e-5), np.log(0.2), (m, 1, 2)))
        th = rng.uniform(0, np.pi, m) * rng.integers(0, 2, m)  # half of them axis-aligned
        rot = np.stack([np.cos(th), -np.sin(th), np.sin(th), np.cos(th)], axis=1).reshape(m, 2, 2)
        sq = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], float)[None] * half
        return rng.uniform(-0.2, 0.2, (m, 1, 2)) + np.einsum("mij,mkj->mki", rot, sq)

    return clean_batch(*clip_batch(ccw_order_batch(rects()), ccw_order_batch(rects())), 1e-9)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1), st.sampled_from([1e-9, 1e-4, 2e-3, 0.05]))
def test_surely_wider_only_where_min_width_is_above_eps(seed, eps):
    from relscene.relations.polygon import min_width_batch, surely_wider_batch

    poly, count = _clipped(seed, 400)
    sure = surely_wider_batch(poly, count, eps)
    assert np.all(min_width_batch(poly, count)[sure] > eps)  # never a polygon the full test would call thin


def test_surely_wider_by_hand():
    from relscene.relations.polygon import surely_wider_batch

    # a 2 x 1 rectangle: its vertex mean is 0.5 from the long edges, so it is surely wider than 0.9 (2 r = 1), not
    # known for 1.0 (2 r = 1 is not above 1 + slack); a 1 mm strip and a segment (2 vertices) are never sure
    rect = np.array([[[0, 0], [2, 0], [2, 1], [0, 1]], [[0, 0], [2, 0], [2, 0.001], [0, 0.001]], [[0, 0], [1, 0], [0, 0], [0, 0]]], float)
    count = np.array([4, 4, 2])
    assert surely_wider_batch(rect, count, 0.9).tolist() == [True, False, False]
    assert surely_wider_batch(rect, count, 1.0).tolist() == [False, False, False]
    assert surely_wider_batch(rect, count, 0.0005).tolist() == [True, True, False]  # 2 r = 0.001 > 0.0005


def _clip_every_row(subject, clip):
    """clip_batch as it was before branch speed4: every polygon through every clip edge (the reference; its crossing
    rule as clip_batch's since 2026-12-16)."""
    from relscene.relations.polygon import MAX_VERTICES, _compact, _cross2, _next

    m, k, _ = subject.shape
    P = np.zeros((m, MAX_VERTICES, 2))
    P[:, :k] = subject
    count = np.full(m, k)
    for e in range(clip.shape[1]):
        a = clip[:, e][:, None, :]
        edge = clip[:, (e + 1) % clip.shape[1]][:, None, :] - a
        valid = np.arange(MAX_VERTICES)[None, :] < count[:, None]
        Q = _next(P, count)
        dp, dq = _cross2(edge, P - a), _cross2(edge, Q - a)
        keep = valid & (dp >= 0)
        crossing = valid & (((dp > 0) & (dq < 0)) | ((dp < 0) & (dq > 0)))  # ends strictly on either side
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(crossing, dp / np.where(crossing, dp - dq, 1.0), 0.0)
        X = P + t[..., None] * (Q - P)
        out = np.stack([P, X], axis=2).reshape(m, 2 * MAX_VERTICES, 2)
        mask = np.stack([keep, crossing], axis=2).reshape(m, 2 * MAX_VERTICES)
        P, count = _compact(out, mask, MAX_VERTICES)
    return P, count


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.booleans())
def test_clip_of_changed_rows_only_equals_clipping_every_row(seed, grid):
    from relscene.relations.polygon import ccw_order_batch, clip_batch

    rng = np.random.default_rng(seed)
    m = 300

    def polys(k):  # convex k-gons (points on an ellipse), on a 5 cm grid for shared edges and vertices when grid
        th = np.sort(rng.uniform(0, 2 * np.pi, (m, k)), axis=1)
        r = rng.uniform(0.01, 0.3, (m, 1, 2))
        P = rng.uniform(-0.2, 0.2, (m, 1, 2)) + r * np.stack([np.cos(th), np.sin(th)], axis=2)
        return ccw_order_batch(np.round(P * 20) / 20 if grid else P)

    subject, clip = polys(4), polys(int(rng.integers(3, 5)))
    if grid and clip.shape == subject.shape:
        clip[: m // 4] = subject[: m // 4]  # identical polygons: every vertex on the clip edges
    P, count = clip_batch(subject, clip)
    Q, ref_count = _clip_every_row(subject, clip)
    assert np.array_equal(count, ref_count)
    valid = np.arange(P.shape[1])[None, :] < count[:, None]
    assert np.array_equal(P[valid], Q[valid])  # the same vertices, bit for bit, in the same order


def _intersection_by_brute_force(S, C):
    """The vertices of the intersection of convex CCW polygons S and C (k, 2), (c, 2), found without clipping: every
    vertex of one inside the other and every crossing of two edges, then their convex hull (scipy), duplicates
    within 1e-9 merged. An independent computation for clip_batch."""
    from scipy.spatial import ConvexHull, QhullError

    def inside(p, poly):
        e = np.roll(poly, -1, axis=0) - poly
        return np.all(e[:, 0] * (p[1] - poly[:, 1]) - e[:, 1] * (p[0] - poly[:, 0]) >= -1e-12)

    pts = [p for p in S if inside(p, C)] + [p for p in C if inside(p, S)]
    for a, b in zip(S, np.roll(S, -1, axis=0), strict=True):
        for c, d in zip(C, np.roll(C, -1, axis=0), strict=True):
            r, q = b - a, d - c
            den = r[0] * q[1] - r[1] * q[0]
            if abs(den) < 1e-15:
                continue
            t = ((c - a)[0] * q[1] - (c - a)[1] * q[0]) / den
            u = ((c - a)[0] * r[1] - (c - a)[1] * r[0]) / den
            if -1e-12 <= t <= 1 + 1e-12 and -1e-12 <= u <= 1 + 1e-12:
                pts.append(a + t * r)
    merged = []
    for p in pts:
        if all(np.linalg.norm(p - m) > 1e-9 for m in merged):
            merged.append(p)
    if len(merged) < 3:
        return np.array(merged).reshape(-1, 2)
    try:
        hull = ConvexHull(np.array(merged))
    except QhullError:  # collinear: a segment or a point
        return np.array(merged)
    return np.array(merged)[hull.vertices]


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_clip_of_grid_aligned_polygons_is_their_intersection(seed):
    # quadrilaterals on a 5 cm grid share vertices and put vertices on each other's edges: Sutherland-Hodgman's
    # degenerate cases (seed 1747021 of the test above overflowed MAX_VERTICES before: an IndexError)
    from relscene.relations.polygon import ccw_order_batch, clean_batch, clip_batch

    rng = np.random.default_rng(seed)
    m = 60
    th = np.sort(rng.uniform(0, 2 * np.pi, (2 * m, 4)), axis=1)
    r = rng.uniform(0.05, 0.3, (2 * m, 1, 2))
    P = ccw_order_batch(np.round((rng.uniform(-0.2, 0.2, (2 * m, 1, 2)) + r * np.stack([np.cos(th), np.sin(th)], axis=2)) * 20) / 20)
    S, C = P[:m], P[m:]
    C[: m // 4] = S[: m // 4]
    out, count = clean_batch(*clip_batch(S, C), 1e-9)
    compared = 0
    for i in range(m):
        if not (_convex(S[i]) and _convex(C[i])):
            continue  # grid rounding can make a quadrilateral concave or degenerate: box faces are convex
        want = _intersection_by_brute_force(S[i], C[i])
        if len(want) < 3:
            continue  # a segment or point of contact: clip_batch's output there is not a polygon to compare
        got = out[i, : count[i]]
        assert sorted(map(tuple, np.round(got, 9))) == sorted(map(tuple, np.round(want, 9))), (i, S[i].tolist(), C[i].tolist())
        compared += 1
    assert compared >= 5  # of the 60 pairs; the identical ones are most of them


def _convex(P):
    """Whether CCW polygon P (k, 2) is strictly convex: every turn left."""
    e = np.roll(P, -1, axis=0) - P
    return bool(np.all(e[:, 0] * np.roll(e, -1, axis=0)[:, 1] - e[:, 1] * np.roll(e, -1, axis=0)[:, 0] > 1e-12))


def test_clip_of_the_seed_that_overflowed():
    test_clip_of_changed_rows_only_equals_clipping_every_row.hypothesis.inner_test(1747021, True)


def _clean_every_row(P, count, eps):
    """clean_batch as it was before branch speed4: every polygon compacted twice (the reference)."""
    from relscene.relations.polygon import _compact, _cross2, _next

    valid = np.arange(P.shape[1])[None, :] < count[:, None]
    close = np.linalg.norm(_next(P, count) - P, axis=2) <= eps
    P, count = _compact(P, valid & ~close, P.shape[1])
    valid = np.arange(P.shape[1])[None, :] < count[:, None]
    prev_idx = (np.arange(P.shape[1])[None, :] - 1) % np.maximum(count, 1)[:, None]
    prev = np.take_along_axis(P, prev_idx[..., None], axis=1)
    nxt = _next(P, count)
    span = nxt - prev
    off = np.abs(_cross2(span, P - prev))
    keep = valid & ((off > eps * np.maximum(np.linalg.norm(span, axis=2), eps)) | (count[:, None] < 3))
    return _compact(P, keep, P.shape[1])


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_clean_of_changed_rows_only_equals_cleaning_every_row(seed):
    from relscene.relations.polygon import clean_batch

    rng = np.random.default_rng(seed)
    m, K = 300, 8
    P = rng.uniform(-0.3, 0.3, (m, K, 2))
    count = rng.integers(0, K + 1, m)
    # near duplicates (within 1e-9 of the previous vertex) and vertices on the line between their neighbours
    dup = rng.random((m, K)) < 0.15
    P[:, 1:][dup[:, 1:]] = P[:, :-1][dup[:, 1:]] + rng.uniform(-4e-10, 4e-10, (int(dup[:, 1:].sum()), 2))
    mid = rng.random(m) < 0.3
    P[mid, 2] = (P[mid, 1] + P[mid, 3]) / 2
    before = P.copy()
    Q, c = clean_batch(P, count, 1e-9)
    R, ref_count = _clean_every_row(P, count, 1e-9)
    assert np.array_equal(P, before)  # the input is left as it was
    assert np.array_equal(c, ref_count)
    valid = np.arange(K)[None, :] < c[:, None]
    assert np.array_equal(Q[valid], R[valid])
    assert (c < count).any()  # some polygons did lose vertices


def test_contacts_in_batches_equal_one_batch(monkeypatch):
    import relscene.relations.contacts as contacts_module
    from relscene.relations.cpsn import contact_network
    from relscene.wall import wall_scene

    scene = wall_scene(60, 3, jitter=0.0004)  # some 300 pairs: batches of 7 cut it into about 45
    one = contact_network(scene)
    monkeypatch.setattr(contacts_module, "PAIR_CHUNK", 7)
    batched = contact_network(scene)
    assert len(one) == len(batched) > 200
    for c, d in zip(one, batched, strict=True):
        assert (c.a, c.b, c.type, c.gap) == (d.a, d.b, d.type, d.gap)
        assert c.p_WC.tobytes() == d.p_WC.tobytes() and c.n_W.tobytes() == d.n_W.tobytes() and c.overlap.tobytes() == d.overlap.tobytes()

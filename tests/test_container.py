"""Container loads and walls: stable by construction, checked by geometry of this file's own.

Every property is checked with 2-D geometry written here (yaw-only boxes: a
carton is a z-interval times a rotated rectangle), not with relscene's
contact code: a carton rests on the floor or on the tops of cartons whose top
is at its bottom height, its centroid lies inside the convex hull of those
contact regions (so it stands without friction: the paper model's
frictionless equilibrium exists exactly then), it stays inside the container,
and no two cartons overlap by more than the tolerance.
"""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from scipy.spatial import ConvexHull

from relscene.analysis import analyze
from relscene.container import CLEARANCE, HEIGHT, MAX_YAW, WIDTH, CartonSizes, container_scene, max_shift
from relscene.relations.loader import dump_scene, load_scene
from relscene.wall import wall_scene


def _footprints(blocks) -> np.ndarray:
    """(n, 4, 2) corners of each block's footprint, counter-clockwise; every block must be turned about z only."""
    out = []
    for b in blocks:
        R = b.R_WB
        assert abs(R[2, 2] - 1.0) < 1e-12, f"carton {b.id} is tilted"
        hx, hy = b.size[0] / 2, b.size[1] / 2
        local = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
        out.append(b.p_WB[:2] + local @ R[:2, :2].T)
    return np.array(out)


def _clip(subject: np.ndarray, clip: np.ndarray) -> np.ndarray:
    """Intersection of two convex CCW polygons (Sutherland-Hodgman), (k, 2), possibly empty."""
    P = list(subject)
    for i in range(len(clip)):
        a, b = clip[i], clip[(i + 1) % len(clip)]
        inside = lambda q, a=a, b=b: (b[0] - a[0]) * (q[1] - a[1]) - (b[1] - a[1]) * (q[0] - a[0]) >= -1e-12  # noqa: E731
        Q = []
        for j in range(len(P)):
            p, q = P[j], P[(j + 1) % len(P)]
            if inside(q):
                if not inside(p):
                    Q.append(_cut(p, q, a, b))
                Q.append(q)
            elif inside(p):
                Q.append(_cut(p, q, a, b))
        P = Q
        if not P:
            break
    return np.array(P).reshape(-1, 2)


def _cut(p, q, a, b):
    d, e = q - p, b - a
    t = ((a[0] - p[0]) * e[1] - (a[1] - p[1]) * e[0]) / (d[0] * e[1] - d[1] * e[0])
    return p + t * d


def _area(P: np.ndarray) -> float:
    x, y = P[:, 0], P[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def _inside_margin(point: np.ndarray, hull_points: np.ndarray) -> float:
    """Signed distance of point inside the convex hull of hull_points (negative: outside)."""
    hull = ConvexHull(hull_points)
    # hull.equations: rows (a, b, c) with a x + b y + c <= 0 inside and (a, b) unit
    return float(-(hull.equations[:, :2] @ point + hull.equations[:, 2]).max())


def support_margins(blocks, z_floor: float = 0.0, tol: float = 1e-9) -> dict[str, float]:
    """id -> how far each carton's centroid lies inside its support polygon (m); -inf if it rests on nothing."""
    F = _footprints(blocks)
    bottom = np.array([b.p_WB[2] - b.size[2] / 2 for b in blocks])
    top = np.array([b.p_WB[2] + b.size[2] / 2 for b in blocks])
    lo, hi = F.min(axis=1), F.max(axis=1)
    margins = {}
    for i, b in enumerate(blocks):
        if abs(bottom[i] - z_floor) <= tol:
            region = F[i]
        else:
            below = np.flatnonzero((np.abs(top - bottom[i]) <= tol) & np.all(lo < hi[i], axis=1) & np.all(hi > lo[i], axis=1))
            parts = [_clip(F[i], F[j]) for j in below]
            parts = [P for P in parts if len(P) >= 3 and _area(P) > 1e-10]
            if not parts:
                margins[b.id] = -np.inf
                continue
            region = np.vstack(parts)
        margins[b.id] = _inside_margin(b.p_WB[:2], region)
    return margins


def max_overlap(blocks) -> float:
    """Largest depth by which two cartons overlap (m); separating-axis test on z and the footprints' edge normals."""
    F = _footprints(blocks)
    z0 = np.array([b.p_WB[2] - b.size[2] / 2 for b in blocks])
    z1 = np.array([b.p_WB[2] + b.size[2] / 2 for b in blocks])
    lo, hi = F.min(axis=1), F.max(axis=1)
    worst = -np.inf
    for i in range(len(blocks)):
        near = np.flatnonzero((np.arange(len(blocks)) > i) & np.all(lo < hi[i], axis=1) & np.all(hi > lo[i], axis=1))
        for j in near:
            depth = min(z1[i], z1[j]) - max(z0[i], z0[j])
            for P in (F[i], F[j]):
                for k in range(2):
                    e = P[k + 1] - P[k]
                    n = np.array([-e[1], e[0]]) / np.linalg.norm(e)
                    a, c = F[i] @ n, F[j] @ n
                    depth = min(depth, min(a.max(), c.max()) - max(a.min(), c.min()))
            worst = max(worst, depth)
    return worst


def test_support_check_sees_an_overhang():
    """The geometry of this file, on hand-made stacks: a carton 0.1 m past the edge of the one below fails."""
    from relscene.relations.scene import Block

    eye = np.eye(3)
    base = Block("a", [1.0, 1.0, 0.5], eye, [0, 0, 0.25])
    on = Block("b", [1.0, 1.0, 0.5], eye, [0.4, 0, 0.75])  # centroid 0.1 m inside the edge x = 0.5
    off = Block("c", [1.0, 1.0, 0.5], eye, [0.6, 0, 0.75])  # centroid 0.1 m beyond it
    m = support_margins([base, on])
    assert m["a"] == pytest.approx(0.5) and m["b"] == pytest.approx(0.1)
    assert support_margins([base, off])["c"] == pytest.approx(-0.1)
    assert support_margins([base, Block("d", [1, 1, 0.5], eye, [0, 0, 0.8])])["d"] == -np.inf  # 5 cm in the air
    assert max_overlap([base, Block("e", [1, 1, 0.5], eye, [0.99, 0, 0.25])]) == pytest.approx(0.01)


def _cartons(scene):
    return [b for b in scene.blocks if not b.static]


@pytest.mark.parametrize(("n", "seed", "shift"), [(300, 0, 0.0), (300, 1, 0.01), (800, 2, 0.015)])
def test_container_is_stable_inside_and_apart(n, seed, shift):
    scene = container_scene(n, seed, shift=shift)
    cartons = _cartons(scene)
    assert len(cartons) == n and scene.open_side == "+x"
    assert sorted(b.id for b in scene.blocks if b.static) == ["ceiling", "wall-back", "wall-left", "wall-right"]
    margins = support_margins(cartons)
    # stable by construction: every carton's centroid stands at least a few centimetres inside its support
    assert min(margins.values()) > 0.02, min(margins.items(), key=lambda kv: kv[1])
    assert max_overlap(cartons) <= 1e-9  # slots never overlap: cartons touch at most
    V = np.vstack([b.vertices_W for b in cartons])
    assert V[:, 0].min() >= CLEARANCE - 1e-9 and V[:, 0].max() <= 12.03 - CLEARANCE + 1e-9
    assert np.abs(V[:, 1]).max() <= WIDTH / 2 - CLEARANCE + 1e-9
    assert V[:, 2].min() >= -1e-12 and V[:, 2].max() <= HEIGHT - CLEARANCE + 1e-9
    if shift:
        # moved by up to `shift` and a degree: yaws within 1 deg, and some near it
        yaws = np.array([abs(np.arctan2(b.R_WB[1, 0], b.R_WB[0, 0])) for b in cartons])
        assert yaws.max() <= MAX_YAW + 1e-12 and yaws.max() > 0.5 * MAX_YAW
    else:
        assert all(np.array_equal(b.R_WB, np.eye(3)) for b in cartons)


def test_container_is_deterministic_per_seed_and_round_trips(tmp_path):
    a, b, c = container_scene(200, 5, shift=0.01), container_scene(200, 5, shift=0.01), container_scene(200, 6, shift=0.01)
    assert dump_scene(a) == dump_scene(b) != dump_scene(c)
    path = tmp_path / "c.yaml"
    path.write_text(dump_scene(a))
    loaded = load_scene(path)  # the loader accepts it: no interpenetration, nothing in the air
    assert [x.id for x in loaded.blocks] == [x.id for x in a.blocks]
    assert np.allclose([x.p_WB for x in loaded.blocks], [x.p_WB for x in a.blocks], atol=1e-8)


def test_container_length_and_capacity():
    small, big = container_scene(100, 0), container_scene(1500, 0)
    # 100 cartons of at most 0.4 m in rows of at least 5 and tiers of at least 6 fill under 2 m: a 20-ft container
    assert small.block("wall-left").size[0] == pytest.approx(5.9)
    assert big.block("wall-left").size[0] == pytest.approx(12.03)
    with pytest.raises(ValueError, match="do not fit a 40-ft container"):
        container_scene(8000, 0)
    with pytest.raises(ValueError, match="shift"):
        container_scene(10, 0, shift=max_shift() * 1.01)
    tiny = container_scene(3000, 0, sizes=CartonSizes.uniform(0.1, 0.2))
    assert len(_cartons(tiny)) == 3000


def test_container_paper_model_has_no_inconsistent_block():
    """The paper's model finds every carton in equilibrium, even with a thousandth of the friction."""
    scene = container_scene(120, 4, shift=0.01)
    for mu in (None, 1e-3):
        a = analyze(scene, model="paper", mu_max=mu, jobs=1)
        assert a.supp.inconsistent == ()
        assert len(a.act) >= 120  # each carton acts on the floor or a carton below at least once


def test_wall_rows_span_the_width_so_no_carton_overhangs():
    """The wall used to stop a row up to half a carton short of the side wall, so a carton above could overhang."""
    for seed in (0, 1):
        cartons = list(wall_scene(5000 if seed == 0 else 800, seed).blocks)
        margins = support_margins(cartons)
        assert min(margins.values()) > 0.0, min(margins.items(), key=lambda kv: kv[1])


def test_generate_container_cli(tmp_path):
    out = tmp_path / "c.yaml"
    run = [sys.executable, "-m", "relscene.cli", "generate", "--kind", "container", "--blocks", "40", "--seed", "2"]
    done = subprocess.run([*run, "--shift", "0.01", "-o", str(out)], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert out.read_text() == dump_scene(container_scene(40, 2, shift=0.01))
    bad = subprocess.run([*run, "--shift", "0.5", "-o", str(tmp_path / "bad.yaml")], capture_output=True, text=True)
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "--shift" in bad.stderr
    assert not (tmp_path / "bad.yaml").exists()
    full = subprocess.run([*run[:-3], "9000", "--seed", "1"], capture_output=True, text=True)
    assert full.returncode == 2 and "--blocks" in full.stderr and full.stdout == ""

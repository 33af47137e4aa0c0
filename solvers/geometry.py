"""Exact geometric decisions of a target's equilibrium, before any solver (paper III-C).

Three rules decide most SUPP questions of a wall or container without an
equilibrium program; each carries its certificate, and where none applies
the solvers decide as before. All hold for the paper's program, its convex
relaxation and the cone model (solvers.conic), whose force sets per point are:

* Coulomb point (case (a) in the paper model and relaxation, every point in the
  cone model): n fn + t, fn >= 0, |t| <= mu fn; one friction direction per
  group in the paper's program.
* case (b), the paper model and relaxation: a vertical push (0, 0, -w), w >= 0.
* case (c), the paper model and relaxation: a horizontal push h fn, fn >= 0,
  h the plane normal made horizontal (solvers.problem.ray_direction).

Every force is a free variable bounded below by zero: a neighbour above may
push, never has to.

Rule 1, no upward push (SUPP). The largest upward component a unit of a
group's force can have is n_z + mu sqrt(1 - n_z^2) for a Coulomb group, 0
for the horizontal ray of case (c) and -1 for the vertical ray of case (b). If no group left
after the removal has a positive one, the vertical equation sum f_z = weight
has no solution: the row (0, 0, 1, 0, 0, 0) is a Farkas certificate
(y . f <= 0 for every admissible force, y . b = 1 > 0). No equilibrium.

Rule 2, centroid over the support (no SUPP). Let B be the groups left that are
Coulomb groups whose plane normal points up within the friction angle
(sqrt(1 - n_z^2) <= mu n_z). If the target's centroid projects vertically
strictly inside the convex hull of B's contact points, there are weights
l_i >= 0, sum l_i = 1, sum l_i p_i = c in the horizontal plane (barycentric
coordinates of c in a triangle of hull vertices). The vertical forces l_i e_z
at those points, and zero everywhere else, balance the weight (sum = e_z) and
its moment (sum l_i (p_i - c) x e_z = 0); each lies in its Coulomb cone (its
tangential part is l_i sin(theta) <= mu l_i cos(theta)) and the tangential
parts of one group share one direction (the group has one normal), so they
solve the paper's program, the relaxation and the cone model. The certificate
is that solution: its residual is checked, to MARGINAL_TOL (solvers.tolerances): a
stay by geometry is exact, never one only by the tolerance.

Rule 3, a lever (no SUPP). Where the centroid is not over the bearing
contacts left (a carton that straddled two, one of them removed), a push from
above can hold it, since the programs let a block above push down at will
(case (b)), and in the cone model a plane facing down within the friction
angle. With vertical forces only, equilibrium is three equations: (1, 0, 0)
in the cone of (1, b) over the bearing points b and (-1, -t) over the pressing
points t, horizontal coordinates about the centroid. By Caratheodory three
generators suffice, and the hull vertices of each set generate the same cone;
every triple is solved and the first with weights in [0, MAX_PUSH] is a
solution of all three programs (vertical forces in the cones, as in rule 2),
its residual checked the same way.

Rule 2 needs no friction from side neighbours and no push from above; rule 1
needs only the signs of the forces. None assumes anything of the neighbours,
which the programs hold fixed; where the rules do not decide, the programs do.
"""

from __future__ import annotations

import functools
import itertools
import math

import numpy as np

from relscene.solvers.problem import KIND_CODE, TargetProblem
from relscene.solvers.tolerances import MARGINAL_TOL

RULE_1 = "geometry: no contact left can push the target up"
HULL_MARGIN = 1e-7  # m: the centroid must lie this far inside every hull edge (a centroid on an edge is left to the solvers)


def _cross2(o, a, b) -> float:
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def _hull(pts: list) -> list[int]:
    """Indices of the convex hull of points pts (list of (x, y)), counter-clockwise (Andrew's monotone chain)."""
    order = sorted(range(len(pts)), key=pts.__getitem__)  # by (x, y): 2-sequences compare lexicographically
    chains = []
    for seq in (order, order[::-1]):
        chain: list[int] = []
        for i in seq:
            while len(chain) >= 2 and _cross2(pts[chain[-2]], pts[chain[-1]], pts[i]) <= 0:
                chain.pop()
            chain.append(i)
        chains.append(chain[:-1])
    return chains[0] + chains[1]


def convex_hull(Q: np.ndarray) -> np.ndarray:
    """Indices (h,) of the convex hull of points Q (m, 2), counter-clockwise (Andrew's monotone chain)."""
    return np.array(_hull(Q.tolist()), dtype=int)


def barycentric_weights(Q: np.ndarray, margin: float = HULL_MARGIN) -> np.ndarray | None:
    """Weights l (m,) >= 0, sum 1, with l @ Q = 0, when the origin lies margin inside the hull of Q (m, 2); else None."""
    found = _fan_weights(Q.tolist(), margin)
    if found is None:
        return None
    lam = np.zeros(len(Q))
    for i, w in found:
        lam[i] += w
    return lam


def _fan_weights(pts: list, margin: float = HULL_MARGIN) -> list[tuple[int, float]] | None:
    """barycentric_weights of points pts (list of (x, y)) as (index, weight) of the three corners of a hull triangle.

    Plain floats: the point sets are a few dozen points, where numpy's per-call cost is most of the work.
    """
    if len(pts) < 3:
        return None
    H = _hull(pts)
    if len(H) < 3:
        return None
    for k, i in enumerate(H):  # the origin at least margin left of every hull edge
        (x0, y0), (x1, y1) = pts[i], pts[H[(k + 1) % len(H)]]
        ex, ey = x1 - x0, y1 - y0
        length = math.hypot(ex, ey)
        if length > 0 and (ex * -y0 - ey * -x0) / length < margin:
            return None
    # fan from hull vertex 0: the triangle (P0, Pi, Pi+1) that holds the origin, and its barycentric coordinates
    ax, ay = pts[H[0]]
    for k in range(1, len(H) - 1):
        (bx, by), (cx, cy) = pts[H[k]], pts[H[k + 1]]
        v0x, v0y, v1x, v1y = bx - ax, by - ay, cx - ax, cy - ay
        den = v0x * v1y - v0y * v1x
        if den <= 0:
            continue
        u = (-ax * v1y + ay * v1x) / den
        v = (v0x * -ay - v0y * -ax) / den
        if u >= 0 and v >= 0 and u + v <= 1:
            return [(H[0], 1.0 - u - v), (H[k], u), (H[k + 1], v)]
    return None


class GeometryTarget:
    """The three rules for one target, in a model: "relaxation" (the paper's program and its relaxation) or "cone"."""

    def __init__(self, problem: TargetProblem, mu_max: float, model: str, flags=None, quick: bool = True):
        """flags: this target's rows of geometry_targets' batch (up, bearing, pressing, extents), else computed here.

        quick=False leaves out _surely_outside's refusal before rule 2's hull and checks rule 2's certificate with numpy
        (the per-question path as it was; the tests compare both ways).
        """
        self.problem, self.quick = problem, quick
        up, bearing, pressing, extents = _flags(problem.groups, mu_max, model) if flags is None else flags
        others = problem.others
        # comprehensions, not generators: a generator step per group was most of this constructor's time
        self.up = frozenset([o for o, u in zip(others, up, strict=True) if u])
        self.bearing = tuple([(i, o) for i, (o, b) in enumerate(zip(others, bearing, strict=True)) if b])
        self.pressing = tuple([(i, o) for i, (o, q) in enumerate(zip(others, pressing, strict=True)) if q])
        self._extents = extents  # per group (points, min x, max x, min y, max y, [(x, y)...] or None) of its force points
        self._memo: dict = {}
        self._lever_memo: dict = {}
        self._asked: dict | None = None  # the pairwise answers, once answer_pairwise has found them
        self._sets = frozenset([o for _, o in self.bearing + self.pressing])  # neighbours whose removal changes rule 2 or 3

    def decide(self, removed: frozenset[str]) -> tuple[bool | None, str]:
        """(False, why) by rule 1, (True, why) by rule 2 or 3, or (None, "") when none applies."""
        if self.up <= removed:
            return False, RULE_1
        if self._asked is not None and len(removed) <= 1:
            hit = self._asked.get(removed)
            if hit is not None:
                return hit
            if not (removed & self._sets):  # the bearing and pressing sets of nothing removed: its rules 2 and 3
                return self._asked[frozenset()]
        return self._decide(removed)

    def singles(self, zs) -> list[tuple[bool | None, str]]:
        """decide(frozenset([z])) of each z in zs, in one comprehension: the pairwise questions of decide_target.

        Once answer_pairwise has run, each answer is a lookup by neighbour id (no frozenset, no call per question).
        """
        if self._asked is None:
            return [self.decide(frozenset([z])) for z in zs]
        rule_1 = (False, RULE_1)
        if not self.up:
            return [rule_1] * len(zs)
        lone = next(iter(self.up)) if len(self.up) == 1 else None  # up <= {z} only for this z
        asked, sets = self._asked, self._sets
        by_z = {next(iter(r)): hit for r, hit in asked.items() if r}
        rest = asked[frozenset()]  # what a removal outside the bearing and pressing sets leaves
        return [rule_1 if z == lone else by_z.get(z) or (self._decide(frozenset([z])) if z in sets else rest) for z in zs]

    def _decide(self, removed: frozenset[str]) -> tuple[bool | None, str]:
        """decide's rules 2 and 3, rule 1 not applying."""
        key = tuple([i for i, other in self.bearing if other not in removed])
        if key not in self._memo:
            self._memo[key] = self._stands_on(key)
        if self._memo[key]:
            return True, "geometry: centroid over the support polygon below; vertical forces there solve the program"
        if key and self.pressing:
            down = tuple([i for i, other in self.pressing if other not in removed])
            if down and (key, down) not in self._lever_memo:
                self._lever_memo[key, down] = self._lever(key, down)
            if down and self._lever_memo[key, down]:
                return True, "geometry: vertical forces below and pushes from above balance the target (a lever)"
        return None, ""

    def _stands_on(self, groups: tuple[int, ...]) -> bool:
        """Rule 2 on these groups, with its certificate: the residual of the vertical forces it finds."""
        if not groups:
            return False
        if self.quick:
            extents = [self._extents[i] for i in groups]
            if _surely_outside(extents):
                return False
            pts = [p for e in extents for p in e[5]]
            found = _fan_weights(pts)
            if found is None:
                return False
            # the certificate in plain floats: force sum - weight and the moment sum r_i x l_i e_z = (l_i y_i, -l_i x_i, 0);
            # exact barycentric weights leave rounding (1e-16), far below MARGINAL_TOL, in any order of summation
            fz = sum(w for _, w in found) - 1.0
            ty = sum(w * pts[i][1] for i, w in found) / self.problem.scale
            tx = sum(w * pts[i][0] for i, w in found) / self.problem.scale
            return max(abs(fz), abs(ty), abs(tx)) <= MARGINAL_TOL  # an exact solution: not a stay by the tolerance
        r = np.concatenate([self.problem.points(i) for i in groups])
        lam = barycentric_weights(r[:, :2])
        if lam is None:
            return False
        # forces lam_i e_z at r_i, zero elsewhere: force sum - weight, and sum r_i x lam_i e_z = (r_y, -r_x, 0) lam_i
        wrench = np.array([0.0, 0.0, lam.sum() - 1.0, lam @ r[:, 1], -(lam @ r[:, 0]), 0.0])
        wrench[3:] /= self.problem.scale
        return float(np.abs(wrench).max()) <= MARGINAL_TOL  # an exact solution: not a stay by the tolerance

    def _lever(self, up: tuple[int, ...], down: tuple[int, ...]) -> bool:
        """Rule 3 with its certificate: vertical forces up at bearing points and down at pressing ones that balance the target.

        With vertical forces only, equilibrium is three equations (F_z, tau_x, tau_y):
        the vector (1, 0, 0) in the cone of (1, b) over bearing points b and
        (-1, -t) over pressing points t (horizontal coordinates about the
        centroid). By Caratheodory three generators suffice, and hull vertices
        generate the same cone: every triple is solved, and the first with
        non-negative weights (and none above MAX_PUSH target weights) is the
        solution, its residual checked like every solver's.
        """
        return _levers([self._lever_gens(up, down)], [self.problem.scale])[0]

    def _lever_gens(self, up: tuple[int, ...], down: tuple[int, ...]) -> np.ndarray:
        """Rule 3's generators (k, 3): (1, b) over the bearing hull's vertices b, (-1, -t) over the pressing hull's t."""
        points = self.problem.points
        B = np.concatenate([points(i)[:, :2] for i in up])
        T = np.concatenate([points(i)[:, :2] for i in down])
        B = B[_hull(B.tolist())] if len(B) >= 3 else B
        T = T[_hull(T.tolist())] if len(T) >= 3 else T
        return np.vstack([np.column_stack([np.ones(len(B)), B]), np.column_stack([-np.ones(len(T)), -T])])  # (k, 3)

    def pairwise_questions(self) -> list[tuple[tuple[int, ...], tuple[int, ...]]]:
        """Answer rule 2 of the pairwise questions (nothing removed, or one removable neighbour) that rule 1 leaves,
        and return the (bearing, pressing) group sets of the levers (rule 3) they will ask, not answered yet.

        Only removals of a bearing or pressing neighbour change the sets; any other removal asks what nothing removed asks.
        """
        removable = set(self.problem.removable)
        others = dict.fromkeys(o for _, o in self.bearing + self.pressing if o in removable)
        asked = []
        for removed in [frozenset()] + [frozenset([z]) for z in others]:
            if self.up <= removed:
                continue
            key = tuple([i for i, other in self.bearing if other not in removed])
            if key not in self._memo:
                self._memo[key] = self._stands_on(key)
            if self._memo[key] or not key or not self.pressing:
                continue
            down = tuple([i for i, other in self.pressing if other not in removed])
            if down and (key, down) not in self._lever_memo and (key, down) not in asked:
                asked.append((key, down))
        return asked


def answer_pairwise(rules) -> None:
    """Answer the pairwise questions' rule 2 and rule 3 of many targets ahead, all levers of k generators in one solve
    (_levers); decide then finds them memoised. The answers are those decide would find itself."""
    items = [(g, key, down) for g in rules for key, down in g.pairwise_questions()]
    found = _levers([g._lever_gens(key, down) for g, key, down in items], [g.problem.scale for g, _, _ in items])
    for (g, key, down), ok in zip(items, found, strict=True):
        g._lever_memo[key, down] = ok
    for g in rules:  # every pairwise answer of rules 2 and 3, now memoised: decide looks them up
        removable = set(g.problem.removable)
        asked = [frozenset()] + [frozenset([z]) for z in g._sets if z in removable]
        g._asked = {r: g._decide(r) for r in asked if not g.up <= r}


E_Z = np.array([1.0, 0.0, 0.0])


def _levers(gens_of: list[np.ndarray], scales: list[float]) -> list[bool]:
    """Rule 3 of many questions, each given its generators (k, 3) and its target's scale (GeometryTarget._lever).

    The questions with k generators share their triples: their (q, t, 3, 3) systems are factored and solved in
    one numpy call each (numpy solves each 3 x 3 system on its own, as one question's call would), and the
    first triple with weights in [0, MAX_PUSH] of each question has its residual checked on its own.
    """
    out = [False] * len(gens_of)
    by_k: dict[int, list[int]] = {}
    for q, gens in enumerate(gens_of):
        if len(gens) >= 3:
            by_k.setdefault(len(gens), []).append(q)
    for k, qs in by_k.items():
        triples = _triples(k)
        for at in range(0, len(qs), LEVER_CHUNK):
            part = qs[at : at + LEVER_CHUNK]
            M = np.transpose(np.stack([gens_of[q] for q in part])[:, triples], (0, 1, 3, 2))  # (q, t, 3, 3), generators as columns
            det = np.linalg.det(M)
            ok = np.abs(det) > 1e-12
            if not np.any(ok):
                continue
            x = np.full(M.shape[:2] + (3,), np.nan)
            x[ok] = np.linalg.solve(M[ok], np.broadcast_to(E_Z, (int(ok.sum()), 3))[..., None])[..., 0]
            good = ok & np.all(x >= 0, axis=2) & np.all(x <= MAX_PUSH, axis=2)
            first = np.argmax(good, axis=1)
            for row in np.flatnonzero(good[np.arange(len(part)), first]).tolist():
                q, j = part[row], int(first[row])
                w, cols = x[row, j], triples[j]
                F = gens_of[q][cols].T @ w  # (F_z, sum of moment arms): must be (1, 0, 0)
                wrench = np.array([F[0] - 1.0, F[2], -F[1]])  # tau_x = sum f r_y, tau_y = -sum f r_x (vertical forces)
                wrench[1:] /= scales[q]
                out[q] = float(np.abs(wrench).max()) <= MARGINAL_TOL  # an exact solution: not a stay by the tolerance
    return out


LEVER_CHUNK = 256  # lever questions per numpy call (bounds the (q, t, 3, 3) array: 256 x 560 x 9 floats at k = 16)


def _flags(groups, mu_max: float, model: str) -> tuple:
    """Per group: may push up (rule 1), bears (rule 2), may press down (rule 3), and its points' extents; one numpy pass.

    groups may be the groups of many targets (a GeometryTarget built on its own: the cone fallback's, the tests'); geometry_targets
    reads a GroupTable's columns instead.
    """
    code = np.array([KIND_CODE[g.kind] for g in groups], dtype=int)
    nz = np.array([g.n for g in groups], dtype=float).reshape(-1, 3)[:, 2]  # one list of the normals, no call per group
    counts = np.array([len(g.r) for g in groups], dtype=int)
    if len(groups) and counts.min() > 0:
        return _flags_of(code, nz, counts, np.concatenate([g.r for g in groups])[:, :2], mu_max, model)
    return _flags_of(code, nz, counts, None, mu_max, model, [g.r[:, :2].tolist() for g in groups])


def _table_flags(table, rows: np.ndarray, mu_max: float, model: str) -> tuple:
    """_flags of a GroupTable's groups rows (solvers.problem), from its columns: no ForceGroup is made."""
    start, end = table.start[rows], table.end[rows]
    counts = end - start
    if len(rows) and counts.min() > 0:
        at = _ranges(start, counts)  # every group's point rows, in group order
        return _flags_of(table.code[rows], table.n[rows, 2], counts, table.R[at, :2], mu_max, model)
    pts = [table.R[s:e, :2].tolist() for s, e in zip(start.tolist(), end.tolist(), strict=True)]
    return _flags_of(table.code[rows], table.n[rows, 2], counts, None, mu_max, model, pts)


def _ranges(starts: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """The ranges starts[i] .. starts[i] + counts[i] - 1 joined, in order, with no Python loop per range."""
    first = np.cumsum(counts) - counts
    return np.repeat(starts - first, counts) + np.arange(int(counts.sum()))


def _flags_of(kind, nz, counts, xy, mu_max: float, model: str, points=None) -> tuple:
    """_flags from the groups' kind codes (m,), normals' z (m,), point counts (m,) and their points' x, y joined
    (sum counts, 2); xy None (a group without points): points, each group's list of (x, y), gives the extents."""
    m = len(kind)
    x_acts = kind == 0
    coulomb = np.ones(m, dtype=bool) if model == "cone" else x_acts
    horizontal = np.sqrt(np.maximum(0.0, 1.0 - nz * nz))
    up = coulomb & (nz + mu_max * horizontal > 0)  # a ray (problem.ray_direction) is down or horizontal: never up
    bearing = coulomb & (nz > 0) & (horizontal <= mu_max * nz)
    # groups that may push straight down: case (b) in the paper's model; in the cone model a plane facing down
    # within the friction angle
    if model == "cone":
        pressing = (nz < 0) & (horizontal <= mu_max * -nz)
    else:
        pressing = kind == 1
    if xy is not None:
        at = np.concatenate([[0], np.cumsum(counts)[:-1]])
        lo, hi = np.minimum.reduceat(xy, at, axis=0), np.maximum.reduceat(xy, at, axis=0)
        pts: list = [None] * m  # point lists of the bearing groups only: rule 2 looks at no other
        keep = np.flatnonzero(bearing)
        if len(keep):
            flat, k = xy[np.repeat(bearing, counts)].tolist(), 0
            for i, n in zip(keep.tolist(), counts[keep].tolist(), strict=True):
                pts[i], k = flat[k : k + n], k + n
        extents = list(zip(counts.tolist(), lo[:, 0].tolist(), hi[:, 0].tolist(), lo[:, 1].tolist(), hi[:, 1].tolist(), pts, strict=True))
    else:
        extents = [_extent(p) for p in points]  # a group without points: neutral extents
    return up.tolist(), bearing.tolist(), pressing.tolist(), extents


def _extent(pts: list) -> tuple:
    """(points, min x, max x, min y, max y, pts) of a list of (x, y); infinities (neutral in _surely_outside) if empty."""
    xs, ys = [p[0] for p in pts], [p[1] for p in pts]
    return (len(pts), min(xs, default=math.inf), max(xs, default=-math.inf), min(ys, default=math.inf), max(ys, default=-math.inf), pts)


def geometry_targets(problems, mu_max: float, model: str, pairwise: bool = True) -> list[GeometryTarget]:
    """One GeometryTarget per problem, the groups' flags of all of them computed in one numpy pass (_flags).

    pairwise: answer the pairwise questions' rules ahead (answer_pairwise), the levers in batches.
    """
    problems = list(problems)
    table = getattr(problems[0], "table", None) if problems else None
    if table is not None and all(getattr(p, "table", None) is table for p in problems):  # one build's TableProblems
        sizes = [p.hi - p.lo for p in problems]
        rows = _ranges(np.array([p.lo for p in problems], dtype=int), np.array(sizes, dtype=int))  # in problem order
        up, bearing, pressing, extents = _table_flags(table, rows, mu_max, model)
    else:
        up, bearing, pressing, extents = _flags([g for p in problems for g in p.groups], mu_max, model)
        sizes = [len(p.groups) for p in problems]
    out, k = [], 0
    for p, size in zip(problems, sizes, strict=True):
        e = k + size
        out.append(GeometryTarget(p, mu_max, model, (up[k:e], bearing[k:e], pressing[k:e], extents[k:e])))
        k = e
    if pairwise:
        answer_pairwise(out)
    return out


OUTSIDE_SLACK = 1e-9  # m: far above the rounding of the hull test's edge distances (1e-16 of coordinates of a few metres)


def _surely_outside(extents) -> bool:
    """True when barycentric_weights must refuse the groups' points: fewer than 3, or all of them, by OUTSIDE_SLACK
    more than the hull margin, on one side of an axis line through the centroid (the hull's support in that
    direction, so the distance of the centroid to some hull edge, is then below HULL_MARGIN)."""
    n = sum(e[0] for e in extents)
    if n < 3:
        return True
    edge = HULL_MARGIN - OUTSIDE_SLACK
    return (
        max(e[2] for e in extents) < edge
        or min(e[1] for e in extents) > -edge
        or max(e[4] for e in extents) < edge
        or min(e[3] for e in extents) > -edge
    )


MAX_PUSH = 1000.0  # target weights: a lever that needs larger pushes is left to the solvers (ill-conditioned)


@functools.lru_cache(maxsize=64)
def _triples(k: int) -> np.ndarray:
    """All index triples i < j < l of range(k), (C(k, 3), 3)."""
    return np.array(list(itertools.combinations(range(k), 3)), dtype=int).reshape(-1, 3)

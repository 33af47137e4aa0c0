"""The elastic model's equilibria for many targets and removals at once: one vectorised Levenberg-Marquardt.

Same model as solvers.elastic (read its docstring): every force point a
linear spring, normal and tangential, compression-only, its tangential force
returned radially onto the friction disk of mu_max times its normal force (no
dilatancy: a sliding point pushes no harder for sliding), pre-loaded as the
target problem says. A question (target, removed neighbours) asks whether some
small rigid displacement delta of the target makes its springs balance its
weight, six equations in six unknowns:

    R(delta) = sum_i B_i p_i(delta) + JT_i^T ft_i(delta) - (0, 0, 1, 0, 0, 0) = 0

with B_i = n_i^T J_i, JT_i = T_i^T J_i and J_i = [I, -[r_i]x s] (theta scaled by
the target's half diagonal s, as in solvers.elastic).

What changes is the solver. solvers.elastic runs scipy's MINPACK per
question and per start, a Python call per residual; here every question of
a scene (and of all its pose samples) is one row of padded arrays (questions
x force points), and one Levenberg-Marquardt iteration (Marquardt's diagonal
scaling, the damping divided by 3 after a step that lowers the squared
residual, raised otherwise) advances all of them with a few dozen numpy
operations. Rows that have converged or stalled leave the arrays. The starts
are solvers.elastic's (zero displacement where there is a pre-load, then
straight down and down with a small turn about each horizontal axis, divided
by the number of points); a question takes its next start only when the
previous one ended above the tolerance.

Why not a convex program. Minimising the complementary energy 1/2 |f - f0|^2
subject to equilibrium and Coulomb cones is convex (an SOCP), and its
optimality conditions are f_i = Proj_cone(f0_i - J_i delta): the same springs,
but with *associated* friction, where a sliding point's force is projected
onto the cone and so gains normal force from tangential motion (dilatancy).
Its feasible set is the cone model's, so it balances a target exactly when the
cone model does: it would give the cone model's SUPP (F1 0.80 against physics,
docs/perception.md), and lose what the elastic model is for (no self-stress:
a block between two walls and nothing below falls). The non-associated law
is not a convex program; it is solved here as the six equations above.

Like MINPACK this is a local search, and a different one: on nonsmooth
residuals (points at the edge of sliding or lifting) the two can end in
different places. docs/perception.md counts how often their verdicts differ.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from relscene.relations.contacts import plane_basis
from relscene.solvers.conic import RESIDUAL_TOL, ConicResult, Status
from relscene.solvers.problem import TargetProblem

MAX_ITER = 100  # Levenberg-Marquardt iterations per start (docs/perception.md: 400 gave the same F1 in twice the time, 50 less)
STALL = 10  # a row stops when its last STALL accepted steps cut the squared residual by less than 1 %
CHUNK = 2048  # questions per vectorised solve
TOGETHER = 256  # up to this many questions, every start runs from the first iteration (ElasticBatch.solve)
_STARTS = np.array(
    [
        [0, 0, -1.0, 0, 0, 0],
        [0, 0, -1.0, 0.3, 0, 0],
        [0, 0, -1.0, 0, 0.3, 0],
        [0, 0, -1.0, -0.3, 0, 0],
        [0, 0, -1.0, 0, -0.3, 0],
    ]
)
_WEIGHT = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
_EYE = np.eye(6)
# Up to this many rows in a Levenberg-Marquardt run's arrays, a step evaluates every row's Jacobian (numpy calls are
# the cost); above, only the accepted rows' (flops are: commit 1604a2f did it at every size and made P(SUPP) of a
# 30-block pile with 32 samples, 600-2300 rows, slower). Both give the same numbers (tests/test_elastic_batch.py).
FUSED = 64
PROVEN = "no compliant equilibrium (proven: a downward motion opens every contact within its friction angle)"
CHECK = 4  # falls() on each row's residual at steps 0 .. CHECK - 1, then every CHECK steps (each check costs a step's tenth)
FORCE_CAP = 1e6  # falls(): the certificate holds for every total normal force below this many weights of the target


@dataclass(frozen=True, eq=False)
class _Targets:
    """The force points of several targets, padded to one length M (pad rows carry zeros and push nothing)."""

    B: np.ndarray  # (P, M, 6) normal row n^T J per point
    JT: np.ndarray  # (P, M, 2, 6) tangential rows T^T J
    N: np.ndarray  # (P, M, 3) normals (into the target)
    T: np.ndarray  # (P, M, 3, 2) tangent bases
    p0: np.ndarray  # (P, M) normal pre-load
    t0: np.ndarray  # (P, M, 2) tangential pre-load in the tangent basis
    group: np.ndarray  # (P, M) index of the point's neighbour in its problem's groups, -1 on pad rows


def _targets(problems: Sequence[TargetProblem]) -> _Targets:
    """Every problem's force points, stacked and padded; rows per point: B = [n, s (r x n)], JT = [e_k, s (r x e_k)]."""
    r, normals, p0, t0w, prob, grp, scale, ms = [], [], [], [], [], [], [], []
    for i, pr in enumerate(problems):  # per group only list appends; the per-point arrays by np.repeat below
        for k, g in enumerate(pr.groups):
            m = len(g.preload)
            r.append(np.asarray(g.r, float).reshape(-1, 3))
            normals.append(g.n)
            p0.append(g.preload)
            t0w.append(np.zeros((m, 3)) if g.preload_t is None else np.asarray(g.preload_t, float).reshape(-1, 3))
            prob.append(i)
            grp.append(k)
            scale.append(pr.scale)
            ms.append(m)
    P = len(problems)
    if not r:
        z = np.zeros((P, 1))
        return _Targets(
            np.zeros((P, 1, 6)),
            np.zeros((P, 1, 2, 6)),
            np.zeros((P, 1, 3)),
            np.zeros((P, 1, 3, 2)),
            z,
            np.zeros((P, 1, 2)),
            np.full((P, 1), -1),
        )
    r, p0, t0w = np.concatenate(r), np.concatenate(p0).astype(float), np.concatenate(t0w)
    n = np.repeat(np.array(normals, float).reshape(-1, 3), ms, axis=0)
    prob, grp, scale = np.repeat(prob, ms), np.repeat(grp, ms), np.repeat(np.array(scale, float), ms)
    e1, e2 = plane_basis(n)  # the frame solvers.conic._basis gives each group's normal
    T = np.stack([e1, e2], axis=2)  # (m, 3, 2)
    B = np.concatenate([n, scale[:, None] * np.cross(r, n)], axis=1)
    JT = np.stack([np.concatenate([e, scale[:, None] * np.cross(r, e)], axis=1) for e in (e1, e2)], axis=1)  # (m, 2, 6)
    counts = np.bincount(prob, minlength=P)
    slot = np.arange(len(prob)) - np.repeat(np.cumsum(counts) - counts, counts)  # the point's place in its problem
    M = max(int(counts.max()), 1)
    out = _Targets(
        np.zeros((P, M, 6)),
        np.zeros((P, M, 2, 6)),
        np.zeros((P, M, 3)),
        np.zeros((P, M, 3, 2)),
        np.zeros((P, M)),
        np.zeros((P, M, 2)),
        np.full((P, M), -1),
    )
    out.B[prob, slot], out.JT[prob, slot], out.N[prob, slot], out.T[prob, slot] = B, JT, n, T
    out.p0[prob, slot], out.t0[prob, slot], out.group[prob, slot] = p0, np.einsum("mi,mik->mk", t0w, T), grp
    return out


def _forces(x, B, JT, p0, t0, mu):
    """Normal and tangential spring forces (S, M), (S, M, 2) at displacements x (S, 6), and the intermediates."""
    S, M = p0.shape
    q = p0 - (B @ x[:, :, None])[..., 0]
    p = np.maximum(q, 0.0)
    trial = t0 - (JT.reshape(S, 2 * M, 6) @ x[:, :, None]).reshape(S, M, 2)
    norm = np.sqrt(trial[..., 0] ** 2 + trial[..., 1] ** 2)
    cap = mu * p
    slide = norm > cap
    safe = np.where(norm > 0, norm, 1.0)
    ratio = cap / safe
    ft = np.where(slide[..., None], trial * ratio[..., None], trial)
    return q, p, trial, norm, cap, slide, safe, ft, ratio


def _residual(x, B, JT, p0, t0, mu):
    return _balance(_forces(x, B, JT, p0, t0, mu), B, JT)


def _balance(forces, B, JT):
    """The residual (S, 6) of _forces's output: what the springs push, less the weight."""
    p, ft = forces[1], forces[7]  # _forces: q, p, trial, norm, cap, slide, safe, ft, ratio
    S, M = p.shape
    return (p[:, None, :] @ B)[:, 0] + (ft.reshape(S, 1, 2 * M) @ JT.reshape(S, 2 * M, 6))[:, 0] - _WEIGHT


def _jacobian(x, B, JT, p0, t0, mu):
    """dR/dx (S, 6, 6), the one-sided derivative solvers.elastic uses (a point exactly at a kink counts as not pressed/sticking).

    Per point, pressed: -B^T B; sticking: -JT^T JT; sliding (ft = cap u, cap = mu p):
    mu (JT^T u) dp^T - cap / |trial| (JT^T JT - (JT^T u)(JT^T u)^T). Sums over points as batched matrix products.
    """
    return _derivative(B, JT, mu, _forces(x, B, JT, p0, t0, mu))


def _used(forces):
    """_forces's output with what _derivative does not read set to None (the rows to gather: q, trial, slide, safe, ratio)."""
    q, _, trial, _, _, slide, safe, _, ratio = forces
    return q, None, trial, None, None, slide, safe, None, ratio


def _derivative(B, JT, mu, forces):
    """_jacobian from _forces's output at the point (the rows of B and JT the forces are of)."""
    q, _, trial, _, _, slide, safe, _, ratio = forces
    S, M = q.shape
    dp = np.where((q > 0)[..., None], -B, 0.0)  # (S, M, 6)
    out = B.transpose(0, 2, 1) @ dp
    c = np.where(slide, ratio, 1.0)  # cap / |trial|; a sticking point's elastic term has weight 1
    T2 = JT.reshape(S, 2 * M, 6)
    out -= (JT * c[..., None, None]).reshape(S, 2 * M, 6).transpose(0, 2, 1) @ T2  # (each point's c on both its rows)
    v = np.einsum("smk,smkj->smj", trial / safe[..., None], JT) * slide[..., None]  # JT^T u, sliding points only
    out += mu * (v.transpose(0, 2, 1) @ dp) + (v * c[..., None]).transpose(0, 2, 1) @ v
    return out


def load_cap(B, mu) -> np.ndarray:
    """(S,) an upper bound on the total normal force sum_i p_i of any forces in the rows' friction cones that balance
    the weight to within RESIDUAL_TOL (FORCE_CAP where this bound does not apply).

    d: the unit mean of the contact normals n_i (B's first three columns; pad rows are zero). A force in the cone at
    point i has d . f_i >= p_i (n_i . d - mu |d - (n_i . d) n_i|) >= c p_i, c the least of those over the points. The
    forces sum to the weight (0, 0, 1) to within RESIDUAL_TOL per component, so c sum_i p_i <= d_z + sqrt(3)
    RESIDUAL_TOL. Where c > 0 (every normal within the friction angle's complement of d: a block on one face, or on
    faces that do not oppose each other) that bounds the total; where the contacts oppose (wedges) it does not.
    """
    n = B[..., :3]
    on = np.einsum("smj,smj->sm", n, n) > 0
    total = n.sum(axis=1)
    size = np.sqrt(np.einsum("sj,sj->s", total, total))
    d = total / np.where(size > 0, size, 1.0)[:, None]
    nd = np.einsum("smj,sj->sm", n, d)
    c = np.where(on, nd - mu * np.sqrt(np.maximum(1.0 - nd**2, 0.0)), np.inf).min(axis=1)
    bound = (d[:, 2] + np.sqrt(3.0) * RESIDUAL_TOL) / np.where(c > 1e-3, c, 1.0)
    return np.where((size > 0) & (c > 1e-3), np.clip(bound, 0.0, FORCE_CAP), FORCE_CAP)


def falls(y, B, JT, mu, cap=FORCE_CAP) -> np.ndarray:
    """(S,) True where the motion y (S, 6) proves that no forces in the friction cones balance the weight (Farkas).

    Every spring force lies in its Coulomb cone (p >= 0, |ft| <= mu p), so a row's residual R = sum_i B_i^T p_i +
    JT_i^T ft_i - W has y . R >= sum_i p_i (B_i y - mu |JT_i y|) - W . y. Where each point's term B_i y - mu |JT_i y|
    is at least -eps (y moves the target down, W . y < 0, and opens every contact within its friction angle, to within
    eps), y . R >= -W . y - eps sum_i p_i, so max |R| >= (-W . y - eps cap) / |y|_1 for every displacement whose
    total normal force is below cap weights (load_cap: a bound every balancing force set obeys, where one is known;
    else FORCE_CAP). Above RESIDUAL_TOL: no start can balance the question. (The cone model's program would say so
    too; this is its dual certificate checked for one y, a few numpy operations.)
    """
    S, M = B.shape[:2]
    vn = (B @ y[:, :, None])[..., 0]
    vt = (JT.reshape(S, 2 * M, 6) @ y[:, :, None]).reshape(S, M, 2)
    eps = np.maximum(mu * np.sqrt(vt[..., 0] ** 2 + vt[..., 1] ** 2) - vn, 0.0).max(axis=1)
    size = np.abs(y).sum(axis=1)
    return (size > 0) & (-y[:, 2] - cap * eps > RESIDUAL_TOL * size)


def _unreachable(B, JT) -> np.ndarray:
    """(S, 6) the part of the weight no combination of the rows' force directions reaches, negated: y = P W - W.

    P projects on the eigenvectors of the rows' Gram matrix (normal and tangential rows) whose eigenvalues exceed
    1e-10 of the largest. Where W is not in that span, y is (nearly) orthogonal to every point's rows and W . y < 0.
    Only a candidate: falls() checks it, with what it misses of orthogonality counted against it.
    """
    S, M = B.shape[:2]
    T2 = JT.reshape(S, 2 * M, 6)
    w, V = np.linalg.eigh(B.transpose(0, 2, 1) @ B + T2.transpose(0, 2, 1) @ T2)
    kept = w > 1e-10 * np.maximum(w[:, -1:], 1e-300)
    coef = np.where(kept, V[:, 2, :], 0.0)  # V[:, :, k] . W = V[:, 2, k]
    return (V * coef[:, None, :]).sum(axis=2) - _WEIGHT


def _levenberg_marquardt(x, B, JT, p0, t0, mu, question):
    """Vectorised LM from starts x (S, 6): the end points and their residuals (S, 6).

    question (S,): the question each row (start) is for; once one start of a
    question balances, its other rows stop. A row also stops after MAX_ITER
    steps, when its last STALL accepted steps cut its squared residual by less
    than 1 %, or when its damping passes 1e10 (only steps too small to matter
    are left). A question whose row is proven unable to balance (falls(): the
    part of the weight its force directions cannot reach, checked once, or the
    row's own residual as the motion, at the first CHECK steps and then every CHECK) stops with all its
    rows: their verdict cannot change, so only steps are saved. The arrays are
    compacted to the rows still running whenever those are fewer than half of
    them (a stopped row in between costs flops, a gather every step would cost
    more), and in a pool of at most FUSED rows whenever one has stopped. Returns
    the end points, their residuals and (S,) whether the row's question was
    proven to fall, and the number of steps taken.
    """
    x_out = x.copy()
    question_all = question
    r_out = _residual(x_out, B, JT, p0, t0, mu)
    ids = np.arange(len(x))  # the pool: original rows still in the arrays
    x, r = x_out.copy(), r_out.copy()
    cost = np.einsum("sj,sj->s", r, r)
    lam = np.zeros(len(x))  # a Gauss-Newton step first, as MINPACK takes one inside its first trust region
    nu = np.full(len(x), 2.0)
    hist = np.full((len(x), STALL + 1), np.inf)  # the squared residual after each of the last accepted steps
    hist[:, -1] = cost
    dmax = np.full((len(x), 6), 1e-12)  # MINPACK's scaling: the largest column norms seen so far
    J = _jacobian(x, B, JT, p0, t0, mu)  # kept per row, recomputed only where a step was taken
    A = J.transpose(0, 2, 1) @ J
    live = np.ones(len(x), bool)
    _, first = np.unique(question, return_index=True)  # rows of one question share B and JT
    # questions are small non-negative ints: sets of them as boolean tables indexed by question (np.isin cost 20-80 us)
    fell = np.zeros(int(question.max()) + 1 if len(question) else 0, bool)  # questions proven to fall
    fell[question[first][falls(_unreachable(B[first], JT[first]), B[first], JT[first], mu)]] = True
    cap = load_cap(B, mu)
    live &= ~fell[question]
    steps = 0
    for _ in range(MAX_ITER):
        done = live & (np.maximum.reduce(np.abs(r), axis=1) <= RESIDUAL_TOL)  # (r.max's ufunc, without its wrapper)
        if done.any():
            balanced = np.zeros(len(fell), bool)
            balanced[question[done]] = True
            live &= ~balanced[question]
        running = np.count_nonzero(live)
        if running and (steps < CHECK or steps % CHECK == 0):  # by the run's step count: the same steps in every route
            if len(ids) <= FUSED:  # every row's certificate, the stopped rows' unused (fewer numpy calls than a gather)
                proven = live & falls(r, B, JT, mu, cap)
            else:
                proven = np.zeros(len(ids), bool)
                proven[live] = falls(r[live], B[live], JT[live], mu, cap[live])
            if proven.any():
                fell[question[proven]] = True
                live &= ~fell[question]  # (rows of questions proven before are stopped already)
                running = np.count_nonzero(live)
        if not running:
            break
        steps += 1
        # compact: to the rows still running when those are fewer than half; in a small pool whenever one stopped (a
        # batched matmul costs a BLAS call per row, and fig6 pile 10000 ran 52 steps on 12 rows of which 6 were done)
        if running < len(ids) // 2 or running < len(ids) <= FUSED:
            x_out[ids], r_out[ids] = x, r
            keep = np.flatnonzero(live)
            ids, question = ids[keep], question[keep]
            x, r, cost, lam, nu, hist, dmax, J, A = (v[keep] for v in (x, r, cost, lam, nu, hist, dmax, J, A))
            B, JT, p0, t0, cap = B[keep], JT[keep], p0[keep], t0[keep], cap[keep]
            live = np.ones(len(ids), bool)
        g = np.einsum("ski,sk->si", J, r)
        # (a stopped row's A no longer changes, so neither does its scaling: no np.where on live needed)
        dmax = d = np.maximum(dmax, A.diagonal(axis1=1, axis2=2))
        damp = np.maximum(lam, 1e-10)[:, None] * d  # never quite zero: A is singular where points have lifted off
        x_new = x - np.linalg.solve(A + damp[:, :, None] * _EYE, g[..., None])[..., 0]  # (x + (-dx), the same bits)
        forces = _forces(x_new, B, JT, p0, t0, mu)  # kept: the Jacobian of the rows that take their step is made of them
        r_new = _balance(forces, B, JT)
        cost_new = np.einsum("sj,sj->s", r_new, r_new)
        ok = live & (cost_new < cost)
        bad = live ^ ok  # live & ~ok (ok lies in live)
        if len(ids) <= FUSED:
            # few rows: the numpy calls are the cost, not the flops. Every row's Jacobian at its trial point (rejected
            # and stopped rows' wasted), kept by np.where, instead of gathering the accepted rows and scattering back
            if ok.any():
                J_new = _derivative(B, JT, mu, forces)
                ok1 = ok[:, None]
                x, r, cost = np.where(ok1, x_new, x), np.where(ok1, r_new, r), np.where(ok, cost_new, cost)
                J = np.where(ok1[..., None], J_new, J)
                A = np.where(ok1[..., None], J_new.transpose(0, 2, 1) @ J_new, A)
                hist = np.where(ok1, np.concatenate([hist[:, 1:], cost_new[:, None]], axis=1), hist)
            # accepted: damping / 10, nu 2; rejected: damping x nu (1e-3 relative to the scaling d after an undamped step)
            lam = np.where(ok, lam / 10.0, np.where(bad, np.where(lam > 0, lam * nu, 1e-3), lam))
            nu = np.where(ok, 2.0, np.where(bad, nu * 2.0, nu))
        else:
            x[ok], r[ok], cost[ok] = x_new[ok], r_new[ok], cost_new[ok]
            lam[ok], nu[ok] = lam[ok] / 10.0, 2.0  # (/3 as in solvers.assembly stalled in sliding regimes that MINPACK crossed)
            hist[ok, :-1] = hist[ok, 1:]
            hist[ok, -1] = cost_new[ok]
            if ok.any():  # the Jacobian only where the step was taken, from the forces already evaluated there
                J[ok] = _derivative(B[ok], JT[ok], mu, [None if f is None else f[ok] for f in _used(forces)])
                A[ok] = J[ok].transpose(0, 2, 1) @ J[ok]
            lam[bad] = np.where(lam[bad] > 0, lam[bad] * nu[bad], 1e-3)  # relative to the scaling d
            nu[bad] *= 2.0
        stalled = cost > 0.99 * hist[:, 0]  # (never where fewer than STALL steps were accepted: inf there)
        live &= ~stalled & (lam <= 1e10)
    x_out[ids], r_out[ids] = x, r
    return x_out, r_out, fell[question_all], steps


class ElasticBatch:
    """The elastic model's questions for several targets, answered together (module docstring)."""

    def __init__(self, problems: Sequence[TargetProblem], mu_max: float):
        self.problems, self.mu = list(problems), float(mu_max)
        self.tg = _targets(self.problems)
        # per problem, (neighbour, first, end) of each group's slots: _targets lays a problem's points out group by group
        self.spans = []
        for pr in self.problems:
            ends = np.cumsum([len(g.preload) for g in pr.groups]).tolist()
            self.spans.append([(g.other, e - len(g.preload), e) for g, e in zip(pr.groups, ends, strict=True) if len(g.preload)])
        self.solves = 0  # questions answered
        self.iterations = 0  # rows x LM starts run
        self.runs = 0  # vectorised Levenberg-Marquardt runs (each a fixed cost of numpy steps per iteration)
        self.steps = 0  # Levenberg-Marquardt iterations, summed over runs (each a fixed cost of numpy operations)
        self.proven = 0  # questions stopped by falls(): no forces in the friction cones balance them

    def solve(self, questions: Sequence[tuple[int, frozenset[str]]], together: bool | None = None) -> list[ConicResult]:
        """One result per (index of the target's problem, removed neighbours), as solvers.elastic.ElasticProgram.solve gives it.

        together: run every start of every question in one Levenberg-Marquardt run (default: up to TOGETHER
        questions) instead of the first starts, then the other starts of the questions those left unbalanced. The
        verdicts and texts are the same: rows do not interact, a row only stops early when another start of its
        question has balanced (so the question balances either way), and an unbalanced question's rows all run as
        they would have. Only which start's forces a balanced question reports may differ. One run instead of two
        halves the fixed cost of numpy steps on small scenes; on large batches the extra rows would cost more.
        """
        tg, mu = self.tg, self.mu
        questions = list(questions)
        if len(questions) > CHUNK:  # bounded memory: the arrays are questions x points x 12
            return [r for i in range(0, len(questions), CHUNK) for r in self.solve(questions[i : i + CHUNK], together)]
        together = len(questions) <= TOGETHER if together is None else together
        if not questions:
            return []
        self.solves += len(questions)
        pi = np.array([i for i, _ in questions], dtype=int).reshape(-1)
        keep = tg.group[pi] >= 0  # (Q, M) points present: real rows of neighbours not removed
        for q, (i, removed) in enumerate(questions):
            if removed:  # the removed neighbours' slots (a slice per group, not an np.isin per question)
                for other, a, b in self.spans[i]:
                    if other in removed:
                        keep[q, a:b] = False
        B = np.where(keep[..., None], tg.B[pi], 0.0)
        JT = np.where(keep[..., None, None], tg.JT[pi], 0.0)
        p0 = np.where(keep, tg.p0[pi], 0.0)
        t0 = np.where(keep[..., None], tg.t0[pi], 0.0)
        count = keep.sum(axis=1)
        preloaded = (p0 != 0).any(axis=1) | (t0 != 0).any(axis=(1, 2))
        # every start of a question is a row: zero (pre-loaded questions only), then _STARTS / its number of points;
        # each question's first start runs alone, the others only where it did not balance (most balance at once)
        qs = np.flatnonzero(count > 0)
        first = qs[preloaded[qs]]
        starts = [(first, np.zeros((len(first), 6)))]
        starts += [(qs, _STARTS[k][None] / count[qs][:, None]) for k in range(len(_STARTS))]
        question = np.concatenate([q for q, _ in starts])
        x0 = np.concatenate([x for _, x in starts])
        stage = np.concatenate([np.full(len(q), k) for k, (q, _) in enumerate(starts)])
        lead = np.r_[len(question) > 0, np.sort(question, kind="stable")[1:] != np.sort(question, kind="stable")[:-1]]
        lead = lead[: len(question)]  # (no row at all where every question has lost all its contacts)
        is_first = np.zeros(len(question), bool)
        is_first[np.lexsort((stage, question))[lead]] = True
        x, r = x0.copy(), np.full((len(question), 6), np.inf)
        fell = np.zeros(len(question), bool)
        for rows in (np.arange(len(question)),) if together else (np.flatnonzero(is_first), None):
            if rows is None:
                solved = question[np.flatnonzero(is_first)][np.abs(r[is_first]).max(axis=1) <= RESIDUAL_TOL]
                rows = np.flatnonzero(~is_first & ~np.isin(question, solved))
            if not len(rows):
                continue
            self.iterations += len(rows)
            self.runs += 1
            qr = question[rows]
            x[rows], r[rows], fell[rows], steps = _levenberg_marquardt(x0[rows], B[qr], JT[qr], p0[qr], t0[qr], mu, qr)
            self.steps += steps
        res = np.abs(r).max(axis=1) if len(question) else np.zeros(0)
        best_r = np.full(len(questions), np.inf)
        best_x = np.zeros((len(questions), 6))
        # per question the first start that balances, else the least residual (solvers.elastic's choice)
        key = np.where(res <= RESIDUAL_TOL, -1.0, res)
        order = np.lexsort((np.arange(len(question)), key, question))
        q_sorted = question[order]
        pick = order[np.r_[True, q_sorted[1:] != q_sorted[:-1]]] if len(order) else order
        best_r[question[pick]], best_x[question[pick]] = res[pick], x[pick]
        ok = np.flatnonzero((count > 0) & (best_r <= RESIDUAL_TOL))
        # the forces of every balanced question at once: (Q', M, 3) on the target, zero on pad and removed rows
        _, pn, _, _, _, _, _, ft, _ = _forces(best_x[ok], B[ok], JT[ok], p0[ok], t0[ok], mu)
        f = pn[..., None] * tg.N[pi[ok]] + (tg.T[pi[ok]] @ ft[..., None])[..., 0]
        forces = dict(zip(ok.tolist(), f, strict=True))
        proven = set(question[fell].tolist()) - set(ok.tolist())  # (a balanced question is never proven to fall)
        self.proven += len(proven)
        out = []
        for q in range(len(questions)):
            if count[q] == 0:
                out.append(ConicResult(Status.INFEASIBLE, "no contacts left", {}))
            elif q in proven:
                out.append(ConicResult(Status.INFEASIBLE, PROVEN, {}))
            elif best_r[q] > RESIDUAL_TOL:
                out.append(ConicResult(Status.INFEASIBLE, f"no compliant equilibrium (residual {best_r[q]:.1e})", {}))
            else:  # each neighbour's points, group by group (a removed group's slots are all off)
                fq, on = forces[q], keep[q]
                by = {other: fq[a:b].copy() for other, a, b in self.spans[pi[q]] if on[a]}
                out.append(ConicResult(Status.FEASIBLE, "compliant equilibrium", by))
        return out

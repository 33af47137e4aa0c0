"""The elastic model over several bodies: can the blocks left after a removal all stay, together?

SUPP and support sets ask about one target at a time, every other block held
where it is. A pile does not hold its blocks there: when a removal lets one
block settle a little, the blocks resting on it follow, and a block that was
safe with its neighbours fixed can slide with them. Against MuJoCo, that is
most of what the plans from SUPP and support sets still disturb (docs/agreement.md,
"Agreement with physics").

This program is solvers.elastic's compliant contacts with every block of a
*free set* able to move at once. Each contact point between two blocks is a
linear spring, normal and tangential, compression-only, with Coulomb's law
capping its tangential force at mu times the normal one (a radial return onto
the friction disk). The unknowns are the small rigid displacements
delta_b = (d_b, s_b theta_b) of the free bodies (s_b their half diagonals);
a point's spring is stretched by the relative displacement of its two blocks
there (a block not free, or static, does not move). Every free body must
balance its weight:

    sum over its contact points of J_bi^T f_i(delta) = (0, 0, m_b g, 0, 0, 0)

scaled by m_b g, and solved in the least-squares sense (Levenberg-Marquardt,
analytic Jacobian) from the pre-loaded rest position and from a small settle;
without pre-load (no compliance, as in a container), also from the settle of
a stack of vertical springs (_stack_settle: there every spring starts at its
kink, and from the first two starts only the bottom tier bears).
No zero residual means some free block cannot stay.

Stiffness. As in solvers.elastic, a point yields ``compliance`` metres per
weight it carries: between a free block and a fixed one its stiffness is m g /
compliance of the free block, between two free blocks that of their reduced
mass m_a m_b / (m_a + m_b), which is how MuJoCo scales a soft contact (by the
effective mass it acts on). Pre-load: a point whose blocks overlap by o pushes
with stiffness * o before anything moves. Without a compliance (hand-written
scenes) there is no pre-load and the stiffness drops out of the answer; so
does the density of blocks without a mass (volume stands in for it: only
ratios of weights matter).

Help as observed. A pile that stands can still have no compliant
equilibrium in the model: pose noise, or a friction margin it does not
meet. The least-squares search then ends where the residual is least, and the
negated residual there is the least help, a constant wrench per block, that
balances the observed pile exactly (for one crate on a ramp, the distance from
its weight to the friction cone). Later checks keep that help and ask for no
more: what a block needed its neighbours for is still needed of them. (Holding
the worst blocks where they are instead lets their neighbours lean on them
without limit; on two hundred generated piles that let through 77 removals
that moved a block and 22 that moved one the plan still took, against 52 and
12 this way: docs/agreement.md.)

Cost. Blocks that touch one another only through fixed ones (static, or
held) balance independently, so each group that touches is its own search,
and its answer is remembered: a removal changes the group it was in, and the
next removal check asks the same of every other group (on a 28-block pile
that needs help as observed, 40 searches instead of 169). With the dense
normal equations the check over the piles of seeds 0-99 takes 82 s instead
of 513 s (docs/benchmarks.md).

Like the one-body model this is a local search: a residual it cannot bring to
zero is evidence, not proof, that the set cannot stay.
"""

from __future__ import annotations

from dataclasses import dataclass

import networkx as nx
import numpy as np
from scipy.linalg import cho_factor, cho_solve
from threadpoolctl import ThreadpoolController

from relscene.relations.contacts import Contact, plane_basis
from relscene.relations.rotation import skew
from relscene.relations.scene import Scene, id_key
from relscene.solvers.conic import RESIDUAL_TOL

GRAVITY = 9.81
# The normal equations are a few hundred wide: BLAS threads only contend, and
# with one process per core (batches, benchmarks) they slowed a plan tenfold.
_BLAS = ThreadpoolController()


@dataclass(frozen=True, eq=False)
class AssemblyResult:
    """Whether the free set stays; per free body its six equations' residuals (in its weights) and its displacement, at the end."""

    stays: bool
    unbalance: dict[str, np.ndarray]
    displacement: dict[str, np.ndarray]

    @property
    def residual(self) -> dict[str, float]:
        """Per free body the largest residual of its six equations."""
        return _largest(self.unbalance)

    @property
    def unbalanced(self) -> tuple[str, ...]:
        """The free bodies whose equations the best displacement leaves unbalanced, in id order."""
        return tuple(sorted((b for b, r in self.residual.items() if r > RESIDUAL_TOL), key=id_key))


@dataclass(frozen=True, eq=False)
class _Points:
    """Every contact point of a scene, as arrays (one row per point)."""

    a: tuple[str, ...]  # the block on the normal's tail side
    b: tuple[str, ...]  # the block the normal points into
    q: np.ndarray  # (m, 3) point in the world
    n: np.ndarray  # (m, 3) unit normal, from a into b
    t: np.ndarray  # (m, 3, 2) tangent basis
    overlap: np.ndarray  # (m,) metres, > 0 where the blocks overlap


def _points(contacts: tuple[Contact, ...]) -> _Points:
    a = tuple(c.a for c in contacts for _ in c.overlap)
    b = tuple(c.b for c in contacts for _ in c.overlap)
    if not contacts:
        return _Points(a, b, np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 3, 2)), np.zeros(0))
    q = np.concatenate([c.p_WC for c in contacts])
    n = np.concatenate([np.repeat(c.n_W[None], len(c.overlap), 0) for c in contacts])
    e1, e2 = plane_basis(n)
    overlap = np.maximum(np.concatenate([c.overlap for c in contacts]), 0.0)
    return _Points(a, b, q, n, np.stack([e1, e2], axis=2), overlap)


_DOF = np.arange(6)


def _touching(free: list, rows: list, P: _Points) -> list[tuple[tuple[str, ...], tuple[int, ...]]]:
    """The free blocks in groups that touch one another (through free blocks only), each with its contact rows.

    Groups come in the order of their first block in free, bodies in free's order.
    """
    graph = nx.Graph()
    graph.add_nodes_from(free)
    graph.add_edges_from((P.a[i], P.b[i]) for i in rows if P.a[i] in graph and P.b[i] in graph)
    order = {b: k for k, b in enumerate(free)}
    groups = sorted((sorted(c, key=order.__getitem__) for c in nx.connected_components(graph)), key=lambda c: order[c[0]])
    group_of = {b: k for k, c in enumerate(groups) for b in c}
    parts = [[] for _ in groups]
    for i in rows:
        parts[group_of[P.a[i] if P.a[i] in group_of else P.b[i]]].append(i)
    return [(tuple(c), tuple(part)) for c, part in zip(groups, parts, strict=True)]


def _stack_settle(n, ia, ib, k_pt, weight) -> np.ndarray:
    """A start where every block has sunk as a stack of vertical springs would: (6 len(weight),), vertical entries only.

    The points whose plane is within 60 degrees of horizontal are taken as vertical springs of stiffness k_pt n_z^2,
    all compressed; the blocks' vertical displacements z then solve the linear balance K z = -weight (least squares
    where a block bears on nothing). Without pre-load every spring of a stack starts at its kink (no force, no
    stiffness): from zero, or from every block sunk alike, only the bottom tier's springs bear, and the search stalled
    with containers of 40 cartons needing their whole weight as help. From this start every bearing spring is loaded.
    """
    nb = len(weight)
    up = np.abs(n[:, 2]) > 0.5
    kz = np.where(up, np.where(np.isfinite(k_pt), k_pt, 0.0) * n[:, 2] ** 2, 0.0)
    K = np.zeros((nb, nb))
    for i, j in ((ia, ia), (ib, ib)):
        on = i >= 0
        np.add.at(K, (i[on], j[on]), kz[on])
    on = (ia >= 0) & (ib >= 0)
    np.add.at(K, (ia[on], ib[on]), -kz[on])
    np.add.at(K, (ib[on], ia[on]), -kz[on])
    z = np.linalg.lstsq(K, -weight, rcond=None)[0]
    x = np.zeros(6 * nb)
    x[2::6] = z
    return x


def _largest(per_body: dict) -> dict[str, float]:
    """body -> the largest absolute component of its six-vector."""
    return {b: float(np.abs(v).max()) for b, v in per_body.items()}


def _stacked(per_body: dict, bodies) -> np.ndarray:
    """The six-vectors of bodies one after another, zeros for a body per_body lacks."""
    return np.concatenate([np.asarray(per_body.get(b, np.zeros(6))) for b in bodies])


def _levenberg_marquardt(residual, jacobian, x, max_iter: int = 300, stall: int = 10):
    """The point and the residual at the end of a Levenberg-Marquardt search from x (Marquardt's scaling).

    Ends when every equation is within RESIDUAL_TOL, after max_iter steps, or
    once the last stall accepted steps together have cut the squared residual
    by less than 1 %: a minimum that is not zero, the set cannot stay.
    The normal equations are dense: with 6 unknowns per block they are a few
    hundred wide for the piles the check is for, where LAPACK's Cholesky
    takes a fraction of a millisecond and a sparse factorisation's
    bookkeeping several.
    (scipy's MINPACK LM reached the same verdicts on 57 of 60 removals from
    piles of 6-30 blocks; on the other 3 the two local searches end in
    different minima.)
    """
    r = residual(x)
    cost = float(r @ r)
    J = jacobian(x)
    lam, nu = None, 2.0
    accepted = [cost]
    for _ in range(max_iter):
        if np.abs(r).max() <= RESIDUAL_TOL:
            break
        A = J.T @ J
        g = J.T @ r
        d = np.maximum(A.diagonal(), 1e-12)
        if lam is None:
            lam = 1e-3 * d.max()
        try:
            dx = -cho_solve(cho_factor(A + np.diag(lam * d), check_finite=False), g, check_finite=False)
        except np.linalg.LinAlgError:  # not positive definite even damped: damp harder
            lam, nu = lam * nu, nu * 2
            continue
        x_new = x + dx
        r_new = residual(x_new)
        cost_new = float(r_new @ r_new)
        if cost_new < cost:
            x, r, cost = x_new, r_new, cost_new
            J = jacobian(x)  # at the point residual was last called at: solve() reuses its work
            lam, nu = lam / 3.0, 2.0
            accepted.append(cost)
            if len(accepted) > stall and cost > 0.99 * accepted[-1 - stall]:
                break
        else:
            lam, nu = lam * nu, nu * 2
            if lam > 1e20:
                break
    return x, r


def _spring_forces(u, n, T, p0, k_pt, mu):
    """Forces on b at each point for relative displacements u (m, 3), and their (m, 3, 3) derivatives by u.

    n (m, 3) normals from a into b, T (m, 3, 2) tangent bases, p0 (m,) pre-load
    (in compliance units), k_pt (m,) the points' stiffnesses, mu the friction factor.
    """
    gap = p0 - np.einsum("mi,mi->m", n, u)
    pressed = gap > 0
    p = k_pt * np.where(pressed, gap, 0.0)
    trial = -k_pt[:, None] * np.einsum("mik,mi->mk", T, u)
    norm = np.linalg.norm(trial, axis=1)
    cap = mu * p
    slide = norm > cap
    safe = np.where(norm > 0, norm, 1.0)
    ft = np.where(slide[:, None], trial * (cap / safe)[:, None], trial)
    f = p[:, None] * n + np.einsum("mik,mk->mi", T, ft)
    dp = np.where(pressed[:, None], -k_pt[:, None] * n, 0.0)  # (m, 3)
    dtrial = -k_pt[:, None, None] * np.transpose(T, (0, 2, 1))  # (m, 2, 3)
    v = trial / safe[:, None]
    proj = np.eye(2)[None] - np.einsum("mk,ml->mkl", v, v)
    dslide = np.einsum("mk,mj->mkj", v, mu * dp) + (cap / safe)[:, None, None] * np.einsum("mkl,mlj->mkj", proj, dtrial)
    dft = np.where(slide[:, None, None], dslide, dtrial)
    df = np.einsum("mi,mj->mij", n, dp) + np.einsum("mik,mkj->mij", T, dft)
    return f, df


class Assembly:
    """A scene's blocks and contact points, for compliant equilibria of any free set of its blocks."""

    def __init__(self, scene: Scene, contacts: tuple[Contact, ...], mu: float, overlap_preload: bool = True):
        """overlap_preload=False: springs start unloaded whatever the overlaps (poses not exact to the micrometre)."""
        self.mu = mu
        self.static = scene.static_ids
        self.pts = _points(contacts)
        exact = overlap_preload and scene.compliance
        self.preload = self.pts.overlap / scene.compliance if exact else np.zeros(len(self.pts.overlap))
        blocks = {b.id: b for b in scene.blocks if not b.static}
        self.mass = {k: (b.mass if b.mass else b.volume) for k, b in blocks.items()}
        self.centre = {k: b.p_WB for k, b in blocks.items()}
        self.scale = {k: float(np.linalg.norm(b.half)) for k, b in blocks.items()}
        self._memo = {}  # (bodies, rows, help, start) of a group that touches -> its solution

    def solve(self, free, present=None, helps=None, start=None) -> AssemblyResult:
        """Can the blocks in free stay, the rest of present (default: free) and the static blocks held?

        helps: body -> a constant wrench (six scaled equations) added to its
        balance; start: body -> a displacement to search from first.
        Free blocks that touch only through fixed ones balance independently:
        each group that touches is solved on its own, and remembered, since
        a removal elsewhere in the pile leaves its question as it was.
        """
        free = sorted(set(free), key=id_key)
        present = set(free if present is None else present) | set(free) | set(self.static)
        P = self.pts
        inside = set(free)
        rows = [i for i, (a, b) in enumerate(zip(P.a, P.b, strict=True)) if a in present and b in present and (a in inside or b in inside)]
        unbalance, displacement = {}, {}
        for bodies, part in _touching(free, rows, P):
            extra = _stacked(helps or {}, bodies)
            x0 = _stacked(start, bodies) if start else None
            key = (bodies, part, extra.tobytes(), None if x0 is None else x0.tobytes())
            if key not in self._memo:
                self._memo[key] = self._solve_touching(list(bodies), part, extra, x0)
            u, d = self._memo[key]
            unbalance.update(u)
            displacement.update(d)
        stays = all(r <= RESIDUAL_TOL for r in _largest(unbalance).values())
        return AssemblyResult(stays, {b: unbalance[b] for b in free}, {b: displacement[b] for b in free})

    def _solve_touching(self, free: list, rows: tuple, extra: np.ndarray, x0: np.ndarray | None) -> tuple[dict, dict]:
        """(residuals, displacements) of free blocks that touch one another, or one block, over their contact rows.

        extra: their help, stacked; x0: a stacked displacement to search from first (or None).
        """
        idx = {b: k for k, b in enumerate(free)}
        P = self.pts
        if not rows:  # touching nothing: it falls with its weight unbalanced, less any help
            fall = np.array([0.0, 0.0, -1.0, 0.0, 0.0, 0.0])
            return {b: fall + extra[6 * k : 6 * k + 6] for k, b in enumerate(free)}, {b: np.zeros(6) for b in free}
        rows = np.asarray(rows)
        n, T, q, p0 = P.n[rows], P.t[rows], P.q[rows], self.preload[rows]
        ia = np.array([idx.get(P.a[i], -1) for i in rows])
        ib = np.array([idx.get(P.b[i], -1) for i in rows])
        weight = np.array([self.mass[b] * GRAVITY for b in free])
        m = len(rows)

        def side(ix):  # (m, 3, 6) map from a body's scaled displacement to the point's, zero where not free
            A = np.zeros((m, 3, 6))
            on = ix >= 0
            centre = np.array([self.centre[free[k]] for k in ix[on]]).reshape(-1, 3)
            s = np.array([self.scale[free[k]] for k in ix[on]])
            A[on, :, :3] = np.eye(3)
            A[on, :, 3:] = -skew(q[on] - centre) / s[:, None, None]
            return A

        Aa, Ab = side(ia), side(ib)
        AaT, AbT = Aa.transpose(0, 2, 1), Ab.transpose(0, 2, 1)
        wa = np.where(ia >= 0, np.array([weight[k] for k in np.maximum(ia, 0)]), np.inf)
        wb = np.where(ib >= 0, np.array([weight[k] for k in np.maximum(ib, 0)]), np.inf)
        k_pt = 1.0 / (1.0 / wa + 1.0 / wb)  # the reduced weight; a block not free has an infinite one
        mu = self.mu
        nv = 6 * len(free)
        gravity = np.zeros(nv)
        gravity[2::6] = -weight
        scale = np.repeat(weight, 6)

        def relative(x):  # (m, 3) displacement of b relative to a at each point (compliance units)
            X = x.reshape(-1, 6)
            ub = np.einsum("mij,mj->mi", Ab, X[np.maximum(ib, 0)])
            ua = np.einsum("mij,mj->mi", Aa, X[np.maximum(ia, 0)])
            return ub - ua

        def local(u):  # forces on b at each point, and their (m, 3, 3) derivatives by u
            return _spring_forces(u, n, T, p0, k_pt, mu)

        last = {}  # the point residual saw last, and the force derivatives there, for jacobian at the same point

        def residual(x):
            f, df = local(relative(x))
            last.update(x=x, df=df)
            g = np.zeros((len(free), 6))
            np.add.at(g, ib[ib >= 0], np.einsum("mij,mi->mj", Ab[ib >= 0], f[ib >= 0]))
            np.add.at(g, ia[ia >= 0], -np.einsum("mij,mi->mj", Aa[ia >= 0], f[ia >= 0]))
            return (g.ravel() + gravity) / scale + extra

        def jacobian(x):  # a point couples only its two blocks: 6 x 6 blocks summed into the dense matrix
            df = last["df"] if last.get("x") is x else local(relative(x))[1]
            flat, vals = [], []
            dfA = {"b": df @ Ab, "a": df @ Aa}  # (m, 3, 6): the point's force by each body's displacement
            for rs, Ar, jr in ((1.0, AbT, ib), (-1.0, AaT, ia)):
                for cs, c, jc in ((1.0, "b", ib), (-1.0, "a", ia)):
                    on = (jr >= 0) & (jc >= 0)
                    blocks = (rs * cs) * (Ar[on] @ dfA[c][on])
                    r_ix = (6 * jr[on])[:, None, None] + _DOF[None, :, None]
                    c_ix = (6 * jc[on])[:, None, None] + _DOF[None, None, :]
                    flat.append(np.broadcast_to(r_ix * nv + c_ix, blocks.shape).ravel())
                    vals.append(blocks.ravel())
            J = np.bincount(np.concatenate(flat), np.concatenate(vals), minlength=nv * nv).reshape(nv, nv)
            return J / scale[:, None]

        best = None
        settle = np.zeros(nv)
        settle[2::6] = -1.0
        starts = [np.zeros(nv), settle]
        if not p0.any():  # no pre-load: every spring starts at its kink, and a stack bears from its own settle
            starts.append(_stack_settle(n, ia, ib, k_pt, weight))
        if x0 is not None:
            starts.insert(0, x0)
        for x0 in starts:
            with _BLAS.limit(limits=1, user_api="blas"):
                x, fun = _levenberg_marquardt(residual, jacobian, x0)
            r = float(np.abs(fun).max())
            if best is None or r < best[0]:
                best = (r, x, fun)
            if r <= RESIDUAL_TOL:
                break
        _, x, fun = best
        X, F = x.reshape(-1, 6), fun.reshape(-1, 6)
        X.flags.writeable = F.flags.writeable = False  # remembered: shared by every result that asks again
        return {b: F[k] for k, b in enumerate(free)}, {b: X[k] for k, b in enumerate(free)}

    def point_forces(self, displacement: dict) -> np.ndarray:
        """(m, 3) force on each contact point's b side (newtons, or volume-weights), the blocks displaced as given.

        displacement: body -> its scaled six-vector (AssemblyResult.displacement);
        a body it lacks (static, held) does not move.
        """
        P = self.pts
        if not len(P.q):
            return np.zeros((0, 3))

        def move(ids):
            u = np.zeros((len(ids), 3))
            for i, b in enumerate(ids):
                if b in displacement:
                    x = displacement[b]
                    u[i] = x[:3] + np.cross(x[3:] / self.scale[b], P.q[i] - self.centre[b])
            return u

        weight = np.array([[self.mass[b] * GRAVITY if b in displacement else np.inf for b in side] for side in (P.a, P.b)])
        k_pt = 1.0 / (1.0 / weight[0] + 1.0 / weight[1])
        f, _ = _spring_forces(move(P.b) - move(P.a), P.n, P.t, self.preload, k_pt, self.mu)
        return f

    def as_observed(self, movable) -> Observed:
        """The least help that balances every block of movable, all free, as observed (none if they stay).

        Pose noise, or too little friction (less any margin), can leave the
        observed pile without a compliant equilibrium, though it stands. The
        least-squares search then ends at the displacement that leaves the
        least residual; the negated residual is the help each block needed, a
        constant wrench that later checks keep (docs/method.md, "Pile check").
        """
        result = self.solve(movable)
        return Observed({} if result.stays else {b: -f for b, f in result.unbalance.items()}, result.displacement)

    def removal_stays(self, present, block, observed: Observed | None = None) -> AssemblyResult:
        """Taking block (an id, or a tuple of ids taken at once) out of present: do the other present movable blocks, all free, stay?"""
        gone = {block} if isinstance(block, str) else set(block)
        rest = [b for b in present if b not in gone and b not in self.static]
        if observed is None:
            return self.solve(rest)
        return self.solve(rest, helps=observed.help, start=observed.displacement)


@dataclass(frozen=True, eq=False)
class Observed:
    """The observed pile's balance: per block the help it needs (six scaled equations) and its displacement."""

    help: dict
    displacement: dict

    @property
    def helped(self) -> dict[str, float]:
        """id -> the largest of its help's six components, in its weights, for blocks needing more than RESIDUAL_TOL."""
        size = _largest(self.help)
        return {b: size[b] for b in sorted(size, key=id_key) if size[b] > RESIDUAL_TOL}


@dataclass(frozen=True, eq=False)
class PileLoad:
    """The contact forces that a pile's own weight puts on its blocks, every movable block free (no overlap pre-load).

    forces : one (k, 3) array per contact (in the contacts' order), the force on
        its b block at each point, in newtons (volume-weights for blocks without a mass)
    weight : block id -> its weight in the same unit
    unbalanced : the blocks the least-squares search left unbalanced (pose noise,
        too little friction); their forces are those at the least residual
    """

    forces: tuple[np.ndarray, ...]
    weight: dict
    unbalanced: tuple[str, ...]


def pile_load(scene: Scene, contacts: tuple[Contact, ...], mu: float) -> PileLoad:
    """Solve the whole pile's compliant equilibrium under gravity from unloaded springs, and read its contact forces.

    The springs start unloaded whatever the overlaps, so poses good to a
    millimetre give the forces that poses good to a micrometre would: this is
    the pre-load of poses from a camera (solvers.elastic, "Pre-load").
    """
    assembly = Assembly(scene, contacts, mu, overlap_preload=False)
    result = assembly.solve(scene.movable_ids)
    f = assembly.point_forces(result.displacement)
    ends = np.cumsum([len(c.overlap) for c in contacts])
    parts = tuple(np.split(f, ends[:-1])) if len(contacts) else ()
    weight = {b: m * GRAVITY for b, m in assembly.mass.items()}
    return PileLoad(parts, weight, result.unbalanced)

"""The elastic model: the contact forces that the target's own small motion under its weight produces.

The convex models accept any force system in the friction cones that balances
the target's weight. That includes *self-stress*: two neighbours squeezing the
target, or a block above pressing it down, so hard that friction carries it.
Blocks that merely rest on each other hold no such pre-load: in physics (MuJoCo
and real piles) a contact pushes only where the target, settling under its
own weight, presses into it. Against MuJoCo, most of the cone model's misses
were such forces (see docs/agreement.md).

This model makes contacts compliant, as physics does. Every force point is a
linear spring, normal and tangential, of one stiffness 1 / compliance (only
its ratio to the pre-load matters), compression-only, with Coulomb's law
capping the tangential force at mu_max times the normal one (beyond, the
point slides and friction is that cap, against the slip). The target's small
rigid displacement delta = (d, theta) must make the springs balance its
weight:

    sum_i J_i^T f_i(delta) = (0, 0, 1, 0, 0, 0),   J_i = [I, -[r_i]x]

Pre-load. Where the scene gives its ``compliance`` (metres a contact point
yields per target weight it carries), a point whose blocks overlap by o pushes
with o / compliance target weights before the target moves
(ForceGroup.preload). That is how a pile wedges a block
between its neighbours: the weight of the blocks above, stored in the
contacts' overlaps, presses it from the sides and friction carries it. The
elastic model without pre-load (no compliance) lets a contact push only where
the target, settling under its own weight, presses into it; against MuJoCo
piles it over-predicts support (docs/agreement.md). Only the
pre-load's ratio to the target's weight matters, so compliance is per unit
weight: MuJoCo's soft contacts yield the same under any mass. Tangential
springs start unloaded.

Pre-load from the pile's equilibrium. Overlaps of micrometres exist only in
simulator output; poses from a camera turn them into noise. For those
(a scene with ``uncertainty``, relscene.analysis.preload_mode) the pre-load
is computed instead: the whole pile's compliant equilibrium under gravity,
every movable block free and every spring unloaded at the written poses
(solvers.assembly.pile_load), and each point starts with the force it
carries there, normal (ForceGroup.preload) and tangential
(ForceGroup.preload_t, projected on the point's tangent basis), so that the
target balances at zero displacement with all neighbours present
(docs/perception.md). Springs per point, not per contact, is how MuJoCo's
contacts behave: at the written poses of its piles, its normal force over the
overlap, per point of our contact sets, is about the same for faces (4
points), edges (2) and vertices (1), within 10 % (physics.mjcf.POINT_COMPLIANCE).

f_i(delta) is continuous and piecewise smooth (the tangential trial force is
projected back onto the friction disk, a radial return), so the six equations
are solved in the least-squares sense (scipy's Levenberg-Marquardt) from a few
starting displacements. No zero residual means the target cannot stay: it
tips, slides or falls. (solvers.elastic_batch solves the same equations for
every question of a scene at once, the default; this solver is
``--elastic-solver minpack``.) Like Ipopt, this is a local search: its "no solution"
is not a proof, and the observed scene is checked first (solvers.supp).
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import least_squares

from relscene.relations.rotation import skew
from relscene.solvers.conic import RESIDUAL_TOL, ConicResult, Status, _basis
from relscene.solvers.problem import TargetProblem

WEIGHT = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])  # generalised force the contacts must supply


class ElasticProgram:
    """One target's compliant-contact equilibrium, solved per set of removed neighbours."""

    def __init__(self, problem: TargetProblem, mu_max: float):
        self.problem, self.mu_max = problem, mu_max
        self.points = []  # (other, J (3, 6), n (3,), T (3, 2))
        s = problem.scale
        for g in problem.groups:
            e1, e2 = _basis(g.n)
            T = np.column_stack([e1, e2])
            t0 = np.zeros((len(g.r), 2)) if g.preload_t is None else g.preload_t @ T
            for r, p0, q0 in zip(g.r, g.preload, t0, strict=True):
                # theta scaled by the target's size keeps the 6x6 systems well conditioned
                J = np.hstack([np.eye(3), -skew(r) * s])
                self.points.append((g.other, J, g.n, T, float(p0), q0))

    def solve(self, removed: frozenset[str] = frozenset()) -> ConicResult:
        pts = [p for p in self.points if p[0] not in removed]
        if not pts:
            return ConicResult(Status.INFEASIBLE, "no contacts left", {})
        J = np.stack([p[1] for p in pts])  # (m, 3, 6)
        N = np.stack([p[2] for p in pts])  # (m, 3)
        T = np.stack([p[3] for p in pts])  # (m, 3, 2)
        p0 = np.array([p[4] for p in pts])  # (m,) pre-load
        t0 = np.stack([p[5] for p in pts])  # (m, 2) tangential pre-load
        B = np.einsum("mi,mij->mj", N, J)  # compression p_i = p0_i - B_i . delta
        JT = np.einsum("mik,mij->mkj", T, J)  # elastic tangential force -JT_i . delta
        mu = self.mu_max

        def point_forces(delta):
            p = np.maximum(0.0, p0 - B @ delta)
            trial = t0 - np.einsum("mkj,j->mk", JT, delta)  # elastic tangential force
            norm = np.linalg.norm(trial, axis=1)
            cap = mu * p
            scale = np.where(norm > cap, cap / np.where(norm > 0, norm, 1.0), 1.0)  # radial return onto the disk
            return p, trial * scale[:, None]

        def residual(delta):
            p, ft = point_forces(delta)
            f = p[:, None] * N + np.einsum("mik,mk->mi", T, ft)
            return np.einsum("mij,mi->j", J, f) - WEIGHT

        def jacobian(delta):
            pressed = (p0 - B @ delta) > 0
            p = np.where(pressed, p0 - B @ delta, 0.0)
            dp = np.where(pressed[:, None], -B, 0.0)  # (m, 6)
            trial = t0 - np.einsum("mkj,j->mk", JT, delta)
            dtrial = -JT  # (m, 2, 6)
            norm = np.linalg.norm(trial, axis=1)
            cap = mu * p
            slide = norm > cap
            safe = np.where(norm > 0, norm, 1.0)
            u = trial / safe[:, None]
            # sliding: ft = cap u; d ft = u d cap + cap / |trial| (I - u u^T) d trial
            proj = np.eye(2)[None] - np.einsum("mk,ml->mkl", u, u)
            dslide = np.einsum("mk,mj->mkj", u, mu * dp) + (cap / safe)[:, None, None] * np.einsum("mkl,mlj->mkj", proj, dtrial)
            dft = np.where(slide[:, None, None], dslide, dtrial)
            df = np.einsum("mi,mj->mij", N, dp) + np.einsum("mik,mkj->mij", T, dft)  # (m, 3, 6)
            return np.einsum("mik,mij->kj", J, df)

        best = None
        starts = ([np.zeros(6)] if p0.any() or t0.any() else []) + [s / len(pts) for s in _STARTS]
        for start in starts:
            sol = least_squares(residual, start, jac=jacobian, method="lm", xtol=1e-14, ftol=1e-14, gtol=1e-14, max_nfev=400)
            r = float(np.abs(sol.fun).max())
            if best is None or r < best[0]:
                best = (r, sol.x)
            if r <= RESIDUAL_TOL:
                break
        r, delta = best
        if r > RESIDUAL_TOL:
            return ConicResult(Status.INFEASIBLE, f"no compliant equilibrium (residual {r:.1e})", {})
        p, ft = point_forces(delta)
        forces: dict[str, list] = {}
        for i, (other, _, n, Ti, _, _) in enumerate(pts):
            forces.setdefault(other, []).append(p[i] * n + Ti @ ft[i])
        return ConicResult(Status.FEASIBLE, "compliant equilibrium", {k: np.array(v) for k, v in forces.items()})


# starting displacements: straight down, then down with a small turn about each horizontal axis
_STARTS = [
    np.array([0, 0, -1.0, 0, 0, 0]),
    np.array([0, 0, -1.0, 0.3, 0, 0]),
    np.array([0, 0, -1.0, 0, 0.3, 0]),
    np.array([0, 0, -1.0, -0.3, 0, 0]),
    np.array([0, 0, -1.0, 0, -0.3, 0]),
]

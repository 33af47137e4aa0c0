"""Convex equilibrium programs, solved exactly as SOCPs with Clarabel.

Two models share this code:

* ``cone`` -- every force point carries a force inside its Coulomb cone around
  the separating plane's normal into X (normal >= 0, |tangential| <= mu_max *
  normal), whatever the ACT label.
* ``relaxation`` -- the convex hull of the paper's model, point by point: the
  Coulomb cone for case (a), the vertical ray (0, 0, -w), w >= 0, for case (b),
  the horizontal ray for case (c) (the plane normal made horizontal,
  solvers.problem.ray_direction). Dropping only the paper's one-friction-angle-per-
  group coupling, its feasible set contains the paper's: its infeasibility
  proves that the paper's program has no solution.

Where the two models differ: the cone contains the paper's forces for (a) always,
for (c) whenever mu_max >= tan 1 deg (the horizontal push is within 1 deg of
the normal, the bound within which a plane counts as vertical), and for (b) only where the
plane is within atan(mu_max) of horizontal, since a vertical push on a plane
tilted more steeply lies outside its friction cone. So the plain cone model is a
certificate for the paper's model only without steep (b) planes; the relaxation
is one everywhere, and relscene certifies with it.

The program minimises the total friction force subject to equilibrium (see
solve_conic), so its solution uses friction only where needed: often already a
solution of the paper's program, otherwise a good warm start for Ipopt.

Tolerance (solvers.tolerances): a target stays if forces in the model's sets
meet the equilibrium equations to within RESIDUAL_TOL, as Ipopt's path judges.
The exact program (equations met exactly) decides first; where it is
infeasible but its certificate cannot rule out a residual below FIRM_MARGIN,
the tolerant form (ConicProgram.solve_tolerant: the largest residual
minimised) decides, and a stay found only so is marginal.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum
from typing import TYPE_CHECKING

import numpy as np

from relscene.relations.contacts import plane_basis
from relscene.solvers.problem import GroupKind, TargetProblem, ray_direction
from relscene.solvers.tolerances import CONSISTENCY_CUT, FIRM_MARGIN, MARGINAL_TOL, RESIDUAL_TOL

if TYPE_CHECKING:
    from scipy import sparse

TOLERANT_WEIGHT = 1e3  # tolerant form: cost of a unit of residual against a unit of friction (residual first)
GRAVITY_W = np.array([0.0, 0.0, -1.0])  # the unit weight of the target, at its centroid


class Status(StrEnum):
    FEASIBLE = "feasible"
    INFEASIBLE = "infeasible"
    UNKNOWN = "unknown"


@dataclass(frozen=True, eq=False)
class ConicResult:
    """Outcome of one convex program.

    forces : dict neighbour -> (k, 3) forces on the target at its force points (FEASIBLE only)
    solver_status : Clarabel's status text
    margin : float, INFEASIBLE: a lower bound on the largest equilibrium residual any forces in the
        model leave (weights; 0 when no bound is known, inf when none can balance it)
    residual : float, FEASIBLE: the largest equilibrium residual the forces leave
    marginal : bool, FEASIBLE only by the tolerance (the exact program is infeasible)
    """

    status: Status
    solver_status: str
    forces: dict
    margin: float = 0.0
    residual: float = math.nan
    marginal: bool = False


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b over the last axis, broadcast: numpy.cross's arithmetic, bit for bit, without its per-call overhead."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = a1 * b2 - a2 * b1
    out[..., 1] = a2 * b0 - a0 * b2
    out[..., 2] = a0 * b1 - a1 * b0
    return out


def _basis(n: np.ndarray):
    """Unit tangents e1, e2 of the plane with normal n (3,), as the contact code frames it."""
    e1, e2 = plane_basis(n[None])
    return e1[0], e2[0]


_SETTINGS = None


def _settings():
    global _SETTINGS
    if _SETTINGS is None:
        import clarabel  # here and in solve: the CLI starts without it (--help, generate, plan's start-up)

        s = clarabel.DefaultSettings()
        s.verbose = False
        _SETTINGS = s
    return _SETTINGS


class ConicProgram:
    """One target's convex program, set up once and solved per set of removed neighbours.

    model : "cone" or "relaxation" (see the module docstring).

    Variables per force point: (fn, t1, t2) in the frame (n, e1, e2) of its
    plane for a Coulomb cone, one magnitude for a ray. The relaxation also
    minimises the total friction, sum_j ||t_j||, through epigraph variables
    tau_j >= ||t_j|| (a second cone per point), so that friction appears only
    where equilibrium needs it and a solution mostly has one friction direction
    per group, as the paper's program wants. A 1e-6 * ||x||^2 regulariser keeps
    every optimum unique and bounded.
    """

    def __init__(self, problem: TargetProblem, model: str, mu_max: float):
        if model not in ("cone", "relaxation"):
            raise ValueError(f"unknown convex model {model!r}")
        self.problem, self.mu_max = problem, mu_max
        self.min_friction = model == "relaxation"
        self.parts = []  # per group: (other, coulomb, maps (k, 3, m), columns (6, k * m))
        groups = problem.groups
        if not groups:
            return
        E1, E2 = plane_basis(np.array([g.n for g in groups]))  # every group's tangents at once (the same numbers as _basis)
        for g, e1, e2 in zip(groups, E1, E2, strict=True):
            coulomb = model == "cone" or g.kind == GroupKind.X_ACTS
            if coulomb:
                M = np.column_stack([g.n, e1, e2])
            else:
                M = ray_direction(g)[:, None]
            k, m = len(g.r), M.shape[1]
            torque = cross(g.r[:, None, :], M.T[None, :, :])  # (k, m, 3)
            cols = np.empty((6, k * m))
            cols[:3] = np.tile(M, (1, k))
            cols[3:] = torque.reshape(k * m, 3).T / problem.scale
            self.parts.append((g.other, coulomb, k, M, cols))

    def decide(self, removed: frozenset[str] = frozenset()) -> ConicResult:
        """Whether the target stays with ``removed`` gone, judged with RESIDUAL_TOL (solvers.tolerances).

        The exact program first; where it is infeasible without a firm margin, the tolerant form.
        """
        exact = self.solve(removed)
        if exact.status == Status.FEASIBLE or exact.margin > FIRM_MARGIN:
            return exact
        tolerant = self.solve_tolerant(removed)
        if tolerant.status == Status.UNKNOWN:  # the exact answer stands
            return exact
        if tolerant.status == Status.FEASIBLE and exact.status == Status.INFEASIBLE:  # exactly infeasible: only the tolerance holds it
            return ConicResult(Status.FEASIBLE, tolerant.solver_status, tolerant.forces, residual=tolerant.residual, marginal=True)
        return tolerant

    def _cone_rows(self, row, rows_i, cols_i, vals, cones, ray_cols, soc_cols, nvar, n_soc) -> int:
        """Append the rows and cones of the contact forces from row on; returns the next row.

        Rays (vertical or normal forces) >= 0, and one second-order cone (head, t1, t2)
        per Coulomb point: the friction cone (mu_max fn, t1, t2), and with
        min_friction the epigraph (tau, t1, t2) of the columns after nvar.
        """
        import clarabel

        if len(ray_cols):
            rows_i.append(row + np.arange(len(ray_cols)))
            cols_i.append(ray_cols)
            vals.append(-np.ones(len(ray_cols)))
            row += len(ray_cols)
            cones.append(clarabel.NonnegativeConeT(len(ray_cols)))
        heads = [(soc_cols, self.mu_max)] + ([(nvar + np.arange(len(soc_cols)), 1.0)] if n_soc else [])
        for head_cols, head_scale in heads:
            q = len(soc_cols)
            base = row + 3 * np.arange(q)
            rows_i += [base, base + 1, base + 2]
            cols_i += [head_cols, soc_cols + 1, soc_cols + 2]
            vals += [np.full(q, -head_scale), -np.ones(q), -np.ones(q)]
            row += 3 * q
            cones += [clarabel.SecondOrderConeT(3)] * q
        return row

    def _equations(self, removed: frozenset[str]):
        """The force groups left with removed gone, and their six equilibrium equations A_eq x = b_eq (None if none left)."""
        parts = [p for p in self.parts if p[0] not in removed]
        if not parts:
            return parts, None, None
        return parts, np.hstack([p[4] for p in parts]), np.concatenate([-GRAVITY_W, np.zeros(3)])

    def solve(self, removed: frozenset[str] = frozenset()) -> ConicResult:
        """Whether the target can be in equilibrium with ``removed`` neighbours gone (equations met exactly)."""
        import clarabel
        from scipy import sparse

        parts, A_eq, b_eq = self._equations(removed)
        if not parts:
            return ConicResult(Status.INFEASIBLE, "no contacts left", {}, margin=math.inf)
        nvar = A_eq.shape[1]

        # The six equilibrium equations are often dependent (all force points on
        # one line, say). Where they are inconsistent even without cones, linear
        # algebra alone proves infeasibility; otherwise keep an independent set
        # of rows, which interior-point solvers need to converge.
        U, S, Vt = np.linalg.svd(A_eq, full_matrices=False)
        rank = int(np.sum(S > CONSISTENCY_CUT * S.max()))
        coeff = U[:, :rank].T @ b_eq
        gap = float(np.linalg.norm(b_eq - U[:, :rank] @ coeff))
        if gap > RESIDUAL_TOL:
            # forces of norm F reach at most F * CONSISTENCY_CUT * S.max() along the dropped directions
            limit = RESIDUAL_TOL / (CONSISTENCY_CUT * S.max())
            # the 2-norm gap bounds the largest of six residuals from below by gap / sqrt(6), less what forces below limit reach
            margin = max(0.0, (gap - RESIDUAL_TOL) / math.sqrt(6))
            return ConicResult(
                Status.INFEASIBLE, f"equilibrium equations inconsistent for forces up to {limit:.0e} weights", {}, margin=margin
            )

        starts, ray_cols, soc_cols = _columns(parts)
        n_soc = len(soc_cols) if self.min_friction else 0
        ntot = nvar + n_soc

        rows_i, cols_i, vals = [], [], []
        dense = S[:rank, None] * Vt[:rank]
        r_eq, c_eq = np.indices(dense.shape)
        rows_i.append(r_eq.ravel())
        cols_i.append(c_eq.ravel())
        vals.append(dense.ravel())
        cones = [clarabel.ZeroConeT(rank)]
        row = self._cone_rows(rank, rows_i, cols_i, vals, cones, ray_cols, soc_cols, nvar, n_soc)
        A = _csc(np.concatenate(vals), np.concatenate(rows_i), np.concatenate(cols_i), (row, ntot))
        b = np.zeros(row)
        b[:rank] = coeff
        diagonal = np.arange(nvar)  # the regulariser 1e-6 * ||x||^2 on the force variables, none on the epigraphs
        P = sparse.csc_matrix((np.full(nvar, 1e-6), diagonal, np.concatenate([diagonal, np.full(n_soc + 1, nvar)])), shape=(ntot, ntot))
        q_obj = np.concatenate([np.zeros(nvar), np.ones(n_soc)])
        sol = clarabel.DefaultSolver(P, q_obj, A, b, cones, _settings()).solve()
        status_text = str(sol.status)
        if sol.status in (clarabel.SolverStatus.PrimalInfeasible, clarabel.SolverStatus.AlmostPrimalInfeasible):
            # Farkas ray z (A^T z = 0, b^T z = -1, z in the dual cones): changing the equations' right side by d
            # (|d| <= t each) changes b^T z by at most sqrt(6) t |z_eq|, so no forces reach a residual below the margin
            z = np.array(sol.z)
            norm = math.sqrt(6) * float(np.linalg.norm(z[:rank]))
            margin = -float(b @ z) / norm if norm > 0 and sol.status == clarabel.SolverStatus.PrimalInfeasible else 0.0
            return ConicResult(Status.INFEASIBLE, status_text, {}, margin=max(margin, 0.0))
        if sol.status not in (clarabel.SolverStatus.Solved, clarabel.SolverStatus.AlmostSolved):
            return ConicResult(Status.UNKNOWN, status_text, {})
        x = np.array(sol.x)[:nvar]
        r = float(np.abs(A_eq @ x - b_eq).max())
        if r > RESIDUAL_TOL:
            return ConicResult(Status.UNKNOWN, status_text + " (residual too large)", {})
        return ConicResult(Status.FEASIBLE, status_text, self._forces(parts, starts, x), residual=r)

    @staticmethod
    def _forces(parts, starts, x) -> dict:
        forces = {}
        for s0, (other, _, k, M, _) in zip(starts[:-1], parts, strict=True):
            m = M.shape[1]
            forces[other] = x[s0 : s0 + k * m].reshape(k, m) @ M.T
        return forces

    def solve_tolerant(self, removed: frozenset[str] = frozenset()) -> ConicResult:
        """The tolerant form: the smallest largest-equilibrium-residual t any forces in the model reach.

        minimise TOLERANT_WEIGHT t (+ the total friction with the relaxation) subject to
        -t <= A_eq x - b_eq <= t and the cones. FEASIBLE (marginal) when t <= RESIDUAL_TOL,
        INFEASIBLE with margin t otherwise.
        """
        import clarabel
        from scipy import sparse

        parts, A_eq, b_eq = self._equations(removed)
        if not parts:
            return ConicResult(Status.INFEASIBLE, "no contacts left", {}, margin=math.inf)
        nvar = A_eq.shape[1]
        starts, ray_cols, soc_cols = _columns(parts)
        n_soc = len(soc_cols) if self.min_friction else 0
        t_col = nvar + n_soc
        ntot = t_col + 1
        # rows: A_eq x - t <= b_eq and -A_eq x - t <= -b_eq (12), rays >= 0, one cone per Coulomb point (and epigraph)
        r_box, c_box = np.indices((6, nvar))
        rows_i = [r_box.ravel(), 6 + r_box.ravel(), np.arange(12)]
        cols_i = [c_box.ravel(), c_box.ravel(), np.full(12, t_col)]
        vals = [A_eq.ravel(), -A_eq.ravel(), -np.ones(12)]
        cones = [clarabel.NonnegativeConeT(12)]
        row = self._cone_rows(12, rows_i, cols_i, vals, cones, ray_cols, soc_cols, nvar, n_soc)
        A = _csc(np.concatenate(vals), np.concatenate(rows_i), np.concatenate(cols_i), (row, ntot))
        b = np.zeros(row)
        b[:12] = np.concatenate([b_eq, -b_eq])
        P = sparse.diags(np.concatenate([np.full(nvar, 1e-6), np.zeros(n_soc + 1)]), format="csc")
        q_obj = np.concatenate([np.zeros(nvar), np.ones(n_soc), [TOLERANT_WEIGHT]])
        sol = clarabel.DefaultSolver(P, q_obj, A, b, cones, _settings()).solve()
        status_text = str(sol.status)
        if sol.status not in (clarabel.SolverStatus.Solved, clarabel.SolverStatus.AlmostSolved):
            return ConicResult(Status.UNKNOWN, "tolerant form: " + status_text, {})
        x = np.array(sol.x)
        r = float(np.abs(A_eq @ x[:nvar] - b_eq).max())
        if r > RESIDUAL_TOL:
            return ConicResult(Status.INFEASIBLE, f"no forces balance it to within {RESIDUAL_TOL:g} (best residual {r:.1e})", {}, margin=r)
        marginal = r > MARGINAL_TOL
        text = f"balanced only by the tolerance (residual {r:.1e} <= {RESIDUAL_TOL:g})" if marginal else f"tolerant form: residual {r:.1e}"
        return ConicResult(Status.FEASIBLE, text, self._forces(parts, starts, x[:nvar]), residual=r, marginal=marginal)


def _columns(parts):
    """(start column of each part, ray columns, Coulomb-point columns) of the force vector of these parts."""
    starts = np.cumsum([0] + [p[2] * p[3].shape[1] for p in parts])
    rays = [np.arange(s0, s0 + p[2]) for s0, p in zip(starts[:-1], parts, strict=True) if not p[1]]
    socs = [np.arange(s0, s0 + 3 * p[2], 3) for s0, p in zip(starts[:-1], parts, strict=True) if p[1]]
    ray_cols = np.concatenate(rays).astype(int) if rays else np.zeros(0, int)
    soc_cols = np.concatenate(socs).astype(int) if socs else np.zeros(0, int)
    return starts, ray_cols, soc_cols


def _csc(vals: np.ndarray, rows: np.ndarray, cols: np.ndarray, shape) -> sparse.csc_matrix:
    """A CSC matrix from (row, column, value) triples without duplicates, assembled directly (no COO round trip)."""
    from scipy import sparse

    order = np.lexsort((rows, cols))
    indptr = np.zeros(shape[1] + 1, dtype=np.int64)
    np.cumsum(np.bincount(cols, minlength=shape[1]), out=indptr[1:])
    return sparse.csc_matrix((vals[order], rows[order].astype(np.int64), indptr), shape=shape)


def solve_conic(problem: TargetProblem, model: str, mu_max: float, removed: frozenset[str] = frozenset()) -> ConicResult:
    """One-off solve of a target's convex program (see ConicProgram)."""
    return ConicProgram(problem, model, mu_max).solve(removed)


def residual(problem: TargetProblem, forces: dict) -> float:
    """Largest equilibrium residual of per-point forces (neighbour -> (k, 3)) on the target."""
    F = GRAVITY_W.copy()
    tau = np.zeros(3)
    for g in problem.groups:
        f = forces.get(g.other)
        if f is not None:
            F += f.sum(axis=0)
            tau += cross(g.r, f).sum(axis=0)
    return float(np.abs(np.concatenate([F, tau / problem.scale])).max())


def coherent_friction(problem: TargetProblem, forces: dict) -> dict:
    """Forces with the friction of each case-(a) group projected on one direction.

    The paper allows one friction direction per group: each tangential force is
    replaced by its component along the group's resultant friction (clipped at
    zero). The result stays inside the friction cones; it solves the paper's
    program iff its residual (see residual) is still zero.
    """
    out = dict(forces)
    for g in problem.groups:
        F = forces.get(g.other)
        if F is None or g.kind != GroupKind.X_ACTS:
            continue
        fn = F @ g.n
        T = F - np.outer(fn, g.n)
        tsum = T.sum(axis=0)
        norm = np.linalg.norm(tsum)
        if norm <= 1e-15:
            out[g.other] = np.outer(fn, g.n)
            continue
        u = tsum / norm
        out[g.other] = np.outer(fn, g.n) + np.outer(np.maximum(T @ u, 0.0), u)
    return out

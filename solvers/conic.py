"""Convex equilibrium programs, solved exactly as SOCPs with Clarabel.

Two models share this code:

* ``cone`` -- every force point carries a force inside its Coulomb cone around
  the separating plane's normal into X (normal >= 0, |tangential| <= mu_max *
  normal), whatever the ACT label.
* ``relaxation`` -- the convex hull of the paper's model, point by point: the
  Coulomb cone for case (a), the vertical ray (0, 0, -w), w >= 0, for case (b),
  the normal ray for case (c). Dropping only the paper's one-friction-angle-per-
  group coupling, its feasible set contains the paper's: its infeasibility
  proves that the paper's program has no solution.

Where the two models differ: the cone contains the paper's forces for (a) always,
for (c) always (a normal force is in its cone), and for (b) only where the
plane is within atan(mu_max) of horizontal, since a vertical push on a plane
tilted more steeply lies outside its friction cone. So the plain cone model is a
certificate for the paper's model only without steep (b) planes; the relaxation
is one everywhere, and relscene certifies with it.

The program minimises the total friction force subject to equilibrium (see
solve_conic), so its solution uses friction only where needed: often already a
solution of the paper's program, otherwise a good warm start for Ipopt.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum
from typing import TYPE_CHECKING

import numpy as np

from relscene.relations.contacts import plane_basis

if TYPE_CHECKING:
    from scipy import sparse
from relscene.solvers.problem import GroupKind, TargetProblem

RESIDUAL_TOL = 1e-6  # equilibrium residual (in units of the target's weight) that counts as zero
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
    """

    status: Status
    solver_status: str
    forces: dict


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
                M = (GRAVITY_W if g.kind == GroupKind.Y_ACTS else g.n)[:, None]
            k, m = len(g.r), M.shape[1]
            torque = cross(g.r[:, None, :], M.T[None, :, :])  # (k, m, 3)
            cols = np.empty((6, k * m))
            cols[:3] = np.tile(M, (1, k))
            cols[3:] = torque.reshape(k * m, 3).T / problem.scale
            self.parts.append((g.other, coulomb, k, M, cols))

    def solve(self, removed: frozenset[str] = frozenset()) -> ConicResult:
        """Whether the target can be in equilibrium with ``removed`` neighbours gone."""
        import clarabel
        from scipy import sparse

        parts = [p for p in self.parts if p[0] not in removed]
        if not parts:
            return ConicResult(Status.INFEASIBLE, "no contacts left", {})
        A_eq = np.hstack([p[4] for p in parts])
        b_eq = np.concatenate([-GRAVITY_W, np.zeros(3)])
        nvar = A_eq.shape[1]

        # The six equilibrium equations are often dependent (all force points on
        # one line, say). Where they are inconsistent even without cones, linear
        # algebra alone proves infeasibility; otherwise keep an independent set
        # of rows, which interior-point solvers need to converge.
        U, S, Vt = np.linalg.svd(A_eq, full_matrices=False)
        rank = int(np.sum(S > 1e-9 * S.max()))
        coeff = U[:, :rank].T @ b_eq
        if np.linalg.norm(b_eq - U[:, :rank] @ coeff) > RESIDUAL_TOL:
            return ConicResult(Status.INFEASIBLE, "equilibrium equations inconsistent", {})

        starts = np.cumsum([0] + [p[2] * p[3].shape[1] for p in parts])
        ray_cols = np.concatenate([np.arange(s0, s0 + p[2]) for s0, p in zip(starts[:-1], parts, strict=True) if not p[1]] or [[]])
        soc_cols = np.concatenate([np.arange(s0, s0 + 3 * p[2], 3) for s0, p in zip(starts[:-1], parts, strict=True) if p[1]] or [[]])
        ray_cols, soc_cols = ray_cols.astype(int), soc_cols.astype(int)
        n_soc = len(soc_cols) if self.min_friction else 0
        ntot = nvar + n_soc

        rows_i, cols_i, vals = [], [], []
        dense = S[:rank, None] * Vt[:rank]
        r_eq, c_eq = np.indices(dense.shape)
        rows_i.append(r_eq.ravel())
        cols_i.append(c_eq.ravel())
        vals.append(dense.ravel())
        row = rank
        cones = [clarabel.ZeroConeT(rank)]
        if len(ray_cols):
            rows_i.append(row + np.arange(len(ray_cols)))
            cols_i.append(ray_cols)
            vals.append(-np.ones(len(ray_cols)))
            row += len(ray_cols)
            cones.append(clarabel.NonnegativeConeT(len(ray_cols)))
        # one second-order cone (head, t1, t2) per Coulomb point: the friction cone
        # (mu_max fn, t1, t2), and with min_friction the epigraph (tau, t1, t2)
        heads = [(soc_cols, self.mu_max)] + ([(nvar + np.arange(len(soc_cols)), 1.0)] if n_soc else [])
        for head_cols, head_scale in heads:
            q = len(soc_cols)
            base = row + 3 * np.arange(q)
            rows_i += [base, base + 1, base + 2]
            cols_i += [head_cols, soc_cols + 1, soc_cols + 2]
            vals += [np.full(q, -head_scale), -np.ones(q), -np.ones(q)]
            row += 3 * q
            cones += [clarabel.SecondOrderConeT(3)] * q
        A = _csc(np.concatenate(vals), np.concatenate(rows_i), np.concatenate(cols_i), (row, ntot))
        b = np.zeros(row)
        b[:rank] = coeff
        diagonal = np.arange(nvar)  # the regulariser 1e-6 * ||x||^2 on the force variables, none on the epigraphs
        P = sparse.csc_matrix((np.full(nvar, 1e-6), diagonal, np.concatenate([diagonal, np.full(n_soc + 1, nvar)])), shape=(ntot, ntot))
        q_obj = np.concatenate([np.zeros(nvar), np.ones(n_soc)])
        sol = clarabel.DefaultSolver(P, q_obj, A, b, cones, _settings()).solve()
        status_text = str(sol.status)
        if sol.status in (clarabel.SolverStatus.PrimalInfeasible, clarabel.SolverStatus.AlmostPrimalInfeasible):
            return ConicResult(Status.INFEASIBLE, status_text, {})
        if sol.status not in (clarabel.SolverStatus.Solved, clarabel.SolverStatus.AlmostSolved):
            return ConicResult(Status.UNKNOWN, status_text, {})
        x = np.array(sol.x)[:nvar]
        if np.abs(A_eq @ x - b_eq).max() > RESIDUAL_TOL:
            return ConicResult(Status.UNKNOWN, status_text + " (residual too large)", {})
        forces = {}
        for s0, (other, _, k, M, _) in zip(starts[:-1], parts, strict=True):
            m = M.shape[1]
            forces[other] = x[s0 : s0 + k * m].reshape(k, m) @ M.T
        return ConicResult(Status.FEASIBLE, status_text, forces)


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

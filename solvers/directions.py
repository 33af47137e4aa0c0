"""The paper's program where one friction direction per group is all that is open: convex programs before Ipopt.

The paper's program (solvers.paper) is non-convex only through its friction angles: each case-(a) group of
several points shares one angle alpha. With alpha fixed, or kept inside a sector [a1, a2] of width below pi (every
point's friction in the wedge between the directions a1 and a2), what is left is a convex program (Clarabel):

* fixed directions (aligned_forces): each such group's friction along one unit vector u, per point fn n + ft u with
  0 <= ft <= mu_max fn. Its feasible set lies inside the paper's: a solution is one of the paper's program (mu =
  ft / fn per point), exact, and no Ipopt run is needed.
* sectors (sector_search, targets with one such group): the union of the sector programs over a cover of [0, 2 pi)
  contains the paper's feasible set. Every sector infeasible (a Farkas certificate whose margin bounds the residual
  above FIRM_MARGIN, as solvers.conic reads it) proves that the paper's program has no solution; a feasible sector
  is split in two, and its resultant friction direction tried as a fixed one, until a fixed direction solves it (a
  stay, exact) or the sectors are narrow or too many (undecided: Ipopt decides, as before).

Single-point case-(a) groups keep their Coulomb cone (one point, one direction: the paper's set exactly); rays as in
the relaxation (solvers.conic).
"""

from __future__ import annotations

import math

import numpy as np

from relscene.solvers.conic import GRAVITY_W, _basis, cross, residual
from relscene.solvers.problem import GroupKind, TargetProblem, ray_direction
from relscene.solvers.tolerances import CONSISTENCY_CUT, FIRM_MARGIN, RESIDUAL_TOL

SECTORS = 4  # the first cover of [0, 2 pi): quarter turns
MIN_WIDTH = 2 * math.pi / 128  # a feasible sector narrower than this is not split (Ipopt decides)
MAX_PROGRAMS = 24  # convex programs per question before the search gives up (Ipopt decides)


def _resultant(g, F) -> np.ndarray | None:
    """The unit resultant of the tangential parts of forces F (k, 3) on group g's plane, or None if there is none."""
    if F is None:
        return None
    T = F - np.outer(F @ g.n, g.n)
    tsum = T.sum(axis=0)
    norm = float(np.linalg.norm(tsum))
    return tsum / norm if norm > 1e-15 else None


def _solve(problem: TargetProblem, mu_max: float, removed: frozenset[str], fixed: dict, sector: dict):
    """("feasible", forces) / ("infeasible", margin) / ("unknown", None) of the restricted program.

    fixed: other -> u (friction along u only); sector: other -> (a1, a2) (friction in the wedge between the angles a1
    and a2 in the frame of solvers.conic._basis, width below pi); other multi-point case-(a) groups and single points keep their cones.
    """
    import clarabel
    from scipy import sparse

    from relscene.solvers.conic import _settings

    blocks, kinds = [], []
    for g in problem.groups:
        if g.other in removed:
            continue
        if g.kind == GroupKind.X_ACTS:
            e1, e2 = _basis(g.n)
            if g.other in fixed:
                M, kind = np.column_stack([g.n, fixed[g.other]]), ("fixed",)
            else:
                M = np.column_stack([g.n, e1, e2])
                if g.other in sector:
                    a1, a2 = sector[g.other]
                    # t = t1 e1 + t2 e2 in the wedge from angle a1 to a2 (width below pi): t turned from a1 towards a2,
                    # (-sin a1, cos a1) . t >= 0, and not beyond a2, (sin a2, -cos a2) . t >= 0
                    kind = ("sector", np.array([-math.sin(a1), math.cos(a1)]), np.array([math.sin(a2), -math.cos(a2)]))
                else:
                    kind = ("cone",)
        else:
            M, kind = ray_direction(g)[:, None], ("ray",)
        k = len(g.r)
        torque = cross(g.r[:, None, :], M.T[None, :, :])
        block = np.empty((6, k * M.shape[1]))
        block[:3] = np.tile(M, (1, k))
        block[3:] = torque.reshape(-1, 3).T / problem.scale
        blocks.append(block)
        kinds.append((g.other, kind, M, k))
    if not blocks:
        return "infeasible", math.inf
    A_eq = np.hstack(blocks)
    b_eq = np.concatenate([-GRAVITY_W, np.zeros(3)])
    nvar = A_eq.shape[1]
    U, S, Vt = np.linalg.svd(A_eq, full_matrices=False)  # independent rows, as solvers.conic keeps them
    rank = int(np.sum(S > CONSISTENCY_CUT * S.max()))
    coeff = U[:, :rank].T @ b_eq
    gap = float(np.linalg.norm(b_eq - U[:, :rank] @ coeff))
    if gap > RESIDUAL_TOL:
        return "infeasible", max(0.0, (gap - RESIDUAL_TOL) / math.sqrt(6))
    lin, socs, start = [], [], 0  # lin: rows of -G x <= 0 (G x >= 0), socs: columns (fn, t1, t2)
    for _, kind, M, k in kinds:
        m = M.shape[1]
        for j in range(k):
            c = start + j * m
            if kind[0] == "ray":
                lin.append({c: 1.0})
            elif kind[0] == "fixed":
                lin += [{c + 1: 1.0}, {c: mu_max, c + 1: -1.0}]  # ft >= 0, mu fn - ft >= 0
            else:
                socs.append(c)
                if kind[0] == "sector":
                    lin += [{c + 1: kind[1][0], c + 2: kind[1][1]}, {c + 1: kind[2][0], c + 2: kind[2][1]}]
        start += k * m
    rows, rhs = [S[:rank, None] * Vt[:rank]], [coeff]
    cones = [clarabel.ZeroConeT(rank)]
    if lin:
        G = np.zeros((len(lin), nvar))
        for i, row in enumerate(lin):
            for c, v in row.items():
                G[i, c] = -v
        rows.append(G)
        rhs.append(np.zeros(len(lin)))
        cones.append(clarabel.NonnegativeConeT(len(lin)))
    for c in socs:  # (mu fn, t1, t2) in the second-order cone
        G = np.zeros((3, nvar))
        G[0, c], G[1, c + 1], G[2, c + 2] = -mu_max, -1.0, -1.0
        rows.append(G)
        rhs.append(np.zeros(3))
        cones.append(clarabel.SecondOrderConeT(3))
    A = sparse.csc_matrix(np.vstack(rows))
    b = np.concatenate(rhs)
    P = sparse.diags(np.full(nvar, 1e-6), format="csc")
    sol = clarabel.DefaultSolver(P, np.zeros(nvar), A, b, cones, _settings()).solve()
    if sol.status == clarabel.SolverStatus.PrimalInfeasible:
        # Farkas ray z: a change d of the equations' right side (|d| <= t each) moves b . z by at most sqrt(6) t |z_eq|
        z = np.array(sol.z)
        norm = math.sqrt(6) * float(np.linalg.norm(z[:rank]))
        return "infeasible", (max(0.0, -float(b @ z) / norm) if norm > 0 else 0.0)
    if sol.status not in (clarabel.SolverStatus.Solved, clarabel.SolverStatus.AlmostSolved):
        return "unknown", None
    x = np.array(sol.x)
    out, start = {}, 0
    for other, kind, M, k in kinds:  # clipped onto the sets, so that the residual below is the whole story
        m = M.shape[1]
        v = x[start : start + k * m].reshape(k, m).copy()
        v[:, 0] = np.maximum(v[:, 0], 0.0)
        if kind[0] == "fixed":
            v[:, 1] = np.clip(v[:, 1], 0.0, mu_max * v[:, 0])
        elif kind[0] != "ray":
            t = np.linalg.norm(v[:, 1:], axis=1)
            over = t > mu_max * v[:, 0]
            v[over, 1:] *= (mu_max * v[over, 0] / np.where(t[over] > 0, t[over], 1.0))[:, None]
        out[other] = v @ M.T
        start += k * m
    return "feasible", out


def aligned_forces(problem: TargetProblem, mu_max: float, forces: dict, removed: frozenset[str] = frozenset()) -> dict | None:
    """Forces of the paper's program with each multi-point case-(a) group's friction along the relaxation's resultant
    (forces: the relaxation's), or None. Accepted when the largest equilibrium residual is within RESIDUAL_TOL; an
    infeasible fixed direction proves nothing."""
    fixed = {}
    for g in problem.groups:
        if g.kind == GroupKind.X_ACTS and len(g.r) > 1 and g.other not in removed:
            u = _resultant(g, forces.get(g.other))
            fixed[g.other] = _basis(g.n)[0] if u is None else u
    status, out = _solve(problem, mu_max, removed, fixed, {})
    return out if status == "feasible" and residual(problem, out) <= RESIDUAL_TOL else None


def sector_search(problem: TargetProblem, mu_max: float, removed: frozenset[str] = frozenset()):
    """(stays, forces or None, convex programs solved) for a target with one multi-point case-(a) group left.

    stays: True (a fixed direction solves the paper's program: forces), False (every sector of a cover of [0, 2 pi)
    infeasible with a firm margin: no solution), None (undecided: a sector neither firm nor split further, or
    MAX_PROGRAMS reached), as the module docstring says. Groups: the target's own, so the search is the same whoever
    asks.
    """
    multi = [g for g in problem.groups if g.kind == GroupKind.X_ACTS and len(g.r) > 1 and g.other not in removed]
    if len(multi) != 1:
        return None, None, 0
    g = multi[0]
    width = 2 * math.pi / SECTORS
    todo = [(k * width, (k + 1) * width) for k in range(SECTORS)]  # first in, first out: wide sectors first
    solved, undecided = 0, False
    while todo:
        a1, a2 = todo.pop(0)
        if solved >= MAX_PROGRAMS:
            return None, None, solved
        status, out = _solve(problem, mu_max, removed, {}, {g.other: (a1, a2)})
        solved += 1
        if status == "infeasible" and out > FIRM_MARGIN:
            continue
        if status != "feasible":  # no firm answer for this sector: no proof of a fall, a stay may still be found
            undecided = True
            continue
        u = _resultant(g, out.get(g.other))
        if u is not None:
            status, fixed = _solve(problem, mu_max, removed, {g.other: u}, {})
            solved += 1
            if status == "feasible" and residual(problem, fixed) <= RESIDUAL_TOL:
                return True, fixed, solved
        if a2 - a1 <= MIN_WIDTH:
            undecided = True
            continue
        mid = (a1 + a2) / 2
        todo += [(a1, mid), (mid, a2)]
    return (None if undecided else False), None, solved

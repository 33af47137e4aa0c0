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
from enum import Enum

import clarabel
import numpy as np
from scipy import sparse

from solvers.problem import GroupKind, TargetProblem

RESIDUAL_TOL = 1e-6  # equilibrium residual (in units of the target's weight) that counts as zero
GRAVITY_W = np.array([0.0, 0.0, -1.0])  # the unit weight of the target, at its centroid


class Status(str, Enum):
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


def _basis(n: np.ndarray):
    helper = np.array([1.0, 0, 0]) if abs(n[0]) < 0.9 else np.array([0, 1.0, 0])
    e1 = np.cross(n, helper)
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(n, e1)


def _skew(r: np.ndarray) -> np.ndarray:
    return np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]])


_SETTINGS = None


def _settings():
    global _SETTINGS
    if _SETTINGS is None:
        s = clarabel.DefaultSettings()
        s.verbose = False
        _SETTINGS = s
    return _SETTINGS


def solve_conic(problem: TargetProblem, model: str, mu_max: float, removed: frozenset[str] = frozenset()) -> ConicResult:
    """Whether the target can be in equilibrium with ``removed`` neighbours gone.

    model : "cone" or "relaxation" (see the module docstring).
    """
    # Each point contributes a (3, m) map from its variables to its force.
    maps, cones_spec, owners = [], [], []
    for g in problem.groups:
        if g.other in removed:
            continue
        coulomb = model == "cone" or g.kind == GroupKind.X_ACTS
        if coulomb:
            e1, e2 = _basis(g.n)
            M = np.column_stack([g.n, e1, e2])
        else:
            d = GRAVITY_W if g.kind == GroupKind.Y_ACTS else g.n
            M = d[:, None]
        for r in g.r:
            maps.append((r, M))
            cones_spec.append("soc" if coulomb else "ray")
            owners.append(g.other)
    if not maps:
        return ConicResult(Status.INFEASIBLE, "no contacts left", {})

    nvar = sum(M.shape[1] for _, M in maps)
    A_eq = np.zeros((6, nvar))
    col = 0
    for r, M in maps:
        m = M.shape[1]
        A_eq[:3, col : col + m] = M
        A_eq[3:, col : col + m] = _skew(r) @ M / problem.scale
        col += m
    b_eq = np.concatenate([-GRAVITY_W, np.zeros(3)])

    rows, cones = [A_eq], [clarabel.ZeroConeT(6)]
    b = [b_eq]
    col = 0
    ray_cols = []
    for (r, M), kind in zip(maps, cones_spec):
        if kind == "ray":
            ray_cols.append(col)
        col += M.shape[1]
    if ray_cols:
        G = np.zeros((len(ray_cols), nvar))
        G[np.arange(len(ray_cols)), ray_cols] = -1.0
        rows.append(G)
        b.append(np.zeros(len(ray_cols)))
        cones.append(clarabel.NonnegativeConeT(len(ray_cols)))
    col = 0
    for (r, M), kind in zip(maps, cones_spec):
        if kind == "soc":
            G = np.zeros((3, nvar))
            G[0, col] = -mu_max
            G[1, col + 1] = -1.0
            G[2, col + 2] = -1.0
            rows.append(G)
            b.append(np.zeros(3))
            cones.append(clarabel.SecondOrderConeT(3))
        col += M.shape[1]

    # Objective: least total friction, sum_j ||t_j||, through epigraph variables
    # tau_j >= ||t_j|| (one more second-order cone per Coulomb point), plus a
    # 1e-6 * ||forces||^2 regulariser that keeps the optimum unique and bounded.
    # Friction then appears only where equilibrium needs it, so a solution
    # mostly has one friction direction per group, as the paper's program wants.
    n_soc = cones_spec.count("soc")
    ntot = nvar + n_soc
    A_full = np.zeros((sum(r.shape[0] for r in rows) + 3 * n_soc, ntot))
    at = 0
    for block in rows:
        A_full[at : at + block.shape[0], :nvar] = block
        at += block.shape[0]
    col, k = 0, 0
    for (r, M), kind in zip(maps, cones_spec):
        if kind == "soc":
            A_full[at, nvar + k] = -1.0
            A_full[at + 1, col + 1] = -1.0
            A_full[at + 2, col + 2] = -1.0
            at += 3
            k += 1
            cones.append(clarabel.SecondOrderConeT(3))
            b.append(np.zeros(3))
        col += M.shape[1]
    A = sparse.csc_matrix(A_full)
    P = sparse.diags(np.concatenate([np.full(nvar, 1e-6), np.zeros(n_soc)]), format="csc")
    q = np.concatenate([np.zeros(nvar), np.ones(n_soc)])
    sol = clarabel.DefaultSolver(P, q, A, np.concatenate(b), cones, _settings()).solve()
    status_text = str(sol.status)
    if sol.status in (clarabel.SolverStatus.PrimalInfeasible, clarabel.SolverStatus.AlmostPrimalInfeasible):
        return ConicResult(Status.INFEASIBLE, status_text, {})
    if sol.status not in (clarabel.SolverStatus.Solved, clarabel.SolverStatus.AlmostSolved):
        return ConicResult(Status.UNKNOWN, status_text, {})
    x = np.array(sol.x)[:nvar]
    if np.abs(A_eq @ x - b_eq).max() > RESIDUAL_TOL:
        return ConicResult(Status.UNKNOWN, status_text + " (residual too large)", {})
    forces: dict[str, list] = {}
    col = 0
    for (r, M), owner in zip(maps, owners):
        m = M.shape[1]
        forces.setdefault(owner, []).append(M @ x[col : col + m])
        col += m
    return ConicResult(Status.FEASIBLE, status_text, {k: np.array(v) for k, v in forces.items()})


def residual(problem: TargetProblem, forces: dict) -> float:
    """Largest equilibrium residual of per-point forces (neighbour -> (k, 3)) on the target."""
    F = GRAVITY_W.copy()
    tau = np.zeros(3)
    for g in problem.groups:
        f = forces.get(g.other)
        if f is not None:
            F += f.sum(axis=0)
            tau += np.cross(g.r, f).sum(axis=0)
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

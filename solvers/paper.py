"""The paper's nonlinear program (III-C) in CasADi, solved with Ipopt.

Variables, per force group of the target X (see solvers.problem.GroupKind):

* (a) X acts on Y: per point the normal magnitude Fn >= 0, the friction
  magnitude Ft >= 0 and the friction factor mu in [MU_MIN, mu_max]; one friction
  angle alpha in [0, 2 pi] per group. Force = Fn n + Ft (cos a e1 + sin a e2),
  constrained by Ft <= mu Fn.
* (b) Y acts on X: per point a vertical weight (0, 0, -w), w >= 0.
* (c) no ACT: per point a horizontal normal force Fn h, Fn >= 0, h the plane
  normal made horizontal (solvers.problem.ray_direction).

Smooth objective. The paper minimises |Fx|+|Fy|+|Fz|+|tx|+|ty|+|tz| while also
requiring each term to vanish. Here the absolute values become slack variables:
minimise sum(s) subject to -s <= residual <= s, which is smooth and always
feasible, so Ipopt always has a well-posed problem to converge on. The target
is in equilibrium iff the optimum residual is below RESIDUAL_TOL (1e-6 of X's
weight; torques divided by X's half diagonal; solvers.tolerances), the
friction bounds re-checked (Ipopt relaxes bounds by about 1e-8, so a solution
may use a hair more friction than mu_max grants: the excess, in weights, counts
as residual). Ipopt is local: a positive local
optimum is "no solution found", so each such answer is retried from other
friction angles, and relscene runs Ipopt only where the convex relaxation
(solvers.conic) is feasible.

One program is built per target; a removed neighbour's variables are fixed to
zero through their bounds (lbx = ubx), so one compiled solver serves every
removal.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from relscene.solvers.conic import GRAVITY_W, RESIDUAL_TOL, _basis
from relscene.solvers.problem import GroupKind, TargetProblem, ray_direction
from relscene.solvers.tolerances import MARGINAL_TOL

MU_MIN = 1e-6  # the paper's 0 < mu: a strict bound made closed
IPOPT_OPTIONS = {
    "ipopt.print_level": 0,
    "ipopt.sb": "yes",
    "print_time": False,
    "ipopt.max_iter": 300,
    "ipopt.tol": 1e-10,
    "ipopt.bound_relax_factor": 0.0,  # bounds met exactly: the friction bounds are the decision (solvers.tolerances)
}
CONVERGED = ("Solve_Succeeded", "Solved_To_Acceptable_Level")


@dataclass(frozen=True)
class IpoptResult:
    """feasible: True / False (local optimum with residual) / None (not converged).

    residual : the largest equilibrium residual or friction-bound excess (weights) of the best solution
    marginal : feasible only by the tolerance (residual above MARGINAL_TOL)
    """

    feasible: bool | None
    return_status: str
    residual: float
    starts: int
    marginal: bool = False
    solution: np.ndarray | None = field(default=None, compare=False, repr=False)  # Ipopt's x of the accepted solve


class PaperProgram:
    """The paper's program for one target, built once, re-solved per removal."""

    def __init__(self, problem: TargetProblem, mu_max: float, options: dict | None = None):
        self.problem = problem
        self.mu_max = mu_max
        x_parts, lb, ub = [], [], []
        self.slots: dict[str, list[int]] = {}  # neighbour -> force-magnitude variable indices
        self.layout = []  # per group: (group, index of alpha or None, per-point indices)
        force_terms = []
        friction_g = []
        idx = 0

        def var(name, lo, hi):
            nonlocal idx
            v = ca.SX.sym(name)
            x_parts.append(v)
            lb.append(lo)
            ub.append(hi)
            idx += 1
            return v, idx - 1

        for gi, g in enumerate(problem.groups):
            zero_slots = []
            points = []
            if g.kind == GroupKind.X_ACTS:
                e1, e2 = _basis(g.n)
                alpha, ia = var(f"alpha{gi}", 0.0, 2 * np.pi)
                t = ca.cos(alpha) * e1 + ca.sin(alpha) * e2
                for j, r in enumerate(g.r):
                    fn, i_fn = var(f"fn{gi}_{j}", 0.0, np.inf)
                    ft, i_ft = var(f"ft{gi}_{j}", 0.0, np.inf)
                    mu, i_mu = var(f"mu{gi}_{j}", MU_MIN, mu_max)
                    friction_g.append(ft - mu * fn)
                    force_terms.append((r, fn * g.n + ft * t))
                    zero_slots += [i_fn, i_ft]
                    points.append((i_fn, i_ft, i_mu))
                self.layout.append((g, ia, points))
            else:
                d = ray_direction(g)
                for j, r in enumerate(g.r):
                    f, i_f = var(f"f{gi}_{j}", 0.0, np.inf)
                    force_terms.append((r, f * d))
                    zero_slots.append(i_f)
                    points.append((i_f,))
                self.layout.append((g, None, points))
            self.slots[g.other] = zero_slots
        self.n_forces = idx
        self.friction_points = np.array([p for _, ia, pts in self.layout if ia is not None for p in pts], dtype=int).reshape(-1, 3)
        self.ray_points = np.array([p[0] for _, ia, pts in self.layout if ia is None for p in pts], dtype=int)
        s = [var(f"s{k}", 0.0, np.inf)[0] for k in range(6)]

        F = ca.DM(GRAVITY_W)
        tau = ca.DM.zeros(3)
        for r, f in force_terms:
            F = F + f
            tau = tau + ca.cross(ca.DM(r), f)
        residual = ca.vertcat(F, tau / problem.scale)
        S = ca.vertcat(*s)
        x = ca.vertcat(*x_parts)
        g_all = ca.vertcat(*friction_g, residual - S, -residual - S)
        self.n_friction = len(friction_g)
        self.lbx, self.ubx = np.array(lb), np.array(ub)
        self.lbg = -np.inf * np.ones(g_all.shape[0])
        self.ubg = np.zeros(g_all.shape[0])
        self.residual_fn = ca.Function("residual", [x], [residual])
        self.solver = ca.nlpsol("paper", "ipopt", {"x": x, "f": ca.sum1(S), "g": g_all}, {**IPOPT_OPTIONS, **(options or {})})

    # -- conversions from the convex relaxation ---------------------------------

    def from_forces(self, forces: dict) -> np.ndarray:
        """A starting point for Ipopt from per-point forces (neighbour -> (k, 3)).

        The forces should come through solvers.conic.coherent_friction, so that
        each case-(a) group has one friction direction, as the paper's program has.
        """
        x = np.zeros(len(self.lbx))
        for g, ia, points in self.layout:
            F = forces.get(g.other)
            if F is None:
                continue
            if g.kind == GroupKind.X_ACTS:
                e1, e2 = _basis(g.n)
                fn = np.maximum(F @ g.n, 0.0)
                T = F - np.outer(F @ g.n, g.n)
                ft = np.linalg.norm(T, axis=1)
                u = T[int(np.argmax(ft))]
                x[ia] = np.arctan2(u @ e2, u @ e1) % (2 * np.pi)
                for (i_fn, i_ft, i_mu), a, b in zip(points, fn, ft, strict=True):
                    x[i_fn], x[i_ft] = a, b
                    x[i_mu] = float(np.clip(b / a if a > 0 else self.mu_max, MU_MIN, self.mu_max))
            else:
                d = ray_direction(g)
                for (i_f,), f in zip(points, F @ d, strict=True):
                    x[i_f] = max(0.0, float(f))
        x[self.n_forces :] = np.abs(np.array(self.residual_fn(x)).ravel())
        return x

    def residual(self, x) -> float:
        """Largest equilibrium residual of x, or larger: how far x leaves the friction bounds (weights).

        Ipopt meets bounds only to within its relaxation (about 1e-8, relative);
        the bounds are re-checked here against mu_max exactly: friction above
        mu_max * Fn and negative magnitudes count as residual.
        """
        x = np.asarray(x, dtype=float)[: len(self.lbx)]
        eq = float(np.abs(np.array(self.residual_fn(x))).max())
        fn, ft = x[self.friction_points[:, 0]], x[self.friction_points[:, 1]]
        over = np.concatenate([ft - self.mu_max * np.maximum(fn, 0.0), -fn, -ft, -x[self.ray_points], [0.0]])
        return max(eq, float(over.max()))

    # -- solving ------------------------------------------------------------------

    def solve(self, removed: frozenset[str], x0: np.ndarray | None = None, starts: int = 3) -> IpoptResult:
        """Solve with the ``removed`` neighbours' forces fixed to zero.

        Tries up to ``starts`` starting points (x0, then x0 with the friction
        angles turned by 2 pi k / starts) until one reaches a zero residual.
        """
        lbx, ubx = self.lbx.copy(), self.ubx.copy()
        for other in removed:
            for i in self.slots.get(other, ()):
                lbx[i] = ubx[i] = 0.0
        base = np.zeros(len(lbx)) if x0 is None else np.asarray(x0, dtype=float)
        last_status, best = "not run", np.inf
        for k in range(starts):
            start = base.copy()
            for _, ia, _ in self.layout:
                if ia is not None:
                    start[ia] = (start[ia] + 2 * np.pi * k / starts) % (2 * np.pi)
            start = np.clip(start, lbx, ubx)
            sol = self.solver(x0=start, lbx=lbx, ubx=ubx, lbg=self.lbg, ubg=self.ubg)
            stats = self.solver.stats()
            last_status = stats["return_status"]
            if last_status not in CONVERGED:
                continue
            x = np.array(sol["x"]).ravel()
            res = self.residual(x)
            best = min(best, res)
            if res <= RESIDUAL_TOL:
                return IpoptResult(True, last_status, res, k + 1, marginal=res > MARGINAL_TOL, solution=x)
        if np.isfinite(best):
            return IpoptResult(False, last_status, best, starts)
        return IpoptResult(None, last_status, float("nan"), starts)

"""SUPP(Z, X) decisions: can X stay in equilibrium with Z removed? (paper III-C)

For every movable target X and movable neighbour Z, one equilibrium program is
solved with Z's forces removed; no solution means SUPP(Z, X).

``paper`` model: the convex relaxation (solvers.conic) decides first. Its
infeasibility proves the paper's program infeasible (SUPP, decided by
``certificate``); a relaxation solution whose friction forces already share
one direction per group is a solution of the paper's program (no SUPP,
``certificate``). Otherwise Ipopt runs on the paper's program, warm-started from
the relaxation (``ipopt``); a solve that does not converge is ``unknown`` and
yields no SUPP.

``cone`` model: the Coulomb-cone SOCP decides exactly (``certificate``).

``elastic`` model: compliant contacts without pre-load (solvers.elastic), a
local least-squares solve per decision (``elastic``).

Observed-scene consistency: X is first checked with all neighbours present.
Where the paper's (or the elastic) model has no equilibrium even then (pose
noise, or the paper's case (b) letting an acting block push only straight
down), X is listed as ``inconsistent`` and its relations are decided with the
cone model; where the cone model has none either, no SUPP is decided for X
(``unknown``).
"""

from __future__ import annotations

import os
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

from relations.scene import id_key
from solvers.conic import RESIDUAL_TOL, ConicProgram, Status, coherent_friction, residual
from solvers.problem import TargetProblem

MODELS = ("paper", "cone", "elastic")


@dataclass(frozen=True)
class Decision:
    """One (supporter, target) decision; supp is None when undecided."""

    supporter: str
    target: str
    supp: bool | None
    model: str
    decided_by: str  # "certificate" | "ipopt" | "elastic" | "unknown"
    detail: str


@dataclass(frozen=True)
class TargetOutcome:
    target: str
    inconsistent: str | None  # reason, when the observed scene has no equilibrium in the chosen model
    decisions: tuple[Decision, ...]
    ipopt_solves: int


@dataclass(frozen=True)
class SuppResult:
    supp: tuple[tuple[str, str], ...]
    inconsistent: tuple[tuple[str, str], ...]  # (target, reason)
    decisions: tuple[Decision, ...]
    ipopt_solves: int


class _PaperTarget:
    """The paper model for one target: relaxation first, Ipopt (built lazily) where needed."""

    def __init__(self, problem: TargetProblem, mu_max: float):
        self.problem, self.mu_max = problem, mu_max
        self.relaxation = ConicProgram(problem, "relaxation", mu_max)
        self.program = None
        self.ipopt_solves = 0

    def feasible(self, removed: frozenset[str]) -> tuple[bool | None, str, str]:
        rel = self.relaxation.solve(removed)
        if rel.status == Status.INFEASIBLE:
            return False, "certificate", f"convex relaxation infeasible ({rel.solver_status})"
        if rel.status == Status.FEASIBLE:
            forces = coherent_friction(self.problem, rel.forces)
            if residual(self.problem, forces) <= RESIDUAL_TOL:
                return True, "certificate", "relaxation solution solves the paper's program"
        if self.program is None:
            from solvers.paper import PaperProgram  # casadi only where Ipopt is needed

            self.program = PaperProgram(self.problem, self.mu_max)
        x0 = self.program.from_forces(forces) if rel.status == Status.FEASIBLE else None
        result = self.program.solve(removed, x0)
        self.ipopt_solves += result.starts
        if result.feasible is None:
            return None, "unknown", f"Ipopt: {result.return_status}"
        text = f"Ipopt: {result.return_status}, residual {result.residual:.1e}"
        return result.feasible, "ipopt", text


class _ConeTarget:
    """The cone model for one target: one exact SOCP per removal."""

    def __init__(self, problem: TargetProblem, mu_max: float):
        self.program = ConicProgram(problem, "cone", mu_max)

    def feasible(self, removed: frozenset[str]) -> tuple[bool | None, str, str]:
        res = self.program.solve(removed)
        if res.status == Status.UNKNOWN:
            return None, "unknown", f"cone SOCP: {res.solver_status}"
        return res.status == Status.FEASIBLE, "certificate", f"cone SOCP: {res.solver_status}"


class _ElasticTarget:
    """The elastic (compliant, no pre-load) model for one target: a local solve per removal."""

    def __init__(self, problem: TargetProblem, mu_max: float):
        from solvers.elastic import ElasticProgram

        self.program = ElasticProgram(problem, mu_max)

    def feasible(self, removed: frozenset[str]) -> tuple[bool | None, str, str]:
        res = self.program.solve(removed)
        if res.status == Status.UNKNOWN:
            return None, "unknown", f"elastic: {res.solver_status}"
        return res.status == Status.FEASIBLE, "elastic", f"elastic: {res.solver_status}"


def decide_target(problem: TargetProblem, model: str, mu_max: float) -> TargetOutcome:
    """Every SUPP decision for one target block."""
    if model not in MODELS:
        raise ValueError(f"unknown model {model!r}")
    inconsistent = None
    paper = _PaperTarget(problem, mu_max) if model == "paper" else None
    elastic = _ElasticTarget(problem, mu_max) if model == "elastic" else None


    def cone(removed):  # built on first use: the paper model needs it only for inconsistent targets
        nonlocal cone_target
        cone_target = cone_target or _ConeTarget(problem, mu_max)
        return cone_target.feasible(removed)

    cone_target = None
    feasible_fn, used = (paper.feasible, "paper") if paper else (elastic.feasible, "elastic") if elastic else (cone, "cone")
    ok, how, detail = feasible_fn(frozenset())
    if ok is not True and used != "cone":
        inconsistent = f"{used} model has no equilibrium as observed ({detail}); decided with the cone model"
        feasible_fn, used = cone, "cone"
        ok, how, detail = cone(frozenset())
    if ok is not True:
        reason = f"cone model has no equilibrium as observed ({detail}): pose noise or mu_max too small"
        inconsistent = reason if inconsistent is None else inconsistent + "; " + reason
        decisions = tuple(
            Decision(z, problem.target, None, used, "unknown", "target inconsistent") for z in problem.removable
        )
        return TargetOutcome(problem.target, inconsistent, decisions, paper.ipopt_solves if paper else 0)

    decisions = []
    for z in problem.removable:
        ok, how, detail = feasible_fn(frozenset([z]))
        supp = None if ok is None else not ok
        decisions.append(Decision(z, problem.target, supp, used, how, detail))
    return TargetOutcome(problem.target, inconsistent, tuple(decisions), paper.ipopt_solves if paper else 0)


def _decide_chunk(args):
    problems, model, mu_max = args
    return [decide_target(p, model, mu_max) for p in problems]


def default_jobs() -> int:
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


def decide_supp(problems, model: str = "paper", mu_max: float = 0.5, jobs: int | None = None) -> SuppResult:
    """SUPP relations of all targets, in worker processes when jobs > 1.

    Results do not depend on jobs: each target is decided on its own and the
    outputs are sorted.
    """
    problems = list(problems)
    jobs = default_jobs() if jobs is None else max(1, int(jobs))
    if jobs == 1 or len(problems) < 4:
        outcomes = _decide_chunk((problems, model, mu_max))
    else:
        # interleaved chunks balance heavy and light targets across workers
        n_chunks = min(len(problems), jobs * 4)
        chunks = [(problems[i::n_chunks], model, mu_max) for i in range(n_chunks)]
        with ProcessPoolExecutor(max_workers=jobs) as pool:
            outcomes = [o for part in pool.map(_decide_chunk, chunks) for o in part]
    decisions = sorted(
        (d for o in outcomes for d in o.decisions), key=lambda d: (id_key(d.supporter), id_key(d.target))
    )
    supp = tuple((d.supporter, d.target) for d in decisions if d.supp)
    inconsistent = tuple(
        sorted(((o.target, o.inconsistent) for o in outcomes if o.inconsistent), key=lambda t: id_key(t[0]))
    )
    return SuppResult(supp, inconsistent, tuple(decisions), sum(o.ipopt_solves for o in outcomes))

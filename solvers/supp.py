"""SUPP(Z, X) decisions: can X stay in equilibrium with Z removed? (paper III-C)

For every movable target X and movable neighbour Z, one equilibrium program is
solved with Z's forces removed; no solution means SUPP(Z, X).

Geometry first (paper and cone models): solvers.geometry's exact rules answer
most questions of walls and containers without a program (no contact left can
push the target up: SUPP; its centroid over the bearing contacts left, or
balanced by them and pushes from above: no SUPP), ``decided_by: "geometry"``;
a target's programs are built at its first question the rules leave open.

``paper`` model: the convex relaxation (solvers.conic) decides first. Its
infeasibility proves the paper's program infeasible (SUPP, decided by
``certificate``); a relaxation solution whose friction forces already share
one direction per group is a solution of the paper's program (no SUPP,
``certificate``). Otherwise solvers.directions tries convex programs with the
friction directions fixed, or (one open group) swept by sectors: a solution is
the paper's (no SUPP), every sector infeasible proves none (SUPP), both
``certificate``. Otherwise Ipopt runs on the paper's program, warm-started from
the relaxation (``ipopt``); a solve that does not converge is ``unknown`` and
yields no SUPP.

``cone`` model: the Coulomb-cone SOCP decides exactly (``certificate``).

``elastic`` model: compliant contacts (solvers.elastic), a local
least-squares solve per decision (``elastic``); by default all decisions of a
scene (or of all its pose samples) in one vectorised solve
(solvers.elastic_batch), with elastic_solver="minpack" one scipy call each.

Support sets (``max_set`` >= 2): SUPP is pairwise, so a block held by
redundant neighbours (wedged between two, resting on three) has no supporter,
and an order that takes them out one after the other drops it. For each target
the *minimal support sets* are also found: sets of two or more removable
neighbours whose joint removal leaves it without equilibrium while no smaller
subset does (a set is tested only when no falling set is contained in it:
fewer contacts never make equilibrium easier). Undecided sets do not count.

Observed-scene consistency: X is first checked with all neighbours present.
Where the paper's (or the elastic) model has no equilibrium even then (pose
noise, or the paper's case (b) letting an acting block push only straight
down), X is listed as ``inconsistent`` and its relations are decided with the
cone model, labelled ``cone-fallback`` (not ``certificate``: the model asked
for did not decide them, and its "no" may have been a local Ipopt answer);
where the cone model has none either, no SUPP is decided for X (``unknown``).

Tolerance and marginal decisions (solvers.tolerances): every path judges
equilibrium to within RESIDUAL_TOL, the friction bounds included. A target
that stays only by that tolerance is ``marginal``: SUPP is not decided, but
SuppResult.marginal lists the pair, and the planner (relscene.planning) counts
it as a supporter, since for safety the doubt counts against removal.
"""

from __future__ import annotations

import itertools
import multiprocessing
import os
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

from relscene.relations.scene import id_key
from relscene.solvers.conic import RESIDUAL_TOL, ConicProgram, Status, coherent_friction, residual
from relscene.solvers.directions import aligned_forces, sector_search
from relscene.solvers.geometry import GeometryTarget, geometry_targets
from relscene.solvers.problem import TargetProblem
from relscene.solvers.tolerances import MARGINAL_TOL

MODELS = ("paper", "cone", "elastic")
# The paper model certifies a stay by the relaxation with its friction directions fixed (directions.aligned_forces) before
# Ipopt runs. False: Ipopt decides those questions, as before 2026-12-16 (docs/perception.md counts where they differ).
FIXED_DIRECTIONS = True


@dataclass(frozen=True)
class Decision:
    """One (supporter, target) decision; supp is None when undecided."""

    supporter: str
    target: str
    supp: bool | None
    model: str
    decided_by: str  # "geometry" | "certificate" | "cone-fallback" | "ipopt" | "elastic" | "unknown"
    detail: str
    marginal: bool = False  # stays only by the tolerance (solvers.tolerances); the planner counts it as a support


@dataclass(frozen=True)
class TargetOutcome:
    target: str
    inconsistent: str | None  # reason, when the observed scene has no equilibrium in the chosen model
    decisions: tuple[Decision, ...]
    ipopt_solves: int
    sets: tuple[tuple[str, ...], ...] = ()  # minimal support sets of two or more neighbours
    solves: int = 0  # convex (or elastic) programs solved
    geometry: int = 0  # questions answered by solvers.geometry's rules, without a program


@dataclass(frozen=True)
class SuppResult:
    supp: tuple[tuple[str, str], ...]
    inconsistent: tuple[tuple[str, str], ...]  # (target, reason)
    decisions: tuple[Decision, ...]
    ipopt_solves: int
    sets: tuple[tuple[tuple[str, ...], str], ...] = ()  # (supporters, target): removing all of them drops the target
    marginal: tuple[tuple[str, str], ...] = ()  # (z, x): x stays without z only by the tolerance; planned as a support
    solves: int = 0  # convex (or elastic) programs solved, over all targets
    geometry: int = 0  # questions answered by geometry alone (solvers.geometry)


class _PaperTarget:
    """The paper model for one target: geometry first, then the relaxation, Ipopt (built lazily) where needed."""

    def __init__(self, problem: TargetProblem, mu_max: float, geometry: bool | GeometryTarget = True):
        self.problem, self.mu_max = problem, mu_max
        self.geometry = _rules(geometry, problem, mu_max, "relaxation")
        self._relaxation = None
        self.program = None
        self.ipopt_solves = self.solves = self.geometry_decisions = 0
        self.aligned = 0  # questions certified by aligned_forces (Ipopt runs they saved)
        self.sectors = self.sector_programs = 0  # questions decided by sector_search, and its convex programs

    @property
    def relaxation(self) -> ConicProgram:
        if self._relaxation is None:
            self._relaxation = ConicProgram(self.problem, "relaxation", self.mu_max)
        return self._relaxation

    def feasible(self, removed: frozenset[str]) -> tuple[bool | None, str, str, bool]:
        """(stays?, decided_by, detail, marginal) for the target with ``removed`` gone."""
        if self.geometry is not None:
            ok, why = self.geometry.decide(removed)
            if ok is not None:  # exact: a stay by geometry has an exact solution, never only the tolerance
                self.geometry_decisions += 1
                return ok, "geometry", why, False
        self.solves += 1
        rel = self.relaxation.decide(removed)
        if rel.status == Status.INFEASIBLE:
            return False, "certificate", f"convex relaxation infeasible ({rel.solver_status})", False
        if rel.status == Status.FEASIBLE:
            forces = coherent_friction(self.problem, rel.forces)
            r = residual(self.problem, forces)
            if r <= RESIDUAL_TOL:
                # marginal only where the relaxation itself needs the tolerance (exactly infeasible); a residual
                # left by projecting nearly coherent friction is the projection's, not a friction shortfall
                text = "relaxation solution solves the paper's program"
                text += f", {rel.solver_status}" if rel.marginal else ""
                return True, "certificate", text, rel.marginal
            if FIXED_DIRECTIONS:
                aligned = aligned_forces(self.problem, self.mu_max, rel.forces, removed)
                if aligned is not None:  # the relaxation's friction directions fixed: a solution of the paper's program, no Ipopt
                    self.aligned += 1
                    r = residual(self.problem, aligned)
                    text = f"relaxation with its friction directions fixed solves the paper's program (residual {r:.1e})"
                    return True, "certificate", text, r > MARGINAL_TOL  # marginal as on Ipopt's path
                # one group's friction angle open: sectors of it (solvers.directions)
                stays, found, programs = sector_search(self.problem, self.mu_max, removed)
                self.sector_programs += programs
                if stays is False:
                    self.sectors += 1
                    return False, "certificate", f"no friction direction solves the paper's program ({programs} sector programs)", False
                if stays:
                    self.sectors += 1
                    r = residual(self.problem, found)
                    text = f"a friction direction found by sectors solves the paper's program (residual {r:.1e})"
                    return True, "certificate", text, r > MARGINAL_TOL
        if self.program is None:
            from relscene.solvers.paper import PaperProgram  # casadi only where Ipopt is needed

            self.program = PaperProgram(self.problem, self.mu_max)
        x0 = self.program.from_forces(forces) if rel.status == Status.FEASIBLE else None
        result = self.program.solve(removed, x0)
        self.ipopt_solves += result.starts
        if result.feasible is None:
            return None, "unknown", f"Ipopt: {result.return_status}", False
        text = f"Ipopt: {result.return_status}, residual {result.residual:.1e}" + (" (only by the tolerance)" if result.marginal else "")
        return result.feasible, "ipopt", text, result.marginal


class _ProgramTarget:
    """A model answered by one program per removal: the cone SOCP (exact) or the elastic solve (local)."""

    prefetch = None  # sets -> None: answer these removals together before they are asked (the elastic batch solver)

    def __init__(self, make_solve, label: str, decided_by: str, geometry: GeometryTarget | None = None):
        self.make_solve, self.label, self.decided_by, self.geometry = make_solve, label, decided_by, geometry
        self._solve = None  # removed -> ConicResult, built at the first question geometry leaves open
        self.solves = self.geometry_decisions = 0

    def solve(self, removed: frozenset[str]):
        if self._solve is None:
            self._solve = self.make_solve()
        return self._solve(removed)

    def feasible(self, removed: frozenset[str]) -> tuple[bool | None, str, str, bool]:
        if self.geometry is not None:
            ok, why = self.geometry.decide(removed)
            if ok is not None:
                self.geometry_decisions += 1
                return ok, "geometry", why, False
        self.solves += 1
        res = self.solve(removed)
        if res.status == Status.UNKNOWN:
            return None, "unknown", f"{self.label}: {res.solver_status}", False
        return res.status == Status.FEASIBLE, self.decided_by, f"{self.label}: {res.solver_status}", res.marginal


def _model_target(model: str, problem: TargetProblem, mu_max: float, geometry: bool = True, batch=None):
    """The object that answers "can the target stay without these neighbours?" in a model.

    geometry=False leaves out solvers.geometry's rules (the tests compare them with the programs); a
    GeometryTarget is used as the target's rules (geometry_targets builds a chunk's at once).
    batch: the elastic model's answers for a chunk of targets (_ElasticAnswers), when its batch solver is used.
    """
    if model == "paper":
        return _PaperTarget(problem, mu_max, geometry)
    if model == "cone":
        rules = _rules(geometry, problem, mu_max, "cone")
        return _ProgramTarget(lambda: ConicProgram(problem, "cone", mu_max).decide, "cone SOCP", "certificate", rules)
    if model == "elastic":
        if batch is not None:
            target = _ProgramTarget(lambda: lambda removed: batch.answer(problem.target, removed), "elastic", "elastic")
            target.prefetch = lambda sets: batch.prefetch(problem.target, sets)
            return target
        from relscene.solvers.elastic import ElasticProgram

        return _ProgramTarget(lambda: ElasticProgram(problem, mu_max).solve, "elastic", "elastic")
    raise ValueError(f"unknown model {model!r}")


def _rules(geometry, problem: TargetProblem, mu_max: float, model: str) -> GeometryTarget | None:
    if isinstance(geometry, GeometryTarget):
        return geometry
    return GeometryTarget(problem, mu_max, model) if geometry else None


def support_sets(target, supporters, singles, max_set: int) -> tuple[tuple[str, ...], ...]:
    """Minimal sets of 2..max_set supporters whose joint removal the target cannot stand.

    target.feasible(removed) answers (True/False/None, ...); singles are the
    supporters already known to be SUPP on their own (no set contains them).
    """
    falling = [frozenset([z]) for z in singles]
    found = []
    rest = [z for z in supporters if z not in singles]
    for size in range(2, min(max_set, len(rest)) + 1):
        # a set of this size never contains another: the sets to test are known before the first is
        combos = [c for c in itertools.combinations(rest, size) if not any(f <= frozenset(c) for f in falling)]
        if getattr(target, "prefetch", None) is not None:
            target.prefetch([frozenset(c) for c in combos])  # the elastic batch solver: all of them in one solve
        for combo in combos:
            s = frozenset(combo)
            if target.feasible(s)[0] is False:
                falling.append(s)
                found.append(combo)
    return tuple(found)


class _ElasticAnswers:
    """The elastic model's questions of several scenes' targets, solved together (solvers.elastic_batch).

    Every target as observed and every single removal in one vectorised
    solve (speculate=True: the removals of targets that turn out not to stand
    as observed are solved too, unused, which costs less than a second solve's
    fixed number of numpy steps); with speculate=False the observed questions
    first and then only the removals of the targets that stand, in two. Rows of
    one solve do not interact (solvers.elastic_batch), so both give the same
    answers. Any other question (support sets) is solved when asked.
    problem_sets: one sequence of TargetProblems per scene (pose samples share
    one batch).
    """

    def __init__(self, problem_sets, mu_max: float, speculate: bool = True):
        from relscene.solvers.elastic_batch import ElasticBatch

        flat = [p for ps in problem_sets for p in ps]
        self.batch = ElasticBatch(flat, mu_max)
        self.index = {}
        for k, ps in enumerate(problem_sets):
            for p in ps:
                self.index[(k, p.target)] = len(self.index)
        first = [(i, frozenset()) for i in range(len(flat))]
        if speculate:
            rest = [(i, frozenset([z])) for i, p in enumerate(flat) for z in p.removable]
            self.known = dict(zip(first + rest, self.batch.solve(first + rest), strict=True))
            return
        self.known = dict(zip(first, self.batch.solve(first), strict=True))
        rest = [
            (i, frozenset([z])) for i, p in enumerate(flat) if self.known[(i, frozenset())].status == Status.FEASIBLE for z in p.removable
        ]
        self.known.update(zip(rest, self.batch.solve(rest), strict=True))

    def answer(self, scene: int, target: str, removed: frozenset[str]):
        key = (self.index[(scene, target)], frozenset(removed))
        if key not in self.known:
            self.known[key] = self.batch.solve([key])[0]
        return self.known[key]

    def prefetch(self, scene: int, target: str, sets) -> None:
        """Solve the questions (target, removed) for each removed set in sets not answered yet, in one batch."""
        keys = [k for k in dict.fromkeys((self.index[(scene, target)], frozenset(r)) for r in sets) if k not in self.known]
        self.known.update(zip(keys, self.batch.solve(keys), strict=True))

    def of_scene(self, scene: int):
        """The answers of one scene's targets, as decide_target asks them."""
        return _SceneAnswers(self, scene)


@dataclass(frozen=True)
class _SceneAnswers:
    answers: _ElasticAnswers
    scene: int

    def answer(self, target: str, removed: frozenset[str]):
        return self.answers.answer(self.scene, target, removed)

    def prefetch(self, target: str, sets) -> None:
        self.answers.prefetch(self.scene, target, sets)


NO_CONE_EQUILIBRIUM = "cone model has no equilibrium as observed"  # in an inconsistent target's reason: nothing decides it
ELASTIC_SOLVERS = ("batch", "minpack")  # solvers.elastic_batch (default), solvers.elastic (scipy MINPACK per question)


def decide_target(problem: TargetProblem, model: str, mu_max: float, max_set: int = 1, batch=None, rules=None) -> TargetOutcome:
    """Every SUPP decision for one target block, and its minimal support sets up to max_set neighbours.

    batch: the elastic model's answers of the chunk the target is in (_ElasticAnswers), or None.
    rules: the target's GeometryTarget in the model (solvers.geometry.geometry_targets), or None to build it here.
    """
    primary = _model_target(model, problem, mu_max, True if rules is None else rules, batch=batch)
    target, used = primary, model
    inconsistent = None
    sets: tuple[tuple[str, ...], ...] = ()
    ok, how, detail, _ = target.feasible(frozenset())
    fallback = False
    if ok is not True and used != "cone":
        inconsistent = f"{used} model has no equilibrium as observed ({detail}); decided with the cone model"
        target, used, fallback = _model_target("cone", problem, mu_max), "cone", True
        ok, how, detail, _ = target.feasible(frozenset())
    if ok is not True:
        reason = f"{NO_CONE_EQUILIBRIUM} ({detail}): pose noise, or too little friction (mu_max, less any friction margin)"
        inconsistent = reason if inconsistent is None else inconsistent + "; " + reason
        decisions = [Decision(z, problem.target, None, used, "unknown", "target inconsistent") for z in problem.removable]
    else:
        decisions = []
        new, x = object.__new__, problem.target
        zs = problem.removable
        rules = None if fallback else target.geometry
        known = rules.singles(zs) if rules is not None else [(None, "")] * len(zs)
        geometric = 0
        for z, (ok, detail) in zip(zs, known, strict=True):
            if ok is not None:  # the rules' answer, as feasible would give it, without its calls
                how, marginal = "geometry", False
                geometric += 1
            else:
                ok, how, detail, marginal = target.feasible(frozenset([z]))
            if fallback and how in ("certificate", "geometry"):
                how = "cone-fallback"  # the cone model's answer (its detail says how), for a model that could not balance the scene
            # Decision(z, x, ...) filled in directly: the frozen dataclass's __init__ (a call and seven
            # object.__setattr__) was a third of the Python time per question, 25 000 questions at 2000 cartons
            d = new(Decision)
            d.__dict__.update(
                supporter=z,
                target=x,
                supp=None if ok is None else not ok,
                model=used,
                decided_by=how,
                detail=detail,
                marginal=bool(marginal and ok),
            )
            decisions.append(d)
        target.geometry_decisions += geometric
        if max_set > 1:
            sets = support_sets(target, problem.removable, {d.supporter for d in decisions if d.supp}, max_set)
    answered = {id(primary): primary, id(target): target}.values()
    return TargetOutcome(
        problem.target,
        inconsistent,
        tuple(decisions),
        getattr(primary, "ipopt_solves", 0),
        sets,
        sum([t.solves for t in answered]),
        sum([t.geometry_decisions for t in answered]),
    )


def _decide_chunk(args):
    problems, model, mu_max, max_set, solver = args
    batch = _ElasticAnswers([problems], mu_max).of_scene(0) if model == "elastic" and solver == "batch" and problems else None
    if model in ("paper", "cone"):  # the geometry rules' flags of the whole chunk in one numpy pass
        rules = geometry_targets(problems, mu_max, "cone" if model == "cone" else "relaxation")
        return [decide_target(p, model, mu_max, max_set, batch, r) for p, r in zip(problems, rules, strict=True)]
    return [decide_target(p, model, mu_max, max_set, batch) for p in problems]


def default_jobs() -> int:
    """The cores this process may use; 1 inside a daemonic process (a Dask or multiprocessing worker), which may not
    start processes of its own."""
    if multiprocessing.current_process().daemon:
        return 1
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


def default_supp_jobs(model: str, max_set: int, elastic_solver: str = "batch") -> int:
    """Worker processes for SUPP when none are asked for: one where the geometry rules leave little to solve.

    Measured (docs/speed.md): with the paper or cone model and pairwise SUPP a
    target costs about a millisecond, and two workers took longer than one on a
    2000-carton container (pickling 2000 targets and 25 000 decisions cost the
    main process 0.9 s of CPU); the elastic model and support sets cost ten
    times more per target, and there every core pays. The elastic model's
    batch solver (solvers.elastic_batch) answers a whole scene's pairwise
    questions in one vectorised solve, which worker chunks would split.
    """
    one = model in ("paper", "cone") or (model == "elastic" and elastic_solver == "batch")
    return 1 if one and max_set <= 1 else default_jobs()


def decide_supp(
    problems, model: str = "paper", mu_max: float = 0.5, jobs: int | None = None, max_set: int = 1, elastic_solver: str = "batch"
) -> SuppResult:
    """SUPP relations of all targets, in worker processes when jobs > 1.

    max_set >= 2 also finds each target's minimal support sets of up to that
    many neighbours (module docstring). Results do not depend on jobs: each
    target is decided on its own and the outputs are sorted. elastic_solver:
    one of ELASTIC_SOLVERS, how the elastic model's equations are solved.
    """
    if elastic_solver not in ELASTIC_SOLVERS:
        raise ValueError(f"unknown elastic solver {elastic_solver!r}")
    problems = list(problems)
    jobs = default_supp_jobs(model, max_set, elastic_solver) if jobs is None else max(1, int(jobs))
    if jobs == 1 or len(problems) < 4:
        outcomes = _decide_chunk((problems, model, mu_max, max_set, elastic_solver))
    else:
        # interleaved chunks balance heavy and light targets across workers
        n_chunks = min(len(problems), jobs * 4)
        chunks = [(problems[i::n_chunks], model, mu_max, max_set, elastic_solver) for i in range(n_chunks)]
        with ProcessPoolExecutor(max_workers=jobs) as pool:
            parts = list(pool.map(_decide_chunk, chunks))
        # back in the problems' order, as one process meets them: _result's sort keeps ids of equal keys ("1", "01")
        # in the order it meets them, so the chunks' order would write them otherwise than jobs=1
        outcomes = [parts[k % n_chunks][k // n_chunks] for k in range(len(problems))]
    return _result(outcomes)


def decide_supp_scenes(problem_sets, model: str = "paper", mu_max: float = 0.5, max_set: int = 1, elastic_solver: str = "batch"):
    """decide_supp (one process) of several scenes, e.g. pose samples: one SuppResult per scene.

    With the elastic model's batch solver every scene's questions are solved
    together, so a sample costs about as many numpy operations as one scene
    (solvers.elastic_batch); other models decide the scenes one by one.
    """
    problem_sets = [list(ps) for ps in problem_sets]
    if model != "elastic" or elastic_solver != "batch" or not any(problem_sets):
        return [decide_supp(ps, model, mu_max, 1, max_set, elastic_solver) for ps in problem_sets]
    answers = _ElasticAnswers(problem_sets, mu_max)
    return [_result([decide_target(p, model, mu_max, max_set, answers.of_scene(k)) for p in ps]) for k, ps in enumerate(problem_sets)]


def _by_ids(decisions: list[Decision]) -> list[Decision]:
    """Decisions sorted by (id_key(supporter), id_key(target)), stably, on integer ranks of the keys.

    The same order as sorting on the id_key pairs (ids of equal keys share a
    rank), but the 25 000 decisions of a 2000-carton container compare two
    ints instead of two nested tuples: the sort took 40 ms there and grows as
    n log n (docs/speed.md, "branch speed4").
    """
    keys: dict[str, tuple] = {}
    for d in decisions:
        if d.supporter not in keys:
            keys[d.supporter] = id_key(d.supporter)
        if d.target not in keys:
            keys[d.target] = id_key(d.target)
    distinct = sorted(set(keys.values()))
    at = dict(zip(distinct, range(len(distinct)), strict=True))
    rank = {i: at[k] for i, k in keys.items()}
    n = len(distinct)
    key = [rank[d.supporter] * n + rank[d.target] for d in decisions]
    return [decisions[i] for i in sorted(range(len(decisions)), key=key.__getitem__)]  # stable; no Python call per decision


def _result(outcomes) -> SuppResult:
    """The SuppResult of targets' outcomes, sorted (results do not depend on how targets were grouped)."""
    decisions = _by_ids([d for o in outcomes for d in o.decisions])
    supp = tuple([(d.supporter, d.target) for d in decisions if d.supp])  # comprehensions: no generator step per pair
    marginal = tuple([(d.supporter, d.target) for d in decisions if d.marginal])
    inconsistent = tuple(sorted(((o.target, o.inconsistent) for o in outcomes if o.inconsistent), key=lambda t: id_key(t[0])))
    sets = tuple(
        sorted(
            ((tuple(sorted(c, key=id_key)), o.target) for o in outcomes for c in o.sets),
            key=lambda t: ([id_key(z) for z in t[0]], id_key(t[1])),
        )
    )
    return SuppResult(
        supp,
        inconsistent,
        tuple(decisions),
        sum([o.ipopt_solves for o in outcomes]),
        sets,
        marginal,
        sum([o.solves for o in outcomes]),
        sum([o.geometry for o in outcomes]),
    )

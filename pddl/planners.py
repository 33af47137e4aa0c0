"""Planner calls through unified-planning: engine discovery, kind checks, solving, validation."""

from __future__ import annotations

import contextlib
import os
import tempfile
import time
from dataclasses import dataclass

from unified_planning.engines import CompilationKind, PlanGenerationResultStatus, ValidationResultStatus
from unified_planning.plans import ActionInstance, SequentialPlan
from unified_planning.shortcuts import MinimizeSequentialPlanLength, OneshotPlanner, PlanValidator, get_environment

# defined in pddl.fastdownward (no unified-planning import), so that a plan can start without unified-planning
from relscene.pddl.fastdownward import DEFAULT_OPTIMAL_PLANNER, DEFAULT_PLANNER  # noqa: E402, F401
from relscene.pddl.model import GROUNDING_STEPS, compile_chain
from relscene.relations.errors import PlannerError

SOLVED = (PlanGenerationResultStatus.SOLVED_SATISFICING, PlanGenerationResultStatus.SOLVED_OPTIMALLY)
UNSOLVABLE = (PlanGenerationResultStatus.UNSOLVABLE_PROVEN, PlanGenerationResultStatus.UNSOLVABLE_INCOMPLETELY)

# tried in order until the engine supports the problem's kind
_DISJUNCTIONS = (("up_disjunctive_conditions_remover", CompilationKind.DISJUNCTIVE_CONDITIONS_REMOVING),)
_NEGATIONS = (("up_negative_conditions_remover", CompilationKind.NEGATIVE_CONDITIONS_REMOVING),)
COMPILATIONS = (
    (),
    GROUNDING_STEPS,
    GROUNDING_STEPS + _NEGATIONS,
    GROUNDING_STEPS + _DISJUNCTIONS,  # support sets: one disjunction per set and member
    GROUNDING_STEPS + _DISJUNCTIONS + _NEGATIONS,
)


def installed_planners() -> tuple[str, ...]:
    """Names of the installed unified-planning engines that are one-shot planners."""
    factory = get_environment().factory
    names = []
    for name in factory.engines:
        if "[" in name:  # meta engines such as oversubscription[...]
            continue
        try:
            if factory.engine(name).is_oneshot_planner():
                names.append(name)
        except Exception:  # an engine package that fails to import is not installed for us
            continue
    return tuple(sorted(names))


@dataclass(frozen=True)
class PlannerOutcome:
    """What an engine returned: status "solved" or "unsolvable", the plan's actions (of the given problem)."""

    status: str
    actions: tuple
    planner: str
    optimal: bool
    compiled: tuple[str, ...]
    time_s: float


def _variants(problem, optimal: bool):
    """(compilation steps, problem, map_back) to try in order, compiled lazily.

    With optimal, first with a plan-length metric, then without (a satisficing
    engine the user named still plans). Compiled for real: the kinds that
    compilers predict (resulting_problem_kind) are too conservative.
    """
    variants = [problem]
    if optimal and not problem.quality_metrics:
        with_metric = problem.clone()
        with_metric.add_quality_metric(MinimizeSequentialPlanLength())
        variants.insert(0, with_metric)
    for variant in variants:
        for steps in COMPILATIONS:
            compiled, map_back = compile_chain(variant, steps) if steps else (variant, lambda plan: plan)
            yield steps, compiled, map_back


@contextlib.contextmanager
def _private_cwd():
    """Run in a fresh temporary working directory, then return.

    Fast Downward's driver writes its translation to ``output.sas`` in the
    working directory (unified-planning starts it there), so planners run by
    parallel processes from one directory (``relscene batch --jobs``) would
    read each other's tasks.
    """
    old = os.getcwd()
    with tempfile.TemporaryDirectory(prefix="relscene-planner-") as tmp:
        os.chdir(tmp)
        try:
            yield
        finally:
            os.chdir(old)


def solve(problem, planner: str = DEFAULT_PLANNER, *, optimal: bool = False) -> PlannerOutcome:
    """Solve a safe-unloading problem with the named engine (see _solve), in a private working directory."""
    with _private_cwd():
        return _solve(problem, planner, optimal=optimal)


def _solve(problem, planner: str, *, optimal: bool) -> PlannerOutcome:
    """Solve a safe-unloading problem with the named engine.

    optimal: ask for a plan of minimal length (a quality metric the engine must
    support optimally). Where the engine cannot take the problem's kind, its
    universal precondition (and negative conditions) are compiled away with
    unified-planning's compilers first. Raises PlannerError on failure.
    """
    if planner not in installed_planners():
        raise PlannerError(f"planner '{planner}' is not installed (installed: {', '.join(installed_planners())})")
    engine = get_environment().factory.engine(planner)
    result = None
    t0 = time.perf_counter()
    for steps, compiled, map_back in _variants(problem, optimal):  # noqa: B007 (the loop's last values are used after it)
        if not engine.supports(compiled.kind):
            continue
        with OneshotPlanner(name=planner) as engine_instance:
            result = engine_instance.solve(compiled)
        # engines may claim a kind and refuse it at run time (fast-downward-opt: axioms)
        if result.status != PlanGenerationResultStatus.UNSUPPORTED_PROBLEM:
            break
    if result is None or result.status == PlanGenerationResultStatus.UNSUPPORTED_PROBLEM:
        raise PlannerError(f"planner '{planner}' cannot take this problem (kind: {', '.join(sorted(problem.kind.features))})")
    elapsed = time.perf_counter() - t0
    names = tuple(n for n, _ in steps)
    if result.status in UNSOLVABLE:
        return PlannerOutcome("unsolvable", (), planner, False, names, elapsed)
    if result.status not in SOLVED or result.plan is None:
        log = " ".join(str(m.message).strip().splitlines()[-1] for m in result.log_messages or [] if str(m.message).strip())
        raise PlannerError(f"planner '{planner}' failed: {result.status.name}{': ' + log[:300] if log else ''}")
    proven = result.status == PlanGenerationResultStatus.SOLVED_OPTIMALLY
    return PlannerOutcome("solved", tuple(map_back(result.plan).actions), planner, proven, names, elapsed)


def validate(problem, actions) -> bool:
    """Whether the actions, in this order, are a valid plan of the problem (unified-planning's validator)."""
    with PlanValidator(name="sequential_plan_validator") as validator:
        return validator.validate(problem, SequentialPlan(list(actions))).status == ValidationResultStatus.VALID


def lifted_actions(problem, objects):
    """remove(o) action instances of the lifted problem for PDDL object names."""
    remove = problem.action("remove")
    return [ActionInstance(remove, (problem.object(o),)) for o in objects]


def grounded_actions(problem, action_names):
    """Action instances of a grounded problem by action name."""
    return [ActionInstance(problem.action(a)) for a in action_names]

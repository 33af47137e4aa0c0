"""The safe-unloading domain and problems as unified-planning models.

``build_problem`` is the lifted model of domains/safe-unloading.pddl (a test
parses the file and compares). ``ground_problem`` compiles its universal
precondition away with unified-planning's own compilers, for engines that
cannot take it (pyperplan; Fast Downward's optimal configurations, which
refuse the axioms its translator makes of it).
"""

from __future__ import annotations

from unified_planning.engines import CompilationKind
from unified_planning.shortcuts import (
    And,
    BoolType,
    Compiler,
    Equals,
    Exists,
    Fluent,
    Forall,
    Implies,
    InstantaneousAction,
    Not,
    Object,
    Or,
    Problem,
    UserType,
    Variable,
    get_environment,
)

from relscene.pddl.names import pddl_names
from relscene.pddl.task import UnloadingTask
from relscene.relations.scene import id_key

get_environment().credits_stream = None  # engines print banners otherwise
DOMAIN_NAME = "safe-unloading"
# unified-planning's compilers that take the universal precondition away
GROUNDING_STEPS = (("up_quantifiers_remover", CompilationKind.QUANTIFIERS_REMOVING), ("up_grounder", CompilationKind.GROUNDING))


def _domain(problem_name: str, sets: bool = False):
    """(problem, block type, fluents by name) of the domain, with support sets or without."""
    block = UserType("block")
    fluents = {
        "present": Fluent("present", BoolType(), b=block),
        "static": Fluent("static", BoolType(), b=block),
        "supports": Fluent("supports", BoolType(), z=block, x=block),
        "acts-on": Fluent("acts-on", BoolType(), a=block, b=block),
    }
    present, static, supports = fluents["present"], fluents["static"], fluents["supports"]
    remove = InstantaneousAction("remove", x=block)
    x = remove.parameter("x")
    y = Variable("y", block)
    conditions = [present(x), Not(static(x)), Forall(Implies(supports(x, y), Not(present(y))), y)]
    if sets:
        group = UserType("group")
        fluents["member"] = member = Fluent("member", BoolType(), z=block, s=group)
        fluents["set-supports"] = set_supports = Fluent("set-supports", BoolType(), s=group, x=block)
        s, w = Variable("s", group), Variable("w", block)
        another_stays = Exists(And(member(w, s), Not(Equals(w, x)), present(w)), w)
        conditions.append(Forall(Implies(And(member(x, s), set_supports(s, y), present(y)), another_stays), s, y))
    # one conjunction, as the domain file has it, so that the parsed file equals this model
    remove.add_precondition(And(*conditions))
    remove.add_effect(present(x), False)
    problem = Problem(problem_name)
    for f in fluents.values():
        problem.add_fluent(f, default_initial_value=False)
    problem.add_action(remove)
    return problem, block, fluents


def domain_name(task: UnloadingTask) -> str:
    """The domain a task's problem belongs to: with support sets only where it has some."""
    return DOMAIN_NAME + "-sets" if task.sets else DOMAIN_NAME


def group_names(task: UnloadingTask) -> list[str]:
    """PDDL names of a task's support sets, in task order (block names start with "b-" or are "ground")."""
    return [f"s-{i + 1}" for i in range(len(task.sets))]


def build_domain(sets: bool = False) -> Problem:
    """The domain alone: a problem with types, predicates and the remove action."""
    return _domain(DOMAIN_NAME + "-sets" if sets else DOMAIN_NAME, sets)[0]


def build_problem(task: UnloadingTask, names: dict[str, str] | None = None) -> Problem:
    """The lifted unified-planning problem of a task (objects and facts sorted)."""
    names = names or pddl_names(task.blocks)
    problem, block, f = _domain(task.name, bool(task.sets))
    present, static, supports, acts_on = f["present"], f["static"], f["supports"], f["acts-on"]
    objects = {b: Object(names[b], block) for b in sorted(task.blocks, key=id_key)}
    problem.add_objects(objects.values())
    for b, o in objects.items():
        problem.set_initial_value(present(o), True)
        if b in task.static:
            problem.set_initial_value(static(o), True)
    for z, x in sorted(task.supp, key=lambda p: (id_key(p[0]), id_key(p[1]))):
        problem.set_initial_value(supports(objects[z], objects[x]), True)
    for a, b in sorted(task.act, key=lambda p: (id_key(p[0]), id_key(p[1]))):
        problem.set_initial_value(acts_on(objects[a], objects[b]), True)
    if task.sets:
        groups = [Object(n, UserType("group")) for n in group_names(task)]
        problem.add_objects(groups)
        for g, (members, x) in zip(groups, task.sets, strict=True):
            for z in members:
                problem.set_initial_value(f["member"](objects[z], g), True)
            problem.set_initial_value(f["set-supports"](g, objects[x]), True)
    problem.add_goal(And(*(Not(present(objects[b])) for b in task.goal_blocks)))
    return problem


def build_grounded(task: UnloadingTask, names: dict[str, str] | None = None) -> tuple[Problem, dict[str, str]]:
    """The task grounded by relscene: one action per movable block, from the SUPP graph.

    ``remove_<name>`` needs the block present and every block it supports
    removed; its effect makes it absent and removed. Two positive fluents keep
    it plain STRIPS, which every engine takes. Support sets add one positive
    disjunction per set the block is in: the set's target removed, or another
    member present. It is what unified-planning's
    quantifier remover and grounder make of the lifted problem once the static
    ``supports`` facts are simplified away (a test checks both accept the same
    orders), built directly in O(#SUPP) instead of O(#blocks^2).

    Returns the problem and the map action name -> block id.
    """
    names = names or pddl_names(task.blocks)
    block = UserType("block")
    present = Fluent("present", BoolType(), b=block)
    removed = Fluent("removed", BoolType(), b=block)
    problem = Problem(task.name)
    problem.add_fluent(present, default_initial_value=False)
    problem.add_fluent(removed, default_initial_value=False)
    objects = {b: Object(names[b], block) for b in sorted(task.blocks, key=id_key)}
    problem.add_objects(objects.values())
    for o in objects.values():
        problem.set_initial_value(present(o), True)
    actions = {}
    for b in task.movable:
        action = InstantaneousAction(f"remove_{names[b]}")
        conditions = [present(objects[b])]
        for others, x in sorted(task.holds.get(b, ()), key=lambda h: (len(h[0]), id_key(h[1]))):
            if others:  # a support set: its target gone, or another member still there
                conditions.append(Or(removed(objects[x]), *(present(objects[w]) for w in others)))
            else:  # SUPP(b, x): x gone first
                conditions.append(removed(objects[x]))
        action.add_precondition(And(*conditions))
        action.add_effect(present(objects[b]), False)
        action.add_effect(removed(objects[b]), True)
        problem.add_action(action)
        actions[action.name] = b
    problem.add_goal(And(*(removed(objects[g]) for g in task.goal_blocks)))
    return problem, actions


def ground_problem(problem: Problem):
    """Compile the universal precondition away (UP compilers: quantifiers, grounding).

    Returns (compiled problem, map_back) where map_back turns a plan of the
    compiled problem into one of the lifted problem. Negative conditions are
    compiled away too when an engine needs that (see pddl.planners).
    """
    return compile_chain(problem, GROUNDING_STEPS)


def compile_chain(problem: Problem, steps):
    """Apply (compiler name, kind) steps in order; returns (problem, map_back(plan))."""
    results = []
    for name, kind in steps:
        with Compiler(name=name) as compiler:
            results.append(compiler.compile(problem, kind))
        problem = results[-1].problem

    def map_back(plan):
        for r in reversed(results):
            plan = plan.replace_action_instances(r.map_back_action_instance)
        return plan

    return problem, map_back

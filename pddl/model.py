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
    Int,
    MinimizeActionCosts,
    Not,
    Object,
    Or,
    Problem,
    RealType,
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


def _cell_domain(problem_name: str, together: bool):
    """(problem, types by name, fluents by name) of domains/safe-unloading-reach.pddl, or -together.pddl with group steps."""
    block, group, corridor = UserType("block"), UserType("group"), UserType("corridor")
    types = {"block": block, "group": group, "corridor": corridor}
    fluents = {
        "present": Fluent("present", BoolType(), b=block),
        "static": Fluent("static", BoolType(), b=block),
        "supports": Fluent("supports", BoolType(), z=block, x=block),
        "acts-on": Fluent("acts-on", BoolType(), a=block, b=block),
        "member": Fluent("member", BoolType(), z=block, s=group),
        "set-supports": Fluent("set-supports", BoolType(), s=group, x=block),
        "blocks-door": Fluent("blocks-door", BoolType(), y=block, x=block),
        "blocks-top": Fluent("blocks-top", BoolType(), y=block, x=block),
        "access": Fluent("access", BoolType(), c=corridor),
    }
    if together:
        types["unit"] = unit = UserType("unit")
        fluents["in"] = Fluent("in", BoolType(), x=block, u=unit)
        fluents["group-cost"] = Fluent("group-cost", RealType())
    f = fluents
    present, static, supports, member, set_supports, access = (
        f[k] for k in ("present", "static", "supports", "member", "set-supports", "access")
    )
    problem = Problem(problem_name)
    for fl in fluents.values():
        problem.add_fluent(fl, default_initial_value=0 if fl.name == "group-cost" else False)
    constants = {c: Object(c, corridor) for c in ("door", "top")}
    problem.add_objects(constants.values())
    y, s, w = Variable("y", block), Variable("s", group), Variable("w", block)
    costs = {}
    for c in ("door", "top"):
        remove = InstantaneousAction(f"remove-{c}", x=block)
        x = remove.parameter("x")
        another_stays = Exists(And(member(w, s), Not(Equals(w, x)), present(w)), w)
        remove.add_precondition(
            And(
                access(constants[c]),
                present(x),
                Not(static(x)),
                Forall(Implies(supports(x, y), Not(present(y))), y),
                Forall(Implies(And(member(x, s), set_supports(s, y), present(y)), another_stays), s, y),
                Forall(Implies(f[f"blocks-{c}"](y, x), Not(present(y))), y),
            )
        )
        remove.add_effect(present(x), False)
        problem.add_action(remove)
        costs[remove] = Int(1)
    if together:
        inside = f["in"]
        for c in ("door", "top"):
            take = InstantaneousAction(f"remove-together-{c}", u=types["unit"])
            u = take.parameter("u")
            x = Variable("x", block)
            outside_stays = Exists(And(member(w, s), Not(inside(w, u)), present(w)), w)
            take.add_precondition(
                And(
                    access(constants[c]),
                    Forall(Implies(inside(x, u), And(present(x), Not(static(x)))), x),
                    Forall(Implies(And(inside(x, u), supports(x, y), present(y)), inside(y, u)), x, y),
                    Forall(
                        Implies(And(inside(x, u), member(x, s), set_supports(s, y), present(y), Not(inside(y, u))), outside_stays), x, s, y
                    ),
                    Forall(Implies(And(inside(x, u), f[f"blocks-{c}"](y, x), present(y)), inside(y, u)), x, y),
                )
            )
            take.add_effect(present(x), False, condition=inside(x, u), forall=[x])
            problem.add_action(take)
            costs[take] = f["group-cost"]()
        problem.add_quality_metric(MinimizeActionCosts(costs, default=Int(0)))
    return problem, types, fluents


def domain_name(task: UnloadingTask) -> str:
    """The domain a task's problem belongs to: with group steps, corridors or support sets only where it has some.

    A task with corridors but no block in another's corridor keeps the plain
    domain (its removals are the same): its files stay byte-identical.
    """
    if task.groups:
        return DOMAIN_NAME + "-together"
    if task.reach:
        return DOMAIN_NAME + "-reach"
    return DOMAIN_NAME + "-sets" if task.sets else DOMAIN_NAME


def unit_names(task: UnloadingTask) -> list[str]:
    """PDDL names of a task's group steps (units), in task.groups order."""
    return [f"u-{i + 1}" for i in range(len(task.groups))]


def group_names(task: UnloadingTask) -> list[str]:
    """PDDL names of a task's support sets, in task order (block names start with "b-" or are "ground")."""
    return [f"s-{i + 1}" for i in range(len(task.sets))]


def build_domain(sets: bool = False) -> Problem:
    """The domain alone: a problem with types, predicates and the remove action."""
    return _domain(DOMAIN_NAME + "-sets" if sets else DOMAIN_NAME, sets)[0]


def build_problem(task: UnloadingTask, names: dict[str, str] | None = None) -> Problem:
    """The lifted unified-planning problem of a task (objects and facts sorted)."""
    names = names or pddl_names(task.blocks)
    if domain_name(task) in (DOMAIN_NAME + "-reach", DOMAIN_NAME + "-together"):
        return _build_cell_problem(task, names)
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


def _build_cell_problem(task: UnloadingTask, names: dict[str, str]) -> Problem:
    """build_problem for the reach and together domains (objects and facts in the problem file's order)."""
    together = domain_name(task) == DOMAIN_NAME + "-together"
    problem, types, f = _cell_domain(task.name, together)
    objects = {b: Object(names[b], types["block"]) for b in sorted(task.blocks, key=id_key)}
    problem.add_objects(objects.values())
    groups = [Object(n, types["group"]) for n in group_names(task)]
    problem.add_objects(groups)
    units = [Object(n, types["unit"]) for n in unit_names(task)] if together else []
    problem.add_objects(units)
    for b, o in objects.items():
        problem.set_initial_value(f["present"](o), True)
        if b in task.static:
            problem.set_initial_value(f["static"](o), True)
    for z, x in task.supp:
        problem.set_initial_value(f["supports"](objects[z], objects[x]), True)
    for a, b in task.act:
        problem.set_initial_value(f["acts-on"](objects[a], objects[b]), True)
    for g, (members, x) in zip(groups, task.sets, strict=True):
        for z in members:
            problem.set_initial_value(f["member"](objects[z], g), True)
        problem.set_initial_value(f["set-supports"](g, objects[x]), True)
    for c in task.corridors:
        problem.set_initial_value(f["access"](problem.object(c)), True)
    for c, y, x in task.obstructs:
        problem.set_initial_value(f[f"blocks-{c}"](objects[y], objects[x]), True)
    for u, group in zip(units, task.groups, strict=True):
        for b in group:
            problem.set_initial_value(f["in"](objects[b], u), True)
    if together:
        problem.set_initial_value(f["group-cost"](), group_cost(task))
    problem.add_goal(And(*(Not(f["present"](objects[b])) for b in task.goal_blocks)))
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
    problem, present, removed, objects = _grounded_base(task, names)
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


def _grounded_base(task: UnloadingTask, names: dict[str, str]):
    """(problem, present, removed, objects) of a grounded encoding: every block an object, present at the start."""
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
    return problem, present, removed, objects


def group_cost(task: UnloadingTask) -> int:
    """The cost of a group step: more than every single removal of the task together, so plans minimise group steps first."""
    return len(task.movable) + 1


def build_grounded_cell(task: UnloadingTask, names: dict[str, str] | None = None) -> tuple[Problem, dict[str, tuple]]:
    """build_grounded with corridors and group steps: one action per block (or group) and corridor.

    ``remove_<name>_<corridor>`` needs, besides build_grounded's conditions,
    every block in that corridor removed (none where a static block lies in it).
    ``together_<names>_<corridor>`` takes a task.groups group at once: every
    member present, what its members support or hold by a set outside the group
    removed (or, for a set, another member outside it present), the corridor
    free outside the group; it costs group_cost, a single removal 1.

    Returns the problem and the map action name -> (blocks, corridor).
    """
    names = names or pddl_names(task.blocks)
    problem, present, removed, objects = _grounded_base(task, names)
    static = set(task.static)
    corridors = task.corridors or ("any",)
    actions: dict[str, tuple] = {}
    costs = {}
    units = [(b,) for b in task.movable] + list(task.groups)
    for group in units:
        inside = set(group)
        support = []
        for z in group:
            for others, x in sorted(task.holds.get(z, ()), key=lambda h: (len(h[0]), id_key(h[1]))):
                if x in inside:
                    continue
                outside = [w for w in others if w not in inside]
                if others and not outside:  # the whole set goes with the group: its target must be gone
                    support.append(removed(objects[x]))
                elif others:
                    support.append(Or(removed(objects[x]), *(present(objects[w]) for w in outside)))
                else:
                    support.append(removed(objects[x]))
        for c in corridors:
            held = sorted({y for b in group for y in task.blockers.get((b, c), ()) if y not in inside}, key=id_key)
            if any(y in static for y in held):
                continue
            label = "_".join(names[b] for b in group)
            action = InstantaneousAction(f"remove_{label}_{c}" if len(group) == 1 else f"together_{label}_{c}")
            conditions = [present(objects[b]) for b in group] + support + [removed(objects[y]) for y in held]
            action.add_precondition(And(*conditions))
            for b in group:
                action.add_effect(present(objects[b]), False)
                action.add_effect(removed(objects[b]), True)
            problem.add_action(action)
            actions[action.name] = (group, c)
            costs[action] = 1 if len(group) == 1 else group_cost(task)
    if task.groups:
        problem.add_quality_metric(MinimizeActionCosts(costs))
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

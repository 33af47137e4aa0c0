"""From an analysis to unloading tasks, PDDL files and plans."""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from relscene.analysis import Analysis
from relscene.pddl.names import pddl_names
from relscene.pddl.task import UnloadingTask
from relscene.relations.errors import SceneError
from relscene.relations.scene import id_key
from relscene.report import settings_document

if TYPE_CHECKING:  # physics (MuJoCo) is imported only when a plan asks for its check
    from relscene.physics.check import PhysicsCheck

_SIDE_AXIS = {"+x": (0, 1.0), "-x": (0, -1.0), "+y": (1, 1.0), "-y": (1, -1.0)}


def removal_preference(a: Analysis) -> dict:
    """id -> sort key: highest top first (in steps of 5 tolerances), then nearest the open side."""
    scene = a.scene
    step = max(5 * scene.tolerances.distance, 0.005)
    if not scene.blocks:
        return {}
    V = np.stack([b.vertices_W for b in scene.blocks])  # (n, 8, 3), one pass over the blocks
    tops = [-math.floor(z / step + 1e-9) for z in V[:, :, 2].max(axis=1).tolist()]
    if scene.open_side:
        axis, sign = _SIDE_AXIS[scene.open_side]
        reach = V[:, :, axis].max(axis=1) if sign > 0 else -V[:, :, axis].min(axis=1)  # how far out towards the door
        prefs = {b.id: (t, -round(r, 6)) for b, t, r in zip(scene.blocks, tops, reach.tolist(), strict=True)}
    else:
        prefs = {b.id: (t,) for b, t in zip(scene.blocks, tops, strict=True)}
    return prefs


def task_of(a: Analysis, goal=(), together: int = 1, reach: bool = True) -> UnloadingTask:
    """The unloading task of an analysis, with its corridors (relations.corridors); goal ids are checked against the scene (SceneError).

    together: blocks a group step may take at once (1: one at a time);
    reach: False leaves corridors out (the paper's task: every block reachable).
    """
    from relscene.relations.corridors import corridors_of

    ids = [b.id for b in a.scene.all_blocks()]
    static = a.scene.static_ids
    for g in goal:
        if g not in ids:
            raise SceneError(a.scene.source, "--goal", f"no block '{g}' in the scene")
        if g in static:
            raise SceneError(a.scene.source, "--goal", f"block '{g}' is static and is never removed")
    # a marginal stay (solvers.tolerances: the target stays only by the tolerance) counts as a support: the doubt is against removal
    supp = tuple(sorted(set(a.supp.supp) | set(a.supp.marginal), key=lambda p: (id_key(p[0]), id_key(p[1])))) if a.supp else ()
    sets = a.supp.sets if a.supp else ()
    # (corridor, y, x) per pair, built with C-level zips (a container has 10^5 pairs)
    obstructs = ()
    if reach:
        by_corridor = (zip([c] * len(pairs), *zip(*pairs, strict=True), strict=True) for c, pairs in a.obstructs.items() if pairs)
        obstructs = tuple(itertools.chain.from_iterable(by_corridor))
    return UnloadingTask(
        a.scene.name,
        tuple(ids),
        static,
        tuple(supp),
        tuple(a.act),
        tuple(dict.fromkeys(goal)),
        removal_preference(a),
        tuple(sets),
        corridors=corridors_of(a.scene) if reach else (),
        obstructs=obstructs,
        together=together,
    )


class PileCheck:
    """The pile check of an analysis: a removal must leave every other present block able to stay, all free at once.

    SUPP and support sets judge one block at a time, its neighbours held;
    this judges the pile (solvers.assembly), with the friction SUPP was
    decided with (mu_supp). Where the model cannot balance the observed pile,
    every later check keeps the least help that balances it
    (Assembly.as_observed); helped lists who needed it. Called as
    accept(present, block) by pddl.unloading.plan_unloading.
    """

    def __init__(self, a: Analysis):
        from relscene.solvers.assembly import Assembly

        self.assembly = Assembly(a.scene, a.contacts, a.mu_supp)
        self.observed = self.assembly.as_observed(a.scene.movable_ids)
        self.helped = self.observed.helped  # id -> the help it needs as observed, in its weights
        self.refusals = 0  # removals refused, over every step the order reached

    def __call__(self, present, block: str) -> bool:
        stays = self.assembly.removal_stays(present, block, self.observed).stays
        self.refusals += not stays
        return stays


class RelationsCheck:
    """A removal must leave every present movable neighbour standing in the scene left, by the analysis's own model.

    SUPP is decided on the scene as given: a carton that side neighbours' friction holds can need the one below once
    those neighbours are gone (a new user found 6 such removals in a 300-carton plan). This asks the model of each
    movable neighbour of the blocks taken whether it still stands with them and every block gone so far removed
    (the target's program with those groups left out, as SUPP and support sets ask it), so an order is safe by the
    relations of each scene it passes through, as re-planning after every pick is. A stay only by the tolerance
    counts as a support, as in the plan's task; targets the model could not balance as observed are not asked.
    Called as accept(present, block) by pddl.unloading.plan_unloading; an answer depends on the present blocks only
    (not on the order they were left in), so each question is answered once.

    Where an order gets stuck, two things tell the plan how to go on (pddl.restarts, pddl.cell.group_steps):
    waits(present, block), the blocks gone whose presence would have let what the refused block drops stand without
    it (they should have waited for it), and partners(step), what a refused step drops (to take with it, with
    --together).
    """

    def __init__(self, a: Analysis):
        from relscene.analysis import _problems

        problems = _problems(a.scene, a.contacts, a.act, a.preload, a.mu_supp)
        self.problems = {p.target: p for p in problems}
        self.near: dict[str, list[str]] = {}  # block -> the targets it is a movable neighbour of
        for p in problems:
            for z in p.removable:
                self.near.setdefault(z, []).append(p.target)
        self.skip = {t for t, _ in a.supp.inconsistent} if a.supp else set()
        self.model, self.mu = a.model, a.mu_supp
        self._targets: dict = {}
        self._answers: dict[tuple[str, frozenset], bool] = {}  # (target, neighbours removed) -> stands
        self._refused_at: dict[tuple[str, ...], frozenset] = {}  # step -> the present blocks it was last refused in
        self.refusals = 0  # removals refused, over every step the order reached
        self.questions = 0  # questions the model answered (each (neighbour, blocks removed) once)

    def _stands(self, x: str, removed: frozenset) -> bool:
        ok = self._answers.get((x, removed))
        if ok is not None:
            return ok
        target = self._targets.get(x)
        if target is None:
            from relscene.solvers.supp import _model_target

            target = self._targets[x] = _model_target(self.model, self.problems[x], self.mu)
        self.questions += 1
        stays, _, _, marginal = target.feasible(removed)
        ok = self._answers[(x, removed)] = stays is True and not marginal
        return ok

    def _removed(self, x: str, gone, present) -> frozenset:
        """x's movable neighbours that are gone or go now."""
        return frozenset(y for y in self.problems[x].removable if y in gone or y not in present)

    def dropped(self, present, block, first: bool = False) -> list[str]:
        """The present movable neighbours that removing block (an id, or a group of ids) now would leave unable to stand."""
        gone = {block} if isinstance(block, str) else set(block)
        out = []
        for x in sorted({x for z in gone for x in self.near.get(z, ())}, key=id_key):
            if x in gone or x not in present or x in self.skip:
                continue
            if not self._stands(x, self._removed(x, gone, present)):
                out.append(x)
                if first:
                    break
        return out

    def __call__(self, present, block) -> bool:
        if self.dropped(present, block, first=True):
            self.refusals += 1
            self._refused_at[(block,) if isinstance(block, str) else tuple(block)] = frozenset(present)
            return False
        return True

    def partners(self, group) -> tuple[str, ...]:
        """What the last refusal of group (a tuple of ids) would have dropped: the blocks to take out with it (pddl.cell)."""
        present = self._refused_at.get(tuple(group))
        return () if present is None else tuple(self.dropped(present, tuple(group)))

    def waits(self, present, block: str) -> list[tuple[str, str]]:
        """(y, block) for each gone block y with which a neighbour that removing block now drops would stand without it.

        The neighbour x falls without block and the blocks gone; with y back it stands: an order that had taken block
        while y was present could have gone on, so y should have waited for block (pddl.restarts).
        """
        out = []
        for x in self.dropped(present, block):
            removed = self._removed(x, {block}, present)
            out += [(y, block) for y in sorted(removed - {block}, key=id_key) if self._stands(x, removed - {y})]
        return sorted(set(out), key=lambda p: (id_key(p[0]), id_key(p[1])))


@dataclass
class RemovalChecks:
    """The removal checks a plan is made with, each None unless asked for; called as one check, the cheapest first.

    relations: the present neighbours by the model, in the scene left (RelationsCheck);
    pile: the compliant model of every present block at once (PileCheck);
    physics: the removal simulated in MuJoCo (physics.check.PhysicsCheck),
    asked only about removals the checks before it accept.
    """

    pile: PileCheck | None = None
    physics: PhysicsCheck | None = None
    relations: RelationsCheck | None = None  # asked first: the cheapest

    def __bool__(self) -> bool:
        return self.pile is not None or self.physics is not None or self.relations is not None

    @property
    def names(self) -> list[str]:
        """The checks applied, as the plan JSON's "checks" lists them."""
        return [n for n, c in (("relations", self.relations), ("pile", self.pile), ("physics", self.physics)) if c is not None]

    def __call__(self, present, block) -> bool:
        return all(check(present, block) for check in (self.relations, self.pile, self.physics) if check is not None)

    @property
    def order_dependent(self) -> bool:
        """Whether the answers depend on the order of the removals so far (the physics check's do): plans may look back."""
        return self.physics is not None

    def partners(self, group) -> tuple[str, ...]:
        """The blocks to take out with group (a tuple of ids), by its last refusal (pddl.cell): what the physics check's
        last trial of it moved, and what the relations check found it would drop."""
        found = self.physics.moved_by.get("+".join(group), ()) if self.physics is not None else ()
        if self.relations is not None:
            found = tuple(dict.fromkeys([*found, *self.relations.partners(group)]))
        return found

    @property
    def waits(self):
        """The relations check's waits (pddl.restarts: orders again where one gets stuck), or None without it."""
        return self.relations.waits if self.relations is not None else None


def plan_of(
    a: Analysis,
    goal=(),
    planner: str | None = None,
    encoding: str = "grounded",
    pile_check: bool | None = None,
    physics_check: bool | None = None,
    together: int = 1,
    reuse=None,
    progress: bool = False,
    search: int | None = None,
    up_validation: bool = True,
    relations_check: bool = False,
) -> tuple:
    """(the unloading plan of an analysis, its RemovalChecks); a check left None is the analysis's setting (its profile's).

    search: checks per removal a physics-checked order may spend looking back (pddl.unloading.plan_unloading).

    together: blocks a group step may take at once. reuse, up_validation: see pddl.unloading.plan_unloading.
    relations_check: check each removal by the relations of the scene it leaves (RelationsCheck). progress: bars on stderr
    (relscene.progress): the plan's stages by name, and with removal checks the longest order they let through.
    """
    from dataclasses import replace

    from relscene.pddl.unloading import plan_unloading

    pile_check = a.settings.pile_check if pile_check is None else pile_check
    physics_check = a.settings.physics_check if physics_check is None else physics_check

    from relscene.progress import bar, stage

    with stage("planning", progress) as s:
        s.part("task and corridors")
        task = task_of(a, goal, together)
        checks, times = RemovalChecks(), {}
        if relations_check:
            checks.relations = RelationsCheck(a)
        if pile_check:
            s.part("pile check: the pile as observed")
            t0 = time.perf_counter()
            checks.pile = PileCheck(a)
            times["observed_s"] = time.perf_counter() - t0
        if physics_check:
            from relscene.physics.check import PhysicsCheck

            checks.physics = PhysicsCheck(a.scene)
        accept = checks if checks else None
        counter = []  # the bar of the removal checks, made at the first check (after the planner)
        if accept is not None and progress:
            everything, made = len(task.blocks), [0]

            def accept(present, block, check=checks):  # the bar: the longest order accepted so far; its text: the checks made
                if not counter:
                    counter.append(bar(None if task.goal else len(task.movable), "removals checked", "removal", True))
                ok = check(present, block)
                made[0] += 1
                depth = everything - len(present) + (1 if isinstance(block, str) else len(block)) * ok
                counter[0].set_postfix_str(f"{made[0]} checks", refresh=False)
                counter[0].update(max(0, depth - counter[0].n))
                return ok

            accept.partners, accept.order_dependent = checks.partners, checks.order_dependent  # what pddl.cell and pddl.search ask
            accept.waits = checks.waits  # and pddl.restarts
        try:
            plan = plan_unloading(
                task,
                planner,
                encoding,
                accept=accept,
                reuse=reuse,
                search=search,
                progress=s.part if progress else None,
                up_validation=up_validation,
            )
        finally:
            for c in counter:
                c.close()
    if physics_check:
        times["physics_check_s"] = checks.physics.wall_s
    return replace(plan, time_s={**plan.time_s, **times}), checks


def names_of(task: UnloadingTask) -> dict[str, str]:
    return pddl_names(task.blocks)


def plan_document(a: Analysis, plan, checks: RemovalChecks | None = None) -> dict:
    """The plan JSON document; with removal checks, what they refused, and per check what it did."""
    checks = checks or RemovalChecks()
    by_check = set(plan.by_check)
    doc = {
        "scene": a.scene.name,
        "profile": a.profile,
        # with the checks the plan was made with, the group size and the encoding
        "settings": {
            **settings_document(a, checks),
            "relations_check": checks.relations is not None,
            "together": plan.together,
            "encoding": plan.encoding,
        },
        "status": plan.status,
        "plan": list(plan.plan),
        "goal": list(plan.goal),
        "planner": plan.planner,
        "optimal": plan.optimal,
        "pddl_valid": plan.pddl_valid,
        "validated": plan.pddl_valid,  # deprecated alias of pddl_valid, kept one release
        "checks": checks.names,
        # by_check: taken together because a removal check refused a member alone (pddl.cell.checked_groups)
        "steps": [
            {"remove": list(g), "via": via, **({"together": True} if len(g) > 1 else {}), **({"by_check": True} if t in by_check else {})}
            for t, (g, via) in enumerate(plan.steps)
        ],
    }
    # targets the model could not balance as observed (decided with the cone model, or not at all): the plan holds,
    # but its relations about them rest on a pose the model doubts (analyze's "inconsistent", the same entries)
    doc["inconsistent"] = [{"block": t, "reason": r} for t, r in a.supp.inconsistent] if a.supp else []
    if plan.status != "solved":
        doc["blocked"] = list(plan.blocked)
        doc["cycles"] = [list(c) for c in plan.cycles]
        if plan.left:
            doc["left"] = {b: plan.left[b] for b in sorted(plan.left, key=id_key)}
    if checks:
        doc["refused"] = list(plan.refused)
    if checks.relations is not None:
        doc["relations_check"] = {
            "refusals": checks.relations.refusals,
            "questions": checks.relations.questions,
            "orders": plan.orders,  # orders made: again where one got stuck (pddl.restarts)
            "waits": [list(p) for p in plan.waits],  # [y, b]: y waited for b in the order kept
        }
    if checks.pile is not None:
        doc["pile_check"] = {"helped": {b: round(h, 4) for b, h in checks.pile.helped.items()}, "refusals": checks.pile.refusals}
    if checks.physics is not None:
        doc["physics_check"] = checks.physics.as_dict()
    timing = {k: round(v, 6) for k, v in a.timing.items()}
    timing.update({k: round(v, 6) for k, v in plan.time_s.items()})
    doc["time_s"] = timing
    return doc


def relations_document(a: Analysis, task: UnloadingTask) -> dict:
    """The analyze JSON without timings (so files stay byte-identical) plus the PDDL name map."""
    from relscene.report import document

    doc = document(a, timing=False)
    doc["pddl_names"] = names_of(task)
    return doc


def export_files(a: Analysis, task: UnloadingTask) -> dict[str, str]:
    """File name -> text of the export: domain.pddl, problem.pddl, relations.json."""
    from relscene.pddl.text import print_domain, print_problem
    from relscene.report import dumps

    return {
        "domain.pddl": print_domain(task=task),
        "problem.pddl": print_problem(task, names_of(task)),
        "relations.json": dumps(relations_document(a, task)),
    }

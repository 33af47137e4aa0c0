"""A running analysis that follows a scene from pick to pick, re-deciding only what a change can affect.

A robot cell keeps one Session and hands it each newly perceived scene: the
picked carton gone, a few others moved. A block counts as moved when one of its
corners moved by more than the scene's tolerance (or its size, static flag or
mass changed); a block that moved less keeps the pose the session has, so
what was decided for it stands (Session.scene is the scene the relations are
of). For moved, new and removed blocks the contacts are found again; every
movable block that is one of them or touched one of them before or after is a
target whose SUPP decisions are made again (solvers.supp.decide_supp on those
targets alone); the others keep theirs. ACT, the unloading task and the plan
are then made from the whole network, which costs little next to SUPP.

The ground is a static box that reaches a metre beyond every block, so it
changes with the scene's extent; its contacts are then found again and a
target counts as touched only where its ground contact is not the same.

The planner: for a full unloading with pairwise SUPP every valid plan removes
exactly the blocks no support cycle holds, so after the first plan the
planner's answer, less the blocks gone, is reused while it is still that set
(the order is made and validated anew each time); otherwise the planner runs.
So ``Session(s).update(t).plan()`` returns what ``Session(t).plan()`` does,
timings apart, whenever the blocks of t that did not move kept their poses
exactly (tests/test_session.py checks it over sequences of picks).
"""

from __future__ import annotations

import bisect
import time
from dataclasses import dataclass, field, replace

import numpy as np

from relscene.analysis import POSE_DEFAULTS, Analysis, merge_supp
from relscene.collector import paused
from relscene.relations.act import act_relations
from relscene.relations.broadphase import aabbs, boxes_overlapping
from relscene.relations.contacts import Box, Contact, Interpenetration, contacts_between
from relscene.relations.cpsn import check_grounded, contact_margin, contact_network, interpenetration_error, touches_nothing_error
from relscene.relations.scene import Block, Scene, id_key
from relscene.solvers.problem import target_problems
from relscene.solvers.supp import SuppResult, decide_supp


@dataclass(frozen=True)
class UpdateStats:
    """What one update did: blocks moved/added/removed, contacts found again, targets decided again."""

    full: bool  # the whole analysis was made again (first scene, or the scene's friction, tolerance, ground or compliance changed)
    moved: tuple[str, ...] = ()
    added: tuple[str, ...] = ()
    removed: tuple[str, ...] = ()
    pairs_checked: int = 0  # block pairs whose contact was computed again (-1 after a full analysis: all of them)
    targets: tuple[str, ...] = ()  # targets whose SUPP decisions were made again
    time_s: dict = field(default_factory=dict)
    corridor_pairs_checked: int = 0  # (corridor, Y, X) tests made again for OBSTRUCTS (-1: all, at the next plan)


def _load(scene) -> Scene:
    if isinstance(scene, Scene):
        return scene
    if not isinstance(scene, (str, bytes)) and not hasattr(scene, "__fspath__"):
        raise TypeError(f"a scene is a scene file's path or a relscene.relations.scene.Scene, got {type(scene).__name__}")
    from relscene.relations.loader import load_scene

    return load_scene(scene)


def _same_setting(a: Scene, b: Scene) -> bool:
    return a.mu_max == b.mu_max and a.tolerances == b.tolerances and a.ground_z == b.ground_z and a.compliance == b.compliance


def _same_block(a: Block, b: Block) -> bool:
    return a.static == b.static and a.mass == b.mass and np.array_equal(a.size, b.size)


def _same_contact(a: Contact, b: Contact) -> bool:
    return (
        a.a == b.a
        and a.b == b.b
        and a.type == b.type
        and a.gap == b.gap
        and np.array_equal(a.p_WC, b.p_WC)
        and np.array_equal(a.n_W, b.n_W)
        and np.array_equal(a.overlap, b.overlap)
    )


class Session:
    """Relations and unloading plans of a scene that changes between picks, kept up to date.

    Session(scene, **options): scene is a scene file's path or a loaded
    relscene.relations.scene.Scene; the options are the CLI's, by the same
    names: model ("paper", "cone", "elastic"), mu_max, jobs (worker processes
    for the first analysis and for pose samples, which every update of a scene
    with uncertainty draws again; other updates decide in this process), support_sets,
    friction_margin, goal (block ids), planner, encoding ("grounded",
    "lifted"), pile_check, physics_check, relations_check, together, and the options for poses
    from a camera with the CLI's defaults: preload ("auto"), samples (32),
    sample_seed (0), supp_threshold (0.25), elastic_solver ("batch"), refine_poses (None).

    Where the relations depend on every pose at once, an update analyses the
    whole new scene again (UpdateStats.full): when the scene carries
    ``uncertainty`` and samples > 0 (P(SUPP) samples every block's pose) or refine_poses is set (every pose
    moves with its neighbours'), or
    when the elastic model takes the pile's equilibrium as its pre-load (one
    solve of the whole pile; preload "auto" chooses it for uncertain scenes).

    .plan() returns the document of ``relscene plan --json``.
    .update(new_scene) takes the next perceived scene (a path or a Scene) and
    re-decides only what its changes can affect (module docstring); it returns
    UpdateStats. .analysis() is the current Analysis (the document of
    ``relscene analyze --json`` is relscene.report.document of it).

    Bad scenes raise relscene.relations.errors.SceneError, as the CLI's
    loading does; the session then keeps its previous scene.

    Example (a robot cell's loop)::

        session = Session("container.yaml", jobs=2)
        doc = session.plan()              # {"status": "solved", "plan": [...], ...}
        while doc["plan"]:
            pick(doc["plan"][0])          # the robot takes the first carton
            session.update(perceive())    # the scene seen after the pick: a Scene or a file
            doc = session.plan()
    """

    def __init__(
        self,
        scene,
        *,
        profile: str | None = None,
        model: str | None = None,
        mu_max: float | None = None,
        jobs: int | None = None,
        support_sets: int | None = None,
        friction_margin: float | None = None,
        goal=(),
        planner: str | None = None,
        encoding: str = "grounded",
        pile_check: bool | None = None,
        physics_check: bool | None = None,
        together: int = 1,
        preload: str = POSE_DEFAULTS.preload,
        samples: int = POSE_DEFAULTS.samples,
        sample_seed: int = POSE_DEFAULTS.sample_seed,
        supp_threshold: float = POSE_DEFAULTS.supp_threshold,
        elastic_solver: str = POSE_DEFAULTS.elastic_solver,
        relations_check: bool = False,
        refine_poses: float | None = POSE_DEFAULTS.refine_poses,
    ):
        from relscene.analysis import check_options, pose_values
        from relscene.profiles import resolve

        if isinstance(together, bool) or not isinstance(together, int) or together < 1:
            raise ValueError(f"together: expected a positive integer, got {together!r}")
        check_options(preload, samples, sample_seed, supp_threshold, elastic_solver, mu_max, jobs, refine_poses)

        self.profile = profile or "paper"
        self.settings = resolve(
            profile,
            model=model,
            support_sets=support_sets,
            friction_margin=friction_margin,
            pile_check=pile_check,
            physics_check=physics_check,
        )
        model, support_sets, friction_margin = self.settings.model, self.settings.support_sets, self.settings.friction_margin
        pile_check, physics_check = self.settings.pile_check, self.settings.physics_check  # checked by resolve
        self.model, self.mu_max, self.jobs = model, mu_max, jobs
        self.support_sets, self.friction_margin = int(support_sets), float(friction_margin)
        self.goal, self.planner, self.encoding = tuple(goal), planner, encoding
        self.pile_check, self.physics_check = bool(pile_check), bool(physics_check)
        self.relations_check = bool(relations_check)
        self.together = together  # blocks a group step may take at once (plan --together)
        # the options for poses from a camera, as relscene.analysis.analyze takes them
        self.poses = pose_values(preload, samples, sample_seed, supp_threshold, elastic_solver, refine_poses)
        self._whole: Analysis | None = None  # the analysis of the whole scene, where the relations depend on every pose
        self.planner_calls = 0  # times .plan() ran the planner (the rest reused its answer)
        self.ipopt_solves = 0  # Ipopt solves of every decision this session made
        self._chosen: frozenset[str] | None = None  # the planner's last answer: the blocks it removes
        self._obstructs: dict | None = None  # corridor -> OBSTRUCTS pairs of self._scene; None: computed at the next plan
        self.last_update = self._full(_load(scene))

    @property
    def scene(self) -> Scene:
        """The scene the session's relations are of (blocks that moved within the tolerance keep their earlier poses)."""
        return self._scene

    def _mu(self, scene: Scene) -> float:
        return scene.mu_max if self.mu_max is None else float(self.mu_max)

    def _global(self, scene: Scene) -> bool:
        """Whether the scene's relations depend on every pose at once (pose samples, refined poses, the pile's equilibrium pre-load)."""
        if (self.poses["samples"] or self.poses["refine_poses"] is not None) and scene.uncertain:
            return True  # pose samples, or poses refined together (relations.refine)
        return self._preload_of(scene) == "equilibrium"

    @paused()
    def _full(self, scene: Scene) -> UpdateStats:
        if self._global(scene):
            return self._whole_scene(scene)
        self._whole = None
        t0 = time.perf_counter()
        contacts = contact_network(scene)
        t1 = time.perf_counter()
        act = act_relations(contacts, scene.tolerances)
        t2 = time.perf_counter()
        mode = self._preload_of(scene)
        problems = target_problems(scene, contacts, act, mode)
        result = decide_supp(problems, self.model, self._mu_supp(scene), self.jobs, self.support_sets, self.poses["elastic_solver"])
        t3 = time.perf_counter()
        self._scene, self._act, self._preload = scene, act, mode
        self._contacts = {(c.a, c.b): c for c in contacts}
        self._outcomes: dict[str, tuple] = {x: ((), None, ()) for x in scene.movable_ids}
        self._merge(result, scene.movable_ids)
        self._obstructs = None
        self._timing = {"contacts_s": t1 - t0, "act_s": t2 - t1, "supp_s": t3 - t2}
        return UpdateStats(True, targets=scene.movable_ids, pairs_checked=-1, time_s=dict(self._timing), corridor_pairs_checked=-1)

    def _whole_scene(self, scene: Scene) -> UpdateStats:
        """The whole analysis made again with relscene.analysis.analyze, as ``relscene plan`` makes it."""
        from relscene.analysis import analyze

        old = getattr(self, "_scene", None)
        a = analyze(
            scene,
            model=self.model,
            mu_max=self.mu_max,
            jobs=self.jobs,
            support_sets=self.support_sets,
            friction_margin=self.friction_margin,
            pile_check=self.pile_check,
            physics_check=self.physics_check,
            **self.poses,
        )
        self._whole, self._scene, self._act = a, scene, a.act
        self._contacts = {(c.a, c.b): c for c in a.contacts}
        self._outcomes = {}
        self.ipopt_solves += a.supp.ipopt_solves
        self._obstructs = None
        self._timing = dict(a.timing)
        ids = {b.id for b in scene.blocks}
        removed = () if old is None else tuple(sorted({b.id for b in old.blocks} - ids, key=id_key))
        added = () if old is None else tuple(sorted(ids - {b.id for b in old.blocks}, key=id_key))
        return UpdateStats(
            True,
            added=added,
            removed=removed,
            targets=scene.movable_ids,
            pairs_checked=-1,
            time_s=dict(a.timing),
            corridor_pairs_checked=-1,
        )

    def _preload_of(self, scene: Scene) -> str:
        """The pre-load the session's model decides a scene with, as analyze takes it (relscene.analysis.model_preload)."""
        from relscene.analysis import model_preload

        return model_preload(self.model, scene, self.poses["preload"])

    def _mu_supp(self, scene: Scene) -> float:
        return self._mu(scene) * (1.0 - self.friction_margin)

    def _merge(self, result: SuppResult, targets) -> None:
        """Store a decide_supp result as per-target (decisions, inconsistent reason, sets)."""
        per = {x: ([], None, []) for x in targets}
        for d in result.decisions:
            per[d.target][0].append(d)
        for x, reason in result.inconsistent:
            per[x] = (per[x][0], reason, per[x][2])
        for members, x in result.sets:
            per[x][2].append(members)
        for x, (decisions, reason, sets) in per.items():
            self._outcomes[x] = (tuple(decisions), reason, tuple(sets))
        self.ipopt_solves += result.ipopt_solves

    def _supp(self) -> SuppResult:
        """The SUPP result of the whole scene, ordered as solvers.supp.decide_supp orders it."""
        parts = [SuppResult((), ((x, o[1]),) if o[1] else (), o[0], 0, tuple((m, x) for m in o[2])) for x, o in self._outcomes.items()]
        return replace(merge_supp(parts), ipopt_solves=self.ipopt_solves)

    def analysis(self) -> Analysis:
        """The current analysis, as relscene.analysis.analyze makes it of Session.scene."""
        if self._whole is not None:  # its obstructs are its own (cached): updates of it analyse the whole scene again
            return self._whole
        contacts = tuple(sorted(self._contacts.values(), key=lambda c: (id_key(c.a), id_key(c.b))))
        a = Analysis(
            self._scene,
            contacts,
            self._act,
            self._supp(),
            self.model,
            self._mu(self._scene),
            dict(self._timing),
            self.support_sets,
            self.friction_margin,
            self.profile,
            self.settings,
            preload=self._preload,
        )
        if self._obstructs is not None:
            vars(a)["obstructs"] = dict(self._obstructs)  # Analysis.obstructs is a cached property: the session's pairs are it
        return a

    def _corridors(self, old: Scene, scene: Scene, changed: set, gone: set) -> int:
        """Keep the OBSTRUCTS pairs up to date: only pairs with a changed block are tested again; the number tested.

        A pair's test depends on its two blocks and the tolerance alone
        (relations.corridors); where the door or the corridors allowed change,
        every pair is computed again at the next plan (-1).
        """
        from relscene.relations.corridors import corridor_pairs, corridors_of

        if self._obstructs is None:
            return 0
        corridors = corridors_of(scene)
        if corridors != corridors_of(old) or scene.open_side != old.open_side:
            self._obstructs = None
            return -1
        tested = 0

        def key(p):
            return (id_key(p[0]), id_key(p[1]))

        for c in corridors:
            pairs = [p for p in self._obstructs[c] if p[0] not in gone and p[1] not in gone]
            fresh, n = corridor_pairs(scene, c, among=changed) if changed else ((), 0)
            tested += n
            for p in fresh:  # few: each put in its place in the sorted list
                pairs.insert(bisect.bisect_left(pairs, key(p), key=key), p)
            self._obstructs[c] = tuple(pairs)
        return tested

    def update(self, scene) -> UpdateStats:
        """Take the next perceived scene (a path or a Scene); re-decide what its changes can affect."""
        with paused():
            return self._update(scene)

    def _update(self, scene) -> UpdateStats:
        new = _load(scene)
        if self._whole is not None or self._global(new) or not _same_setting(self._scene, new):
            self.last_update = self._full(new)
            return self.last_update
        t0 = time.perf_counter()
        old = self._scene
        tol = old.tolerances.distance
        old_by_id = {b.id: b for b in old.blocks}
        blocks, moved, added = [], [], []
        kept = [(b, old_by_id[b.id]) for b in new.blocks if b.id in old_by_id and _same_block(b, old_by_id[b.id])]
        if kept:
            shift = np.abs(np.stack([b.vertices_W for b, _ in kept]) - np.stack([o.vertices_W for _, o in kept])).max(axis=(1, 2))
            stays = {b.id for (b, _), s in zip(kept, shift, strict=True) if s <= tol}
        else:
            stays = set()
        for b in new.blocks:
            if b.id in stays:
                blocks.append(old_by_id[b.id])
            else:
                blocks.append(b)
                (moved if b.id in old_by_id else added).append(b.id)
        removed = sorted(set(old_by_id) - {b.id for b in new.blocks}, key=id_key)
        scene = replace(new, blocks=tuple(blocks))  # the new scene's settings (access, uncertainty too), the kept poses
        changed = set(moved) | set(added)
        gone = changed | set(removed)
        old_ground, ground = old.ground_block(), scene.ground_block()
        ground_moved = ground is not None and not (
            np.array_equal(ground.p_WB, old_ground.p_WB) and np.array_equal(ground.size, old_ground.size)
        )

        # contacts of the changed blocks (and of the ground, if it changed) with everything
        every = scene.all_blocks()
        index = {b.id: i for i, b in enumerate(every)}
        lo, hi = aabbs(np.stack([b.vertices_W for b in every]), contact_margin(scene.tolerances))
        redo = sorted((index[x] for x in changed | ({ground.id} if ground_moved else set())), key=lambda i: id_key(every[i].id))
        pairs = set()
        for i, j in zip(*(k.tolist() for k in boxes_overlapping(lo, hi, np.array(redo, dtype=int))), strict=True):
            if j != i and not (every[i].static and every[j].static):
                a, b = (every[i].id, every[j].id) if id_key(every[i].id) < id_key(every[j].id) else (every[j].id, every[i].id)
                pairs.add((a, b))
        pairs = sorted(pairs, key=lambda p: (id_key(p[0]), id_key(p[1])))
        boxes = {}

        def box(x):
            if x not in boxes:
                boxes[x] = Box.of(every[index[x]])
            return boxes[x]

        try:
            found = contacts_between([box(a) for a, _ in pairs], [box(b) for _, b in pairs], scene.tolerances)
        except Interpenetration as exc:
            raise interpenetration_error(scene, exc.a, exc.b, exc.depth) from None
        t1 = time.perf_counter()

        contacts = dict(self._contacts)
        touched = set(changed)
        for key in list(contacts):
            if key[0] in gone or key[1] in gone:
                touched.update(key)
                del contacts[key]
            elif ground_moved and ground.id in key:
                del contacts[key]
        for key, c in zip(pairs, found, strict=True):
            if c is None:
                continue
            if key[0] in changed or key[1] in changed:
                touched.update(key)
            else:  # a ground contact of a block that did not move: touched only if it is not the same
                before = self._contacts.get(key)
                if before is None or not _same_contact(before, c):
                    touched.update(key)
            contacts[key] = c
        if ground_moved:
            for key in self._contacts:
                if ground.id in key and key not in contacts and not (gone & set(key)):
                    touched.update(key)  # a ground contact that is gone
        movable = set(scene.movable_ids)
        targets = sorted(touched & movable, key=id_key)
        in_contact = {x for key in contacts for x in key}
        for x in targets:
            if x not in in_contact:
                raise touches_nothing_error(scene, x)
        ordered = tuple(sorted(contacts.values(), key=lambda c: (id_key(c.a), id_key(c.b))))
        if changed or removed:  # a pick can leave a group of blocks that touch only each other: refused as the CLI does
            check_grounded(scene, scene.all_blocks(), ordered)
        act = act_relations(ordered, scene.tolerances)
        t2 = time.perf_counter()
        target_set = set(targets)
        theirs = tuple(c for c in ordered if c.a in target_set or c.b in target_set)
        # target_problems makes a problem for every movable block: hand it only the targets and their neighbours
        near = {x for c in theirs for x in (c.a, c.b)} | target_set
        local = Scene(
            tuple(b for b in scene.blocks if b.id in near), scene.ground_z, scene.mu_max, scene.tolerances, compliance=scene.compliance
        )
        problems = [p for p in target_problems(local, theirs, act, self._preload) if p.target in target_set]
        result = decide_supp(problems, self.model, self._mu_supp(scene), 1, self.support_sets, self.poses["elastic_solver"])
        t3 = time.perf_counter()

        corridor_tests = self._corridors(old, scene, changed, gone)
        self._scene, self._contacts, self._act = scene, contacts, act
        for x in removed:
            self._outcomes.pop(x, None)
        self._merge(result, targets)
        self._timing = {"contacts_s": t1 - t0, "act_s": t2 - t1, "supp_s": t3 - t2}
        self.last_update = UpdateStats(
            False,
            tuple(sorted(moved, key=id_key)),
            tuple(sorted(added, key=id_key)),
            tuple(removed),
            len(pairs),
            tuple(targets),
            dict(self._timing),
            corridor_tests,
        )
        return self.last_update

    def plan(self) -> dict:
        """The document of ``relscene plan --json`` for the current scene."""
        with paused():
            return self._plan()

    def _plan(self) -> dict:
        from relscene.planning import plan_document, plan_of

        a = self.analysis()
        if self._obstructs is None:
            self._obstructs = dict(a.obstructs)
        plan, checks = plan_of(
            a,
            self.goal,
            self.planner,
            self.encoding,
            self.pile_check,
            self.physics_check,
            self.together,
            reuse=self._chosen,
            up_validation=False,  # the linear check alone: it accepts what unified-planning's validator accepts (tests)
            relations_check=self.relations_check,
        )
        if plan.planner_called:
            self.planner_calls += 1
        self._chosen = frozenset(plan.chosen)
        return plan_document(a, plan, checks)

"""Validation of a scene's relations and plans against physics: the app layer puts analysis, planning and the simulator together."""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

from relscene.physics.validate import Thresholds, confusion, physics_supp, replay, top_down_order
from relscene.relations.scene import Scene, id_key


@dataclass(frozen=True)
class PlanVariant:
    """The relations a plan comes from (a model, its largest support sets, its friction margin), and its removal checks.

    Labelled "elastic", "elastic-sets3", "elastic-sets3-margin0.3", "elastic-sets3-margin0.3-pilecheck",
    "elastic-sets3-margin0.3-pilecheck-physicscheck", "paper-together2-physicscheck" (group steps of up to 2).
    """

    model: str
    support_sets: int = 1
    friction_margin: float = 0.0
    pile_check: bool = False
    physics_check: bool = False
    together: int = 1

    @classmethod
    def parse(cls, label: str) -> PlanVariant:
        model, *parts = label.split("-")
        k, margin, check, physics, together = 1, 0.0, False, False, 1
        for part in parts:
            if part == "pilecheck":
                check = True
            elif part == "physicscheck":
                physics = True
            elif part.startswith("sets"):
                k = int(part[4:])
            elif part.startswith("margin"):
                margin = float(part[6:])
            elif part.startswith("together"):
                together = int(part[8:])
            else:
                raise ValueError(f"unknown plan variant {label!r}")
        return cls(model, k, margin, check, physics, together)

    @property
    def label(self) -> str:
        return (
            self.model
            + (f"-sets{self.support_sets}" if self.support_sets > 1 else "")
            + (f"-margin{self.friction_margin:g}" if self.friction_margin else "")
            + ("-pilecheck" if self.pile_check else "")
            + ("-physicscheck" if self.physics_check else "")
            + (f"-together{self.together}" if self.together > 1 else "")
        )

    def describe(self) -> str:
        """'elastic relations, support sets of up to 3, friction margin 0.3'"""
        from relscene.profiles import Settings

        text = Settings(self.model, self.support_sets, self.friction_margin, self.pile_check, self.physics_check).describe("relations")
        return text + (f", group steps of up to {self.together}" if self.together > 1 else "")


def same_blocks(scene: Scene, truth: Scene) -> None:
    """Raise SceneError unless truth has the blocks of scene (by id, movable or static alike)."""
    from relscene.relations.errors import SceneError

    mine, theirs = {b.id: b.static for b in scene.blocks}, {b.id: b.static for b in truth.blocks}
    if mine != theirs:
        odd = sorted(set(mine) ^ set(theirs), key=id_key) or sorted((b for b in mine if mine[b] != theirs[b]), key=id_key)
        raise SceneError(truth.source, "blocks", f"the truth's blocks are not the scene's (by id and static): {', '.join(odd[:5])}")


def _up_to(a, k: int):
    """The analysis with support sets of at most k blocks: minimal sets do not depend on how large a set was looked for."""
    if a.support_sets <= k:
        return a
    sets = tuple(s for s in a.supp.sets if len(s[0]) <= k) if a.supp else ()
    return replace(a, supp=replace(a.supp, sets=sets) if a.supp else None, support_sets=k)


def validate_scene(
    scene: Scene,
    *,
    models=("paper", "cone", "elastic"),
    plan: bool = False,
    plan_models=("paper",),
    th: Thresholds = Thresholds(),
    jobs=1,
    friction_margin: float = 0.0,
    progress: bool = False,
    truth: Scene | None = None,
    analysis_options: dict | None = None,
) -> dict:
    """The validate document: physics truth, confusion per model, optional plan replays.

    truth: the scene whose physics judges (default: scene itself), e.g. the
    clean pile that a noisy one was perceived from; blocks match by id, and
    plans made from scene's relations are replayed in truth's physics.
    analysis_options: further keyword arguments of analyze (preload, samples ...).

    models are judged with friction_margin; plan: replay the unloading order
    planned from each of plan_models' relations (PlanVariant labels), and the
    naive top-down order, counting the blocks that move. Physics always has
    the scene's friction. progress: bars on stderr over the analyses' targets,
    the physics targets and the replay steps (relscene.progress).
    """
    from relscene.analysis import analyze
    from relscene.relations.cpsn import contact_network

    t0 = time.perf_counter()
    judged = {m: PlanVariant(m, 1, friction_margin) for m in models}
    planned = {label: PlanVariant.parse(label) for label in plan_models} if plan else {}
    largest: dict[tuple[str, float], int] = {}  # each model and margin analysed once, with its largest support sets
    for v in (*judged.values(), *planned.values()):
        key = (v.model, v.friction_margin)
        largest[key] = max(v.support_sets, largest.get(key, 1))
    from relscene.progress import bar

    options = analysis_options or {}
    full = {
        (m, f): analyze(scene, model=m, jobs=jobs, support_sets=k, friction_margin=f, progress=progress, **options)
        for (m, f), k in largest.items()
    }
    world = scene if truth is None else truth

    def relations(v: PlanVariant):
        return _up_to(full[(v.model, v.friction_margin)], v.support_sets)

    t1 = time.perf_counter()
    contacts = contact_network(world)
    with bar(len(world.movable_ids), "physics SUPP", "target", enabled=progress) as b:
        physics = physics_supp(world, contacts, th, progress=b.update)
    t2 = time.perf_counter()
    doc = {
        "scene": scene.name,
        "thresholds": {"duration_s": th.duration_s, "move_m": th.move_m, "turn_deg": th.turn_deg, "replay_step_s": th.replay_step_s},
        "pairs": len(physics.pairs),
        "physics_supp": [list(p) for p in sorted(physics.supp, key=lambda p: (id_key(p[0]), id_key(p[1])))],
        "unstable": list(physics.unstable),
        "models": {m: confusion(relations(v).supp.supp, physics).as_dict() for m, v in judged.items()},
    }
    if truth is not None:
        doc["truth"] = truth.name
    if friction_margin:
        doc["friction_margin"] = friction_margin
    times = {"analysis_s": round(t1 - t0, 4), "physics_s": round(t2 - t1, 4)}
    if plan:
        from relscene.planning import plan_of

        t3 = time.perf_counter()
        doc["plans"] = {}
        for label, v in planned.items():
            t4 = time.perf_counter()
            p, checks = plan_of(
                relations(v), pile_check=v.pile_check, physics_check=v.physics_check, together=v.together, progress=progress
            )
            times[f"plan_{label}_s"] = round(time.perf_counter() - t4, 4)  # planning with its checks, not the replay
            groups = [g[0] if len(g) == 1 else g for g, _ in p.steps] if p.steps else list(p.plan)
            with bar(len(groups), f"replay {label}", "removal", enabled=progress) as b:
                doc["plans"][label] = {"status": p.status, "order": list(p.plan), **replay(world, groups, th, progress=b.update).as_dict()}
            if v.together > 1:
                doc["plans"][label]["steps"] = [{"remove": list(g), "via": via} for g, via in p.steps]
            if p.left:
                doc["plans"][label]["left"] = p.left
            if checks:
                doc["plans"][label]["refused"] = list(p.refused)
            if checks.physics is not None:
                doc["plans"][label]["physics_check"] = checks.physics.as_dict()
        naive = top_down_order(scene)
        with bar(2 * len(naive), "replay top-down, left alone", "step", enabled=progress) as b:
            doc["top_down"] = {"order": list(naive), **replay(world, naive, th, progress=b.update).as_dict()}
            alone = replay(world, (), th, steps=len(naive), progress=b.update).as_dict()
        del alone["removals"]
        doc["left_alone"] = {"seconds": len(naive) * th.replay_step_s, **alone}
        times["replay_s"] = round(time.perf_counter() - t3, 4)
    doc["time_s"] = times
    return doc

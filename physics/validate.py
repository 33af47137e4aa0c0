"""Physics truth for SUPP and for unloading plans, by the paper's own definition.

SUPP(Z, X) is true in physics when X, alone free under gravity with friction
mu_max and every other block held fixed, moves once Z is taken away: by more
than MOVE_M (1 cm) or TURN_DEG (5 deg) within DURATION_S (2 s) of simulated
time. Those thresholds sit well above MuJoCo's creep of resting stacks (about a
millimetre over seconds) and the settling of poses written to a millimetre. A
target that moves even with every neighbour present is *unstable* in physics
(the scene as written is not at rest for it) and is left out of the counts.

Plan replay: every movable block free, blocks removed one at a time in the
plan's order, REPLAY_STEP_S (1 s) simulated after each removal; a block counts
as moved when it has moved by the thresholds from its pose at the start. The
baseline for it is the pile left alone just as long (one step per movable
block, nothing removed): what moves then is not the plan's doing.

A removal *disturbs* the pile when some block moves by the thresholds within
its own step (from its pose just before the removal). That attributes motion to
the removal that caused it: a pile that creeps a millimetre a second moves 1 cm
from the start over a long replay, but within no single step.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from relscene.physics.mjcf import specs_of
from relscene.physics.sim import World
from relscene.relations.contacts import Contact
from relscene.relations.scene import Scene, id_key

DURATION_S = 2.0
MOVE_M = 0.01
TURN_DEG = 5.0
REPLAY_STEP_S = 1.0


@dataclass(frozen=True)
class Thresholds:
    duration_s: float = DURATION_S
    move_m: float = MOVE_M
    turn_deg: float = TURN_DEG
    replay_step_s: float = REPLAY_STEP_S

    def exceeded(self, motion: tuple[float, float]) -> bool:
        return motion[0] > self.move_m or motion[1] > self.turn_deg


@dataclass(frozen=True)
class PhysicsTruth:
    supp: frozenset[tuple[str, str]]  # (Z, X) pairs where X moves without Z
    pairs: tuple[tuple[str, str], ...]  # every (Z, X) tested
    unstable: tuple[str, ...]  # targets that move with every neighbour present
    motion: dict = field(default_factory=dict, compare=False)  # (Z, X) -> (metres, degrees)


def neighbour_pairs(scene: Scene, contacts: tuple[Contact, ...]) -> tuple[tuple[str, str], ...]:
    """Every (Z, X) with X and Z movable and in contact, sorted."""
    movable = set(scene.movable_ids)
    pairs = set()
    for c in contacts:
        if c.a in movable and c.b in movable:
            pairs |= {(c.a, c.b), (c.b, c.a)}
    return tuple(sorted(pairs, key=lambda p: (id_key(p[1]), id_key(p[0]))))


def physics_supp(scene: Scene, contacts: tuple[Contact, ...], th: Thresholds = Thresholds(), progress=None) -> PhysicsTruth:
    """SUPP in physics for every movable pair in contact (see the module docstring); progress(1) is told of each target done."""
    pairs = neighbour_pairs(scene, contacts)
    by_target: dict[str, list[str]] = {}
    for z, x in pairs:
        by_target.setdefault(x, []).append(z)
    supp, unstable, motion = set(), [], {}
    for x, zs in by_target.items():
        if progress is not None:
            progress(1)
        world = World(specs_of(scene, free={x}), scene.ground_z, scene.mu_max)
        start = world.poses([x])
        snap = world.snapshot()
        world.step(th.duration_s)
        if th.exceeded(world.moved(start, [x])[x]):
            unstable.append(x)
            continue
        for z in zs:
            world.restore(snap)
            world.restore_contacts()
            world.remove(z)
            world.step(th.duration_s)
            m = world.moved(start, [x])[x]
            motion[(z, x)] = m
            if th.exceeded(m):
                supp.add((z, x))
    kept = tuple(p for p in pairs if p[1] not in unstable)
    return PhysicsTruth(frozenset(supp), kept, tuple(sorted(unstable, key=id_key)), motion)


@dataclass(frozen=True)
class Confusion:
    tp: int
    fp: int
    fn: int
    tn: int
    false_positives: tuple[tuple[str, str], ...]
    false_negatives: tuple[tuple[str, str], ...]

    @property
    def precision(self) -> float:
        return self.tp / (self.tp + self.fp) if self.tp + self.fp else 1.0

    @property
    def recall(self) -> float:
        return self.tp / (self.tp + self.fn) if self.tp + self.fn else 1.0

    @property
    def f1(self) -> float:
        p, r = self.precision, self.recall
        return 2 * p * r / (p + r) if p + r else 0.0

    def as_dict(self) -> dict:
        return {
            "tp": self.tp,
            "fp": self.fp,
            "fn": self.fn,
            "tn": self.tn,
            "precision": round(self.precision, 4),
            "recall": round(self.recall, 4),
            "f1": round(self.f1, 4),
            "false_positives": [list(p) for p in self.false_positives],
            "false_negatives": [list(p) for p in self.false_negatives],
        }


def confusion(predicted, truth: PhysicsTruth) -> Confusion:
    """Predicted SUPP pairs against the physics truth, over the pairs physics tested."""
    predicted = set(predicted)
    tp = fp = fn = tn = 0
    fps, fns = [], []
    for p in truth.pairs:
        if p in predicted and p in truth.supp:
            tp += 1
        elif p in predicted:
            fp += 1
            fps.append(p)
        elif p in truth.supp:
            fn += 1
            fns.append(p)
        else:
            tn += 1
    return Confusion(tp, fp, fn, tn, tuple(fps), tuple(fns))


@dataclass(frozen=True)
class Replay:
    """What a replay moved.

    moved : blocks (never the removed ones) that moved by the thresholds from
        their pose at the start, at any step, in id order
    steps : one (removed block, a tuple of blocks removed at once, or None where the step removes nothing; blocks
        that moved by the thresholds within that step) per simulated step
    """

    moved: tuple[str, ...]
    steps: tuple[tuple[str | None, tuple[str, ...]], ...]

    @property
    def disturbing(self) -> tuple[tuple[str | None, tuple[str, ...]], ...]:
        """The steps within which some block moved (see the module docstring)."""
        return tuple(s for s in self.steps if s[1])

    def still_to_remove(self, k: int) -> tuple[str, ...]:
        """The blocks that moved within step k and that the order removes later.

        An order that stops short (a support cycle) leaves blocks that no safe
        order takes; this tells the motion the order still has to cope with
        from the motion of those.
        """
        later = {b for r, _ in self.steps[k + 1 :] if r is not None for b in ((r,) if isinstance(r, str) else r)}
        return tuple(b for b in self.steps[k][1] if b in later)

    def as_dict(self) -> dict:
        steps = sum(1 for r, _ in self.steps if r is not None)
        removals = sum(1 if isinstance(r, str) else len(r) for r, _ in self.steps if r is not None)
        return {
            "moved": list(self.moved),
            **({"removal_steps": steps} if steps != removals else {}),  # only with group steps: other replays unchanged
            "removals": removals,
            "disturbing": [
                {
                    "step": k + 1,
                    "removed": r if r is None or isinstance(r, str) else list(r),
                    "moved": list(m),
                    "still_to_remove": list(self.still_to_remove(k)),
                }
                for k, (r, m) in enumerate(self.steps)
                if m
            ],
        }


def replay(scene: Scene, order, th: Thresholds = Thresholds(), steps: int | None = None, progress=None) -> Replay:
    """Carry out a removal order in physics with every movable block free; what moved, overall and per step.

    order: block ids, or tuples of ids that a group step takes out at once.

    steps: replay steps to simulate (default: one per removal); steps beyond the
    order remove nothing, so ``replay(scene, (), steps=n)`` leaves the pile alone.
    progress(1) is told of each step.
    """
    world = World(specs_of(scene), scene.ground_z, scene.mu_max)
    movable = list(scene.movable_ids)
    start = world.poses(movable)
    moved: set[str] = set()
    removed: set[str] = set()
    order = list(order)
    per_step = []
    for k in range(len(order) if steps is None else steps):
        if progress is not None:
            progress(1)
        gone = order[k] if k < len(order) else None
        group = () if gone is None else (gone,) if isinstance(gone, str) else tuple(gone)
        removed.update(group)
        present = [m for m in movable if m not in removed]
        before = world.poses(present)
        for b in group:  # a group step: every block of it out at once, then one step simulated
            world.remove(b)
        world.step(th.replay_step_s)
        for bid, motion in world.moved(start, present).items():
            if th.exceeded(motion):
                moved.add(bid)
        now = world.moved(before, present)
        per_step.append((gone, tuple(sorted((b for b in present if th.exceeded(now[b])), key=id_key))))
    return Replay(tuple(sorted(moved, key=id_key)), tuple(per_step))


def top_down_order(scene: Scene) -> tuple[str, ...]:
    """The naive baseline: highest top first, whatever the relations say."""
    return tuple(sorted(scene.movable_ids, key=lambda b: (-float(scene.block(b).vertices_W[:, 2].max()), id_key(b))))

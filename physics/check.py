"""Physics in the loop: a removal check that takes the block out of a simulated pile.

The relations, and the pile check over them, are models; a removal they
allow can still move a block in MuJoCo (docs/agreement.md).
A cell that has the simulator can ask it before each removal: PhysicsCheck
keeps a MuJoCo world of the scene with every movable block free, in the state
the removals so far have left it in, exactly as a replay (physics.validate)
carries them out, one simulated second per removal. A candidate removal is
simulated for that second from the current state; it is refused when some
present block moves by the replay's thresholds (1 cm or 5 deg) within it
(the trial stops at the first tenth of a second in which one has), still
moves faster than 1 cm per second at its end (it would pass the threshold
within the next second), or ends it that far from its pose in the scene
(small shifts of several removals add up; the cell's picture of the pile
would be out of date); a refused removal is undone (the state restored), an
accepted one becomes the state the next question starts from.

So the plan's replay in the same simulator moves no block by construction:
what this buys is the answer to a different question, how many blocks an
order can take without moving any, and at what price in simulation. MuJoCo
is deterministic and restoring its data is exact, so the check's accepted
seconds are bit for bit the replay's.

Called as accept(present, block) by pddl.unloading.plan_unloading, which
asks for removals in order and takes the first one accepted.
"""

from __future__ import annotations

import time

import numpy as np

from relscene.physics.mjcf import specs_of
from relscene.physics.sim import World
from relscene.physics.validate import Thresholds
from relscene.relations.scene import Scene, id_key

DRIFT_FROM = ("start", "step")  # what a block's pose at the end of a trial is compared with (module docstring)
_CHUNKS = 10  # steps of a second are taken 50 at a time: the same steps as one call, so still bit for bit the replay's


class PhysicsCheck:
    """accept(present, block): can block go from the simulated pile of present without moving another block?"""

    order_dependent = True  # its answer depends on the order the removals so far were taken in (pddl.search)

    def __init__(self, scene: Scene, th: Thresholds = Thresholds(), drift_from: str = "start"):
        if drift_from not in DRIFT_FROM:
            raise ValueError(f"drift_from must be one of {', '.join(DRIFT_FROM)}, not {drift_from!r}")
        self.th = th
        self.drift_from = drift_from
        self.world = World(specs_of(scene), scene.ground_z, scene.mu_max)
        self.movable = tuple(scene.movable_ids)
        self.removed: frozenset[str] = frozenset()  # what the world's current state has taken out
        self._states = {self.removed: self.world.snapshot()}  # removed set -> state after its removals
        self.start = self.world.poses(self.movable)  # the scene's poses: no block may end a trial that far from its own
        self.refusals = 0
        self.refused_by = {"moved": 0, "moving": 0, "drifted": 0}  # refusals per rule (the first that applies)
        self.trials = 0
        self.simulated_s = 0.0
        self.wall_s = 0.0
        self.moved_by: dict[str, tuple[str, ...]] = {}  # refused block -> what its last trial moved

    def __call__(self, present, block) -> bool:
        """block: an id, or a tuple of ids taken out at once (one simultaneous removal: a group step)."""
        t0 = time.perf_counter()
        group = (block,) if isinstance(block, str) else tuple(block)
        removed = frozenset(self.movable) - frozenset(present)
        if any(b in removed or b not in self.movable for b in group):
            raise ValueError(f"block {block!r} is not a present movable block")
        self._go_to(removed)
        # states of removals beyond the one asked about are never asked about again: an order that goes back (pddl.search)
        # re-enters a state only by accepting its removal anew; what is kept is the states of the asked one's prefixes
        self._states = {s: v for s, v in self._states.items() if s <= removed}
        others = [b for b in self.movable if b not in removed and b not in group]
        before = self.world.poses(others)
        for b in group:
            self.world.remove(b)
        moved, rule = (), "moved"
        for k in range(_CHUNKS):  # noqa: B007 (k counts the chunks simulated, read after the loop); the replay's second in tenths: a refusal is seen as soon as a block passes
            self.world.step(self.th.replay_step_s / _CHUNKS)
            motion = self.world.moved(before, others)
            moved = tuple(b for b in others if self.th.exceeded(motion[b]))
            if moved:
                break
        if not moved:
            speed = self._speeds(others)
            moved, rule = tuple(b for b in others if speed[b] > self.th.move_m / self.th.replay_step_s), "moving"
        if not moved and self.drift_from == "start":
            drift = self.world.moved(self.start, others)
            moved, rule = tuple(b for b in others if self.th.exceeded(drift[b])), "drifted"
        moved = tuple(sorted(moved, key=id_key))
        self.trials += 1
        self.simulated_s += self.th.replay_step_s * (k + 1) / _CHUNKS
        if moved:
            self.refusals += 1
            self.refused_by[rule] += 1
            self.moved_by["+".join(group)] = moved
            self._go_to(removed, force=True)
        else:
            self.removed = removed | set(group)
            self._states[self.removed] = self.world.snapshot()
        self.wall_s += time.perf_counter() - t0
        return not moved

    def _go_to(self, removed: frozenset, force: bool = False) -> None:
        """Put the world in the state after the removals of removed (one the check accepted)."""
        if removed == self.removed and not force:
            return
        if removed not in self._states:
            raise ValueError("removals must be asked in the order they are carried out")
        self.world.restore(self._states[removed])
        self.world.only_removed(removed)
        self.removed = removed

    def _speeds(self, ids) -> dict[str, float]:
        """Linear speed (m/s) of each block's centre now."""
        qvel = self.world.data.qvel
        return {b: float(np.linalg.norm(qvel[self.world.vadr[b] : self.world.vadr[b] + 3])) for b in ids}

    def as_dict(self) -> dict:
        return {
            "refusals": self.refusals,
            "refused_by": dict(self.refused_by),
            "trials": self.trials,
            "simulated_s": round(self.simulated_s, 3),
            "moved_by": {b: list(m) for b, m in sorted(self.moved_by.items(), key=lambda kv: id_key(kv[0]))},
        }

"""Running MuJoCo models of scenes: build, disable blocks, step, read poses and motion."""

from __future__ import annotations

import mujoco
import numpy as np

from relscene.physics.mjcf import TIMESTEP, BodySpec, scene_xml


class World:
    """A compiled scene: geom/body lookups by block id, snapshots, removal without recompiling."""

    def __init__(self, specs: list[BodySpec], ground_z: float | None, friction: float):
        self.specs = specs
        self.model = mujoco.MjModel.from_xml_string(scene_xml(specs, ground_z, friction))
        self.data = mujoco.MjData(self.model)
        mujoco.mj_forward(self.model, self.data)
        self.geom = {s.block.id: self.model.geom(f"g{i}").id for i, s in enumerate(specs)}
        self.body = {s.block.id: self.model.body(f"b{i}").id for i, s in enumerate(specs) if s.free}
        self.qadr = {bid: self.model.jnt_qposadr[self.model.body_jntadr[b]] for bid, b in self.body.items()}
        self.vadr = {bid: self.model.jnt_dofadr[self.model.body_jntadr[b]] for bid, b in self.body.items()}
        self.initial = self.snapshot()

    def snapshot(self) -> mujoco.MjData:
        copy = mujoco.MjData(self.model)
        mujoco.mj_copyData(copy, self.model, self.data)
        return copy

    def restore(self, snap: mujoco.MjData) -> None:
        mujoco.mj_copyData(self.data, self.model, snap)

    def remove(self, block_id: str) -> None:
        """Take a block out: no more contacts, and (if free) parked far away without gravity's effect on others."""
        g = self.geom[block_id]
        self.model.geom_contype[g] = 0
        self.model.geom_conaffinity[g] = 0
        if block_id in self.qadr:
            a = self.qadr[block_id]
            self.data.qpos[a : a + 3] = [1e3 + 10 * len(self.qadr), 1e3, 1e3]
            self.data.qvel[self.vadr[block_id] : self.vadr[block_id] + 6] = 0

    def restore_contacts(self) -> None:
        self.model.geom_contype[:] = 1
        self.model.geom_conaffinity[:] = 1

    def only_removed(self, ids) -> None:
        """Contacts for every block but ids (after restore: a data snapshot does not hold the model's contact flags)."""
        self.restore_contacts()
        for block_id in ids:
            self.model.geom_contype[self.geom[block_id]] = 0
            self.model.geom_conaffinity[self.geom[block_id]] = 0

    def pose(self, block_id: str) -> tuple[np.ndarray, np.ndarray]:
        """(position (3,), quaternion wxyz (4,)) of a free block."""
        a = self.qadr[block_id]
        return self.data.qpos[a : a + 3].copy(), self.data.qpos[a + 3 : a + 7].copy()

    def step(self, seconds: float) -> None:
        mujoco.mj_step(self.model, self.data, nstep=max(1, int(round(seconds / TIMESTEP))))

    def settle(self, max_seconds: float, speed: float = 0.005, chunk: float = 0.1) -> float:
        """Step until every free block is slower than speed (m/s, rad/s) or max_seconds pass; returns seconds."""
        t = 0.0
        while t < max_seconds:
            self.step(chunk)
            t += chunk
            if self.data.qvel.size == 0 or np.abs(self.data.qvel).max() < speed:
                break
        return t

    def moved(self, start: dict, ids) -> dict:
        """Displacement (m) and rotation (deg) of each block since the poses in start."""
        out = {}
        for bid in ids:
            p, q = self.pose(bid)
            p0, q0 = start[bid]
            dot = min(1.0, abs(float(np.dot(q, q0)) / (np.linalg.norm(q) * np.linalg.norm(q0))))
            out[bid] = (float(np.linalg.norm(p - p0)), float(np.degrees(2 * np.arccos(dot))))
        return out

    def poses(self, ids=None) -> dict:
        return {bid: self.pose(bid) for bid in (self.qadr if ids is None else ids)}

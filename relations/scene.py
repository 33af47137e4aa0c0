"""The scene model: box-shaped blocks with poses, the flat ground, friction and tolerance.

Frames follow ROS REP 103: world frame W with z up, gravity along -z, metres.
``R_WB`` rotates block-frame vectors into the world, ``p_WB`` is the block's
centroid (= centre of mass, as in the paper) in the world.
"""

from __future__ import annotations

import functools
import re
from dataclasses import dataclass, field

import numpy as np

from relscene.relations.tolerances import Tolerances

GROUND_ID = "ground"
GROUND_THICKNESS = 1.0  # metres below the ground plane; only its top face matters
GROUND_MARGIN = 1.0  # metres the ground extends beyond every block


_CORNER_SIGNS = np.array([[1 if i >> k & 1 else -1 for k in range(3)] for i in range(8)], dtype=float)


def _frozen(a) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


@functools.lru_cache(maxsize=1 << 16)  # ids repeat: every contact, pair and decision is sorted by its two ids
def id_key(block_id: str) -> tuple:
    """Natural sort key of an id: "2" before "10", "box2" before "box10"."""
    return tuple((0, int(t), "") if t.isdigit() else (1, 0, t) for t in re.split(r"(\d+)", block_id) if t)


@dataclass(frozen=True)
class Uncertainty:
    """How well a pose is known: standard deviations of a perceived pose.

    position : float, metres, per axis of the centroid
    angle_deg : float, degrees, of the rotation about a random axis that the
        perceived orientation is off by
    Both zero means a pose known exactly.
    """

    position: float = 0.0
    angle_deg: float = 0.0

    @property
    def exact(self) -> bool:
        return self.position == 0.0 and self.angle_deg == 0.0


@dataclass(frozen=True, eq=False)
class Block:
    """A rigid cuboid.

    id : str
    size : (3,) float, full edge lengths along the block's own x, y, z (m)
    R_WB : (3, 3) float, orientation in the world
    p_WB : (3,) float, centroid in the world (m)
    static : bool, never moved and never removed (container walls, the ground)
    mass : float or None, kg; only physics uses it (the relations take each
        target's own weight as the unit, so they do not depend on masses)
    uncertainty : Uncertainty or None, this block's own pose uncertainty (None:
        the scene's)
    """

    id: str
    size: np.ndarray
    R_WB: np.ndarray
    p_WB: np.ndarray
    static: bool = False
    mass: float | None = None
    uncertainty: Uncertainty | None = None

    def __post_init__(self):
        object.__setattr__(self, "size", _frozen(self.size))
        object.__setattr__(self, "R_WB", _frozen(self.R_WB))
        object.__setattr__(self, "p_WB", _frozen(self.p_WB))

    @property
    def half(self) -> np.ndarray:
        """(3,) half edge lengths."""
        return self.size / 2.0

    @functools.cached_property
    def vertices_W(self) -> np.ndarray:
        """(8, 3) corners in the world; corner i has sign bit k of i set for +x_k."""
        V = self.p_WB + (_CORNER_SIGNS * self.half) @ self.R_WB.T
        V.setflags(write=False)
        return V

    @property
    def volume(self) -> float:
        return float(np.prod(self.size))


@dataclass(frozen=True, eq=False)
class Scene:
    """A static configuration: movable and static blocks, optionally a flat ground.

    blocks : tuple of Block, without the ground
    ground_z : height of the flat ground plane, or None for no ground
    mu_max : the paper's maximal friction factor
    tolerances : contact tolerances (distance from the scene file)
    open_side : the open side of a container ("+x", "-x", "+y", "-y") or None
    compliance : metres a contact point yields per weight of the target it carries,
        or None (unknown: contacts carry no pre-load); see solvers.elastic
    access : the corridors a robot may take blocks out by ("door", "top"), or None
        for both (the door only with an open_side); see relations.corridors
    uncertainty : Uncertainty or None, the pose uncertainty of movable blocks that
        carry none of their own; None: poses as exact as the file writes them
    """

    blocks: tuple[Block, ...]
    ground_z: float | None = 0.0
    mu_max: float = 0.5
    tolerances: Tolerances = field(default_factory=Tolerances)
    name: str = "scene"
    source: str = "<scene>"
    open_side: str | None = None  # "+x", "-x", "+y" or "-y": the container's door, where a robot reaches in
    compliance: float | None = None
    access: tuple[str, ...] | None = None
    uncertainty: Uncertainty | None = None

    def block(self, block_id: str) -> Block:
        """The block (or the ground) with this id; KeyError if none."""
        return self._by_id[block_id]

    @functools.cached_property
    def _by_id(self) -> dict[str, Block]:
        return {b.id: b for b in self.all_blocks()}

    def ground_block(self) -> Block | None:
        return self._ground

    @functools.cached_property
    def _ground(self) -> Block | None:
        """The flat ground as a static box whose top face is the plane z = ground_z."""
        if self.ground_z is None:
            return None
        if self.blocks:
            corners = np.concatenate([b.vertices_W for b in self.blocks])  # (8 n, 3); vstack checked each (8, 3) again
            lo, hi = corners.min(axis=0)[:2], corners.max(axis=0)[:2]
        else:
            lo = hi = np.zeros(2)
        lo, hi = lo - GROUND_MARGIN, hi + GROUND_MARGIN
        centre = np.array([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, self.ground_z - GROUND_THICKNESS / 2])
        size = np.array([hi[0] - lo[0], hi[1] - lo[1], GROUND_THICKNESS])
        return Block(GROUND_ID, size, np.eye(3), centre, static=True)

    def all_blocks(self) -> tuple[Block, ...]:
        """The blocks followed by the ground block, if any."""
        return self._all

    @functools.cached_property
    def _all(self) -> tuple[Block, ...]:
        g = self.ground_block()
        return self.blocks + ((g,) if g is not None else ())

    def uncertainty_of(self, block_id: str) -> Uncertainty:
        """A block's pose uncertainty: its own, else the scene's for a movable block, else exact."""
        b = self.block(block_id)
        if b.uncertainty is not None:
            return b.uncertainty
        if not b.static and self.uncertainty is not None:
            return self.uncertainty
        return Uncertainty()

    @property
    def uncertain(self) -> bool:
        """Whether some block's pose is uncertain (the scene gives an uncertainty above zero)."""
        return any(not self.uncertainty_of(b.id).exact for b in self.blocks)

    @property
    def static_ids(self) -> frozenset[str]:
        return frozenset(b.id for b in self.all_blocks() if b.static)

    @property
    def movable_ids(self) -> tuple[str, ...]:
        return tuple(sorted((b.id for b in self.blocks if not b.static), key=id_key))

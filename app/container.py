"""Floor-loaded shipping containers: mixed cartons in columns and tiers, stable by construction (no physics).

The container is an ISO box open at its door (+x): the ground is its floor, and
its back wall (x = 0), side walls (y = +-W/2) and ceiling (z = H) are static
blocks. It is 20 ft long (5.9 m inside) when the load fits, else 40 ft (12.03 m).
The load is built in slices from the back wall to the door. A slice has one
carton depth and is either

- tiers: layers across the width, each of one carton height, so that every
  layer's top is flat; a layer's cartons have random widths, so they straddle
  the joints of the layer below, as hand-loaded cartons do; or
- columns: the width cut into columns of random widths, each a stack of
  cartons of that footprint and random heights.

Every layer and every column spans its slice completely (the last carton of a
row takes up what is left of the width), so the top of what is below a carton
covers its whole bottom face: every carton rests on the floor or on cartons
below it, its centroid over its support, and it stands without friction. The
load keeps CLEARANCE from the walls and the ceiling.

Transit shift (shift = M > 0): every carton is moved by up to M along x and y
and turned by up to a degree about z, inside a slot of its own that leaves it
room for that (each carton is 2 * slack smaller than its slot along x and y, with
slack = M + sin(1 deg) * largest edge / 2; a carton longer than the largest edge,
the last of a row, turns by less). Slots do not overlap, so the cartons do
not interpenetrate; z stays, so each still rests on the slots' flat tops; and
since M is at most a tenth of the smallest edge, each centroid stays over the
cartons below it (tests/test_container.py checks each property by its own
geometry). Deterministic per seed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from relscene.relations.rotation import rpy_to_matrix
from relscene.relations.scene import Block, Scene
from relscene.relations.tolerances import Tolerances

WIDTH = 2.35  # m, inside width of an ISO container
HEIGHT = 2.39  # m, inside height
LENGTHS = (5.9, 12.03)  # m, inside lengths of 20-ft and 40-ft containers
WALL = 0.05  # m, thickness of the static walls and ceiling
CLEARANCE = 0.01  # m left between the load and the walls and ceiling
MAX_YAW = math.radians(1.0)  # largest turn of a shifted carton
WALL_IDS = ("ceiling", "wall-back", "wall-left", "wall-right")


@dataclass(frozen=True)
class CartonSizes:
    """Min-max intervals of the cartons' edges (m): width across the container (y), height (z), depth along it (x)."""

    width: tuple[float, float] = (0.2, 0.4)
    height: tuple[float, float] = (0.15, 0.35)
    depth: tuple[float, float] = (0.2, 0.4)

    @classmethod
    def uniform(cls, lo: float, hi: float) -> CartonSizes:
        return cls((lo, hi), (lo, hi), (lo, hi))

    @property
    def smallest(self) -> float:
        return min(self.width[0], self.height[0], self.depth[0])

    @property
    def largest(self) -> float:
        return max(self.width[1], self.depth[1])


def max_shift(sizes: CartonSizes = CartonSizes()) -> float:
    """The largest transit shift the generator accepts: a tenth of the smallest carton edge (m)."""
    return sizes.smallest / 10.0


def _widths(rng, lo: float, hi: float, span: float, slack: float) -> list[float]:
    """Slot widths (carton width + 2 slack) of a row that spans exactly `span`; the last slot takes what is left."""
    slots: list[float] = []
    left = span
    while left > 0:
        slot = rng.uniform(lo, hi) + 2 * slack
        if left - slot < lo + 2 * slack:  # no room for another carton: this one takes the rest
            slot = left
        slots.append(slot)
        left -= slot
    return slots


def _walls(length: float) -> list[Block]:
    eye, W, H = np.eye(3), WIDTH, HEIGHT
    outer = W + 2 * WALL
    return [
        Block("ceiling", [length + WALL, outer, WALL], eye, [(length - WALL) / 2, 0, H + WALL / 2], static=True),
        Block("wall-back", [WALL, outer, H], eye, [-WALL / 2, 0, H / 2], static=True),
        Block("wall-left", [length, WALL, H], eye, [length / 2, W / 2 + WALL / 2, H / 2], static=True),
        Block("wall-right", [length, WALL, H], eye, [length / 2, -W / 2 - WALL / 2, H / 2], static=True),
    ]


def container_scene(
    n_blocks: int,
    seed: int = 0,
    *,
    shift: float = 0.0,
    sizes: CartonSizes = CartonSizes(),
    mu_max: float = 0.5,
    tolerance: float = 0.002,
) -> Scene:
    """A container with n_blocks cartons, deterministic per seed.

    shift : float, metres, in [0, max_shift(sizes)]: transit shift (module docstring).
    Raises ValueError if the shift is out of range or the cartons do not fit a 40-ft container.
    """
    if not 0.0 <= shift <= max_shift(sizes):
        raise ValueError(f"shift: expected a number in [0, {max_shift(sizes):g}] (a tenth of the smallest carton edge), got {shift:g}")
    rng = np.random.default_rng(seed)
    turn = math.sin(MAX_YAW) * sizes.largest / 2  # room a carton of the largest edge needs to turn by MAX_YAW
    slack = shift + turn if shift > 0 else 0.0
    top, back, span = HEIGHT - CLEARANCE, CLEARANCE, WIDTH - 2 * CLEARANCE
    cartons: list[Block] = []

    def place(x0: float, depth: float, y0: float, width: float, z0: float, height: float) -> None:
        """A carton in the slot [x0, x0 + depth] x [y0, y0 + width] x [z0, z0 + height], shifted within it."""
        p = np.array([x0 + depth / 2, y0 + width / 2, z0 + height / 2])
        R = np.eye(3)
        if shift > 0:
            p[:2] += rng.uniform(-shift, shift, 2)
            yaw = min(MAX_YAW, math.asin(min(1.0, 2 * turn / max(depth, width))))  # a wide last carton of a row turns less
            R = rpy_to_matrix([0.0, 0.0, rng.uniform(-yaw, yaw)])
        cartons.append(Block(str(len(cartons)), [depth - 2 * slack, width - 2 * slack, height], R, p))

    x0 = back
    while len(cartons) < n_blocks:
        depth = rng.uniform(*sizes.depth) + 2 * slack
        if x0 + depth > LENGTHS[-1] - CLEARANCE:
            raise ValueError(
                f"blocks: {n_blocks} cartons do not fit a 40-ft container ({len(cartons)} do with these sizes); "
                "ask for fewer or smaller cartons"
            )
        if rng.uniform() < 0.5:  # tiers
            z0 = 0.0
            while len(cartons) < n_blocks:
                height = rng.uniform(*sizes.height)
                if z0 + height > top:
                    break
                y0 = -span / 2
                for width in _widths(rng, *sizes.width, span, slack):
                    if len(cartons) < n_blocks:
                        place(x0, depth, y0, width, z0, height)
                    y0 += width
                z0 += height
        else:  # columns
            y0 = -span / 2
            for width in _widths(rng, *sizes.width, span, slack):
                z0 = 0.0
                while len(cartons) < n_blocks:
                    height = rng.uniform(*sizes.height)
                    if z0 + height > top:
                        break
                    place(x0, depth, y0, width, z0, height)
                    z0 += height
                y0 += width
        x0 += depth
    length = next(L for L in LENGTHS if x0 + CLEARANCE <= L)
    name = f"container-{n_blocks}-{seed}" + (f"-shift{shift:g}" if shift > 0 else "")
    return Scene(tuple(_walls(length)) + tuple(cartons), 0.0, mu_max, Tolerances(distance=tolerance), name=name, open_side="+x")

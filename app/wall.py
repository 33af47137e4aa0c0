"""Synthetic container walls: cartons of random sizes stacked in rows and layers (no physics).

The wall is built slice by slice from the back of the container (x = 0) to its
door (+x). A slice has one depth; its layers have one height each, so every
layer's top is flat and the next layer rests on it; in a layer, cartons of
random widths stand side by side across the container (y), and the last one
of a row takes up what is left of the width, so that every layer spans the
whole width. Every carton rests on the ground or on cartons below, with its
whole bottom face on them, so the scene is static by construction, even
without friction. (Until 0.1.0 a row could stop up to half a carton short of
the side, and a carton above could stand past its support: 5 of 5000 cartons
were inconsistent in the paper model.) relscene.container builds whole
container loads.
"""

from __future__ import annotations

import numpy as np

from relscene.relations.rotation import rpy_to_matrix
from relscene.relations.scene import Block, Scene
from relscene.relations.tolerances import Tolerances

CONTAINER_WIDTH = 2.35  # m, inside width of an ISO container
CONTAINER_HEIGHT = 2.39  # m
WALL_TOLERANCE = 0.002  # m, contact tolerance of a generated wall
MAX_JITTER_SHARE = 0.25  # jitter up to this share of the tolerance keeps every neighbour within it


def wall_scene(
    n_blocks: int,
    seed: int = 0,
    *,
    jitter: float = 0.0,
    width: float = CONTAINER_WIDTH,
    height: float = CONTAINER_HEIGHT,
    carton_width=(0.3, 0.6),
    carton_height=(0.2, 0.45),
    carton_depth=(0.3, 0.6),
    mu_max: float = 0.5,
    tolerance: float = WALL_TOLERANCE,
) -> Scene:
    """A wall scene of n_blocks cartons, deterministic per seed.

    jitter : float, metres; each carton's position moves by up to jitter per
        axis and its yaw by up to jitter / (its width) radians. Keep it below a
        quarter of the tolerance so that neighbours stay within tolerance.
    """
    rng = np.random.default_rng(seed)
    blocks: list[Block] = []
    x0 = 0.0
    while len(blocks) < n_blocks:
        depth = rng.uniform(*carton_depth)
        z0 = 0.0
        while len(blocks) < n_blocks:
            h = rng.uniform(*carton_height)
            if z0 + h > height:
                break
            y0, last = -width / 2, False
            while len(blocks) < n_blocks and not last:
                w = rng.uniform(*carton_width)
                last = width / 2 - (y0 + w) < carton_width[0] / 2
                if last:  # no room for another carton: this one fills the row
                    w = width / 2 - y0
                p = np.array([x0 + depth / 2, y0 + w / 2, z0 + h / 2])
                R = np.eye(3)
                if jitter > 0:
                    p = p + rng.uniform(-jitter, jitter, 3)
                    p[2] = max(p[2], h / 2)  # never below the floor
                    R = rpy_to_matrix([0.0, 0.0, rng.uniform(-1, 1) * jitter / w])
                blocks.append(Block(str(len(blocks)), [depth, w, h], R, p))
                y0 += w
            z0 += h
        x0 += depth
    return Scene(tuple(blocks), 0.0, mu_max, Tolerances(distance=tolerance), name=f"wall-{n_blocks}-{seed}", open_side="+x")

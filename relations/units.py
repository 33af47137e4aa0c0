"""Units of scene files and the bounds that catch a wrong one, in one documented place.

Scene files are in metres and radians (world frame z up). A number far outside
what a scene of boxes can hold is almost always a unit slip, and read as given
it fails much later, or not at all (a 400 m box is a valid box). The loader
refuses such numbers with a hint at the unit:

MAX_SIZE_M : float, metres
    Largest box edge. 20 m is above the longest ISO container (12.2 m) and a
    long ramp; a box edge written in millimetres (``size: [400, 400, 400]``)
    is far above it.
MAX_POSITION_M : float, metres
    Largest absolute coordinate of a block's centre or of the ground height.
    1 km holds any warehouse (a generated wall of 2,000 cartons is about 40 m
    long); a centre written in millimetres beyond a metre is caught, as is
    every mistyped exponent.
MAX_TOLERANCE_M : float, metres
    Largest contact tolerance. Gaps up to the tolerance count as contact; a
    camera good to a few millimetres needs one of a centimetre or two
    (relations.noise: 3 mm and 0.7 deg give 11 mm). 5 cm is beyond any of
    that, and ``tolerance: 2`` (millimetres) far beyond: read as metres it
    makes every face look inside its neighbour.
MAX_ANGLE_RAD : float, radians
    Largest absolute roll, pitch or yaw. Angles beyond a full turn (2 pi) are
    never needed; ``rpy: [0, 45, 0]`` is almost surely degrees.
"""

from __future__ import annotations

import math

MAX_SIZE_M = 20.0
MAX_POSITION_M = 1000.0
MAX_TOLERANCE_M = 0.05
MAX_ANGLE_RAD = 2 * math.pi


def length_hint(bound: float) -> str:
    return f"lengths are in metres; a value above {bound:g} m is usually millimetres"


def angle_hint() -> str:
    return "angles are in radians; a value beyond 2 pi (6.283) is usually degrees"

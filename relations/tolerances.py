"""Tolerances of the geometric analysis, in one documented place."""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Tolerances:
    """Numerical tolerances of contact detection and ACT labelling.

    distance : float, metres
        Gaps and penetrations up to this still count as contact. Poses from
        perception or simulation are never exact; the scene file sets it
        (``tolerance``, default 2 mm).
    angle_deg : float, degrees
        A block face within this angle of the separating plane counts as lying
        in it (a face 0.5 deg off parallel is still face-on-face), and an edge
        within it counts as lying in the plane (edge-on-face). 1 deg covers
        perception noise while keeping a box tilted on an edge (usually > 5 deg)
        an edge contact.
    vertical_deg : float, degrees
        A separating plane whose normal is within this angle of horizontal is
        vertical: Proposition 1 labels no ACT across it. Same reasoning as
        ``angle_deg``: noise of a degree must not turn a side-by-side contact
        into an ACT relation.
    """

    distance: float = 0.002
    angle_deg: float = 1.0
    vertical_deg: float = 1.0

    @property
    def sin_angle(self) -> float:
        return math.sin(math.radians(self.angle_deg))

    @property
    def cos_angle(self) -> float:
        return math.cos(math.radians(self.angle_deg))

    @property
    def sin_vertical(self) -> float:
        return math.sin(math.radians(self.vertical_deg))

"""MJCF text of a scene: pure functions, no simulation.

Contact settings, chosen for stiff, Coulomb-like contacts (MuJoCo contacts are
soft): elliptic friction cones with impratio 10 (true Coulomb cones, little
slip), condim 3 (sliding friction only, as in the equilibrium models), a
solref time constant of 4 ms (twice the 2 ms time step, the stiffest MuJoCo
allows), solimp close to 1, and noslip iterations against creep.
"""

from __future__ import annotations

from dataclasses import dataclass
from xml.sax.saxutils import quoteattr

import numpy as np

from relscene.relations.rotation import matrix_to_quat_wxyz
from relscene.relations.scene import Block, Scene

TIMESTEP = 0.002
DENSITY = 200.0  # kg/m^3, a loaded carton

# Metres a contact point yields per weight of the block it carries, for the
# elastic model's pre-load (solvers.elastic), written to generated scenes as
# ``compliance``. Calibrated, not measured: `relscene bench agreement` over
# piles of seeds 0-99 gives F1 0.900-0.905 for 2.4-4.2 micrometres (3 is the
# middle of that plateau) and was checked on seeds 100-199 (docs/agreement.md). Direct
# measurements bracket it: a cube on a fixed cube sinks 0.4 micrometres per
# weight over its 4 contact points (1.6 per point) without the ground plane,
# and creeps on to 2.1 (8.5 per point) in 2 s with it.
POINT_COMPLIANCE = 3.0e-6


@dataclass(frozen=True)
class BodySpec:
    """A block in the model: free (a body with a free joint) or fixed (a world geom)."""

    block: Block
    free: bool

    @property
    def density(self) -> float:
        """kg/m^3: from the block's mass where the scene gives it, else DENSITY."""
        return self.block.mass / self.block.volume if self.block.mass else DENSITY


def _f(x) -> str:
    return " ".join(f"{float(v):.9g}" for v in np.atleast_1d(x))


def scene_xml(specs: list[BodySpec], ground_z: float | None, friction: float) -> str:
    """MJCF for the given blocks; geom i is named g{i} in the order of specs (the ground is "ground")."""
    lines = [
        '<mujoco model="relscene">',
        f'  <option timestep="{TIMESTEP}" gravity="0 0 -9.81" cone="elliptic" impratio="10" '
        'iterations="200" tolerance="1e-10" noslip_iterations="5"/>',
        "  <default>",
        f'    <geom condim="3" friction="{friction:.9g} 0 0" solref="0.004 1" solimp="0.99 0.999 0.001" margin="0"/>',
        "  </default>",
        "  <worldbody>",
    ]
    if ground_z is not None:
        lines.append(f'    <geom name="ground" type="plane" size="0 0 1" pos="0 0 {ground_z:.9g}"/>')
    for i, s in enumerate(specs):
        b = s.block
        geom = f'type="box" size="{_f(b.half)}"'
        pose = f'pos="{_f(b.p_WB)}" quat="{_f(matrix_to_quat_wxyz(b.R_WB))}"'
        label = quoteattr(b.id)
        if s.free:
            lines.append(
                f'    <body name="b{i}" {pose} user="0"><freejoint/>'
                f'<geom name="g{i}" {geom} density="{s.density:.9g}"/></body><!-- {label} -->'
            )
        else:
            lines.append(f'    <geom name="g{i}" {geom} {pose}/><!-- {label} -->')
    lines += ["  </worldbody>", "</mujoco>"]
    return "\n".join(lines) + "\n"


def specs_of(scene: Scene, free=None) -> list[BodySpec]:
    """BodySpecs of a scene's blocks: movable ones free (or those in ``free``), static ones fixed."""
    return [BodySpec(b, (not b.static) if free is None else b.id in free) for b in scene.blocks]

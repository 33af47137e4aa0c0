"""solvers.problem.GAP_SPRINGS, the experiment of docs/perception.md: a point open by a gap starts at -gap / compliance.

The scene: a 0.4 m cube B on a 0.8 m block A, B turned about y by theta with 2 h sin(theta) = 1.01 mm (h = 0.2 m) and
its low bottom edge 10 micrometres into A. So, by hand, B's bottom corners on the low side overlap A by 10 um and those
on the high side are 1.01 mm - 10 um = 1.0 mm above A's top (a face-on-face contact within the 4 mm tolerance). With
compliance 3 um per weight the low points start at 10 / 3 weights; the high points at 0 (a spring from a closed gap,
GAP_SPRINGS None, what relscene does), or at -1000 / 3 weights with GAP_SPRINGS = 0 (a spring that pushes only after
B has moved 1 mm into A), or at 0 again with GAP_SPRINGS = 2 mm (only gaps beyond 2 mm are gap springs).
"""

import numpy as np
import pytest

import relscene.solvers.problem as problem
from relscene.relations.act import act_relations
from relscene.relations.cpsn import contact_network
from relscene.relations.rotation import rpy_to_matrix
from relscene.relations.scene import Block, Scene
from relscene.relations.tolerances import Tolerances

H = 0.2
COMPLIANCE = 3e-6


def _tilted() -> Scene:
    th = np.arcsin(1.01e-3 / (2 * H))
    zc = 0.4 - 10e-6 + H * np.sin(th) + H * np.cos(th)  # the low corners (local x = +h, z = -h) at z = 0.4 - 10 um
    a = Block("A", [0.8, 0.8, 0.4], np.eye(3), [0, 0, 0.2])
    b = Block("B", [0.4, 0.4, 0.4], rpy_to_matrix([0, th, 0]), [0, 0, zc])
    return Scene((a, b), 0.0, 0.5, Tolerances(distance=0.004), compliance=COMPLIANCE)


@pytest.mark.parametrize(("gap", "high"), [(None, 0.0), (0.0, -1000.0 / 3), (2e-3, 0.0)])
def test_open_points_start_at_minus_their_gap_only_with_gap_springs(monkeypatch, gap, high):
    monkeypatch.setattr(problem, "GAP_SPRINGS", gap)
    scene = _tilted()
    contacts = contact_network(scene)
    act = act_relations(contacts, scene.tolerances)
    for build in (problem.target_problems, problem.target_problems_reference):
        (g,) = [g for p in build(scene, contacts, act, "overlap") if p.target == "B" for g in p.groups]
        assert g.other == "A"
        low = g.r[:, 0] > 0  # the points on B's low side (+x)
        assert low.sum() == 2
        np.testing.assert_allclose(g.preload[low], 10.0 / 3, rtol=1e-5)
        np.testing.assert_allclose(g.preload[~low], high, rtol=1e-5, atol=1e-9)

"""Shared helpers: small hand-built scenes and paths."""

from __future__ import annotations

import pathlib

import numpy as np
import pytest
from hypothesis import settings

from relscene.relations.scene import Block, Scene
from relscene.relations.tolerances import Tolerances

# No test is timed (speed is measured in benchmarks): hypothesis's per-example deadline would fail on a loaded machine.
settings.register_profile("relscene", deadline=None)
settings.load_profile("relscene")

ROOT = pathlib.Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples"


def box(bid, size, position, R=None, static=False) -> Block:
    return Block(str(bid), size, np.eye(3) if R is None else R, position, static)


def scene(*blocks, ground_z=0.0, mu_max=0.5, tol=0.002) -> Scene:
    return Scene(tuple(blocks), ground_z, mu_max, Tolerances(distance=tol), name="test")


@pytest.fixture
def write(tmp_path):
    """Write text to a file in tmp_path and return its path."""

    def _write(text: str, name: str = "scene.yaml") -> str:
        p = tmp_path / name
        p.write_text(text)
        return str(p)

    return _write


def unsafe_removals(scene, plan) -> list:
    """(removed, still present) pairs that relscene's own analysis of the scene left before each step of plan calls SUPP
    (or marginal): the plan's removals judged by a fresh analysis at every step, independent of any removal check."""
    from dataclasses import replace

    from relscene.analysis import analyze

    present, found = list(scene.blocks), []
    for g, _ in plan.steps:
        left = analyze(replace(scene, blocks=tuple(present)), jobs=1)
        held = set(left.supp.supp) | set(left.supp.marginal)
        found += [(z, x) for z, x in held if z in g and x not in g]
        present = [b for b in present if b.id not in g]
    return found

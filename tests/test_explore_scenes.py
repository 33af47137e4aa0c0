"""Scenes a new user wrote by hand (tests/data/explore, helper 'explore'), each header giving the SUPP derived by
hand and what MuJoCo did: yawed and tilted boxes, bridges, slabs leaning on walls, the ground off z = 0, 2 cm and 2 m
boxes, millimetre gaps and overlaps, towers and overhangs near their limits. relscene must find the hand's SUPP."""

import json
import os

import pytest

from relscene.analysis import analyze
from relscene.cli import main
from relscene.relations.loader import load_scene

HERE = os.path.join(os.path.dirname(__file__), "data", "explore")


def run_main(capsys, argv):
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


# the SUPP pairs (supporter, supported) of each scene, from its header's derivation
HAND = {
    "01-rot30-on-box": {("base", "top")},
    "02-rot45-on-two": {("B", "T")},  # its centroid over B only
    "03-tilted-bridge": {("L", "P"), ("R", "P")},
    "04-lean-on-wall": set(),  # held by the ground and a static wall: no movable supporter
    "05-lean-on-box": {("box", "slab")},
    "06-ground-z1": {("lo", "hi")},
    "08-tiny-huge": {("huge", "t1"), ("t1", "t2")},
    "09a-gap-1p5mm": {("lo", "hi")},
    "09b-overlap-1p5mm": {("lo", "hi")},
    "09d-tilt-0p4deg": {("lo", "hi")},
    "10a-one-lower-5cm": {("A", "T")},
    "10c-one-lower-1mm": {("B", "T")},
    "11a-tower-stable": {("0", "1"), ("1", "2"), ("2", "3"), ("3", "4")},
    "12-harmonic-98pct": {("0", "1"), ("1", "2"), ("2", "3")},
    "14a-diamond-in": {("base", "top")},
    "15a-steep-bridge-25deg": {("L", "P"), ("R", "P")},  # needs tan 25 deg = 0.466 of mu 0.5
    "16-wedged-overlap": {("M", "T")},
    "17a-ground-neg": {("lo", "hi")},
    "17b-ground-none-floor": {("lo", "hi")},
}
# no equilibrium as given, by hand: past the friction angle or the support's edge (every model lists it inconsistent)
FALLS = {"13b-lean-62deg": "slab", "14b-diamond-out": "top", "15b-steep-bridge-30deg": "P"}


@pytest.mark.parametrize("name", sorted(HAND))
@pytest.mark.parametrize("model", ["paper", "cone"])
def test_hand_scenes_have_the_hand_derived_supp(name, model):
    a = analyze(load_scene(os.path.join(HERE, name + ".yaml")), model=model, jobs=1)
    assert not a.supp.inconsistent
    assert set(a.supp.supp) == HAND[name]


@pytest.mark.parametrize("name", sorted(FALLS))
def test_scenes_past_their_limit_are_inconsistent_in_every_model(name):
    scene = load_scene(os.path.join(HERE, name + ".yaml"))
    for model in ("paper", "cone", "elastic"):
        assert [x for x, _ in analyze(scene, model=model, jobs=1).supp.inconsistent] == [FALLS[name]], model


def test_one_pose_in_three_orientation_keys_gives_the_same_document(capsys):
    docs = []
    for key in ("07a-pose-rpy", "07b-pose-xyzw", "07c-pose-wxyz"):
        code, out, _ = run_main(capsys, ["analyze", os.path.join(HERE, key + ".yaml"), "--json"])
        assert code == 0
        doc = json.loads(out)
        doc.pop("timing")
        doc.pop("scene")
        docs.append(doc)
    assert docs[0] == docs[1] == docs[2]


def test_a_light_block_on_a_lever_does_not_let_the_pile_check_take_the_support(capsys):
    # docs/method.md, "Pushes from above have no bound": the relations hold the plank by C (a lever), but with every
    # block free the plank needs 1.5 of its weight on its end and C gives 0.05: the perceived profile refuses B
    path = os.path.join(HERE, "19b-light-counterweight-door.yaml")
    code, out, _ = run_main(capsys, ["plan", path, "--goal", "B", "--profile", "perceived", "--json"])
    doc = json.loads(out)
    assert code == 3 and "B" not in doc["plan"]

"""Poses from a camera: noisy scenes, the pile's own pre-load, P(SUPP) from pose samples."""

import json
from dataclasses import replace

import numpy as np
import pytest
from conftest import EXAMPLES
from test_supp import EXPECTED

from relscene.analysis import analyze, preload_mode
from relscene.cli import main
from relscene.relations.cpsn import contact_network
from relscene.relations.loader import load_scene
from relscene.relations.noise import noise_tolerance, perceived, rotation
from relscene.relations.scene import Uncertainty
from relscene.sampling import draw_sample, sample_scenes
from relscene.solvers.assembly import GRAVITY, pile_load

HAND = ("stack", "counterweight", "bridge", "leaning-slab")  # the lean-to: a slab on a block's edge and the ground


@pytest.mark.parametrize("name", HAND)
@pytest.mark.parametrize("model", ["paper", "cone", "elastic"])
def test_hand_scenes_with_noise_stay_right(name, model):
    """Each hand scene perceived +-1 mm and +-0.3 deg (three draws) keeps its hand-derived SUPP (tests/test_supp.py EXPECTED)."""
    clean = load_scene(EXAMPLES / f"{name}.yaml")
    for seed in range(3):
        noisy = perceived(clean, 0.001, 0.3, seed)
        assert noisy.uncertain and not np.allclose(noisy.blocks[-1].p_WB, clean.blocks[-1].p_WB)
        a = analyze(noisy, model=model, jobs=1)
        assert set(a.supp.supp) == EXPECTED[name], (name, model, seed)


def test_perceived_moves_within_the_bounds_and_records_them():
    clean = load_scene(EXAMPLES / "stack.yaml")
    noisy = perceived(clean, 0.003, 0.7, 5)
    for b, c in zip(noisy.blocks, clean.blocks, strict=True):
        assert np.abs(b.p_WB - c.p_WB).max() <= 0.003
        turn = np.degrees(np.arccos(np.clip((np.trace(b.R_WB @ c.R_WB.T) - 1) / 2, -1, 1)))
        assert turn <= 0.7 + 1e-9
    # standard deviations of uniform draws on [-a, a]: a / sqrt(3)
    assert noisy.uncertainty == Uncertainty(0.003 / np.sqrt(3), 0.7 / np.sqrt(3))
    # 2 a + 2 h d with h the largest half edge (0.25 m, block 0): 6 mm + 0.5 m * 0.01222 rad = 12.1 mm -> 13 mm
    assert noise_tolerance(clean, 0.003, 0.7) == pytest.approx(0.013)
    assert noisy.tolerances.distance == pytest.approx(0.013)


def test_rotation_is_rodrigues():
    R = rotation(np.array([0.0, 0.0, np.pi / 2]))  # a quarter turn about z takes x to y
    assert np.allclose(R @ [1, 0, 0], [0, 1, 0])
    assert np.allclose(rotation(np.zeros(3)), np.eye(3))


def test_pile_load_carries_the_weights_down_the_stack():
    """Stack of 0 (0.06 m3), 1 (0.048 m3), 2 (0.0225 m3) at one density: 0 carries 1 and 2, 1 carries 2."""
    sc = load_scene(EXAMPLES / "stack.yaml")
    cs = contact_network(sc)
    load = pile_load(sc, cs, sc.mu_max)
    assert load.unbalanced == ()
    total = {(c.a, c.b): f.sum(axis=0) for c, f in zip(cs, load.forces, strict=True)}  # on b, normal from a into b
    assert np.allclose(total[("1", "2")], [0, 0, 0.0225 * GRAVITY], atol=1e-6)
    assert np.allclose(total[("0", "1")], [0, 0, (0.048 + 0.0225) * GRAVITY], atol=1e-6)
    assert np.allclose(total[("0", "ground")], [0, 0, -(0.06 + 0.048 + 0.0225) * GRAVITY], atol=1e-6)  # ground is b: pushed down


def test_preload_mode_reads_the_scene():
    sc = load_scene(EXAMPLES / "stack.yaml")
    assert preload_mode(sc) == "none"
    assert preload_mode(replace(sc, compliance=3e-6)) == "overlap"
    assert preload_mode(replace(sc, compliance=3e-6, uncertainty=Uncertainty(0.001, 0.3))) == "equilibrium"
    assert preload_mode(replace(sc, compliance=3e-6, uncertainty=Uncertainty(0.0, 0.0))) == "overlap"  # zero: exact
    assert analyze(replace(sc, uncertainty=Uncertainty(0.001, 0.3)), model="elastic", jobs=1).preload == "equilibrium"


def uncertain(name, position=0.001, angle=0.3):
    return replace(load_scene(EXAMPLES / f"{name}.yaml"), uncertainty=Uncertainty(position, angle), tolerances=replace_tol(name))


def replace_tol(name):
    from relscene.relations.tolerances import Tolerances

    return Tolerances(distance=0.006)


def test_p_supp_is_one_and_zero_where_geometry_leaves_no_doubt():
    """A box resting on one box falls without it (p = 1); a box on the ground or on a box does not need the box above (p = 0)."""
    a = analyze(uncertain("stack"), model="cone", jobs=1, samples=8, sample_seed=3)
    p = {(z, x): v for z, x, v in a.supp_probability}
    assert p == {("0", "1"): 1.0, ("1", "0"): 0.0, ("1", "2"): 1.0, ("2", "1"): 0.0}
    assert set(a.supp.supp) == {("0", "1"), ("1", "2")}
    # bridge: the plank stands on both legs; either alone does not hold its centre (0.35 m off each leg's middle): p = 1
    b = analyze(uncertain("bridge"), model="cone", jobs=1, samples=8)
    assert {(z, x): v for z, x, v in b.supp_probability} == {("L", "P"): 1.0, ("P", "L"): 0.0, ("P", "R"): 0.0, ("R", "P"): 1.0}


def test_a_sample_that_cannot_balance_the_target_says_nothing_of_its_supports():
    """The bridge at +-3 mm / 0.5 deg (32 samples): in some samples the plank P touches one leg only, the other
    beyond the tolerance, and has no equilibrium at all, even in the cone model. Such a sample cannot say whether a
    leg holds P, so it is left out of P's pairs. Every other sample has P on both legs, whose centre is 0.35 m off
    each leg's middle, so no single leg holds it: P(SUPP(L, P)) = P(SUPP(R, P)) = 1. Before, the samples without
    an equilibrium counted as "no support", which put p below 1 (toward removal)."""
    from relscene.relations.cpsn import contact_network as network
    from relscene.report import summary

    sc = uncertain("bridge", 0.003, 0.5)
    one_leg = 0  # samples in which P touches a single leg: the ones that cannot balance it
    on_edge = 0  # legs that stand on one edge of their base (turned beyond the tolerance): nothing balances them either
    for k in range(32):
        s, _, _ = draw_sample(sc, k, 0)
        contacts = network(s)
        legs = {c.a if c.b == "P" else c.b for c in contacts if "P" in (c.a, c.b)}
        one_leg += len(legs) == 1
        on_edge += sum(c.type.value != "face-on-face" for c in contacts if "ground" in (c.a, c.b))
    assert one_leg == 4  # docs/perception.md: 4 of the 32 samples (the old count gave 28 / 32 = 0.875)
    a = analyze(sc, model="cone", jobs=1, samples=32)
    p = {(z, x): v for z, x, v in a.supp_probability}
    assert p[("L", "P")] == 1.0 and p[("R", "P")] == 1.0
    # both of P's pairs in each one-leg sample, and the pair (P, leg) of each leg on an edge
    assert (on_edge, a.sampling["undecided"]) == (2, 2 * one_leg + on_edge)
    line = next(x for x in summary(a).splitlines() if x.startswith("P(SUPP)"))  # the text says so too
    assert line.endswith("; 10 (sample, pair) questions undecided, left out of p")


def test_p_supp_shares_are_over_the_samples_that_decide_the_pair():
    """Hand counts over 4 samples. (Z, X): SUPP in samples 0 and 1, X without equilibrium in 2, Z not touching X
    in 3 (no support there): 2 of 3. (W, X): no SUPP in 0, open in 1, X unbalanced in 2, absent in 3: 0 of 2.
    (Z, Y): never decided, so the observed scene's verdict (SUPP): 1."""
    from relscene.sampling import supp_probability
    from relscene.solvers.supp import Decision, SuppResult

    verdicts = (("W", "X", False), ("Z", "X", True), ("Z", "Y", True))
    decisions = tuple(Decision(z, x, supp, "cone", "certificate", "") for z, x, supp in verdicts)
    observed = SuppResult((("Z", "X"), ("Z", "Y")), (), decisions, 0)
    outcomes = [
        ((("W", "X"), ("Z", "X")), (("Z", "X"),), 0, ((("Z", "Y"),), ())),
        ((("Z", "X"),), (("Z", "X"),), 1, ((("W", "X"), ("Z", "Y")), ())),
        ((), (), 0, ((("W", "X"), ("Z", "X"), ("Z", "Y")), ("X", "Y"))),
        ((), (), 2, ((("Z", "Y"),), ())),
    ]
    prob, cost = supp_probability(observed, outcomes, 4)
    assert prob == (("W", "X", 0.0), ("Z", "X", 2 / 3), ("Z", "Y", 1.0))
    assert cost == {"samples": 4, "redraws": 3, "undecided": 2 + 1 + 4}  # W-X: 1, 2; Z-X: 2; Z-Y: 0, 1, 2, 3


def test_sampling_is_deterministic_per_seed():
    sc = uncertain("counterweight", 0.002, 0.5)
    one, _ = sample_scenes(sc, 4, seed=7)
    two, _ = sample_scenes(sc, 4, seed=7)
    other, _ = sample_scenes(sc, 4, seed=8)
    pose = lambda scenes: np.array([np.r_[b.p_WB, b.R_WB.ravel()] for s in scenes for b in s.blocks])  # noqa: E731
    assert np.array_equal(pose(one), pose(two))
    assert not np.allclose(pose(one), pose(other))
    assert not np.allclose(pose(one)[:3], pose(one)[9:12])  # samples differ from one another
    a = analyze(sc, model="cone", jobs=1, samples=6, sample_seed=1)
    b = analyze(sc, model="cone", jobs=1, samples=6, sample_seed=1)
    assert a.supp_probability == b.supp_probability


def test_samples_are_redrawn_not_errors_when_they_interpenetrate():
    """Standard deviations close to the tolerance: some draws interpenetrate beyond it and are drawn again."""
    sc = replace(uncertain("stack", 0.004, 0.5), tolerances=replace(uncertain("stack").tolerances, distance=0.004))
    scenes, redraws = sample_scenes(sc, 16, seed=0)
    assert redraws > 0 and len(scenes) == 16
    for s in scenes:
        contact_network(s)  # every sample is a static configuration within the tolerance


def test_json_and_relations_carry_p_supp(tmp_path, capsys):
    path = tmp_path / "stack.yaml"
    text = (
        (EXAMPLES / "stack.yaml")
        .read_text()
        .replace("mu_max: 0.5", "mu_max: 0.5\ntolerance: 0.006\nuncertainty: {position: 0.001, angle_deg: 0.3}")
    )
    path.write_text(text)
    args = ["analyze", str(path), "--json", "--model", "cone", "--jobs", "1", "--samples", "4"]
    assert main(args) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["supp_probability"] == [
        {"supporter": "0", "target": "1", "p": 1.0},
        {"supporter": "1", "target": "0", "p": 0.0},
        {"supporter": "1", "target": "2", "p": 1.0},
        {"supporter": "2", "target": "1", "p": 0.0},
    ]
    assert doc["supp"] == [["0", "1"], ["1", "2"]] and doc["samples"] == 4
    assert main(["export", str(path), "-o", str(tmp_path / "out"), "--model", "cone", "--jobs", "1", "--samples", "4"]) == 0
    rel = json.loads((tmp_path / "out" / "relations.json").read_text())
    assert rel["supp_probability"] == doc["supp_probability"]
    again = tmp_path / "again"
    assert main(["export", str(path), "-o", str(again), "--model", "cone", "--jobs", "1", "--samples", "4"]) == 0
    assert (again / "relations.json").read_bytes() == (tmp_path / "out" / "relations.json").read_bytes()


@pytest.mark.parametrize("option", [["--supp-threshold", "0"], ["--supp-threshold", "1.5"], ["--preload", "guess"]])
def test_bad_sampling_options_exit_2(option, capsys):
    with pytest.raises(SystemExit) as info:
        main(["analyze", str(EXAMPLES / "stack.yaml"), *option])
    assert info.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("relscene analyze: error: argument")


def test_generate_noise_keeps_the_clean_pile_and_validate_judges_in_it(tmp_path, capsys):
    out = tmp_path / "p.yaml"
    assert main(["generate", "--kind", "pile", "--blocks", "4", "--seed", "2", "--noise", "0.001", "0.3", "-o", str(out)]) == 0
    noisy, clean = load_scene(out), load_scene(tmp_path / "p.clean.yaml")
    assert noisy.uncertain and not clean.uncertain and clean.tolerances.distance == 0.004
    assert noisy.tolerances.distance == noise_tolerance(clean, 0.001, 0.3)
    moved = [np.abs(a.p_WB - b.p_WB).max() for a, b in zip(noisy.blocks, clean.blocks, strict=True) if not a.static]
    assert 0 < max(moved) <= 0.001
    assert (out.stat().st_mode & 0o777) == 0o644 or (out.stat().st_mode & 0o022) == 0  # the umask's modes
    said = capsys.readouterr().out
    # the user is told where the clean pile went and what the uncertainty is: 0.001 / sqrt 3 = 0.000577 m, 0.3 / sqrt 3 = 0.173 deg
    assert "uncertainty 0.000577 m, 0.173 deg" in said and said.rstrip().endswith(f"the clean pile: {tmp_path / 'p.clean.yaml'}")
    assert main(["validate", str(out), "--truth", str(tmp_path / "p.clean.yaml"), "--json", "--model", "cone", "--samples", "0"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["truth"] == clean.name and doc["scene"] == noisy.name


def test_generate_noise_needs_a_pile_and_an_output(capsys):
    assert main(["generate", "--kind", "wall", "--blocks", "3", "--noise", "0.001", "0.3"]) == 2
    assert capsys.readouterr().err.strip() == "relscene: --noise: needs --kind pile and -o (the clean pile is written beside the output)"


@pytest.mark.parametrize(
    "noise, said",
    [
        # millimetres given as metres: 3 m per axis is beyond any camera (POS_M / sqrt 3 would be the file's sd, 1.7 m)
        (("3", "0.7"), "expected POS_M up to 0.025 m and ANGLE_DEG up to 17.32 deg"),
        # 70 deg: its sd 70 / sqrt 3 = 40 deg is beyond the loader's 10 deg, so 10 sqrt 3 = 17.32 deg at most
        (("0.003", "70"), "expected POS_M up to 0.025 m and ANGLE_DEG up to 17.32 deg"),
        # found after the pile is simulated: 2 x 0.025 m = 0.05 m already, and any turn of a box with a half edge adds
        # to it, so the tolerance the perceived file would need is above the 0.05 m a scene may have
        (("0.025", "0.5"), "above the 0.05 m a scene may have"),
    ],
)
def test_generate_noise_a_file_could_not_carry_is_refused_and_writes_nothing(tmp_path, capsys, noise, said):
    """Until then, --noise 3 0.7 wrote p.clean.yaml and then failed (exit 2) on redraws, and --noise 0.02 2 wrote a
    perceived file with tolerance 0.054, which every command then refused."""
    out = tmp_path / "p.yaml"
    with pytest.raises(SystemExit) as info:
        main(["generate", "--kind", "pile", "--blocks", "4", "--seed", "2", "--noise", *noise, "-o", str(out)])
    assert info.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "argument --noise:" in err[0] and said in err[0]
    assert list(tmp_path.iterdir()) == []


def test_validate_json_names_the_pose_samples_its_relations_came_from(tmp_path, capsys):
    """validate judges P(SUPP)'s pairs (p >= --supp-threshold) for a scene with uncertainty, and its settings now say
    so, as analyze's do; they did not, so runs with --supp-threshold 0.25 and 1 gave documents with the same settings.
    A 0.3 m carton centred on a 0.4 m one: 5 cm from every edge, far beyond 1 mm and 0.3 deg, so B supports A in every
    sample (p = 1) and in physics, and A does not support B."""
    scene = tmp_path / "s.yaml"
    scene.write_text(
        "tolerance: 0.005\nuncertainty: {position: 0.001, angle_deg: 0.3}\nblocks:\n"
        "  - {id: B, size: [0.4, 0.4, 0.3], position: [0, 0, 0.15]}\n  - {id: A, size: [0.3, 0.3, 0.2], position: [0, 0, 0.4]}\n"
    )
    options = ["--json", "--model", "paper", "--samples", "8", "--sample-seed", "3", "--supp-threshold", "0.5"]
    assert main(["validate", str(scene), *options]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert (doc["settings"]["samples"], doc["settings"]["sample_seed"], doc["settings"]["supp_threshold"]) == (8, 3, 0.5)
    assert doc["physics_supp"] == [["B", "A"]] and doc["models"]["paper"]["tp"] == 1 and doc["models"]["paper"]["fp"] == 0
    assert main(["validate", str(EXAMPLES / "stack.yaml"), "--json", "--model", "paper"]) == 0  # exact poses: nothing sampled
    assert not {"samples", "sample_seed", "supp_threshold"} & set(json.loads(capsys.readouterr().out)["settings"])


def test_validate_truth_must_have_the_same_blocks(tmp_path, capsys):
    assert main(["validate", str(EXAMPLES / "stack.yaml"), "--truth", str(EXAMPLES / "bridge.yaml")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "bridge.yaml: blocks: the truth's blocks are not the scene's" in err[0]


@pytest.mark.slow
def test_perception_study_counts_every_pair_of_the_clean_truth(tmp_path):
    """One 6-block pile: each (level, model) row's TP + FN is physics' SUPP count and TP + FP the model's, over the clean pairs."""
    from relscene.study import ensure_truth, perception, pile_path

    rows, totals = perception(str(tmp_path), [0], models=("cone", "elastic"), samples=2, thresholds=(0.5,))
    truth = ensure_truth(pile_path(str(tmp_path), 6, 0))
    assert (tmp_path / "pile-006-0000.truth.json").exists()
    assert {(r["level"], r["model"]) for r in rows} == {
        (lv, m) for lv in ("clean", "1mm-0.3deg", "3mm-0.7deg") for m in ("cone", "elastic")
    } | {("1mm-0.3deg", "psupp-elastic-0.5"), ("3mm-0.7deg", "psupp-elastic-0.5")}
    for r in rows:
        assert r["tp"] + r["fn"] == len(truth["supp"])
    assert next(r for r in rows if r["level"] == "clean" and r["model"] == "elastic")["preload"] == "overlap"
    assert next(r for r in rows if r["level"] == "3mm-0.7deg" and r["model"] == "elastic")["preload"] == "equilibrium"
    assert totals[("clean", "cone")]["piles"] == 1


def test_uncertainty_too_large_for_the_tolerance_says_to_raise_the_tolerance(tmp_path, capsys):
    """A 0.4 m box between two static walls, touching both, with 5 cm of position noise and the default 2 mm
    tolerance: a draw is valid only if it moves the box by under 2 mm along x (and keeps it on the ground), about 3 % of
    draws per axis, so 200 redraws find none. The scene as given is static: the error says what to change."""
    path = tmp_path / "squeezed.yaml"
    path.write_text(
        "uncertainty: {position: 0.05}\n"
        "blocks:\n"
        "  - {id: L, size: [0.2, 1.0, 1.0], position: [-0.3, 0, 0.5], static: true}\n"
        "  - {id: R, size: [0.2, 1.0, 1.0], position: [0.3, 0, 0.5], static: true}\n"
        "  - {id: A, size: [0.4, 0.4, 0.4], position: [0, 0, 0.2]}\n"
    )
    assert main(["analyze", str(path), "--samples", "0"]) == 0  # the scene itself stands
    capsys.readouterr()
    assert main(["analyze", str(path)]) == 2
    out, err = capsys.readouterr()
    assert out == "" and len(err.strip().splitlines()) == 1
    assert "no perturbed poses within the tolerance after 200 redraws" in err
    assert "no tolerance relscene takes (at most 0.05 m) suits it: lower `uncertainty`" in err  # the rule asks for 0.1 m
    assert "not a static configuration" not in err


def test_the_redraw_error_names_the_tolerance_the_rule_asks_for():
    """README's rule, 2 x position + 2 x largest half edge x angle (rad), in whole millimetres: the stack's block 0 has
    the largest half edge (0.25 m); with 2 mm and 0.5 deg, 0.004 + 2 x 0.25 x 0.008727 = 0.00836 m -> 9 mm; a block's
    own uncertainty counts where larger (5 mm on block 0: 0.010 + 0.00436 -> 15 mm)."""
    from relscene.relations.noise import _tolerance_hint, sampled_tolerance

    sc = uncertain("stack", 0.002, 0.5)
    assert sampled_tolerance(sc) == 0.009
    assert _tolerance_hint(replace(sc, tolerances=replace(sc.tolerances, distance=0.002))).startswith(
        "raise `tolerance` to 0.009 m or more"
    )
    one = replace(sc, blocks=(replace(sc.blocks[0], uncertainty=Uncertainty(0.005, 0.5)), *sc.blocks[1:]))
    assert sampled_tolerance(one) == 0.015


def _resting_on_one(scene) -> dict[str, str]:
    """target -> its one carton below, for cartons whose bottom face rests on exactly one carton (from box extents alone:
    the carton's bottom at another's top, their footprints overlapping by more than a millimetre each way)."""
    movable = [b for b in scene.blocks if not b.static]
    lo = {b.id: b.p_WB - b.half for b in movable}
    hi = {b.id: b.p_WB + b.half for b in movable}
    out = {}
    for x in movable:
        if lo[x.id][2] < 1e-6:
            continue  # on the floor
        under = [
            z.id
            for z in movable
            if z.id != x.id
            and abs(hi[z.id][2] - lo[x.id][2]) < 1e-6
            and all(min(hi[z.id][i], hi[x.id][i]) - max(lo[z.id][i], lo[x.id][i]) > 1e-3 for i in (0, 1))
        ]
        if len(under) == 1:
            out[x.id] = under[0]
    return out


def test_p_supp_of_a_carton_on_one_carton_is_one_under_camera_noise():
    """An 80-carton container (stable by construction, axis-aligned) seen with 0.5 mm / 0.1 deg uncertainty: a carton
    whose bottom rests on one carton Z has nothing else to push it up, since its side planes stay within 1 deg of
    vertical in every sample and pushes across them are horizontal (case (c)). So P(SUPP(Z, X)) = 1 for all 26 of
    them. Along the samples' tilted side normals, two of them had p = 0.875 (8 samples): a V of side faces leaning
    by hundredths of a degree wedged them up."""
    from relscene.container import CartonSizes, container_scene

    sc = container_scene(80, 0, sizes=CartonSizes())
    sc = replace(sc, uncertainty=Uncertainty(0.0005, 0.1), tolerances=replace(sc.tolerances, distance=0.005))
    single = _resting_on_one(sc)
    assert len(single) == 26
    a = analyze(sc, model="paper", jobs=1, samples=8)
    p = {(z, x): q for z, x, q in a.supp_probability}
    assert {x: p.get((z, x)) for x, z in single.items()} == {x: 1.0 for x in single}


def test_p_supp_is_the_same_from_worker_processes():
    """Samples decided in two worker processes (each drawing its samples from their seeds) give the same P(SUPP),
    redraws and supp as one process: the counts are sums over samples, whoever decided them."""
    sc = uncertain("counterweight", 0.002, 0.5)
    one = analyze(sc, model="paper", jobs=1, samples=6, sample_seed=3)
    two = analyze(sc, model="paper", jobs=2, samples=6, sample_seed=3)
    assert one.supp_probability and one.supp_probability == two.supp_probability
    assert one.sampling == two.sampling and one.supp.supp == two.supp.supp


def _analyse_in_daemon(queue):
    sc = uncertain("counterweight", 0.002, 0.5)
    try:
        a = analyze(sc, model="paper", samples=4, sample_seed=3)  # jobs left to the default
        queue.put(a.supp_probability)
    except BaseException as exc:  # noqa: BLE001 - the test reports whatever went wrong in the child
        queue.put(f"{type(exc).__name__}: {exc}")


def test_pose_samples_in_a_daemonic_worker_run_in_that_worker():
    """A Dask or multiprocessing worker is a daemonic process, which may not start processes: there the samples'
    default (all cores) is one process, and the answer is the one of a single process (before, the pool refused to
    start: 'daemonic processes are not allowed to have children')."""
    import multiprocessing

    queue = multiprocessing.get_context("fork").Queue()
    child = multiprocessing.get_context("fork").Process(target=_analyse_in_daemon, args=(queue,), daemon=True)
    child.start()
    got = queue.get(timeout=120)
    child.join(timeout=30)
    sc = uncertain("counterweight", 0.002, 0.5)
    assert got == analyze(sc, model="paper", jobs=1, samples=4, sample_seed=3).supp_probability


def test_the_text_says_which_p_its_supp_line_holds_and_the_settings_carry_the_sampling(tmp_path, capsys):
    """Sampled, the text's SUPP line lists the pairs the plans take (p >= --supp-threshold: the JSON's supp_planned) and
    says so, where the JSON's supp is p >= 0.5; analyze's and plan's JSON settings name the samples, their seed and the
    threshold (a plan's document did not say it was made from P(SUPP))."""
    path = tmp_path / "stack.yaml"
    text = (EXAMPLES / "stack.yaml").read_text()
    path.write_text(text.replace("mu_max: 0.5", "mu_max: 0.5\ntolerance: 0.006\nuncertainty: {position: 0.001, angle_deg: 0.3}"))
    flags = ["--model", "cone", "--jobs", "1", "--samples", "4", "--sample-seed", "2", "--supp-threshold", "0.9"]
    assert main(["analyze", str(path), *flags]) == 0
    line = next(x for x in capsys.readouterr().out.splitlines() if x.startswith("SUPP"))
    assert "p >= 0.9 of P(SUPP), as the plans take them" in line and line.endswith(": 0->1, 1->2")
    assert main(["analyze", str(path), "--json", *flags]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["supp_planned"] == [["0", "1"], ["1", "2"]]
    want = {"samples": 4, "sample_seed": 2, "supp_threshold": 0.9}
    assert {k: doc["settings"][k] for k in want} == want
    assert main(["plan", str(path), "--json", *flags]) == 0
    plan = json.loads(capsys.readouterr().out)
    assert {k: plan["settings"][k] for k in want} == want
    assert main(["analyze", str(path), "--json", "--samples", "0"]) == 0
    assert "samples" not in json.loads(capsys.readouterr().out)["settings"]  # not sampled: nothing said

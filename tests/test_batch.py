"""Batches: a broken file in the middle, duplicate names, and a killed run resumed."""

import csv
import json
import os
import shutil
import signal
import subprocess
import sys
import time

from conftest import EXAMPLES, ROOT

from relscene.cli import main
from relscene.relations.loader import dump_scene
from relscene.wall import wall_scene


def rows(out):
    with open(out / "summary.csv", newline="") as f:
        return {r["scene"]: r for r in csv.DictReader(f)}


def test_batch_with_a_broken_file_in_the_middle(tmp_path, capsys):
    scenes = tmp_path / "scenes"
    scenes.mkdir()
    shutil.copy(EXAMPLES / "stack.yaml", scenes / "a-stack.yaml")
    (scenes / "b-broken.yaml").write_text("blocks:\n  - {id: A, size: [1, 1], position: [0, 0, 0.5]}\n")
    shutil.copy(EXAMPLES / "counterweight.yaml", scenes / "c-counterweight.yaml")
    out = tmp_path / "out"
    code = main(["batch", str(scenes), "-o", str(out), "--jobs", "2"])
    said = capsys.readouterr()
    err = said.err.splitlines()
    assert code == 2
    assert len(err) == 1 and "b-broken.yaml: blocks[0].size: expected 3 positive numbers" in err[0]
    assert said.out == f"wrote {out / 'summary.csv'} and the folders of 2 of 3 scenes (1 failed, see summary.csv) in {out}\n"
    r = rows(out)
    assert r["a-stack"]["status"] == "solved" and r["a-stack"]["plan_length"] == "3" and r["a-stack"]["supp"] == "2"
    assert r["b-broken"]["status"] == "bad-input" and "blocks[0].size" in r["b-broken"]["message"]
    assert r["c-counterweight"]["status"] == "no-safe-sequence" and r["c-counterweight"]["face-on-face"] == "3"
    assert sorted(os.listdir(out)) == ["a-stack", "c-counterweight", "summary.csv"]
    assert sorted(os.listdir(out / "a-stack")) == ["domain.pddl", "plan.json", "problem.pddl", "relations.json"]
    assert json.loads((out / "a-stack" / "plan.json").read_text())["plan"] == ["2", "1", "0"]


def test_batch_messages_name_scene_files_by_their_normalised_paths(tmp_path, capsys):
    (tmp_path / "scenes").mkdir()
    (tmp_path / "other").mkdir()
    (tmp_path / "scenes" / "neg.yaml").write_text("blocks:\n  - {id: A, size: [1, 1], position: [0, 0, 0.5]}\n")
    (tmp_path / "other" / "batch.yaml").write_text("scenes: [../scenes/neg.yaml]\n")
    assert main(["batch", str(tmp_path / "other" / "batch.yaml"), "-o", str(tmp_path / "out"), "--jobs", "1"]) == 2
    err = capsys.readouterr().err
    assert f"{tmp_path / 'scenes' / 'neg.yaml'}: blocks[0].size" in err and ".." not in err


def test_batch_file_with_globs_and_options(tmp_path):
    (tmp_path / "s").mkdir()
    for name in ("stack", "bridge"):
        shutil.copy(EXAMPLES / f"{name}.yaml", tmp_path / "s" / f"{name}.yaml")
    batch = tmp_path / "batch.yaml"
    batch.write_text("scenes: [s/*.yaml]\nmodel: cone\nmu_max: 0.4\nplanner: fast-downward\n")
    assert main(["batch", str(batch), "-o", str(tmp_path / "out"), "--jobs", "1"]) == 0
    doc = json.loads((tmp_path / "out" / "bridge" / "relations.json").read_text())
    assert doc["model"] == "cone" and doc["mu_max"] == 0.4 and set(rows(tmp_path / "out")) == {"bridge", "stack"}


def test_duplicate_stems_fail_before_anything_runs(tmp_path, capsys):
    for d in ("x", "y"):
        (tmp_path / d).mkdir()
        shutil.copy(EXAMPLES / "stack.yaml", tmp_path / d / "stack.yaml")
    batch = tmp_path / "batch.yaml"
    batch.write_text("scenes: [x/stack.yaml, y/stack.yaml]\n")
    out = tmp_path / "out"
    assert main(["batch", str(batch), "-o", str(out)]) == 2
    assert "two scenes share the output name 'stack'" in capsys.readouterr().err
    assert not out.exists()


def test_bad_batch_file_keys(tmp_path, capsys):
    batch = tmp_path / "batch.yaml"
    batch.write_text("scenes: [a.yaml]\nmodle: cone\n")
    assert main(["batch", str(batch), "-o", str(tmp_path / "out")]) == 2
    assert "batch.yaml: modle: unknown key (did you mean 'model'?)" in capsys.readouterr().err


def comparable(out):
    """Every output file, timings removed (they are the only part that may differ)."""
    files = {}
    for root, _, names in os.walk(out):
        for n in names:
            p = os.path.join(root, n)
            rel = os.path.relpath(p, out)
            text = open(p).read()
            if n == "plan.json":
                doc = json.loads(text)
                doc.pop("time_s")
                text = json.dumps(doc, sort_keys=True)
            if n == "summary.csv":
                text = "\n".join(",".join(line.split(",")[:11]) for line in text.splitlines())
            files[rel] = text
    return files


def test_killed_batch_resumes_to_the_same_outputs(tmp_path):
    scenes = tmp_path / "scenes"
    scenes.mkdir()
    for i in range(6):
        (scenes / f"wall{i}.yaml").write_text(dump_scene(wall_scene(25, i, jitter=0.0004)))
    cmd = [sys.executable, "-m", "relscene.cli", "batch", str(scenes), "--jobs", "1", "-o"]
    full = tmp_path / "full"
    subprocess.run(cmd + [str(full)], check=True, cwd=ROOT, capture_output=True)

    part = tmp_path / "part"
    proc = subprocess.Popen(cmd + [str(part)], cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    while not (part / "wall1" / "plan.json").exists() and time.time() < deadline:
        time.sleep(0.02)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    done_before = sorted(d for d in os.listdir(part) if (part / d / "plan.json").exists())
    assert 2 <= len(done_before) < 6 and not (part / "summary.csv").exists()
    stamp = (part / "wall0" / "plan.json").stat().st_mtime_ns

    subprocess.run(cmd + [str(part)], check=True, cwd=ROOT, capture_output=True)
    assert (part / "wall0" / "plan.json").stat().st_mtime_ns == stamp  # skipped, not redone
    assert comparable(part) == comparable(full)


def test_batch_encoding_option_and_a_planner_failure(tmp_path, monkeypatch, capsys):
    (tmp_path / "s").mkdir()
    shutil.copy(EXAMPLES / "two-on-one.yaml", tmp_path / "s" / "two-on-one.yaml")
    batch = tmp_path / "batch.yaml"
    batch.write_text("scenes: [s/*.yaml]\nencoding: lifted\n")
    assert main(["batch", str(batch), "-o", str(tmp_path / "out"), "--jobs", "1"]) == 0
    doc = json.loads((tmp_path / "out" / "two-on-one" / "plan.json").read_text())
    assert doc["batch"]["options"]["encoding"] == "lifted" and doc["validated"] and doc["plan"][-1] == "0"

    batch.write_text("scenes: [s/*.yaml]\nencoding: ground\n")
    assert main(["batch", str(batch), "-o", str(tmp_path / "bad")]) == 2
    assert "batch.yaml: encoding: expected one of grounded, lifted, got 'ground'" in capsys.readouterr().err

    import relscene.pddl.fastdownward
    import relscene.pddl.unloading
    from relscene.pddl.planners import PlannerOutcome

    monkeypatch.setattr(
        relscene.pddl.unloading, "solve", lambda problem, planner, optimal: PlannerOutcome("unsolvable", (), planner, False, (), 0.0)
    )
    monkeypatch.setattr(relscene.pddl.fastdownward, "solve_grounded", lambda task, names, planner: ("unsolvable", (), 0.0))
    batch.write_text("scenes: [s/*.yaml]\n")
    assert main(["batch", str(batch), "-o", str(tmp_path / "failed"), "--jobs", "1"]) == 1
    assert rows(tmp_path / "failed")["two-on-one"]["status"] == "planner-failed"


def one_scene_batch(tmp_path, example: str, stem: str, options: str):
    """A batch of one example scene with the options' YAML lines; its output folder, or None on exit 2."""
    (tmp_path / "s").mkdir(parents=True, exist_ok=True)
    shutil.copy(EXAMPLES / example, tmp_path / "s" / f"{stem}.yaml")
    batch = tmp_path / "batch.yaml"
    batch.write_text(f"scenes: [s/*.yaml]\n{options}")
    out = tmp_path / "out"
    code = main(["batch", str(batch), "-o", str(out), "--jobs", "1"])
    assert code in (0, 2) and (code == 0) == out.exists()
    return out / stem if code == 0 else None


def test_batch_support_sets_key(tmp_path, capsys):
    out = one_scene_batch(tmp_path, "plank-on-three.yaml", "plank", "support_sets: 2\nmodel: cone\n")
    assert json.loads((out / "relations.json").read_text())["supp_sets"][0] == {"supporters": ["L", "M"], "target": "P"}
    problem = (out / "problem.pddl").read_text()  # P lies in the legs' top corridors: the reach domain, with the sets
    assert "(:domain safe-unloading-reach)" in problem and "(member b-l s-1)" in problem and "(blocks-top b-p b-l)" in problem
    assert json.loads((out / "plan.json").read_text())["batch"]["options"]["support_sets"] == 2
    for bad in ("0", "two", "true"):
        assert one_scene_batch(tmp_path / bad, "plank-on-three.yaml", "plank", f"support_sets: {bad}\n") is None
        assert "batch.yaml: support_sets: expected a whole number >= 1" in capsys.readouterr().err


def test_batch_pile_check_key(tmp_path, capsys):
    out = one_scene_batch(tmp_path, "board-on-light-box.yaml", "board", "model: elastic\npile_check: true\n")
    plan = json.loads((out / "plan.json").read_text())
    assert plan["plan"] == ["X", "Z", "Y"] and plan["pile_check"]["refusals"] == 1
    assert plan["batch"]["options"]["pile_check"] is True
    for bad in ("1", "yes please", "[true]"):
        assert one_scene_batch(tmp_path / str(len(bad)), "board-on-light-box.yaml", "board", f"pile_check: {bad}\n") is None
        assert "batch.yaml: pile_check: expected true or false" in capsys.readouterr().err


def test_batch_physics_check_key(tmp_path, capsys):
    out = one_scene_batch(tmp_path, "board-on-light-box.yaml", "board", "model: elastic\nphysics_check: true\n")
    plan = json.loads((out / "plan.json").read_text())
    assert plan["plan"] == ["X", "Z", "Y"] and plan["physics_check"]["moved_by"] == {"Z": ["X", "Y"]} and "pile_check" not in plan
    assert plan["batch"]["options"]["physics_check"] is True and plan["batch"]["options"]["pile_check"] is False
    assert one_scene_batch(tmp_path / "bad", "board-on-light-box.yaml", "board", "physics_check: 1\n") is None
    assert "batch.yaml: physics_check: expected true or false, got 1" in capsys.readouterr().err


def test_batch_friction_margin_key(tmp_path, capsys):
    out = one_scene_batch(tmp_path, "chocked-on-ramp.yaml", "ramp", "friction_margin: 0.3\n")
    assert json.loads((out / "relations.json").read_text())["supp"] == [["Z", "X"]]
    assert json.loads((out / "plan.json").read_text())["batch"]["options"]["friction_margin"] == 0.3
    for bad in ("1", "-0.2", "some"):
        assert one_scene_batch(tmp_path / bad, "chocked-on-ramp.yaml", "ramp", f"friction_margin: {bad}\n") is None
        assert "batch.yaml: friction_margin: expected a number" in capsys.readouterr().err


def test_an_output_that_cannot_be_written_is_the_scenes_row_and_the_batch_goes_on(tmp_path, capsys):
    """A folder where a scene's plan.json would go: that scene gets a bad-output row and one stderr line, nothing of
    it is written (its other files are checked before the first is), the next scene still runs, summary.csv is
    written, exit 2; a second run, the folder removed, completes the scene."""
    scenes = tmp_path / "scenes"
    scenes.mkdir()
    shutil.copy(EXAMPLES / "stack.yaml", scenes / "a-stack.yaml")
    shutil.copy(EXAMPLES / "counterweight.yaml", scenes / "b-counterweight.yaml")
    out = tmp_path / "out"
    (out / "a-stack" / "plan.json").mkdir(parents=True)
    assert main(["batch", str(scenes), "-o", str(out), "--jobs", "1"]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith(f"relscene: {out / 'a-stack' / 'plan.json'}: -o: is a folder")
    r = rows(out)
    assert r["a-stack"]["status"] == "bad-output" and r["b-counterweight"]["status"] == "no-safe-sequence"
    assert sorted(os.listdir(out / "a-stack")) == ["plan.json"]  # the folder in the way, nothing else
    (out / "a-stack" / "plan.json").rmdir()
    assert main(["batch", str(scenes), "-o", str(out), "--jobs", "1"]) == 0
    assert rows(out)["a-stack"]["status"] == "solved"


CAMERA = "tolerance: 0.006\nuncertainty: {position: 0.002, angle_deg: 0.5}\n"  # +-2 mm, 0.5 deg; the tolerance raised


def camera_scene(folder, example: str):
    """An example scene as a camera sees it (its `uncertainty`, a raised tolerance, as tests/test_perception.py does)."""
    folder.mkdir(parents=True, exist_ok=True)
    text = (EXAMPLES / f"{example}.yaml").read_text()
    assert text.count("\nmu_max: 0.5\n") == 1
    path = folder / f"{example}.yaml"
    path.write_text(text.replace("\nmu_max: 0.5\n", f"\nmu_max: 0.5\n{CAMERA}"))
    return path


def cli_documents(scene, flags, capsys):
    """(relscene analyze --json, relscene plan --json) of a scene with flags, timings removed: what a batch must write."""
    capsys.readouterr()
    assert main(["analyze", str(scene), "--json", "--jobs", "1", *flags]) == 0
    relations = json.loads(capsys.readouterr().out)
    assert relations.pop("timing")
    assert main(["plan", str(scene), "--json", "--jobs", "1", *flags]) in (0, 3)
    plan = json.loads(capsys.readouterr().out)
    assert plan.pop("time_s")
    return relations, plan


def batch_documents(out):
    """(relations.json, plan.json) of a batch's scene folder, without what `analyze` and `plan` do not write: the PDDL
    names (export's), the timings and the batch's stamp."""
    relations = json.loads((out / "relations.json").read_text())
    plan = json.loads((out / "plan.json").read_text())
    assert relations.pop("pddl_names") and plan.pop("time_s") and plan.pop("batch")
    return relations, plan


# Every key away from its default, each changing the documents: the elastic model without its pre-load (relations.json
# "preload"), MINPACK (its decisions' details), 16 samples of seed 3 (P(SUPP) and redraws), and a threshold of 0.9,
# which drops both slabs' SUPP from the plan (their p is under 1), so it has an order where the unsampled scene has a
# support cycle.
# the plank's middle leg M holds it in 2 of these 16 samples (P rests on M and one outer leg only), p = 0.125
PLANK_KEYS = "model: elastic\npreload: none\nelastic_solver: minpack\nsamples: 16\nsample_seed: 3\nsupp_threshold: 0.1\n"
PLANK_FLAGS = ["--model", "elastic", "--preload", "none", "--elastic-solver", "minpack", "--samples", "16", "--sample-seed", "3"]
PLANK_FLAGS += ["--supp-threshold", "0.1"]


def test_a_camera_scene_s_batch_outputs_are_analyze_s_and_plan_s(tmp_path, capsys):
    scene = camera_scene(tmp_path / "s", "plank-on-three")
    (tmp_path / "batch.yaml").write_text(f"scenes: [s/*.yaml]\n{PLANK_KEYS}")
    assert main(["batch", str(tmp_path / "batch.yaml"), "-o", str(tmp_path / "out"), "--jobs", "1"]) == 0
    relations, plan = cli_documents(scene, PLANK_FLAGS, capsys)
    assert batch_documents(tmp_path / "out" / "plank-on-three") == (relations, plan)
    assert relations["samples"] == 16 and relations["supp_threshold"] == 0.1 and relations["preload"] == "none"
    # the options make relations of their own: a support only possible (p >= 0.1), which the observed scene lacks
    unsampled = cli_documents(scene, [*PLANK_FLAGS, "--samples", "0"], capsys)[0]
    assert (relations["supp_planned"], unsampled["supp"]) == ([["M", "P"]], [])
    times = json.loads((tmp_path / "out" / "plank-on-three" / "plan.json").read_text())["time_s"]
    analysis = ("contacts_s", "act_s", "supp_s", "sampling_s")  # the pose samples are the analysis's, not the plan's
    row = rows(tmp_path / "out")["plank-on-three"]
    assert float(row["analysis_s"]) == round(sum(times[k] for k in analysis), 6) and "sampling_s" in times
    assert float(row["plan_s"]) == round(sum(v for k, v in times.items() if k not in analysis), 6)


def test_a_batch_takes_the_cli_s_camera_defaults_and_keeps_earlier_stamps(tmp_path, capsys):
    """No camera keys: a camera scene's outputs are the CLI's with its defaults (32 samples, threshold 0.25, ...); the
    stamp of a scene without `uncertainty` is what it was before batches took these keys, so its outputs stay
    complete, while a camera scene written then (without P(SUPP)) is redone."""
    scene = camera_scene(tmp_path / "s", "stack")
    shutil.copy(EXAMPLES / "bridge.yaml", tmp_path / "s" / "bridge.yaml")
    (tmp_path / "batch.yaml").write_text("scenes: [s/*.yaml]\nmodel: cone\n")
    out = tmp_path / "out"
    assert main(["batch", str(tmp_path / "batch.yaml"), "-o", str(out), "--jobs", "1"]) == 0
    relations, plan = cli_documents(scene, ["--model", "cone"], capsys)
    assert batch_documents(out / "stack") == (relations, plan) and relations["samples"] == 32
    assert batch_documents(out / "bridge") == cli_documents(tmp_path / "s" / "bridge.yaml", ["--model", "cone"], capsys)

    before = ["profile", "model", "mu_max", "friction_margin", "support_sets", "pile_check", "physics_check", "planner"]
    before += ["encoding", "goal"]  # the stamp's options before the camera keys
    bridge = json.loads((out / "bridge" / "plan.json").read_text())["batch"]["options"]
    assert sorted(bridge) == sorted(before)
    from relscene.cli import build_parser

    args = build_parser().parse_args(["analyze", str(scene)])
    camera = {k: getattr(args, k) for k in ("preload", "samples", "sample_seed", "supp_threshold", "elastic_solver", "refine_poses")}
    stamped = json.loads((out / "stack" / "plan.json").read_text())
    assert stamped["batch"]["options"] == {**bridge, **camera}

    stamped["batch"]["options"] = bridge  # as the camera scene's plan.json was stamped before
    (out / "stack" / "plan.json").write_text(json.dumps(stamped))
    kept = (out / "bridge" / "plan.json").stat().st_mtime_ns
    assert main(["batch", str(tmp_path / "batch.yaml"), "-o", str(out), "--jobs", "1"]) == 0
    assert (out / "bridge" / "plan.json").stat().st_mtime_ns == kept
    assert json.loads((out / "stack" / "plan.json").read_text())["batch"]["options"] == {**bridge, **camera}  # redone


def test_outputs_of_another_relscene_version_are_made_again(tmp_path):
    """A site upgrades relscene and re-runs its batch: outputs the older release wrote (0.1.0's P(SUPP) counted
    undecided samples as no support) are redone, not resumed; the current release's are kept. The stamp names the
    version (the one `relscene --version` prints)."""
    from relscene import __version__

    out = one_scene_batch(tmp_path, "stack.yaml", "stack", "")
    stamped = json.loads((out / "plan.json").read_text())
    assert stamped["batch"]["relscene"] == __version__ != "0.1.0"
    kept = (out / "plan.json").stat().st_mtime_ns
    assert one_scene_batch(tmp_path, "stack.yaml", "stack", "") == out
    assert (out / "plan.json").stat().st_mtime_ns == kept  # the same release: resumed
    stamped["batch"]["relscene"] = "0.1.0"  # as the older release would have stamped it
    (out / "plan.json").write_text(json.dumps(stamped))
    assert one_scene_batch(tmp_path, "stack.yaml", "stack", "") == out
    assert json.loads((out / "plan.json").read_text())["batch"]["relscene"] == __version__  # made again


def test_camera_keys_re_run_a_scene_and_bad_values_are_refused(tmp_path, capsys):
    out = one_scene_batch(tmp_path, "stack.yaml", "stack", "")  # no uncertainty: a camera key is stamped where it is set
    done = (out / "plan.json").stat().st_mtime_ns
    assert one_scene_batch(tmp_path, "stack.yaml", "stack", "samples: 8\n") == out  # the same output folder, other options
    assert (out / "plan.json").stat().st_mtime_ns != done  # redone
    assert json.loads((out / "plan.json").read_text())["batch"]["options"]["samples"] == 8
    bad = {
        "samples": (("-1", "1.5", "true", "many"), "expected a whole number >= 0"),
        "sample_seed": (("0.5", "false", "[1]", "-1"), "expected a whole number >= 0"),
        "supp_threshold": (("0", "1.5", "-0.25", "half", "true"), "expected a number in (0, 1]"),
        "preload": (("guess", "1"), "expected one of auto, overlap, equilibrium, none"),
        "elastic_solver": (("scipy",), "expected one of batch, minpack"),
    }
    for key, (values, expected) in bad.items():
        for i, value in enumerate(values):
            capsys.readouterr()
            assert one_scene_batch(tmp_path / f"{key}{i}", "stack.yaml", "stack", f"{key}: {value}\n") is None
            err = capsys.readouterr().err.splitlines()
            assert len(err) == 1 and f"batch.yaml: {key}: {expected}, got " in err[0], (key, value, err)


def test_relations_check_as_a_batch_key(tmp_path, capsys):
    """`relations_check: true` plans as `plan --relations-check` does: on the prop and counterweight (tests/data, its
    orders derived in tests/test_relations_check.py) K, C, A, W, D where the plain plan is A, K, C, W, D; the stamp
    records it, so turning it on re-runs the scene; a non-boolean value is refused with one line."""
    (tmp_path / "s").mkdir()
    scene = tmp_path / "s" / "prop.yaml"
    shutil.copy(ROOT / "tests" / "data" / "prop-and-counterweight.yaml", scene)
    (tmp_path / "plain.yaml").write_text("scenes: [s/*.yaml]\n")
    assert main(["batch", str(tmp_path / "plain.yaml"), "-o", str(tmp_path / "out"), "--jobs", "1"]) == 0
    plain = json.loads((tmp_path / "out" / "prop" / "plan.json").read_text())
    (tmp_path / "checked.yaml").write_text("scenes: [s/*.yaml]\nrelations_check: true\n")
    assert main(["batch", str(tmp_path / "checked.yaml"), "-o", str(tmp_path / "out"), "--jobs", "1"]) == 0
    checked = json.loads((tmp_path / "out" / "prop" / "plan.json").read_text())
    assert (plain["plan"], checked["plan"]) == (["A", "K", "C", "W", "D"], ["K", "C", "A", "W", "D"])
    assert checked["settings"]["relations_check"] is True and checked["batch"]["options"]["relations_check"] is True
    assert "relations_check" not in plain["batch"]["options"]
    capsys.readouterr()
    assert main(["plan", str(scene), "--json", "--jobs", "1", "--relations-check"]) == 0
    cli = json.loads(capsys.readouterr().out)
    for doc in (checked, cli):
        doc.pop("time_s")
    checked.pop("batch")
    assert checked == cli
    (tmp_path / "bad.yaml").write_text("scenes: [s/*.yaml]\nrelations_check: yes please\n")
    capsys.readouterr()
    assert main(["batch", str(tmp_path / "bad.yaml"), "-o", str(tmp_path / "out2"), "--jobs", "1"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "relations_check: expected true or false" in err
    assert not (tmp_path / "out2").exists()

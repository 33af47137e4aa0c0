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
    err = capsys.readouterr().err.splitlines()
    assert code == 2
    assert len(err) == 1 and "b-broken.yaml: blocks[0].size: expected 3 positive numbers" in err[0]
    r = rows(out)
    assert r["a-stack"]["status"] == "solved" and r["a-stack"]["plan_length"] == "3" and r["a-stack"]["supp"] == "2"
    assert r["b-broken"]["status"] == "bad-input" and "blocks[0].size" in r["b-broken"]["message"]
    assert r["c-counterweight"]["status"] == "no-safe-sequence" and r["c-counterweight"]["face-on-face"] == "3"
    assert sorted(os.listdir(out)) == ["a-stack", "c-counterweight", "summary.csv"]
    assert sorted(os.listdir(out / "a-stack")) == ["domain.pddl", "plan.json", "problem.pddl", "relations.json"]
    assert json.loads((out / "a-stack" / "plan.json").read_text())["plan"] == ["2", "1", "0"]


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

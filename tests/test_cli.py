"""The command line: outputs, determinism, and bad input (exit 2, one line, nothing written)."""

import json
import os
import subprocess
import sys

import networkx as nx
import pytest
from conftest import EXAMPLES, ROOT

from relscene.cli import main


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_analyze_summary(capsys):
    code, out, err = run(capsys, "analyze", str(EXAMPLES / "counterweight.yaml"), "--jobs", "1")
    assert code == 0 and err == ""
    assert "contacts: 3 (3 face-on-face" in out
    assert "ACT (acting -> reacting): A->B, B->D, D->ground" in out
    assert "SUPP (supporter -> supported, paper model, mu_max 0.5): A->B, B->A, D->B" in out


def test_analyze_json_document(capsys):
    code, out, _ = run(capsys, "analyze", str(EXAMPLES / "counterweight.yaml"), "--json", "--model", "cone")
    doc = json.loads(out)
    assert code == 0 and doc["scene"] == "counterweight" and doc["model"] == "cone"
    assert doc["blocks"] == [
        {"id": "A", "static": False},
        {"id": "B", "static": False},
        {"id": "D", "static": False},
        {"id": "ground", "static": True},
    ]
    assert doc["act"] == [["A", "B"], ["B", "D"], ["D", "ground"]]
    assert doc["supp"] == [["A", "B"], ["B", "A"], ["D", "B"]]
    ab = doc["contacts"][0]
    assert ab["a"] == "A" and ab["b"] == "B" and ab["type"] == "face-on-face" and ab["normal"] == [0.0, 0.0, -1.0]
    assert sorted(map(tuple, ab["points"])) == [(-0.15, -0.2, 0.5), (-0.15, 0.2, 0.5), (0.15, -0.2, 0.5), (0.15, 0.2, 0.5)]
    assert ab["overlap"] == [0.0] * 4 and doc["compliance"] is None
    assert set(doc["timing"]) == {"contacts_s", "act_s", "supp_s"}
    # the cone model decides each pair itself, exactly (solvers.supp): by geometry or its certificate, none marginal
    assert {(d["decided_by"], d["model"], d["marginal"]) for d in doc["supp_detail"]} <= {
        ("certificate", "cone", False),
        ("geometry", "cone", False),
    }
    assert doc["marginal"] == []


def test_friction_margin_option(capsys):
    ramp = str(EXAMPLES / "chocked-on-ramp.yaml")
    code, out, _ = run(capsys, "analyze", ramp, "--json", "--friction-margin", "0.3", "--jobs", "1")
    doc = json.loads(out)
    assert code == 0 and doc["supp"] == [["Z", "X"]]
    assert doc["mu_max"] == 0.5 and doc["friction_margin"] == 0.3 and doc["mu_supp"] == 0.35
    code, out, _ = run(capsys, "analyze", ramp, "--json", "--jobs", "1")
    assert "friction_margin" not in json.loads(out)  # documents without a margin are unchanged
    code, out, _ = run(capsys, "analyze", ramp, "--friction-margin", "0.3", "--jobs", "1")
    assert "SUPP (supporter -> supported, paper model, mu_max 0.5, decided with 0.35 (friction margin 0.3)): Z->X" in out
    # extracting the chock: X lies in Z's only corridor (lifted straight up, Z's uphill face, 20 deg off vertical,
    # runs into X), so X goes first at the real friction too; with the margin, X also needs Z (SUPP above)
    assert json.loads(run(capsys, "plan", ramp, "--goal", "Z", "--json")[1])["steps"] == [
        {"remove": ["X"], "via": "top"},
        {"remove": ["Z"], "via": "top"},
    ]
    code, out, _ = run(capsys, "plan", ramp, "--goal", "Z", "--json", "--friction-margin", "0.3")
    assert code == 0 and json.loads(out)["plan"] == ["X", "Z"]
    for bad in ("1", "-0.1", "lots"):
        with pytest.raises(SystemExit) as info:
            main(["analyze", ramp, "--friction-margin", bad])
        out, err = capsys.readouterr()
        assert info.value.code == 2 and out == ""
        assert err.splitlines() == [
            f"relscene analyze: error: argument --friction-margin: expected a number in [0, 1), got '{bad}' (see relscene analyze --help)"
        ]


def _without_timing(text):
    doc = json.loads(text)
    doc.pop("timing")
    return doc


def test_json_is_byte_identical_between_runs_and_hash_seeds(tmp_path):
    outs = []
    for seed in ("0", "12345"):
        env = {**os.environ, "PYTHONHASHSEED": seed}
        out = subprocess.run(
            [sys.executable, "-m", "relscene.cli", "analyze", str(EXAMPLES / "two-on-one.yaml"), "--json"],
            capture_output=True,
            text=True,
            env=env,
            cwd=ROOT,
            check=True,
        ).stdout
        doc = _without_timing(out)
        outs.append(json.dumps(doc))
    assert outs[0] == outs[1]


def test_graph_formats(tmp_path, capsys):
    gml = tmp_path / "g.graphml"
    dot = tmp_path / "g.dot"
    assert run(capsys, "analyze", str(EXAMPLES / "stack.yaml"), "--format", "graphml", "-o", str(gml))[:2] == (0, f"wrote {gml}\n")
    assert run(capsys, "analyze", str(EXAMPLES / "stack.yaml"), "--format", "dot", "-o", str(dot))[:2] == (0, f"wrote {dot}\n")
    g = nx.read_graphml(gml)
    edges = {(u, v, d["relation"]) for u, v, d in g.edges(data=True)}
    assert ("1", "0", "act") in edges and ("0", "1", "supp") in edges and ("0", "ground", "act") in edges
    text = dot.read_text()
    assert '"0" -> "1" [style=dashed' in text and '"ground" [shape=box' in text


def test_generate_is_deterministic(tmp_path, capsys):
    a, b = tmp_path / "a.yaml", tmp_path / "b.yaml"
    for p in (a, b):
        assert run(capsys, "generate", "--kind", "wall", "--blocks", "25", "--seed", "4", "--jitter", "0.0004", "-o", str(p))[0] == 0
    assert a.read_bytes() == b.read_bytes()
    code, out, _ = run(capsys, "analyze", str(a))
    assert code == 0 and "scene wall-25-4: 25 movable blocks, 0 static, ground" in out


def test_bench_runs_small(capsys):
    code, out, _ = run(capsys, "bench", "contacts", "--sizes", "10", "--repeats", "1")
    assert code == 0 and out.splitlines()[0].split() == ["blocks", "contacts", "act", "seconds", "cpu_s"]


def test_bench_container_runs_small(capsys):
    code, out, _ = run(capsys, "bench", "container", "--sizes", "40", "20", "--min-seconds", "0")
    lines = out.splitlines()
    assert code == 0 and lines[0].split()[:6] == ["blocks", "contacts", "supp", "inconsistent", "programs", "geometry"]
    assert [line.split()[0] for line in lines[1:3]] == ["20", "40"]  # increasing sizes
    assert lines[-4].startswith("analyze_s(40) / analyze_s(20) = ")
    assert lines[-2].startswith("analyze_cpu_min_s(40) / analyze_cpu_min_s(20) = ")
    # the default 5 repeats are 5 rounds, each with as many 20-carton analyses as one 40-carton analysis lasts
    head, ratio = lines[-1].split(": analyze_cpu_min_s(40) / analyze_cpu_min_s(20) = ")
    assert head.startswith("interleaved, 5 rounds of ") and head.endswith(" x 20 and 1 x 40") and float(ratio) > 0
    assert int(head.removeprefix("interleaved, 5 rounds of ").split()[0]) >= 1
    code, out, _ = run(capsys, "bench", "container", "--sizes", "20", "--repeats", "3", "--min-seconds", "0")
    head, row = out.splitlines()[:2]
    cells = dict(zip(head.split(), row.split(), strict=True))
    assert code == 0 and float(cells["analyze_cpu_min_s"]) <= float(cells["analyze_cpu_s"])  # the least of 3 <= their median
    assert cells["runs"] == "3"


def test_bench_container_repeats_small_sizes_for_min_seconds(capsys):
    # a 20-carton analysis takes milliseconds of CPU, so 0.3 CPU seconds in all take more than the 2 repeats asked
    code, out, _ = run(capsys, "bench", "container", "--sizes", "20", "--repeats", "2", "--min-seconds", "0.3")
    head, row = out.splitlines()[:2]
    cells = dict(zip(head.split(), row.split(), strict=True))
    assert code == 0 and int(cells["runs"]) > 2
    assert int(cells["runs"]) * float(cells["analyze_cpu_s"]) >= 0.3 * 0.5  # runs x median: the runs did last about that long
    with pytest.raises(SystemExit) as info:
        main(["bench", "container", "--sizes", "20", "--min-seconds", "-1"])
    out, err = capsys.readouterr()
    assert info.value.code == 2 and out == "" and "--min-seconds" in err and len(err.strip().splitlines()) == 1


def test_bench_container_that_does_not_fit_exits_2(capsys):
    code, out, err = run(capsys, "bench", "container", "--sizes", "5000")
    assert code == 2 and out == "" and len(err.strip().splitlines()) == 1 and "do not fit" in err


BAD_FILES = {
    "typo.yaml": (
        "blocks:\n  - {id: A, size: [1, 1, 1], positon: [0, 0, 0.5]}\n",
        "blocks[0].positon: unknown key (did you mean 'position'?)",
    ),
    "penetrating.yaml": (
        "blocks:\n  - {id: A, size: [1, 1, 1], position: [0, 0, 0.5]}\n  - {id: B, size: [1, 1, 1], position: [0, 0, 1.4]}\n",
        "'A' and 'B' interpenetrate",
    ),
    "syntax.yaml": ("blocks: [\n", "invalid YAML"),
}


@pytest.mark.parametrize("name", sorted(BAD_FILES))
def test_bad_input_exits_2_with_one_line_and_writes_nothing(tmp_path, name):
    text, message = BAD_FILES[name]
    scene = tmp_path / name
    scene.write_text(text)
    out = tmp_path / "out.json"
    proc = subprocess.run(
        [sys.executable, "-m", "relscene.cli", "analyze", str(scene), "--json", "-o", str(out)],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert proc.returncode == 2
    assert proc.stdout == ""
    lines = proc.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"relscene: {scene}: ") and message in lines[0]
    assert not out.exists() and os.listdir(tmp_path) == [name]


def test_missing_file_via_cli(capsys, tmp_path):
    code, out, err = run(capsys, "analyze", str(tmp_path / "none.yaml"))
    assert code == 2 and out == "" and err.strip().endswith("none.yaml: no such file")


def test_console_script_is_installed():
    exe = os.path.join(os.path.dirname(sys.executable), "relscene")  # beside this interpreter, in its venv
    assert os.path.exists(exe), "the relscene console script is not installed"
    proc = subprocess.run([exe, "analyze", str(EXAMPLES / "bridge.yaml")], capture_output=True, text=True)
    assert proc.returncode == 0 and "L->P, R->P" in proc.stdout


def test_bench_supp_counts_support_sets(capsys):
    code, out, _ = run(capsys, "bench", "supp", "--sizes", "12", "--jobs", "1", "--support-sets", "2")
    rows = [line.split() for line in out.splitlines()]
    assert code == 0 and rows[0][:5] == ["blocks", "contacts", "model", "supp", "support_sets"]
    # a wall in running bond: a carton across two below it stands on either one, not on neither
    assert [r[2] for r in rows[1:]] == ["paper", "cone", "elastic"] and all(int(r[4]) > 0 for r in rows[1:])


def test_every_command_that_writes_a_file_says_so(tmp_path, capsys):
    """plan -o, validate -o and bench -o wrote their files silently where analyze, export, show and generate say 'wrote'."""
    stack = str(EXAMPLES / "stack.yaml")
    for argv, name in [
        (["plan", stack, "--json"], "plan.json"),
        (["validate", stack], "validate.txt"),
        (["bench", "contacts", "--sizes", "5", "--repeats", "1"], "bench.txt"),
    ]:
        out = tmp_path / name
        code, printed, err = run(capsys, *argv, "-o", str(out))
        assert code == 0 and printed == f"wrote {out}\n" and out.read_text(), argv
    code, printed, _ = run(capsys, "validate", str(EXAMPLES / "counterweight.yaml"))
    # A-B and B-D touch (the ground is static): 2 pairs, each asked both ways
    assert "counterweight: 4 (Z, X) questions between movable blocks in contact, physics SUPP: " in printed


def test_validate_counts_the_questions_left_when_a_target_falls_anyway(capsys):
    """It said '0 pairs of movable blocks in contact (1 (Z, X) questions)' where one pair touches."""
    # a 0.3 square yawed 45 deg on a 0.3 square base, its centroid 2 mm beyond the base's edge: it tips with the base
    # present, so (base, top) is left out and only (top, base) is asked
    code, printed, _ = run(capsys, "validate", str(ROOT / "tests" / "data" / "explore" / "14b-diamond-out.yaml"))
    assert code == 0
    assert "14b-diamond-out: 1 (Z, X) question between movable blocks in contact, physics SUPP: none\n" in printed
    assert "moving in physics even with every neighbour present (left out): top\n" in printed

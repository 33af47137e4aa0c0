"""Every bad input through the command line: exit 2, one stderr line naming the file and the key, nothing written.

Each case builds its files in a folder of its own, runs ``relscene`` (in-process
``main``, and a few through the installed console script) and checks:

* the exit code is 2 and standard output is empty;
* standard error is exactly one line, naming the file (or the output path) and
  the key (or the option) that is wrong;
* the case's folder holds afterwards exactly the files it held before.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys

import pytest
from conftest import EXAMPLES
from test_loader import BAD as LOADER_BAD

from relscene.cli import main

RAMP = str(EXAMPLES / "chocked-on-ramp.yaml")
NOISY = str(EXAMPLES.parent / "tests" / "data" / "noisy-pile-12-0.yaml")  # a scene with uncertainty
GOOD = "blocks:\n  - {id: A, size: [0.4, 0.4, 0.4], position: [0, 0, 0.2]}\n"


def _files(folder) -> list[str]:
    return sorted(os.path.relpath(os.path.join(d, f), folder) for d, _, fs in os.walk(folder) for f in fs + [""])


def run_main(capsys, argv):
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse refusals
        code = exc.code
    out, err = capsys.readouterr()
    return code, out, err


# -- the cases: name -> (files to create {name: text}, argv with {d} for the case's folder, what the line must hold)
# The line must hold every listed text; "{d}" stands for the case's folder.

OPTION_CASES = {
    "seed-negative": ({}, ["generate", "--blocks", "3", "--seed", "-1"], ["relscene generate: error: argument --seed", "'-1'"]),
    "jitter-negative": ({}, ["generate", "--blocks", "3", "--jitter", "-1"], ["argument --jitter", "'-1'"]),
    "jitter-nan": ({}, ["generate", "--blocks", "3", "--jitter", "nan"], ["argument --jitter", "'nan'"]),
    "jitter-inf": ({}, ["generate", "--blocks", "3", "--jitter", "inf"], ["argument --jitter", "'inf'"]),
    "jitter-too-large": (
        {},
        ["generate", "--blocks", "3", "--jitter", "0.01", "-o", "{d}/w.yaml"],
        ["argument --jitter", "0.0005", "0.01"],
    ),
    "jitter-for-a-pile": ({}, ["generate", "--kind", "pile", "--blocks", "3", "--jitter", "0.0001"], ["argument --jitter", "--kind pile"]),
    "size-for-a-wall": ({}, ["generate", "--blocks", "3", "--size", "0.1", "0.2"], ["argument --size", "--kind wall"]),
    "size-min-over-max": ({}, ["generate", "--kind", "pile", "--blocks", "3", "--size", "0.4", "0.1"], ["argument --size", "MIN <= MAX"]),
    "mass-min-over-max": ({}, ["generate", "--kind", "pile", "--blocks", "3", "--mass", "5", "1"], ["argument --mass", "MIN <= MAX"]),
    "friction-min-over-max": (
        {},
        ["generate", "--kind", "pile", "--blocks", "3", "--friction", "0.9", "0.5"],
        ["argument --friction", "MIN <= MAX"],
    ),
    "size-negative": ({}, ["generate", "--kind", "pile", "--blocks", "3", "--size", "-0.1", "0.2"], ["argument --size", "'-0.1'"]),
    "blocks-zero": ({}, ["generate", "--blocks", "0"], ["argument --blocks", "'0'"]),
    "blocks-missing": ({}, ["generate"], ["relscene generate: error:", "--blocks"]),
    "kind-unknown": ({}, ["generate", "--kind", "heap", "--blocks", "3"], ["argument --kind", "'heap'"]),
    "config-bad-key": (
        {"pile.yaml": "size: [0.1, 0.2]\nmas: [1, 2]\n"},
        ["generate", "--kind", "pile", "--blocks", "3", "--config", "{d}/pile.yaml"],
        ["{d}/pile.yaml", "mas: unknown key"],
    ),
    "config-min-over-max": (
        {"pile.yaml": "size: [0.3, 0.2]\n"},
        ["generate", "--kind", "pile", "--blocks", "3", "--config", "{d}/pile.yaml"],
        ["{d}/pile.yaml", "size: expected min <= max"],
    ),
    "goal-unknown-id": ({}, ["export", RAMP, "-o", "{d}/out", "--goal", "nope"], [RAMP, "--goal", "'nope'"]),
    "plan-goal-unknown-id": ({}, ["plan", RAMP, "--goal", "X", "nope"], [RAMP, "--goal", "'nope'"]),
    "mu-max-zero": ({}, ["analyze", RAMP, "--mu-max", "0"], ["relscene analyze: error: argument --mu-max", "'0'"]),
    "mu-max-negative": ({}, ["analyze", RAMP, "--mu-max", "-1"], ["argument --mu-max", "'-1'"]),
    "mu-max-nan": ({}, ["analyze", RAMP, "--mu-max", "nan"], ["argument --mu-max", "'nan'"]),
    "mu-max-text": ({}, ["plan", RAMP, "--mu-max", "lots"], ["relscene plan: error: argument --mu-max", "'lots'"]),
    "validate-mu-max": ({}, ["validate", RAMP, "--mu-max", "-0.5"], ["relscene validate: error: argument --mu-max", "'-0.5'"]),
    "jobs-zero": ({}, ["analyze", RAMP, "--jobs", "0"], ["argument --jobs", "'0'"]),
    "jobs-text": ({}, ["batch", "{d}", "-o", "{d}/out", "--jobs", "two"], ["relscene batch: error: argument --jobs", "'two'"]),
    "jobs-float": ({}, ["validate", RAMP, "--jobs", "1.5"], ["argument --jobs", "'1.5'"]),
    "support-sets-zero": ({}, ["analyze", RAMP, "--support-sets", "0"], ["argument --support-sets", "'0'"]),
    "support-sets-text": ({}, ["bench", "supp", "--support-sets", "x"], ["relscene bench: error: argument --support-sets", "'x'"]),
    "friction-margin-one": ({}, ["plan", RAMP, "--friction-margin", "1"], ["argument --friction-margin", "'1'"]),
    "model-unknown": ({}, ["analyze", RAMP, "--model", "physics"], ["argument --model", "'physics'"]),
    "format-unknown": ({}, ["analyze", RAMP, "--format", "xml"], ["argument --format", "'xml'"]),
    "json-with-dot": ({}, ["analyze", RAMP, "--json", "--format", "dot"], ["argument --json", "--format dot"]),
    "json-with-graphml": ({}, ["analyze", RAMP, "--json", "--format", "graphml"], ["argument --json", "--format graphml"]),
    "unknown-option": ({}, ["analyze", RAMP, "--frobnicate"], ["relscene analyze: error: unrecognized arguments: --frobnicate"]),
    "unknown-command": ({}, ["analyse", RAMP], ["relscene: error: argument command", "'analyse'"]),
    "planner-unknown": ({}, ["plan", RAMP, "--planner", "nope"], ["argument --planner", "'nope'"]),
    "plans-label-bad": ({}, ["bench", "agreement", "--plans", "paper-sets0"], ["argument --plans", "'paper-sets0'"]),
    "repeats-zero": ({}, ["bench", "contacts", "--repeats", "0"], ["argument --repeats", "'0'"]),
}

OUTPUT_CASES = {
    "analyze-o-folder": ({"sub/keep.txt": "x"}, ["analyze", RAMP, "-o", "{d}/sub"], ["{d}/sub: -o: is a folder"]),
    "analyze-o-missing-folder": ({}, ["analyze", RAMP, "-o", "{d}/nope/x.txt"], ["{d}/nope/x.txt: -o:", "'{d}/nope' does not exist"]),
    "analyze-o-unwritable": ({}, ["analyze", RAMP, "-o", "/proc/x.txt"], ["/proc/x.txt: -o: cannot create a file in '/proc'"]),
    "plan-o-folder": ({"sub/keep.txt": "x"}, ["plan", RAMP, "-o", "{d}/sub"], ["{d}/sub: -o: is a folder"]),
    "validate-o-missing-folder": ({}, ["validate", RAMP, "-o", "{d}/nope/v.txt"], ["{d}/nope/v.txt: -o:", "does not exist"]),
    "samples-negative": ({}, ["analyze", RAMP, "--samples", "-3"], ["argument --samples", "'-3'"]),
    "show-graph-with-plan": ({}, ["show", RAMP, "--graph", "--plan", "-o", "{d}/g.png"], ["{d}/g.png: --plan:", "not with --graph"]),
    "show-html-missing-folder": ({}, ["show", RAMP, "--html", "{d}/nope/p.html"], ["{d}/nope/p.html: --html:", "does not exist"]),
    "export-o-file": ({"afile": "x"}, ["export", RAMP, "-o", "{d}/afile"], ["{d}/afile: -o: is a file, expected a folder"]),
    "export-o-missing-parent": ({}, ["export", RAMP, "-o", "{d}/nope/out"], ["{d}/nope/out: -o:", "'{d}/nope' does not exist"]),
    "export-o-unwritable": ({}, ["export", RAMP, "-o", "/proc/out"], ["/proc/out: -o: cannot create a file in '/proc'"]),
    "generate-o-into-a-file": (
        {"afile": "x"},
        ["generate", "--blocks", "3", "-o", "{d}/afile/x.yaml"],
        ["{d}/afile/x.yaml: -o:", "is a file"],
    ),
    "generate-o-folder": ({"sub/keep.txt": "x"}, ["generate", "--blocks", "3", "-o", "{d}/sub"], ["{d}/sub: -o: is a folder"]),
    "show-o-not-a-picture": ({}, ["show", RAMP, "-o", "{d}/x.txt"], ["{d}/x.txt: -o: expected a .png, .svg or .pdf"]),
    "show-o-missing-folder": ({}, ["show", RAMP, "-o", "{d}/nope/x.png"], ["{d}/nope/x.png: -o:", "does not exist"]),
    "batch-o-file": ({"afile": "x", "s.yaml": GOOD}, ["batch", "{d}", "-o", "{d}/afile"], ["{d}/afile: -o: is a file"]),
    "batch-o-missing-parent": ({"s.yaml": GOOD}, ["batch", "{d}", "-o", "{d}/nope/out"], ["{d}/nope/out: -o:", "does not exist"]),
    "bench-o-missing-folder": (
        {},
        ["bench", "contacts", "--sizes", "3", "-o", "{d}/nope/b.txt"],
        ["{d}/nope/b.txt: -o:", "does not exist"],
    ),
    "bench-fig6-o-file": ({"afile": "x"}, ["bench", "fig6", "--quick", "-o", "{d}/afile"], ["{d}/afile: -o: is a file"]),
}

FILE_CASES = {
    "scene-missing": ({}, ["analyze", "{d}/none.yaml"], ["{d}/none.yaml: no such file"]),
    "scene-is-a-folder": ({"sub/keep.txt": "x"}, ["analyze", "{d}/sub"], ["{d}/sub: is a directory, expected a scene file"]),
    "scene-binary": ({"bin.yaml": b"\xff\xfe\x00blocks"}, ["analyze", "{d}/bin.yaml"], ["{d}/bin.yaml: not a UTF-8 text file"]),
    "batch-bad-key": (
        {"b.yaml": "scenes: [s.yaml]\nmodle: paper\n", "s.yaml": GOOD},
        ["batch", "{d}/b.yaml", "-o", "{d}/out"],
        ["{d}/b.yaml: modle: unknown key (did you mean 'model'?)"],
    ),
    "batch-no-match": ({"b.yaml": "scenes: [none*.yaml]\n"}, ["batch", "{d}/b.yaml", "-o", "{d}/out"], ["{d}/b.yaml: scenes[0]: no file"]),
    "batch-bad-support-sets": (
        {"b.yaml": "scenes: [s.yaml]\nsupport_sets: 0\n", "s.yaml": GOOD},
        ["batch", "{d}/b.yaml", "-o", "{d}/out"],
        ["{d}/b.yaml: support_sets: expected a whole number >= 1"],
    ),
}

# every message of the scene loader (tests/test_loader.py's table), through analyze with -o
LOADER_CASES = {
    f"loader-{i:02d}": (
        {"bad.yaml": text},
        ["analyze", "{d}/bad.yaml", "--json", "-o", "{d}/out.json"],
        ["{d}/bad.yaml: ", re.compile(message)],
    )
    for i, (text, message) in enumerate(LOADER_BAD)
}

CASES = {**OPTION_CASES, **OUTPUT_CASES, **FILE_CASES, **LOADER_CASES}


def _setup(tmp_path, files):
    for name, text in files.items():
        p = tmp_path / name
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_bytes(text if isinstance(text, bytes) else text.encode())


def _check(code, out, err, tmp_path, before, wanted):
    d = str(tmp_path)
    lines = err.splitlines()
    assert code == 2, (code, err)
    assert out == ""
    assert len(lines) == 1, err
    for w in wanted:
        if isinstance(w, re.Pattern):
            assert w.search(lines[0]), (w.pattern, lines[0])
        else:
            assert w.replace("{d}", d) in lines[0], (w, lines[0])
    assert "Traceback" not in err
    assert _files(tmp_path) == before  # nothing written, not even a folder


@pytest.mark.parametrize("name", sorted(CASES))
def test_bad_input_exit_2_one_line_nothing_written(name, tmp_path, capsys, monkeypatch):
    files, argv, wanted = CASES[name]
    _setup(tmp_path, files)
    monkeypatch.chdir(tmp_path)  # a stray relative output would land here, where the check sees it
    before = _files(tmp_path)
    code, out, err = run_main(capsys, [a.replace("{d}", str(tmp_path)) for a in argv])
    _check(code, out, err, tmp_path, before, wanted)


def test_argparse_errors_name_the_command_and_point_to_its_help(capsys):
    code, _, err = run_main(capsys, ["analyze", RAMP, "--jobs", "0"])
    assert code == 2
    assert err == "relscene analyze: error: argument --jobs: expected a positive integer, got '0' (see relscene analyze --help)\n"


def test_a_mistyped_option_gets_the_closest_one_named(capsys):
    code, _, err = run_main(capsys, ["analyze", RAMP, "--modle", "cone"])
    assert code == 2
    assert err == "relscene analyze: error: unrecognized arguments: --modle cone (did you mean --model?) (see relscene analyze --help)\n"
    code, _, err = run_main(capsys, ["plan", RAMP, "--suport-sets=2"])
    assert code == 2 and "(did you mean --support-sets?)" in err
    code, _, err = run_main(capsys, ["analyze", RAMP, "--zzzzzz"])
    assert code == 2 and "did you mean" not in err  # nothing close: no guess


def test_an_abbreviated_option_is_refused_with_the_option_it_is_close_to(capsys, tmp_path):
    # argparse's default takes --samp for --samples: a script's meaning would change once a --sample-x is added
    out = tmp_path / "out.json"
    code, _, err = run_main(capsys, ["analyze", RAMP, "--samp", "3", "-o", str(out)])
    assert code == 2 and not out.exists()
    assert err == "relscene analyze: error: unrecognized arguments: --samp 3 (did you mean --samples?) (see relscene analyze --help)\n"
    code, _, err = run_main(capsys, ["plan", RAMP, "--relations"])
    assert code == 2 and "unrecognized arguments: --relations (did you mean --relations-check?)" in err


def test_an_empty_output_path_is_refused(capsys):
    for argv in (["analyze", RAMP, "-o", ""], ["export", RAMP, "-o", ""], ["plan", RAMP, "--output="]):
        code, out, err = run_main(capsys, argv)
        assert code == 2 and out == ""
        assert err == f"relscene {argv[0]}: error: argument -o/--output: expected a path, got '' (see relscene {argv[0]} --help)\n"
    code, out, err = run_main(capsys, ["validate", RAMP, "--truth", ""])  # was taken as no --truth: judged by its own physics
    assert code == 2 and out == "" and "argument --truth: expected a path, got ''" in err


def test_a_scene_file_too_large_is_refused(tmp_path, capsys, monkeypatch):
    from relscene.relations import loader

    monkeypatch.setattr(loader, "MAX_FILE_BYTES", 2**20)  # the limit lowered to 1 MiB, so the test writes 1 MiB, not 64
    big = tmp_path / "big.yaml"
    big.write_text(GOOD + "#" * 2**20 + "\n")
    before = _files(tmp_path)
    code, out, err = run_main(capsys, ["analyze", str(big), "-o", str(tmp_path / "o.txt")])
    _check(code, out, err, tmp_path, before, [f"{big}: file larger than 1 MiB"])


CONSOLE_CASES = ("seed-negative", "analyze-o-unwritable", "export-o-file", "loader-00", "json-with-dot")


@pytest.mark.parametrize("name", CONSOLE_CASES)
def test_bad_input_through_the_console_script(name, tmp_path):
    exe = os.path.join(os.path.dirname(sys.executable), "relscene")
    files, argv, wanted = CASES[name]
    _setup(tmp_path, files)
    before = _files(tmp_path)
    proc = subprocess.run([exe, *(a.replace("{d}", str(tmp_path)) for a in argv)], capture_output=True, text=True, cwd=tmp_path)
    _check(proc.returncode, proc.stdout, proc.stderr, tmp_path, before, wanted)


def test_every_loader_message_is_in_the_table():
    """Each message the loader (relations/loader.py) can raise is expected by at least one case of the table.

    The messages are read from the loader's source: the literal start of each
    fail(...) / SceneError(...) message, up to its first placeholder. Left out:
    the generic OSError branch of read_text (a permission error cannot be made
    as root, who runs these tests in CI) and messages passed through variables.
    """
    import inspect

    from relscene.relations import loader

    source = inspect.getsource(loader)
    starts = set()
    for call in re.finditer(r"(?:\.fail\(|SceneError\()(.*)", source):
        literals = [t.strip(" ':").removesuffix(", got") for t in re.findall(r", f?\"([^\"{]*)", call.group(1))]
        literals = [t for t in literals if len(t) > 3]
        if literals:
            starts.add(literals[-1])
    expected = " | ".join(w if isinstance(w, str) else w.pattern.replace("\\", "") for _, _, ws in CASES.values() for w in ws)
    expected += " | file larger than"  # test_a_scene_file_too_large_is_refused
    missing = sorted(m for m in starts if m not in expected)
    assert len(starts) >= 20 and missing == [], missing


def test_errors_cross_process_boundaries_whole():
    """A SceneError or OutputError raised in a worker process (pose samples, batch tasks) comes back as itself: the
    same message, key and attributes (a SceneError's `blocks`, which the redraws read). Exceptions with their own
    __init__ arguments do not unpickle by default (the first worker pool of P(SUPP) died of it)."""
    import pickle

    from relscene.relations.errors import OutputError, SceneError

    e = SceneError("pile.yaml", "blocks[3]", "interpenetrates")
    e.blocks = ("3", "4")
    back = pickle.loads(pickle.dumps(e))
    assert (type(back), str(back), back.key, back.message, back.blocks) == (
        SceneError,
        "pile.yaml: blocks[3]: interpenetrates",
        "blocks[3]",
        "interpenetrates",
        ("3", "4"),
    )
    o = pickle.loads(pickle.dumps(OutputError("out/x.txt", "-o", "no folder")))
    assert (type(o), str(o), o.option) == (OutputError, "out/x.txt: -o: no folder", "-o")


def test_a_negative_sample_seed_is_refused_in_one_line(capsys, tmp_path):
    # sample k is seeded with (seed, k) and numpy's seed sequence takes no negative entropy: it was a traceback from
    # the first sample (a worker's, with jobs > 1) after the observed scene had been analysed
    out = tmp_path / "out.json"
    code, _, err = run_main(capsys, ["analyze", NOISY, "--sample-seed", "-1", "-o", str(out)])
    assert code == 2 and not out.exists()
    assert err == "relscene analyze: error: argument --sample-seed: expected an integer >= 0, got '-1' (see relscene analyze --help)\n"

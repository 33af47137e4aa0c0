"""PDDL: the domain file against the built model, golden problem text, parse-back and solving."""

import itertools
import json
import os
import re
import subprocess
import sys

import pytest
from conftest import EXAMPLES, ROOT
from unified_planning.io import PDDLReader
from unified_planning.shortcuts import OneshotPlanner

from relscene.analysis import analyze
from relscene.pddl.model import build_domain, build_grounded, build_problem, ground_problem
from relscene.pddl.names import pddl_names
from relscene.pddl.planners import grounded_actions, installed_planners, lifted_actions, solve, validate
from relscene.pddl.text import print_domain, print_problem
from relscene.planning import export_files, task_of
from relscene.relations.loader import load_scene

GOLDEN_STACK = """
; relscene safe-unloading problem for scene "stack"
; object -> block id
;   b-0 = "0"
;   b-1 = "1"
;   b-2 = "2"
;   ground = "ground"
(define (problem stack)
  (:domain safe-unloading-reach)
  (:objects b-0 b-1 b-2 ground - block)
  (:init
    (present b-0) (present b-1) (present b-2) (present ground)
    (static ground)
    (supports b-0 b-1) (supports b-1 b-2)
    (acts-on b-0 ground) (acts-on b-1 b-0) (acts-on b-2 b-1)
    (access top)
    (blocks-top b-1 b-0) (blocks-top b-2 b-0) (blocks-top b-2 b-1))
  (:goal (and (not (present b-0)) (not (present b-1)) (not (present b-2)))))
"""


def normalised(text):
    return re.sub(r"\s+", " ", text).replace("( ", "(").replace(" )", ")").strip()


def task(name, goal=(), reach=True):
    return task_of(analyze(load_scene(EXAMPLES / f"{name}.yaml"), jobs=1), goal, reach=reach)


def write_files(tmp_path, name, goal=()):
    t = task(name, goal)
    a = analyze(load_scene(EXAMPLES / f"{name}.yaml"), jobs=1)
    for file_name, text in export_files(a, task_of(a, goal)).items():
        (tmp_path / file_name).write_text(text)
    return t


def test_golden_problem_text():
    assert normalised(print_problem(task("stack"))) == normalised(GOLDEN_STACK)


def test_domain_file_equals_the_built_domain(tmp_path):
    path = tmp_path / "domain.pddl"
    path.write_text(print_domain())
    parsed = PDDLReader().parse_problem(str(path))
    built = build_domain()
    assert parsed.fluents == built.fluents
    assert parsed.actions == built.actions


@pytest.mark.parametrize("name,goal", [("counterweight", ()), ("two-on-one", ()), ("two-on-one", ("3",))])
def test_problem_file_parses_back_to_the_built_problem(tmp_path, name, goal):
    t = write_files(tmp_path, name, goal)
    parsed = PDDLReader().parse_problem(str(tmp_path / "domain.pddl"), str(tmp_path / "problem.pddl"))
    assert parsed == build_problem(t)


def test_exported_files_solve_with_fast_downward_on_their_own(tmp_path):
    write_files(tmp_path, "two-on-one")
    problem = PDDLReader().parse_problem(str(tmp_path / "domain.pddl"), str(tmp_path / "problem.pddl"))
    with OneshotPlanner(name="fast-downward") as planner:
        result = planner.solve(problem)
    removed = [str(a.actual_parameters[0]) for a in result.plan.actions]
    assert sorted(removed) == ["b-0", "b-1", "b-2", "b-3"]
    assert removed.index("b-3") > max(removed.index("b-1"), removed.index("b-2")) and removed[-1] == "b-0"


def test_names_are_pddl_safe_unique_and_stable():
    names = pddl_names(["A", "a", "box 2", "7", "ground", "Ä"])
    assert names == {"7": "b-7", "A": "b-a", "a": "b-a-2", "box 2": "b-box_2", "ground": "ground", "Ä": "b-_"}
    assert all(re.fullmatch(r"[a-z][a-z0-9_-]*", n) for n in names.values())


def test_export_is_byte_identical_across_runs_and_hash_seeds(tmp_path):
    outs = []
    for seed in ("1", "777"):
        out = tmp_path / f"out{seed}"
        env = {**os.environ, "PYTHONHASHSEED": seed}
        subprocess.run(
            [sys.executable, "-m", "relscene.cli", "export", str(EXAMPLES / "two-on-one.yaml"), "-o", str(out)],
            check=True,
            env=env,
            cwd=ROOT,
            capture_output=True,
        )
        outs.append({n: (out / n).read_bytes() for n in ("domain.pddl", "problem.pddl", "relations.json")})
    assert outs[0] == outs[1]
    assert b'"pddl_names"' in outs[0]["relations.json"] and b"timing" not in outs[0]["relations.json"]


def test_validator_accepts_safe_and_rejects_unsafe_orders():
    problem = build_problem(task("stack", reach=False))
    assert validate(problem, lifted_actions(problem, ["b-2", "b-1", "b-0"]))
    assert not validate(problem, lifted_actions(problem, ["b-0", "b-1", "b-2"]))  # the bottom first: the stack falls
    assert not validate(problem, lifted_actions(problem, ["b-2", "b-1"]))  # goal not reached


def plank_with_sets():
    return task_of(analyze(load_scene(EXAMPLES / "plank-on-three.yaml"), jobs=1, support_sets=2), reach=False)


@pytest.mark.parametrize("name", ["two-on-one", "counterweight", "plank-on-three with support sets"])
def test_regression_grounded_encoding_accepts_exactly_the_orders_of_the_lifted_one(name):
    """Regression test (relscene's grounding against its lifted domain); the hand-written orders are in
    test_validator_accepts_safe_and_rejects_unsafe_orders and tests/test_plan.py."""
    t = plank_with_sets() if name.endswith("support sets") else task(name, reach=False)  # the paper's task; corridors: test_cell.py
    lifted = build_problem(t)
    grounded, action_block = build_grounded(t)
    names = pddl_names(t.blocks)
    for k in range(len(t.movable) + 1):
        for order in itertools.permutations(t.movable, k):
            a = validate(lifted, lifted_actions(lifted, [names[b] for b in order]))
            b = validate(grounded, grounded_actions(grounded, [f"remove_{names[b]}" for b in order]))
            assert a == b, order


def test_universal_precondition_is_compiled_away_for_pyperplan():
    assert "pyperplan" in installed_planners()
    problem = build_problem(task("two-on-one"))
    grounded, map_back = ground_problem(problem)
    assert "UNIVERSAL_CONDITIONS" not in grounded.kind.features
    outcome = solve(problem, "pyperplan")
    assert outcome.compiled and outcome.status == "solved"
    assert validate(problem, outcome.actions)


def test_fast_downward_runs_from_the_repository_root():
    # the top-level package `pddl` must not shadow anything the planner imports
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.run(
        [sys.executable, "-m", "relscene.cli", "plan", "examples/stack.yaml", "--encoding", "lifted"],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0, proc.stderr
    assert "safe unloading order (first removed first): 2, 1, 0" in proc.stdout


def test_sets_domain_file_equals_the_built_domain(tmp_path):
    path = tmp_path / "domain.pddl"
    path.write_text(print_domain(sets=True))
    parsed = PDDLReader().parse_problem(str(path))
    built = build_domain(sets=True)
    assert parsed.fluents == built.fluents and parsed.actions == built.actions
    assert parsed.name == built.name == "safe-unloading-sets"


def plank_files(tmp_path, goal=()):
    a = analyze(load_scene(EXAMPLES / "plank-on-three.yaml"), jobs=1, support_sets=2)
    t = task_of(a, goal, reach=False)  # the paper's task; P lies in the legs' top corridors (test_cell.py)
    files = export_files(a, t)
    for file_name, text in files.items():
        (tmp_path / file_name).write_text(text)
    return t, files


def test_support_sets_in_the_problem_file(tmp_path):
    t, files = plank_files(tmp_path, ("L", "M"))
    assert files["domain.pddl"] == print_domain(sets=True)
    text = normalised(files["problem.pddl"])
    assert "(:domain safe-unloading-sets)" in text
    assert "(:objects b-l b-m b-p b-r ground - block s-1 s-2 - group)" in text
    assert "(member b-l s-1) (member b-m s-1) (set-supports s-1 b-p) (member b-m s-2) (member b-r s-2) (set-supports s-2 b-p)" in text
    parsed = PDDLReader().parse_problem(str(tmp_path / "domain.pddl"), str(tmp_path / "problem.pddl"))
    assert parsed == build_problem(t)
    with OneshotPlanner(name="fast-downward") as planner:  # the files on their own, as a user's planner gets them
        result = planner.solve(parsed)
    removed = [str(a.actual_parameters[0]) for a in result.plan.actions]
    assert "b-p" in removed and removed.index("b-p") < max(removed.index("b-l"), removed.index("b-m"))
    doc = json.loads(files["relations.json"])
    assert doc["support_sets"] == 2 and doc["supp_sets"] == [
        {"supporters": ["L", "M"], "target": "P"},
        {"supporters": ["M", "R"], "target": "P"},
    ]


def test_without_support_sets_nothing_changes(tmp_path):
    a = analyze(load_scene(EXAMPLES / "plank-on-three.yaml"), jobs=1)
    files = export_files(a, task_of(a, reach=False))
    assert files["domain.pddl"] == print_domain() and "(:domain safe-unloading)" in files["problem.pddl"]
    assert "group" not in files["problem.pddl"] and "supp_sets" not in json.loads(files["relations.json"])

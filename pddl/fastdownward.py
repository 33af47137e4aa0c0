"""Fast Downward on relscene's grounded task, written as PDDL text directly (no unified-planning model in between).

unified-planning's OneshotPlanner spends most of its time around the planner on
a grounded task of thousands of actions: computing the problem's kind a dozen
times and writing it through its PDDL writer (tens of seconds at 2000 blocks).
This writes the same grounding (pddl.model.build_grounded: one action per
movable block, preconditions from the SUPP relations and support sets) as
propositional STRIPS text in one pass and runs the Fast Downward that
up-fast-downward installs, with the configuration its unified-planning engines
use: the ``lama-first`` alias for ``fast-downward``, ``astar(lmcut())`` with
unit costs for ``fast-downward-opt``. A test checks that both paths give valid
plans of the same length on the same tasks.

Above LARGE_TASK movable blocks, ``fast-downward`` searches with
``lazy_greedy([goalcount()])`` instead of lama-first: lama-first's landmark
graph and FF heuristic take 4.1 s of CPU at 2000 blocks (goal counting 1.4 s,
translator included), and in this domain goal counting guides as well: every
applicable removal reaches one more goal and, without support sets, no removal
leads into a dead end. For a full unloading without support sets every valid
plan removes the same blocks, and relscene orders them itself, so the plan is
the same with either search.
"""

from __future__ import annotations

import importlib.resources
import os
import subprocess
import sys
import tempfile
import time

from relscene.pddl.task import UnloadingTask
from relscene.relations.errors import PlannerError
from relscene.relations.scene import id_key

ENGINES = {  # engine name -> the Fast Downward arguments unified-planning's engine of that name passes
    "fast-downward": ("--alias", "lama-first"),
    "fast-downward-opt": ("--search", "astar(lmcut())"),
}
LARGE_TASK = 500  # movable blocks above which fast-downward searches with LARGE_SEARCH
LARGE_SEARCH = ("--search", "lazy_greedy([goalcount()])")
SEARCH_UNSOLVABLE, TRANSLATE_UNSOLVABLE = 12, 11  # Fast Downward driver exit codes


def grounded_text(task: UnloadingTask, names: dict[str, str]) -> tuple[str, str]:
    """(domain, problem) PDDL text of the grounded task, with goal task.goal_blocks (no group steps: task.groups empty).

    Atoms are nullary: ``(present-N)``, ``(removed-N)`` for PDDL name N of
    each movable block; action ``remove_N`` needs ``present-N`` and, per block
    x it supports, ``removed-x``; per support set it is in, ``removed-x`` or
    another member present. Static blocks never change, so they have no atoms.
    """
    movable = task.movable
    preds, actions = [], []
    for b in movable:
        n = names[b]
        preds.append(f"(present-{n}) (removed-{n})")
        pre = [f"(present-{n})"]
        for others, x in sorted(task.holds.get(b, ()), key=lambda h: (len(h[0]), id_key(h[1]))):
            if others:
                pre.append("(or " + " ".join([f"(removed-{names[x]})", *(f"(present-{names[w]})" for w in others)]) + ")")
            else:
                pre.append(f"(removed-{names[x]})")
        # with corridors (task.reach), one action per corridor: every block in it removed first; a static one closes it
        ways = [(f"remove_{n}", ())]
        if task.reach:
            ways = [(f"remove_{n}_{c}", task.blockers.get((b, c), ())) for c in task.corridors]
            ways = [(a, ys) for a, ys in ways if not any(y in task.static for y in ys)]
        for action, ys in ways:
            cond = " ".join([*pre, *(f"(removed-{names[y]})" for y in ys)])
            actions.append(
                f" (:action {action}\n  :parameters ()\n  :precondition (and {cond})\n  :effect (and (not (present-{n})) (removed-{n})))\n"
            )
    requirements = ":strips :disjunctive-preconditions" if task.sets else ":strips"
    domain = (
        f"(define (domain safe-unloading-grounded)\n (:requirements {requirements})\n (:predicates {' '.join(preds)})\n"
        + "".join(actions)
        + ")\n"
    )
    init = " ".join(f"(present-{names[b]})" for b in movable)
    goal = " ".join(f"(removed-{names[g]})" for g in task.goal_blocks)
    problem = f"(define (problem p)\n (:domain safe-unloading-grounded)\n (:init {init})\n (:goal (and {goal})))\n"
    return domain, problem


def solve_grounded(task: UnloadingTask, names: dict[str, str], planner: str) -> tuple[str, tuple[str, ...], float]:
    """(status "solved" or "unsolvable", the removed block ids in plan order, seconds) from Fast Downward."""
    if planner not in ENGINES:
        raise ValueError(f"no direct Fast Downward configuration for {planner!r}")
    driver = importlib.resources.files("up_fast_downward").joinpath("downward/fast-downward.py")
    by_action = {f"remove_{names[b]}": b for b in task.movable}
    by_action.update({f"remove_{names[b]}_{c}": b for b in task.movable for c in task.corridors})
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="relscene-planner-") as tmp, importlib.resources.as_file(driver) as path:
        domain, problem = grounded_text(task, names)
        for name, text in (("domain.pddl", domain), ("problem.pddl", problem)):
            with open(os.path.join(tmp, name), "w", encoding="utf-8") as f:
                f.write(text)
        plan_file = os.path.join(tmp, "plan")
        cmd = [sys.executable, str(path), "--plan-file", plan_file, "--log-level", "warning"]
        args = LARGE_SEARCH if planner == "fast-downward" and len(task.movable) > LARGE_TASK else ENGINES[planner]
        if args[0] == "--alias":
            cmd += [*args, "domain.pddl", "problem.pddl"]
        else:
            cmd += ["domain.pddl", "problem.pddl", *args]
        done = subprocess.run(cmd, cwd=tmp, capture_output=True, text=True)
        elapsed = time.perf_counter() - t0
        if done.returncode in (SEARCH_UNSOLVABLE, TRANSLATE_UNSOLVABLE):
            return "unsolvable", (), elapsed
        if done.returncode != 0 or not os.path.exists(plan_file):
            tail = (done.stderr or done.stdout).strip().splitlines()[-1:] or [""]
            raise PlannerError(f"planner '{planner}' failed (Fast Downward exit code {done.returncode}): {tail[0][:300]}")
        with open(plan_file, encoding="utf-8") as f:
            lines = [ln.strip() for ln in f if ln.strip() and not ln.startswith(";")]
    order = []
    for ln in lines:
        action = ln.strip("()").split()[0]
        if action not in by_action:
            raise PlannerError(f"planner '{planner}' returned an unknown action {action!r}")
        order.append(by_action[action])
    return "solved", tuple(order), elapsed

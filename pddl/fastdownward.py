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

Without support sets relscene also does the translator's work: the grounded
task is already a SAS+ task of one binary variable per block, and sas_text
writes it in the translator's output format, so only Fast Downward's search
runs. At 2000 blocks with corridors (a wall: 4000 actions, 186 000 corridor
preconditions) the translator took 4.7 s of the planner's 6.8 s, parsing and
instantiating the PDDL; the search itself reads the SAS file in 0.1 s. With
support sets the PDDL text (disjunctive preconditions, which the translator
splits) still goes through the translator. Tests compare both paths' plans.
"""

from __future__ import annotations

import contextlib
import importlib.util
import os
import signal
import subprocess
import sys
import tempfile
import time

from relscene.pddl.task import UnloadingTask
from relscene.relations.errors import PlannerError
from relscene.relations.scene import id_key

DEFAULT_PLANNER = "fast-downward"  # lama-first; takes the lifted domain (its translator makes axioms of the forall)
DEFAULT_OPTIMAL_PLANNER = "fast-downward-opt"
ENGINES = {  # engine name -> the Fast Downward arguments unified-planning's engine of that name passes
    "fast-downward": ("--alias", "lama-first"),
    "fast-downward-opt": ("--search", "astar(lmcut())"),
}
LARGE_TASK = 500  # movable blocks above which fast-downward searches with LARGE_SEARCH
LARGE_SEARCH = ("--search", "lazy_greedy([goalcount()])")
SEARCH_UNSOLVABLE, TRANSLATE_UNSOLVABLE = 12, 11  # Fast Downward driver exit codes


def _ways(task: UnloadingTask, b: str, n: str) -> list[tuple[str, tuple[str, ...]]]:
    """(action name, the blocks in its corridor) per way block b (PDDL name n) may leave.

    Without corridors one action, ``remove_N``; with corridors (task.reach) one
    per corridor, ``remove_N_C``, which needs every block in it removed first;
    a static block in a corridor closes it (no action).
    """
    if not task.reach:
        return [(f"remove_{n}", ())]
    ways = [(f"remove_{n}_{c}", task.blockers.get((b, c), ())) for c in task.corridors]
    return [(a, ys) for a, ys in ways if not any(y in task.static for y in ys)]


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
        for action, ys in _ways(task, b, n):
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


def sas_text(task: UnloadingTask, names: dict[str, str]) -> str | None:
    """Fast Downward's translator output (SAS+, format version 3) of the grounded task without support sets; None if unsolvable.

    What the translator makes of grounded_text's PDDL, written directly: one
    binary variable per movable block relevant to the goal (value 0 present,
    1 removed; a goal block and, transitively, every block an action of a
    relevant block needs removed), in id order; one operator per _ways action
    whose required blocks are all movable (a static one is never removed, nor
    is a block that would need itself removed first), with those blocks'
    value 1 as prevail conditions, the block's 0 -> 1 as its effect, cost 1.
    The task is monotone (a removed block stays removed and nothing but its
    own removal needs a block present), so relaxed reachability is exact: a
    goal block no operator sequence can remove makes the task unsolvable
    (None), as the translator's relaxed exploration finds.
    """
    if task.sets:
        raise ValueError("support sets need disjunctions: grounded_text and Fast Downward's translator")
    movable = set(task.movable)
    ops: dict[str, list[tuple[str, tuple[str, ...]]]] = {}
    for b in task.movable:
        supported = [x for others, x in task.holds.get(b, ()) if not others]
        ways = []
        for action, ys in _ways(task, b, names[b]):
            need = {*supported, *ys}
            if need <= movable and b not in need:
                ways.append((action, need))
        ops[b] = ways
    relevant, queue = set(task.goal_blocks), list(task.goal_blocks)
    while queue:
        for _, need in ops[queue.pop()]:
            for y in need:
                if y not in relevant:
                    relevant.add(y)
                    queue.append(y)
    blocks = [b for b in task.movable if b in relevant]
    var = {b: i for i, b in enumerate(blocks)}
    # relaxed reachability: an operator fires once every block it needs is removable
    flat_ops = [(b, need) for b in blocks for _, need in ops[b]]
    left = [len(need) for _, need in flat_ops]
    waiting: dict[str, list[int]] = {}
    for k, (_, need) in enumerate(flat_ops):
        for y in need:
            waiting.setdefault(y, []).append(k)
    removable: set[str] = set()
    ready = [b for b, need in flat_ops if not need]
    while ready:
        b = ready.pop()
        if b in removable:
            continue
        removable.add(b)
        for k in waiting.get(b, ()):
            left[k] -= 1
            if left[k] == 0:
                ready.append(flat_ops[k][0])
    if not set(task.goal_blocks) <= removable:
        return None
    out = ["begin_version\n3\nend_version\nbegin_metric\n0\nend_metric\n", f"{len(blocks)}\n"]
    out += [
        f"begin_variable\nvar{i}\n-1\n2\nAtom present-{names[b]}()\nAtom removed-{names[b]}()\nend_variable\n" for i, b in enumerate(blocks)
    ]
    out.append("0\nbegin_state\n" + "0\n" * len(blocks) + "end_state\n")
    out.append(f"begin_goal\n{len(task.goal_blocks)}\n" + "".join(f"{var[g]} 1\n" for g in task.goal_blocks) + "end_goal\n")
    operators = []
    for b in blocks:
        for action, need in ops[b]:
            prevail = "".join(f"{v} 1\n" for v in sorted(var[y] for y in need))
            operators.append(f"begin_operator\n{action}\n{len(need)}\n{prevail}1\n0 {var[b]} 0 1\n1\nend_operator\n")
    out.append(f"{len(operators)}\n")
    out += operators
    out.append("0\n")
    return "".join(out)


def _driver() -> str:
    """The Fast Downward driver up-fast-downward installs, found without importing that package (it imports unified-planning)."""
    spec = importlib.util.find_spec("up_fast_downward")
    if spec is None or not spec.submodule_search_locations:
        raise PlannerError("planner 'fast-downward' is not installed (the up-fast-downward package)")
    return os.path.join(list(spec.submodule_search_locations)[0], "downward", "fast-downward.py")


def _run(cmd: list[str], cwd: str) -> subprocess.CompletedProcess:
    """Run Fast Downward's driver in a process group of its own, and kill the whole group if relscene is interrupted.

    The driver is a Python process that starts the search binary; subprocess.run
    kills only the driver on Ctrl-C, and the search went on, with its memory
    (a stopped `relscene plan` left searches of 2 and 7 GB running for an hour).
    """
    proc = subprocess.Popen(cmd, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        out, err = proc.communicate()
    except BaseException:  # Ctrl-C, or SystemExit from relscene's SIGTERM handler (relscene.cli)
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
        raise
    return subprocess.CompletedProcess(cmd, proc.returncode, out, err)


def solve_grounded(task: UnloadingTask, names: dict[str, str], planner: str, translate: bool = False) -> tuple[str, tuple[str, ...], float]:
    """(status "solved" or "unsolvable", the removed block ids in plan order, seconds) from Fast Downward.

    Without support sets Fast Downward's search reads sas_text (its translator
    does not run); with them, or with translate, it gets grounded_text's PDDL
    through its translator (tests compare the two).
    """
    if planner not in ENGINES:
        raise ValueError(f"no direct Fast Downward configuration for {planner!r}")
    driver = _driver()
    by_action = {f"remove_{names[b]}": b for b in task.movable}
    by_action.update({f"remove_{names[b]}_{c}": b for b in task.movable for c in task.corridors})
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="relscene-planner-") as tmp:
        if task.sets or translate:  # disjunctions: the PDDL text, through Fast Downward's translator
            domain, problem = grounded_text(task, names)
            files = {"domain.pddl": domain, "problem.pddl": problem}
        else:  # the translator's output written directly: only the search runs
            sas = sas_text(task, names)
            if sas is None:
                return "unsolvable", (), time.perf_counter() - t0
            files = {"output.sas": sas}
        for name, text in files.items():
            with open(os.path.join(tmp, name), "w", encoding="utf-8") as f:
                f.write(text)
        plan_file = os.path.join(tmp, "plan")
        cmd = [sys.executable, driver, "--plan-file", plan_file, "--log-level", "warning"]
        args = LARGE_SEARCH if planner == "fast-downward" and len(task.movable) > LARGE_TASK else ENGINES[planner]
        if args[0] == "--alias":
            cmd += [*args, *files]
        else:
            cmd += [*files, *args]
        done = _run(cmd, tmp)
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

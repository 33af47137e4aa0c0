"""PDDL text of the safe-unloading domain and of problems: pure functions returning strings."""

from __future__ import annotations

import json

from relscene.domains import SAFE_UNLOADING, SAFE_UNLOADING_SETS, domain_text
from relscene.pddl.model import domain_name, group_names
from relscene.pddl.names import pddl_names
from relscene.pddl.task import UnloadingTask
from relscene.relations.scene import id_key


def print_domain(sets: bool = False) -> str:
    """The domain file, exactly as shipped: domains/safe-unloading.pddl, or -sets.pddl with support sets."""
    return domain_text(SAFE_UNLOADING_SETS if sets else SAFE_UNLOADING)


def _problem_name(name: str) -> str:
    import re

    clean = re.sub(r"[^a-z0-9_-]", "_", name.lower())
    return clean if clean[:1].isalpha() else "scene-" + clean


def print_problem(task: UnloadingTask, names: dict[str, str] | None = None) -> str:
    """The problem file of a task; every list sorted, so the text is the same on every run.

    A comment block maps the PDDL object names back to the block ids.
    """
    names = names or pddl_names(task.blocks)
    ids = sorted(task.blocks, key=id_key)

    def pairs(ps):
        return sorted(ps, key=lambda p: (id_key(p[0]), id_key(p[1])))

    lines = [f"; relscene safe-unloading problem for scene {json.dumps(task.name)}", "; object -> block id"]
    lines += [f";   {names[b]} = {json.dumps(b)}" for b in ids]
    groups = group_names(task)
    lines += [f"(define (problem {_problem_name(task.name)})", f"  (:domain {domain_name(task)})", "  (:objects"]
    lines += [f"    {names[b]}" for b in ids]
    lines += ["    - block"]
    if groups:
        lines += [f"    {' '.join(groups)} - group"]
    lines[-1] += ")"
    lines += ["  (:init"]
    lines += [f"    (present {names[b]})" for b in ids]
    lines += [f"    (static {names[b]})" for b in ids if b in task.static]
    lines += [f"    (supports {names[z]} {names[x]})" for z, x in pairs(task.supp)]
    lines += [f"    (acts-on {names[a]} {names[b]})" for a, b in pairs(task.act)]
    for g, (members, x) in zip(groups, task.sets, strict=True):
        lines += [f"    (member {names[z]} {g})" for z in members] + [f"    (set-supports {g} {names[x]})"]
    lines += ["  )", "  (:goal (and"]
    lines += [f"    (not (present {names[b]}))" for b in task.goal_blocks]
    lines += ["  )))"]
    return "\n".join(lines) + "\n"

"""PDDL text of the safe-unloading domain and of problems: pure functions returning strings."""

from __future__ import annotations

import json

from relscene.domains import DOMAIN_FILES, domain_text
from relscene.pddl.model import domain_name, group_cost, group_names, unit_names
from relscene.pddl.names import pddl_names
from relscene.pddl.task import UnloadingTask
from relscene.relations.scene import id_key


def print_domain(sets: bool = False, task: UnloadingTask | None = None) -> str:
    """The domain file, exactly as shipped: the one domain_name picks for task (without one: plain, or -sets)."""
    name = domain_name(task) if task is not None else "safe-unloading-sets" if sets else "safe-unloading"
    return domain_text(DOMAIN_FILES[name])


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
    units = unit_names(task) if domain_name(task) == "safe-unloading-together" else []
    if units:
        lines += [f"    {' '.join(units)} - unit"]
    lines[-1] += ")"
    lines += ["  (:init"]
    lines += [f"    (present {names[b]})" for b in ids]
    lines += [f"    (static {names[b]})" for b in ids if b in task.static]
    lines += [f"    (supports {names[z]} {names[x]})" for z, x in pairs(task.supp)]
    lines += [f"    (acts-on {names[a]} {names[b]})" for a, b in pairs(task.act)]
    for g, (members, x) in zip(groups, task.sets, strict=True):
        lines += [f"    (member {names[z]} {g})" for z in members] + [f"    (set-supports {g} {names[x]})"]
    if domain_name(task) != "safe-unloading" and domain_name(task) != "safe-unloading-sets":
        lines += [f"    (access {c})" for c in task.corridors]
        for c in ("door", "top"):
            lines += [f"    (blocks-{c} {names[y]} {names[x]})" for y, x in pairs([(y, x) for k, y, x in task.obstructs if k == c])]
    for u, group in zip(units, task.groups, strict=False):
        lines += [f"    (in {names[b]} {u})" for b in group]
    if units:
        lines += ["    (= (total-cost) 0)", f"    (= (group-cost) {group_cost(task)})"]
    lines += ["  )", "  (:goal (and"]
    lines += [f"    (not (present {names[b]}))" for b in task.goal_blocks]
    lines += ["  ))" + (")" if not units else "")]
    if units:
        lines += ["  (:metric minimize (total-cost)))"]
    return "\n".join(lines) + "\n"

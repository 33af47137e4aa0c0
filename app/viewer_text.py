"""The words of the viewer's page: the plan's steps, why a block is left, each block's hover text, the title line.

Pure functions of an analysis and a plan document (relscene.planning.plan_document);
relscene.viewer draws them, relscene.viewer_page writes the page.
"""

from __future__ import annotations

from dataclasses import dataclass
from html import escape

from relscene.analysis import Analysis
from relscene.relations.scene import id_key
from relscene.report import support_depth

DENSITY = 200.0  # kg/m^3, the mass of a block whose scene gives none (physics.mjcf.DENSITY)


@dataclass(frozen=True)
class Step:
    """One step of a plan: the blocks it removes, and the corridor they leave through ("door", "top" or None)."""

    remove: tuple[str, ...]
    via: str | None = None


def plan_steps(plan_doc: dict | None) -> tuple[Step, ...]:
    """The plan document's steps: its "steps" where given (issue 18's corridors), else one per block of "plan"."""
    if not plan_doc:
        return ()
    if plan_doc.get("steps"):
        return tuple(Step(tuple(str(b) for b in s["remove"]), s.get("via")) for s in plan_doc["steps"])
    return tuple(Step((str(b),)) for b in plan_doc.get("plan", ()))


def left_reasons(a: Analysis, plan_doc: dict | None) -> dict[str, str]:
    """Movable block -> why the plan leaves it: in a support cycle, holding one up, refused by the checks, or not asked for."""
    if not plan_doc:
        return {}
    taken = {b for s in plan_steps(plan_doc) for b in s.remove}
    in_cycle = {b: " <-> ".join(c) for c in plan_doc.get("cycles", ()) for b in c}
    blocked = set(plan_doc.get("blocked", ()))
    refused = set(plan_doc.get("refused", ()))
    checks = " and ".join(n for n, k in (("pile check", "pile_check"), ("physics check", "physics_check")) if k in plan_doc) or "checks"
    reasons = {}
    for b in a.scene.movable_ids:
        if b in taken:
            continue
        if b in in_cycle:
            reasons[b] = f"in the support cycle {in_cycle[b]}"
        elif b in blocked:
            reasons[b] = "kept so that the others can go (support sets)" if a.support_sets > 1 else "holds up a support cycle"
        elif b in refused:
            reasons[b] = f"refused by the {checks}"
        else:
            reasons[b] = "not needed for the goal"
    return reasons


def _fmt(v: float) -> str:
    return f"{v:.3g}"


def _ids(ids) -> str:
    return ", ".join(escape(i) for i in sorted(ids, key=id_key)) or "none"


def hover_texts(a: Analysis, plan_doc: dict | None = None) -> dict[str, str]:
    """Block id -> its hover text: id, size, mass, supports / supported by, support sets, depth, removal step."""
    supp = a.supp.supp if a.supp else ()
    supports: dict[str, set] = {}
    supported_by: dict[str, set] = {}
    for z, x in supp:
        supports.setdefault(z, set()).add(x)
        supported_by.setdefault(x, set()).add(z)
    sets: dict[str, list] = {}
    for members, x in a.supp.sets if a.supp else ():
        sets.setdefault(x, []).append("{" + ", ".join(members) + "}")
    depth = support_depth(a)
    steps = plan_steps(plan_doc)
    step_of = {b: (k, s) for k, s in enumerate(steps, 1) for b in s.remove}
    reasons = left_reasons(a, plan_doc)
    texts = {}
    for b in a.scene.blocks:
        mass = b.mass if b.mass else DENSITY * b.volume
        lines = [
            f"<b>block {escape(b.id)}</b>" + (" (static)" if b.static else ""),
            "size " + " x ".join(_fmt(v) for v in b.size) + " m",
            f"mass {_fmt(mass)} kg" + ("" if b.mass else " (default density)"),
        ]
        if not b.static:
            lines.append(f"supports: {_ids(supports.get(b.id, ()))}")
            lines.append(f"supported by: {_ids(supported_by.get(b.id, ()))}")
            if b.id in sets:
                lines.append("falls without all of: " + "; ".join(sets[b.id]))
            lines.append(f"support depth {depth[b.id]}")
            if b.id in step_of:
                k, s = step_of[b.id]
                lines.append(f"removal step #{k} of {len(steps)}" + (f" (via {s.via})" if s.via else ""))
            elif b.id in reasons:
                lines.append(f"not removed: {reasons[b.id]}")
        texts[b.id] = "<br>".join(lines)
    return texts


def title_text(a: Analysis, plan_doc: dict | None, profile: str | None = None) -> str:
    """The title line: scene name, profile and settings, counts, plan status."""
    movable = len(a.scene.movable_ids)
    static = sum(1 for b in a.scene.blocks if b.static)
    settings = [f"{a.model} model", f"mu_max {a.mu_max:.3g}"]
    if a.support_sets > 1:
        settings.append(f"support sets up to {a.support_sets}")
    if a.friction_margin:
        settings.append(f"friction margin {a.friction_margin:g}")
    head = f"<b>{a.scene.name}</b>" + (f" · profile {profile}" if profile else "") + " · " + ", ".join(settings)
    counts = (
        f"{movable} movable + {static} static blocks"
        + (", ground" if a.scene.ground_z is not None else "")
        + f" · {len(a.contacts)} contacts · ACT {len(a.act)} · SUPP {len(a.supp.supp) if a.supp else 0}"
        + (f" · support sets {len(a.supp.sets)}" if a.supp and a.support_sets > 1 else "")
    )
    if plan_doc:
        n = len(plan_steps(plan_doc))
        left = len(left_reasons(a, plan_doc))
        counts += f" · plan: {plan_doc.get('status')}, {n} steps" + (f", {left} left" if left else "")
    return f"{head}<br><span style='font-size:12px'>{counts}</span>"

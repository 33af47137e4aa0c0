"""The analysis as a JSON document, a relation graph and a readable summary."""

from __future__ import annotations

import json
from collections import Counter

import networkx as nx

from relscene.analysis import Analysis
from relscene.relations.contacts import ContactType
from relscene.relations.graph import relation_graph
from relscene.relations.loader import stable_number
from relscene.relations.scene import id_key


def _pairs(pairs):
    return [list(p) for p in sorted(pairs, key=lambda p: (id_key(p[0]), id_key(p[1])))]


def document(a: Analysis, *, timing: bool = True) -> dict:
    """The analyze JSON document: ids as strings, every list sorted."""
    blocks = sorted(a.scene.all_blocks(), key=lambda b: id_key(b.id))
    doc = {
        "scene": a.scene.name,
        "profile": a.profile,
        "settings": settings_document(a),
        "model": a.model,
        "mu_max": stable_number(a.mu_max),
        "tolerance": stable_number(a.scene.tolerances.distance),
        "compliance": a.scene.compliance,
        "blocks": [{"id": b.id, "static": bool(b.static)} for b in blocks],
        "contacts": [
            {
                "a": c.a,
                "b": c.b,
                "type": c.type.value,
                "points": [[stable_number(v) for v in p] for p in c.p_WC],
                "normal": [stable_number(v) for v in c.n_W],
                "overlap": [stable_number(v) for v in c.overlap],
            }
            for c in a.contacts
        ],
        "act": _pairs(a.act),
        "supp": _pairs(a.supp.supp) if a.supp else [],
        "inconsistent": [{"block": t, "reason": r} for t, r in a.supp.inconsistent] if a.supp else [],
        "marginal": _pairs(a.supp.marginal) if a.supp else [],  # stays only by the tolerance: planned as a support
        "supp_detail": [
            {
                "supporter": d.supporter,
                "target": d.target,
                "supp": d.supp,
                "model": d.model,
                "decided_by": d.decided_by,
                "detail": d.detail,
                "marginal": d.marginal,
            }
            for d in a.supp.decisions
        ]
        if a.supp
        else [],
    }
    from relscene.relations.corridors import corridors_of

    doc["access"] = list(corridors_of(a.scene))
    doc["obstructs"] = {c: _pairs(p) for c, p in a.obstructs.items()}
    if a.friction_margin:
        doc["friction_margin"] = stable_number(a.friction_margin)
        doc["mu_supp"] = stable_number(a.mu_supp)
    if a.model == "elastic":
        doc["preload"] = a.preload
    if a.scene.uncertainty is not None:
        u = a.scene.uncertainty
        doc["uncertainty"] = {"position": stable_number(u.position), "angle_deg": stable_number(u.angle_deg)}
    if a.refine_poses is not None:  # the relations are of the refined poses, at this contact tolerance: here they are
        from relscene.relations.rotation import matrix_to_quat_wxyz

        doc["refine_poses"] = stable_number(a.refine_poses)
        doc["refined_poses"] = [
            {
                "id": b.id,
                "position": [stable_number(v) for v in b.p_WB],
                "quat_wxyz": [stable_number(v) for v in matrix_to_quat_wxyz(b.R_WB)],
            }
            for b in blocks
            if not b.static
        ]
    if a.supp_threshold is not None:  # sampled: supp holds p >= 0.5, the PDDL and plans p >= supp_threshold
        doc["supp"] = _pairs((z, x) for z, x, p in a.supp_probability if p >= 0.5)
        doc["supp_probability"] = [{"supporter": z, "target": x, "p": stable_number(p)} for z, x, p in a.supp_probability]
        doc["supp_threshold"] = stable_number(a.supp_threshold)
        doc["supp_planned"] = _pairs(a.supp.supp)
        doc["samples"] = a.sampling["samples"]
        doc["sample_redraws"] = a.sampling["redraws"]
        doc["sample_undecided"] = a.sampling["undecided"]  # (sample, pair) left out of p: the sample does not decide it
    if a.support_sets > 1:
        doc["support_sets"] = a.support_sets
        doc["supp_sets"] = [{"supporters": list(m), "target": x} for m, x in a.supp.sets] if a.supp else []
    if timing:
        doc["timing"] = {k: round(v, 6) for k, v in a.timing.items()}
    return doc


def settings_document(a: Analysis, checks=None) -> dict:
    """Every setting the relations were made with; given a plan's RemovalChecks, which of them it applied."""
    doc = {
        "model": a.model,
        "mu_max": stable_number(a.mu_max),
        "support_sets": a.support_sets,
        "friction_margin": stable_number(a.friction_margin),
    }
    sampled = a.supp_threshold is not None
    doc.update(pose_settings(a.sampling["samples"] if sampled else 0, a.sampling.get("seed"), a.supp_threshold, a.refine_poses))
    if checks is not None:
        doc.update(pile_check=checks.pile is not None, physics_check=checks.physics is not None)
    return doc


def pose_settings(samples: int, sample_seed, supp_threshold, refine_poses) -> dict:
    """The settings that camera poses added to the relations: P(SUPP)'s samples (none: 0), their seed and the p the
    plans take; the contact tolerance of refined poses (None: not refined)."""
    doc = {}
    if samples:
        doc.update(samples=samples, sample_seed=sample_seed, supp_threshold=stable_number(supp_threshold))
    if refine_poses is not None:
        doc["refine_poses"] = stable_number(refine_poses)
    return doc


def dumps(doc: dict) -> str:
    return json.dumps(doc, indent=1, ensure_ascii=False) + "\n"


def graph(a: Analysis):
    """The ACT/SUPP relation graph of an analysis."""
    blocks = [(b.id, b.static) for b in a.scene.all_blocks()]
    return relation_graph(blocks, a.act, a.supp.supp if a.supp else ())


def summary(a: Analysis) -> str:
    """A readable multi-line summary: contacts by type, relations, timings."""
    counts = Counter(c.type for c in a.contacts)
    lines = [
        f"scene {a.scene.name}: {len(a.scene.movable_ids)} movable blocks, {sum(b.static for b in a.scene.blocks)} static"
        + (", ground" if a.scene.ground_z is not None else ", no ground"),
        f"profile {a.profile}: {a.settings.describe()}",
        f"contacts: {len(a.contacts)} (" + ", ".join(f"{counts.get(t, 0)} {t.value}" for t in ContactType) + ")",
        "ACT (acting -> reacting): " + (", ".join(f"{x}->{y}" for x, y in _pairs(a.act)) or "none"),
    ]
    if a.supp is not None:
        mu = f"mu_max {a.mu_max:g}" + (f", decided with {a.mu_supp:g} (friction margin {a.friction_margin:g})" if a.friction_margin else "")
        # sampled: the pairs the plans take (p >= supp_threshold, the JSON's supp_planned), said so; the JSON's supp is p >= 0.5
        planned = f", p >= {a.supp_threshold:g} of P(SUPP), as the plans take them" if a.supp_threshold is not None else ""
        lines.append(
            f"SUPP (supporter -> supported, {a.model} model, {mu}{planned}): "
            + (", ".join(f"{z}->{x}" for z, x in _pairs(a.supp.supp)) or "none")
        )
        if a.supp_threshold is not None:
            lines.append(
                f"P(SUPP) from {a.sampling['samples']} pose samples: "
                + (", ".join(f"{z}->{x} {p:.2f}" for z, x, p in a.supp_probability if p > 0) or "none")
                + f" (the JSON's supp: p >= 0.5; supp_planned: p >= {a.supp_threshold:g})"
                + (f"; {a.sampling['undecided']} (sample, pair) questions undecided, left out of p" if a.sampling["undecided"] else "")
            )
        if a.support_sets > 1:
            lines.append(
                f"support sets (all of them -> supported, up to {a.support_sets}): "
                + (", ".join(f"{'+'.join(m)}->{x}" for m, x in a.supp.sets) or "none")
            )
        if a.supp.marginal:
            lines.append(
                "marginal (stays only by the tolerance; planned as a support): "
                + ", ".join(f"{z}->{x}" for z, x in _pairs(a.supp.marginal))
            )
        undecided = [d for d in a.supp.decisions if d.supp is None]
        if undecided:
            lines.append("undecided: " + ", ".join(f"{d.supporter}->{d.target}" for d in undecided))
        for t, reason in a.supp.inconsistent:
            lines.append(f"inconsistent {t}: {reason}")
    lines.append("timing: " + ", ".join(f"{k[:-2]} {v * 1000:.1f} ms" for k, v in a.timing.items()))
    return "\n".join(lines) + "\n"


def support_depth(a: Analysis) -> dict[str, int]:
    """Longest chain of SUPP edges ending at each movable block (0: no movable block supports it); a cycle counts once."""
    g = nx.DiGraph()
    g.add_nodes_from(a.scene.movable_ids)
    g.add_edges_from(a.supp.supp if a.supp else ())
    c = nx.condensation(g)
    depth_c = dict.fromkeys(c, 0)
    for n in nx.topological_sort(c):
        for m in c.successors(n):
            depth_c[m] = max(depth_c[m], depth_c[n] + 1)
    return {b: depth_c[n] for n, bs in nx.get_node_attributes(c, "members").items() for b in bs}

"""How firmly does the physics truth decide SUPP? Two measurements for issue 21 (docs/perception.md).

    python benchmarks/truth_sensitivity.py checks SCENES_DIR SEED...
    python benchmarks/truth_sensitivity.py variants SCENES_DIR VARIANTS SEED...

SCENES_DIR: an agreement run's scenes folder (piles missing there are generated,
their truths cached beside them as in `relscene bench agreement`); the piles are
the study's (seed s has 6 + (7 (s mod 100)) mod 25 blocks).

``checks``: for every movable pair (Z, X) in contact, X's motion without Z in
the truth's own set-up (physics.validate.physics_supp: X alone free, every
other block held) under physically neutral changes of the check: 2 s (the
truth), 4 s, the MuJoCo time step halved (2 s), and the thresholds 1 cm / 5 deg
halved and doubled (0.5 cm / 2.5 deg, 2 cm / 10 deg) on the 2 s motion. A pair
is *borderline* when one of those changes flips its verdict (a target that
moves with all its neighbours under a change is left out of that change, as the
truth leaves out its unstable targets). Prints, per pile and in total, the pairs,
the borderline ones, and the elastic model's (overlap pre-load, `--model
elastic` on the clean pile) false positives and negatives with their motions.

``variants``: physically valid piles near each clean pile. Each movable block is
moved as a camera would see it (relations.noise.uniform_draw at +-0.3 mm/0.1 deg,
+-1 mm/0.3 deg and +-3 mm/0.7 deg, rng seeded with (seed, level, k), the
perceived scenes' tolerance), then MuJoCo settles the pile with every movable
block free (World.settle, at most SETTLE_S: until every block is slower than
5 mm/s); level "settled" is the clean pile itself settled the same way (what
MuJoCo's own creep changes). VARIANTS draws per pile and level; each settled
variant whose contacts are within the clean pile's tolerance gets its physics
truth (physics_supp), cached beside the pile (.variant-LEVEL-J.json). Each is
compared with the clean truth (the reference) over the pairs both test: all of
them; those whose target X settled within the level's noise of its clean pose
(each axis within a, turned by at most d); and the *local* ones (X and every
block touching it within the noise). Also the elastic model (overlap pre-load,
exact on the settled poses) against the variant's own truth, and a ceiling (see
variants()). Deterministic: MuJoCo runs are bit-identical on repeat.
"""

from __future__ import annotations

import sys
from dataclasses import replace

import mujoco
import numpy as np

from relscene.physics.mjcf import TIMESTEP, specs_of
from relscene.physics.sim import World
from relscene.physics.validate import Thresholds, neighbour_pairs, physics_supp
from relscene.relations.cpsn import contact_network
from relscene.relations.errors import SceneError
from relscene.relations.loader import load_scene
from relscene.relations.noise import noise_tolerance, perturbed, uniform_draw
from relscene.relations.rotation import quat_wxyz_to_matrix
from relscene.relations.scene import id_key
from relscene.study import ensure_pile, ensure_truth

LEVELS = {"settled": (0.0, 0.0), "0.3mm-0.1deg": (0.0003, 0.1), "1mm-0.3deg": (0.001, 0.3), "3mm-0.7deg": (0.003, 0.7)}
SETTLE_S = 3.0
RELAX = (0, 0.01)  # quasi-static relaxation steps before the settling (0: none; 100 x 10 ms moved the clean piles more, by up to 5 mm)
MIN_VOTES = 3  # the ceiling counts a pair that the clean pile and at least two variants test (target within the noise)
CHECKS = ("2s", "4s", "dt/2", "0.5cm", "2cm")


def _pile(folder: str, s: int):
    n = 6 + ((s % 100) * 7) % 25
    path = ensure_pile(folder, n, s)
    return load_scene(path), ensure_truth(path)


def _elastic(scene) -> set:
    from relscene.analysis import analyze

    return set(analyze(scene, model="elastic", preload="overlap", jobs=1).supp.supp)


def _step(world: World, seconds: float, dt: float) -> None:
    mujoco.mj_step(world.model, world.data, nstep=int(round(seconds / dt)))


def motions(scene) -> dict:
    """(Z, X) -> {check: (metres, degrees)} and X -> {check: motion with every neighbour present}, for every pair."""
    pairs = neighbour_pairs(scene, contact_network(scene))
    by_target: dict[str, list[str]] = {}
    for z, x in pairs:
        by_target.setdefault(x, []).append(z)
    out, alone = {}, {}
    for x, zs in by_target.items():
        world = World(specs_of(scene, free={x}), scene.ground_z, scene.mu_max)
        start = world.poses([x])
        snap = world.snapshot()
        for dt, tag in ((TIMESTEP, "dt"), (TIMESTEP / 2, "dt/2")):
            world.model.opt.timestep = dt
            for z in [None, *zs]:
                world.restore(snap)
                world.restore_contacts()
                if z is not None:
                    world.remove(z)
                _step(world, 2.0, dt)
                got = {("2s" if tag == "dt" else "dt/2"): world.moved(start, [x])[x]}
                if tag == "dt":
                    _step(world, 2.0, dt)
                    got["4s"] = world.moved(start, [x])[x]
                (alone.setdefault(x, {}) if z is None else out.setdefault((z, x), {})).update(got)
        world.model.opt.timestep = TIMESTEP
    return out, alone


def verdicts(out: dict, alone: dict) -> dict:
    """(Z, X) -> {check: True (SUPP) / False / None (X unstable under that check)}."""
    base = Thresholds()
    ths = {"0.5cm": Thresholds(move_m=0.005, turn_deg=2.5), "2cm": Thresholds(move_m=0.02, turn_deg=10.0)}
    res = {}
    for (z, x), m in out.items():
        v = {}
        for c in ("2s", "4s", "dt/2"):
            v[c] = None if base.exceeded(alone[x][c]) else base.exceeded(m[c])
        for c, th in ths.items():
            v[c] = None if th.exceeded(alone[x]["2s"]) else th.exceeded(m["2s"])
        res[(z, x)] = v
    return res


def checks(folder: str, seeds) -> None:
    tot = {"pairs": 0, "supp": 0, "border": 0, "border_supp": 0, "flips": dict.fromkeys(CHECKS[1:], 0), "err": 0, "err_border": 0}
    errors = []
    per = {c: [0] * 7 for c in CHECKS}  # model TP/FP/FN and the 2 s truth's TP/FP/FN against each check's truth
    for s in seeds:
        scene, t = _pile(folder, s)
        truth = {tuple(p) for p in t["supp"]}
        kept = {tuple(p) for p in t["pairs"]}
        out, alone = motions(scene)
        v = verdicts(out, alone)
        mismatch = [p for p in kept if v[p]["2s"] != (p in truth)]
        assert not mismatch, f"seed {s}: the 2 s motions do not reproduce the cached truth at {mismatch}"
        pred = _elastic(scene) & kept
        border = {p for p in kept if any(v[p][c] is not None and v[p][c] != v[p]["2s"] for c in CHECKS[1:])}
        for c in CHECKS[1:]:
            tot["flips"][c] += sum(1 for p in kept if v[p][c] is not None and v[p][c] != v[p]["2s"])
        for c in CHECKS:
            for p in kept:
                if v[p][c] is None:
                    continue
                per[c][6] += 1
                for off, said in ((0, p in pred), (3, p in truth)):
                    per[c][off] += said and v[p][c]
                    per[c][off + 1] += said and not v[p][c]
                    per[c][off + 2] += v[p][c] and not said
        errs = sorted((pred - truth) | (truth - pred), key=lambda p: (id_key(p[1]), id_key(p[0])))
        tot["pairs"] += len(kept)
        tot["supp"] += len(truth)
        tot["border"] += len(border)
        tot["border_supp"] += len(border & truth)
        tot["err"] += len(errs)
        tot["err_border"] += len(border & set(errs))
        print(f"seed {s}: {len(kept)} pairs, {len(truth)} SUPP, {len(border)} borderline, {len(errs)} model errors", flush=True)
        for p in errs:
            m = out[p]
            kind = "FP" if p in pred else "FN"
            flips = [c for c in CHECKS[1:] if v[p][c] is not None and v[p][c] != v[p]["2s"]]
            unst = [c for c in CHECKS[1:] if v[p][c] is None]
            errors.append((s, p, kind, m, flips, unst))
            print(
                f"  {kind} Z={p[0]} X={p[1]}: 2s {m['2s'][0] * 1000:.1f} mm {m['2s'][1]:.2f} deg, 4s {m['4s'][0] * 1000:.1f} mm"
                f" {m['4s'][1]:.2f} deg, dt/2 {m['dt/2'][0] * 1000:.1f} mm {m['dt/2'][1]:.2f} deg;"
                f" alone {alone[p[1]]['2s'][0] * 1000:.2f} mm; flips: {','.join(flips) or '-'}"
                f"{'; unstable under ' + ','.join(unst) if unst else ''}",
                flush=True,
            )
    fp = sum(1 for e in errors if e[2] == "FP")
    print("| truth check | pairs | SUPP | 2 s truth against it: FP / FN, F1 | elastic (overlap) against it: TP / FP / FN, F1 |")
    print("| --- | ---: | ---: | --- | --- |")
    for c, q in per.items():
        print(f"| {c} | {q[6]} | {q[3] + q[5]} | {q[4]} / {q[5]}, {_f1(*q[3:6]):.3f} | {q[0]} / {q[1]} / {q[2]}, {_f1(*q[:3]):.3f} |")
    print(
        f"total: {tot['pairs']} pairs, {tot['supp']} SUPP, borderline {tot['border']}, flips per check {tot['flips']};"
        f" model errors {tot['err']} (FP {fp}, FN {tot['err'] - fp}), of them borderline {tot['err_border']}"
        f" (FP {sum(1 for e in errors if e[2] == 'FP' and e[4])}, FN {sum(1 for e in errors if e[2] == 'FN' and e[4])})"
    )
    bs, bn = tot["border_supp"], tot["border"] - tot["border_supp"]
    bfp = sum(1 for e in errors if e[2] == "FP" and e[4])
    bfn = sum(1 for e in errors if e[2] == "FN" and e[4])
    print(
        f"borderline: {bs} SUPP, {bn} not; right on every other pair and wrong on every borderline one:"
        f" F1 {_f1(tot['supp'] - bs, bn, bs):.3f}; the model's robust errors fixed, its borderline ones kept:"
        f" F1 {_f1(tot['supp'] - bfn, bfp, bfn):.3f}"
    )


def settle(scene, seconds: float = SETTLE_S):
    """The scene after MuJoCo settles it with every movable block free (poses read back; the rest unchanged)."""
    world = World(specs_of(scene), scene.ground_z, scene.mu_max)
    for _ in range(RELAX[0]):  # a perturbed pile is let down gently: no kinetic energy carried from one 10 ms to the next
        world.step(RELAX[1])
        world.data.qvel[:] = 0.0
    world.settle(seconds)
    blocks = []
    for b in scene.blocks:
        if b.static:
            blocks.append(b)
        else:
            p, q = world.pose(b.id)
            blocks.append(replace(b, R_WB=quat_wxyz_to_matrix(q), p_WB=p))
    return replace(scene, blocks=tuple(blocks))


def _offsets(a, b) -> dict:
    """Block id -> (largest per-axis displacement (m), turn (deg)) of each movable block between scenes a and b."""
    out = {}
    for x, y in zip(a.blocks, b.blocks, strict=True):
        if not x.static:
            c = (np.trace(x.R_WB.T @ y.R_WB) - 1) / 2
            out[x.id] = (float(np.abs(x.p_WB - y.p_WB).max()), float(np.degrees(np.arccos(np.clip(c, -1, 1)))))
    return out


def _neighbours(contacts) -> dict:
    out: dict[str, set] = {}
    for c in contacts:
        out.setdefault(c.a, set()).add(c.b)
        out.setdefault(c.b, set()).add(c.a)
    return out


def _score(ref: dict, other: dict, keep=None) -> tuple[int, int, int, int]:
    """(common pairs, TP, FP, FN) of other's SUPP against ref's over the pairs both keep (and keep(pair) allows)."""
    common = {tuple(p) for p in ref["pairs"]} & {tuple(p) for p in other["pairs"]}
    if keep is not None:
        common = {p for p in common if keep(p)}
    r = {tuple(p) for p in ref["supp"]} & common
    o = {tuple(p) for p in other["supp"]} & common
    return len(common), len(r & o), len(o - r), len(r - o)


def _f1(tp, fp, fn) -> float:
    return 2 * tp / (2 * tp + fp + fn) if tp + fp + fn else 1.0


def _add(acc: list, xs) -> None:
    for i, x in enumerate(xs):
        acc[i] += x


def variant(folder: str, clean, s: int, li: int, j: int) -> dict | None:
    """Variant j of level li of the clean pile of seed s (module docstring), its truth and the elastic model's SUPP on
    it; cached beside the pile as .variant-LEVEL-J.json. None when no draw or no settled pose is within the tolerance."""
    import json
    import os

    from relscene.files import write_atomic
    from relscene.study import pile_path

    lv, (a, d) = list(LEVELS.items())[li]
    n = 6 + ((s % 100) * 7) % 25
    where = pile_path(folder, n, s)[: -len(".yaml")] + f".variant-{lv}-{j}.json"
    if os.path.exists(where):
        with open(where, encoding="utf-8") as f:
            return json.load(f)
    doc = None
    drawn = clean
    if a:
        try:
            drawn, _ = perturbed(clean, np.random.default_rng([s, li, j]), uniform_draw(a, d), tolerance=noise_tolerance(clean, a, d))
        except SceneError:
            drawn = None
    if drawn is not None:
        v = settle(replace(drawn, tolerances=clean.tolerances))
        off = _offsets(v, clean)
        try:
            contacts = contact_network(v)
        except SceneError:
            contacts = None
        if contacts is not None:
            pt = physics_supp(v, contacts)
            doc = {
                "offset": {b: list(o) for b, o in sorted(off.items())},
                "neighbours": {b: sorted(x) for b, x in sorted(_neighbours(contacts).items())},
                "pairs": [list(p) for p in pt.pairs],
                "supp": sorted(list(p) for p in pt.supp),
                "elastic": sorted(list(p) for p in _elastic(v)),
            }
    write_atomic(where, json.dumps(doc, sort_keys=True) + "\n")
    return doc


def _majority(members: list[dict]) -> tuple[dict, int]:
    """The majority verdict (a tie counts as SUPP) of the pairs that at least MIN_VOTES members test, and the ties."""
    votes: dict[tuple, list[int]] = {}
    for m in members:
        sup = m["supp"]
        for p in m["pairs"]:
            votes.setdefault(p, [0, 0])[p in sup] += 1
    votes = {p: v for p, v in votes.items() if sum(v) >= MIN_VOTES}
    ties = sum(1 for no, yes in votes.values() if no == yes)
    return {p: yes >= no for p, (no, yes) in votes.items()}, ties


def variants(folder: str, k: int, seeds) -> None:
    """See the module docstring. Per level: each variant's truth against the clean truth over every common pair, over
    the pairs whose target X settled within the noise ("target within"), and over the *local* pairs (X and every block
    touching X, in the clean pile or the variant, within the noise: SUPP(Z, X) depends on those poses only). A variant
    is *whole* when every movable block settled within the noise. The ceiling: an observer that cannot tell the clean
    pile from its variants can do no better, pair by pair, than their majority; its F1 against each member's truth
    (the clean pile and the level's variants; over the target-within pairs that MIN_VOTES members test), micro-averaged
    over the members."""
    zero = {"drawn": 0, "used": 0, "whole": 0, "all": [0] * 4, "target": [0] * 4, "local": [0] * 4, "own": [0] * 3,
            "ceiling": [0] * 4, "ties": 0}  # fmt: skip
    tot = {lv: {key: (list(v) if isinstance(v, list) else v) for key, v in zero.items()} for lv in LEVELS}
    for s in seeds:
        clean, t = _pile(folder, s)
        near = {b: set(x) for b, x in _neighbours(contact_network(clean)).items()}
        cm = {"pairs": {tuple(p) for p in t["pairs"]}, "supp": {tuple(p) for p in t["supp"]}}
        for li, (lv, (a, d)) in enumerate(LEVELS.items()):
            acc = tot[lv]
            members = [cm]
            for j in range(1 if a == 0 else k):
                acc["drawn"] += 1
                doc = variant(folder, clean, s, li, j)
                if doc is None:
                    print(f"seed {s} {lv} #{j}: no draw or settled pose within the tolerance, not used", flush=True)
                    continue
                acc["used"] += 1
                off = {b: tuple(o) for b, o in doc["offset"].items()}
                within = {b for b, o in off.items() if a == 0 or (o[0] <= a + 1e-12 and o[1] <= d + 1e-9)}
                vn = {b: set(x) for b, x in doc["neighbours"].items()}

                def local(p, vn=vn, within=within, near=near, off=off):
                    x = p[1]
                    return ({x} | near.get(x, set()) | vn.get(x, set())) & set(off) <= within

                every, tgt, loc = _score(t, doc), _score(t, doc, lambda p, w=within: p[1] in w), _score(t, doc, local)
                _add(acc["all"], every)
                _add(acc["target"], tgt)
                _add(acc["local"], loc)
                acc["whole"] += len(within) == len(off)
                vs, pred, own = {tuple(p) for p in doc["supp"]}, {tuple(p) for p in doc["elastic"]}, {tuple(p) for p in doc["pairs"]}
                m = (len(pred & vs & own), len((pred & own) - vs), len(vs - pred))
                _add(acc["own"], m)
                members.append({"pairs": {p for p in own if p[1] in within}, "supp": vs})
                dp, dd = max(o[0] for o in off.values()), max(o[1] for o in off.values())
                print(
                    f"seed {s} {lv} #{j}: settled {dp * 1000:.3f} mm, {dd:.3f} deg at most, {len(within)}/{len(off)} blocks within;"
                    f" all {every[0]} pairs: FP {every[2]} FN {every[3]}; target within {tgt[0]}: FP {tgt[2]} FN {tgt[3]};"
                    f" local {loc[0]}: FP {loc[2]} FN {loc[3]}; elastic vs own truth {m}",
                    flush=True,
                )
            if a and len(members) > 1:
                vote, ties = _majority(members)
                acc["ties"] += ties
                for mb in members:
                    sc = [p for p in mb["pairs"] if p in vote]
                    _add(acc["ceiling"], (len(sc), sum(vote[p] and p in mb["supp"] for p in sc),
                                          sum(vote[p] and p not in mb["supp"] for p in sc),
                                          sum(not vote[p] and p in mb["supp"] for p in sc)))  # fmt: skip
    print(
        "| variants | drawn | used | whole pile within | all pairs | FP / FN, F1 | target within: pairs | FP / FN, F1 |"
        " local: pairs | FP / FN, F1 | ceiling: member pairs | FP / FN, F1 (ties) | elastic vs the variant's own truth |"
    )
    print("| --- | ---: | ---: | ---: | ---: | --- | ---: | --- | ---: | --- | ---: | --- | --- |")
    for lv, acc in tot.items():
        rows = [acc["all"], acc["target"], acc["local"]]
        cells = " | ".join(f"{n} | {fp} / {fn}, {_f1(tp, fp, fn):.3f}" for n, tp, fp, fn in rows)
        n, tp, fp, fn = acc["ceiling"]
        ceiling = f"{n} | {fp} / {fn}, {_f1(tp, fp, fn):.3f} ({acc['ties']})" if n else "- | -"
        own = acc["own"]
        print(
            f"| {lv} | {acc['drawn']} | {acc['used']} | {acc['whole']} | {cells} | {ceiling} |"
            f" {own[0]} / {own[1]} / {own[2]}, {_f1(*own):.3f} |"
        )


if __name__ == "__main__":
    if sys.argv[1] == "checks":
        checks(sys.argv[2], [int(x) for x in sys.argv[3:]])
    elif sys.argv[1] == "variants":
        variants(sys.argv[2], int(sys.argv[3]), [int(x) for x in sys.argv[4:]])
    else:
        sys.exit(__doc__)

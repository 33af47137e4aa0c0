"""Equilibrium problems of target blocks, built from the CPSN and ACT relations (paper III-C).

A target block X has unit weight at its centroid. Each neighbour Y contributes
one *force group* with one force point per contact point (polygon vertices,
segment end points or the single point). Units: forces in multiples of X's
weight, lengths in metres, torques about X's centroid.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from relscene.relations.contacts import Contact
from relscene.relations.scene import Scene, id_key


class GroupKind(StrEnum):
    """How the paper models a force group (its cases a, b, c)."""

    X_ACTS = "x-acts"  # (a) X acts on Y: normal + bounded friction, one friction angle per group
    Y_ACTS = "y-acts"  # (b) Y acts on X: a vertical weight (0, 0, -w) per point
    NO_ACT = "no-act"  # (c) vertical separating plane: horizontal normal forces only (ray_direction)


KINDS = (GroupKind.X_ACTS, GroupKind.Y_ACTS, GroupKind.NO_ACT)  # by GroupTable.code
KIND_CODE = {k: i for i, k in enumerate(KINDS)}


@dataclass(frozen=True, eq=False)
class ForceGroup:
    """Forces neighbour ``other`` may exert on the target.

    r : (k, 3) float, force points relative to the target's centroid (m)
    n : (3,) float, unit normal of the separating plane pointing into the target
    removable : bool, whether ``other`` is movable (static blocks are never removed)
    preload : (k,) float, the push at each point before the target moves, in
        multiples of the target's weight: from the contact's overlap (the scene's
        compliance), or from the pile's equilibrium (solvers.assembly.pile_load);
        zeros when neither is asked for
    preload_t : (k, 3) float or None, the tangential force at each point before the
        target moves (pile equilibrium only), target weights, in the world
    """

    other: str
    kind: GroupKind
    r: np.ndarray
    n: np.ndarray
    removable: bool
    preload: np.ndarray
    preload_t: np.ndarray | None = None


@dataclass(frozen=True, eq=False)
class TargetProblem:
    """Everything the equilibrium programs of one target need; picklable for worker processes.

    scale : float, the target's half diagonal (m); torques are divided by it so
        that force and torque residuals share one tolerance.
    """

    target: str
    groups: tuple[ForceGroup, ...]
    scale: float

    @functools.cached_property
    def removable(self) -> tuple[str, ...]:
        """The movable neighbours, in group order (asked for every question of the target: computed once)."""
        return tuple([g.other for g in self.groups if g.removable])

    @functools.cached_property
    def others(self) -> tuple[str, ...]:
        """The neighbour of each group, in group order."""
        return tuple([g.other for g in self.groups])

    def points(self, i: int) -> np.ndarray:
        """(k, 3) group i's force points (its r)."""
        return self.groups[i].r


@dataclass(frozen=True, eq=False)
class GroupTable:
    """The force groups of many targets as arrays, rows in (target, neighbour id, contact) order (target_problems).

    The columns a question of geometry's rules reads (solvers.geometry._table_flags), for all groups at once;
    the ForceGroup objects are made only for the targets a program is solved for (TableProblem.groups).
    other : neighbour ids (g,); code : (g,) int, the GroupKind (KINDS[code]);
    n : (g, 3) normals into the target; removable : (g,) bool; start, end : (g,) int, each group's rows of
    R (m, 3), its force points about the target's centroid, and of L (m,), their pre-load.
    """

    other: list
    code: np.ndarray
    n: np.ndarray
    removable: np.ndarray
    start: np.ndarray
    end: np.ndarray
    R: np.ndarray
    L: np.ndarray


class TableProblem(TargetProblem):
    """A TargetProblem whose groups are rows lo:hi of a GroupTable, made into ForceGroups when first asked for.

    Equal to the TargetProblem of the same groups for every use; pickled as that TargetProblem (a worker
    process receives its target's groups, not the whole table).
    """

    def __reduce__(self):
        return (TargetProblem, (self.target, self.groups, self.scale))

    @functools.cached_property
    def groups(self) -> tuple[ForceGroup, ...]:
        t, lo, hi, new, out = self.table, self.lo, self.hi, object.__new__, []
        columns = (t.other[lo:hi], t.code[lo:hi].tolist(), t.start[lo:hi].tolist(), t.end[lo:hi].tolist(), t.removable[lo:hi].tolist())
        rows = zip(*columns, strict=True)
        for i, (other, code, s, e, removable) in enumerate(rows, lo):
            g = new(ForceGroup)  # the fields the dataclass __init__ would set, no checks
            g.__dict__.update(other=other, kind=KINDS[code], r=t.R[s:e], n=t.n[i], removable=removable, preload=t.L[s:e], preload_t=None)
            out.append(g)
        return tuple(out)

    @functools.cached_property
    def removable(self) -> tuple[str, ...]:
        t = self.table
        return tuple([o for o, r in zip(t.other[self.lo : self.hi], t.removable[self.lo : self.hi].tolist(), strict=True) if r])

    @functools.cached_property
    def others(self) -> tuple[str, ...]:
        return tuple(self.table.other[self.lo : self.hi])

    def points(self, i: int) -> np.ndarray:
        t = self.table
        return t.R[int(t.start[self.lo + i]) : int(t.end[self.lo + i])]


def _table_problem(target: str, scale: float, table: GroupTable, lo: int, hi: int) -> TableProblem:
    p = object.__new__(TableProblem)
    p.__dict__.update(target=target, scale=scale, table=table, lo=lo, hi=hi)
    return p


DOWN = np.array([0.0, 0.0, -1.0])


def ray_direction(g: ForceGroup) -> np.ndarray:
    """(3,) the direction of the one force per point of a case-(b) or case-(c) group (a ray, fn >= 0).

    Case (b), Y acts on X: straight down. Case (c), no ACT: the plane counts as
    vertical (Proposition 1 with relations.tolerances' vertical_deg), and the
    paper's push across a plane perpendicular to the ground is horizontal: the
    plane normal with its vertical part taken out. Taking the tilted normal
    instead lets two side neighbours whose faces lean by a hundredth of a degree
    wedge a carton up with pushes of a thousand weights (docs/method.md,
    "Pushes across vertical planes"): a lift no camera sees.
    """
    if g.kind == GroupKind.Y_ACTS:
        return DOWN
    h = np.array([g.n[0], g.n[1], 0.0])
    return h / math.hypot(g.n[0], g.n[1])


# Gap springs (an experiment, off: docs/perception.md, "Anatomy of the elastic model's errors"). None: a point open
# by a gap within the tolerance starts unloaded, a spring from a closed gap (what is measured everywhere). A number g
# (m): a point open by more than g starts at -gap / compliance, so it pushes only once the target has moved into it.
GAP_SPRINGS: float | None = None


def preload_of(c: Contact, compliance: float | None) -> np.ndarray:
    """Per-point pre-load (target weights): each point a spring of stiffness 1 / compliance, pressed by its overlap."""
    if not compliance:
        return np.zeros(len(c.p_WC))
    return _pressed(c.overlap) / compliance


def _pressed(overlap: np.ndarray) -> np.ndarray:
    """The overlap a point's spring starts with (GAP_SPRINGS): the overlap where it is > 0, else 0 or the gap."""
    if GAP_SPRINGS is None:
        return np.maximum(overlap, 0.0)
    return np.where(overlap < -GAP_SPRINGS, overlap, np.maximum(overlap, 0.0))


def _kind(x: str, y: str, acts: set) -> GroupKind:
    """How the group of y's forces on target x is modelled: by who acts on whom (paper III-C, cases a-c)."""
    return _kinds([x], [y], acts)[0]


def _kinds(xs, ys, acts: set) -> list[GroupKind]:
    """_kind of each (x, y) of xs and ys, in one comprehension (the vectorised build's groups, no call per group)."""
    X, Y, NO = GroupKind.X_ACTS, GroupKind.Y_ACTS, GroupKind.NO_ACT
    return [X if (x, y) in acts else (Y if (y, x) in acts else NO) for x, y in zip(xs, ys, strict=True)]


def target_problems(scene: Scene, contacts: tuple[Contact, ...], act, preload: str = "overlap", load=None) -> tuple[TargetProblem, ...]:
    """One TargetProblem per movable block, groups sorted by neighbour id.

    preload: "overlap" (overlap / compliance, where the scene gives one), "none",
    or "equilibrium": the forces of load (solvers.assembly.PileLoad), the
    pile's own compliant equilibrium, normal and tangential.

    The force points of all contacts are shifted to their targets' centroids in
    one numpy operation per side; the groups are rows of one GroupTable, each
    a slice of them (target_problems_reference builds them one contact at a
    time), and a target's ForceGroups are made only when asked for
    (TableProblem): geometry's rules read the table's columns, and most targets
    are decided by them alone. The groups are ordered by one lexsort over
    integer ranks of the ids, not sorted per target, and their kinds looked up
    once per contact.
    """
    if preload == "equilibrium" and load is None:
        raise ValueError("the equilibrium pre-load needs the pile's load")
    if preload == "equilibrium" or not contacts:
        return target_problems_reference(scene, contacts, act, preload, load)
    acts = set(act)
    movable = scene.movable_ids
    n = len(contacts)
    A, B = [c.a for c in contacts], [c.b for c in contacts]
    counts = np.array([len(c.p_WC) for c in contacts], dtype=int)
    ends = np.cumsum(counts)
    P = np.concatenate([c.p_WC for c in contacts])  # (m, 3) every contact point
    N = np.array([c.n_W for c in contacts], dtype=float).reshape(-1, 3)  # (n, 3)
    m = len(P)
    compliance = scene.compliance if preload == "overlap" else None
    if compliance:
        o = np.concatenate([c.overlap for c in contacts])
        push = _pressed(o) / compliance
    else:
        push = np.zeros(m)
    # every id once: its index, and by index its rank among the id keys, its target number (-1: static) and its centroid
    index: dict[str, int] = {}
    ia = [index.setdefault(x, len(index)) for x in A]
    ib = [index.setdefault(x, len(index)) for x in B]
    ids = list(index)
    keys = [id_key(i) for i in ids]
    distinct = sorted(set(keys))
    at_rank = dict(zip(distinct, range(len(distinct)), strict=True))
    rank = np.array([at_rank[k] for k in keys], dtype=int)
    target_of = {bid: i for i, bid in enumerate(movable)}
    number = np.array([target_of.get(x, -1) for x in ids], dtype=int)  # every block but a movable one is static
    centre = np.array([scene.block(x).p_WB if t >= 0 else np.zeros(3) for x, t in zip(ids, number.tolist(), strict=True)]).reshape(-1, 3)
    # side 0: target a, neighbour b (normal into a: -n); side 1: target b, neighbour a (n); rows k and n + k of the sides
    side_x, side_y = np.array(ia + ib, dtype=int), np.array(ib + ia, dtype=int)  # (2n,) the target's and the neighbour's index
    R = np.concatenate([P, P]) - np.repeat(centre[side_x], np.concatenate([counts, counts]), axis=0)
    L = np.concatenate([push, push])
    starts2 = np.concatenate([ends - counts, ends - counts + m])
    ends2 = np.concatenate([ends, ends + m])
    # the paper's case of each side: (a, b) in ACT makes side 0 x-acts and side 1 y-acts, (b, a) the other way round
    ab = np.array([(a, b) in acts for a, b in zip(A, B, strict=True)], dtype=bool)
    ba = np.array([(b, a) in acts for a, b in zip(A, B, strict=True)], dtype=bool)
    code = np.concatenate([np.where(ab, 0, np.where(ba, 1, 2)), np.where(ba, 0, np.where(ab, 1, 2))])
    target = number[side_x]
    # groups in (target, neighbour's id key, contact) order: each target's groups together, sorted by neighbour id
    # as the reference's stable sort of the contact-ordered groups leaves them; ids of equal keys share a rank
    keep = np.flatnonzero(target >= 0)
    order = keep[np.lexsort((keep % n, rank[side_y[keep]], target[keep]))]
    per_target = np.bincount(target[keep], minlength=len(movable)).tolist()
    neighbour = side_y[order]
    table = GroupTable(
        other=np.array(ids, dtype=object)[neighbour].tolist(),
        code=code[order],
        n=np.concatenate([-N, N])[order],
        removable=number[neighbour] >= 0,
        start=starts2[order],
        end=ends2[order],
        R=R,
        L=L,
    )
    out, k = [], 0
    for x, c in zip(movable, per_target, strict=True):
        out.append(_table_problem(x, float(np.linalg.norm(scene.block(x).half)), table, k, k + c))
        k += c
    return tuple(out)


def target_problems_reference(
    scene: Scene, contacts: tuple[Contact, ...], act, preload: str = "overlap", load=None
) -> tuple[TargetProblem, ...]:
    """target_problems one contact at a time: the reference the tests compare the vectorised build with.

    preload: "overlap" (overlap / compliance, where the scene gives one), "none",
    or "equilibrium": the forces of load (solvers.assembly.PileLoad), the
    pile's own compliant equilibrium, normal and tangential.
    """
    if preload == "equilibrium" and load is None:
        raise ValueError("the equilibrium pre-load needs the pile's load")
    acts = set(act)
    static = scene.static_ids
    by_target: dict[str, list[ForceGroup]] = {bid: [] for bid in scene.movable_ids}
    for k, c in enumerate(contacts):
        for x, y, into_x in ((c.a, c.b, -c.n_W), (c.b, c.a, c.n_W)):
            if x not in by_target:
                continue
            tangential = None
            if preload == "equilibrium":
                f = (load.forces[k] if x == c.b else -load.forces[k]) / load.weight[x]  # on x, in x's weights
                normal = f @ into_x
                push, tangential = np.maximum(normal, 0.0), f - normal[:, None] * into_x[None]
            else:
                push = preload_of(c, scene.compliance if preload == "overlap" else None)
            kind = _kind(x, y, acts)
            p = scene.block(x).p_WB
            by_target[x].append(ForceGroup(y, kind, c.p_WC - p, into_x, y not in static, push, tangential))
    out = []
    for x in scene.movable_ids:
        groups = sorted(by_target[x], key=lambda g: id_key(g.other))
        out.append(TargetProblem(x, tuple(groups), float(np.linalg.norm(scene.block(x).half))))
    return tuple(out)

"""How SUPP decisions are made: one tolerance on both paths, marginal stays, the Ipopt path, and the certificates
against an independent polygonal-cone LP (scipy's HiGHS) over random walls and piles."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from conftest import EXAMPLES, ROOT, box, scene
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from scipy.optimize import linprog

from relscene.analysis import analyze
from relscene.planning import task_of
from relscene.relations.act import act_relations
from relscene.relations.cpsn import contact_network
from relscene.relations.errors import SceneError
from relscene.relations.loader import load_scene
from relscene.solvers.conic import ConicProgram, Status, _basis, coherent_friction, residual
from relscene.solvers.directions import aligned_forces, sector_search
from relscene.solvers.paper import PaperProgram
from relscene.solvers.problem import GroupKind, target_problems
from relscene.solvers.supp import decide_target
from relscene.solvers.tolerances import MARGINAL_TOL, RESIDUAL_TOL
from relscene.wall import wall_scene

DATA = ROOT / "tests" / "data"
TAN20 = math.tan(math.radians(20))


def problems(sc):
    cs = contact_network(sc)
    return {p.target: p for p in target_problems(sc, cs, act_relations(cs, sc.tolerances))}


def ramp_crate():
    return problems(load_scene(EXAMPLES / "chocked-on-ramp.yaml"))["X"]


# -- one tolerance on both paths ------------------------------------------------------------------------


@pytest.mark.parametrize("delta", [1e-7, 3e-7, 1e-6, 3e-6])
def test_near_the_friction_limit_both_paths_give_one_answer(delta):
    """The crate X on the 20 deg ramp, its chock Z removed, with mu_max = tan 20 deg (1 - delta).

    Alone on the ramp X needs a contact force straight up (its weight), which lies in the friction cone
    around the ramp's normal only if mu >= tan 20. With mu short of tan 20 by delta (relative), the
    vertical lies outside the cone by eps = 20 deg - atan(mu) ~ cos^2 20 * tan 20 * delta = sin 20 cos 20
    delta (radians). The cone's edge e = (sin eps, cos eps) (x uphill, z up) reaches (0, 1) to within
    max(t sin eps, 1 - t cos eps), least for t = 1 / (sin eps + cos eps): eps / (1 + eps) ~ eps. So the
    best forces leave a residual of about sin 20 cos 20 delta = 0.321 delta weights: within RESIDUAL_TOL =
    1e-6 for delta up to 3.1e-6, while exactly the relaxation is infeasible. Both paths must say: X stays,
    marginal. (The reviewer's case is delta = 1e-7: mu_max 0.3639699.)
    """
    X = ramp_crate()
    mu = TAN20 * (1 - delta)
    best = math.sin(math.radians(20)) * math.cos(math.radians(20)) * delta  # the residual the shortfall leaves, derived above
    assert best <= RESIDUAL_TOL
    assert ConicProgram(X, "relaxation", mu).solve(frozenset(["Z"])).status == Status.INFEASIBLE  # exactly: no
    decision = {d.supporter: d for d in decide_target(X, "paper", mu).decisions}["Z"]
    assert (decision.supp, decision.decided_by, decision.marginal) == (False, "certificate", True)
    cold = PaperProgram(X, mu).solve(frozenset(["Z"]))  # Ipopt, cold, on the paper's program
    assert cold.feasible is True and cold.marginal is True
    assert cold.residual == pytest.approx(best, rel=0.01)  # Ipopt's best residual is the shortfall, bounds re-checked
    cone = {d.supporter: d for d in decide_target(X, "cone", mu).decisions}["Z"]
    assert (cone.supp, cone.marginal) == (False, True)


@pytest.mark.parametrize("delta", [5e-6, 1e-4])
def test_beyond_the_tolerance_both_paths_say_it_falls(delta):
    X = ramp_crate()
    mu = TAN20 * (1 - delta)
    assert math.sin(math.radians(20)) * math.cos(math.radians(20)) * delta > RESIDUAL_TOL  # beyond the tolerance (see above)
    decision = {d.supporter: d for d in decide_target(X, "paper", mu).decisions}["Z"]
    assert (decision.supp, decision.decided_by, decision.marginal) == (True, "certificate", False)
    assert PaperProgram(X, mu).solve(frozenset(["Z"])).feasible is False


def test_with_friction_to_spare_nothing_is_marginal():
    X = ramp_crate()
    decision = {d.supporter: d for d in decide_target(X, "paper", TAN20 * 1.01).decisions}["Z"]
    assert (decision.supp, decision.marginal) == (False, False)
    assert PaperProgram(X, TAN20 * 1.01).solve(frozenset(["Z"])).residual < MARGINAL_TOL


def test_a_marginal_stay_is_planned_as_a_support(tmp_path):
    """At mu_max = tan 20 (1 - 1e-6) each crate stays without the other only by the tolerance (residual
    0.321e-6, see above; X pushing on Z doubles Z's shortfall as observed, 0.64e-6, still within it).
    No SUPP is decided, but the planner keeps both as supports: neither is removed first."""
    sc = replace(load_scene(EXAMPLES / "chocked-on-ramp.yaml"), mu_max=TAN20 * (1 - 1e-6))
    a = analyze(sc, jobs=1)
    assert a.supp.supp == () and a.supp.inconsistent == () and a.supp.marginal == (("X", "Z"), ("Z", "X"))
    assert set(task_of(a, ()).supp) == {("X", "Z"), ("Z", "X")}
    assert not set(task_of(analyze(replace(sc, mu_max=TAN20 * 1.01), jobs=1), ()).supp)  # with friction to spare: none


def test_a_marginal_stay_is_planned_as_a_support_on_a_terminal_and_in_a_session():
    """The same scene decided in parts under a progress bar (what a terminal gets) and by a Session: the parts'
    merge kept the decisions but dropped their marginal pairs, so a plan made on a terminal or after a pick could
    take either crate first (both stay without the other only by the tolerance, see above)."""
    from relscene.session import Session

    sc = replace(load_scene(EXAMPLES / "chocked-on-ramp.yaml"), mu_max=TAN20 * (1 - 1e-6))
    both = {("X", "Z"), ("Z", "X")}
    on_terminal = analyze(sc, jobs=1, progress=True)
    assert set(on_terminal.supp.marginal) == both and set(task_of(on_terminal, ()).supp) == both
    assert on_terminal.supp == analyze(sc, jobs=1).supp
    session = Session(sc, jobs=1).analysis()
    assert set(session.supp.marginal) == both and set(task_of(session, ()).supp) == both


def test_ids_of_equal_keys_keep_the_blocks_order_whatever_the_workers():
    """ "b1" and "b01" have one sort key, and sorts keep such ids in the blocks' order (tests/test_vectorised.py). SUPP
    decided in worker processes met the targets in its chunks' order (jobs=2 deals the 11 targets out to 8 chunks, so
    b01, the 9th, came back in the first chunk, before b1, the 8th) and wrote them the other way round from one
    process. Ten boxes 0.1 m apart on one base Z: each stands on Z alone (SUPP(Z, box)), Z needs none of them."""
    ids = ["a1", "a2", "a3", "a4", "a5", "a6", "b1", "b01", "c", "d"]
    boxes = [box(b, [0.3, 0.3, 0.3], [-1.8 + 0.4 * i, 0.0, 0.55]) for i, b in enumerate(ids)]
    sc = scene(box("Z", [4.0, 0.4, 0.4], [0.0, 0.0, 0.2]), *boxes)
    one, two = analyze(sc, model="cone", jobs=1), analyze(sc, model="cone", jobs=2)
    assert one.supp.supp == two.supp.supp == tuple(("Z", x) for x in ids)
    assert one.supp.decisions == two.supp.decisions


def test_ipopt_residual_rechecks_the_friction_bounds():
    """A solution found with mu_max = tan 20 (1 + 1e-3) judged with mu_max = tan 20 (1 - 1e-3).

    Its frictions sum to sin 20 and its normal forces to cos 20 (X alone on the ramp), so
    sum_j (ft_j - mu fn_j) = cos 20 (tan 20 - mu) = 3.4e-4 over 4 points: one point exceeds its bound by
    at least 8.5e-5 weights, which the residual must count although the equations balance.
    """
    X = ramp_crate()
    loose = PaperProgram(X, TAN20 * (1 + 1e-3))
    found = loose.solve(frozenset(["Z"]))
    assert found.feasible is True and found.solution is not None
    tight = PaperProgram(X, TAN20 * (1 - 1e-3))
    shortfall = math.cos(math.radians(20)) * TAN20 * 1e-3 / 4  # cos 20 (tan 20 - mu) over 4 points
    assert shortfall == pytest.approx(8.55e-5, rel=1e-2)
    assert tight.residual(found.solution) >= shortfall * 0.999
    assert float(np.abs(np.array(tight.residual_fn(found.solution[: len(tight.lbx)]))).max()) <= RESIDUAL_TOL  # balanced


# -- the Ipopt path ---------------------------------------------------------------------------------------


def _check_paper_witness(program: PaperProgram, x: np.ndarray, removed: frozenset[str]) -> float:
    """Verify x solves the paper's program, from its variables; returns the residual (independent sums)."""
    mu_max = program.mu_max
    F = np.array([0.0, 0.0, -1.0])
    tau = np.zeros(3)
    for g, ia, points in program.layout:
        if g.kind == GroupKind.X_ACTS:
            e1, e2 = _basis(g.n)
            t = math.cos(x[ia]) * e1 + math.sin(x[ia]) * e2  # one friction direction for the whole group
            assert abs(t @ g.n) < 1e-12 and abs(np.linalg.norm(t) - 1) < 1e-12
            for r, (i_fn, i_ft, _) in zip(g.r, points, strict=True):
                fn, ft = x[i_fn], x[i_ft]
                assert fn >= -1e-12 and ft >= -1e-12 and ft <= mu_max * fn + 1e-9
                if g.other in removed:
                    assert fn == 0 and ft == 0
                f = fn * g.n + ft * t
                F, tau = F + f, tau + np.cross(r, f)
        else:
            d = np.array([0.0, 0.0, -1.0]) if g.kind == GroupKind.Y_ACTS else _horizontal(g.n)
            for r, (i_f,) in zip(g.r, points, strict=True):
                assert x[i_f] >= -1e-12 and (g.other not in removed or x[i_f] == 0)
                F, tau = F + x[i_f] * d, tau + np.cross(r, x[i_f] * d)
    return float(np.abs(np.concatenate([F, tau / program.problem.scale])).max())


def _horizontal(n: np.ndarray) -> np.ndarray:
    """Case (c)'s push: across a plane that counts as vertical, the normal's horizontal part, made unit."""
    h = np.array([n[0], n[1], 0.0])
    return h / np.linalg.norm(h)


def _check_paper_forces(problem, forces: dict, mu_max: float, removed: frozenset[str]) -> float:
    """Verify per-point forces lie in the paper's sets, from the forces alone; returns the residual (independent sums).

    Case (a): normal part >= 0, every point's tangential part a non-negative multiple of one unit vector per group,
    its length at most mu_max times the normal part; (b): straight down; (c): along the normal's horizontal part, pushing.
    """
    F = np.array([0.0, 0.0, -1.0])
    tau = np.zeros(3)
    for g in problem.groups:
        f = forces.get(g.other)
        if f is None:
            continue
        assert g.other not in removed
        fn = f @ g.n
        assert (fn >= -1e-12).all()
        if g.kind == GroupKind.X_ACTS:
            t = f - np.outer(fn, g.n)
            lengths = np.linalg.norm(t, axis=1)
            assert (lengths <= mu_max * fn + 1e-12).all()
            u = t[int(np.argmax(lengths))] / max(lengths.max(), 1e-300)
            assert np.allclose(t, np.outer(t @ u, u), atol=1e-12) and (t @ u >= -1e-12).all()  # one direction per group
        else:
            d = np.array([0.0, 0.0, -1.0]) if g.kind == GroupKind.Y_ACTS else _horizontal(g.n)
            assert np.allclose(f, np.outer(f @ d, d), atol=1e-12) and (f @ d >= -1e-12).all()
        F, tau = F + f.sum(axis=0), tau + np.cross(g.r, f).sum(axis=0)
    return float(np.abs(np.concatenate([F, tau / problem.scale])).max())


@pytest.mark.parametrize("name,target,supporter", [("ipopt-path-a", "9", "8"), ("ipopt-path-b", "13", "6")])
def test_fixed_friction_directions_certify_where_the_relaxation_is_not_coherent(name, target, supporter):
    """Where the relaxation balances the target with one group's friction in several directions, the relaxation with
    each group's friction fixed to its resultant direction (conic.aligned_forces) has a solution, which lies in the
    paper's sets (checked here from the forces): the pair is certified and Ipopt never runs. Before, these two
    questions took Ipopt 1 run each (the second 251 iterations, 60-180 ms in bench fig6). Ipopt on the paper's
    program, warm-started from those forces, returns a solution that lies in the paper's sets, and the independent
    outer LP agrees. (Warm-started from the relaxation's coherent forces instead, Ipopt's answer on path b flips to
    Infeasible_Problem_Detected when group 7's normal turns by 3e-7 rad, as making case (c)'s push horizontal did:
    which start Ipopt needs is no property of the certificate.)"""
    sc = load_scene(DATA / f"{name}.yaml")
    problem = problems(sc)[target]
    removed = frozenset([supporter])
    rel = ConicProgram(problem, "relaxation", sc.mu_max).solve(removed)
    assert rel.status == Status.FEASIBLE
    assert residual(problem, coherent_friction(problem, rel.forces)) > RESIDUAL_TOL  # why the first certificate cannot decide
    forces = aligned_forces(problem, sc.mu_max, rel.forces, removed)
    assert forces is not None and _check_paper_forces(problem, forces, sc.mu_max, removed) <= RESIDUAL_TOL
    outcome = decide_target(problem, "paper", sc.mu_max)
    d = {d.supporter: d for d in outcome.decisions}[supporter]
    assert (d.supp, d.decided_by, d.marginal) == (False, "certificate", False) and outcome.ipopt_solves == 0
    # Ipopt's answer is checked on its solution: one friction direction per group, bounds, equilibrium
    program = PaperProgram(problem, sc.mu_max)
    warm = program.solve(removed, program.from_forces(forces))
    assert warm.feasible is True
    assert _check_paper_witness(program, warm.solution, removed) <= RESIDUAL_TOL
    # and the independent outer LP agrees that forces exist
    assert polygonal_lp(problem, sc.mu_max, "relaxation", removed, outer=True, eps=2 * RESIDUAL_TOL)


def fixed_direction_lp(problem, mu, removed, other, alpha) -> float:
    """The least largest residual of forces in the paper's sets with group `other`'s friction fixed at angle alpha
    (in solvers.conic._basis's frame, which the paper's alpha uses), by scipy's HiGHS: per point fn n + ft u, 0 <= ft
    <= mu fn; other case-(a) groups: inner pyramids of 16 edges (single points); rays as the paper has them."""
    cols, rows = [], []  # rows: (column index of ft, column index of fn) for ft <= mu fn
    for g in problem.groups:
        if g.other in removed:
            continue
        if g.kind == GroupKind.X_ACTS and g.other == other:
            e1, e2 = _basis(g.n)
            u = math.cos(alpha) * e1 + math.sin(alpha) * e2
            for r in g.r:
                rows.append((len(cols) + 1, len(cols)))
                cols += [np.concatenate([d, np.cross(r, d) / problem.scale]) for d in (g.n, u)]
        elif g.kind == GroupKind.X_ACTS:
            a, b = _frame(g.n)
            th = 2 * math.pi * np.arange(16) / 16
            for r in g.r:
                for t in th:
                    d = g.n + mu * (math.cos(t) * a + math.sin(t) * b)
                    cols.append(np.concatenate([d, np.cross(r, d) / problem.scale]))
        else:
            d = np.array([0.0, 0.0, -1.0]) if g.kind == GroupKind.Y_ACTS else _horizontal(g.n)
            cols += [np.concatenate([d, np.cross(r, d) / problem.scale]) for r in g.r]
    A = np.array(cols).T
    k = A.shape[1]
    b = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
    ones = np.ones((6, 1))
    friction = np.zeros((len(rows), k + 1))
    for i, (ft, fn) in enumerate(rows):
        friction[i, ft], friction[i, fn] = 1.0, -mu
    res = linprog(
        np.r_[np.zeros(k), 1.0],
        A_ub=np.vstack([np.hstack([A, -ones]), np.hstack([-A, -ones]), friction]),
        b_ub=np.r_[b, -b, np.zeros(len(rows))],
        bounds=[(0, None)] * (k + 1),
        method="highs",
    )
    assert res.status == 0, res.message
    return float(res.fun)


def test_sectors_prove_that_no_friction_direction_balances_it():
    """Pile 15001's target 10 as observed: the relaxation balances it (friction of group 6's two points in two
    directions), the resultant direction fixed does not, and every quarter turn of group 6's friction angle (a sector
    program each) is infeasible: the paper's program has no solution, decided without Ipopt (before: 3 Ipopt runs,
    the paper model's only ones on this pile besides target 9's). Independent evidence: HiGHS with group 6's friction
    fixed at each of 360 angles leaves a residual of at least 1e-3; Ipopt from three starts finds no solution."""
    sc = load_scene(DATA / "ipopt-path-c.yaml")
    problem = problems(sc)["10"]
    rel = ConicProgram(problem, "relaxation", sc.mu_max).solve(frozenset())
    assert rel.status == Status.FEASIBLE and residual(problem, coherent_friction(problem, rel.forces)) > RESIDUAL_TOL
    assert aligned_forces(problem, sc.mu_max, rel.forces) is None
    stays, _, programs = sector_search(problem, sc.mu_max)
    assert stays is False and programs == 4
    outcome = decide_target(problem, "paper", sc.mu_max)
    assert outcome.ipopt_solves == 0 and outcome.inconsistent.startswith(
        "paper model has no equilibrium as observed (no friction direction"
    )
    assert {d.decided_by for d in outcome.decisions} == {"cone-fallback"}
    assert min(fixed_direction_lp(problem, sc.mu_max, frozenset(), "6", a) for a in np.arange(360) * math.pi / 180) > 1e-3
    assert PaperProgram(problem, sc.mu_max).solve(frozenset()).feasible is False


def test_ipopt_decides_where_the_convex_programs_do_not():
    """Pile 14/69's target 12 without 13: two multi-point groups keep their friction angles open, the resultant
    directions fixed do not balance it and sectors apply to one open angle only, so Ipopt runs on the paper's program
    and finds that it stays; its solution is checked from its variables."""
    sc = load_scene(DATA / "ipopt-path-d.yaml")
    problem = problems(sc)["12"]
    removed = frozenset(["13"])
    open_groups = [g for g in problem.groups if g.kind == GroupKind.X_ACTS and len(g.r) > 1 and g.other not in removed]
    assert len(open_groups) >= 2 and sector_search(problem, sc.mu_max, removed)[0] is None
    outcome = decide_target(problem, "paper", sc.mu_max)
    d = {d.supporter: d for d in outcome.decisions}["13"]
    assert (d.supp, d.decided_by) == (False, "ipopt") and outcome.ipopt_solves >= 1
    program = PaperProgram(problem, sc.mu_max)
    rel = ConicProgram(problem, "relaxation", sc.mu_max).solve(removed)
    warm = program.solve(removed, program.from_forces(coherent_friction(problem, rel.forces)))
    assert warm.feasible is True and _check_paper_witness(program, warm.solution, removed) <= RESIDUAL_TOL


# -- certificates against an independent polygonal-cone LP ---------------------------------------------


def _frame(n):
    """Any two unit tangents of n (not the code's plane_basis)."""
    a = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(n, a)
    u /= np.linalg.norm(u)
    return u, np.cross(n, u)


def polygonal_lp(problem, mu, model, removed, *, outer: bool, eps: float, sides: int = 16) -> bool:
    """Whether forces in polygonal friction cones balance the target to within eps (the largest of six residuals).

    Inner (outer=False): a pyramid of `sides` edges inscribed in each Coulomb cone (mu) -- inside it.
    Outer: the pyramid circumscribed (edges at mu / cos(pi / sides)) -- containing it. Rays as the model says:
    relaxation: cones for case (a), (0, 0, -1) for (b), the normal for (c); cone: cones everywhere.
    """
    reach = mu / math.cos(math.pi / sides) if outer else mu
    cols = []
    for g in problem.groups:
        if g.other in removed:
            continue
        if model == "cone" or g.kind == GroupKind.X_ACTS:
            u, v = _frame(g.n)
            th = 2 * math.pi * np.arange(sides) / sides
            dirs = g.n[None] + reach * (np.cos(th)[:, None] * u[None] + np.sin(th)[:, None] * v[None])
        else:
            dirs = (np.array([0.0, 0.0, -1.0]) if g.kind == GroupKind.Y_ACTS else _horizontal(g.n))[None]
        for r in g.r:
            for d in dirs:
                cols.append(np.concatenate([d, np.cross(r, d) / problem.scale]))
    b = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])  # the weight, balanced
    if not cols:
        return bool(np.abs(b).max() <= eps)
    A = np.array(cols).T
    k = A.shape[1]
    # the least largest residual t: minimise t subject to -t <= A lam - b <= t, lam >= 0 (always feasible)
    ones = np.ones((6, 1))
    res = linprog(
        np.r_[np.zeros(k), 1.0],
        A_ub=np.vstack([np.hstack([A, -ones]), np.hstack([-A, -ones])]),
        b_ub=np.r_[b, -b],
        bounds=[(0, None)] * (k + 1),
        method="highs",
    )
    assert res.status == 0, res.message
    return bool(res.fun <= eps)


def _check_certificates(sc, model):
    for problem in problems(sc).values():
        mu = sc.mu_max
        outcome = decide_target(problem, model, mu)
        convex = "relaxation" if model == "paper" else "cone"
        checks = [(frozenset(), outcome.inconsistent is None)] if model == "cone" or outcome.inconsistent is None else []
        certified = [d for d in outcome.decisions if d.model == model and d.decided_by == "certificate"]
        by_sectors = [d for d in certified if d.detail.startswith("no friction direction")]  # the relaxation holds it
        checks += [(frozenset([d.supporter]), not d.supp) for d in certified if d not in by_sectors]
        for d in by_sectors:  # no friction direction of the one open group balances it: HiGHS at 72 fixed angles agrees
            removed = frozenset([d.supporter])
            (g,) = [g for g in problem.groups if g.kind == GroupKind.X_ACTS and len(g.r) > 1 and g.other not in removed]
            best = min(fixed_direction_lp(problem, mu, removed, g.other, a) for a in np.arange(72) * math.pi / 36)
            assert best > RESIDUAL_TOL / 2, (problem.target, removed)
        for removed, stays in checks:
            if stays:  # certified feasible: the outer pyramids hold forces too
                assert polygonal_lp(problem, mu, convex, removed, outer=True, eps=2 * RESIDUAL_TOL), (problem.target, removed)
            else:  # certified infeasible: not even the inner pyramids hold forces, with half the tolerance
                assert not polygonal_lp(problem, mu, convex, removed, outer=False, eps=RESIDUAL_TOL / 2), (problem.target, removed)


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(6, 10), st.integers(0, 10_000), st.floats(0.0, 0.0005), st.sampled_from(["paper", "cone"]))
def test_certificates_against_polygonal_lp_on_random_walls(n, seed, jitter, model):
    _check_certificates(wall_scene(n, seed, jitter=jitter), model)


@st.composite
def piles(draw):
    """Random piles by hand: boxes stacked in 1-3 columns, each box shifted, turned and sized at random, at random friction."""
    blocks = []
    for col in range(draw(st.integers(1, 3))):
        z, x0, w_below = 0.0, 0.9 * col, None
        for level in range(draw(st.integers(1, 4))):
            w, d, h = (draw(st.floats(0.1, 0.5)) for _ in range(3))
            shift = 0.0 if w_below is None else draw(st.floats(-0.45, 0.45)) * (w + w_below)
            yaw = draw(st.floats(-0.3, 0.3))
            c, s = math.cos(yaw), math.sin(yaw)
            R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
            blocks.append(box(f"{col}{level}", [w, d, h], [x0 + shift, 0.0, z + h / 2], R=R))
            z, x0, w_below = z + h, x0 + shift, w
    return replace(scene(*blocks), mu_max=draw(st.floats(0.05, 1.0)))


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(piles(), st.sampled_from(["paper", "cone"]))
def test_certificates_against_polygonal_lp_on_random_piles(sc, model):
    try:
        contact_network(sc)
    except SceneError:
        assume(False)  # boxes that interpenetrate or float: not a scene
    _check_certificates(sc, model)


@settings(max_examples=15, deadline=None)
@given(
    st.sampled_from(["leaning-slab", "leaning-pair", "chocked-on-ramp", "bridge", "counterweight", "board-on-light-box"]),
    st.floats(0.05, 1.0),
)
def test_certificates_against_polygonal_lp_on_tilted_examples_at_random_friction(name, mu):
    _check_certificates(replace(load_scene(EXAMPLES / f"{name}.yaml"), mu_max=mu), "paper")


def test_the_lp_tells_inner_from_outer_at_the_ramp_limit():
    """The LP itself can fail: X alone on the 20 deg ramp needs mu >= tan 20 whatever the friction's direction.

    The outer pyramid grants at most mu / cos(pi / 16) = 1.02 mu, short at mu = 0.9 tan 20; the inner one at
    least mu cos(pi / 16) = 0.98 mu in any direction, enough at mu = 1.1 tan 20."""
    X = ramp_crate()
    removed = frozenset(["Z"])
    assert not polygonal_lp(X, TAN20 * 0.9, "relaxation", removed, outer=True, eps=RESIDUAL_TOL)  # too little friction
    assert polygonal_lp(X, TAN20 * 1.1, "relaxation", removed, outer=False, eps=RESIDUAL_TOL)  # enough, even inside


@pytest.mark.parametrize("factor,stays", [(1.05, True), (0.95, False)])
def test_sector_search_on_the_ramp_by_hand(factor, stays):
    """The crate X alone on the 20 deg ramp (chock Z removed): its four bottom points (one case-(a) group) must carry
    its weight straight up, which needs friction tan 20 deg times the normal force, uphill, at every point (one
    direction: the paper's program). With mu_max 5 % above tan 20 a quarter-turn sector containing uphill is feasible
    and its resultant direction fixed balances X (forces checked from their values: one direction, in the cones, the
    weight carried); 5 % below, the best forces leave a residual of about sin 20 cos 20 * 0.05 = 0.016 weights
    (test_near_the_friction_limit_both_paths_give_one_answer's derivation), far above FIRM_MARGIN, so each of the four
    quarter turns is proven infeasible: no solution, after exactly 4 programs."""
    X = ramp_crate()
    mu = TAN20 * factor
    found, forces, programs = sector_search(X, mu, frozenset(["Z"]))
    assert found is stays
    if stays:
        assert _check_paper_forces(X, forces, mu, frozenset(["Z"])) <= RESIDUAL_TOL
    else:
        assert forces is None and programs == 4


# -- case (c): pushes across planes that count as vertical are horizontal ---------------------------------


def _leaning_v(lean_deg: float):
    """Carton X2 (0.4 x 0.4 x 0.3) on carton Z, between static cartons X1 and X3 turned by -lean and +lean about x:
    their faces towards X2 lean so that the gap closes at the bottom (a V), each touching X2's side along its
    bottom edge; X1 at +y, X3 at -y."""
    t = math.radians(lean_deg)
    half = np.array([0.2, 0.2, 0.15])
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * half

    def rot_x(a):
        c, s = math.cos(a), math.sin(a)
        return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])

    dy = 0.2 - float((corners @ rot_x(-t).T)[:, 1].min())  # X1's lowest-y corner on X2's face y = 0.2
    return scene(
        box("Z", (0.4, 1.2, 0.3), (0.0, 0.0, 0.15)),
        box("X1", (0.4, 0.4, 0.3), (0.0, dy, 0.45), rot_x(-t), static=True),
        box("X2", (0.4, 0.4, 0.3), (0.0, 0.0, 0.45)),
        box("X3", (0.4, 0.4, 0.3), (0.0, -dy, 0.45), rot_x(t), static=True),
    )


@pytest.mark.parametrize("model", ["paper", "cone"])
def test_a_v_of_side_neighbours_leaning_below_the_vertical_bound_does_not_wedge_a_carton_up(model):
    """The side planes lean 0.05 deg (under the 1 deg within which a plane is vertical and carries no ACT), so the
    paper's case (c) pushes across them horizontally: nothing but Z can push X2 up, and removing Z leaves it without
    equilibrium (rule 1's Farkas row). A face-on-face plane bisects the two faces (relations.contacts), so each plane
    leans by half the lean: along the tilted normals each side's push had a vertical part sin(0.025 deg) = 4.4e-4 of
    it, and pushes of 1 / (2 x 4.4e-4) = 1146 weights from both sides wedged X2 up: no SUPP (the old code).
    The cone model gives every plane friction, so two side pushes and friction can hold X2 (it has no SUPP either way:
    the clamp of a rigid model)."""
    sc = _leaning_v(0.05)
    cs = contact_network(sc)
    into_x2 = {(c.a if c.b == "X2" else c.b): (c.n_W if c.b == "X2" else -c.n_W) for c in cs if "X2" in (c.a, c.b)}
    lift = math.sin(math.radians(0.025))
    for side in ("X1", "X3"):  # the V: both planes' normals into X2 lean up by half the lean
        assert abs(into_x2[side][2] - lift) < 1e-9
    assert ("X1", "X2") not in act_relations(cs) and ("X2", "X1") not in act_relations(cs)
    a = analyze(sc, model=model, jobs=1)
    assert (("Z", "X2") in a.supp.supp) is (model == "paper")
    if model == "paper":
        d = {(d.supporter, d.target): d for d in a.supp.decisions}[("Z", "X2")]
        assert d.decided_by == "geometry"
    # the paper's program agrees with its certificate when asked directly: X2 without Z is infeasible
    problem = {p.target: p for p in target_problems(sc, cs, act_relations(cs))}["X2"]
    assert (ConicProgram(problem, "relaxation", sc.mu_max).solve(frozenset(["Z"])).status == Status.FEASIBLE) is False

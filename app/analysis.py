"""The analysis pipeline: scene -> CPSN -> ACT -> SUPP, with stage timings."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

from relscene.profiles import Settings, resolve
from relscene.relations.act import act_relations
from relscene.relations.contacts import Contact
from relscene.relations.cpsn import contact_network
from relscene.relations.scene import Scene
from relscene.solvers.problem import target_problems
from relscene.solvers.supp import SuppResult, decide_supp


@dataclass(frozen=True, eq=False)
class Analysis:
    scene: Scene
    contacts: tuple[Contact, ...]
    act: tuple[tuple[str, str], ...]
    supp: SuppResult | None
    model: str
    mu_max: float
    timing: dict = field(default_factory=dict)
    support_sets: int = 1  # largest support set looked for (1: pairwise SUPP only)
    friction_margin: float = 0.0  # share of mu_max held in reserve: SUPP is decided with mu_supp
    profile: str = "paper"  # the profile the settings came from (relscene.profiles); explicit settings override it
    settings: Settings = field(default_factory=Settings)  # every setting, the removal checks for plan_of among them

    @property
    def mu_supp(self) -> float:
        """The friction factor the equilibrium programs were given: (1 - friction_margin) * mu_max."""
        return self.mu_max * (1.0 - self.friction_margin)


def friction_margin_ok(margin: float) -> bool:
    """A friction margin is a share of mu_max held in reserve: 0 <= margin < 1."""
    return 0.0 <= margin < 1.0


def analyze(
    scene: Scene,
    *,
    profile: str | None = None,
    model: str | None = None,
    mu_max: float | None = None,
    jobs: int | None = None,
    supp: bool = True,
    support_sets: int | None = None,
    friction_margin: float | None = None,
    pile_check: bool | None = None,
    physics_check: bool | None = None,
    progress: bool = False,
) -> Analysis:
    """Contacts, ACT and (supp=True) SUPP relations of a scene.

    profile (relscene.profiles; default 'paper') gives every setting left
    None. mu_max overrides the scene's maximal friction factor; support_sets
    >= 2 also finds minimal support sets of up to that many neighbours
    (solvers.supp). friction_margin in [0, 1) decides SUPP with only (1 -
    friction_margin) * mu_max: a block then counts as staying only if it would
    stay with that share of its friction gone (a design margin; see
    docs/method.md). pile_check and physics_check are kept for plan_of.
    progress: a bar over the SUPP targets on stderr (relscene.progress).
    """
    settings = resolve(
        profile,
        model=model,
        support_sets=support_sets,
        friction_margin=friction_margin,
        pile_check=pile_check,
        physics_check=physics_check,
    )
    model, support_sets, friction_margin = settings.model, settings.support_sets, settings.friction_margin
    if not friction_margin_ok(friction_margin):
        raise ValueError(f"friction_margin must be in [0, 1), got {friction_margin!r}")
    mu = scene.mu_max if mu_max is None else float(mu_max)
    timing = {}
    t0 = time.perf_counter()
    contacts = contact_network(scene)
    t1 = time.perf_counter()
    act = act_relations(contacts, scene.tolerances)
    t2 = time.perf_counter()
    timing["contacts_s"] = t1 - t0
    timing["act_s"] = t2 - t1
    result = None
    if supp:
        problems = target_problems(scene, contacts, act)
        mu_supp = mu * (1.0 - friction_margin)
        if progress:
            result = _decide_with_bar(problems, model, mu_supp, jobs, support_sets)
        else:
            result = decide_supp(problems, model, mu_supp, jobs, support_sets)
        timing["supp_s"] = time.perf_counter() - t2
    return Analysis(scene, contacts, act, result, model, mu, timing, support_sets, float(friction_margin), profile or "paper", settings)


def merge_supp(results) -> SuppResult:
    """One SuppResult of several over disjoint targets, ordered as solvers.supp.decide_supp orders its own."""
    from relscene.relations.scene import id_key

    results = list(results)
    decisions = sorted((d for r in results for d in r.decisions), key=lambda d: (id_key(d.supporter), id_key(d.target)))
    inconsistent = tuple(sorted((t for r in results for t in r.inconsistent), key=lambda t: id_key(t[0])))
    sets = tuple(sorted((s for r in results for s in r.sets), key=lambda t: ([id_key(z) for z in t[0]], id_key(t[1]))))
    supp = tuple((d.supporter, d.target) for d in decisions if d.supp)
    return SuppResult(supp, inconsistent, tuple(decisions), sum(r.ipopt_solves for r in results), sets)


def _decide_with_bar(problems, model: str, mu_supp: float, jobs, support_sets: int) -> SuppResult:
    """decide_supp in about 20 parts, with a bar over the targets decided (each target is decided on its own)."""
    from relscene.progress import bar
    from relscene.solvers.supp import default_jobs

    problems = list(problems)
    workers = default_jobs() if jobs is None else max(1, int(jobs))
    size = max(8 * workers, -(-len(problems) // 20), 1)
    parts = []
    with bar(len(problems), "SUPP", "target", enabled=True) as b:
        for i in range(0, len(problems), size):
            chunk = problems[i : i + size]
            parts.append(decide_supp(chunk, model, mu_supp, jobs, support_sets))
            b.update(len(chunk))
    return merge_supp(parts)

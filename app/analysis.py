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
) -> Analysis:
    """Contacts, ACT and (supp=True) SUPP relations of a scene.

    profile (relscene.profiles; default 'paper') gives every setting left
    None. mu_max overrides the scene's maximal friction factor; support_sets
    >= 2 also finds minimal support sets of up to that many neighbours
    (solvers.supp). friction_margin in [0, 1) decides SUPP with only (1 -
    friction_margin) * mu_max: a block then counts as staying only if it would
    stay with that share of its friction gone (a design margin; see
    docs/method.md). pile_check and physics_check are kept for plan_of.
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
        result = decide_supp(target_problems(scene, contacts, act), model, mu * (1.0 - friction_margin), jobs, support_sets)
        timing["supp_s"] = time.perf_counter() - t2
    return Analysis(scene, contacts, act, result, model, mu, timing, support_sets, float(friction_margin), profile or "paper", settings)

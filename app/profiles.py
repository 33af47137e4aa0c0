"""Profiles: named sets of relation and plan settings, so a user picks a use instead of a dozen flags.

A profile fills every setting that is not given explicitly; an explicit setting (a CLI flag, a batch-file key, a keyword
argument) always wins. The profiles and what each one was chosen from are documented in docs/agreement.md.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields, replace


@dataclass(frozen=True)
class Settings:
    """What decides the relations (model, support sets, friction margin) and the checks a plan's removals must pass."""

    model: str = "paper"
    support_sets: int = 1
    friction_margin: float = 0.0
    pile_check: bool = False
    physics_check: bool = False

    def as_dict(self) -> dict:
        return asdict(self)

    def describe(self, noun: str = "model") -> str:
        """'elastic model, support sets of up to 3, friction margin 0.3, pile check'"""
        parts = [f"{self.model} {noun}"]
        if self.support_sets > 1:
            parts.append(f"support sets of up to {self.support_sets}")
        if self.friction_margin:
            parts.append(f"friction margin {self.friction_margin:g}")
        if self.pile_check:
            parts.append("pile check")
        if self.physics_check:
            parts.append("physics check")
        return ", ".join(parts)


@dataclass(frozen=True)
class Profile:
    name: str
    use: str  # one line: when to choose it
    settings: Settings


PROFILES = {
    p.name: p
    for p in (
        Profile(
            "paper", "the paper's relations exactly (default): pairwise SUPP, its model, the full friction, no removal checks", Settings()
        ),
        Profile(
            "perceived",
            "plans that disturb a pile least without a simulator: elastic model, support sets of up to 3, "
            "friction margin 0.3, each removal checked with the pile free",
            Settings("elastic", 3, 0.3, True, False),
        ),
        Profile(
            "physics",
            "plans with MuJoCo in the loop: the perceived profile, and each removal simulated before it is taken",
            Settings("elastic", 3, 0.3, True, True),
        ),
    )
}
DEFAULT_PROFILE = "paper"
SETTING_NAMES = tuple(f.name for f in fields(Settings))


def friction_margin_ok(margin: float) -> bool:
    """A friction margin is a share of mu_max held in reserve: 0 <= margin < 1."""
    return 0.0 <= margin < 1.0


def resolve(profile: str | None = None, **given) -> Settings:
    """The settings of a profile (default 'paper'), with every given setting that is not None put over it.

    The one place settings are made, so the one place they are checked (ValueError naming the setting).
    """
    from relscene.solvers.supp import MODELS

    name = DEFAULT_PROFILE if profile is None else profile
    if name not in PROFILES:
        raise ValueError(f"unknown profile {name!r} (profiles: {', '.join(PROFILES)})")
    unknown = sorted(set(given) - set(SETTING_NAMES))
    if unknown:
        raise TypeError(f"unknown settings {unknown}")
    settings = replace(PROFILES[name].settings, **{k: v for k, v in given.items() if v is not None})
    if settings.model not in MODELS:
        raise ValueError(f"model: expected one of {', '.join(MODELS)}, got {settings.model!r}")
    if not friction_margin_ok(settings.friction_margin):
        raise ValueError(f"friction_margin must be in [0, 1), got {settings.friction_margin!r}")
    if int(settings.support_sets) < 1:
        raise ValueError(f"support_sets must be >= 1, got {settings.support_sets!r}")
    return settings

"""PDDL domain files shipped with relscene."""

from importlib.resources import files

SAFE_UNLOADING = "safe-unloading.pddl"
SAFE_UNLOADING_SETS = "safe-unloading-sets.pddl"  # with support sets (relscene --support-sets)
SAFE_UNLOADING_REACH = "safe-unloading-reach.pddl"  # with corridors (some block lies in another's way out)
SAFE_UNLOADING_TOGETHER = "safe-unloading-together.pddl"  # with corridors and group steps (relscene --together K)
DOMAIN_FILES = {
    "safe-unloading": SAFE_UNLOADING,
    "safe-unloading-sets": SAFE_UNLOADING_SETS,
    "safe-unloading-reach": SAFE_UNLOADING_REACH,
    "safe-unloading-together": SAFE_UNLOADING_TOGETHER,
}


def domain_text(name: str = SAFE_UNLOADING) -> str:
    """The text of a shipped domain file."""
    return files(__name__).joinpath(name).read_text(encoding="utf-8")

"""PDDL domain files shipped with relscene."""

from importlib.resources import files

SAFE_UNLOADING = "safe-unloading.pddl"
SAFE_UNLOADING_SETS = "safe-unloading-sets.pddl"  # with support sets (relscene --support-sets)


def domain_text(name: str = SAFE_UNLOADING) -> str:
    """The text of a shipped domain file."""
    return files(__name__).joinpath(name).read_text(encoding="utf-8")

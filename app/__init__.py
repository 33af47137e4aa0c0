"""relscene: relational scene representation of box configurations (ACT, SUPP, PDDL)."""

__version__ = "0.1.0"

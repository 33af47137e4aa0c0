"""relscene: relational scene representation of box configurations (ACT, SUPP, PDDL).

The command line is ``relscene`` (relscene.cli). In a running program:

``relscene.Session(scene, **options)``
    Relations and unloading plans of a scene that changes between picks
    (relscene.session.Session). ``scene`` is a scene file's path or a loaded
    Scene; the options are the CLI's, by the same names (model, mu_max, jobs,
    support_sets, friction_margin, goal, planner, encoding, pile_check,
    physics_check). ``.plan()`` returns the document of ``relscene plan
    --json``; ``.update(new_scene)`` takes the next perceived scene (a path or
    a Scene: the picked carton gone, a few others moved) and decides again only
    the contacts and SUPP relations of blocks that moved by more than the
    tolerance, were added or removed, and of their neighbours; ``.update(s)``
    then ``.plan()`` returns what a fresh ``Session(s).plan()`` returns, apart
    from timings. ``.analysis()`` is the current relscene.analysis.Analysis.

Importing relscene loads nothing heavy: Session and the pipeline are imported
when first used.
"""

__version__ = "0.2.0"
__all__ = ["Session", "__version__"]


def __getattr__(name: str):
    if name == "Session":
        from relscene.session import Session

        return Session
    raise AttributeError(f"module 'relscene' has no attribute {name!r}")

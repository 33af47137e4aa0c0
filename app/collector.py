"""Python's cyclic garbage collector paused over one burst of work (an analysis, a session's update or plan)."""

from __future__ import annotations

import contextlib
import gc


@contextlib.contextmanager
def paused():
    """Pause the cyclic collector for the block (or the decorated call); turned back on after, if it was on.

    The pipeline makes a few objects per contact and pair (contacts, force
    groups, decisions, heap keys, corridor pairs), none in a cycle, while the
    scene and its relations stay alive. Every 700 allocations the collector
    scans its youngest generation, and now and then every object alive, so its
    work grows faster than the scene: 0.09 s of a 1.1 s analysis of a
    2000-carton container (two full collections), 0.0005 s of a 100-carton one;
    0.15 s of a 0.25 s session plan. Reference counting still frees all of it.
    """
    was = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was:
            gc.enable()

"""Progress bars for long work: tqdm on stderr, only when asked (the CLI asks when stderr is a terminal).

A bar appears once its work has run DELAY_S seconds, so quick runs print
nothing; RELSCENE_PROGRESS_DELAY (seconds) changes that delay. Library
functions take ``progress: bool`` and never look at the terminal themselves.

A bar's clock keeps running between its updates: a thread redraws it every
TICK_S seconds, so a bar whose next step takes a minute (a planner, the pile's
first equilibrium) still shows that the work goes on and for how long. stage()
is a bar of one step for work whose length is not known in advance; its text
can name the part under way (stage.part("planner")).
"""

from __future__ import annotations

import os
import sys
import threading
from contextlib import contextmanager

DELAY_S = 2.0
TICK_S = 1.0


def on_terminal() -> bool:
    """Whether bars should show: stderr is a terminal."""
    return sys.stderr.isatty()


FALLBACK_SIZE = (80, 24)  # columns, rows where the terminal reports no size


def _columns() -> int:
    """stderr's terminal width; 0 where it reports none (a pseudo-terminal of size 0 x 0) or is no terminal."""
    try:
        return os.get_terminal_size(sys.stderr.fileno()).columns
    except (OSError, ValueError, AttributeError):
        return 0


def _delay() -> float:
    return float(os.environ.get("RELSCENE_PROGRESS_DELAY", DELAY_S))


_TICKING = None  # the tqdm subclass of bar(), made at its first call (tqdm is imported only where a bar is made)


def _ticking():
    """A tqdm whose close() also stops the thread that keeps its clock running (self.stop, an Event)."""
    global _TICKING
    if _TICKING is None:
        from tqdm import tqdm

        class Ticking(tqdm):
            def close(self):
                stop = getattr(self, "stop", None)  # None where __init__ did not get as far
                if stop is not None:
                    stop.set()
                super().close()

        _TICKING = Ticking
    return _TICKING


def bar(total: int | None, desc: str, unit: str = "block", enabled: bool = False, delay: float | None = None, leave: bool = False):
    """A tqdm bar on stderr whose clock a thread keeps running (disabled: a no-op with the same methods)."""
    delay = _delay() if delay is None else delay
    stop = threading.Event()
    # a terminal of 0 x 0 (script(1), some CI runners): tqdm read -1 rows from it and drew nothing
    width = {"dynamic_ncols": True} if _columns() > 0 else {"ncols": FALLBACK_SIZE[0], "nrows": FALLBACK_SIZE[1]}
    b = _ticking()(total=total, desc=desc, unit=unit, file=sys.stderr, delay=delay, disable=not enabled, leave=leave, **width)
    b.stop = stop
    if enabled:

        def tick():
            while not stop.wait(TICK_S):
                if b._time() >= b.start_t + delay:
                    b.refresh()

        threading.Thread(target=tick, name="relscene-progress", daemon=True).start()
    return b


class _Stage:
    """A one-step bar over work of unknown length; part(name) names the part under way."""

    def __init__(self, desc: str, enabled: bool):
        self.desc, self.now = desc, ""
        self.bar = bar(1, desc, "stage", enabled)
        self.bar.bar_format = "{desc}: {percentage:3.0f}%|{bar}| {elapsed}"

    def part(self, name: str) -> None:
        b = self.bar
        self.now = name
        b.set_description_str(f"{self.desc}: {name}" if name else self.desc, refresh=False)
        if not b.disable and b._time() >= b.start_t + b.delay:  # shown at once, once the bar's delay is over
            b.refresh()


class _Part:
    """A stage inside an open stage: it names the part of the open stage's bar instead of drawing a bar of its own."""

    def __init__(self, outer: _Stage, desc: str):
        self.outer, self.desc = outer, desc

    def part(self, name: str) -> None:
        self.outer.part(f"{self.desc}: {name}" if name else self.desc)


_OPEN: list[_Stage] = []  # the stages drawn now, outermost first


@contextmanager
def stage(desc: str, enabled: bool = False):
    """A bar of one step around a block of work of unknown length, its elapsed time kept running; the step is done on exit.

    Inside an open stage (the command's, relscene.cli) it draws no bar of its own: it names the part of the open one.
    """
    if enabled and _OPEN:
        outer = _OPEN[-1]
        before = outer.now
        outer.part(desc)
        try:
            yield _Part(outer, desc)
        finally:
            outer.part(before)
        return
    s = _Stage(desc, enabled)
    if enabled:
        _OPEN.append(s)
    try:
        yield s
        s.bar.update(1)
    finally:
        if s in _OPEN:
            done(s)
        else:  # disabled: never opened
            s.bar.close()


def done(upto: _Stage | None = None) -> None:
    """Close the open stages' bars (down to upto; all of them by default), e.g. before a command writes its output."""
    while _OPEN:
        s = _OPEN.pop()
        s.bar.close()
        if s is upto:
            return

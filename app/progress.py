"""Progress bars for long work: tqdm on stderr, only when asked (the CLI asks when stderr is a terminal).

A bar appears once its work has run DELAY_S seconds, so quick runs print
nothing; RELSCENE_PROGRESS_DELAY (seconds) changes that delay. Library
functions take ``progress: bool`` and never look at the terminal themselves.
"""

from __future__ import annotations

import os
import sys

DELAY_S = 2.0


def on_terminal() -> bool:
    """Whether bars should show: stderr is a terminal."""
    return sys.stderr.isatty()


def bar(total: int, desc: str, unit: str = "block", enabled: bool = False):
    """A tqdm bar on stderr (disabled: a no-op with the same methods)."""
    from tqdm import tqdm

    delay = float(os.environ.get("RELSCENE_PROGRESS_DELAY", DELAY_S))
    return tqdm(total=total, desc=desc, unit=unit, file=sys.stderr, delay=delay, disable=not enabled, leave=False, dynamic_ncols=True)

"""The one error hierarchy of relscene.

Every error a user can cause derives from :class:`RelsceneError`; the CLI turns
each into a single stderr line and exit code 2 (planner failures: exit 1).
"""

from __future__ import annotations


class RelsceneError(Exception):
    """Root of every error relscene raises on purpose."""


class SceneError(RelsceneError):
    """A scene file (or scene data) is not a valid static configuration.

    The message reads ``<path>: <key>: <what was expected>``, e.g.
    ``scene.yaml: blocks[2].size: expected 3 positive numbers, got [0.1, -0.2]``.
    """

    def __init__(self, path: str, key: str, message: str):
        self.path = str(path)
        self.key = key
        self.message = message
        where = f"{self.path}: {key}: " if key else f"{self.path}: "
        super().__init__(where + message)

    def __reduce__(self):  # pickled by its own arguments (and attributes such as `blocks`): it crosses worker processes
        return type(self), (self.path, self.key, self.message), self.__dict__


class OutputError(RelsceneError):
    """An output path (``-o``) cannot take what relscene would write there.

    The message reads ``<path>: <option>: <what is wrong>``, e.g.
    ``out/x.txt: -o: the folder 'out' does not exist (relscene does not create it)``.
    """

    def __init__(self, path: str, option: str, message: str):
        self.path = str(path)
        self.option = option
        self.message = message
        super().__init__(f"{self.path}: {option}: {message}")

    def __reduce__(self):
        return type(self), (self.path, self.option, self.message), self.__dict__


class SolverError(RelsceneError):
    """An equilibrium solver could not be set up or run."""


class PlannerError(RelsceneError):
    """A planner failed, refused the problem, or is not installed."""


class ClusterError(RelsceneError):
    """A Dask scheduler could not be reached, or its workers cannot run this relscene (the message names the address)."""

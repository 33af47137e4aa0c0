"""Progress bars: on stderr when it is a terminal (a pseudo-terminal here), nothing when it is not."""

from __future__ import annotations

import fcntl
import os
import pty
import struct
import subprocess
import sys
import termios

import pytest
from conftest import EXAMPLES

RUN = [sys.executable, "-m", "relscene.cli"]
ENV = {**os.environ, "RELSCENE_PROGRESS_DELAY": "0"}  # show bars at once: these runs take less than the usual 2 s


def _on_terminal(args, cwd) -> tuple[int, str, str]:
    """(exit code, stdout, what the terminal showed on stderr) of the CLI with stderr on a pseudo-terminal."""
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))  # a terminal 100 columns wide
    proc = subprocess.Popen([*RUN, *args], stdout=subprocess.PIPE, stderr=slave, env=ENV, cwd=cwd)
    os.close(slave)
    seen = b""
    while True:
        try:
            chunk = os.read(master, 4096)
        except OSError:  # the child closed the terminal
            break
        if not chunk:
            break
        seen += chunk
    out = proc.stdout.read().decode()
    code = proc.wait()
    os.close(master)
    return code, out, seen.decode(errors="replace")


def _piped(args, cwd) -> subprocess.CompletedProcess:
    return subprocess.run([*RUN, *args], capture_output=True, text=True, env=ENV, cwd=cwd)


CASES = {
    "analyze": (["analyze", str(EXAMPLES / "bridge.yaml")], "SUPP"),
    "plan": (["plan", str(EXAMPLES / "board-on-light-box.yaml"), "--pile-check"], "removals checked"),
}
SLOW_CASES = {
    "generate pile": (["generate", "--kind", "pile", "--blocks", "4", "--seed", "1", "-o", "pile.yaml"], "pile"),
    "validate": (["validate", str(EXAMPLES / "stack.yaml"), "--plan"], "physics SUPP"),
}


def _check(args, label, tmp_path):
    code, out, seen = _on_terminal(args, tmp_path)
    assert code == 0 and label in seen and "%|" in seen, seen  # a tqdm bar: "SUPP: 100%|####| 3/3 ..."
    piped = _piped(args, tmp_path)
    untimed = lambda text: [ln for ln in text.splitlines() if not ln.startswith("timing:")]  # noqa: E731
    assert piped.returncode == 0 and piped.stderr == "" and untimed(piped.stdout) == untimed(out)


@pytest.mark.parametrize("name", sorted(CASES))
def test_a_bar_on_a_terminal_and_nothing_in_a_pipe(name, tmp_path):
    _check(*CASES[name], tmp_path)


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(SLOW_CASES))
def test_a_bar_on_a_terminal_and_nothing_in_a_pipe_physics(name, tmp_path):
    _check(*SLOW_CASES[name], tmp_path)

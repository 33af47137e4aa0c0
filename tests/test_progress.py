"""Progress bars: on stderr when it is a terminal (a pseudo-terminal here), nothing when it is not."""

from __future__ import annotations

import fcntl
import os
import pty
import shutil
import struct
import subprocess
import sys
import termios
import threading

import pytest
from conftest import EXAMPLES

RUN = [sys.executable, "-m", "relscene.cli"]
ENV = {**os.environ, "RELSCENE_PROGRESS_DELAY": "0"}  # show bars at once: these runs take less than the usual 2 s


def _on_terminal(args, cwd, rows: int = 24, columns: int = 100) -> tuple[int, str, str]:
    """(exit code, stdout, what the terminal showed on stderr) of the CLI with stderr on a pseudo-terminal."""
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", rows, columns, 0, 0))  # a terminal 100 columns wide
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


STACK_SEEN_BY_A_CAMERA = (EXAMPLES / "stack.yaml").read_text() + "uncertainty: {position: 0.001, angle_deg: 0.2}\n"
BATCH = f"scenes: [{EXAMPLES / 'stack.yaml'}, {EXAMPLES / 'bridge.yaml'}]\n"

CASES = {
    "analyze": (["analyze", str(EXAMPLES / "bridge.yaml")], "SUPP"),
    "analyze, the contacts stage": (["analyze", str(EXAMPLES / "bridge.yaml")], "contacts, ACT"),
    "analyze --samples": (["analyze", "seen.yaml", "--model", "elastic", "--samples", "4"], "samples: contacts"),
    "plan": (["plan", str(EXAMPLES / "board-on-light-box.yaml"), "--pile-check"], "removals checked"),
    "plan, the observed pile": (["plan", str(EXAMPLES / "board-on-light-box.yaml"), "--pile-check"], "pile check: the pile as observed"),
    # each part of the plan is named in the command's bar as it starts (delay 0): Fast Downward, bridge having no support cycle
    "plan, the command's bar": (["plan", str(EXAMPLES / "bridge.yaml")], "plan: planning: planner (fast-downward)"),
    "plan, its parts": (["plan", str(EXAMPLES / "bridge.yaml")], "planning: planner (fast-downward)"),
    "plan, its validation": (["plan", str(EXAMPLES / "bridge.yaml")], "planning: validation"),
    "show --plan": (["show", str(EXAMPLES / "bridge.yaml"), "--html", "bridge.html", "--plan"], "planning: planner"),
    "export": (["export", str(EXAMPLES / "bridge.yaml"), "-o", "out"], "export: task and files"),
    "batch": (["batch", "batch.yaml", "-o", "out", "--jobs", "1"], "scene/s"),
}
SLOW_CASES = {
    "generate pile": (["generate", "--kind", "pile", "--blocks", "4", "--seed", "1", "-o", "pile.yaml"], "pile"),
    "validate": (["validate", str(EXAMPLES / "stack.yaml"), "--plan"], "physics SUPP"),
}


def _check(args, label, tmp_path):
    (tmp_path / "seen.yaml").write_text(STACK_SEEN_BY_A_CAMERA)
    (tmp_path / "batch.yaml").write_text(BATCH)
    code, out, seen = _on_terminal(args, tmp_path)
    shutil.rmtree(tmp_path / "out", ignore_errors=True)  # the piped run writes the same files again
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


def test_a_terminal_that_reports_no_size_still_gets_a_bar(tmp_path):
    """script(1) and some CI runners give a pseudo-terminal of 0 x 0: tqdm drew an empty bar there; now 80 columns."""
    code, _, seen = _on_terminal(["plan", str(EXAMPLES / "bridge.yaml")], tmp_path, rows=0, columns=0)
    assert code == 0 and "planning: planner (fast-downward)" in seen and "%|" in seen, seen


def test_bench_shows_a_bar_and_the_same_table(tmp_path):
    args = ["bench", "contacts", "--sizes", "20", "--repeats", "2"]
    code, out, seen = _on_terminal(args, tmp_path)
    assert code == 0 and "bench contacts" in seen and "%|" in seen, seen
    piped = _piped(args, tmp_path)
    columns = lambda text: [ln.split()[:3] for ln in text.splitlines()]  # noqa: E731 - blocks, contacts, act: not timings
    assert piped.returncode == 0 and piped.stderr == "" and columns(piped.stdout) == columns(out)


class _Screen:
    """A file that counts the bar's draws (tqdm writes a draw as '\\r' and the bar's text)."""

    def __init__(self, draws: int):
        self.text, self.wanted, self.seen = "", draws, threading.Event()

    def write(self, s):
        self.text += s
        if self.text.count("ticking") >= self.wanted:
            self.seen.set()

    def flush(self):
        pass


def test_a_bar_is_redrawn_while_its_work_gives_no_news(monkeypatch):
    """Between updates the bar's clock runs: its thread draws it again though nothing was updated (one draw at the start)."""
    from relscene.progress import bar

    screen = _Screen(draws=3)
    monkeypatch.setattr(sys, "stderr", screen)
    b = bar(5, "ticking", enabled=True, delay=0)
    try:
        assert screen.seen.wait(60), screen.text  # a bound against hanging, not a measure of speed: TICK_S is 1 s
    finally:
        b.close()
    assert b.n == 0


def test_a_disabled_bar_writes_nothing(monkeypatch):
    from relscene.progress import bar, stage

    screen = _Screen(draws=1)
    monkeypatch.setattr(sys, "stderr", screen)
    with stage("ticking", enabled=False) as s, bar(3, "ticking", enabled=False, delay=0) as b:
        s.part("planner")
        b.update(3)
    assert screen.text == ""

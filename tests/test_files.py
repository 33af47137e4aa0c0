"""Output files: the umask's modes, atomic writes, no folder created behind the user's back, help that says defaults."""

import argparse
import os
import stat

import pytest
from conftest import EXAMPLES

from relscene.cli import PILE_DEFAULTS, build_parser, main
from relscene.files import write_atomic
from relscene.relations.errors import OutputError


@pytest.fixture
def umask():
    old = os.umask(0o022)
    yield lambda m: os.umask(m)
    os.umask(old)


@pytest.mark.parametrize("mask,mode", [(0o022, 0o644), (0o027, 0o640), (0o077, 0o600), (0o002, 0o664)])
def test_written_files_get_the_umasks_mode(tmp_path, umask, mask, mode):
    umask(mask)
    p = tmp_path / "x.txt"
    write_atomic(str(p), "hello")
    assert stat.S_IMODE(p.stat().st_mode) == mode  # 0o666 & ~mask, as open(..., "w") gives
    q = tmp_path / "ref.txt"
    q.write_text("hello")  # what any other tool would give
    assert stat.S_IMODE(q.stat().st_mode) == mode
    assert p.read_text() == "hello" and sorted(os.listdir(tmp_path)) == ["ref.txt", "x.txt"]  # no temporary file left


def test_cli_outputs_are_0644_under_umask_022(tmp_path, umask, capsys):
    umask(0o022)
    ramp = str(EXAMPLES / "chocked-on-ramp.yaml")
    assert main(["export", ramp, "-o", str(tmp_path / "out"), "--jobs", "1"]) == 0
    assert main(["generate", "--blocks", "4", "-o", str(tmp_path / "w.yaml")]) == 0
    assert main(["analyze", ramp, "--jobs", "1", "-o", str(tmp_path / "a.txt")]) == 0
    files = [os.path.join(d, f) for d, _, fs in os.walk(tmp_path) for f in fs]
    assert len(files) == 5  # domain, problem, relations; the wall; the summary
    assert {stat.S_IMODE(os.stat(f).st_mode) for f in files} == {0o644}
    out = capsys.readouterr().out
    assert f"wrote {tmp_path / 'w.yaml'} (4 movable blocks)" in out


def test_write_atomic_never_creates_a_folder(tmp_path):
    with pytest.raises(OutputError, match="does not exist"):
        write_atomic(str(tmp_path / "a" / "b.txt"), "x")
    assert os.listdir(tmp_path) == []


def test_replacing_a_file_keeps_no_temporary(tmp_path):
    p = tmp_path / "x.txt"
    write_atomic(str(p), "one")
    write_atomic(str(p), b"two")
    assert p.read_text() == "two" and os.listdir(tmp_path) == ["x.txt"]


def _subparsers():
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return sub.choices


def test_every_option_has_help_that_gives_its_default():
    for name, p in _subparsers().items():
        for action in p._actions:
            if isinstance(action, argparse._HelpAction):
                continue
            where = f"relscene {name} {action.option_strings or action.dest}"
            assert action.help, where
            takes_value = action.nargs != 0
            if takes_value and action.option_strings and not action.required:
                assert "default" in action.help, where


def test_batch_help_names_the_batch_files_keys():
    from relscene.batch import BATCH_KEYS

    text = _subparsers()["batch"].format_help()
    assert all(k in text for k in BATCH_KEYS)


def test_generate_help_gives_the_pile_generators_defaults():
    from relscene.physics.pile import PileConfig

    cfg = PileConfig()
    assert (PILE_DEFAULTS.size, PILE_DEFAULTS.mass, PILE_DEFAULTS.friction) == (cfg.size, cfg.mass, cfg.friction)


def test_bench_quick_says_how_long():
    quick = next(a for a in _subparsers()["bench"]._actions if "--quick" in a.option_strings)
    assert " s with --jobs 1" in quick.help


def test_a_symbolic_link_is_written_through_not_replaced(tmp_path):
    target, link = tmp_path / "target.json", tmp_path / "link.json"
    target.write_text("old")
    link.symlink_to(target)
    write_atomic(str(link), "new")
    assert link.is_symlink() and target.read_text() == "new"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link.json", "target.json"]  # no temporary file left


def test_a_named_pipe_is_written_into_not_replaced(tmp_path):
    import threading

    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    got = []
    reader = threading.Thread(target=lambda: got.append(fifo.read_text()), daemon=True)
    reader.start()
    write_atomic(str(fifo), "through the pipe")
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)  # still the pipe (else the reader would wait for ever)
    reader.join(timeout=10)
    assert got == ["through the pipe"]


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="no /dev/full on this system")
def test_a_full_device_is_an_output_error_and_stays_a_device():
    with pytest.raises(OutputError, match="/dev/full: -o:"):
        write_atomic("/dev/full", "x" * 10)
    assert stat.S_ISCHR(os.stat("/dev/full").st_mode)


def test_export_writes_nothing_when_one_of_its_files_cannot_be_written(tmp_path, capsys):
    """relations.json's place taken by a folder: export stops with one line naming it, exit 2, and neither
    domain.pddl nor problem.pddl (which come first) is left behind."""
    out = tmp_path / "exp"
    (out / "relations.json").mkdir(parents=True)
    assert main(["export", str(EXAMPLES / "stack.yaml"), "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"relscene: {out / 'relations.json'}: -o: is a folder, expected a file name"]
    assert sorted(os.listdir(out)) == ["relations.json"]

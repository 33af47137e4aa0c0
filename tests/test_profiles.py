"""Profiles: named settings, overridden by every explicit flag, key or keyword, and named in every output."""

import json

import pytest
from conftest import EXAMPLES

from relscene.analysis import analyze
from relscene.cli import main
from relscene.profiles import PROFILES, Settings, resolve
from relscene.relations.loader import load_scene

RAMP = str(EXAMPLES / "chocked-on-ramp.yaml")  # a crate on a 20 deg ramp, mu_max 0.5, and the chock Z below it


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_the_default_profile_is_the_paper_exactly():
    assert resolve() == resolve("paper") == Settings("paper", 1, 0.0, False, False)


def test_an_explicit_setting_wins_over_the_profile():
    assert resolve("perceived", model="paper", pile_check=None) == Settings("paper", 3, 0.3, True, False)
    assert resolve("physics", physics_check=False).physics_check is False
    with pytest.raises(ValueError, match="unknown profile 'best'"):
        resolve("best")


@pytest.mark.parametrize(("argv", "margin", "supp"), [((), 0.3, [["Z", "X"]]), (("--friction-margin", "0"), 0.0, [])])
def test_profile_in_the_cli(capsys, argv, margin, supp):
    """(1 - 0.3) * 0.5 = 0.35 < tan 20 deg = 0.364: with the profile's margin the crate needs its chock, at 0.5 it does not."""
    code, out, _ = run(capsys, "analyze", RAMP, "--profile", "perceived", "--json", "--jobs", "1", *argv)
    doc = json.loads(out)
    assert code == 0 and doc["profile"] == "perceived" and doc["model"] == "elastic"
    assert doc.get("friction_margin", 0.0) == margin and doc["support_sets"] == 3
    assert [p for p in doc["supp"] if p[1] == "X"] == supp


def test_a_profile_equals_its_flags_spelled_out(capsys):
    """The perceived profile's plan is the plan of its settings given one by one (both computed here, independently)."""
    scene = str(EXAMPLES / "board-on-light-box.yaml")
    code, out, _ = run(capsys, "plan", scene, "--profile", "perceived", "--json")
    by_profile = json.loads(out)
    code2, out2, _ = run(
        capsys, "plan", scene, "--json", "--model", "elastic", "--support-sets", "3", "--friction-margin", "0.3", "--pile-check"
    )
    by_flags = json.loads(out2)
    assert code == code2
    for doc in (by_profile, by_flags):
        doc.pop("time_s")
    assert by_profile.pop("profile") == "perceived" and by_flags.pop("profile") == "paper"
    assert by_profile == by_flags
    assert by_profile["settings"] == {
        "model": "elastic",
        "mu_max": 0.5,  # the scene's own (its header)
        "support_sets": 3,
        "friction_margin": 0.3,
        "pile_check": True,
        "physics_check": False,
        "relations_check": False,
        "together": 1,
        "encoding": "grounded",
    }
    assert "pile_check" in by_profile  # the check ran: its report is in the document


def test_no_flag_turns_a_profile_check_off(capsys):
    code, out, _ = run(capsys, "plan", str(EXAMPLES / "stack.yaml"), "--profile", "perceived", "--no-pile-check", "--json")
    doc = json.loads(out)
    assert code == 0 and doc["settings"]["pile_check"] is False and "pile_check" not in doc


def test_the_text_output_names_the_profile(capsys):
    _, out, _ = run(capsys, "analyze", str(EXAMPLES / "stack.yaml"), "--profile", "perceived", "--jobs", "1")
    assert "profile perceived: elastic model, support sets of up to 3, friction margin 0.3, pile check\n" in out


def test_the_python_api_takes_a_profile():
    a = analyze(load_scene(RAMP), profile="perceived", jobs=1)
    assert (a.profile, a.model, a.support_sets, a.friction_margin, a.settings.pile_check) == ("perceived", "elastic", 3, 0.3, True)
    assert ("Z", "X") in a.supp.supp
    assert analyze(load_scene(RAMP), profile="perceived", model="cone", jobs=1).model == "cone"


def test_batch_files_take_a_profile(tmp_path, capsys):
    batch = tmp_path / "batch.yaml"
    batch.write_text(f"scenes: [{RAMP}]\nprofile: perceived\nfriction_margin: 0\n")
    assert main(["batch", str(batch), "-o", str(tmp_path / "out"), "--jobs", "1"]) == 0
    plan = json.loads((tmp_path / "out" / "chocked-on-ramp" / "plan.json").read_text())
    assert plan["profile"] == "perceived" and plan["settings"]["friction_margin"] == 0.0 and plan["settings"]["pile_check"] is True
    batch.write_text(f"scenes: [{RAMP}]\nprofile: safest\n")
    assert main(["batch", str(batch), "-o", str(tmp_path / "bad")]) == 2
    err = capsys.readouterr().err.splitlines()
    assert err[-1] == f"relscene: {batch}: profile: expected one of {', '.join(PROFILES)}, got 'safest'"


@pytest.mark.parametrize(
    ("given", "message"),
    [
        ({"friction_margin": 1.0}, r"friction_margin must be in \[0, 1\), got 1.0"),
        ({"support_sets": 0}, "support_sets must be >= 1, got 0"),
        ({"model": "rigid"}, "model: expected one of paper, cone, elastic, got 'rigid'"),
    ],
)
def test_settings_are_checked_where_they_are_made(given, message):
    """resolve is the one place settings are made; analyze and Session get its check."""
    from relscene import Session

    with pytest.raises(ValueError, match=message):
        resolve("perceived", **given)
    with pytest.raises(ValueError, match=message):
        analyze(load_scene(RAMP), jobs=1, **given)
    with pytest.raises(ValueError, match=message):
        Session(RAMP, jobs=1, **given)

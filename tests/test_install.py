"""relscene installs under one import namespace: beside PyPI's `pddl` package, both work, and removing one leaves the other.

Before relscene. was its namespace, `pip install relscene` wrote a top-level `pddl/__init__.py` over PyPI's `pddl`, and
uninstalling `pddl` deleted relscene's files. This builds and installs relscene from the checkout into a fresh virtual
environment with PyPI's pddl 0.5.1 (a PDDL parser), and lets that parser read relscene's own domain and problem files.
"""

from __future__ import annotations

import subprocess
import venv

import pytest
from conftest import EXAMPLES, ROOT

pytestmark = pytest.mark.slow


def _pip(python, *args):
    return subprocess.run([python, "-m", "pip", "-q", "--disable-pip-version-check", *args], capture_output=True, text=True)


@pytest.fixture(scope="module")
def env(tmp_path_factory):
    where = tmp_path_factory.mktemp("beside-pddl")
    venv.create(where / "venv", with_pip=True)
    python = str(where / "venv" / "bin" / "python")
    got = _pip(python, "install", "numpy", "pddl==0.5.1")
    if got.returncode:
        pytest.skip(f"PyPI's pddl 0.5.1 could not be installed: {got.stderr.strip().splitlines()[-1:]}")
    built = _pip(python, "install", "--no-deps", str(ROOT))  # relscene's own dependencies are not needed for these imports
    assert built.returncode == 0, built.stderr
    return where, python


def _run(python, code: str):
    return subprocess.run([python, "-c", code], capture_output=True, text=True, cwd="/")


def test_both_packages_work_in_one_environment(env, tmp_path):
    where, python = env
    from relscene.analysis import analyze
    from relscene.planning import export_files, task_of
    from relscene.relations.loader import load_scene

    a = analyze(load_scene(str(EXAMPLES / "stack.yaml")), jobs=1)
    problem = tmp_path / "problem.pddl"
    problem.write_text(export_files(a, task_of(a))["problem.pddl"])
    got = _run(
        python,
        "import importlib.resources, pddl, relscene.domains\n"
        "from pddl import parse_domain, parse_problem\n"
        "from relscene.pddl.names import pddl_names\n"
        "domain = parse_domain(str(importlib.resources.files('relscene.domains') / 'safe-unloading.pddl'))\n"
        f"problem = parse_problem({str(problem)!r})\n"
        "print(pddl.__file__)\n"
        "print(domain.name, sorted(a.name for a in domain.actions))\n"
        "print(sorted(o.name for o in problem.objects))\n"
        "print(pddl_names(['0', '1', '2']))\n",
    )
    assert got.returncode == 0, got.stderr
    lines = got.stdout.splitlines()
    assert lines[0].endswith("site-packages/pddl/__init__.py")  # PyPI's parser, not a package of relscene's
    assert lines[1] == "safe-unloading ['remove']"
    # the stack's blocks 0, 1, 2 and the ground, as the problem file names them ("0" -> "b-0")
    assert lines[2] == "['b-0', 'b-1', 'b-2', 'ground']"
    assert lines[3] == "{'0': 'b-0', '1': 'b-1', '2': 'b-2'}"


def test_nothing_of_relscenes_is_top_level(env):
    where, python = env
    # every installed file but the console script (../../../bin/relscene) lies under relscene/ or its metadata
    got = _run(python, "import importlib.metadata as m; print(*sorted({f.parts[0] for f in m.files('relscene') if f.parts[0] != '..'}))")
    assert got.returncode == 0, got.stderr
    from relscene import __version__

    assert got.stdout.split() == ["relscene", f"relscene-{__version__}.dist-info"]  # pyproject's version is the package's


def test_uninstalling_pddl_leaves_relscene_whole(env):
    where, python = env
    assert _pip(python, "uninstall", "-y", "pddl").returncode == 0
    got = _run(
        python,
        "import importlib.metadata as m\n"
        "missing = [str(f) for f in m.files('relscene') if f.suffix in ('.py', '.pddl') and not f.locate().exists()]\n"
        "import relscene.pddl.names, relscene.domains\n"
        "print(len(missing), relscene.domains.domain_text()[:25])\n",
    )
    assert got.returncode == 0, got.stderr
    assert got.stdout.strip() == "0 ; Safe unloading (relscen"


def test_an_editable_install_maps_every_package_to_its_folder(tmp_path):
    venv.create(tmp_path / "venv", with_pip=True)
    python = str(tmp_path / "venv" / "bin" / "python")
    got = _pip(python, "install", "--no-deps", "-e", str(ROOT))
    assert got.returncode == 0, got.stderr
    names = ("relscene", "relscene.relations", "relscene.solvers", "relscene.pddl", "relscene.domains", "relscene.physics")
    got = _run(python, "import importlib.util\n" + "".join(f"print(importlib.util.find_spec({n!r}).origin)\n" for n in names))
    assert got.returncode == 0, got.stderr
    folders = ("app", "relations", "solvers", "pddl", "domains", "physics")  # pyproject.toml's package-dir
    assert got.stdout.split() == [str(ROOT / f / "__init__.py") for f in folders]

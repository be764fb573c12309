"""Start-up: the command line's help and version need none of the numeric stack.

Each case runs in a fresh interpreter (``python -c``), since this process has long imported
numpy; it prints the heavy modules found in ``sys.modules`` after the command.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

import planner
from planner._version import __version__

HEAVY = ("numpy", "shapely", "scipy", "trimesh", "viser", "viewer")

PROBE = """
import contextlib, io, json, sys
from planner.cli.main import main
argv, heavy = json.loads(sys.argv[1])
out = io.StringIO()
with contextlib.redirect_stdout(out):
    code = main(argv)
found = sorted(m for m in sys.modules if m.split(".")[0] in heavy)
print(json.dumps({"code": code, "stdout": out.getvalue(), "heavy": found}))
"""


def _run(argv: list[str]) -> dict:
    proc = subprocess.run([sys.executable, "-c", PROBE, json.dumps([argv, HEAVY])],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.splitlines()[-1])


@pytest.mark.parametrize("argv", [["--help"], ["solve", "--help"], ["--version"],
                                  ["serve", "--help"], ["scenes", "--help"],
                                  ["convert", "--help"], ["sweep", "--help"]],
                         ids=" ".join)
def test_help_and_version_import_no_numeric_stack(argv):
    r = _run(argv)
    assert r["code"] == 0
    assert r["heavy"] == [], f"{argv}: imported {r['heavy'][:8]}"


def test_version_is_the_one_of_planner_version():
    r = _run(["--version"])
    assert r["stdout"].strip() == f"antlink {__version__}"
    assert planner.__version__ == __version__
    assert __version__.count(".") == 2 and all(p.isdigit() for p in __version__.split("."))


def test_help_still_lists_every_command():
    """The top-level help is built without the subcommands' flags; it still names them."""
    text = _run(["--help"])["stdout"]
    for command in ("solve", "bench", "sweep", "serve", "convert", "scenes", "--version"):
        assert command in text


def test_solve_help_lists_the_colony_and_map_flags():
    """``solve --help`` stays complete though planner.scene.model is not imported for it."""
    text = _run(["solve", "--help"])["stdout"]
    for flag in ("--radius", "--unknown", "--ants", "--iterations", "--json", "--config"):
        assert flag in text


def test_the_viewer_imports_trimesh_only_to_draw():
    """``antlink serve`` answers before a browser connects; trimesh (~0.5 s, it pulls in scipy)
    is first needed by the first drawing of a scene, so importing the app must not load it."""
    code = ("import sys, viewer.app, viewer.session, viewer.draw.obstacles, viewer.edit.view; "
            "print(sorted(m for m in sys.modules if m.split('.')[0] in ('trimesh', 'scipy')))")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "[]"

"""examples/: the script and the notebook run as a user runs them (issue 17 item 3).

The script runs in a subprocess from an empty directory (nothing of the checkout on its path
but the installed package); the notebook runs with nbclient on a python3 kernel, in an empty
directory too, and must be stored without outputs.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from tests.support.helpers import ROOT

EXAMPLES = ROOT / "examples"
FILES = ("path.csv", "path.geojson", "path.yaml")


def _clean_env() -> dict[str, str]:
    """The environment without PYTHONPATH (the example finds antlink as installed) and
    without MPLBACKEND (the kernel draws inline, the script draws nothing)."""
    return {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "MPLBACKEND")}


def test_plan_path_script_runs_from_an_empty_directory(tmp_path):
    out = subprocess.run([sys.executable, str(EXAMPLES / "plan_path.py")], cwd=tmp_path,
                         capture_output=True, text=True, timeout=300, env=_clean_env())
    assert out.returncode == 0, out.stderr
    assert "colony   168.3719" in out.stdout and "Dijkstra 229.0611" in out.stdout
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(FILES)
    feature = json.loads((tmp_path / "path.geojson").read_text())
    assert feature["geometry"]["type"] == "LineString"
    assert feature["geometry"]["coordinates"][0] == [20.0, 180.0]
    assert (tmp_path / "path.csv").read_text().startswith("x,y\n20.0,180.0\n")


def test_the_first_example_of_docs_api_md_runs(tmp_path):
    text = (ROOT / "docs" / "api.md").read_text()
    code = text.split("```python\n", 1)[1].split("```", 1)[0]
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True,
                         text=True, timeout=300, env=_clean_env())
    assert out.returncode == 0, out.stderr
    assert out.stdout.splitlines()[:3] == ["168.3719", "229.0611", "168.3719"]
    assert (tmp_path / "path.yaml").exists()


def test_notebook_is_stored_without_outputs():
    nb = json.loads((EXAMPLES / "plan_path.ipynb").read_text())
    code = [c for c in nb["cells"] if c["cell_type"] == "code"]
    assert code and all(c["outputs"] == [] and c["execution_count"] is None for c in code)


def test_plan_path_notebook_runs(tmp_path):
    try:
        import nbclient
        import nbformat
    except ImportError:
        pytest.skip("nbclient/nbformat are not installed (pip install 'antlink[test]')")
    pytest.importorskip("matplotlib", reason="the notebook draws: pip install 'antlink[plot]'")
    nb = nbformat.read(EXAMPLES / "plan_path.ipynb", as_version=4)
    client = nbclient.NotebookClient(nb, kernel_name="python3", timeout=300,
                                     resources={"metadata": {"path": str(tmp_path)}})
    client.execute(env=_clean_env())
    text = "".join(o.get("text", "") for c in nb.cells if c.cell_type == "code"
                   for o in c.outputs)
    assert "colony   168.3719" in text and "wrote path.yaml" in text
    images = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs
              if "image/png" in o.get("data", {})]
    assert len(images) == 2  # the two plots
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(FILES)

"""The gallery (examples/*.py, jupytext percent scripts) runs top to bottom as notebooks: each
is converted with jupytext and executed cell by cell in a fresh Jupyter kernel by nbclient, as
the documentation build executes it. The checks are the notebooks' own asserts (each compares
a number with an independent computation or a physical bound); a failing one fails here with
the cell's traceback."""

from __future__ import annotations

import pytest

from conftest import ROOT

EXAMPLES = sorted((ROOT / "examples").glob("*.py"))

jupytext = pytest.importorskip("jupytext")
nbclient = pytest.importorskip("nbclient")


def test_every_notebook_is_in_the_site_and_the_gallery_index():
    mkdocs = (ROOT / "mkdocs.yml").read_text()
    index = (ROOT / "examples" / "index.md").read_text()
    assert len(EXAMPLES) >= 8
    for path in EXAMPLES:
        assert f"examples/{path.name}" in mkdocs, path.name
        assert f"]({path.name})" in index, path.name


def test_notebooks_are_percent_scripts_without_outputs():
    for path in EXAMPLES:
        text = path.read_text()
        assert text.startswith("# %% [markdown]\n# # "), path.name      # a title cell first
        notebook = jupytext.reads(text, fmt="py:percent")
        code = [c for c in notebook.cells if c.cell_type == "code"]
        assert code and all(not c.get("outputs") for c in code)
        assert any("assert " in c.source for c in code), f"{path.name} checks nothing"


@pytest.mark.slow
@pytest.mark.parametrize("path", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_notebook_runs_top_to_bottom(path, tmp_path):
    notebook = jupytext.read(path)
    client = nbclient.NotebookClient(notebook, timeout=600, kernel_name="python3", allow_errors=False,
                                     resources={"metadata": {"path": str(tmp_path)}})
    client.execute()
    code = [c for c in notebook.cells if c.cell_type == "code"]
    assert all(c.get("execution_count") for c in code)  # every cell ran
    errors = [o for c in code for o in c.get("outputs", []) if o.get("output_type") == "error"]
    assert errors == []

"""The README's Python examples run as written."""

import os
import re

from conftest import ROOT


def test_readme_python_snippets_run(tmp_path):
    text = (ROOT / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    assert len(blocks) >= 3
    namespace: dict = {}
    cwd = os.getcwd()
    os.chdir(ROOT)
    try:
        for block in blocks:
            exec(compile(block.replace('"results.csv"', repr(str(tmp_path / "r.csv"))), "README.md", "exec"),
                 namespace)
    finally:
        os.chdir(cwd)
    assert namespace["system"].n_states > 0
    assert (tmp_path / "r.csv").exists()

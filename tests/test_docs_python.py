"""docs/python.md works as written: its Python blocks run in order, in one session, from the
repository root, and give what it says."""

import re

import numpy as np

from conftest import ROOT

TEXT = (ROOT / "docs" / "python.md").read_text()


def test_the_python_page_runs(tmp_path, monkeypatch):
    blocks = re.findall(r"```python\n(.*?)```", TEXT, re.S)
    assert len(blocks) >= 3
    (tmp_path / "scenarios").symlink_to(ROOT / "scenarios")  # "from the repository root"
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    for block in blocks:
        exec(compile(block, "docs/python.md", "exec"), namespace)
    assert namespace["system"].n_states > 0
    written = np.genfromtxt(tmp_path / "results" / "paper-pulse.csv", delimiter=",", names=True)
    assert np.allclose(written["tip_deflection"], namespace["result"]["tip_deflection"], rtol=1e-15, atol=0)
    assert namespace["stiffer"].chambers[1].K_f == 4.0                     # "4.0: chambers[1] is chamber 2"
    assert namespace["result"].units["tip_deflection"] == "m"
    run = namespace["run"]
    assert run["beam.v[40]"].size == run.time.size and "y_u_A" in run.names
    assert namespace["model"].assemble().input_names == ["tip_force"]
    assert "66 states" in TEXT and namespace["sc"].build().n_states == 66
    df = namespace["df"]
    assert df.attrs["units"]["tip_deflection"] == "m"                    # "m": every column's SI unit
    tip = namespace["result"]["tip_deflection"]
    assert namespace["peak_time"] == namespace["result"].time[np.argmax(np.abs(tip))]
    assert namespace["ds"]["tip_deflection"].attrs["units"] == "m"

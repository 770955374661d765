"""docs/blocks.md works as written: its examples run and give what it says."""

import re
import warnings

import numpy as np
import pytest

from conftest import ROOT
from reference_hasel import cantilever

TEXT = (ROOT / "docs" / "blocks.md").read_text()


def test_the_block_recipe_runs_and_its_numbers_are_right():
    blocks = re.findall(r"```python\n(.*?)```", TEXT, re.S)
    assert len(blocks) == 3
    namespace: dict = {}
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the recipe says which warning it silences
        for block in blocks:
            exec(compile(block, "docs/blocks.md", "exec"), namespace)
    EI, L = 2.66e7 * 5e-14, 0.12
    static = 1e-4 / (0.5 + 3 * EI / L**3)  # the Hermite FEM is exact for a tip load
    assert namespace["result"]["beam.v[12]"][-1] == pytest.approx(static, rel=1e-6)
    assert "1.9908e-04" in TEXT and f"{static:.4e}" == "1.9908e-04"
    system = namespace["system"]
    assert system.input_names == ["tip_force"] and system.n_states == 50
    run = namespace["run"]
    assert run.info["python_blocks"] == ["HardeningSpring"]  # called back from the C engine
    # the hardening spring's energy is in H: H = p M^-1 p / 2 + q K q / 2 + k x^4 / 4 (x the tip)
    K, M = cantilever(namespace["nodes"], 2.66e7, 5e-14, 2000.0, 1.5e-5)
    n = K.shape[0]
    x = np.array([run[name][-1] for name in run.names[: 2 * n]])
    p, q = x[:n], x[n:]
    expected = 0.5 * p @ np.linalg.solve(M, p) + 0.5 * q @ K @ q + 1e3 * q[-2] ** 4 / 4
    assert run["H"][-1] == pytest.approx(expected, rel=1e-10)

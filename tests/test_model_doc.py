"""docs/model.md stands alone and its numbers are right: the equivalent circuit's estimates of
the paper run's voltage, drift current and energies, recomputed here, agree with a run, and the
table in the doc states both as they are."""

import math
import re

import numpy as np
import pytest

import phs_blocks as pb
from conftest import PAPER_SCENARIO, ROOT

DOC = ROOT / "docs" / "model.md"


def test_docs_and_readme_stand_alone():
    for path in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]:
        text = path.read_text()
        assert "../shared" not in text and "shared/spec" not in text, path.name
        for target in re.findall(r"\]\(([^)#]+)\)", text):  # relative links resolve in the clone
            if "://" not in target:
                assert (path.parent / target).exists(), (path.name, target)
    assert "(docs/model.md)" in (ROOT / "README.md").read_text()


@pytest.fixture(scope="module")
def run():
    sc = pb.load_scenario(PAPER_SCENARIO)
    return sc, sc.simulate()


def circuit_estimates(sc, result) -> dict[str, float]:
    """The doc's section 7, written out again: source gamma u behind R, C shunted by r + L_ind."""
    c = sc.chambers[0]
    pulse = sc.signals["u_H"]
    u, t_on, t_off = pulse.amplitude, pulse.t_on, pulse.t_off
    theta = result["theta_1"][np.searchsorted(result.time, t_on + 0.01)]
    source = c.alpha * math.cos(c.beta * theta) * u  # gamma u, V
    tau = c.L_ind / (c.R + c.r)
    on = t_off - t_on
    i_final = source / (c.R + c.r)
    i_off = i_final * (1 - math.exp(-on / tau))
    charge = i_final * (on - tau * (1 - math.exp(-on / tau)))  # integral of i_L over the pulse, A s
    n = len(sc.chambers)
    return {
        "V": source,
        "i_L": i_off,
        "E_supplied": n * (source**2 / c.R * on - source * charge),
        "H": n * c.L_ind * i_off**2 / 2,
        "tau": tau,
    }


def test_the_circuit_explains_the_run(run):
    sc, result = run
    est = circuit_estimates(sc, result)
    assert est["tau"] == pytest.approx(140 / 30)
    at_off = np.searchsorted(result.time, 6.0)
    assert np.max(result["V_1"]) == pytest.approx(est["V"], rel=0.01)
    assert result["i_L_1"][at_off] == pytest.approx(est["i_L"], rel=0.01)
    assert result["E_supplied"][-1] == pytest.approx(est["E_supplied"], rel=0.02)
    assert result["H"][at_off] == pytest.approx(est["H"], rel=0.02)
    assert result["E_supplied"][-1] == pytest.approx(result["E_supplied"][at_off], rel=1e-12)  # source off


def _stated(cell: str) -> tuple[float, float]:
    """``"2.62e9 J"`` -> (2.62e9, 0.01e9): the value and the unit of its last digit."""
    match = re.search(r"(\d+(?:\.(\d+))?)(?:e([-+]?\d+))?\s*(kV|A|J|mm)", cell)
    assert match, cell
    mantissa, decimals, exponent, unit = match.groups()
    scale = 10.0 ** int(exponent or 0) * {"kV": 1e3, "mm": 1e-3}.get(unit, 1.0)
    return float(mantissa) * scale, 10.0 ** -len(decimals or "") * scale


def test_the_docs_table_states_the_run_and_the_estimates(run):
    sc, result = run
    est = circuit_estimates(sc, result)
    at_off = np.searchsorted(result.time, 6.0)
    actual = {
        "peak capacitor voltage": (np.max(result["V_1"]), est["V"]),
        "drift current": (result["i_L_1"][at_off], est["i_L"]),
        "`E_supplied`": (result["E_supplied"][-1], est["E_supplied"]),
        "`E_dissipated`": (result["E_dissipated"][-1], None),
        "stored `H`": (result["H"][at_off], est["H"]),
        "peak tip deflection": (np.max(result["tip_deflection"]), None),
    }
    text = DOC.read_text()
    rows = re.findall(r"^\| ([^|]+) \| ([^|]+) \| ([^|]+) \|$", text[text.index("| quantity | circuit estimate"):],
                      re.M)
    checked = set()
    for label, estimate, stated_run in rows:
        key = next((k for k in actual if label.startswith(k)), None)
        if key is None:
            continue
        value, estimated = actual[key]
        stated, digit = _stated(stated_run)
        assert abs(stated - value) <= 0.5 * digit, (label, stated, value)
        if estimated is not None:
            stated, digit = _stated(estimate)
            assert abs(stated - estimated) <= 0.5 * digit, (label, stated, estimated)
        checked.add(key)
    assert checked == set(actual)
    assert np.max(np.abs(result.energy_residual)) < 1e-8 * result["E_supplied"][-1]

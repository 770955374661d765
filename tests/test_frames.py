"""pandas and xarray views of results: the time index, the columns in order, the units as
metadata, the values bit for bit (checked against the result's own arrays and against the CSV
that ``to_csv`` writes, read back by pandas' own parser), and a phs_blocks error naming what to
install when a package is missing."""

from __future__ import annotations

import io
import sys

import numpy as np
import pytest

import phs_blocks as pb
from conftest import PAPER_SCENARIO, ROOT
from phs_blocks.core.errors import MissingDependencyError
from phs_blocks.scenario import SimulationSpec
from phs_blocks.sweeps.study import _units, plan
from phs_blocks.sweeps.table import SweepTable

pd = pytest.importorskip("pandas")
xr = pytest.importorskip("xarray")


@pytest.fixture(scope="module")
def result() -> pb.Result:
    sc = pb.load_scenario(PAPER_SCENARIO)
    return sc.replace(simulation=SimulationSpec(t_end=0.6, output_interval=0.01)).simulate()


@pytest.fixture(scope="module")
def curl_result() -> pb.Result:
    """A geometrically exact strip (a centreline), short and coarse."""
    sc = pb.load_scenario(ROOT / "scenarios" / "paper-6-chambers-curl.yaml")
    return sc.replace(simulation=SimulationSpec(t_end=0.02, output_interval=0.01)).simulate()


def test_result_to_pandas_time_index_columns_units_and_values(result, tmp_path):
    df = result.to_pandas()
    assert df.index.name == "time"
    assert np.array_equal(df.index.to_numpy(), result.time)
    assert list(df.columns) == result.names
    for name in result.names:
        assert df[name].dtype == np.float64
        assert np.array_equal(df[name].to_numpy(), result[name])
    assert df.attrs["units"] == result.column_units
    assert df.attrs["units"]["time"] == "s" and df.attrs["units"]["tip_deflection"] == "m"
    assert df.attrs["units"]["H"] == "J"
    # round trip through the CSV file, read by pandas' own parser (an independent reading)
    result.to_csv(tmp_path / "r.csv")
    back = pd.read_csv(tmp_path / "r.csv", index_col="time")
    pd.testing.assert_frame_equal(back, df, check_exact=True, check_index_type=False)
    # the peak from pandas is the peak of the array
    assert df["tip_deflection"].abs().max() == np.max(np.abs(result["tip_deflection"]))
    assert df["tip_deflection"].abs().idxmax() == result.time[np.argmax(np.abs(result["tip_deflection"]))]


def test_result_to_xarray(result, curl_result):
    ds = result.to_xarray()
    assert list(ds.data_vars) == result.names + ["centreline"] * (result.centreline is not None)
    assert np.array_equal(ds["time"].values, result.time) and ds["time"].attrs["units"] == "s"
    for name in result.names:
        assert np.array_equal(ds[name].values, result[name])
        assert ds[name].attrs["units"] == result.column_units[name]
        assert ds[name].dims == ("time",)
    assert ds.attrs["method"] == result.info["method"]
    # the same data as the DataFrame
    assert np.array_equal(ds[result.names].to_dataframe()["tip_deflection"].to_numpy(), result.to_pandas()["tip_deflection"])
    cs = curl_result.to_xarray()
    assert cs["centreline"].dims == ("time", "node", "axis")
    assert np.array_equal(cs["centreline"].sel(axis="y").values, curl_result.centreline[:, :, 1])
    assert cs["centreline"].attrs["units"] == "m"
    # the clamp stays at the origin; the tip's y is the tip deflection column
    assert np.all(cs["centreline"].isel(node=0).values == 0)


def test_missing_packages_are_a_phs_blocks_error_naming_the_install(result, monkeypatch):
    monkeypatch.setitem(sys.modules, "xarray", None)  # import xarray now raises ImportError
    with pytest.raises(MissingDependencyError) as err:
        result.to_xarray()
    assert isinstance(err.value, pb.PhsBlocksError)
    assert "pip install xarray" in str(err.value) and str(err.value).startswith("Result.to_xarray: ")
    assert "\n" not in str(err.value)
    monkeypatch.setitem(sys.modules, "pandas", None)
    with pytest.raises(MissingDependencyError, match="pip install pandas"):
        result.to_pandas()
    with pytest.raises(MissingDependencyError, match="SweepTable.to_pandas: .*pip install pandas"):
        SweepTable(["K_f", "error"], [{"K_f": 1.0, "error": ""}]).to_pandas()


def test_sweep_table_to_pandas_and_xarray():
    rows = [{"K_f": 2.0, "peak_tip_deflection": 0.011, "error": ""},
            {"K_f": 3.0, "error": "failed on its worker"},
            {"K_f": 4.0, "peak_tip_deflection": 0.007, "error": ""}]
    table = SweepTable(["K_f", "peak_tip_deflection", "error"], rows,
                       units={"K_f": "N/m", "peak_tip_deflection": "m"})
    df = table.to_pandas()
    assert df.index.name == "variant" and list(df.index) == [0, 1, 2]
    assert list(df.columns) == ["K_f", "peak_tip_deflection", "error"]
    assert df.attrs["units"] == {"K_f": "N/m", "peak_tip_deflection": "m", "error": ""}
    assert df["K_f"].tolist() == [2.0, 3.0, 4.0]
    assert np.isnan(df["peak_tip_deflection"][1]) and df["peak_tip_deflection"][2] == 0.007
    assert df["error"].tolist() == ["", "failed on its worker", ""]
    # the CSV the sweep writes, read by pandas, is the same table
    back = pd.read_csv(io.StringIO(table.to_csv_text()), keep_default_na=False,
                       na_values={"peak_tip_deflection": [""]})
    assert back["K_f"].tolist() == df["K_f"].tolist() and back["error"].tolist() == df["error"].tolist()
    ds = table.to_xarray()
    assert ds["K_f"].attrs["units"] == "N/m" and ds["K_f"].dims == ("variant",)
    assert np.array_equal(ds["K_f"].values, [2.0, 3.0, 4.0])


def test_sweep_units_of_varied_names_and_metrics():
    sc = pb.load_scenario(PAPER_SCENARIO)
    p = plan(sc, {"K_f_2": [2.0, 3.0], "a_K": [0.02, 0.03], "inputs.u_H.amplitude": [500.0, 1000.0]},
             combine="zip", metrics=["peak_tip_deflection", "E_supplied", "peak_time"])
    units = _units(p)
    # model.md's units: K_f a torsional stiffness (N m/rad), a_K a time (s); a key path of the
    # scenario has no declared unit
    assert units["K_f_2"] == "N m/rad" and units["a_K"] == "s" and units["inputs.u_H.amplitude"] == ""
    assert units["peak_tip_deflection"] == "m" and units["E_supplied"] == "J" and units["peak_time"] == "s"


@pytest.mark.long  # one identification (two parameters, 1.2 s of data)
def test_identification_result_to_pandas_and_xarray(tmp_path):
    from phs_blocks.identify import fit_percent, identify
    from phs_blocks.identify.synthetic import synthetic_data, write_csv
    from phs_blocks.simulate import Table

    sc = pb.load_scenario(PAPER_SCENARIO).replace(simulation=SimulationSpec(t_end=1.2, output_interval=0.02))
    edges = Table(((0.0, 0.0), (0.2, 0.0), (0.24, 1000.0), (0.8, 1000.0), (0.84, 0.0)))
    write_csv(tmp_path / "data.csv", synthetic_data(sc, {"L_ind": 100.0, "a_K": 0.03}, {"u_H": edges}))
    r = identify(sc, tmp_path / "data.csv", "L_ind,a_K", jobs=1)
    params = r.to_pandas()
    assert params.index.name == "parameter" and list(params.index) == ["L_ind", "a_K"]
    assert list(params.columns) == ["value", "start", "std_error", "relative_std_error", "unit"]
    assert params["value"].tolist() == [r.params["L_ind"], r.params["a_K"]]
    assert params.attrs["units"] == {"L_ind": "H", "a_K": "s"} == dict(params["unit"])
    assert params.loc["L_ind", "value"] == pytest.approx(100.0, rel=1e-3)  # the synthetic truth
    se = r.std_errors
    assert params["relative_std_error"].tolist() == [se[n] / r.params[n] for n in ("L_ind", "a_K")]
    tip = r.to_pandas("tip")
    assert tip.index.name == "time" and list(tip.columns) == ["measured", "model", "start"]
    assert tip.attrs["units"] == {"time": "s", "measured": "m", "model": "m", "start": "m"}
    # the fit recomputed from the frame's columns with the paper's formula, written out here
    y, yhat = tip["measured"].to_numpy(), tip["model"].to_numpy()
    assert 100 * (1 - np.linalg.norm(y - yhat) / np.linalg.norm(y - y.mean())) == pytest.approx(tip.attrs["fit"],
                                                                                                 abs=1e-9)
    assert tip.attrs["fit"] == fit_percent(r.experiment.tip, r.model_tip)
    ds = r.to_xarray()
    assert list(ds["parameter"].values) == ["L_ind", "a_K"] and list(ds["unit"].values) == ["H", "s"]
    assert np.array_equal(ds["model"].values, r.model_tip) and ds["model"].attrs["units"] == "m"
    assert ds["correlation"].shape == (2, 2) and np.allclose(np.diag(ds["correlation"].values), 1.0)
    with pytest.raises(pb.PhsBlocksError, match="'parameters' or 'tip'"):
        r.to_pandas("tips")

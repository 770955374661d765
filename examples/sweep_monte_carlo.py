# %% [markdown]
# # A sweep and a Monte Carlo study
#
# `pb.sweep` runs variants of a scenario on a Dask cluster, one table row each: a grid over the
# fluid stiffness `K_f` and the pulse amplitude, then a Monte Carlo study of `K_f` drawn from a
# normal distribution. A notebook gets a cluster of its own here: one worker inside this process
# (threads, no worker processes to start); `pb.sweep(..., client=None)` would start worker
# processes, and a scheduler address runs the same sweep on a real cluster.

# %%
import distributed
import matplotlib.pyplot as plt
import numpy as np

import phs_blocks as pb
from phs_blocks.scenario import SimulationSpec

scenario = pb.load_scenario("paper-6-chambers-pulse").replace(
    simulation=SimulationSpec(t_end=0.8, output_interval=0.005))        # past the pulse's edge at 0.5 s
client = distributed.Client(processes=False, n_workers=1, threads_per_worker=2, dashboard_address=":0")

grid = pb.sweep(scenario, {"K_f": [2.0, 3.0, 4.0], "inputs.u_H.amplitude": [600.0, 1000.0]},
                metrics=["peak_tip_deflection", "E_supplied"], client=client)
table = grid.to_pandas()
table

# %%
fig, ax = plt.subplots(figsize=(5, 3.5))
for amplitude, rows in table.groupby("inputs.u_H.amplitude"):
    ax.plot(rows["K_f"], rows["peak_tip_deflection"] * 1e3, "o-", label=f"{amplitude:g} V")
ax.set_xlabel(f"K_f [{table.attrs['units']['K_f']}]")
ax.set_ylabel("peak tip deflection [mm]")
ax.legend()

# %% [markdown]
# Checks: each row is the run of its variant (one variant recomputed here, serially, and its
# peak taken from the result's column); a stiffer fluid gives a smaller peak, a higher voltage a
# larger one.

# %%
assert grid.failed == []
row = table.iloc[3]
serial = scenario.with_values(K_f=row["K_f"]).replace(
    inputs=(("u_H", pb.Pulse(amplitude=row["inputs.u_H.amplitude"], t_on=0.5, t_off=6.0)),
            ("tip_force", pb.Constant(0.0)))).simulate()
tip = serial["tip_deflection"]
assert row["peak_tip_deflection"] == tip[np.argmax(np.abs(tip))], (row["peak_tip_deflection"], tip.max())
for amplitude, rows in table.groupby("inputs.u_H.amplitude"):
    assert np.all(np.diff(rows.sort_values("K_f")["peak_tip_deflection"]) < 0)
for K_f, rows in table.groupby("K_f"):
    assert np.all(np.diff(rows.sort_values("inputs.u_H.amplitude")["peak_tip_deflection"]) > 0)

# %% [markdown]
# ## Monte Carlo: `K_f` uncertain by 10 %
#
# Twelve draws of `K_f ~ normal(3, 0.3)` with a fixed seed (recorded in the provenance, so the
# study repeats).

# %%
study = pb.sweep(scenario, {"K_f": "normal(3.0,0.3)"}, samples=12, seed=2026,
                 metrics=["peak_tip_deflection"], client=client)
draws = study.to_pandas()
peak = draws["peak_tip_deflection"] * 1e3
print(f"peak tip deflection {peak.mean():.3f} mm +- {peak.std():.3f} mm (12 draws); "
      f"K_f drawn {draws['K_f'].mean():.3f} +- {draws['K_f'].std():.3f}")
fig, ax = plt.subplots(figsize=(5, 3.5))
ax.plot(draws["K_f"], peak, "o")
ax.set_xlabel("K_f [N m/rad]")
ax.set_ylabel("peak tip deflection [mm]")

# %% [markdown]
# Checks: the draws' mean lies within four standard errors of the distribution's mean
# (`0.3 / sqrt(12)` each), and the peaks follow the grid: each Monte Carlo peak lies between the
# grid's peaks at the neighbouring `K_f` (the peak falls with `K_f`) at 1 kV.

# %%
assert abs(draws["K_f"].mean() - 3.0) < 4 * 0.3 / np.sqrt(12)
at_1kV = table[table["inputs.u_H.amplitude"] == 1000.0].sort_values("K_f")
inside = draws[(draws["K_f"] > 2.0) & (draws["K_f"] < 4.0)]
lower = np.where(inside["K_f"] < 3.0, at_1kV["peak_tip_deflection"].iloc[1], at_1kV["peak_tip_deflection"].iloc[2])
upper = np.where(inside["K_f"] < 3.0, at_1kV["peak_tip_deflection"].iloc[0], at_1kV["peak_tip_deflection"].iloc[1])
assert np.all((inside["peak_tip_deflection"] >= lower) & (inside["peak_tip_deflection"] <= upper))
client.close()

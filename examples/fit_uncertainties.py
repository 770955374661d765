# %% [markdown]
# # A fit to data, with uncertainties
#
# Four parameters of the paper's actuator from one noisy record of the tip: the drift
# inductance `L_ind`, the damping `a_K`, the fluid stiffness `K_f` and the electrostatic gain
# `alpha`. The data come from known values (so the answer can be checked) with 1 % noise. The
# identification says what the data determine: for this input the tip follows
# `alpha^2 / K_f`, so `K_f` and `alpha` separately are a ridge, held at the start rather than
# returned as an arbitrary point on it. Criterion and the honesty of the standard errors:
# `docs/identification.md`.

# %%
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

import phs_blocks as pb
from phs_blocks.identify import identify
from phs_blocks.identify.synthetic import synthetic_data, write_csv
from phs_blocks.scenario import SimulationSpec
from phs_blocks.simulate import Table

scenario = pb.load_scenario("paper-6-chambers-pulse").replace(
    simulation=SimulationSpec(t_end=1.6, output_interval=0.02))
truth = {"L_ind": 100.0, "a_K": 0.03, "K_f": 2.5, "alpha": 29.0}
edges = Table(((0.0, 0.0), (0.2, 0.0), (0.24, 1000.0), (1.0, 1000.0), (1.04, 0.0)))   # sharp edges
data = Path(tempfile.mkdtemp()) / "measured.csv"
write_csv(data, synthetic_data(scenario, truth, {"u_H": edges}, noise=0.01, seed=3))

result = identify(scenario, data, "L_ind,a_K,K_f,alpha", jobs=1)
print("unidentifiable:", result.analysis.unidentifiable)
table = result.to_pandas()
table

# %%
fig, (ax, bx) = plt.subplots(1, 2, figsize=(10, 3.6), gridspec_kw={"width_ratios": [1.6, 1]})
tip = result.to_pandas("tip")
ax.plot(tip.index, tip["measured"] * 1e3, ".", ms=3, color="0.5", label="measured")
ax.plot(tip.index, tip["start"] * 1e3, "C1--", label=f"start values, fit {result.fit_start:.1f} %")
ax.plot(tip.index, tip["model"] * 1e3, "C0", label=f"identified, fit {result.fit:.2f} %")
ax.set_xlabel("time [s]")
ax.set_ylabel("tip deflection [mm]")
ax.legend(fontsize=8)
determined = table.dropna(subset=["std_error"])
relative = determined["value"] / np.array([truth[n] for n in determined.index])
bx.errorbar(np.arange(len(determined)), relative, yerr=determined["relative_std_error"] * 2, fmt="o", capsize=4)
bx.axhline(1.0, color="0.5", lw=0.8)
bx.set_xticks(np.arange(len(determined)), determined.index)
bx.set_ylabel("identified / true (2 standard errors)")
fig.tight_layout()

# %% [markdown]
# Checks: the ridge is named; every parameter with a standard error has the truth within three
# of them; the held combination is the start's, and the determined one, `alpha^2 / K_f`, is the
# truth's to within the data's resolution; the fit, recomputed from the table with the paper's
# formula, is the reported one, and it is within the noise of the best possible (the fit of the
# true parameters, computed here by simulating them).

# %%
assert any("K_f" in label and "alpha" in label for label in result.analysis.unidentifiable)
for name, row in determined.iterrows():
    assert abs(row["value"] - truth[name]) < 3 * row["std_error"], (name, row["value"], row["std_error"])
p = result.params
ratio, true_ratio = p["alpha"] ** 2 / p["K_f"], truth["alpha"] ** 2 / truth["K_f"]
assert abs(ratio / true_ratio - 1) < 0.01, ratio / true_ratio
start = {q.name: q.start for q in result.parameters}
assert abs(p["K_f"] ** 2 * p["alpha"] / (start["K_f"] ** 2 * start["alpha"]) - 1) < 1e-6   # held at the start


def fit(y, y_hat):
    return 100.0 * (1.0 - np.linalg.norm(y - y_hat) / np.linalg.norm(y - y.mean()))


y = tip["measured"].to_numpy()
assert abs(fit(y, tip["model"].to_numpy()) - result.fit) < 1e-9
true_run = scenario.with_values(**truth).replace(inputs=(("u_H", edges), ("tip_force", pb.Constant(0.0)))).simulate()
best = fit(y, np.interp(tip.index, true_run.time, true_run["tip_deflection"]))
assert result.fit >= best - 0.05, (result.fit, best)
print(f"fit {result.fit:.3f} % (true parameters {best:.3f} %); alpha^2/K_f within "
      f"{abs(ratio / true_ratio - 1) * 100:.3f} % of the truth")

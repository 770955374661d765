# %% [markdown]
# # The paper's Fig. 7, 8 and 9, with the identification
#
# Ponce et al. identify the drift inductance and the damping of their actuator from a measured
# tip deflection (Fig. 7: identification data, fit 87.24 %), validate on a negative input
# (Fig. 8: 85.95 %) and show the strip's deflection along its length (Fig. 9). Here the
# "measurement" is synthetic: the paper's actuator with known values (`L_ind = 100 H`,
# `a_K = 0.03 s` against the scenario's 140 H and 0.0228 s) and 1 % noise, from
# `phs_blocks.identify.synthetic` (what `phs-blocks synthesize` writes). Short horizons keep
# the notebook to seconds; `docs/identification.md` has the full story.

# %%
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from IPython.display import display

import phs_blocks as pb
from phs_blocks.identify import identify
from phs_blocks.identify.synthetic import synthetic_data, write_csv
from phs_blocks.run_figures import profile_figure
from phs_blocks.scenario import SimulationSpec
from phs_blocks.simulate import Pulse

scenario = pb.load_scenario("paper-6-chambers-pulse").replace(
    simulation=SimulationSpec(t_end=1.6, output_interval=0.02))
truth = {"L_ind": 100.0, "a_K": 0.03}
identification_input = Pulse(amplitude=1000.0, t_on=0.2, t_off=1.0)
validation_input = Pulse(amplitude=-800.0, t_on=0.1, t_off=0.8)   # Fig. 8: a negative input

folder = Path(tempfile.mkdtemp())
write_csv(folder / "measured.csv", synthetic_data(scenario, truth, {"u_H": identification_input}, noise=0.01, seed=7))
write_csv(folder / "other.csv", synthetic_data(scenario, truth, {"u_H": validation_input}, noise=0.01, seed=8))

result = identify(scenario, folder / "measured.csv", "L_ind,a_K", validation=folder / "other.csv", jobs=1)
result.to_pandas()

# %% [markdown]
# ## Fig. 7 and 8: measured against model
#
# The fit is the paper's, `100 (1 - ||y - y_hat|| / ||y - mean(y)||)` %; it is recomputed here
# from the plotted arrays.

# %%
def fit(y, y_hat):
    return 100.0 * (1.0 - np.linalg.norm(y - y_hat) / np.linalg.norm(y - y.mean()))


fig, axes = plt.subplots(2, 2, figsize=(10, 5.5), sharex="col", gridspec_kw={"height_ratios": [2, 1]})
for column, (experiment, model_tip, title, signal) in enumerate([
        (result.experiment, result.model_tip, "Fig. 7: identification", identification_input),
        (result.validation.experiment, result.validation.model_tip, "Fig. 8: validation", validation_input)]):
    t, y = experiment.time, experiment.tip
    ax, bx = axes[0, column], axes[1, column]
    ax.plot(t, y * 1e3, ".", ms=2.5, color="0.5", label="measured")
    ax.plot(t, model_tip * 1e3, "C0", label=f"model, fit {fit(y, model_tip):.2f} %")
    ax.set_title(title)
    ax.set_ylabel("tip deflection [mm]")
    ax.legend(fontsize=8)
    bx.plot(t, [signal.at(x) / 1e3 for x in t], "C3")
    bx.set_ylabel("u_H [kV]")
    bx.set_xlabel("time [s]")
fig.tight_layout()

# %% [markdown]
# Checks: the fits recomputed from the arrays are the ones the identification reports, and the
# identified model fits the data at least as well as the true parameters do (least squares can
# only do better on the data it was fitted to, up to the optimiser's tolerance); the truth lies
# within three standard errors of each estimate; the figure's peak is the model's largest tip
# deflection, within the noise of the measured peak.

# %%
y = result.experiment.tip
assert abs(fit(y, result.model_tip) - result.fit) < 1e-9
assert abs(fit(result.validation.experiment.tip, result.validation.model_tip) - result.validation.fit) < 1e-9
true_tip = np.interp(result.experiment.time, *(lambda r: (r.time, r["tip_deflection"]))(
    scenario.with_values(**truth).replace(inputs=(("u_H", identification_input), ("tip_force", pb.Constant(0.0)))
                                          ).simulate()))
assert result.fit >= fit(y, true_tip) - 0.01, (result.fit, fit(y, true_tip))
for name, value in truth.items():
    assert abs(result.params[name] - value) < 3 * result.std_errors[name], (name, result.params[name])
peak_model, peak_measured = result.model_tip.max(), y.max()
assert abs(peak_model - peak_measured) < 4 * result.noise_std
print(f"fit {result.fit:.2f} % (true parameters: {fit(y, true_tip):.2f} %), validation {result.validation.fit:.2f} %; "
      f"peak {peak_model * 1e3:.3f} mm (measured {peak_measured * 1e3:.3f} mm)")
print({k: f"{v:.4g} +- {result.std_errors[k]:.2g}" for k, v in result.params.items()})

# %% [markdown]
# ## Fig. 9: the deflection along the strip
#
# The identified model, driven by the identification input, at several instants: the beam's
# Hermite shape functions between the nodes, the chambers shaded.

# %%
identified = result.scenario()
run = identified.simulate()
figure, profile = profile_figure(identified, run)   # the figure `phs-blocks simulate` writes as profile.png
display(figure)

# %% [markdown]
# The profile's tip is the tip deflection column at the plotted instants (the Hermite
# interpolation passes through the nodes), and the clamp does not move.

# %%
nodes, nodal = run.beam
picked = np.searchsorted(run.time, profile["time"])
assert np.allclose(profile["v"][:, -1], run["tip_deflection"][picked], rtol=0, atol=1e-15)
assert np.all(profile["v"][:, 0] == 0.0) and profile["zeta"][-1] == nodes[-1]
assert np.allclose(nodal[:, -2], run["tip_deflection"], rtol=0, atol=1e-15)

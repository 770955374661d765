# %% [markdown]
# # Tip control, and its energy audit
#
# The IDA-PBC tip controller (`docs/control.md`) on the paper's actuator: the reference steps
# to 1 mm at 0.2 s. The controller is itself a port-Hamiltonian block, so the closed loop has an
# energy balance of its own: the plant's stored energy `H` and the controller's `H_c` change by
# what the inputs supply less what the resistors, dampers and the controller dissipate. The
# shipped `paper-6-chambers-tip-control` runs 12 s of steps, a swing and a load step; here a
# 1.2 s step.

# %%
import matplotlib.pyplot as plt
import numpy as np

import phs_blocks as pb
from phs_blocks.scenario import Scenario

definition = pb.load_scenario("paper-6-chambers-tip-control").to_dict()
definition["controller"]["reference"]["points"] = [[0, 0], [0.2, 0], [0.201, 0.001], [1.2, 0.001]]
definition["inputs"]["tip_force"] = {"kind": "constant", "value": 0.0}
definition["simulation"] = {"t_end": 1.2, "output_interval": 0.01}
scenario = Scenario.from_dict(definition)
run = scenario.simulate()
print(run.summary())

# %%
fig, (ax, bx) = plt.subplots(1, 2, figsize=(10, 3.6))
ax.plot(run.time, run["reference"] * 1e3, "k--", lw=1, label="reference")
ax.plot(run.time, run["reference_filtered"] * 1e3, "0.6", lw=1, label="filtered reference")
ax.plot(run.time, run["tip_deflection"] * 1e3, "C0", label="tip")
ax.set_xlabel("time [s]")
ax.set_ylabel("tip deflection [mm]")
ax.legend(fontsize=8)
bx.plot(run.time, run["closed_loop_residual"] / np.maximum(1.0, np.abs(run["E_supplied"]) +
                                                           np.abs(run["E_c_supplied"])), "C3")
bx.set_xlabel("time [s]")
bx.set_ylabel("closed-loop residual / energy supplied")
fig.tight_layout()

# %% [markdown]
# Checks: the audit recomputed here from the plant's and the controller's columns is the
# `closed_loop_residual` column, and it is a tiny fraction of the energy that flowed (the
# controller's discrete gradient balances its own energy to rounding; the plant's to the
# integrator's tolerance); the tip reaches the reference, within 2 % after a second.

# %%
H_loop = run["H"] + run["H_c"]
supplied = run["E_supplied"] + run["E_c_supplied"]
dissipated = run["E_dissipated"] + run["E_c_dissipated"]
residual = H_loop - H_loop[0] - (supplied - dissipated)
assert np.allclose(residual, run["closed_loop_residual"], rtol=0, atol=1e-9 * np.max(np.abs(supplied)))
flowed = max(np.max(np.abs(supplied)), np.max(np.abs(dissipated)), np.max(np.abs(H_loop)))
assert np.max(np.abs(residual)) / flowed < 100 * scenario.simulation.rtol, np.max(np.abs(residual)) / flowed
error = abs(run["tip_deflection"][-1] - run["reference"][-1]) / run["reference"][-1]
assert error < 0.02, error
print(f"closed-loop residual {np.max(np.abs(residual)) / flowed:.2e} of {flowed:.3g} J; final tip error {error:.2%}")

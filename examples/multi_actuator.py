# %% [markdown]
# # Several actuators on one strip
#
# Chambers go anywhere along a beam, each on its own voltage input. Here three chambers at
# irregular places on a 0.2 m strip (the shipped `multi-actuator-2-voltages`), two of them on
# `u_A` and one on `u_B`: `u_A` pulses, `u_B` stays off. The mesh is generated with a node at
# every chamber's ends and coupling point (`pb.mesh_nodes` does the same for a beam built in
# Python).

# %%
import matplotlib.pyplot as plt
import numpy as np

import phs_blocks as pb
from phs_blocks.scenario import Scenario

definition = pb.load_scenario("multi-actuator-2-voltages").to_dict()   # the shipped one, as a mapping
definition["beam"]["max_element_length"] = 0.01                        # a coarser mesh
definition["inputs"]["u_A"] = {"kind": "pulse", "amplitude": 1000.0, "t_on": 0.1, "t_off": 0.8}
definition["inputs"]["u_B"] = {"kind": "constant", "value": 0.0}
definition["simulation"] = {"t_end": 1.2, "output_interval": 0.005}
scenario = Scenario.from_dict(definition)                              # validated as a file is
chambers = scenario.chambers
for i, c in enumerate(chambers, start=1):
    print(f"chamber {i}: starts at {c.start} m, input {c.input}, K_f {c.K_f}")
run = scenario.simulate()
df = run.to_pandas()
df[["tip_deflection", "theta_1", "theta_2", "theta_3", "H"]].agg(["min", "max"])

# %%
fig, (ax, bx) = plt.subplots(1, 2, figsize=(10, 3.6))
ax.plot(run.time, run["tip_deflection"] * 1e3)
ax.set_xlabel("time [s]")
ax.set_ylabel("tip deflection [mm]")
for i, c in enumerate(chambers, start=1):
    bx.plot(run.time, np.degrees(run[f"theta_{i}"]), label=f"chamber {i} ({c.input}, start {c.start} m)")
bx.set_xlabel("time [s]")
bx.set_ylabel("chamber angle [deg]")
bx.legend(fontsize=8)
fig.tight_layout()

# %% [markdown]
# Checks from physics: chamber 2's source is off, so no charge reaches it (its `Q` stays at
# zero and it does no electrical work) while it still bends with the strip; the driven chambers
# charge; and the energy balance closes: the stored energy's change equals the energy supplied
# less the energy dissipated, recomputed here from the columns, to the tolerance the run was
# solved with.

# %%
assert np.max(np.abs(run["Q_2"])) == 0.0 and np.max(np.abs(run["theta_2"])) > 0
assert np.max(np.abs(run["Q_1"])) > 0 and np.max(np.abs(run["Q_3"])) > 0
residual = run["H"] - run["H"][0] - (run["E_supplied"] - run["E_dissipated"])
scale = max(np.max(np.abs(run["E_supplied"])), np.max(np.abs(run["H"])))
assert np.max(np.abs(residual)) / scale < 100 * run.info["rtol"], np.max(np.abs(residual)) / scale
print(f"peak tip deflection {np.max(np.abs(run['tip_deflection'])) * 1e3:.3f} mm; "
      f"energy residual {np.max(np.abs(residual)) / scale:.2e} of the energy that flows")

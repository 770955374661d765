# %% [markdown]
# # An FMU in fmpy
#
# Any scenario becomes an FMI 2.0 (or 3.0) co-simulation FMU. Every block of the paper's
# actuator has its evaluation in the C engine, so `pb.build_fmu` makes a standalone FMU by
# default: its binary is the engine itself and the host needs no Python (`docs/fmu.md`). That
# build compiles the engine for Linux and, where mingw-w64 is found, Windows, which takes
# tens of seconds; this notebook builds the Python-hosted FMU (`kind="python"`: a copy of
# phs_blocks and the scenario in the FMU, run by the host's Python), which builds in seconds
# and runs the same engine. fmpy runs it here as a master would, stepping it at 10 ms; its tip
# deflection is compared with the in-process run.

# %%
import tempfile
from pathlib import Path

import fmpy
import matplotlib.pyplot as plt
import numpy as np

import phs_blocks as pb
from phs_blocks.scenario import SimulationSpec

scenario = pb.load_scenario("paper-6-chambers-pulse").replace(
    simulation=SimulationSpec(t_end=1.0, output_interval=0.01))
fmu = pb.build_fmu(scenario, Path(tempfile.mkdtemp()) / "actuator.fmu", kind="python")
description = fmpy.read_model_description(str(fmu))
print(f"FMI {description.fmiVersion}, {len(description.modelVariables)} variables;",
      "inputs:", [v.name for v in description.modelVariables if v.causality == "input"])

# %%
out = fmpy.simulate_fmu(str(fmu), stop_time=1.0, output_interval=0.01,
                        output=["tip_deflection", "H", "E_supplied", "E_dissipated"])
run = scenario.simulate()
fig, ax = plt.subplots(figsize=(6, 3.5))
ax.plot(run.time, run["tip_deflection"] * 1e3, "C0", lw=3, alpha=0.4, label="in process")
ax.plot(out["time"], out["tip_deflection"] * 1e3, "k--", lw=1, label="FMU in fmpy")
ax.set_xlabel("time [s]")
ax.set_ylabel("tip deflection [mm]")
ax.legend()

# %% [markdown]
# Checks: the FMU's tip is the in-process run's at every sample (the same engine, the input's
# breakpoint at 0.5 s ending a step in both; to 1e-6 of the peak: the FMU integrates in steps
# of the master's, restarting at each); the FMU's own energy
# outputs close the balance `H - H(0) = E_supplied - E_dissipated` to the run's tolerance.

# %%
assert np.allclose(out["time"], run.time, rtol=0, atol=1e-12)
peak = np.max(np.abs(run["tip_deflection"]))
difference = np.max(np.abs(out["tip_deflection"] - run["tip_deflection"]))
assert peak > 0 and difference <= 1e-6 * peak, difference / peak
residual = out["H"] - out["H"][0] - (out["E_supplied"] - out["E_dissipated"])
assert np.max(np.abs(residual)) <= 100 * scenario.simulation.rtol * max(np.max(np.abs(out["E_supplied"])),
                                                                        np.max(np.abs(out["H"])))
print(f"peak {peak * 1e3:.4f} mm; FMU against in process: {difference / peak:.1e} of the peak")

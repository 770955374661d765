# %% [markdown]
# # A block of your own
#
# A block is a frozen dataclass that declares its states, the states of other blocks it reads
# (references: shared, not duplicated), its energy and its structure (`docs/blocks.md` is the
# recipe). This one is a translational spring-damper from a node of the strip to the frame:
# no state of its own, energy `k v^2 / 2` in the node's deflection `v`, a force `-c v'` on the
# node. It is put at the tip of a bare cantilever (no chambers), whose tip force stays an input.

# %%
from dataclasses import dataclass

import matplotlib.pyplot as plt
import numpy as np

import phs_blocks as pb
from phs_blocks.simulate.equilibrium import solve_equilibrium


@dataclass(frozen=True)
class TipSpring(pb.Block):
    k: float   # N/m
    c: float   # N s/m

    def states(self):
        return ()                                          # it shares the node's states

    def references(self):                                  # local variables w = [v, p_v]
        return (pb.Reference("v", "m"), pb.Reference("p_v", "kg m/s", kinetic=True))

    def stiffness(self):                                   # over w: energy k v^2 / 2
        return np.diag([self.k, 0.0])

    def structure(self):                                   # (J, R) over w: force -c v' on the node
        return None, np.diag([0.0, self.c])


E, I, rho, A, length = 2.66e7, 5e-14, 2000.0, 1.5e-5, 0.12
beam = pb.EulerBernoulliBeam(nodes=np.linspace(0.0, length, 9), E=E, I=I, rho=rho, A=A, a_M=5e-6, a_K=2.28e-2)
tip = beam.n_free_nodes


def cantilever(spring):
    model = pb.Interconnection()
    model.add("beam", beam)
    if spring is not None:
        model.add("spring", spring)
        model.connect("spring.v", f"beam.v[{tip}]")
        model.connect("spring.p_v", f"beam.p_v[{tip}]")
    model.expose(f"beam.force[{tip}]", "tip_force")
    return model


spring = TipSpring(k=2e-3, c=1e-4)
model = cantilever(spring)
print(model)

# %% [markdown]
# ## Statics against the closed form
#
# A tip force `F` on a cantilever with a spring `k` at its tip deflects it by
# `F / (3 E I / L^3 + k)`; the cubic Hermite elements are exact for a point load, so the
# equilibrium must match to the solver's tolerance. By Clapeyron's theorem the energy stored
# at equilibrium is half the work of the force, `F delta / 2`.

# %%
force = 1e-4   # N
system = model.assemble()
equilibrium = solve_equilibrium(system, [force])
delta = equilibrium.xt[system.state_names.index(f"beam.v[{tip}]")]
closed_form = force / (3 * E * I / length**3 + spring.k)
print(f"tip deflection {delta * 1e3:.6f} mm, closed form {closed_form * 1e3:.6f} mm; "
      f"without the spring {force / (3 * E * I / length**3) * 1e3:.3f} mm")
assert abs(delta / closed_form - 1) < 1e-8, delta / closed_form - 1
assert abs(equilibrium.H / (force * delta / 2) - 1) < 1e-8

# %% [markdown]
# ## Dynamics: the spring stiffens and damps the strip
#
# A step of the tip force, with and without the block; the energy balance of the run with the
# block closes (the damper's dissipation included in `E_dissipated`).

# %%
step = {"tip_force": {"kind": "step", "amplitude": force, "t_on": 0.05}}
with_spring = pb.simulate(model, step, t_end=2.0)
bare = pb.simulate(cantilever(None), step, t_end=2.0)
fig, ax = plt.subplots(figsize=(6, 3.5))
ax.plot(bare.time, bare[f"beam.v[{tip}]"] * 1e3, label="bare cantilever")
ax.plot(with_spring.time, with_spring[f"beam.v[{tip}]"] * 1e3, label="with TipSpring")
ax.axhline(closed_form * 1e3, color="0.5", ls="--", lw=0.8, label="static, with the spring")
ax.set_xlabel("time [s]")
ax.set_ylabel("tip deflection [mm]")
ax.legend(fontsize=8)

# %%
run = with_spring
residual = run["H"] - run["H"][0] - (run["E_supplied"] - run["E_dissipated"])
scale = max(np.max(np.abs(run["E_supplied"])), np.max(np.abs(run["H"])))
assert np.max(np.abs(residual)) / scale < 100 * run.info["rtol"], np.max(np.abs(residual)) / scale
# the supplied energy is the force's work on the tip: F times the tip's displacement since the step
displacement = run[f"beam.v[{tip}]"] - np.interp(0.05, run.time, run[f"beam.v[{tip}]"])
after = run.time > 0.05
assert np.allclose(run["E_supplied"][after], force * displacement[after], rtol=1e-4, atol=1e-6 * scale)
print(f"energy residual {np.max(np.abs(residual)) / scale:.1e} of the energy that flows")

"""The IDA-PBC tip law (docs/control.md derives it), at each sample, per controlled chamber ``i``:

    r_v   = clip(r_f + xi - k_v v_f)                      target shifted by integrator and tip damping
    tau_i = tau*_i(r_v) - k_P (theta_i - theta*_i(r_v)) - k_c delta_i
    V_i   = sqrt(2 max(tau_i, 0) / kappa_i(theta_i, l_p_i))          quasi-static inversion
    u_i   = (V_i + R_i i_L_i) / (c_i gamma(theta_i))                 drift compensation

``(theta*, tau*)(r)`` is the family of equilibria of the actuator with every driven input at one
voltage (no load, :mod:`.targets`); ``kappa = dC/dtheta + eta d dC/dl_p`` turns the capacitor
voltage into chamber torque (``tau = kappa V^2/2``); ``c_i`` is the measured source gain relative
to the model's. Chambers sharing an input get the mean of their voltages; each input is limited
to ``[u_min, u_max]``, and the integrator stops while the limit (or the family's end) holds it
against the error (conditional integration). The dynamic part (damping-injection filters and
the integrator) is the port-Hamiltonian block :class:`~.ida_pbc_block.IdaPbcController`.

In the shape mode (a :class:`~.targets.ShapeReference`) the target is the reference's
``(theta*, tau*)(t)`` through the reference filter, moved along the equilibrium manifold by one
integrator per driven input (:class:`~.ida_pbc_block.ShapeIntegrator`)::

    theta_d = theta_f + (d theta*/d w) dw,    tau_d = tau_f + (d tau*/d w) dw,    dw = N^-1 z
    z_j'    = k_S e_j,      e_j = mean over input j's chambers of n_i . (d_m,i - d_i)

(``w = u^2``; ``d_i`` the displacement of chamber ``i``'s measured node from its place on the
undeformed strip, ``d_m`` the filtered reference's lagged by ``model_lag``, ``n_i`` the strip's
normal there at the reference; ``N`` the derivative of the inputs' errors' outputs with respect
to ``w``); ``z_j`` is held while input ``j`` is at a limit that its error pushes further into.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import expm

from .ida_pbc_block import ShapeIntegrator
from .plant import ChamberModel, Plant
from .spec import ControllerSpec
from .targets import Family, ShapeReference, ShapeTarget


class IdaPbcLaw:
    """The IDA-PBC law of the module docstring, with the controller block's states. A fresh
    object per run; :meth:`command` is the law on measurements (as the controller FMU gets
    them), :meth:`update` the same on a plant state."""

    def __init__(self, spec: ControllerSpec, model: ChamberModel, family: Family | None, plant: Plant | None = None,
                 shape: ShapeReference | ShapeTarget | None = None) -> None:
        if isinstance(shape, ShapeTarget):
            shape = ShapeReference(np.zeros(1), (shape,))
        self.spec, self.model, self.family, self.plant, self.shape = spec, model, family, plant, shape
        self.driven = plant.driven if plant is not None else ()
        n = len(model.chambers)
        self.block = spec.block(n)
        self.k_P = self.block.k_P
        self.group = np.asarray(model.group, int)
        self.counts = np.bincount(self.group, minlength=model.n_inputs)
        self.x = np.zeros(n + 2)
        self.theta_prev: np.ndarray | None = None
        self.y_prev: float | None = None
        self.flow = 0.0
        self.supplied = self.dissipated = 0.0
        self.u_held: np.ndarray | None = None
        g = spec.gain_values
        self.gain_lag = g["gain_lag"]
        self.gain_ratio = np.ones(n)
        self.lag = g["model_lag"]
        self.r_m: float | None = None
        self.w_r = g["reference_filter"]
        self.r_f: np.ndarray | None = None
        if self.w_r > 0:  # critically damped second-order reference filter, exact under the hold
            A = np.array([[0.0, 1.0, 0.0], [-self.w_r**2, -2 * self.w_r, self.w_r**2], [0.0, 0.0, 0.0]])
            self.Phi = expm(A * spec.period)
        self.integrator = ShapeIntegrator(n_inputs=model.n_inputs, k_I=g["k_S"])
        self.z = np.zeros(model.n_inputs)
        self.z_flow = np.zeros(model.n_inputs)
        self.z_supplied = 0.0
        self.shape_f: np.ndarray | None = None
        self.d_m: np.ndarray | None = None

    def filtered_vector(self, r: np.ndarray) -> np.ndarray:
        """The vector ``r`` through the reference filter, component by component, from rest at 0."""
        if self.w_r <= 0:
            return r
        if self.shape_f is None:
            self.shape_f = np.zeros((2, r.size))
        out = self.shape_f[0].copy()
        self.shape_f = (self.Phi @ np.vstack([self.shape_f, r]))[:2]
        return out

    def filtered(self, r: float, y: float) -> float:
        """The reference through the filter (``w_r = 0``: unfiltered), which starts at rest at
        the tip's first measurement ``y``."""
        if self.w_r <= 0:
            return r
        if self.r_f is None:
            self.r_f = np.array([y, 0.0])
        out = float(self.r_f[0])
        self.r_f = (self.Phi @ np.array([self.r_f[0], self.r_f[1], r]))[:2]
        return out

    def update(self, t: float, xt: np.ndarray) -> tuple[np.ndarray, dict[str, float]]:
        assert self.plant is not None
        points = self.plant.displacements(xt) if self.shape is not None else None
        return self.command(t, *self.plant.measure(xt), displacement=points)

    def command(self, t: float, theta: np.ndarray, l_p: np.ndarray, i_L: np.ndarray, V_meas: np.ndarray,
                y: float, displacement: np.ndarray | None = None) -> tuple[np.ndarray, dict[str, float]]:
        """The voltages to hold from ``t`` (one per driven input) and the values to record.

        ``displacement`` (shape mode: ``(chambers, 2)``, m) is how far each controlled chamber's
        measured node has moved from its place on the undeformed strip."""
        m, block, h, spec = self.model, self.block, self.spec.period, self.spec
        theta, l_p, i_L, V_meas = (np.asarray(a, float) for a in (theta, l_p, i_L, V_meas))
        if self.theta_prev is not None:
            step = block.step(self.x, theta - self.theta_prev, y - self.y_prev, self.flow, h)
            self.x, self.supplied, self.dissipated = step.x, self.supplied + step.supplied, \
                self.dissipated + step.dissipated
            z_step = self.integrator.step(self.z, self.z_flow, h)
            self.z, self.z_supplied = z_step.x, self.z_supplied + z_step.supplied
        self.theta_prev, self.y_prev = theta, y
        xi = self.x[-1]
        v_f = block.tip_velocity(self.x)
        fam = self.family
        n = theta.size
        if self.shape is not None:  # hold a rest shape: the target moves to it through the filter
            ref = self.shape.at(t)
            th_ref, r = ref["theta"], float(ref["tip"])
            f = self.filtered_vector(np.concatenate([th_ref, ref["torque"], ref["displacement"].ravel(), [r]]))
            theta_f, tau_f, d_f, r_f = f[:n], f[n:2 * n], f[2 * n:4 * n].reshape(n, 2), float(f[-1])
            # input j's output (its chambers' mean normal displacement) per squared voltage of input k
            N = np.stack([np.bincount(self.group, col, minlength=m.n_inputs) for col in ref["d_normal"].T],
                         axis=1) / self.counts[:, None]
            dw = np.linalg.lstsq(N, self.z, rcond=1e-12)[0] if np.any(self.z) else np.zeros_like(self.z)
            theta_d, tau_d = theta_f + ref["d_theta"] @ dw, tau_f + ref["d_torque"] @ dw
            shifted = r_v = r_f
        else:
            r = float(spec.reference.at(t))
            r_f = self.filtered(min(max(r, fam.y_min), fam.y_max), y)  # the target: the reachable part of r
            shifted = r_f + xi - block.k_v * v_f
            r_v = min(max(shifted, fam.tip[0]), fam.tip[-1])
            theta_d, tau_d = fam.at(r_v)
        tau = tau_d - self.k_P * (theta - theta_d) + block.damping_torque(self.x)
        pr = m.params
        V = np.sqrt(2 * np.maximum(tau, 0.0) / m.kappa(theta, l_p))
        gamma = pr.alpha * np.cos(pr.beta * theta)
        if self.gain_lag > 0 and self.u_held is not None:
            # the source gain the plant showed over the last period (V = gamma u - R i_L), relative
            # to the model's, low-pass filtered: it corrects a wrong alpha
            u_prev = self.u_held[self.group]
            ok = u_prev > 0.05 * spec.u_max
            seen = np.where(ok, (V_meas + pr.R * i_L) / np.maximum(u_prev, 1e-300) / gamma, self.gain_ratio)
            self.gain_ratio = self.gain_ratio + (seen - self.gain_ratio) * (1 - np.exp(-h / self.gain_lag))
            gamma = gamma * self.gain_ratio
        per_chamber = (V + pr.R * i_L) / gamma
        u = np.bincount(self.group, per_chamber, minlength=m.n_inputs) / self.counts
        u = np.clip(u, spec.u_min, spec.u_max)
        self.u_held = u
        if self.r_m is None:
            self.r_m = y
        e = self.r_m - y
        self.r_m += (r_f - self.r_m) * (1 - np.exp(-h / self.lag)) if self.lag > 0 else r_f - self.r_m
        extra: dict[str, float] = {}
        if self.shape is not None:  # the tip integrator has no target: held; one per input instead
            d = np.zeros((n, 2)) if displacement is None else np.asarray(displacement, float).reshape(n, 2)
            if self.d_m is None:
                self.d_m = d.copy()
            e_pt = np.sum(ref["normal"] * (self.d_m - d), axis=1)  # along the strip's normal, m
            e_in = np.bincount(self.group, e_pt, minlength=m.n_inputs) / self.counts
            self.d_m = self.d_m + (d_f - self.d_m) * (1 - np.exp(-h / self.lag)) \
                if self.lag > 0 else d_f.copy()
            z_held = ((e_in > 0) & (u >= spec.u_max)) | ((e_in < 0) & (u <= spec.u_min))
            self.z_flow = np.where(z_held, 0.0, self.integrator.k_I * e_in)
            held, reachable = bool(np.any(z_held)), self.shape.reachable(t)
            extra = {f"z_{j + 1}": float(self.z[j]) for j in range(m.n_inputs)}
            extra["angle_error"] = float(np.sqrt(np.mean((th_ref - theta) ** 2)))
            extra["point_error"] = float(np.sqrt(np.mean(np.sum((ref["displacement"] - d) ** 2, axis=1))))
        else:
            held = (e > 0 and (np.all(u >= spec.u_max) or shifted >= fam.tip[-1])) or \
                   (e < 0 and (np.all(u <= spec.u_min) or shifted <= fam.tip[0]))
            reachable = fam.y_min - 1e-12 <= r <= fam.y_max + 1e-12
        self.flow = 0.0 if held or self.shape is not None else block.k_I * e
        rec = {"reference": r, "reference_filtered": r_f, "reference_shifted": r_v, "xi": xi,
               "tip_velocity_filtered": v_f, "H_c": block.energy(self.x) + self.integrator.energy(self.z),
               "E_c_supplied": self.supplied + self.z_supplied, "E_c_dissipated": self.dissipated,
               "reachable": float(reachable), "integrator_held": float(held), **extra}
        return u, rec


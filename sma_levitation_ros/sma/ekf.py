# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Extended Kalman filter of the SMA arm (Elahinia et al., Smart Mater. Struct. 2004).

State ``x = [theta, omega, sigma, T, xi]``; input the applied wire voltage V;
measurement theta only. The martensite fraction xi *is* a filter state (with process
noise): in the flat parts of the hysteresis (a minor loop retracing) the kinetics do
not tie xi to (sigma, T), and a filter holding xi = f(sigma, T) then has no way to
explain motion caused by a transformation it did not predict; with xi in the state,
the measured motion corrects it. The kinetics' rate (the active branch's partials,
from the filter's own :class:`PhaseMemory`) drive xi between measurements.

Prediction integrates :meth:`SmaModel.derivatives_xi` with RK4; the transition matrix
is ``I + A dt + (A dt)^2 / 2`` from the analytic Jacobian ``A``; the update is in
Joseph form. Non-finite inputs are refused and counted; the filter never returns NaN.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .model import PhaseMemory, SmaModel
from .params import EkfParams, SmaModelParams

__all__ = ['SmaEkf', 'EkfHealth', 'rk4_step_xi']

N = 5
#: re-acquisition assumes the angle offset built up over about this time (s)
REACQUIRE_TIME_S = 0.05


def rk4_step_xi(model: SmaModel, x: tuple[float, ...], voltage: float, mem: PhaseMemory,
                h: float) -> tuple[float, float, float, float, float]:
    """RK4 step of the 5-state estimator model, then stop, slack and [0, 1] limits."""
    f = model.derivatives_xi
    th, om, sg, tp, xi = x
    k1 = f(th, om, sg, tp, xi, voltage, mem)
    h2 = 0.5 * h
    k2 = f(th + h2 * k1[0], om + h2 * k1[1], sg + h2 * k1[2], tp + h2 * k1[3],
           xi + h2 * k1[4], voltage, mem)
    k3 = f(th + h2 * k2[0], om + h2 * k2[1], sg + h2 * k2[2], tp + h2 * k2[3],
           xi + h2 * k2[4], voltage, mem)
    k4 = f(th + h * k3[0], om + h * k3[1], sg + h * k3[2], tp + h * k3[3],
           xi + h * k3[4], voltage, mem)
    h6 = h / 6.0
    th += h6 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0])
    om += h6 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1])
    sg += h6 * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2])
    tp += h6 * (k1[3] + 2.0 * k2[3] + 2.0 * k3[3] + k4[3])
    xi += h6 * (k1[4] + 2.0 * k2[4] + 2.0 * k3[4] + k4[4])
    if th <= 0.0:
        th = 0.0
        om = max(om, 0.0)
    sg = max(sg, 0.0)
    xi = min(max(xi, 0.0), 1.0)
    d = f(th, om, sg, tp, xi, voltage, mem)
    # The branch memory follows the kinetics' curve at (sigma, T), not the state xi: it
    # decides where the model transforms, the state absorbs what the model misses
    # (measured: building it from the state freezes the rate and biases steady states
    # by -0.4 deg).
    model.update_memory(mem, sg, tp, d[2], d[3])
    return th, om, sg, tp, xi


@dataclass
class EkfHealth:
    """Counters for diagnostics."""

    updates: int = 0
    gated: int = 0
    reacquired: int = 0
    rejected_inputs: int = 0
    resets: int = 0


class SmaEkf:
    """EKF on [theta, omega, sigma, T, xi] with angle measurements."""

    def __init__(self, model_params: SmaModelParams, params: EkfParams,
                 substeps: int = 1) -> None:
        """Filter with its own copy of the model (which may differ from the plant's)."""
        self.model = SmaModel(model_params)
        self.params = params
        self.substeps = substeps
        self.health = EkfHealth()
        self.reset()

    def reset(self) -> None:
        """Start at rest on the stop, ambient temperature, sigma_s(0)."""
        m, p = self.model, self.params
        self.x = np.array([0.0, 0.0, m.static_stress(0.0), m.t_amb, 1.0])
        self.P = np.diag([p.angle_noise_std ** 2, 1e-4, p.initial_std_stress ** 2,
                          p.initial_std_temperature ** 2, p.initial_std_fraction ** 2])
        self.mem = PhaseMemory(heating=False, xi_m=1.0, xi_a=0.0)
        self._q = np.array([p.q_angle, p.q_velocity, p.q_stress, p.q_temperature, 0.0])
        self._r = p.angle_noise_std ** 2
        self.last_innovation = 0.0
        self.last_nis = 0.0
        self._gated_run = 0

    @property
    def xi(self) -> float:
        """Estimated martensite fraction."""
        return float(self.x[4])

    def _process_noise(self, xi: float) -> np.ndarray:
        """Q density: independent terms plus an unmodelled transformation rate w.

        w drives xi' += w and, at fixed strain, sigma' += Omega w (eq. 3), so a
        transformation the kinetics did not predict shows in the stress, which the arm
        motion observes.
        """
        m = self.model
        omega = -m.eps_l * (m.d_a + xi * (m.d_m - m.d_a))
        g = np.array([0.0, 0.0, omega, 0.0, 1.0])
        return np.diag(self._q) + self.params.q_fraction * np.outer(g, g)

    def predict(self, voltage: float, dt: float) -> bool:
        """Propagate over dt (s) with the applied voltage (V); False if refused."""
        if not (math.isfinite(voltage) and math.isfinite(dt)) or dt <= 0.0:
            self.health.rejected_inputs += 1
            return False
        m = self.model
        x0 = tuple(float(v) for v in self.x)
        a = np.array(m.jacobian_xi(*x0, voltage, self.mem))
        mem_before = self.mem.copy()
        x = x0
        h = dt / self.substeps
        for _ in range(self.substeps):
            x = rk4_step_xi(m, x, voltage, self.mem, h)
        ad = a * dt
        f = np.eye(N) + ad + 0.5 * (ad @ ad)
        p = f @ self.P @ f.T + self._process_noise(x0[4]) * dt
        if not (all(math.isfinite(v) for v in x) and np.isfinite(p).all()):
            self.mem = mem_before
            self.P = self.P + self._process_noise(float(self.x[4])) * dt
            self.health.resets += 1
            return False
        self.x = np.array(x)
        self.P = 0.5 * (p + p.T)
        return True

    def update(self, theta_measured: float) -> bool:
        """Fuse one angle measurement (rad); False if refused or gated."""
        if not math.isfinite(theta_measured):
            self.health.rejected_inputs += 1
            return False
        s = self.P[0, 0] + self._r
        nu = theta_measured - self.x[0]
        self.last_innovation = float(nu)
        self.last_nis = float(nu * nu / s)
        prior = self.P
        reacquire = False
        if self.last_nis > self.params.gate_sigma ** 2:
            self.health.gated += 1
            self._gated_run += 1
            if self._gated_run <= self.params.gate_max_consecutive:
                return False
            # Persistent: the filter, not the sensor, is off. Re-acquire: widen the
            # angle and velocity uncertainty by the innovation, then fuse.
            prior = self.P.copy()
            prior[0, 0] += nu * nu
            prior[1, 1] += (nu / REACQUIRE_TIME_S) ** 2
            s = prior[0, 0] + self._r
            reacquire = True
        k = prior[:, 0] / s
        x = self.x + k * nu
        ikh = np.eye(N)
        ikh[:, 0] -= k
        p = ikh @ prior @ ikh.T + self._r * np.outer(k, k)
        if not (np.isfinite(x).all() and np.isfinite(p).all()):
            self.health.resets += 1
            return False
        self._gated_run = 0
        self.health.reacquired += reacquire
        if x[0] < 0.0:            # the stop: the arm is never below theta = 0
            x[0] = 0.0
        if x[2] < 0.0:
            x[2] = 0.0
        x[4] = min(max(x[4], 0.0), 1.0)
        self.x = x
        self.P = 0.5 * (p + p.T)
        self.health.updates += 1
        return True

    def step(self, voltage: float, dt: float, theta_measured: float) -> np.ndarray:
        """Predict with the voltage applied over the last dt, then fuse the measurement."""
        self.predict(voltage, dt)
        self.update(theta_measured)
        return self.x

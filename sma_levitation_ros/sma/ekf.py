# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Extended Kalman filter of the SMA arm (Elahinia et al., Smart Mater. Struct. 2004).

State ``x = [theta, omega, sigma, T]``; input the applied wire voltage V; measurement
theta only. The martensite fraction xi is *not* a filter state: the filter evaluates
it from (sigma_hat, T_hat) on the branch held in its own :class:`PhaseMemory`, exactly
as the plant does, so the estimate carries a consistent hysteresis history.

Prediction integrates the shared :class:`SmaModel` with RK4; the transition matrix is
``I + A dt + (A dt)^2 / 2`` from the analytic Jacobian ``A``; the update is in Joseph
form. Non-finite inputs are refused and counted; the filter never returns NaN.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .model import PhaseMemory, SmaModel
from .params import EkfParams, SmaModelParams
from .plant import rk4_step

__all__ = ['SmaEkf', 'EkfHealth']


@dataclass
class EkfHealth:
    """Counters for diagnostics."""

    updates: int = 0
    gated: int = 0
    rejected_inputs: int = 0
    resets: int = 0


class SmaEkf:
    """EKF on [theta, omega, sigma, T] with angle measurements."""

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
        self.x = np.array([0.0, 0.0, m.static_stress(0.0), m.t_amb])
        self.P = np.diag([p.angle_noise_std ** 2, 1e-4, p.initial_std_stress ** 2,
                          p.initial_std_temperature ** 2])
        self.mem = PhaseMemory(heating=False, xi_m=1.0, xi_a=0.0)
        self._q = np.array([p.q_angle, p.q_velocity, p.q_stress, p.q_temperature])
        self._r = p.angle_noise_std ** 2
        self.last_innovation = 0.0
        self.last_nis = 0.0

    @property
    def xi(self) -> float:
        """Martensite fraction implied by the estimate."""
        return self.model.xi(float(self.x[2]), float(self.x[3]), self.mem)[0]

    def predict(self, voltage: float, dt: float) -> bool:
        """Propagate over dt (s) with the applied voltage (V); False if refused."""
        if not (math.isfinite(voltage) and math.isfinite(dt)) or dt <= 0.0:
            self.health.rejected_inputs += 1
            return False
        m = self.model
        x0 = (float(self.x[0]), float(self.x[1]), float(self.x[2]), float(self.x[3]))
        a = np.array(m.jacobian(*x0, voltage, self.mem))
        mem_before = self.mem.copy()
        x = x0
        h = dt / self.substeps
        for _ in range(self.substeps):
            x = rk4_step(m, x, voltage, self.mem, h)
        ad = a * dt
        f = np.eye(4) + ad + 0.5 * (ad @ ad)
        p = f @ self.P @ f.T + np.diag(self._q * dt)
        if not (all(math.isfinite(v) for v in x) and np.isfinite(p).all()):
            self.mem = mem_before
            self.P = self.P + np.diag(self._q * dt)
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
        if self.last_nis > self.params.gate_sigma ** 2:
            self.health.gated += 1
            return False
        k = self.P[:, 0] / s
        x = self.x + k * nu
        ikh = np.eye(4)
        ikh[:, 0] -= k
        p = ikh @ self.P @ ikh.T + self._r * np.outer(k, k)
        if not (np.isfinite(x).all() and np.isfinite(p).all()):
            self.health.resets += 1
            return False
        if x[0] < 0.0:            # the stop: the arm is never below theta = 0
            x[0] = 0.0
        if x[2] < 0.0:
            x[2] = 0.0
        self.x = x
        self.P = 0.5 * (p + p.T)
        self.health.updates += 1
        return True

    def step(self, voltage: float, dt: float, theta_measured: float) -> np.ndarray:
        """Predict with the voltage applied over the last dt, then fuse the measurement."""
        self.predict(voltage, dt)
        self.update(theta_measured)
        return self.x

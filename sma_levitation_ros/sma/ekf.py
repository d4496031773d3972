# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Extended Kalman filter of the SMA arm (Elahinia et al., Smart Mater. Struct. 2004).

State ``x = [theta, omega, sigma, T, xi, beta, delta]``; input the applied wire
voltage V; measurement theta only. beta and delta correct the model's heat balance: the
convective loss is scaled by 1 + beta and the ambient temperature offset by delta
(degC); both are slowly varying states, so a wire that cools faster or slower than the
model, or a room warmer or colder, is learned from the motion instead of biasing T and
sigma. The wire starts at the ambient temperature: the initial uncertainty of T and
delta is one (fully correlated), so the first transformation also corrects the ambient.
Until that first transformation is seen the filter predicts none (:meth:`SmaEkf._onset`).
The martensite fraction xi *is* a filter state (with process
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

from dataclasses import dataclass
import math

import numpy as np

from . import kernels
from .model import PhaseMemory, SmaModel
from .params import EkfParams, SmaModelParams

__all__ = ['SmaEkf', 'EkfHealth', 'rk4_step_xi']

#: states [theta, omega, sigma, T, xi, beta (loss scale error), delta (ambient offset)]
N_STATES = kernels.N_EKF
#: re-acquisition assumes the angle offset built up over about this time (s)
REACQUIRE_TIME_S = 0.05


def rk4_step_xi(model: SmaModel, x: tuple[float, ...], voltage: float, mem: PhaseMemory,
                h: float, beta: float = 0.0,
                delta: float = 0.0) -> tuple[float, float, float, float, float]:
    """
    RK4 step of the 5-state estimator model, then stop, slack and [0, 1] limits.

    The branch memory follows the kinetics' curve at (sigma, T), not the state xi.
    """
    return kernels.rk4_step_xi(model.c, mem.array, *x, voltage, h, beta, delta)


@dataclass
class EkfHealth:
    """Counters for diagnostics."""

    updates: int = 0
    gated: int = 0
    reacquired: int = 0
    rejected_inputs: int = 0
    resets: int = 0
    onset_corrections: int = 0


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
        self.x = np.array([0.0, 0.0, m.static_stress(0.0), m.t_amb, 1.0, 0.0, 0.0])
        amb = p.initial_std_ambient ** 2
        self.P = np.diag([p.angle_noise_std ** 2, 1e-4, p.initial_std_stress ** 2,
                          p.initial_std_temperature ** 2 + amb, p.initial_std_fraction ** 2,
                          p.initial_std_loss ** 2, amb])
        self.P[3, 6] = self.P[6, 3] = amb      # the wire starts at the ambient temperature
        self.mem = PhaseMemory(heating=False, xi_m=1.0, xi_a=0.0)
        self._q = np.array([p.q_angle, p.q_velocity, p.q_stress, p.q_temperature, 0.0,
                            p.q_loss, p.q_ambient])
        self._work = np.zeros((5, N_STATES, N_STATES))
        self._max_t_step = (p.max_temperature_step if p.max_temperature_step > 0.0
                            else math.inf)
        self._r = p.angle_noise_std ** 2
        self.last_innovation = 0.0
        self.last_nis = 0.0
        self._gated_run = 0
        # Until the first transformation is seen (onset correction on) the filter predicts
        # none: a transformation the model predicts but a colder wire does not make would
        # be explained by xi and the loss (wrongly) instead of by T. Past the model's band
        # start xi has the process noise onset_q_fraction, so it follows the first motion.
        self._onset_seen = self.params.onset_std <= 0.0
        self._c_no_onset = self.model.c.copy()
        self._c_no_onset[kernels.C_A_S] = math.inf

    @property
    def xi(self) -> float:
        """Estimated martensite fraction."""
        return float(self.x[4])

    def _process_noise(self, xi: float) -> np.ndarray:
        """
        Q density: independent terms plus an unmodelled transformation rate w.

        w drives xi' += w and, at fixed strain, sigma' += Omega w (eq. 3), so a
        transformation the kinetics did not predict shows in the stress, which the arm
        motion observes.
        """
        out = np.zeros((N_STATES, N_STATES))
        kernels.process_noise(self.model.c, self._q, self.params.q_fraction, xi, out)
        return out

    def predict(self, voltage: float, dt: float) -> bool:
        """Propagate over dt (s) with the applied voltage (V); False if refused."""
        if not (math.isfinite(voltage) and math.isfinite(dt)) or dt <= 0.0:
            self.health.rejected_inputs += 1
            return False
        c = self.model.c if self._onset_seen else self._c_no_onset
        qf = self.params.q_fraction
        if not self._onset_seen and self.x[3] >= self.heating_curve_temperature(1.0):
            qf = self.params.onset_q_fraction   # the band may start here: xi follows fast
        if kernels.ekf_predict(c, self.mem.array, self.x, self.P, self._q,
                               qf, float(voltage), float(dt), self.substeps,
                               self._work):
            return True
        self.health.resets += 1
        return False

    def update(self, theta_measured: float) -> bool:
        """
        Fuse one angle measurement (rad); False if refused or gated.

        A non-finite angle, or one beyond a full turn (not an angle of this arm), is
        refused.
        """
        if not (math.isfinite(theta_measured) and abs(theta_measured) <= 2.0 * math.pi):
            self.health.rejected_inputs += 1
            return False
        p00 = float(self.P[0, 0])
        s = p00 + self._r
        nu = float(theta_measured) - float(self.x[0])
        self.last_innovation = nu
        self.last_nis = nu * nu / s
        add_angle = add_velocity = 0.0
        reacquire = False
        if self.last_nis > self.params.gate_sigma ** 2:
            self.health.gated += 1
            self._gated_run += 1
            if self._gated_run <= self.params.gate_max_consecutive:
                return False
            # Persistent: the filter, not the sensor, is off. Re-acquire: widen the
            # angle and velocity uncertainty by the innovation, then fuse.
            add_angle = nu * nu
            add_velocity = (nu / REACQUIRE_TIME_S) ** 2
            reacquire = True
        if not kernels.ekf_fuse(self.x, self.P, self._r, nu, add_angle, add_velocity,
                                self._max_t_step):
            self.health.resets += 1
            return False
        self._gated_run = 0
        self.health.reacquired += reacquire
        self.health.updates += 1
        if self.params.onset_std > 0.0:
            self._onset()
        return True

    @property
    def on_virgin_curve(self) -> bool:
        """Return True while fully martensitic with no transformation since (first heating)."""
        m = self.mem.array
        return bool(m[kernels.M_HEATING] != 0.0 and m[kernels.M_XI_M] >= 1.0
                    and m[kernels.M_CAP] >= 1.0)

    def heating_curve_temperature(self, xi: float | None = None) -> float:
        """
        Temperature (degC) where the active heating curve gives xi at the estimated stress.

        :param xi: martensite fraction; the estimate's when None. At the curve's top (xi
            at or above its starting fraction) this is where the band starts,
            A_s + sigma / C_A.
        """
        x, c = self.x, self.model.c
        start = c[kernels.C_A_S] + float(x[2]) / c[kernels.C_C_A]
        xi_m = self.mem.array[kernels.M_XI_M]
        if xi_m <= 1e-9:            # nothing left to transform
            return start
        xi = float(x[4]) if xi is None else xi
        arg = min(max(2.0 * xi / xi_m - 1.0, -1.0), 1.0)
        return start + math.acos(arg) / c[kernels.C_AA]

    def _onset(self) -> None:
        """
        Place T on the heating curve at the first transformation from fully martensitic.

        Until then the filter predicts no transformation, so on the virgin heating curve
        (fully martensitic, no transformation since) the first motion is explained by xi
        alone, wherever T-hat is: below the band (the wire is hotter, or transforms
        earlier, than the model thought) or already inside it (a colder wire). T is
        measured as the curve's temperature for that xi, with variance onset_std^2; its
        correlation with the ambient offset (the wire started at ambient) corrects that
        too. Afterwards the model's kinetics predict, and a T-hat on or past the curve's
        start is no onset.
        """
        x = self.x
        if not self.on_virgin_curve or float(x[4]) > 1.0 - self.params.onset_fraction:
            return                  # no motion yet
        if self._onset_seen and x[3] >= self.heating_curve_temperature(1.0):
            return                  # the model transforms too
        self._onset_seen = True
        target = self.heating_curve_temperature()
        p = self.P
        r = self.params.onset_std ** 2
        k = p[:, 3] / (p[3, 3] + r)
        ikh = np.eye(N_STATES)
        ikh[:, 3] -= k
        self.x = x + k * (target - x[3])
        self.P = ikh @ p @ ikh.T + r * np.outer(k, k)
        self.P = 0.5 * (self.P + self.P.T)
        self.health.onset_corrections += 1

    def step(self, voltage: float, dt: float, theta_measured: float) -> np.ndarray:
        """Predict with the voltage applied over the last dt, then fuse the measurement."""
        self.predict(voltage, dt)
        self.update(theta_measured)
        return self.x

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
Until that first transformation is seen the filter predicts none
(:func:`.loop_kernels.ekf_onset`).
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

import math

import numpy as np

from . import kernels
from . import loop_kernels as LK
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


class EkfHealth:
    """Counters for diagnostics (views of the filter's status array, lifetime)."""

    __slots__ = ('array',)

    def __init__(self, array: np.ndarray) -> None:
        """Counters read from ``array`` (:mod:`.loop_kernels`, ``ES_*``)."""
        self.array = array

    def __repr__(self) -> str:
        """Field by field."""
        fields = ', '.join(f'{name}={getattr(self, name)}' for name in _HEALTH)
        return f'EkfHealth({fields})'


def _counter(index: int, doc: str) -> property:
    def get(self: EkfHealth) -> int:
        return int(self.array[index])
    return property(get, doc=doc)


_HEALTH = {'updates': (LK.ES_UPDATES, 'measurements fused'),
           'gated': (LK.ES_GATED, 'measurements gated out'),
           'reacquired': (LK.ES_REACQUIRED, 'fusions after a persistent gate (re-acquisition)'),
           'rejected_inputs': (LK.ES_REJECTED, 'non-finite or out-of-range inputs refused'),
           'resets': (LK.ES_RESETS, 'predictions or fusions refused for a non-finite result'),
           'onset_corrections': (LK.ES_ONSET_CORRECTIONS, 'onset corrections of T')}
for _name, (_index, _doc) in _HEALTH.items():
    setattr(EkfHealth, _name, _counter(_index, _doc))


class SmaEkf:
    """
    EKF on [theta, omega, sigma, T, xi] with angle measurements.

    The per-sample logic is compiled (:mod:`.loop_kernels`) on the arrays ``x``, ``P``,
    the memory, ``params_array`` (``EP_*``) and ``status`` (``ES_*``).
    """

    def __init__(self, model_params: SmaModelParams, params: EkfParams,
                 substeps: int = 1) -> None:
        """Filter with its own copy of the model (which may differ from the plant's)."""
        self.model = SmaModel(model_params)
        self.params = params
        self.substeps = int(substeps)
        self.status = np.zeros(LK.N_EKF_STATUS)
        self.health = EkfHealth(self.status)
        LK.warm_up()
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
        ep = np.zeros(LK.N_EKF_PARAMS)
        ep[LK.EP_GATE2] = p.gate_sigma ** 2
        ep[LK.EP_GATE_MAX] = p.gate_max_consecutive
        ep[LK.EP_ONSET_STD] = p.onset_std
        ep[LK.EP_ONSET_VAR] = p.onset_std ** 2
        ep[LK.EP_ONSET_FRACTION] = p.onset_fraction
        ep[LK.EP_Q_FRACTION] = p.q_fraction
        ep[LK.EP_ONSET_Q_FRACTION] = p.onset_q_fraction
        ep[LK.EP_R] = p.angle_noise_std ** 2
        ep[LK.EP_MAX_T_STEP] = (p.max_temperature_step if p.max_temperature_step > 0.0
                                else math.inf)
        ep[LK.EP_REACQUIRE_TIME] = REACQUIRE_TIME_S
        ep[LK.EP_TWO] = 2.0
        self.params_array = ep
        st = self.status
        st[LK.ES_INNOVATION] = st[LK.ES_NIS] = st[LK.ES_GATED_RUN] = 0.0
        # Until the first transformation is seen (onset correction on) the filter predicts
        # none: a transformation the model predicts but a colder wire does not make would
        # be explained by xi and the loss (wrongly) instead of by T. Past the model's band
        # start xi has the process noise onset_q_fraction, so it follows the first motion.
        st[LK.ES_ONSET_SEEN] = 1.0 if p.onset_std <= 0.0 else 0.0
        self._c_no_onset = self.model.c.copy()
        self._c_no_onset[kernels.C_A_S] = math.inf

    @property
    def xi(self) -> float:
        """Estimated martensite fraction."""
        return float(self.x[4])

    @property
    def last_innovation(self) -> float:
        """Return the angle innovation (rad) of the last measurement that reached the gate."""
        return float(self.status[LK.ES_INNOVATION])

    @property
    def last_nis(self) -> float:
        """Return its normalised square (NIS)."""
        return float(self.status[LK.ES_NIS])

    def loop_arrays(self) -> tuple:
        """
        Return the arrays :func:`.loop_kernels.closed_loop` runs this filter on, in its order.

        (model constants, the constants without the onset, memory, x, P, Q density,
        parameters, status, scratch, substeps); the loop updates them in place.
        """
        return (self.model.c, self._c_no_onset, self.mem.array, self.x, self.P, self._q,
                self.params_array, self.status, self._work, self.substeps)

    def predict(self, voltage: float, dt: float) -> bool:
        """Propagate over dt (s) with the applied voltage (V); False if refused."""
        return LK.ekf_predict_step(self.model.c, self._c_no_onset, self.mem.array, self.x,
                                   self.P, self._q, self.params_array, self.status,
                                   float(voltage), float(dt), self.substeps, self._work)

    def update(self, theta_measured: float) -> bool:
        """
        Fuse one angle measurement (rad); False if refused or gated.

        A non-finite angle, or one beyond a full turn (not an angle of this arm), is
        refused. After gate_max_consecutive gated ones in a row the filter, not the
        sensor, is off: it re-acquires (widens the angle and velocity uncertainty by the
        innovation, then fuses). Then the onset correction
        (:func:`.loop_kernels.ekf_onset`).
        """
        return LK.ekf_update_step(self.model.c, self.mem.array, self.x, self.P,
                                  self.params_array, self.status, float(theta_measured),
                                  self._work)

    @property
    def on_virgin_curve(self) -> bool:
        """Return True while fully martensitic with no transformation since (first heating)."""
        return bool(LK.on_virgin_curve(self.mem.array))

    def heating_curve_temperature(self, xi: float | None = None) -> float:
        """
        Temperature (degC) where the active heating curve gives xi at the estimated stress.

        :param xi: martensite fraction; the estimate's when None. At the curve's top (xi
            at or above its starting fraction) this is where the band starts,
            A_s + sigma / C_A.
        """
        return LK.heating_curve_temperature(self.model.c, self.mem.array, float(self.x[2]),
                                            float(self.x[4]) if xi is None else float(xi))

    def step(self, voltage: float, dt: float, theta_measured: float) -> np.ndarray:
        """Predict with the voltage applied over the last dt, then fuse the measurement."""
        self.predict(voltage, dt)
        self.update(theta_measured)
        return self.x

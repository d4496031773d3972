# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Plate controllers: the modal discrete LQR and the 1-DOF baseline.

Both are a discrete LQR gain (``lqrd`` of the continuous cost, zero-order hold over
Ts) on a steady-state Kalman observer (current-estimator form) that reads the measured
gaps and dynamic coil currents and estimates the velocities:

    x_k|k   = x_k|k-1 + L (y_k - C x_k|k-1)
    v_k     = clamp(-K x_k|k)                  (total voltage within +-max_voltage)
    x_k+1|k = Phi x_k|k + Gamma v_k

- modal LQR: the 15-state modal model (all units together, elasticity included);
- 1-DOF: five independent 3-state models ``m_n z'' = c^2 (k_z z - k_i i)``, one per unit,
  ``m_n`` its static share of the weight, designed with the same weights on its own gap,
  velocity and current; the plate's elasticity and the coupling are ignored.
"""

from __future__ import annotations

import numpy as np

from scipy.linalg import solve_discrete_are

from . import kernels
from .lqrd import c2d_zoh, lqrd
from .model import N_UNITS, PlateModel
from .params import ObserverParams, PlateModalLqrConfig, PlateOneDofConfig

__all__ = ['DiscreteLqg', 'kalman_gain', 'modal_lqr', 'one_dof', 'lumped_unit_model',
           'unit_masses']


class DiscreteLqg:
    """
    Discrete observer-based state feedback with voltage limits.

    :param phi: discrete model, (n, n).
    :param gamma: discrete model, (n, 5).
    :param c: measurement matrix (10, n) for y = [z_1..5 (m), i_1..5 (A)].
    :param gain: K, (5, n).
    :param observer_gain: L, (n, 10).
    :param v_min: lower limit of the dynamic voltage per unit (V), shape (5,).
    :param v_max: upper limit of the dynamic voltage per unit (V), shape (5,).
    :param sample_period: Ts (s) the design assumes.
    :param name: 'modal-lqr' or 'one-dof'.

    The matrix attributes are views of the packed array ``lc`` that the compiled step
    (:func:`.kernels.lqg_update`) reads: change them in place, not by assignment.
    """

    def __init__(self, phi: np.ndarray, gamma: np.ndarray, c: np.ndarray,
                 gain: np.ndarray, observer_gain: np.ndarray, v_min: np.ndarray,
                 v_max: np.ndarray, sample_period: float, name: str) -> None:
        """Store the matrices and preallocate the per-sample work arrays."""
        n = phi.shape[0]
        a_corr = np.eye(n) - observer_gain @ c      # x|k = A_corr x|k-1 + L y
        #: the matrices in the kernel's order (:func:`.kernels.lqg_constants`)
        self.lc = kernels.lqg_constants(a_corr, observer_gain, gain, phi, gamma,
                                        np.asarray(v_min, float), np.asarray(v_max, float))
        # the attributes are views of ``lc``: what the kernel reads
        views = []
        pos = 0
        for shape in (a_corr.shape, observer_gain.shape, gain.shape, phi.shape,
                      gamma.shape, (gain.shape[0],), (gain.shape[0],)):
            size = int(np.prod(shape))
            views.append(self.lc[pos:pos + size].reshape(shape))
            pos += size
        (self._a_corr, self.observer_gain, self.gain, self.phi, self.gamma, self.v_min,
         self.v_max) = views
        self.c = c
        self.sample_period = float(sample_period)
        self.name = name
        self.x_pred = np.zeros(n)
        self.x_est = np.zeros(n)
        self.v = np.zeros(gain.shape[0])
        self.saturated = False
        kernels.warm_up()

    def reset(self) -> None:
        """Estimate back to the equilibrium, output to zero."""
        self.x_pred[:] = 0.0
        self.x_est[:] = 0.0
        self.v[:] = 0.0
        self.saturated = False

    def update(self, y: np.ndarray) -> np.ndarray:
        """
        Dynamic voltages (V, (5,)) for the measurement y (10,) of this sample.

        The returned array is reused by the next call; copy it to keep it.
        """
        self.saturated = bool(kernels.lqg_update(self.lc, self.x_pred, self.x_est,
                                                 np.ascontiguousarray(y, dtype=float), self.v))
        return self.v

    def state_space(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Return the unsaturated controller: x+ = Ac x + Bc y, v = Cc x + Dc y (x = x_pred)."""
        k, lg = self.gain, self.observer_gain
        cc = -k @ self._a_corr
        dc = -k @ lg
        ac = self.phi @ self._a_corr + self.gamma @ cc
        bc = self.phi @ lg + self.gamma @ dc
        return ac, bc, cc, dc


def kalman_gain(phi: np.ndarray, c: np.ndarray, process_cov: np.ndarray,
                meas_cov: np.ndarray) -> np.ndarray:
    """
    Steady-state Kalman gain of the current estimator, shape (n, p).

    ``P`` solves the filter Riccati equation (prior covariance); ``L = P C'(C P C' + V)^-1``.
    States and measurements are scaled to unit noise first (metres, amperes and metres
    per second differ by orders of magnitude; unscaled the Riccati solver fails).
    """
    sy = np.sqrt(np.diag(meas_cov))
    sx = np.sqrt(np.diag(process_cov))
    sx = np.where(sx > 0.0, sx, max(float(sx.max()), 1.0) * 1e-6)
    phis = phi * (sx[None, :] / sx[:, None])
    cs = c * (sx[None, :] / sy[:, None])
    qs = process_cov / np.outer(sx, sx)
    vs = meas_cov / np.outer(sy, sy)
    p = solve_discrete_are(phis.T, cs.T, qs, vs)
    gain_s = np.linalg.solve(cs @ p @ cs.T + vs, cs @ p).T
    return gain_s * (sx[:, None] / sy[None, :])


def _noise_covariances(phi_w: np.ndarray, obs: ObserverParams
                       ) -> tuple[np.ndarray, np.ndarray]:
    """Process (from inputs [forces, voltages] through phi_w) and measurement covs."""
    s = np.concatenate([np.full(N_UNITS, obs.force_std ** 2),
                        np.full(N_UNITS, obs.voltage_std ** 2)])
    q = (phi_w * s) @ phi_w.T
    q = 0.5 * (q + q.T)
    v = np.diag(np.concatenate([np.full(N_UNITS, obs.gap_std ** 2),
                                np.full(N_UNITS, obs.current_std ** 2)]))
    return q, v


def _voltage_limits(model: PlateModel, max_voltage: float) -> tuple[np.ndarray, np.ndarray]:
    bias = model.op.bias_voltage
    return -max_voltage - bias, max_voltage - bias


def _weights(cfg: PlateModalLqrConfig) -> tuple[np.ndarray, np.ndarray]:
    w = cfg.lqr
    q = np.diag(np.repeat([w.q, w.q_s, w.q_i], N_UNITS))
    return q, np.eye(N_UNITS) * w.r


def modal_lqr(cfg: PlateModalLqrConfig, model: PlateModel | None = None) -> DiscreteLqg:
    """Build the 15-state modal LQR from the controller's own model copy (``cfg``)."""
    model = model if model is not None else PlateModel(cfg.plate, cfg.units, cfg.magnet)
    lin = model.linear()
    ts = 1.0 / cfg.sample_rate
    q, r = _weights(cfg)
    gain, _, _ = lqrd(lin.a, lin.b, q, r, ts)
    # process noise: forces at the units and coil voltages, held over the sample
    phi, phi_w = c2d_zoh(lin.a, np.hstack([lin.e_units, lin.b]), ts)
    gamma = phi_w[:, N_UNITS:]
    qw, vw = _noise_covariances(phi_w, cfg.observer)
    obs = kalman_gain(phi, lin.c_measured, qw, vw)
    v_min, v_max = _voltage_limits(model, cfg.max_voltage)
    return DiscreteLqg(phi, gamma, lin.c_measured, gain, obs, v_min, v_max, ts,
                       'modal-lqr')


def lumped_unit_model(model: PlateModel, unit: int) -> tuple[np.ndarray, np.ndarray,
                                                             np.ndarray, float]:
    """
    One unit as a point mass carrying its static share of the weight.

    States (z, dz, i) of unit ``unit`` (0-based): ``m z'' = c^2 (k_z z - k_i i) + c f``,
    ``L_eff di/dt = v - R i + k_i dz``, ``m = c F0 / g``.

    :return: (A (3, 3), B (3, 1), E (3, 1) for a downward force f (N), mass m (kg)).
    """
    op = model.op
    c = float(op.cos_tilt[unit])
    mass = c * float(op.force[unit]) / model.plate.gravity
    ki, kz, le = float(op.k_i[unit]), float(op.k_z[unit]), op.effective_inductance
    a = np.array([[0.0, 1.0, 0.0],
                  [c * c * kz / mass, 0.0, -c * c * ki / mass],
                  [0.0, ki / le, -model.magnet.resistance / le]])
    b = np.array([[0.0], [0.0], [1.0 / le]])
    e = np.array([[0.0], [c / mass], [0.0]])
    return a, b, e, mass


def unit_masses(model: PlateModel) -> tuple[np.ndarray, np.ndarray]:
    """
    Return the mass each 1-DOF loop is designed for and the mass its unit really drives.

    Design: the lumped mass of :func:`lumped_unit_model` (the unit's static share of the
    weight, ``cos theta_n F0_n / g``). Dynamic: the driving-point mass of the modal plate
    at the unit, ``1 / (Phi_c M^-1 Phi_c')_nn`` (the force along unit n's axis over the
    acceleration it gives its own gap, the other units' forces held).

    :return: (design masses (5,) kg, dynamic masses (5,) kg).
    """
    design = np.array([lumped_unit_model(model, n)[3] for n in range(N_UNITS)])
    phic = model.op.cos_tilt[:, None] * model.phi
    mobility = (phic / model.modes.mass[None, :]) @ phic.T
    return design, 1.0 / np.diag(mobility)


def one_dof(cfg: PlateOneDofConfig, model: PlateModel | None = None) -> DiscreteLqg:
    """
    Baseline: five independent 3-state LQR + observer loops, stacked.

    The stacked state is ``[z_1..5, dz_1..5, i_1..5]`` (block structure of 3x3 units).
    """
    model = model if model is not None else PlateModel(cfg.plate, cfg.units, cfg.magnet)
    ts = 1.0 / cfg.sample_rate
    w, obs = cfg.lqr, cfg.observer
    m = N_UNITS
    phi = np.zeros((3 * m, 3 * m))
    gamma = np.zeros((3 * m, m))
    gain = np.zeros((m, 3 * m))
    lg = np.zeros((3 * m, 2 * m))
    q = np.diag([w.q, w.q_s, w.q_i])
    r = np.array([[w.r]])
    for n in range(m):
        a, b, e, _ = lumped_unit_model(model, n)
        kn, _, _ = lqrd(a, b, q, r, ts)
        ph, pw = c2d_zoh(a, np.hstack([e, b]), ts)
        cn = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
        qw = (pw * np.array([obs.force_std ** 2, obs.voltage_std ** 2])) @ pw.T
        vw = np.diag([obs.gap_std ** 2, obs.current_std ** 2])
        ln = kalman_gain(ph, cn, 0.5 * (qw + qw.T), vw)
        idx = [n, m + n, 2 * m + n]
        phi[np.ix_(idx, idx)] = ph
        gamma[idx, n] = pw[:, 1]
        gain[n, idx] = kn[0]
        lg[np.ix_(idx, [n, m + n])] = ln
    c = np.zeros((2 * m, 3 * m))
    c[:m, :m] = np.eye(m)
    c[m:, 2 * m:] = np.eye(m)
    v_min, v_max = _voltage_limits(model, cfg.max_voltage)
    return DiscreteLqg(phi, gamma, c, gain, lg, v_min, v_max, ts, 'one-dof')

# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Sliding-mode outer loop (eq. 14): desired angle -> desired wire stress.

With e = theta - theta_d and s = de/dt + lambda e, the desired wire torque

    tau_d = tau_g + tau_s + c omega + I_e (theta_d'' - lambda de/dt) - K sat(s / Phi)

gives I_e s' = -K sat(s / Phi) when the wire delivers it (s s' < 0). The desired stress
is tau_d / (n r_p A), clamped to [0, max_stress]. The controller has its own model
(inertia, damping, torques), which may differ from the plant's (robustness studies).
"""

from __future__ import annotations

import math

from .params import ArmParams, SlidingModeParams, TransmissionParams

__all__ = ['SlidingModeController']


class SlidingModeController:
    """Desired wire stress from the angle set-point and the state estimate."""

    def __init__(self, arm: ArmParams, transmission: TransmissionParams,
                 params: SlidingModeParams) -> None:
        """Build the controller with its model of the arm and the transmission."""
        self.arm = arm
        self.k_sigma = transmission.torque_per_stress
        self.set_params(params)
        self.surface = 0.0
        self.saturated = False

    def set_params(self, params: SlidingModeParams) -> None:
        """Retune lambda, K, Phi (live)."""
        self.params = params

    def holding(self, theta: float, theta_d: float) -> bool:
        """Whether the arm (estimate, rad) holds its set-point: at most hold_error below it."""
        return theta - theta_d > -self.params.hold_error

    def stress_setpoint(self, theta: float, omega: float, theta_d: float,
                        omega_d: float, accel_d: float) -> float:
        """
        Desired wire stress (Pa) from estimate (rad, rad/s) and set-point.

        A non-finite input gives 0 Pa (the stress loop then lowers the voltage).

        :param theta: estimated angle.
        :param omega: estimated velocity.
        :param theta_d: set-point angle.
        :param omega_d: set-point velocity.
        :param accel_d: set-point acceleration.
        """
        a, p = self.arm, self.params
        # one test for all five (NaN or inf in any makes the sum non-finite)
        if not math.isfinite(theta + omega + theta_d + omega_d + accel_d):
            self.saturated = True
            return 0.0
        e = theta - theta_d
        if 0.0 < p.over_travel < e:         # far above: heating can only lift it further
            self.surface = omega - omega_d + p.surface_slope * e
            self.saturated = True
            return 0.0
        de = omega - omega_d
        s = de + p.surface_slope * e
        self.surface = s
        ratio = s / p.boundary_layer
        sat = ratio if -1.0 <= ratio <= 1.0 else math.copysign(1.0, ratio)
        tau = (a.gravity_torque * math.cos(theta) + a.spring_stiffness * theta
               + a.spring_preload + a.damping * omega
               + a.inertia * (accel_d - p.surface_slope * de) - p.gain * sat)
        sigma = tau / self.k_sigma
        if not math.isfinite(sigma):
            sigma = 0.0
        clamped = min(max(sigma, 0.0), p.max_stress)
        self.saturated = clamped != sigma
        return clamped

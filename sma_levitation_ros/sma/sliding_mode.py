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

import numpy as np

from . import loop_kernels as LK
from .params import ArmParams, SlidingModeParams, TransmissionParams

__all__ = ['SlidingModeController']


class SlidingModeController:
    """
    Desired wire stress from the angle set-point and the state estimate.

    The law is compiled (:func:`.loop_kernels.smc_stress_setpoint`) on ``array``
    (``SM_*``: the model, then the gains, refreshed by :meth:`set_params`) and
    ``status`` (surface, saturated).
    """

    def __init__(self, arm: ArmParams, transmission: TransmissionParams,
                 params: SlidingModeParams) -> None:
        """Build the controller with its model of the arm and the transmission."""
        self.arm = arm
        self.k_sigma = transmission.torque_per_stress
        self.array = np.zeros(LK.N_SMC)
        self.array[:LK.SM_OVER_TRAVEL] = (arm.gravity_torque, arm.spring_stiffness,
                                          arm.spring_preload, arm.damping, arm.inertia,
                                          self.k_sigma)
        self.status = np.zeros(LK.N_SMC_STATUS)
        self.set_params(params)
        LK.warm_up()

    @property
    def surface(self) -> float:
        """Return the sliding surface s = de/dt + lambda e of the last call (rad/s)."""
        return float(self.status[LK.SS_SURFACE])

    @property
    def saturated(self) -> bool:
        """Return True if the last stress set-point was clamped (or zeroed)."""
        return bool(self.status[LK.SS_SATURATED] != 0.0)

    def set_params(self, params: SlidingModeParams) -> None:
        """Retune lambda, K, Phi (live)."""
        self.params = params
        self.array[LK.SM_OVER_TRAVEL:] = (params.over_travel, params.surface_slope,
                                          params.boundary_layer, params.gain,
                                          params.max_stress, params.hold_error)

    def holding(self, theta: float, theta_d: float) -> bool:
        """Whether the arm (estimate, rad) holds its set-point: at most hold_error below it."""
        return bool(LK.smc_holding(self.array, float(theta), float(theta_d)))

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
        return LK.smc_stress_setpoint(self.array, self.status, float(theta), float(omega),
                                      float(theta_d), float(omega_d), float(accel_d))

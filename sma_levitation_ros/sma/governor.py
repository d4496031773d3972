# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Heating governor: the largest wire voltage the estimate and its covariance allow.

Heating at full power (about 300 degC/s) crosses a 10 degC transformation band in 30 ms,
before a measurement can show where it began, and the room, the wire batch and the stress
influence move that band by several degC. Two limits, the smaller applies:

- approach: once T-hat plus ``margin_std`` combined standard deviations (the estimate's
  variance of T plus ``kinetics_std`` before the first transformation, ``calibrated_std``
  after it) reaches the heating curve at the estimated xi, heat at most at ``rate`` in the
  estimator's heat balance;
- hold: while the arm holds its set-point (:meth:`.sliding_mode.SlidingModeController.holding`),
  bring T-hat back to ``hold_margin`` below that curve within ``hold_time``, so that
  holding never transforms the wire further.

sma_ekf computes both (``heating_limit``), sma_sliding_mode picks the one that applies
(``voltage_limit``), sma_stress_pid caps its output by it.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from . import kernels
from .ekf import SmaEkf
from .params import HeatingGovernorParams

__all__ = ['HeatingGovernor', 'HeatingLimits', 'voltage_limit']


class HeatingLimits(NamedTuple):
    """The governor's two voltage limits (V) for the next sample."""

    approach: float
    """applies always"""
    hold: float
    """applies too while the arm holds its set-point (:func:`voltage_limit`)"""


class HeatingGovernor:
    """Upper limits of the wire voltage from the estimator's state and covariance."""

    def __init__(self, params: HeatingGovernorParams, max_voltage: float) -> None:
        """
        Build the governor.

        :param params: rate, uncertainty, margins.
        :param max_voltage: the amplifier limit (V): the limit when nothing restricts it.
        """
        self.params = params
        self.max_voltage = max_voltage

    def limits(self, ekf: SmaEkf) -> HeatingLimits:
        """Compute the approach and hold caps of the next voltage, in V."""
        p = self.params
        x, c = ekf.x, ekf.model.c
        temp = float(x[3])
        kin = p.kinetics_std if ekf.on_virgin_curve else p.calibrated_std
        std = math.sqrt(max(float(ekf.P[3, 3]), 0.0) + kin ** 2)
        start = ekf.heating_curve_temperature()
        # the estimator's heat balance: T' = (V^2 / R - loss) / C_heat, so C_heat T'(0 V)
        # is minus the loss
        cooling = kernels.derivatives_xi(c, ekf.mem.array, *(float(v) for v in x[:5]), 0.0,
                                         float(x[5]), float(x[6]))[3]

        def voltage(rate: float) -> float:
            power = c[kernels.C_HEAT_CAPACITY] * (rate - cooling)
            return min(self.max_voltage,
                       math.sqrt(max(power, 0.0) * c[kernels.C_RESISTANCE]))

        approach = (voltage(p.rate) if temp + p.margin_std * std >= start
                    else self.max_voltage)
        hold = (voltage((start - p.hold_margin - temp) / p.hold_time) if p.hold_margin > 0.0
                else self.max_voltage)
        return HeatingLimits(approach, hold)


def voltage_limit(limits: HeatingLimits, holding: bool) -> float:
    """Return the limit (V) that applies: both while holding, else the approach one."""
    return min(limits.approach, limits.hold) if holding else limits.approach

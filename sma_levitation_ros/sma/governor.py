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

from typing import NamedTuple

import numpy as np

from . import loop_kernels as LK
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
    """
    Upper limits of the wire voltage from the estimator's state and covariance.

    The computation is compiled (:func:`.loop_kernels.governor_limits`) on ``array``
    (``GP_*``).
    """

    def __init__(self, params: HeatingGovernorParams, max_voltage: float) -> None:
        """
        Build the governor.

        :param params: rate, uncertainty, margins.
        :param max_voltage: the amplifier limit (V): the limit when nothing restricts it.
        """
        self.params = params
        self.max_voltage = float(max_voltage)
        a = np.zeros(LK.N_GOVERNOR)
        a[LK.GP_KINETICS_VAR] = params.kinetics_std ** 2
        a[LK.GP_CALIBRATED_VAR] = params.calibrated_std ** 2
        a[LK.GP_MARGIN_STD] = params.margin_std
        a[LK.GP_RATE] = params.rate
        a[LK.GP_HOLD_MARGIN] = params.hold_margin
        a[LK.GP_HOLD_TIME] = params.hold_time
        self.array = a
        LK.warm_up()

    def limits(self, ekf: SmaEkf) -> HeatingLimits:
        """Compute the approach and hold caps of the next voltage, in V."""
        return HeatingLimits(*LK.governor_limits(ekf.model.c, ekf.mem.array, ekf.x, ekf.P,
                                                 self.array, self.max_voltage))


def voltage_limit(limits: HeatingLimits, holding: bool) -> float:
    """Return the limit (V) that applies: both while holding, else the approach one."""
    return LK.voltage_limit(float(limits.approach), float(limits.hold), bool(holding))

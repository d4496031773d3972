# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Heating governor: how much voltage the wire may take before its first transformation.

Until the wire first transforms, the estimator does not know where its band begins:
the room may be warmer than the model, the transformation temperatures and the stress
influence differ from wire to wire. Heating at full power (about 300 degC/s) crosses a
10 degC band in 30 ms, before any measurement can show it. The governor therefore lets
the wire heat at full power only while even a band starting ``margin_std`` combined
standard deviations early (the estimate's temperature variance plus ``kinetics_std``)
is not reached, and then at most at ``rate`` in the estimator's heat balance, until the
first transformation (:attr:`~.ekf.SmaEkf.on_virgin_curve` false).
"""

from __future__ import annotations

import math

from . import kernels as K
from .ekf import SmaEkf
from .params import HeatingGovernorParams

__all__ = ['HeatingGovernor']


class HeatingGovernor:
    """Upper limit of the wire voltage from the estimator's state and covariance."""

    def __init__(self, params: HeatingGovernorParams, max_voltage: float) -> None:
        """
        :param params: rate, kinetics uncertainty and margin.
        :param max_voltage: the amplifier limit (V): the limit when nothing restricts it.
        """
        self.params = params
        self.max_voltage = max_voltage
        self.limiting = False

    def limit(self, ekf: SmaEkf, hold: bool = False) -> float:
        """Return the largest voltage (V) the wire may take over the next sample."""
        p = self.params
        self.limiting = False
        x, c, m = ekf.x, ekf.model.c, ekf.mem.array
        virgin = ekf.on_virgin_curve
        if not virgin and not p.every_approach and not (hold and p.hold_margin > 0.0):
            return self.max_voltage
        temp = float(x[3])
        kin = p.kinetics_std if virgin else p.calibrated_std
        std = math.sqrt(max(float(ekf.P[3, 3]), 0.0) + kin ** 2)
        start = c[K.C_A_S] + float(x[2]) / c[K.C_C_A]
        xi_m = m[K.M_XI_M]
        if xi_m > 1e-9:              # where the heating curve gives the estimated xi
            arg = min(max(2.0 * float(x[4]) / xi_m - 1.0, -1.0), 1.0)
            start += math.acos(arg) / c[K.C_AA]
        h = (1.0 + float(x[5])) * (c[K.C_H0] + c[K.C_H2] * temp * temp)
        loss = h * c[K.C_LATERAL_AREA] * (temp - c[K.C_T_AMB] - float(x[6]))
        out = self.max_voltage
        if hold and p.hold_margin > 0.0:      # stay below the heating curve
            rate = (start - p.hold_margin - temp) / p.hold_time
            power = loss + c[K.C_HEAT_CAPACITY] * rate
            out = min(out, math.sqrt(max(power, 0.0) * c[K.C_RESISTANCE]))
        if (virgin or p.every_approach) and temp + p.margin_std * std >= start:
            power = loss + c[K.C_HEAT_CAPACITY] * p.rate
            out = min(out, math.sqrt(max(power, 0.0) * c[K.C_RESISTANCE]))
        self.limiting = out < self.max_voltage
        return out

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

    def limit(self, ekf: SmaEkf) -> float:
        """Return the largest voltage (V) the wire may take over the next sample."""
        p = self.params
        self.limiting = False
        if not ekf.on_virgin_curve:
            return self.max_voltage
        x, c = ekf.x, ekf.model.c
        temp = float(x[3])
        std = math.sqrt(max(float(ekf.P[3, 3]), 0.0) + p.kinetics_std ** 2)
        start = c[K.C_A_S] + float(x[2]) / c[K.C_C_A]
        if temp + p.margin_std * std < start:
            return self.max_voltage
        h = (1.0 + float(x[5])) * (c[K.C_H0] + c[K.C_H2] * temp * temp)
        power = (h * c[K.C_LATERAL_AREA] * (temp - c[K.C_T_AMB] - float(x[6]))
                 + c[K.C_HEAT_CAPACITY] * p.rate)
        self.limiting = True
        return min(self.max_voltage, math.sqrt(max(power, 0.0) * c[K.C_RESISTANCE]))

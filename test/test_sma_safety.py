# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The simulated amplifier's hardware limits: voltage clamp and temperature cut-off."""

from __future__ import annotations

import math

from sma_levitation_ros.sma.params import SensorParams, SmaModelParams
from sma_levitation_ros.sma.plant import SmaArmPlant

DT = 1e-3


def test_full_voltage_forever_never_overheats_the_wire():
    sensor = SensorParams(angle_noise_std=0.0)
    plant = SmaArmPlant(SmaModelParams(), sensor)
    # heating rate at 20 V near the limit, times one sample: the largest overshoot
    m = plant.model
    t_lim = sensor.max_temperature
    rate = (20.0 ** 2 / m.resistance) / m.heat_capacity
    peak = 0.0
    applied_while_cut = []
    for _ in range(20000):
        plant.step(20.0, DT)
        if plant.cut_off:                          # the state the step was taken in
            applied_while_cut.append(plant.voltage)
        peak = max(peak, plant.x[3])
    assert plant.cutoffs >= 2                      # it cycles: cut, cool, re-enable
    assert peak <= t_lim + rate * DT + 1e-9
    assert applied_while_cut and max(applied_while_cut) == 0.0
    # the wire never sits below the hysteresis band for long while commanded 20 V
    assert plant.x[3] > t_lim - sensor.cutoff_hysteresis - 1.0


def test_commands_outside_the_amplifier_range_are_clamped():
    plant = SmaArmPlant(SmaModelParams(), SensorParams(angle_noise_std=0.0))
    for command, applied in ((-5.0, 0.0), (1e9, 20.0), (math.nan, 0.0), (math.inf, 0.0)):
        plant.step(command, DT)
        assert plant.voltage == applied

# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Simulated SMA arm: integrates :class:`SmaModel` and measures the angle with noise."""

from __future__ import annotations

import math
import random
from dataclasses import dataclass

from .model import PhaseMemory, SmaModel
from .params import SensorParams, SmaModelParams

__all__ = ['ArmState', 'SmaArmPlant', 'rk4_step']


@dataclass
class ArmState:
    """True state of the arm and wire (SI, degC)."""

    theta: float
    omega: float
    sigma: float
    temperature: float
    xi: float


def rk4_step(model: SmaModel, x: tuple[float, float, float, float], voltage: float,
             mem: PhaseMemory, h: float) -> tuple[float, float, float, float]:
    """One classical Runge-Kutta step of length h (s); then the stop and slack limits.

    The hysteresis memory is updated after the step from the end-point rates, so the
    branch is constant within a step (xi continuous across the switch).
    """
    f = model.derivatives
    th, om, sg, tp = x
    k1 = f(th, om, sg, tp, voltage, mem)
    h2 = 0.5 * h
    k2 = f(th + h2 * k1[0], om + h2 * k1[1], sg + h2 * k1[2], tp + h2 * k1[3], voltage, mem)
    k3 = f(th + h2 * k2[0], om + h2 * k2[1], sg + h2 * k2[2], tp + h2 * k2[3], voltage, mem)
    k4 = f(th + h * k3[0], om + h * k3[1], sg + h * k3[2], tp + h * k3[3], voltage, mem)
    h6 = h / 6.0
    th += h6 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0])
    om += h6 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1])
    sg += h6 * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2])
    tp += h6 * (k1[3] + 2.0 * k2[3] + 2.0 * k3[3] + k4[3])
    if th <= 0.0:          # inelastic stop
        th = 0.0
        om = max(om, 0.0)
    if sg < 0.0:           # slack wire
        sg = 0.0
    d = f(th, om, sg, tp, voltage, mem)
    model.update_memory(mem, sg, tp, d[2], d[3])
    return th, om, sg, tp


class SmaArmPlant:
    """The arm, its wire and its angle sensor, advanced one sample at a time.

    Starts at rest on the stop, at ambient temperature, fully martensitic, the wire
    just carrying the arm (sigma = sigma_s(0)).
    """

    def __init__(self, model_params: SmaModelParams, sensor: SensorParams) -> None:
        """Build the plant from the true model and the sensor/amplifier parameters."""
        self.model = SmaModel(model_params)
        self.sensor = sensor
        self._rng = random.Random(sensor.seed)
        self.reset()

    def reset(self) -> None:
        """Back to rest on the stop, cold, fully martensitic."""
        m = self.model
        self.mem = PhaseMemory(heating=False, xi_m=1.0, xi_a=0.0)
        self.x = (0.0, 0.0, m.static_stress(0.0), m.t_amb)
        self.time = 0.0
        self.voltage = 0.0
        self.cut_off = False
        self.cutoffs = 0

    @property
    def state(self) -> ArmState:
        """Current true state, with xi."""
        th, om, sg, tp = self.x
        return ArmState(th, om, sg, tp, self.model.xi(sg, tp, self.mem)[0])

    def clamp_voltage(self, voltage: float) -> float:
        """Amplifier: [0, max_voltage]; a non-finite command gives 0 V."""
        if not math.isfinite(voltage):
            return 0.0
        return min(max(voltage, 0.0), self.sensor.max_voltage)

    def step(self, voltage: float, dt: float) -> None:
        """Hold ``voltage`` (V, clamped; 0 V while cut off by temperature) for ``dt`` s."""
        temp = self.x[3]
        limit = self.sensor.max_temperature
        if not self.cut_off and temp > limit:
            self.cut_off = True
            self.cutoffs += 1
        elif self.cut_off and temp < limit - self.sensor.cutoff_hysteresis:
            self.cut_off = False
        v = 0.0 if self.cut_off else self.clamp_voltage(voltage)
        self.voltage = v
        n = self.sensor.substeps
        h = dt / n
        x = self.x
        for _ in range(n):
            x = rk4_step(self.model, x, v, self.mem, h)
        self.x = x
        self.time += dt

    def measure(self) -> float:
        """Angle measurement (rad) with Gaussian noise."""
        std = self.sensor.angle_noise_std
        return self.x[0] + (self._rng.gauss(0.0, std) if std > 0.0 else 0.0)

# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Simulated SMA arm: integrates :class:`SmaModel` and measures the angle with noise."""

from __future__ import annotations

from dataclasses import dataclass
import math
import random

from . import kernels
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
    """
    One classical Runge-Kutta step of length h (s); then the stop and slack limits.

    The hysteresis memory is updated after the step from the end-point rates, so the
    branch is constant within a step (xi continuous across the switch).
    """
    return kernels.rk4_step(model.c, mem.array, *x, voltage, h)


class SmaArmPlant:
    """
    The arm, its wire and its angle sensor, advanced one sample at a time.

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
        self._xi: tuple[tuple[float, ...] | None, float] = (None, 1.0)
        self.time = 0.0
        self.voltage = 0.0
        self.cut_off = False
        self.cutoffs = 0

    @property
    def state(self) -> ArmState:
        """Return the current true state, with xi."""
        return ArmState(*self.x, self.xi)

    @property
    def xi(self) -> float:
        """Martensite fraction of the current state (kept from the step that made it)."""
        x, xi = self._xi
        if x is not self.x:
            sg, tp = self.x[2], self.x[3]
            xi = self.model.xi(sg, tp, self.mem)[0]
            self._xi = (self.x, xi)
        return xi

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
        th, om, sg, tp, xi = kernels.plant_steps(self.model.c, self.mem.array, *self.x, float(v),
                                                 dt / n, n)
        self.x = (th, om, sg, tp)
        self._xi = (self.x, xi)
        self.time += dt

    def measure(self) -> float:
        """Angle measurement (rad) with Gaussian noise."""
        std = self.sensor.angle_noise_std
        return self.x[0] + (self._rng.gauss(0.0, std) if std > 0.0 else 0.0)

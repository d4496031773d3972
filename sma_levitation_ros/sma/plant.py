# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Simulated SMA arm: integrates :class:`SmaModel` and measures the angle with noise."""

from __future__ import annotations

from dataclasses import dataclass
import math
import random

import numpy as np

from . import kernels
from . import loop_kernels as LK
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
    just carrying the arm (sigma = sigma_s(0)). The amplifier and the sensor are
    compiled (:mod:`.loop_kernels`) on ``sensor_array`` (``SP_*``), ``status``
    (``PS_*``) and ``ring`` (the commands on their way, transport delay).
    """

    def __init__(self, model_params: SmaModelParams, sensor: SensorParams) -> None:
        """Build the plant from the true model and the sensor/amplifier parameters."""
        self.model = SmaModel(model_params)
        self.sensor = sensor
        self._rng = random.Random(sensor.seed)
        sp = np.zeros(LK.N_SENSOR)
        sp[LK.SP_NOISE_STD] = sensor.angle_noise_std
        sp[LK.SP_MAX_VOLTAGE] = sensor.max_voltage
        sp[LK.SP_SUBSTEPS] = sensor.substeps
        sp[LK.SP_MAX_TEMPERATURE] = sensor.max_temperature
        sp[LK.SP_HYSTERESIS] = sensor.cutoff_hysteresis
        sp[LK.SP_COUNTS] = sensor.encoder_counts_per_turn
        sp[LK.SP_DAC] = sensor.dac_resolution
        sp[LK.SP_DELAY] = sensor.transport_delay
        self.sensor_array = sp
        LK.warm_up()
        self.reset()

    def reset(self) -> None:
        """Back to rest on the stop, cold, fully martensitic."""
        m = self.model
        self.mem = PhaseMemory(heating=False, xi_m=1.0, xi_a=0.0)
        self.x = (0.0, 0.0, m.static_stress(0.0), m.t_amb)
        self._xi: tuple[tuple[float, ...] | None, float] = (None, 1.0)
        self.time = 0.0
        self.status = np.zeros(LK.N_PLANT_STATUS)
        #: commands on their way to the amplifier (transport delay), a ring from the slot
        #: status[PS_SLOT] on
        self.ring = np.zeros(self.sensor.transport_delay)

    @property
    def voltage(self) -> float:
        """Return the wire voltage applied over the last step, in V."""
        return float(self.status[LK.PS_VOLTAGE])

    @property
    def cut_off(self) -> bool:
        """Return True while the amplifier is cut off by the wire temperature."""
        return bool(self.status[LK.PS_CUT_OFF] != 0.0)

    @property
    def cutoffs(self) -> int:
        """Return the number of cut-offs since the reset."""
        return int(self.status[LK.PS_CUTOFFS])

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

    def loop_arrays(self) -> tuple:
        """
        Return the arrays :func:`.loop_kernels.closed_loop` runs this plant on, in its order.

        (model constants, memory, sensor parameters, status, delay ring); updated in place
        (the state ``x`` is the loop's to return).
        """
        return self.model.c, self.mem.array, self.sensor_array, self.status, self.ring

    def clamp_voltage(self, voltage: float) -> float:
        """Amplifier: [0, max_voltage]; a non-finite command gives 0 V."""
        return LK.clamp_voltage(float(voltage), float(self.sensor_array[LK.SP_MAX_VOLTAGE]))

    def step(self, voltage: float, dt: float) -> None:
        """
        Hold ``voltage`` (V) for ``dt`` s, as the amplifier applies it.

        The amplifier clamps the command to [0, max_voltage], applies it
        ``transport_delay`` samples late, rounded to its ``dac_resolution``, and gives
        0 V while the wire is cut off by temperature.
        """
        th, om, sg, tp, xi = LK.plant_step(self.model.c, self.mem.array, self.sensor_array,
                                           self.status, self.ring, *self.x, float(voltage),
                                           float(dt))
        self.x = (th, om, sg, tp)
        self._xi = (self.x, xi)
        self.time += dt

    def noise(self, n: int) -> np.ndarray:
        """
        Draw the next ``n`` noise values (rad) of :meth:`measure` at once, in order.

        The same values as ``n`` calls of the generator's ``gauss``, and the generator
        is left where those calls would leave it: its Mersenne Twister state goes to
        numpy's (the same ``random()`` stream) and :func:`.loop_kernels.gauss_draws`
        repeats CPython's ``gauss`` on it, 30 times faster.
        """
        std = self.sensor.angle_noise_std
        if not std > 0.0:
            return np.zeros(n)
        version, internal, pending = self._rng.getstate()
        mt = np.random.RandomState()
        mt.set_state(('MT19937', np.array(internal[:-1], dtype=np.uint32), internal[-1], 0, 0.0))
        pairs = (n - (pending is not None) + 1) // 2
        out = np.empty(n)
        spare = LK.gauss_draws(mt.random_sample(2 * pairs),
                               math.nan if pending is None else float(pending), float(std),
                               out)
        state = mt.get_state(legacy=False)['state']
        self._rng.setstate((version, (*state['key'].tolist(), int(state['pos'])),
                            None if math.isnan(spare) else spare))
        return out

    def measure(self) -> float:
        """Angle measurement (rad): Gaussian noise, then the encoder's quantisation."""
        std = self.sensor.angle_noise_std
        noise = self._rng.gauss(0.0, std) if std > 0.0 else 0.0
        return LK.sensor_reading(float(self.x[0]), noise,
                                 float(self.sensor_array[LK.SP_COUNTS]))

# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
An excitation run in one process ("core engine", ``--controller open-loop``).

Per sample k (t = k dt), in the order the ROS nodes run it: measure theta -> EKF
(predict with the voltage the amplifier applied over the last period, fuse the
measurement; its temperature estimate feeds the safety stop) -> the programme's
voltage, or 0 V while a safety stop holds -> amplifier over the next period.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .closed_loop import COLUMNS
from .config import SmaConfig
from .ekf import SmaEkf
from .params import SmaExcitationConfig
from .plant import SmaArmPlant

__all__ = ['OpenLoopRun', 'simulate_open_loop']


@dataclass
class OpenLoopRun:
    """
    Result of :func:`simulate_open_loop`.

    :ivar table: ``{column: array}`` for every name in :data:`~.closed_loop.COLUMNS`
        (``theta_ref`` and ``sigma_ref`` are NaN; ``V`` is the command after each sample).
    :ivar applied: voltage the amplifier applied over the interval ending at each sample
        (V): what a rig's ``joint_states`` effort carries (0 V at the first sample).
    :ivar stops: ``(t, reason)`` of every safety stop.
    :ivar cutoffs: how often the simulated amplifier cut the wire off above its limit.
    """

    table: dict[str, np.ndarray]
    applied: np.ndarray
    stops: list[tuple[float, str]] = field(default_factory=list)
    cutoffs: int = 0


def simulate_open_loop(cfg: SmaConfig, excitation: SmaExcitationConfig,
                       duration: float) -> OpenLoopRun:
    """
    Play ``excitation``'s programme on the simulated arm for ``duration`` seconds.

    :param cfg: the plant (``cfg.sim``) and the EKF (``cfg.ekf``) whose temperature
        estimate the safety stop watches.
    :param excitation: programme and safety stops.
    :param duration: simulated seconds, > 0 (a programme that ends sooner gives 0 V).
    """
    dt = 1.0 / cfg.sim.sample_rate
    n = int(round(duration / dt)) + 1
    plant = SmaArmPlant(cfg.sim.model, cfg.sim.sensor)
    ekf = SmaEkf(cfg.ekf.model, cfg.ekf.ekf)
    guard = excitation.excitation()
    nan = float('nan')
    rows: list[tuple[float, ...]] = []
    applied = np.zeros(n)
    for k in range(n):
        t = k * dt
        y = plant.measure()
        applied[k] = plant.voltage
        if k:
            ekf.predict(plant.voltage, dt)
        ekf.update(y)
        est = ekf.x.tolist()
        voltage = plant.clamp_voltage(guard.command(t, y, est[3]))
        th, om, sg, tp = plant.x
        xi = plant.xi
        plant.step(voltage, dt)
        rows.append((t, th, y, nan, om, sg, est[2], nan, tp, est[3], xi, plant.voltage,
                     est[0], est[1], voltage))
    table = np.array(rows, dtype=np.float64).reshape(n, len(COLUMNS))
    return OpenLoopRun({c: table[:, i].copy() for i, c in enumerate(COLUMNS)}, applied,
                       list(guard.stops), plant.cutoffs)

# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Replay a recorded voltage through the plant model: the angle it predicts.

The loop is compiled (numba, cached on disk; it releases the GIL, so replays run in
threads side by side) and steps :func:`.kernels.rk4_step`, the plant's own integrator:
the same model, in one place, as :class:`.plant.SmaArmPlant` integrates it.
"""

from __future__ import annotations

from numba import njit
import numpy as np

from . import kernels
from .params import SensorParams, SmaModelParams
from .plant import SmaArmPlant

__all__ = ['replay_angle']


@njit(cache=True, nogil=True, error_model='numpy')
def _replay(c, m, th, om, sg, tp, volts, dts, substeps, out):  # pragma: no cover - compiled
    out[0] = th
    for k in range(1, volts.shape[0]):
        h = dts[k] / substeps
        v = volts[k]
        for _ in range(substeps):
            th, om, sg, tp = kernels.rk4_step(c, m, th, om, sg, tp, v, h)
        out[k] = th


def replay_angle(params: SmaModelParams, voltage: np.ndarray, dt: np.ndarray,
                 substeps: int) -> np.ndarray:
    """
    Angle (rad) at each sample of the arm started as the plant starts.

    That is :class:`.plant.SmaArmPlant`'s start: at rest on the stop, at ambient
    temperature, martensitic, the wire just carrying the arm.

    :param params: the model to replay.
    :param voltage: voltage applied over the interval ending at each sample (V; the
        first is not used).
    :param dt: length of the interval ending at each sample (s; the first is not used).
    :param substeps: RK4 steps per interval.
    """
    volts = np.ascontiguousarray(voltage, dtype=np.float64)
    dts = np.ascontiguousarray(dt, dtype=np.float64)
    out = np.empty(len(volts))
    if len(volts):
        plant = SmaArmPlant(params, SensorParams(angle_noise_std=0.0))
        _replay(plant.model.c, plant.mem.array, *plant.x, volts, dts, int(substeps), out)
    return out

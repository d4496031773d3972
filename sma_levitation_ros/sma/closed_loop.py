# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
The SMA arm closed loop in one process ("core engine"), sample by sample.

Per sample k (t = k dt), in the order the ROS nodes run it:
measure theta -> EKF (predict with the voltage the amplifier applied over the last
period, fuse the measurement) -> set-point -> controller -> new voltage held over the
next period. The whole loop is compiled (:func:`.loop_kernels.closed_loop`) over the
kernels the parts' classes (and so the nodes) call; :class:`StressLoop` and
:class:`PositionLoop` are those controllers one call at a time.
"""

from __future__ import annotations

from itertools import chain
from typing import Sequence

import numpy as np

from . import loop_kernels
from .config import SmaConfig
from .ekf import SmaEkf
from .governor import HeatingGovernor, HeatingLimits, voltage_limit
from .plant import SmaArmPlant
from .sliding_mode import SlidingModeController
from ..control.pid import Pid
from ..control.setpoints import Reference

__all__ = ['CONTROLLERS', 'COLUMNS', 'simulate', 'StressLoop', 'PositionLoop']

CONTROLLERS = ('smc', 'pid')
#: recorded columns (SI: s, rad, rad/s, Pa, degC, V); true values unsuffixed. V is the
#: voltage the amplifier applied over the interval after the sample (0 V while cut off),
#: V_cmd the controller's command for it, clamped to [0, max_voltage]; the order
#: :func:`.loop_kernels.closed_loop` writes them in
COLUMNS = ('t', 'theta', 'theta_measured', 'theta_ref', 'omega', 'sigma', 'sigma_hat',
           'sigma_ref', 'T', 'T_hat', 'xi', 'V', 'theta_hat', 'omega_hat', 'V_cmd')


class StressLoop:
    """Two-part controller: sliding mode (angle -> stress) then stress PID (-> V)."""

    def __init__(self, cfg: SmaConfig) -> None:
        """Build both parts from their node parameters."""
        sm = cfg.sliding_mode
        self.smc = SlidingModeController(sm.arm, sm.transmission, sm.smc)
        self.pid = Pid(cfg.stress_pid.pid)
        self.sigma_ref = 0.0

    def voltage(self, ref: tuple[float, float, float], est: Sequence[float],
                theta_measured: float, dt: float,
                limits: HeatingLimits | None = None) -> float:
        """
        Return the wire voltage in V from set-point (theta_d, omega_d, accel_d) and estimate.

        :param limits: the heating governor's limits for this sample, if any.
        """
        self.sigma_ref = self.smc.stress_setpoint(est[0], est[1], *ref)
        limit = (None if limits is None else
                 voltage_limit(limits, self.smc.holding(est[0], ref[0])))
        return self.pid.update(self.sigma_ref, est[2], dt, out_max=limit)


class PositionLoop:
    """Baseline: PID on the measured angle error, driving V directly."""

    def __init__(self, cfg: SmaConfig) -> None:
        """Build the PID from its node parameters."""
        self.pid = Pid(cfg.position_pid.pid)
        self.sigma_ref = float('nan')

    def voltage(self, ref: tuple[float, float, float], est: Sequence[float],
                theta_measured: float, dt: float,
                limits: HeatingLimits | None = None) -> float:
        """Return the wire voltage in V from the angle set-point and the measured angle."""
        return self.pid.update(ref[0], theta_measured, dt)


def simulate(cfg: SmaConfig, reference: Reference, controller: str,
             duration: float, consistency: bool = False) -> dict[str, np.ndarray]:
    """
    Run the closed loop for ``duration`` seconds.

    The samples run in one compiled loop (:func:`.loop_kernels.closed_loop`) over the
    arrays of the plant, filter, governor and controller objects built here, with the
    kernels those classes call one at a time; the set-point (a function of t) and the
    plant's noise stream (drawn in the order the samples would) are computed first.

    :param consistency: also return ``nis`` (the angle innovation's normalised square)
        and ``nees`` (the normalised squared error of theta, omega, sigma, T, xi against
        the plant's truth) of every sample: a consistent filter averages 1 and 5. The
        loop records the covariances; the NEES is solved here, in numpy.
    :return: ``{column: array}`` for every name in :data:`COLUMNS` (SI units, degC).
    """
    if controller not in CONTROLLERS:
        raise ValueError(f'controller {controller!r} is not one of {", ".join(CONTROLLERS)}')
    dt = 1.0 / cfg.sim.sample_rate
    n = int(round(duration / dt)) + 1
    plant = SmaArmPlant(cfg.sim.model, cfg.sim.sensor)
    ekf = SmaEkf(cfg.ekf.model, cfg.ekf.ekf)
    governor = HeatingGovernor(cfg.ekf.governor, cfg.ekf.max_voltage)
    loop = StressLoop(cfg) if controller == 'smc' else PositionLoop(cfg)
    if isinstance(loop, StressLoop):
        smc_arrays = (loop.smc.array, loop.smc.status)
    else:                                   # not read
        smc_arrays = (np.zeros(loop_kernels.N_SMC), np.zeros(loop_kernels.N_SMC_STATUS))
    times = (np.arange(n) * dt).tolist()         # k * dt, as the nodes stamp the samples
    refs = np.fromiter(chain.from_iterable(map(reference.sample, times)), np.float64,
                       3 * n).reshape(n, 3)
    noise = plant.noise(n)
    table = np.empty((n, len(COLUMNS)))
    rows = n if consistency else 0
    cov = np.empty((rows, 5, 5))
    extra = np.empty((rows, 2))
    plant.x = loop_kernels.closed_loop(
        *plant.loop_arrays(), *plant.x, *ekf.loop_arrays(), governor.array,
        governor.max_voltage, isinstance(loop, StressLoop), *smc_arrays, loop.pid.gains,
        loop.pid.state, noise, refs, dt, table, cov, extra)[:4]
    out = {c: table[:, i].copy() for i, c in enumerate(COLUMNS)}
    if consistency:
        truth = np.column_stack([out['theta'], out['omega'], out['sigma'], out['T'],
                                 out['xi']])
        est = np.column_stack([out['theta_hat'], out['omega_hat'], out['sigma_hat'],
                               out['T_hat'], extra[:, 0]])
        err = truth - est
        solved = np.linalg.solve(cov, err[:, :, None])[:, :, 0]
        out.update(nis=extra[:, 1].copy(), nees=np.einsum('ij,ij->i', err, solved))
    return out

# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
The SMA loop as a python-control user would write it, against the core engine.

Plant: the package's :class:`SmaModel` equations as a continuous NonlinearIOSystem
(the hysteresis branch memory updated from the rates at each evaluation, as a user
without event handling would). Controller: the package's sliding-mode law on the true
(theta, omega) and the stress PI with back-calculation written continuously, as a
second NonlinearIOSystem. ``input_output_response`` integrates the interconnection
with RK45 at rtol 1e-6: its fastest setting at this accuracy (measured: limiting the step
to one control period gives the same trajectory to 1e-5 deg and takes 6x longer). The
core engine runs the same 40 deg step at 1 kHz, with the EKF in the loop and no sensor
noise.
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import Any

import control as ct
import numpy as np

from sma_levitation_ros.control.metrics import step_metrics
from sma_levitation_ros.control.setpoints import parse_reference
from sma_levitation_ros.params import replace_flat
from sma_levitation_ros.sma.closed_loop import simulate
from sma_levitation_ros.sma.config import load_sma_config
from sma_levitation_ros.sma.model import PhaseMemory, SmaModel
from sma_levitation_ros.sma.sliding_mode import SlidingModeController

DEG = 40.0


def python_control_loop(cfg: Any, duration: float) -> tuple[np.ndarray, np.ndarray]:
    """(t, theta) of the python-control version."""
    model = SmaModel(cfg.sim.model)
    mem = PhaseMemory(heating=False, xi_m=1.0, xi_a=0.0)
    sm = cfg.sliding_mode
    smc = SlidingModeController(sm.arm, sm.transmission, sm.smc)
    pid = cfg.stress_pid.pid
    ref = parse_reference(f'step:{DEG:g}')

    def plant_rhs(t: float, x: np.ndarray, u: np.ndarray, params: Any) -> list[float]:
        th, om, sg, tp = (float(v) for v in x)
        d = model.derivatives(th, om, sg, tp, float(u[0]), mem)
        model.update_memory(mem, sg, tp, d[2], d[3])
        return list(d)

    plant = ct.nlsys(plant_rhs, lambda t, x, u, params: x[:3], inputs=['V'],
                     outputs=['theta', 'omega', 'sigma'], states=4, name='arm')

    def voltage(t: float, x: np.ndarray, u: np.ndarray) -> tuple[float, float, float]:
        th, om, sg = (float(v) for v in u)
        sigma_d = smc.stress_setpoint(th, om, *ref.sample(t))
        e = sigma_d - sg
        raw = pid.kp * e + float(x[0])
        return min(max(raw, pid.out_min), pid.out_max), raw, e

    def ctrl_rhs(t: float, x: np.ndarray, u: np.ndarray, params: Any) -> list[float]:
        v, raw, e = voltage(t, x, u)
        return [pid.ki * e + pid.antiwindup_gain * (v - raw)]

    ctrl = ct.nlsys(ctrl_rhs, lambda t, x, u, params: [voltage(t, x, u)[0]],
                    inputs=['theta', 'omega', 'sigma'], outputs=['V'], states=1,
                    name='controller')
    loop = ct.interconnect([plant, ctrl], inputs=[], outputs=['theta'])
    t = np.linspace(0.0, duration, int(round(duration * 1000)) + 1)
    x0 = [0.0, 0.0, model.static_stress(0.0), model.t_amb, 0.0]
    resp = ct.input_output_response(loop, t, 0.0, x0, solve_ivp_method='RK45',
                                    solve_ivp_kwargs={'rtol': 1e-6})
    return resp.time, np.asarray(resp.outputs).reshape(-1)


def compare(duration: float = 2.0) -> dict[str, Any]:
    """Wall time of both on the same step; their angles' RMS difference."""
    cfg = load_sma_config()
    cfg = dataclasses.replace(cfg, sim=replace_flat(cfg.sim, {'sensor.angle_noise_std': 0.0}))
    t0 = time.perf_counter()
    t_pc, th_pc = python_control_loop(cfg, duration)
    wall_pc = time.perf_counter() - t0
    t0 = time.perf_counter()
    core = simulate(cfg, parse_reference(f'step:{DEG:g}'), 'smc', duration)
    wall_core = time.perf_counter() - t0
    th_core = np.interp(t_pc, core['t'], core['theta'])
    m_pc = step_metrics(t_pc, th_pc, math.radians(DEG), 0.0)
    m_core = step_metrics(core['t'], core['theta'], math.radians(DEG), 0.0)
    return {
        'python_control_wall_s': wall_pc, 'core_wall_s': wall_core,
        'speedup': wall_pc / wall_core,
        'theta_rms_difference_deg': math.degrees(float(np.sqrt(np.mean(
            (th_pc - th_core) ** 2)))),
        'python_control_settling_s': m_pc.get('settling_time'),
        'core_settling_s': m_core.get('settling_time'),
        'duration_s': duration,
    }


if __name__ == '__main__':
    print(compare())

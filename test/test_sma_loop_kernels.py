# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
The compiled core-engine loop and the kernels its parts share with their classes.

The loop (:func:`loop_kernels.closed_loop`) must compose the parts as the nodes do:
checked sample for sample against the classes called one by one, on a plant that is
not the filter's model, with a moving reference, a delayed and quantised amplifier, a
temperature cut-off and a gate that fires. The PID and governor kernels are checked
against their laws computed by hand.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

from numba.core.registry import CPUDispatcher
import numpy as np
import pytest

from sma_levitation_ros.control import pid as pid_module
from sma_levitation_ros.control.pid import Pid, PidParams
from sma_levitation_ros.control.setpoints import parse_reference
from sma_levitation_ros.sma import kernels, loop_kernels
from sma_levitation_ros.sma.closed_loop import (COLUMNS, PositionLoop, simulate,
                                                StressLoop)
from sma_levitation_ros.sma.config import load_sma_config
from sma_levitation_ros.sma.ekf import SmaEkf
from sma_levitation_ros.sma.governor import HeatingGovernor
from sma_levitation_ros.sma.params import SlidingModeParams
from sma_levitation_ros.sma.plant import SmaArmPlant
from sma_levitation_ros.sma.sliding_mode import SlidingModeController

#: the plant differs from the filter's model (convection, ambient), the amplifier
#: delays, rounds and cuts off, the encoder quantises, and the gate is tight enough to
#: fire and re-acquire
OVERRIDES = ['sma_arm_sim.wire.h0=95', 'sma_arm_sim.wire.ambient_temperature=24',
             'sma_arm_sim.wire.austenite_start=66', 'sma_arm_sim.sensor.transport_delay=2',
             'sma_arm_sim.sensor.dac_resolution=0.02',
             'sma_arm_sim.sensor.encoder_counts_per_turn=8192',
             'sma_arm_sim.sensor.max_temperature=90', 'sma_arm_sim.sensor.seed=11',
             'sma_ekf.ekf.gate_sigma=2.2', 'sma_ekf.ekf.gate_max_consecutive=1']
DURATION = 3.0


def _class_by_class(cfg, reference, controller, duration, consistency=False):
    """Run the core loop with each part's class called in the nodes' order (main's engine)."""
    dt = 1.0 / cfg.sim.sample_rate
    n = int(round(duration / dt)) + 1
    plant = SmaArmPlant(cfg.sim.model, cfg.sim.sensor)
    ekf = SmaEkf(cfg.ekf.model, cfg.ekf.ekf)
    governor = HeatingGovernor(cfg.ekf.governor, cfg.ekf.max_voltage)
    loop = StressLoop(cfg) if controller == 'smc' else PositionLoop(cfg)
    rows, nis, nees = [], [], []
    for k in range(n):
        t = k * dt
        y = plant.measure()
        if k:
            ekf.predict(plant.voltage, dt)
        ekf.update(y)
        est = ekf.x.tolist()
        if consistency:
            nis.append(ekf.last_nis)
            err = np.array([*plant.x, plant.xi]) - ekf.x[:5]
            nees.append(float(err @ np.linalg.solve(ekf.P[:5, :5], err)))
        ref = reference.sample(t)
        voltage = plant.clamp_voltage(loop.voltage(ref, est, y, dt, governor.limits(ekf)))
        th, om, sg, tp = plant.x
        xi = plant.xi
        plant.step(voltage, dt)
        rows.append((t, th, y, ref[0], om, sg, est[2], loop.sigma_ref, tp, est[3], xi,
                     plant.voltage, est[0], est[1], voltage))
    table = np.array(rows)
    out = {c: table[:, i] for i, c in enumerate(COLUMNS)}
    return out, ekf, plant, np.array(nis), np.array(nees)


@pytest.mark.parametrize('controller', ['smc', 'pid'])
def test_the_compiled_loop_equals_the_classes_called_one_by_one(controller):
    cfg = load_sma_config(None, OVERRIDES)
    assert cfg.sim.model != cfg.ekf.model
    reference = parse_reference('sine:30,10,4')
    core = simulate(cfg, reference, controller, DURATION, consistency=controller == 'smc')
    ref, ekf, plant, nis, nees = _class_by_class(cfg, reference, controller, DURATION,
                                                 consistency=controller == 'smc')
    for c in COLUMNS:
        np.testing.assert_array_equal(core[c], ref[c], err_msg=c)
    # what the run went through, so that each path of the composition was taken
    assert np.ptp(core['theta_ref']) > math.radians(19.0)
    assert np.ptp(core['theta']) > math.radians(10.0)
    assert plant.cutoffs >= 1 and np.any(core['V'][core['V_cmd'] > 1.0] == 0.0)
    if controller == 'smc':
        assert ekf.health.gated > 0 and ekf.health.reacquired > 0
        assert ekf.health.onset_corrections >= 1
        np.testing.assert_array_equal(core['nis'], nis)
        np.testing.assert_allclose(core['nees'], nees, rtol=1e-12)


def test_the_amplifier_delays_by_whole_samples_and_rounds_to_its_dac_step():
    cfg = load_sma_config(None, ['sma_arm_sim.sensor.transport_delay=3',
                                 'sma_arm_sim.sensor.dac_resolution=0.5'])
    plant = SmaArmPlant(cfg.sim.model, cfg.sim.sensor)
    applied = []
    for v in (1.26, 2.0, 7.74, 30.0, -3.0, float('nan'), 0.0, 0.0, 0.0):
        plant.step(v, 1e-3)
        applied.append(plant.voltage)
    # three samples late, clamped to [0, 20] V, a non-finite command 0 V, DAC half-volts
    assert applied == [0.0, 0.0, 0.0, 1.5, 2.0, 7.5, 20.0, 0.0, 0.0]


def test_the_pid_kernel_follows_the_law_on_known_inputs():
    params = PidParams(kp=2.0, ki=10.0, kd=0.1, derivative_filter_tau=0.01, out_min=0.0,
                       out_max=5.0)
    pid = Pid(params)
    dt = 1e-3
    # first call: no derivative, integral 0
    assert pid.update(1.0, 0.2, dt) == pytest.approx(2.0 * 0.8, rel=1e-15)
    assert pid.state[pid_module.S_INTEGRAL] == pytest.approx(10.0 * 0.8 * dt, rel=1e-15)
    # second call: filtered derivative of -(0.25 - 0.2) / dt, the governor's cap binds
    d = 0.1 * (dt / (0.01 + dt)) * (-(0.25 - 0.2) / dt)
    assert pid.update(1.0, 0.25, dt, out_max=1.0) == 1.0
    assert pid.saturated and pid.last_output == 1.0
    assert pid.p == pytest.approx(1.5, rel=1e-12)
    assert pid.i == pytest.approx(0.008, rel=1e-12)
    assert pid.d == pytest.approx(d, rel=1e-12)
    # u_raw above the cap with e > 0: conditional integration holds the integral
    assert pid.state[pid_module.S_INTEGRAL] == pytest.approx(0.008, rel=1e-12)
    # a cap at or above out_max, or below out_min, is not taken
    d3 = d * 0.01 / (0.01 + dt)       # the filter decays towards the raw derivative 0
    expect = 1.5 + 0.008 + d3
    assert pid.update(1.0, 0.25, dt, out_max=9.0) == pytest.approx(expect, rel=1e-12)
    d4 = d3 * 0.01 / (0.01 + dt)
    expect = 1.5 + (0.008 + 10.0 * 0.75 * dt) + d4     # integrated, unsaturated
    assert pid.update(1.0, 0.25, dt, out_max=-1.0) == pytest.approx(expect, rel=1e-12)
    assert not pid.saturated
    before = pid.state.copy()
    assert pid.update(float('nan'), 0.25, dt) == pid.last_output
    assert pid.update(1.0, 0.25, 0.0) == pid.last_output
    assert pid.rejected == 2
    np.testing.assert_array_equal(pid.state[:pid_module.S_REJECTED],
                                  before[:pid_module.S_REJECTED])


def test_live_retuning_acts_on_the_next_call():
    cfg = load_sma_config()
    sm = cfg.sliding_mode
    smc = SlidingModeController(sm.arm, sm.transmission, sm.smc)
    args = (0.3, 0.05, 0.5, 0.0, 0.0)
    before = smc.stress_setpoint(*args)
    retuned = dataclasses.replace(sm.smc, gain=3.0 * sm.smc.gain)
    smc.set_params(retuned)
    fresh = SlidingModeController(sm.arm, sm.transmission, retuned)
    assert smc.stress_setpoint(*args) == fresh.stress_setpoint(*args) != before
    assert smc.surface == fresh.surface == pytest.approx(0.05 + sm.smc.surface_slope * -0.2)
    pid = Pid(PidParams(kp=1.0, out_max=10.0))
    pid.update(1.0, 0.0, 1e-3)
    pid.set_params(PidParams(kp=4.0, out_max=10.0))
    assert pid.update(1.0, 0.5, 1e-3) == pytest.approx(4.0 * 0.5)


def test_the_governor_limits_are_the_heat_balance_by_hand():
    cfg = load_sma_config()
    gp = cfg.ekf.governor
    ekf = SmaEkf(cfg.ekf.model, cfg.ekf.ekf)
    w, tr = cfg.ekf.model.wire, cfg.ekf.model.transmission
    sigma, xi, beta, delta = 150e6, 0.7, 0.2, 1.5
    start = (w.austenite_start + sigma / w.stress_influence_austenite
             + math.acos(2.0 * xi - 1.0) * (w.austenite_finish - w.austenite_start) / math.pi)
    temp = start - 3.0
    ekf.x[:] = (0.4, 0.0, sigma, temp, xi, beta, delta)
    ekf.mem.heating = True            # on the heating curve, xi_m = 1, after a transformation
    ekf.mem.cap = 0.9
    ekf.P[3, 3] = 1.0
    area = math.pi * tr.wire_diameter ** 2 / 4.0
    heat = w.density * area * w.length * w.specific_heat
    resistance = w.resistance_per_length * w.length
    loss = ((1.0 + beta) * (w.h0 + w.h2 * temp ** 2) * math.pi * tr.wire_diameter * w.length
            * (temp - w.ambient_temperature - delta))

    def volts(rate):
        return min(cfg.ekf.max_voltage, math.sqrt(max(heat * rate + loss, 0.0) * resistance))

    limits = HeatingGovernor(gp, cfg.ekf.max_voltage).limits(ekf)
    # within margin_std of the curve (std = sqrt(1 + calibrated_std^2) > 1.5 degC)
    assert limits.approach == pytest.approx(volts(gp.rate), rel=1e-9)
    assert limits.approach < cfg.ekf.max_voltage
    assert limits.hold == pytest.approx(volts((3.0 - gp.hold_margin) / gp.hold_time), rel=1e-9)
    ekf.x[3] = start - 20.0           # far below: the approach limit does not bind
    assert HeatingGovernor(gp, cfg.ekf.max_voltage).limits(ekf).approach == cfg.ekf.max_voltage


def _dispatchers(module):
    return {name: f for name, f in vars(module).items() if isinstance(f, CPUDispatcher)
            and f.py_func.__module__ == module.__name__}


def test_warm_up_covers_every_call_of_the_compiled_loop_and_the_classes():
    """A signature first seen mid-run would compile for seconds inside a node's callback."""
    loop_kernels.warm_up()
    modules = (loop_kernels, pid_module)
    before = {(m.__name__, n): len(f.signatures) for m in modules
              for n, f in _dispatchers(m).items() if n[0] != '_'}     # private: compiled in
    loop = ('sma_levitation_ros.sma.loop_kernels', 'closed_loop')   # simulate's, no node's
    assert before[loop] <= 1 and all(v == 1 for k, v in before.items() if k != loop), before
    cfg = load_sma_config(None, OVERRIDES)
    for controller in ('smc', 'pid'):
        for consistency in (True, False):
            simulate(cfg, parse_reference('steps:0,45@0.05'), controller, 0.1,
                     consistency=consistency)
    _class_by_class(cfg, parse_reference('step:30'), 'smc', 0.05)
    after = {(m.__name__, n): len(f.signatures) for m in modules
             for n, f in _dispatchers(m).items() if n[0] != '_'}
    assert after == {**before, loop: 1}     # one signature for every run


def test_the_loop_kernels_disk_cache_is_keyed_on_the_files_compiled_into_them():
    files = [Path(loop_kernels.__file__), Path(kernels.__file__), Path(pid_module.__file__)]
    stamp = tuple((f.stat().st_mtime, f.stat().st_size) for f in files)
    cached = [f for f in _dispatchers(loop_kernels).values() if f._cache is not None]
    assert cached and all(f._cache._cache_file._source_stamp == stamp for f in cached)


def test_the_sliding_mode_kernel_is_eq_14_by_hand():
    cfg = load_sma_config()
    sm = cfg.sliding_mode
    p = SlidingModeParams()
    smc = SlidingModeController(sm.arm, sm.transmission, p)
    a = sm.arm
    th, om, th_d, om_d, acc_d = 0.5, -0.02, 0.52, 0.01, 0.3
    e, de = th - th_d, om - om_d
    s = de + p.surface_slope * e
    sat = max(-1.0, min(1.0, s / p.boundary_layer))
    tau = (a.gravity_torque * math.cos(th) + a.spring_stiffness * th + a.spring_preload
           + a.damping * om + a.inertia * (acc_d - p.surface_slope * de) - p.gain * sat)
    expect = min(max(tau / sm.transmission.torque_per_stress, 0.0), p.max_stress)
    assert smc.stress_setpoint(th, om, th_d, om_d, acc_d) == pytest.approx(expect, rel=1e-12)
    assert smc.surface == pytest.approx(s, rel=1e-12) and not smc.saturated
    assert smc.holding(th, th_d) == (e > -p.hold_error)
    assert smc.stress_setpoint(th_d + 2.0 * p.over_travel, 0.0, th_d, 0.0, 0.0) == 0.0
    assert smc.saturated


def test_the_noise_drawn_at_once_is_the_stream_measure_draws_one_by_one():
    cfg = load_sma_config(None, ['sma_arm_sim.sensor.seed=5'])
    bulk = SmaArmPlant(cfg.sim.model, cfg.sim.sensor)
    single = SmaArmPlant(cfg.sim.model, cfg.sim.sensor)
    # odd counts leave CPython's gauss a kept value for the next call
    drawn = np.concatenate([bulk.noise(3), bulk.noise(1), bulk.noise(1001), bulk.noise(4)])
    measured = [single.measure() for _ in range(1009)]    # at rest on the stop: theta 0
    np.testing.assert_array_equal(drawn, measured)
    assert bulk._rng.getstate() == single._rng.getstate()
    assert bulk.measure() == single.measure()
    assert np.std(drawn) == pytest.approx(cfg.sim.sensor.angle_noise_std, rel=0.1)

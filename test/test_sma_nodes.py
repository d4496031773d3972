# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Each SMA node in-process: inputs in, outputs and diagnostics out, parameters."""

from __future__ import annotations

import math
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
import numpy as np
import pytest
from rosgraph_msgs.msg import Clock
from rostools import RosHarness, set_param
from sensor_msgs.msg import FluidPressure, JointState, Temperature
from sma_levitation_ros.nodes.parameters import StartupError
from sma_levitation_ros.nodes.sma_arm_sim import SmaArmSim
from sma_levitation_ros.nodes.sma_ekf import SmaEkfNode
from sma_levitation_ros.nodes.sma_setpoint import SmaSetpointNode
from sma_levitation_ros.nodes.sma_sliding_mode import SmaSlidingModeNode
from sma_levitation_ros.nodes.sma_stress_pid import SmaStressPidNode
from sma_levitation_ros.sma.params import SmaSlidingModeConfig
from sma_levitation_ros.sma.sliding_mode import SlidingModeController
from std_msgs.msg import Float64


@pytest.fixture
def ros():
    h = RosHarness()
    yield h
    h.close()


def joint(t: float, pos: float, vel: float | None = None, acc: float | None = None,
          name: str = 'arm') -> JointState:
    m = JointState()
    m.header.stamp.sec = int(math.floor(t))
    m.header.stamp.nanosec = int(round((t - math.floor(t)) * 1e9))
    m.name = [name]
    m.position = [pos]
    m.velocity = [] if vel is None else [vel]
    m.effort = [] if acc is None else [acc]
    return m


def pressure(t: float, value: float) -> FluidPressure:
    m = FluidPressure()
    m.header.stamp.sec = int(math.floor(t))
    m.header.stamp.nanosec = int(round((t - math.floor(t)) * 1e9))
    m.fluid_pressure = value
    return m


def named(t: float, names: tuple[str, ...], efforts: tuple[float, ...]) -> JointState:
    m = JointState(name=list(names), effort=list(efforts))
    m.header.stamp.sec = int(math.floor(t))
    m.header.stamp.nanosec = int(round((t - math.floor(t)) * 1e9))
    return m


def stamp(m) -> float:
    return m.header.stamp.sec + m.header.stamp.nanosec * 1e-9


def test_lockstep_sim_advances_one_sample_per_command(ros):
    sim = ros.start(SmaArmSim, **{'node.lockstep': True, 'node.autostart': False})
    meas = ros.listen(JointState, 'joint_states')
    clock = ros.listen(Clock, '/clock')
    cmd = ros.publisher(Float64, 'wire_voltage')
    ros.wait_matched([cmd], ['joint_states', '/clock'])
    assert sim.start()
    assert ros.spin_until(lambda: len(meas) == 1)
    for k in range(1, 6):
        cmd.publish(Float64(data=8.0))
        assert ros.spin_until(lambda: len(meas) == k + 1)
    ros.spin_for(0.2)
    assert len(meas) == 6                       # no command, no new sample
    assert [round(stamp(m) * 1000) for m in meas] == [0, 1, 2, 3, 4, 5]
    # /clock: with the first sample, then every CLOCK_PERIOD_S (10 samples at 1 kHz)
    for k in range(6, 11):
        cmd.publish(Float64(data=8.0))
        assert ros.spin_until(lambda: len(meas) == k + 1)
    assert ros.spin_until(lambda: len(clock) == 2)
    assert [c.clock.nanosec for c in clock] == [0, 10_000_000]
    assert sim.plant.voltage == 8.0
    cmd.publish(Float64(data=math.nan))         # refused: no step, counted
    assert ros.spin_until(lambda: sim.rejected == 1)
    ros.spin_for(0.1)
    assert len(meas) == 11
    cmd.publish(Float64(data=1e6))              # clamped to the amplifier limit
    assert ros.spin_until(lambda: len(meas) == 12)
    assert sim.plant.voltage == 20.0
    # each valid command answered the sample before it: eleven latencies, none negative
    sim.update_diag()
    v = sim.diag.values
    assert v['samples_answered'] == 11 and v['samples'] == 12
    assert 0.0 <= v['command_latency_p50_ms'] <= v['command_latency_p99_ms'] < 60_000.0
    assert 0 <= v['samples_answered_within_period'] <= 11


def test_sim_reports_the_voltage_its_amplifier_applied(ros):
    # cut-off at 30 degC: 20 V heats the wire past it within a few tens of samples
    sim = ros.start(SmaArmSim, **{'node.lockstep': True, 'node.autostart': False,
                                  'sensor.max_temperature': 30.0})
    meas = ros.listen(JointState, 'joint_states')
    cmd = ros.publisher(Float64, 'wire_voltage')
    ros.wait_matched([cmd], ['joint_states'])
    assert sim.start()
    assert ros.spin_until(lambda: len(meas) == 1)
    for k, volts in enumerate([8.0, -3.0, 1e6], start=1):
        cmd.publish(Float64(data=volts))
        assert ros.spin_until(lambda: len(meas) == k + 1)
    # each sample carries what the amplifier made of the command over its interval
    assert [m.effort[0] for m in meas] == [0.0, 8.0, 0.0, 20.0]
    k = len(meas)
    while not sim.plant.cut_off and k < 400:
        cmd.publish(Float64(data=20.0))
        k += 1
        assert ros.spin_until(lambda: len(meas) == k)
    assert sim.plant.cut_off and sim.plant.x[3] > 30.0
    cmd.publish(Float64(data=20.0))       # commanded 20 V, cut off: 0 V applied, reported
    assert ros.spin_until(lambda: len(meas) == k + 1)
    assert meas[-1].effort[0] == 0.0 and sim.plant.voltage == 0.0


def test_ekf_heats_the_wire_with_the_applied_voltage_not_the_commands(ros):
    node = ros.start(SmaEkfNode, **{'command_timeout': 1.0})
    temp = ros.listen(Temperature, 'temperature_estimate')
    meas = ros.publisher(JointState, 'joint_states')
    volt = ros.publisher(Float64, 'wire_voltage')
    ros.wait_matched([meas, volt], [])
    volt.publish(Float64(data=20.0))      # the controller asks for full voltage ...
    assert ros.spin_until(lambda: len(node._history) == 1)
    # stamps (ROS time) 0.2 s ahead, within loop.max_clock_offset
    t0 = time.time() + 0.2

    def sample(k: int, applied: float | None) -> None:
        meas.publish(joint(t0 + k * 2e-3, 0.0, acc=applied))
        assert ros.spin_until(lambda: len(temp) == k + 1)

    for k in range(40):                   # ... the amplifier applied none (it was off)
        sample(k, 0.0)
    t_amb = 20.0
    assert temp[-1].temperature == pytest.approx(t_amb, abs=0.5)
    assert node.from_applied == 39 and node.from_commands == 0
    # without the applied voltage the filter falls back on the commands: 20 V for 78 ms
    # heats the wire by tens of degrees (about 330 degC/s at 20 V)
    for k in range(40, 80):
        sample(k, None)
    assert temp[-1].temperature > t_amb + 10.0
    assert node.from_commands == 40
    # 20 V applied heats it further while the commands say 0 V: the measurement decides
    before = temp[-1].temperature
    volt.publish(Float64(data=0.0))
    assert ros.spin_until(lambda: node._history and node._history[-1][1] == 0.0)
    for k in range(80, 90):
        sample(k, 20.0)
    assert temp[-1].temperature > before + 2.0
    assert node.from_applied == 49
    node.update_diagnostics()
    assert node.diag.values['intervals_predicted_with_applied_voltage'] == 49


def test_sim_start_service_and_realtime_command_timeout(ros):
    sim = ros.start(SmaArmSim, **{'node.command_timeout': 0.5})
    meas = ros.listen(JointState, 'joint_states')
    cmd = ros.publisher(Float64, 'wire_voltage')
    ros.wait_matched([cmd], ['joint_states'])
    n0 = len(meas)
    assert ros.spin_until(lambda: len(meas) > n0 + 50)      # real-time timer runs
    cmd.publish(Float64(data=9.0))
    assert ros.spin_until(lambda: sim.commands == 1 and sim.command == 9.0)
    t_command = time.time()
    assert ros.spin_until(lambda: sim.command == 0.0, timeout=2.0)   # stale -> 0 V
    # the spell's start is reported as the ROS time of the sample the timeout hit
    sim.update_diag()
    started = float(sim.diag.values['last_stale_spell_start_s'])
    assert 0.5 - 0.01 <= started - t_command <= 0.5 + 0.2
    assert all(math.isfinite(m.position[0]) for m in meas)
    # each sample is stamped with the time it represents: start + k periods, so the
    # stamp differences are whole periods even when a tick was late (float seconds
    # near 1.7e9 s resolve 0.24 us)
    t = np.array([stamp(m) for m in meas])
    periods = np.diff(t) / sim.dt
    assert (np.round(periods) >= 1).all()
    assert np.abs(periods - np.round(periods)).max() < 1e-3


def test_ekf_estimates_from_measurements_and_refuses_bad_input(ros):
    ros.start(SmaEkfNode)
    est = ros.listen(JointState, 'state_estimate')
    stress = ros.listen(FluidPressure, 'stress_estimate')
    temp = ros.listen(Temperature, 'temperature_estimate')
    meas = ros.publisher(JointState, 'joint_states')
    volt = ros.publisher(Float64, 'wire_voltage')
    ros.wait_matched([meas, volt], [])
    volt.publish(Float64(data=0.0))
    for k in range(5):
        meas.publish(joint(k * 1e-3, 0.0))
        assert ros.spin_until(lambda: len(est) == k + 1)
    assert ros.spin_until(lambda: len(stress) == 5 and len(temp) == 5)
    assert stamp(est[-1]) == pytest.approx(4e-3)
    assert 160e6 < stress[-1].fluid_pressure < 180e6          # sigma_s(0) = 169.5 MPa
    assert stress[-1].variance > 0.0
    assert temp[-1].temperature == pytest.approx(20.0, abs=0.5)
    bad = [joint(0.005, math.nan), joint(0.006, 0.0, name='elbow'), joint(0.003, 0.0)]
    wrong_len = joint(0.007, 0.0)
    wrong_len.velocity = [0.0, 1.0]
    for m in bad + [wrong_len]:
        meas.publish(m)
    ros.spin_for(0.3)
    assert len(est) == 5                                      # all refused, no output
    meas.publish(joint(0.008, 0.001))
    assert ros.spin_until(lambda: len(est) == 6)              # and it keeps running
    assert all(math.isfinite(v) for m in est for v in (*m.position, *m.velocity))


def test_realtime_ekf_predicts_each_stretch_with_the_command_then_in_force(ros):
    node = ros.start(SmaEkfNode, command_timeout=0.1)
    calls = []
    node._predict = lambda v, dt: calls.append((v, round(dt, 9)))
    node._v_at_last = (0.99, 3.0)
    node._history.extend([(0.999, 5.0), (1.001, 7.0), (1.0025, 9.0), (1.004, 11.0)])
    node._predict_piecewise(1.0, 1.003)
    # 5 V arrived before the interval and is in force at its start; 11 V comes after it
    assert calls == [(5.0, 0.001), (7.0, 0.0015), (9.0, 0.0005)]
    assert node._v_at_last == (1.0025, 9.0) and list(node._history) == [(1.004, 11.0)]
    calls.clear()
    node._predict_piecewise(1.003, 1.005)
    assert calls == [(9.0, 0.001), (11.0, 0.001)] and not node._history
    calls.clear()
    node._predict_piecewise(1.005, 1.006)                     # no new command
    assert calls == [(11.0, 0.001)]
    # the controller died: 11 V arrived at 1.004 s, stale after command_timeout (0.1 s),
    # from then on 0 V, as the amplifier applies it
    calls.clear()
    node._predict_piecewise(1.006, 1.2)
    assert calls == [(11.0, 0.098), (0.0, 0.096)]
    calls.clear()
    node._predict_piecewise(1.2, 1.3)
    assert calls == [(0.0, 0.1)]
    # a re-activated filter starts from no command at all (0 V)
    node.activate_node()
    calls.clear()
    node._predict_piecewise(2.0, 2.001)
    assert calls == [(0.0, 0.001)]


def test_sliding_mode_node_is_the_core_law(ros):
    node = ros.start(SmaSlidingModeNode, **{'loop.lockstep': True})
    out = ros.listen(FluidPressure, 'stress_setpoint')
    limit_out = ros.listen(JointState, 'voltage_limit')
    est = ros.publisher(JointState, 'state_estimate')
    sp = ros.publisher(JointState, 'angle_setpoint')
    lim = ros.publisher(JointState, 'heating_limit')
    ros.wait_matched([est, sp, lim], [])
    cfg = SmaSlidingModeConfig()
    law = SlidingModeController(cfg.arm, cfg.transmission, cfg.smc)
    est.publish(joint(0.010, 0.30, 0.5))
    sp.publish(joint(0.010, 0.70, 0.1, 0.2))
    ros.spin_for(0.2)
    assert out == []                        # lockstep: waits for the estimate's heating limit
    lim.publish(named(0.010, ('approach', 'hold'), (7.0, 3.0)))
    assert ros.spin_until(lambda: len(out) == 1 and len(limit_out) == 1)
    assert out[0].fluid_pressure == pytest.approx(law.stress_setpoint(0.30, 0.5, 0.70, 0.1, 0.2))
    assert stamp(out[0]) == pytest.approx(0.010) == stamp(limit_out[0])
    assert list(limit_out[0].effort) == [7.0]       # far below the set-point: approach only
    est.publish(joint(0.011, 0.70, 0.0))
    sp.publish(joint(0.011, 0.70, 0.0, 0.0))
    lim.publish(named(0.011, ('approach', 'hold'), (7.0, 3.0)))
    assert ros.spin_until(lambda: len(limit_out) == 2)
    assert list(limit_out[1].effort) == [3.0]       # at the set-point: the hold limit too
    # gains are live; an out-of-range value is refused with the range in the reason
    assert set_param(node, 'smc.gain', 0.002).successful
    bad = set_param(node, 'smc.surface_slope', -1.0)
    assert not bad.successful and 'smc.surface_slope' in bad.reason and '0.01' in bad.reason
    assert node.law.params.gain == 0.002
    # model parameters are start-up only
    res = set_param(node, 'arm.inertia', 1e-3)
    assert not res.successful and 'start-up' in res.reason


def test_stress_pid_waits_for_the_voltage_limit_and_is_capped_by_it(ros):
    node = ros.start(SmaStressPidNode, **{'loop.lockstep': True})
    volts = ros.listen(Float64, 'wire_voltage')
    sp = ros.publisher(FluidPressure, 'stress_setpoint')
    est = ros.publisher(FluidPressure, 'stress_estimate')
    lim = ros.publisher(JointState, 'voltage_limit')
    ros.wait_matched([sp, est, lim], ['wire_voltage'])
    sp.publish(pressure(0.010, 300e6))          # far above the estimate: the PID saturates
    est.publish(pressure(0.010, 100e6))
    ros.spin_for(0.2)
    assert volts == []                          # no limit of that stamp yet: nothing
    lim.publish(named(0.010, ('limit',), (2.5,)))
    assert ros.spin_until(lambda: len(volts) == 1)
    assert volts[0].data == pytest.approx(2.5)
    assert node.pid.saturated


def test_stress_pid_commands_zero_on_stale_inputs_and_recovers(ros):
    node = ros.start(SmaStressPidNode, **{'loop.input_timeout': 0.2, 'use_heating_limit': False})
    volts = ros.listen(Float64, 'wire_voltage')
    diags = ros.listen(DiagnosticArray, '/diagnostics')
    sp = ros.publisher(FluidPressure, 'stress_setpoint')
    est = ros.publisher(FluidPressure, 'stress_estimate')
    ros.wait_matched([sp, est], ['wire_voltage'])

    def driving() -> bool:
        return not node.safe and bool(volts) and volts[-1].data > 0.5

    def feed_until(cond) -> bool:       # fresh inputs every few ms until cond() (or 10 s)
        deadline = time.monotonic() + 10.0
        while not cond() and time.monotonic() < deadline:
            t = node.get_clock().now().nanoseconds * 1e-9
            est.publish(pressure(t, 170e6))
            sp.publish(pressure(t, 200e6))
            ros.spin_for(0.002)
        return cond()
    assert feed_until(driving)
    assert max(v.data for v in volts) <= 20.0                 # amplifier limit
    # inputs stop: stale -> 0 V and an ERROR diagnostic
    assert ros.spin_until(lambda: node.safe and volts[-1].data == 0.0, timeout=5.0)
    assert ros.spin_until(lambda: any(
        st.level == DiagnosticStatus.ERROR and 'sma_stress_pid' in st.name
        for d in diags for st in d.status), timeout=3.0)
    assert feed_until(driving)                                # fresh inputs: recovers
    # a pair that came 0.5 s later than its stream's fastest (it waited upstream or in a
    # queue while a process stalled: here the node's monotonic clock jumps) is not
    # acted on; the watchdog finds the inputs stale
    ros.spin_for(0.1)                   # (the last fresh inputs land first)
    n, late = len(volts), node.late
    node.monotonic = lambda: time.monotonic() + 0.5
    t = node.get_clock().now().nanoseconds * 1e-9
    est.publish(pressure(t, 170e6))
    assert ros.spin_until(lambda: abs(node.inputs.t_secondary - t) < 1e-6)
    sp.publish(pressure(t, 200e6))
    assert ros.spin_until(lambda: node.late == late + 1)
    assert all(v.data == 0.0 for v in volts[n:])             # only the watchdog's 0 V


def test_position_pid_node_is_the_core_pid_in_lockstep(ros):
    from sma_levitation_ros.control.pid import Pid
    from sma_levitation_ros.nodes.sma_position_pid import SmaPositionPidNode
    from sma_levitation_ros.sma.params import PositionPidParams

    node = ros.start(SmaPositionPidNode, **{'loop.lockstep': True})
    volts = ros.listen(Float64, 'wire_voltage')
    meas = ros.publisher(JointState, 'joint_states')
    sp = ros.publisher(JointState, 'angle_setpoint')
    ros.wait_matched([meas, sp], ['wire_voltage'])
    core = Pid(PositionPidParams().pid)
    thetas = (0.0, 0.01, 0.05, 0.2, 0.9)                  # the last one is past the target
    for k, theta in enumerate(thetas):
        t = k * 1e-3
        meas.publish(joint(t, theta))
        ros.spin_for(0.02)
        assert len(volts) == k                            # lockstep: waits for the set-point
        sp.publish(joint(t, 0.7, 0.0, 0.0))
        assert ros.spin_until(lambda: len(volts) == k + 1)
        assert volts[-1].data == pytest.approx(core.update(0.7, theta, 1e-3), abs=1e-12)
    assert volts[-1].data == 0.0                          # clamped at the amplifier's 0 V
    meas.publish(joint(4e-3, 0.9))                        # a resend is not computed twice
    ros.spin_for(0.1)
    assert len(volts) == len(thetas) and node.published == len(thetas)


def test_setpoint_publishes_analytic_derivatives_per_sample(ros):
    node = ros.start(SmaSetpointNode, reference='sine:30,10,2', **{'loop.lockstep': True})
    sp = ros.listen(JointState, 'angle_setpoint')
    samples = ros.publisher(JointState, 'joint_states')
    ros.wait_matched([samples], ['angle_setpoint'])
    for k in range(3):
        sample = JointState(name=['arm'], position=[0.1])
        sample.header.stamp.nanosec = 250_000_000 * k
        samples.publish(sample)
        assert ros.spin_until(lambda: len(sp) == k + 1)
    t = 0.5
    m = sp[-1]
    assert stamp(m) == pytest.approx(t)
    assert m.position[0] == pytest.approx(math.radians(30 + 10 * math.sin(2 * t)))
    assert m.velocity[0] == pytest.approx(math.radians(10) * 2 * math.cos(2 * t))
    assert m.effort[0] == pytest.approx(-math.radians(10) * 4 * math.sin(2 * t))
    res = set_param(node, 'reference', 'step:120')
    assert not res.successful and "bad reference 'step:120'" in res.reason


def test_unknown_or_bad_parameter_refuses_to_start(ros):
    with pytest.raises(StartupError, match="unknown parameter 'smc.gian'"):
        ros.start(SmaSlidingModeNode, **{'smc.gian': 1.0})
    with pytest.raises(StartupError, match='smc.gain.*out of range Min: 0.0, Max: 1.0'):
        ros.start(SmaSlidingModeNode, **{'smc.gain': -1.0})


def test_hardware_limit_is_read_only_and_gains_are_checked_together(ros):
    node = ros.start(SmaStressPidNode)
    assert not set_param(node, 'max_voltage', 50.0).successful
    res = set_param(node, 'pid.out_max', 50.0)
    assert not res.successful and 'amplifier range [0, 20] V' in res.reason
    assert set_param(node, 'pid.kp', 1e-6).successful
    assert node.pid.params.kp == 1e-6


def test_lockstep_first_sample_waits_the_start_timeout_then_the_deadline_applies(ros):
    """While the nodes may still be matching, the first sample is not resent early."""
    t0 = time.monotonic()
    sim = ros.start(SmaArmSim, **{'node.lockstep': True, 'node.lockstep_timeout': 0.02,
                                  'node.lockstep_start_timeout': 0.5,
                                  'node.lockstep_resends': 1, 'node.stop_time': 2e-3})
    ros.spin_for(0.2)
    assert sim.missed == 0 and sim.k == 0
    assert ros.spin_until(lambda: sim.missed > 0, timeout=10.0)
    assert time.monotonic() - t0 >= 0.5
    assert ros.spin_until(lambda: sim.finished, timeout=10.0), 'the simulator hung'
    # the first wait, its resend's, then the second sample's two at lockstep_timeout
    assert sim.k == 2 and sim.missed == 4 and sim.resent == 2


@pytest.mark.parametrize('cls', ['arm', 'plate'])
def test_lockstep_sim_without_any_controller_counts_missed_deadlines_and_finishes(ros, cls):
    from sma_levitation_ros.nodes.plate_sim import PlateSimNode
    node_cls = SmaArmSim if cls == 'arm' else PlateSimNode
    resends, samples = 2, 10
    sim = ros.start(node_cls, **{'node.lockstep': True, 'node.lockstep_timeout': 0.05,
                                 'node.lockstep_start_timeout': 0.05,
                                 'node.lockstep_resends': resends,
                                 'node.stop_time': samples * 1e-3})
    diags = ros.listen(DiagnosticArray, '/diagnostics')
    assert ros.spin_until(lambda: sim.finished, timeout=30.0), 'the simulator hung'
    # every sample: resent `resends` times, then advanced with the held command
    assert sim.k == samples and sim.commands == 0
    assert sim.missed == samples * (resends + 1) and sim.resent == samples * resends
    sim.update_diag()
    sim.diag.publish()
    assert ros.spin_until(lambda: any(
        kv.key == 'missed_deadlines' and int(kv.value) == sim.missed
        for d in diags for st in d.status for kv in st.values), timeout=3.0)

# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Each plate node in-process: inputs in, outputs and diagnostics out, parameters."""

from __future__ import annotations

import math
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
import numpy as np
import pytest
from rosgraph_msgs.msg import Clock
from rostools import RosHarness
from sensor_msgs.msg import JointState
from sma_levitation_ros.levitation.controllers import modal_lqr, one_dof
from sma_levitation_ros.levitation.model import plant_model, PlateSim
from sma_levitation_ros.levitation.params import (PlateModalLqrConfig, PlateOneDofConfig,
                                                  PlateSimConfig)
from sma_levitation_ros.nodes.parameters import StartupError
from sma_levitation_ros.nodes.plate_modal_lqr import PlateModalLqrNode
from sma_levitation_ros.nodes.plate_one_dof import PlateOneDofNode
from sma_levitation_ros.nodes.plate_sim import coil_voltage_msg, GAP_NAMES, PlateSimNode
from std_msgs.msg import Float64MultiArray, MultiArrayDimension


@pytest.fixture
def ros():
    h = RosHarness()
    yield h
    h.close()


def stamp(m) -> float:
    return m.header.stamp.sec + m.header.stamp.nanosec * 1e-9


def gaps(t: float, y, names=GAP_NAMES) -> JointState:
    m = JointState()
    m.header.stamp.sec = int(math.floor(t))
    m.header.stamp.nanosec = int(round((t - math.floor(t)) * 1e9))
    m.name = list(names)
    m.position = [float(v) for v in y[:5]]
    m.effort = [float(v) for v in y[5:]]
    return m


def core_sim() -> PlateSim:
    s = PlateSimConfig()
    return PlateSim(plant_model(s), s.amplifier, s.limits, s.sensor, s.disturbance,
                    1.0 / s.sample_rate)


def errors(diags: list, name: str) -> list:
    return [st for d in diags for st in d.status
            if st.level == DiagnosticStatus.ERROR and name in st.name]


def test_lockstep_sim_advances_one_sample_per_command_like_the_core(ros):
    sim = ros.start(PlateSimNode, **{'node.lockstep': True, 'node.autostart': False})
    meas = ros.listen(JointState, 'gap_sensors')
    modal = ros.listen(JointState, 'modal_state')
    clock = ros.listen(Clock, '/clock')
    cmd = ros.publisher(Float64MultiArray, 'coil_voltage')
    ros.wait_matched([cmd], ['gap_sensors', 'modal_state', '/clock'])
    assert sim.start()
    assert ros.spin_until(lambda: len(meas) == 1)
    core = core_sim()
    y0 = core.measure().copy()
    assert list(meas[0].name) == list(GAP_NAMES)
    assert np.array_equal(np.r_[meas[0].position, meas[0].effort], y0)
    volts = [0.1 * k * np.array([1.0, -1.0, 0.5, 0.0, 2.0]) for k in range(1, 6)]
    for k, v in enumerate(volts, start=1):
        cmd.publish(coil_voltage_msg(v))
        assert ros.spin_until(lambda: len(meas) == k + 1 and len(modal) == k + 1)
        core.step(v)
        y = core.measure()
        assert np.array_equal(np.r_[meas[-1].position, meas[-1].effort], y)   # the core's
        assert np.array_equal(np.asarray(modal[-1].position), core.modal_displacement)
        # effort: the true dynamic currents, not the measured (noisy) ones
        assert np.array_equal(np.asarray(modal[-1].effort), core.dynamic_current)
        assert not np.array_equal(np.asarray(modal[-1].effort), y[5:])
    ros.spin_for(0.2)
    assert len(meas) == 6 and len(modal) == 6            # no command, no new sample
    assert [round(stamp(m) * 1000) for m in meas] == [0, 1, 2, 3, 4, 5]
    assert [c.clock.nanosec for c in clock] == [0]     # then every 10 ms (CLOCK_PERIOD_S)
    # refused: NaN, wrong length, wrong layout -- no step, counted
    bad_layout = coil_voltage_msg(np.zeros(5))
    bad_layout.layout.dim = [MultiArrayDimension(label='unit', size=5, stride=5)]
    for bad in (coil_voltage_msg([0.0, math.nan, 0.0, 0.0, 0.0]),
                coil_voltage_msg(np.zeros(4)), bad_layout):
        n = sim.rejected
        cmd.publish(bad)                                  # (the sim keeps the newest only)
        assert ros.spin_until(lambda: sim.rejected == n + 1)
    assert sim.rejected == 3
    ros.spin_for(0.1)
    assert len(meas) == 6
    cmd.publish(coil_voltage_msg(np.full(5, 1e6)))       # clamped to the amplifier limit
    assert ros.spin_until(lambda: len(meas) == 7)
    assert np.all(sim.plant.voltage == PlateSimConfig().amplifier.max_voltage)
    assert sim.clamped == 1
    assert all(np.isfinite(np.r_[m.position, m.effort]).all() for m in meas)


def test_touchdown_is_an_event_that_stops_the_sim(ros):
    sim = ros.start(PlateSimNode, **{'node.lockstep': True, 'node.autostart': False})
    meas = ros.listen(JointState, 'gap_sensors')
    diags = ros.listen(DiagnosticArray, '/diagnostics')
    cmd = ros.publisher(Float64MultiArray, 'coil_voltage')
    ros.wait_matched([cmd], ['gap_sensors'])
    assert sim.start()              # once the probe listens: it sees the first sample
    assert ros.spin_until(lambda: len(meas) >= 1)
    pull = coil_voltage_msg(np.full(5, 100.0))           # full voltage: the plate is pulled up
    for _ in range(2000):
        n = len(meas)
        cmd.publish(pull)
        if not ros.spin_until(lambda: len(meas) > n, timeout=0.5):
            break
    assert sim.finished and sim.plant.touchdown is not None
    assert sim.plant.touchdown.kind == 'contact'
    n = len(meas)
    cmd.publish(pull)
    ros.spin_for(0.1)
    assert len(meas) == n                                 # stopped advancing
    assert ros.spin_until(lambda: any('touchdown' in st.message
                                      for st in errors(diags, 'plate_sim')), timeout=3.0)
    assert all(np.isfinite(np.r_[m.position, m.effort]).all() for m in meas)
    assert np.isfinite(sim.plant.x).all()


@pytest.mark.parametrize('fallback', ['one-dof', 'bias'])
def test_realtime_sim_without_commands_holds_the_plate_only_with_its_fallback(ros, fallback):
    # no controller at all, the shipped disturbance: the command is stale from the start
    sim = ros.start(PlateSimNode, fallback=fallback)
    diags = ros.listen(DiagnosticArray, '/diagnostics')
    assert ros.spin_until(lambda: sim.k >= 1500 or sim.finished, timeout=20.0)
    assert sim.in_fallback and sim.stale_spells == 1
    assert ros.spin_until(lambda: any('command stale' in st.message
                                      for st in errors(diags, 'plate_sim')), timeout=3.0)
    if fallback == 'bias':          # open loop the plate is unstable: it touches down
        assert sim.finished and sim.plant.touchdown is not None
        assert sim.plant.touchdown.time < 0.5 and sim.fallback_samples == 0
        return
    assert not sim.finished and sim.plant.touchdown is None
    assert sim.fallback_samples == sim.k
    z = sim.plant.gaps - sim.plant.model.magnet.nominal_gap
    assert np.abs(z).max() < 0.5e-3                      # held near the equilibrium
    # a command hands the plate back; stale again 20 ms later: a second spell
    cmd = ros.publisher(Float64MultiArray, 'coil_voltage')
    ros.wait_matched([cmd], [])
    cmd.publish(coil_voltage_msg(sim.command.copy()))
    assert ros.spin_until(lambda: sim.commands == 1 and sim.stale_spells == 2, timeout=5.0)
    assert sim.plant.touchdown is None


@pytest.mark.parametrize('cls, cfg_cls, factory', [
    (PlateModalLqrNode, PlateModalLqrConfig, modal_lqr),
    (PlateOneDofNode, PlateOneDofConfig, one_dof)])
def test_controller_node_is_the_core_controller(ros, cls, cfg_cls, factory):
    node = ros.start(cls, **{'loop.lockstep': True})
    out = ros.listen(Float64MultiArray, 'coil_voltage')
    pub = ros.publisher(JointState, 'gap_sensors')
    ros.wait_matched([pub], ['coil_voltage'])
    core = factory(cfg_cls())
    rng = np.random.default_rng(7)
    ys = [np.r_[rng.normal(0.0, 1e-4, 5), rng.normal(0.0, 1e-2, 5)] for _ in range(4)]
    ys.append(np.r_[np.full(5, -4e-3), np.zeros(5)])     # far off: saturates, clamped
    for k, y in enumerate(ys):
        pub.publish(gaps(k * 1e-3, y))
        assert ros.spin_until(lambda: len(out) == k + 1)
        want = core.update(y).copy()
        assert np.array_equal(np.asarray(out[-1].data), want)
        assert out[-1].layout.dim[0].label == 'coil' and out[-1].layout.dim[0].size == 5
    assert core.saturated
    bias = node.ctrl.v_max - cfg_cls().max_voltage
    total = np.asarray(out[-1].data) - bias
    assert np.all(np.abs(total) <= cfg_cls().max_voltage + 1e-9)
    # refused: NaN, unknown name, wrong length; a resent stamp is not computed twice
    y = ys[0]
    nan = y.copy()
    nan[3] = math.nan
    short = gaps(0.010, y)
    short.effort = short.effort[:4]
    for bad in (gaps(0.010, nan), gaps(0.010, y, names=('gap_1', 'gap_2', 'gap_3', 'gap_4',
                                                        'gap_9')), short,
                gaps(4e-3, y)):
        n = node.rejected + node.repeated
        pub.publish(bad)
        assert ros.spin_until(lambda: node.rejected + node.repeated == n + 1)
    assert node.rejected == 3 and node.repeated == 1
    ros.spin_for(0.1)
    assert len(out) == len(ys)                            # the last good output stands
    # names in another order are read by name
    pub.publish(gaps(0.011, y[[4, 3, 2, 1, 0, 9, 8, 7, 6, 5]],
                     names=tuple(reversed(GAP_NAMES))))
    assert ros.spin_until(lambda: len(out) == len(ys) + 1)
    assert np.array_equal(np.asarray(out[-1].data), core.update(y))
    assert all(np.isfinite(m.data).all() for m in out)


def test_controller_stops_commanding_on_stale_input_and_recovers(ros):
    node = ros.start(PlateModalLqrNode, **{'loop.input_timeout': 0.2})
    out = ros.listen(Float64MultiArray, 'coil_voltage')
    diags = ros.listen(DiagnosticArray, '/diagnostics')
    pub = ros.publisher(JointState, 'gap_sensors')
    ros.wait_matched([pub], ['coil_voltage'])

    def driving() -> bool:
        return not node.safe and bool(out) and np.abs(out[-1].data).max() > 1e-3

    def feed_until(cond) -> bool:       # fresh input every few ms until cond() (or 10 s)
        deadline = time.monotonic() + 10.0
        while not cond() and time.monotonic() < deadline:
            t = node.get_clock().now().nanoseconds * 1e-9
            pub.publish(gaps(t, np.r_[np.full(5, 1e-4), np.zeros(5)]))
            ros.spin_for(0.002)
        return cond()
    assert feed_until(driving)
    diags.clear()                                         # (it starts safe: no input yet)
    # input stops: stale -> no command at all (the amplifiers' timeout takes over), ERROR
    assert ros.spin_until(lambda: node.safe, timeout=5.0)
    assert ros.spin_until(lambda: any('stale' in st.message
                                      for st in errors(diags, 'plate_modal_lqr')), timeout=3.0)
    n = len(out)
    ros.spin_for(0.3)
    assert len(out) == n
    assert feed_until(driving)                            # fresh input: recovers
    ros.spin_for(0.1)                   # the samples still in flight land (< input_timeout)
    # a sample stamped further ahead than loop.max_clock_offset (5 s) is refused
    n, rejected = len(out), node.rejected
    pub.publish(gaps(node.get_clock().now().nanoseconds * 1e-9 + 60.0, np.zeros(10)))
    assert ros.spin_until(lambda: node.rejected == rejected + 1)
    ros.spin_for(0.05)
    assert len(out) == n


def test_unknown_parameter_refuses_to_start(ros):
    with pytest.raises(StartupError, match="unknown parameter 'lqr.qq'"):
        ros.start(PlateModalLqrNode, **{'lqr.qq': 1.0})
    with pytest.raises(StartupError, match="unknown parameter 'node.lockstp'"):
        ros.start(PlateSimNode, **{'node.lockstp': True})
    with pytest.raises(StartupError, match='loop.input_timeout'):
        ros.start(PlateOneDofNode, **{'loop.input_timeout': -1.0})

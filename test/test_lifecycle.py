# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
The lifecycle of the controller and estimator nodes (nodes/lifecycle.py), in-process.

For each lifecycle executable: unconfigured with ``autostart: false`` (no topics, no
parameters but ``autostart`` and rclpy's); configure creates what the interface table
lists, and a bad value fails it with the reason; activate turns the output on, deactivate
commands the safe output once and ignores inputs; cleanup releases everything and a
second configure reads the parameters again; shutdown from active releases everything;
``autostart: true`` (the default) is a plain node as before. Inputs go to the nodes'
subscription callbacks directly (as the fuzz tests do), outputs come over DDS.
"""

from __future__ import annotations

import importlib
import math
import os
from pathlib import Path
import signal
import subprocess
import sys
from typing import Any, Callable

from diagnostic_msgs.msg import DiagnosticArray
from lifecycle_msgs.srv import ChangeState, GetState
import numpy as np
import pytest
from rclpy.lifecycle import TransitionCallbackReturn
from rclpy.parameter import Parameter
from rostools import NS, RosHarness
from sensor_msgs.msg import FluidPressure, JointState, Temperature
from sma_levitation_ros import interfaces as itf
from sma_levitation_ros.nodes.parameters import StartupError
from sma_levitation_ros.nodes.plate_sim import GAP_NAMES
from std_msgs.msg import Float64, Float64MultiArray

ROOT = Path(__file__).resolve().parents[1]
SUCCESS = TransitionCallbackReturn.SUCCESS
BUILTIN_TOPICS = frozenset({'/parameter_events', '/rosout'})
MANAGED = {e.name: e for e in itf.EXECUTABLES if e.lifecycle}
VOLTAGE_NODES = ('sma_stress_pid', 'sma_position_pid', 'sma_excitation')
#: per node, what a signal test adds to ``ros2 run``: a programme that starts at 5 V
RUN_ARGS = {'sma_excitation': ['-p', 'programme:=steps:5@100']}
#: a valid override every lifecycle node takes; configure must read it again each time
TIMEOUT = 0.3


@pytest.fixture
def ros():
    h = RosHarness()
    yield h
    h.close()


def _stamp(m: Any, t: float) -> Any:
    m.header.stamp.sec = int(math.floor(t))
    m.header.stamp.nanosec = int(round((t - math.floor(t)) * 1e9))
    return m


def joint(t: float, pos: float, vel: float = 0.0, acc: float = 0.0) -> JointState:
    return _stamp(JointState(name=['arm'], position=[pos], velocity=[vel], effort=[acc]), t)


def pressure(t: float, value: float) -> FluidPressure:
    return _stamp(FluidPressure(fluid_pressure=value), t)


def named(t: float, names: tuple[str, ...], value: float) -> JointState:
    return _stamp(JointState(name=list(names), effort=[value] * len(names)), t)


def temperature(t: float, value: float) -> Temperature:
    return _stamp(Temperature(temperature=value), t)


def gaps(t: float) -> JointState:
    return _stamp(JointState(name=list(GAP_NAMES), position=[1e-4] * 5, effort=[0.0] * 5), t)


#: executable -> (output topic, its type, inputs of one lockstep sample at t)
CASES: dict[str, tuple[str, Any, Callable[[float], list[tuple[str, Any]]]]] = {
    'sma_ekf': ('state_estimate', JointState,
                lambda t: [('wire_voltage', Float64(data=1.0)),
                           ('joint_states', joint(t, 0.01))]),
    'sma_sliding_mode': ('stress_setpoint', FluidPressure,
                         lambda t: [('state_estimate', joint(t, 0.0)),
                                    ('heating_limit', named(t, ('approach', 'hold'), 20.0)),
                                    ('angle_setpoint', joint(t, 0.1))]),
    'sma_stress_pid': ('wire_voltage', Float64,
                       lambda t: [('stress_setpoint', pressure(t, 200e6)),
                                  ('voltage_limit', named(t, ('limit',), 20.0)),
                                  ('stress_estimate', pressure(t, 170e6))]),
    'sma_position_pid': ('wire_voltage', Float64,
                         lambda t: [('joint_states', joint(t, 0.0)),
                                    ('angle_setpoint', joint(t, 0.5))]),
    'sma_excitation': ('wire_voltage', Float64,
                       lambda t: [('joint_states', joint(t, 0.01)),
                                  ('temperature_estimate', temperature(t, 30.0))]),
    'plate_modal_lqr': ('coil_voltage', Float64MultiArray, lambda t: [('gap_sensors', gaps(t))]),
    'plate_one_dof': ('coil_voltage', Float64MultiArray, lambda t: [('gap_sensors', gaps(t))]),
}


def start(ros: RosHarness, name: str, **params: Any) -> Any:
    exe = MANAGED[name]
    cls = getattr(importlib.import_module(exe.module), exe.node_class)
    return ros.start(cls, **params)


def endpoints(node: Any) -> list[tuple[str, str]]:
    """Return the node's own publishers and subscriptions (direction, topic), sorted."""
    return sorted([(itf.PUB, p.topic_name) for p in node.publishers
                   if p.topic_name not in BUILTIN_TOPICS]
                  + [(itf.SUB, s.topic_name) for s in node.subscriptions
                     if s.topic_name not in BUILTIN_TOPICS])


def documented_endpoints(name: str) -> list[tuple[str, str]]:
    return sorted((e.direction, itf.resolve(e.topic, NS))
                  for e in itf.endpoints(MANAGED[name], lockstep=True, use_sim_time=False))


def parameters(node: Any) -> set[str]:
    return set(node.list_parameters([], 0).names)


def assert_released(node: Any, name: str) -> None:
    assert endpoints(node) == [], f'{name}: endpoints left'
    assert parameters(node) == (set(itf.BUILTIN_PARAMETERS)
                                | itf.lifecycle_parameter_names(MANAGED[name]))


def assert_configured(node: Any, name: str) -> None:
    assert endpoints(node) == documented_endpoints(name)
    assert parameters(node) == itf.parameter_names(MANAGED[name], NS, lockstep=True,
                                                   use_sim_time=False)
    assert node.get_parameter('loop.input_timeout').value == TIMEOUT


def feed(node: Any, name: str, t: float) -> None:
    """Hand one sample's inputs to the node's subscription callbacks."""
    subs = {s.topic_name.rsplit('/', 1)[-1]: s for s in node.subscriptions}
    for topic, msg in CASES[name][2](t):
        subs[topic].callback(msg)


def listen_output(ros: RosHarness, name: str) -> list[Any]:
    topic, msg_type, _ = CASES[name]
    got = ros.listen(msg_type, topic)
    assert ros.spin_until(lambda: ros.probe.count_publishers(f'{NS}/{topic}') > 0)
    assert ros.spin_until(lambda: ros.probe.count_subscribers(f'{NS}/{topic}') > 0)
    return got


def test_every_controller_and_estimator_is_managed():
    assert sorted(MANAGED) == sorted(CASES)
    assert not any(e.lifecycle for e in itf.EXECUTABLES
                   if e.name in ('sma_arm_sim', 'plate_sim', 'sma_setpoint'))


@pytest.mark.parametrize('name', sorted(CASES))
def test_transitions(ros, name):
    node = start(ros, name, autostart=False, **{'loop.lockstep': True,
                                                'loop.input_timeout': TIMEOUT})
    assert node.lifecycle_state == 'unconfigured'
    assert not node.get_parameter('autostart').value
    assert node.describe_parameter('autostart').read_only
    assert_released(node, name)

    # configure: parameters and topics, but no output yet
    assert node.trigger_configure() == SUCCESS
    assert node.lifecycle_state == 'inactive'
    assert_configured(node, name)
    out = listen_output(ros, name)
    feed(node, name, 0.01)
    ros.spin_for(0.1)
    assert out == [] and node.input_stats.ignored > 0

    # activate: output on valid input
    assert node.trigger_activate() == SUCCESS
    assert node.lifecycle_state == 'active'
    feed(node, name, 0.02)
    assert ros.spin_until(lambda: len(out) == 1)

    # deactivate: the safe output once, then nothing on further input
    diags = ros.listen(DiagnosticArray, '/diagnostics')
    assert node.trigger_deactivate() == SUCCESS
    assert node.lifecycle_state == 'inactive'
    if name in VOLTAGE_NODES:
        assert ros.spin_until(lambda: len(out) == 2)
        assert out[-1].data == 0.0
    ignored = node.input_stats.ignored
    feed(node, name, 0.03)
    ros.spin_for(0.2)
    assert len(out) == (2 if name in VOLTAGE_NODES else 1)
    assert node.input_stats.ignored > ignored
    node.diag.publish()             # diagnostics go on, and say the node is inactive
    assert ros.spin_until(lambda: any(
        st.hardware_id == name and {kv.key: kv.value for kv in st.values}.get(
            'lifecycle_state') == 'inactive' for d in diags for st in d.status))

    # activate again: starts fresh (output on the next sample)
    assert node.trigger_activate() == SUCCESS
    feed(node, name, 0.04)
    assert ros.spin_until(lambda: len(out) == (3 if name in VOLTAGE_NODES else 2))
    assert node.trigger_deactivate() == SUCCESS

    # cleanup: topics and parameters gone; configure again reads the parameters again
    live = [s.name for s in itf.specs(MANAGED[name].config)
            if MANAGED[name].is_live(s.name) and not s.read_only and s.type is float]
    if live:
        value = node.get_parameter(live[0]).value
        assert node.set_parameters([Parameter(live[0], value=value * 2 + 1.0)])[0].successful
    assert node.trigger_cleanup() == SUCCESS
    assert node.lifecycle_state == 'unconfigured'
    assert_released(node, name)
    assert node.trigger_configure() == SUCCESS
    assert_configured(node, name)
    if live:
        assert node.get_parameter(live[0]).value == value    # the override/default again
    assert node.trigger_activate() == SUCCESS
    n = len(out)
    feed(node, name, 0.05)
    assert ros.spin_until(lambda: len(out) == n + 1)


@pytest.mark.parametrize('name', sorted(CASES))
def test_bad_value_fails_configure_and_leaves_the_node_unconfigured(ros, name):
    node = start(ros, name, autostart=False, **{'loop.input_timeout': -1.0})
    assert node.trigger_configure() != SUCCESS
    assert node.lifecycle_state == 'unconfigured'
    assert 'loop.input_timeout' in node.configure_error
    assert_released(node, name)
    with pytest.raises(StartupError, match='loop.input_timeout'):    # autostart: says why
        start(ros, name, **{'loop.input_timeout': -1.0})


@pytest.mark.parametrize('name', sorted(CASES))
def test_shutdown_from_active_releases_everything(ros, name):
    node = start(ros, name, **{'loop.lockstep': True, 'loop.input_timeout': TIMEOUT})
    assert node.lifecycle_state == 'active'         # autostart: a plain node, as before
    assert_configured(node, name)
    out = listen_output(ros, name)
    feed(node, name, 0.01)
    assert ros.spin_until(lambda: len(out) == 1)
    assert node.trigger_shutdown() == SUCCESS
    assert node.lifecycle_state == 'finalized'
    if name in VOLTAGE_NODES:                        # 0 V before going
        assert ros.spin_until(lambda: len(out) == 2) and out[-1].data == 0.0
    assert_released(node, name)


def test_deactivated_voltage_node_stays_silent_in_real_time(ros):
    """Real time: the stale-input watchdog (0 V every 10 ms) is off while inactive."""
    node = start(ros, 'sma_stress_pid', **{'loop.input_timeout': 0.05})
    out = listen_output(ros, 'sma_stress_pid')
    assert ros.spin_until(lambda: len(out) >= 3)     # no inputs: the watchdog's 0 V
    assert node.trigger_deactivate() == SUCCESS
    ros.spin_for(0.1)
    n = len(out)
    ros.spin_for(0.3)
    assert len(out) == n and out[-1].data == 0.0
    assert node.trigger_activate() == SUCCESS
    assert ros.spin_until(lambda: len(out) > n)      # the watchdog again


def test_lifecycle_services_drive_the_node(ros):
    """What ``ros2 lifecycle get/set`` does: the ~/get_state and ~/change_state services."""
    node = start(ros, 'plate_one_dof', autostart=False)
    base = f'{NS}/plate_one_dof'
    get = ros.probe.create_client(GetState, f'{base}/get_state')
    change = ros.probe.create_client(ChangeState, f'{base}/change_state')
    assert ros.spin_until(lambda: get.service_is_ready() and change.service_is_ready())

    def call(client: Any, request: Any) -> Any:
        future = client.call_async(request)
        assert ros.spin_until(future.done)
        return future.result()
    assert call(get, GetState.Request()).current_state.label == 'unconfigured'
    for label, state in (('configure', 'inactive'), ('activate', 'active'),
                         ('deactivate', 'inactive'), ('cleanup', 'unconfigured')):
        request = ChangeState.Request()
        request.transition.label = label
        assert call(change, request).success, label
        assert call(get, GetState.Request()).current_state.label == state == (
            node.lifecycle_state)
    assert ros.spin_until(lambda: ros.probe.count_publishers(f'{base}/transition_event') > 0)


def test_ros2_run_with_a_bad_value_exits_2_with_one_line():
    env = dict(os.environ)
    proc = subprocess.run(
        [sys.executable, '-m', 'sma_levitation_ros.nodes.sma_stress_pid', '--ros-args',
         '-p', 'loop.input_timeout:=-1.0'],
        cwd=ROOT, env=env, capture_output=True, text=True, timeout=60, check=False)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('error: sma_stress_pid: '), lines
    assert 'loop.input_timeout' in lines[0]


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM], ids=['SIGINT', 'SIGTERM'])
@pytest.mark.parametrize('name', VOLTAGE_NODES)
def test_a_stop_signal_leaves_the_safe_output_behind(ros, name, sig):
    """``ros2 run`` then Ctrl-C (or a SIGTERM): the last command is 0 V, sent once; exit 0."""
    topic, msg_type, inputs = CASES[name]
    got = ros.listen(msg_type, topic)
    pubs = {t: ros.publisher(type(m), t) for t, m in inputs(0.0)}
    proc = subprocess.Popen(
        [sys.executable, '-m', MANAGED[name].module, '--ros-args', '-r', f'__ns:={NS}',
         '-p', 'loop.lockstep:=true', *RUN_ARGS.get(name, [])],
        cwd=ROOT, env=dict(os.environ), stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
        text=True)
    try:
        ros.wait_matched(list(pubs.values()), [f'{NS}/{topic}'], timeout=30.0)
        clock = iter(range(1, 10**6))

        def commanding() -> bool:
            t = 0.01 * next(clock)
            for tp, msg in inputs(t):
                pubs[tp].publish(msg)
            return any(abs(m.data) > 0.1 for m in got)
        assert ros.spin_until(commanding, timeout=20.0), f'{name} never commanded a voltage'
        ros.spin_for(0.1)
        before = len(got)
        proc.send_signal(sig)
        out, _ = proc.communicate(timeout=20.0)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 0, out
    assert ros.spin_until(lambda: len(got) > before and got[-1].data == 0.0, timeout=5.0), (
        [m.data for m in got[before:]], out)
    ros.spin_for(0.2)
    after = [m.data for m in got[before:]]
    assert after[-1] == 0.0 and after.count(0.0) == 1, after
    assert f'{signal.Signals(sig).name}: shutting down from active' in out
    assert 'deactivated: commanded 0 V' in out


def test_plate_controller_restarts_its_estimator_on_activate(ros):
    node = start(ros, 'plate_modal_lqr', **{'loop.lockstep': True})
    for k in range(5):
        node._on_gaps(gaps(0.01 * (k + 1)))
    assert np.abs(node.ctrl.x_est).max() > 0
    assert node.trigger_deactivate() == SUCCESS and node.safe
    assert node.trigger_activate() == SUCCESS
    assert np.abs(node.ctrl.x_est).max() == 0 and node.t_done == -math.inf


def _status_after_slow_input(ros, node, topic: str, make, n: int):
    """Publish ``n`` messages ``make()`` on ``topic`` at about 100 Hz; return the node's status."""
    from diagnostic_msgs.msg import DiagnosticArray
    diags = ros.listen(DiagnosticArray, '/diagnostics')
    pub = ros.publisher(type(make()), topic)
    ros.wait_matched([pub], [])

    def send() -> None:
        m = make()
        m.header.stamp = node.get_clock().now().to_msg()
        pub.publish(m)
        ros.spin_for(0.01)
    send()
    # the input is fresh now: the stale spell before it (and its ERROR) is over, whenever
    # the node's own 1 Hz update would have noticed
    node.update_diagnostics()
    node.diag.publish()                  # the rate window starts here
    for _ in range(n):
        send()
    node.update_diagnostics()                  # the level of the window itself
    diags.clear()
    node.diag.publish()
    assert ros.spin_until(lambda: bool(diags))
    # the first in is this one (or a 1 Hz status sent during the input): the node's own
    # status may land after it, over a window with no input at all
    return [s for d in diags for s in d.status if s.hardware_id == node.get_name()][0]


def test_diagnostics_carry_input_rates_and_warn_below_the_expected_rate(ros):
    from diagnostic_msgs.msg import DiagnosticStatus
    from sensor_msgs.msg import JointState
    from sma_levitation_ros.nodes.plate_modal_lqr import PlateModalLqrNode
    from sma_levitation_ros.nodes.plate_sim import GAP_NAMES
    node = ros.start(PlateModalLqrNode, **{'loop.input_timeout': 1.0})
    assert node.input_stats.expected_rate == 1000.0
    # about 100 Hz, far below the expected 1 kHz
    st = _status_after_slow_input(ros, node, 'gap_sensors', lambda: JointState(
        name=list(GAP_NAMES), position=[0.0] * 5, effort=[0.0] * 5), 20)
    values = {kv.key: kv.value for kv in st.values}
    rate = float(values['input_rate_hz.gap_sensors'])
    assert 0.0 < rate < 200.0
    assert st.level == DiagnosticStatus.WARN and 'expected 1000 Hz' in st.message


def test_sma_nodes_check_the_rate_of_their_per_sample_input_only(ros):
    from diagnostic_msgs.msg import DiagnosticStatus
    from sensor_msgs.msg import JointState
    from sma_levitation_ros.nodes.sma_sliding_mode import SmaSlidingModeNode
    node = ros.start(SmaSlidingModeNode, **{'loop.expected_rate': 500.0,
                                            'use_heating_limit': False,
                                            'loop.input_timeout': 1.0})
    assert node.input_stats.expected_rate == 500.0
    assert node.input_stats.checked == ('state_estimate',)
    # a set-point, so that the node computes (and its status is OK but for the rate)
    setpoint = ros.publisher(JointState, 'angle_setpoint')
    ros.wait_matched([setpoint], [])
    sp = JointState(name=['arm'], position=[0.5], velocity=[0.0], effort=[0.0])
    sp.header.stamp = node.get_clock().now().to_msg()
    setpoint.publish(sp)
    assert ros.spin_until(lambda: node.inputs.secondary is not None)
    # about 100 Hz, below 90 % of 500 Hz
    st = _status_after_slow_input(ros, node, 'state_estimate', lambda: JointState(
        name=['arm'], position=[0.1], velocity=[0.0]), 10)
    assert st.level == DiagnosticStatus.WARN and 'state_estimate' in st.message
    # lockstep runs as fast as it can: no expected rate
    lock = ros.start(SmaSlidingModeNode, **{'loop.lockstep': True})
    assert lock.input_stats.expected_rate is None

# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
What the node layer relies on rclpy for beyond its public API, checked against rclpy.

- nodes/rclpy_compat.py: the parameter overrides a node was given (constructor,
  ``-p``, params file), undeclaring a read-only parameter and taking a held message
  without an executor; an rclpy that renames what they use makes these tests fail,
  and the functions raise rather than return nothing.
- The lifecycle state ManagedNode tracks from its own transitions equals the state
  rclpy's state machine reports on ``~/get_state``, on every path: success, a
  configure that fails (a bad value) and one that errors (a bug).
"""

from __future__ import annotations

from typing import Any

from lifecycle_msgs.srv import GetState
import pytest
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.duration import Duration
from rclpy.exceptions import ParameterNotDeclaredException
from rclpy.lifecycle import TransitionCallbackReturn
from rclpy.node import Node
from rclpy.parameter import Parameter
from rostools import NS, qos_reliable, RosHarness
from sma_levitation_ros.nodes import rclpy_compat
from sma_levitation_ros.nodes.plate_one_dof import PlateOneDofNode
from sma_levitation_ros.nodes.sma_position_pid import SmaPositionPidNode
from sma_levitation_ros.nodes.sma_stress_pid import SmaStressPidNode
from std_msgs.msg import Int32


@pytest.fixture
def ros():
    h = RosHarness()
    yield h
    h.close()


def test_parameter_overrides_come_from_every_source(ros, tmp_path):
    params = tmp_path / 'p.yaml'
    params.write_text('/**/compat:\n  ros__parameters:\n    from_file: 3\n')
    node = Node('compat', context=ros.context, namespace=NS,
                parameter_overrides=[Parameter('from_ctor', value=1.5)],
                cli_args=['--ros-args', '-p', 'from_cli:=true', '--params-file', str(params)])
    try:
        got = {k: p.value for k, p in rclpy_compat.parameter_overrides(node).items()}
        assert got == {'from_ctor': 1.5, 'from_cli': True, 'from_file': 3}
    finally:
        node.destroy_node()


def test_undeclare_removes_read_only_and_plain_parameters(ros):
    node = Node('compat', context=ros.context, namespace=NS,
                parameter_overrides=[Parameter('limit', value=7.0)])
    try:
        node.declare_parameter('limit', 1.0, ParameterDescriptor(read_only=True))
        node.declare_parameter('gain', 2.0)
        assert node.get_parameter('limit').value == 7.0
        for name in ('limit', 'gain'):
            rclpy_compat.undeclare_parameter(node, name)
            assert not node.has_parameter(name)
            assert name not in node.list_parameters([], 0).names
        with pytest.raises(ParameterNotDeclaredException):
            rclpy_compat.undeclare_parameter(node, 'gain')
        # declared again: the override again, read-only again
        assert node.declare_parameter('limit', 1.0,
                                      ParameterDescriptor(read_only=True)).value == 7.0
        assert node.describe_parameter('limit').read_only
    finally:
        node.destroy_node()


def test_a_missing_private_member_raises_instead_of_passing(ros):
    node = Node('compat', context=ros.context, namespace=NS)
    try:
        del node._parameter_overrides          # what an rclpy that renamed it looks like
        with pytest.raises(rclpy_compat.RclpyCompatError, match='_parameter_overrides'):
            rclpy_compat.parameter_overrides(node)
    finally:
        node.destroy_node()


def test_take_returns_what_a_subscription_holds(ros):
    got: list[bytes] = []
    sub = ros.probe.create_subscription(Int32, 'held', got.append, qos_reliable(10), raw=True)
    pub = ros.probe.create_publisher(Int32, 'held', qos_reliable(10))
    assert ros.spin_until(lambda: pub.get_subscription_count() > 0)
    ros.executor.remove_node(ros.probe)            # nothing takes it but the test
    pub.publish(Int32(data=7))
    assert pub.wait_for_all_acked(Duration(seconds=5.0))
    raw = rclpy_compat.take(sub)
    assert isinstance(raw, bytes) and raw[-4:] == (7).to_bytes(4, 'little')
    assert rclpy_compat.take(sub) is None and got == []


def _rcl_state(ros: RosHarness, node: Any) -> str:
    client = ros.probe.create_client(GetState, f'{NS}/{node.get_name()}/get_state')
    assert ros.spin_until(client.service_is_ready)
    future = client.call_async(GetState.Request())
    assert ros.spin_until(future.done)
    ros.probe.destroy_client(client)
    return future.result().current_state.label


def test_tracked_state_is_rclpys_on_every_path(ros, monkeypatch):
    node = ros.start(PlateOneDofNode, autostart=False)
    steps = (node.trigger_configure, node.trigger_activate, node.trigger_deactivate,
             node.trigger_activate, node.trigger_shutdown)
    for step in steps:
        assert step() == TransitionCallbackReturn.SUCCESS
        assert node.lifecycle_state == _rcl_state(ros, node)
    assert node.lifecycle_state == 'finalized'

    bad = ros.start(SmaStressPidNode, autostart=False, **{'loop.input_timeout': -1.0})
    assert bad.trigger_configure() == TransitionCallbackReturn.FAILURE
    assert bad.lifecycle_state == _rcl_state(ros, bad) == 'unconfigured'

    buggy = ros.start(SmaPositionPidNode, autostart=False)   # (one node per name)

    def bug(*_: Any) -> None:
        raise ZeroDivisionError('a bug')
    monkeypatch.setattr(buggy, 'configure_inputs', bug)
    assert buggy.trigger_configure() == TransitionCallbackReturn.ERROR
    assert buggy.lifecycle_state == _rcl_state(ros, buggy) == 'unconfigured'
    assert 'ZeroDivisionError' in buggy.configure_error
    assert buggy.endpoints is None and buggy.params is None      # nothing left behind
    monkeypatch.undo()
    assert buggy.trigger_configure() == TransitionCallbackReturn.SUCCESS
    assert buggy.lifecycle_state == _rcl_state(ros, buggy) == 'inactive'

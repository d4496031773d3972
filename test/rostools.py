# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""In-process node tests: one private context, the nodes under test and a probe node."""

from __future__ import annotations

import math
import time
from typing import Any, Callable

import numpy as np
import rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import FluidPressure, Temperature
from sma_levitation_ros.nodes.lifecycle import ManagedNode
from sma_levitation_ros.nodes.stamps import sec_to_stamp


NS = '/test'


def qos_reliable(depth: int) -> QoSProfile:
    """Reliable keep-last ``depth``: the probe's endpoints."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE)


class RosHarness:
    """Nodes of one test in their own context, spun by one executor."""

    def __init__(self) -> None:
        """Init a private context with a probe node in namespace /test."""
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.executor = rclpy.executors.SingleThreadedExecutor(context=self.context)
        self.nodes: list[Node] = []
        self.probe = Node('probe', namespace=NS, context=self.context)
        self.executor.add_node(self.probe)

    def start(self, cls: type, **params: Any) -> Any:
        """
        Build a node class in namespace /test with parameter overrides, as ``run_node`` does.

        A lifecycle node then autostarts (configured and active unless ``autostart``
        is false); a StartupError propagates and the node is destroyed.
        """
        overrides = [Parameter(k, value=v) for k, v in params.items()]
        return self.adopt(cls(context=self.context, namespace=NS,
                              parameter_overrides=overrides))

    def adopt(self, node: Any) -> Any:
        """Autostart a lifecycle node as ``run_node`` does, then spin it with the others."""
        if isinstance(node, ManagedNode):
            try:
                node.autostart()
            except Exception:
                node.destroy_node()
                raise
        self.executor.add_node(node)
        self.nodes.append(node)
        return node

    def publisher(self, msg_type: Any, topic: str) -> Any:
        """Create a probe publisher: reliable, transient-local (as the nodes'), depth 10."""
        qos = qos_reliable(10)
        qos.durability = DurabilityPolicy.TRANSIENT_LOCAL
        return self.probe.create_publisher(msg_type, topic, qos)

    def listen(self, msg_type: Any, topic: str) -> list[Any]:
        """Collect every message received on ``topic`` from now on."""
        got: list[Any] = []
        self.probe.create_subscription(msg_type, topic, got.append, qos_reliable(100))
        return got

    def spin_until(self, cond: Callable[[], bool], timeout: float = 10.0) -> bool:
        """Spin until ``cond()`` holds or ``timeout`` (s) passes; returns ``cond()``."""
        return spin_until(self.executor, cond, timeout)

    def spin_for(self, seconds: float) -> None:
        """Spin for a while (to show that something does NOT happen)."""
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.01)

    def wait_matched(self, pubs: list[Any], subs_topics: list[str], timeout: float = 10.0
                     ) -> None:
        """Until the probe's publishers reach a subscriber and its topics have publishers."""
        ok = self.spin_until(
            lambda: all(p.get_subscription_count() > 0 for p in pubs)
            and all(self.probe.count_publishers(t) > 0 for t in subs_topics), timeout)
        assert ok, 'graph did not form'

    def close(self) -> None:
        """Destroy every node and the context."""
        self.executor.shutdown()
        for node in self.nodes:
            node.destroy_node()
        self.probe.destroy_node()
        rclpy.try_shutdown(context=self.context)


def spin_until(executor: Any, cond: Callable[[], bool], timeout: float) -> bool:
    """Spin ``executor`` until ``cond()`` holds or ``timeout`` (s) passes; return ``cond()``."""
    deadline = time.monotonic() + timeout
    while not cond():
        if time.monotonic() > deadline:
            return False
        executor.spin_once(timeout_sec=0.01)
    return True


def pressure_msg(t: float, value: float) -> FluidPressure:
    """Return a FluidPressure of ``value`` (Pa) stamped ``t`` (s)."""
    m = FluidPressure(fluid_pressure=value)
    sec_to_stamp(t, m.header.stamp)
    return m


def temperature_msg(t: float, value: float) -> Temperature:
    """Return a Temperature of ``value`` (degC) stamped ``t`` (s)."""
    m = Temperature(temperature=value)
    sec_to_stamp(t, m.header.stamp)
    return m


def set_param(node: Node, name: str, value: Any) -> Any:
    """Set one parameter through the node's own API; returns the SetParametersResult."""
    return node.set_parameters([Parameter(name, value=value)])[0]


def non_finite(value: Any, path: str, bad: list[str]) -> None:
    """Append to ``bad`` the path of each non-finite float (or 'nan'/'inf' text) in a message."""
    if isinstance(value, float):
        if not math.isfinite(value):
            bad.append(path)
    elif isinstance(value, str):
        if value.strip().lower() in ('nan', 'inf', '-inf', '+inf'):
            bad.append(f'{path}={value!r}')
    elif hasattr(value, 'get_fields_and_field_types'):
        for name in value.get_fields_and_field_types():
            non_finite(getattr(value, name), f'{path}.{name}', bad)
    elif isinstance(value, (list, tuple, np.ndarray)) or type(value).__name__ == 'array':
        for i, v in enumerate(value):
            non_finite(float(v) if isinstance(v, (np.floating, float)) else v,
                       f'{path}[{i}]', bad)


def runner_spec(system: str, controller: str, lockstep: bool, duration: float, out: Any,
                monkeypatch: Any, compose: bool = False) -> Any:
    """
    Return the LoopSpec ``sma-levitation run SYSTEM --engine ros`` builds; nothing runs.

    The shipped config, a 40 deg step for the arm (open-loop: the shipped voltage
    programme), no tilt for the plate; ``out`` gets the params file the nodes would read.
    """
    from sma_levitation_ros.engine import plate_ros, sma_ros
    from sma_levitation_ros.levitation.config import load_plate_config
    from sma_levitation_ros.sma.config import load_sma_config

    captured = {}

    class Captured(Exception):
        pass

    def capture(spec: Any, stats: Any) -> None:
        captured['spec'] = spec
        raise Captured
    engine = sma_ros if system == 'sma' else plate_ros
    monkeypatch.setattr(engine, 'run_loop', capture)
    try:
        if system == 'sma':
            cfg = load_sma_config()
            spec = cfg.excitation.programme if controller == 'open-loop' else 'step:40'
            sma_ros.run_sma_ros(cfg, spec, controller, duration, out,
                                realtime=not lockstep, compose=compose)
        else:
            plate_ros.run_plate_ros(load_plate_config(), controller, None, duration, out,
                                    realtime=not lockstep)
    except Captured:
        return captured['spec']
    raise AssertionError('the runner did not reach run_loop')

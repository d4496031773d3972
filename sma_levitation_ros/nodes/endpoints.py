# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
The publishers, subscriptions and timers of one owner, with the interface table's QoS.

A lifecycle node makes one :class:`Endpoints` per configuration and destroys it on
cleanup; a plain node makes one for its lifetime. Every endpoint must be in the node's
entry of the interface table (:mod:`sma_levitation_ros.interfaces`), which gives its QoS.
"""

from __future__ import annotations

import time
from typing import Any, Callable

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.subscription import Subscription
from rclpy.timer import Timer

from .diagnostics import Diagnostics, InputStats
from .qos import endpoint_profile
from .rclpy_compat import undeclare_parameter
from ..interfaces import Executable, PUB, qos_override_key, QOS_POLICIES, SUB

__all__ = ['Endpoints', 'Gate', 'DIAGNOSTICS_PERIOD_S']

#: seconds between two /diagnostics statuses of a node
DIAGNOSTICS_PERIOD_S = 1.0

#: wraps a subscription callback (topic, callback) -> callback, e.g. to gate it
Gate = Callable[[str, Callable[[Any], None]], Callable[[Any], None]]


class Endpoints:
    """
    Create endpoints of ``exe`` on ``node`` and keep their handles until :meth:`destroy`.

    :param node: the node.
    :param exe: the node's entry of the interface table.
    :param lockstep: the node's lockstep setting (control inputs have their QoS by it).
    :param gate: wraps the callbacks of :meth:`gated_subscription` (a lifecycle node's).
    """

    def __init__(self, node: Node, exe: Executable, *, lockstep: bool,
                 gate: Gate | None = None) -> None:
        """Own nothing yet."""
        self._node = node
        self._exe = exe
        self._lockstep = lockstep
        self._gate = gate
        self.publishers: list[Publisher] = []
        self.subscriptions: list[Subscription] = []
        self.timers: list[Timer] = []
        #: the QoS override parameters rclpy declared for these endpoints
        self.parameters: list[str] = []
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)

    def publisher(self, msg_type: Any, topic: str) -> Publisher:
        """Create a publisher with the table's QoS (and its override parameters)."""
        qos, options = endpoint_profile(self._exe, topic, PUB, lockstep=self._lockstep)
        pub = self._node.create_publisher(msg_type, topic, qos, qos_overriding_options=options)
        self.publishers.append(pub)
        if options is not None:
            self._overrides(pub.topic_name, PUB)
        return pub

    def subscription(self, msg_type: Any, topic: str,
                     callback: Callable[[Any], None]) -> Subscription:
        """Create a subscription with the table's QoS (and its override parameters)."""
        qos, options = endpoint_profile(self._exe, topic, SUB, lockstep=self._lockstep)
        sub = self._node.create_subscription(msg_type, topic, callback, qos,
                                             qos_overriding_options=options)
        self.subscriptions.append(sub)
        if options is not None:
            self._overrides(sub.topic_name, SUB)
        return sub

    def gated_subscription(self, msg_type: Any, topic: str,
                           callback: Callable[[Any], None]) -> Subscription:
        """Create a subscription whose callback passes the owner's gate first."""
        if self._gate is None:
            raise RuntimeError(f'{self._exe.name}: gated_subscription needs a gate')
        return self.subscription(msg_type, topic, self._gate(topic, callback))

    def timer(self, period: float, callback: Callable[[], None],
              clock: Clock | None = None) -> Timer:
        """
        Create a timer of ``period`` seconds.

        On ``clock`` if given; else on the node clock when the node uses sim time, and
        otherwise on the steady (monotonic) clock: a step of the system clock then
        neither stalls the timer (a step back) nor makes it skip (a step forward).
        """
        if clock is None and not self._node.get_parameter('use_sim_time').value:
            clock = self._steady
        timer = self._node.create_timer(period, callback, clock=clock)
        self.timers.append(timer)
        return timer

    def diagnostics(self, name: str, update: Callable[[], None], *,
                    lifecycle_state: Callable[[], str] | None = None,
                    inputs: InputStats | None = None) -> Diagnostics:
        """
        Create the node's Diagnostics and the timer that publishes them.

        :param update: refreshes the status from the node's counters before each publication.
        """
        diag = Diagnostics(self._node, name, self.publisher(DiagnosticArray, '/diagnostics'),
                           lifecycle_state=lifecycle_state, inputs=inputs)

        def tick() -> None:
            update()
            diag.publish()
        self.timer(DIAGNOSTICS_PERIOD_S, tick)
        return diag

    def destroy(self, ack_timeout: float = 0.0) -> list[str]:
        """
        Destroy everything, in reverse order of kind: timers, subscriptions, publishers.

        :param ack_timeout: first wait up to this long (s, for all publishers together)
            for reliable readers to acknowledge the last messages: one still
            unacknowledged when its writer goes is lost to a recorder.
        :return: the topics whose readers had not acknowledged everything by then.
        """
        node = self._node
        unacked = []
        if ack_timeout > 0.0:
            deadline = time.monotonic() + ack_timeout
            for pub in self.publishers:
                left = max(0.0, deadline - time.monotonic())
                if not pub.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9))):
                    unacked.append(pub.topic_name)
        while self.timers:
            node.destroy_timer(self.timers.pop())
        while self.subscriptions:
            node.destroy_subscription(self.subscriptions.pop())
        while self.publishers:
            node.destroy_publisher(self.publishers.pop())
        while self.parameters:
            undeclare_parameter(node, self.parameters.pop())
        return unacked

    def _overrides(self, full_topic: str, direction: str) -> None:
        """Keep the names of the override parameters rclpy declared for one endpoint."""
        for policy in QOS_POLICIES:
            name = qos_override_key(full_topic, direction, policy)
            if not self._node.has_parameter(name):
                raise RuntimeError(f'rclpy declared no {name}: the interface docs name '
                                   'parameters that do not exist')
            self.parameters.append(name)

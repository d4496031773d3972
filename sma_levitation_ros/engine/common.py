# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""What both systems' ros engines share: errors, stats, domains, graph wait, start."""

from __future__ import annotations

import os
import random
import time
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

from rclpy.node import Node
from std_srvs.srv import Trigger

from .processes import NodeProcess

__all__ = ['RosRunError', 'RosRunStats', 'free_domain_id', 'history_args', 'call_start',
           'check_alive', 'wait_for_graph']


class RosRunError(RuntimeError):
    """The ROS run could not start or finish; the message says which node and why."""


@dataclass
class RosRunStats:
    """What the run measured about itself."""

    samples: int = 0
    commands: int = 0
    missed_deadlines: int = 0
    resent_samples: int = 0
    samples_with_command: int = 0
    wall_time_s: float = 0.0
    recorded: dict[str, int] = field(default_factory=dict)
    exit_codes: dict[str, int] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return {'samples': self.samples, 'commands': self.commands,
                'commands_per_sample': self.commands / max(self.samples, 1),
                'samples_with_command': self.samples_with_command,
                'missed_deadlines': self.missed_deadlines,
                'resent_samples': self.resent_samples, 'wall_time_s': self.wall_time_s,
                'real_time_factor': (self.samples / 1000.0) / max(self.wall_time_s, 1e-9),
                'recorded_messages': self.recorded, 'exit_codes': self.exit_codes}


def history_args(topics: Sequence[str], namespace: str, depth: int) -> list[str]:
    """``-p`` arguments giving a node's publishers a history of ``depth`` samples.

    The runner sets it to the run's length, so its recorder can lose nothing.
    """
    args = []
    for topic in topics:
        full = topic if topic.startswith('/') else f'{namespace}/{topic}'
        args += ['-p', f'qos_overrides.{full}.publisher.depth:={depth}']
    return args


def free_domain_id() -> int:
    """A domain for this run (tests run several; 1..101 stay clear of the default 0)."""
    return random.Random(os.getpid() ^ time.monotonic_ns()).randint(1, 101)


def call_start(node: Node, executor: Any, target: str, timeout: float) -> None:
    """Call ``target``'s ~/start service (std_srvs/Trigger)."""
    client = node.create_client(Trigger, f'{target}/start')
    if not client.wait_for_service(timeout_sec=timeout):
        raise RosRunError(f'{target}: ~/start service did not appear')
    future = client.call_async(Trigger.Request())
    executor.spin_until_future_complete(future, timeout_sec=timeout)
    if not future.done() or not future.result().success:
        raise RosRunError(f'{target} did not start: ' + (
            future.result().message if future.done() else 'no answer to ~/start'))


def check_alive(procs: Sequence[NodeProcess]) -> None:
    """Raise RosRunError naming the first node process that has exited."""
    dead = [p for p in procs if not p.alive()]
    if dead:
        raise RosRunError(f'{dead[0].name} exited ({dead[0].proc.returncode}): '
                          + dead[0].log_tail())


def wait_for_graph(node: Node, executor: Any, procs: Sequence[NodeProcess],
                   need_sub: Mapping[str, int], timeout: float) -> None:
    """Until every topic has a publisher and ``need_sub[topic]`` subscribers.

    Counts include the runner's own subscriptions; ``/clock`` needs no publisher yet.

    Raises:
        RosRunError: a node died, or the graph was incomplete after ``timeout`` s.
    """
    need_pub = [t for t in need_sub if t != '/clock']
    deadline = time.monotonic() + timeout
    while True:
        executor.spin_once(timeout_sec=0.05)
        check_alive(procs)
        missing = [t for t in need_pub if node.count_publishers(t) < 1]
        missing += [t for t, n in need_sub.items() if node.count_subscribers(t) < n]
        if not missing:
            return
        if time.monotonic() > deadline:
            raise RosRunError(f'graph incomplete after {timeout:g} s: waiting for {missing}')

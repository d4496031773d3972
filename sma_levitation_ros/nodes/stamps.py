# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Time in seconds: header stamps and the node clock."""

from __future__ import annotations

import math
import time

from builtin_interfaces.msg import Time as TimeMsg
from rclpy.clock import ROSClock
from rclpy.node import Node

__all__ = ['stamp_to_sec', 'sec_to_stamp', 'now_sec']


def stamp_to_sec(stamp: TimeMsg) -> float:
    """builtin_interfaces/Time -> seconds."""
    return stamp.sec + stamp.nanosec * 1e-9


def now_sec(node: Node) -> float:
    """Return the node clock's time (s): ROS time, or simulated time with use_sim_time."""
    clock = node.get_clock()
    if isinstance(clock, ROSClock) and not clock.ros_time_is_active:
        # ROS time without sim time is the system clock: read it without building a Time
        # (2 us instead of 12 us, on every input of every node)
        return time.time_ns() * 1e-9
    return clock.now().nanoseconds * 1e-9


def sec_to_stamp(t: float, msg: TimeMsg | None = None) -> TimeMsg:
    """Seconds -> builtin_interfaces/Time (fills ``msg`` if given, no allocation)."""
    msg = TimeMsg() if msg is None else msg
    sec = math.floor(t)
    nsec = int(round((t - sec) * 1e9))
    if nsec >= 1_000_000_000:
        sec += 1
        nsec -= 1_000_000_000
    msg.sec = int(sec)
    msg.nanosec = nsec
    return msg

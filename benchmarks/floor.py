# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
The floor: bare rclpy nodes (no package code) in the loops' process layouts.

``python benchmarks/floor.py source ...`` is the simulator's place: it publishes a
stamped JointState at ``--rate`` (real time) or as soon as the previous command arrived
(lockstep), and measures, as the package's simulators do, the wall time from publishing
a sample to the first command after it. ``relay`` copies the stamp from one topic to
the next, as a controller would. Message types follow the SMA chain.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.task import Future
from sensor_msgs.msg import FluidPressure, JointState
from std_msgs.msg import Float64

TYPES = {'joint': JointState, 'pressure': FluidPressure, 'float64': Float64}
QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                 reliability=(ReliabilityPolicy.BEST_EFFORT
                              if os.environ.get('FLOOR_QOS') == 'best_effort'
                              else ReliabilityPolicy.RELIABLE))


def _executor(context=None):
    from rclpy.experimental import EventsExecutor
    return EventsExecutor(context=context)


class Source(Node):
    """Samples out, commands in; latency from publication to the first command."""

    def __init__(self, args: argparse.Namespace) -> None:
        super().__init__('floor_source')
        self.args = args
        self.dt = 1.0 / args.rate
        self.pub = self.create_publisher(JointState, args.out, QOS)
        self.create_subscription(TYPES[args.in_type], args.input, self._on_command, QOS)
        self.msg = JointState()
        self.msg.name = ['arm']
        self.msg.position = [0.0]
        self.msg.velocity = [0.0]
        self.samples = self.commands = self.answered = self.within = 0
        self.latencies: list[float] = []
        self.t_pub = 0.0
        self.answered_this = True
        self.started = self.done = False
        self.t0 = 0.0
        self.create_timer(0.05, self._wait_for_graph)
        self.timer = None

    def _wait_for_graph(self) -> None:
        if self.started:
            if self.args.mode == 'lockstep' and not self.done \
                    and time.monotonic() - self.t_pub > 1.0:
                self._publish()                 # a lost sample: send again
            return
        if self.count_subscribers(self.args.out) and self.count_publishers(self.args.input):
            self.started = True
            self.t0 = time.monotonic()
            self.cpu0 = time.process_time()
            with open(self.args.result + '.started', 'w') as f:
                f.write(str(os.getpid()))
            if self.args.mode == 'realtime':
                self.timer = self.create_timer(self.dt, self._tick)
            self._publish()

    def _publish(self) -> None:
        now = time.monotonic()
        self.msg.header.stamp = self.get_clock().now().to_msg()
        self.msg.position[0] = math.sin(now)
        self.pub.publish(self.msg)
        self.samples += 1
        self.t_pub = now
        self.answered_this = False

    def _tick(self) -> None:
        if time.monotonic() - self.t0 >= self.args.duration:
            self._finish()
            return
        self._publish()

    def _on_command(self, msg) -> None:
        if self.done or not self.started:
            return
        now = time.monotonic()
        self.commands += 1
        if not self.answered_this:
            self.answered_this = True
            lat = now - self.t_pub
            self.answered += 1
            self.within += lat <= self.dt
            self.latencies.append(lat)
        if self.args.mode == 'lockstep':
            if now - self.t0 >= self.args.duration:
                self._finish()
            else:
                self._publish()

    def _finish(self) -> None:
        self.done = True
        wall = time.monotonic() - self.t0
        result = {'samples': self.samples, 'commands': self.commands,
                  'answered': self.answered, 'within_period': self.within,
                  'latencies_s': self.latencies, 'wall_s': wall, 'period_s': self.dt,
                  'cpu_s': time.process_time() - self.cpu0}
        with open(self.args.result, 'w') as f:
            json.dump(result, f)
        self.stop.set_result(0)


class Relay(Node):
    """Input -> output with the input's stamp (a controller without the control)."""

    def __init__(self, args: argparse.Namespace) -> None:
        super().__init__(f'floor_relay_{args.out.replace("/", "_")}')
        out_cls = TYPES[args.out_type]
        self.pub = self.create_publisher(out_cls, args.out, QOS)
        self.create_subscription(TYPES[args.in_type], args.input, self._on_msg, QOS)
        self.out = out_cls()
        self.stamped = hasattr(self.out, 'header')

    def _on_msg(self, msg) -> None:
        if self.stamped:
            self.out.header.stamp = msg.header.stamp
        if isinstance(self.out, Float64):
            self.out.data = 1.0
        elif isinstance(self.out, FluidPressure):
            self.out.fluid_pressure = 1.0e8
        else:
            self.out.name = ['arm']
            self.out.position = [0.0]
            self.out.velocity = [0.0]
        self.pub.publish(self.out)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument('role', choices=('source', 'relay'))
    p.add_argument('--input', required=True)
    p.add_argument('--in-type', choices=TYPES, default='joint')
    p.add_argument('--out', required=True)
    p.add_argument('--out-type', choices=TYPES, default='joint')
    p.add_argument('--rate', type=float, default=1000.0)
    p.add_argument('--duration', type=float, default=10.0)
    p.add_argument('--mode', choices=('realtime', 'lockstep'), default='realtime')
    p.add_argument('--result', default='')
    args = p.parse_args()
    rclpy.init()
    node = Source(args) if args.role == 'source' else Relay(args)
    ex = _executor()
    ex.add_node(node)
    try:
        stop = Future()
        node.stop = stop
        if os.environ.get('FLOOR_SPIN') == 'once':
            while rclpy.ok() and not stop.done():
                ex.spin_once(timeout_sec=0.1)
        else:
            while rclpy.ok() and not stop.done():    # finite timeout: see nodes/runtime.spin
                ex.spin_until_future_complete(stop, timeout_sec=3600.0)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        ex.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    raise SystemExit(main())

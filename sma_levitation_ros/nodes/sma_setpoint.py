# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
sma_setpoint: publishes the angle set-point trajectory (angle_setpoint).

JointState of the arm joint: position = theta_d (rad), velocity = dtheta_d/dt (rad/s),
effort = d2theta_d/dt2 (rad/s^2, the acceleration feed-forward; JointState has no
acceleration field). Time starts at the first publication after start (``autostart``, or a call of
``~/start``). Real time: a timer at ``rate`` on the monotonic clock; the trajectory's time
is monotonic too (a step of the system clock does not jump the trajectory), each set-point
is stamped with the ROS clock. Lockstep: one set-point per sample, stamped with the
sample's ``joint_states`` stamp (a sample sent again gets the same set-point; a stamp
that goes back in time is ignored and counted).
The reference is live: ``ros2 param set /sma_arm/sma_setpoint reference step:30``.
"""

from __future__ import annotations

import math
import time
from typing import Any

from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from .diagnostics import InputStats, ThrottledWarnings
from .endpoints import Endpoints
from .messages import InputError, JointWriter, read_stamp
from .parameters import ParamBinding
from .runtime import run_node
from .stamps import now_sec
from .. import interfaces
from ..sma.params import SmaSetpointConfig

__all__ = ['SmaSetpointNode', 'main']


class SmaSetpointNode(Node):
    """Trajectory source."""

    def __init__(self, **node_kwargs: Any) -> None:
        """Declare parameters, parse the reference, start publishing."""
        exe = interfaces.executable('sma_setpoint')
        super().__init__(exe.node_name, **node_kwargs)
        self.params = ParamBinding(self, SmaSetpointConfig, is_live=exe.is_live,
                                   on_change=self._retune)
        cfg = self.params.value
        self.reference = cfg.reference_object()
        self.endpoints = Endpoints(self, exe, lockstep=cfg.loop.lockstep)
        self.pub = self.endpoints.publisher(JointState, 'angle_setpoint')
        self._w = JointWriter(cfg.loop.joint_name, effort=True)
        self.t0: float | None = None
        self.lockstep = cfg.loop.lockstep
        self.rate = cfg.rate
        #: the node's monotonic clock (s): real-time trajectory time; tests inject one
        self.monotonic = time.monotonic
        self.running = cfg.autostart
        self.create_service(Trigger, '~/start', self._on_start)
        self.published = 0
        self.rejected = 0
        self.t_last = -math.inf
        self.input_stats = InputStats(counts={'joint_states': 0} if cfg.loop.lockstep else {})
        self.diag = self.endpoints.diagnostics('set-point', self._update_diag,
                                               inputs=self.input_stats)
        self.warn = ThrottledWarnings(self)
        if cfg.loop.lockstep:
            self.endpoints.subscription(JointState, 'joint_states', self._on_sample)
        else:
            self.endpoints.timer(1.0 / cfg.rate, self._on_timer)

    def timing_summary(self) -> str:
        """Return how the node keeps time, for its start-up line."""
        mode = ('lockstep, one set-point per /clock tick' if self.lockstep
                else f'real time, {self.rate:g} Hz')
        return f'{mode}, {"running" if self.running else "waiting for ~/start"}'

    def _retune(self, cfg: SmaSetpointConfig) -> None:
        self.reference = cfg.reference_object()

    def _on_start(self, request: Trigger.Request, response: Trigger.Response
                  ) -> Trigger.Response:
        response.success = not self.running
        response.message = 'started' if response.success else 'already running'
        self.running = True
        return response

    def _on_sample(self, msg: JointState) -> None:
        counts = self.input_stats.counts
        counts['joint_states'] += 1
        if counts['joint_states'] == 1:
            self.get_logger().info('inputs arriving: joint_states')
        try:
            t = read_stamp(msg.header.stamp)
        except InputError as exc:
            self.rejected += 1
            self.warn('joint_states', f'joint_states refused: {exc}')
            return
        if t < self.t_last:         # a repeat (a resent sample) passes: the same set-point
            self.rejected += 1
            self.warn('joint_states', f'joint_states stamp went back in time ({t:.6f} s '
                      f'after {self.t_last:.6f} s): ignored')
            return
        self.t_last = t
        self._publish(t, t)

    def _on_timer(self) -> None:
        self._publish(now_sec(self), self.monotonic())

    def _publish(self, stamp: float, now: float) -> None:
        """Publish the set-point of time ``now`` (s, the trajectory's clock) stamped ``stamp``."""
        if not self.running:
            return
        if self.t0 is None:
            self.t0 = now
        pos, vel, acc = self.reference.sample(now - self.t0)
        self.pub.publish(self._w.fill(stamp, pos, vel, acc))
        self.published += 1

    def _update_diag(self) -> None:
        # no input of this node can go stale (stale_inputs is every node's key)
        self.diag.update_counts(published=self.published, rejected_inputs=self.rejected,
                                stale_inputs=0, reference=self.reference.spec)


def main(args: list[str] | None = None) -> int:
    """Console entry point."""
    return run_node(SmaSetpointNode, args)


if __name__ == '__main__':
    raise SystemExit(main())

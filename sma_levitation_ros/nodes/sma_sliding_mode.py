# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
sma_sliding_mode: angle set-point + state estimate -> wire stress set-point (eq. 14).

lambda, K and Phi are live-tunable (``ros2 param set``). A stale estimate or set-point
stops the output (the stress PID then commands 0 V) and raises an ERROR diagnostic. An
input that is non-finite, stamped in the future or back in time is refused (counted,
WARN diagnostic, throttled log line); the last good inputs are kept.

A lifecycle node (:class:`~.lifecycle.ManagedNode`): activate forgets the inputs seen
before; while inactive the inputs are ignored and no set-point is published (the stress
PID goes stale and commands 0 V).
"""

from __future__ import annotations

import math
from typing import Any

from rclpy.publisher import Publisher
from sensor_msgs.msg import FluidPressure, JointState

from .diagnostics import ThrottledWarnings
from .endpoints import Endpoints
from .lifecycle import ManagedNode
from .messages import InputError, read_joint, ScalarWriter
from .runtime import run_node
from .stamps import now_sec
from .sync import InputPair
from ..sma.params import LoopParams, SmaSlidingModeConfig
from ..sma.sliding_mode import SlidingModeController

__all__ = ['SmaSlidingModeNode', 'main']


class SmaSlidingModeNode(ManagedNode[SmaSlidingModeConfig]):
    """Sliding-mode outer loop node."""

    def __init__(self, **node_kwargs: Any) -> None:
        """Create the lifecycle node, unconfigured."""
        super().__init__('sma_sliding_mode', 'sliding mode', **node_kwargs)
        self.loop = LoopParams()
        self.law: SlidingModeController | None = None
        self.pub: Publisher | None = None
        self.inputs = InputPair(False)
        self._w = ScalarWriter(FluidPressure)
        self.warn = ThrottledWarnings(self)
        self.rejected = 0
        self.late = 0
        self.stale = 0
        self.published = 0

    def configure_node(self, cfg: SmaSlidingModeConfig, endpoints: Endpoints) -> None:
        """Build the law, create topics."""
        self.loop = cfg.loop
        # real time: one state_estimate per sample (diagnostics WARN below 90 % of it)
        self.input_stats.expected_rate = (None if cfg.loop.lockstep
                                          else cfg.loop.expected_rate or None)
        self.input_stats.checked = ('state_estimate',)
        self.law = SlidingModeController(cfg.arm, cfg.transmission, cfg.smc)
        self.pub = endpoints.publisher(FluidPressure, 'stress_setpoint')
        endpoints.gated_subscription(JointState, 'state_estimate', self._on_estimate)
        endpoints.gated_subscription(JointState, 'angle_setpoint', self._on_setpoint)
        self.inputs = InputPair(cfg.loop.lockstep)
        self.rejected = self.late = self.stale = self.published = 0

    def activate_node(self) -> None:
        """Forget the inputs seen before: act on fresh ones only."""
        self.inputs = InputPair(self.loop.lockstep)

    def on_parameters_changed(self, cfg: SmaSlidingModeConfig) -> None:
        """Retune the law (its gains are the live parameters)."""
        assert self.law is not None
        self.law.set_params(cfg.smc)

    def _on_estimate(self, msg: JointState) -> None:
        try:
            t, th, om, _ = read_joint(msg, self.loop.joint_name, need_velocity=True)
            ready = self.inputs.set_primary(t, (th, om), now_sec(self))
        except InputError as exc:
            return self._reject(f'state_estimate: {exc}')
        if ready:
            self._compute()

    def _on_setpoint(self, msg: JointState) -> None:
        try:
            t, th, om, acc = read_joint(msg, self.loop.joint_name)
            ready = self.inputs.set_secondary(t, (th, om, acc), now_sec(self))
        except InputError as exc:
            return self._reject(f'angle_setpoint: {exc}')
        if ready:
            self._compute()

    def _compute(self) -> None:
        pair = self.inputs
        t = pair.t_primary
        if not pair.lockstep and t - pair.t_secondary > self.loop.input_timeout:
            self.stale += 1
            return
        if not pair.lockstep and pair.now - t > self.loop.input_timeout:
            self.late += 1              # waited in a queue past the timeout: not acted on
            return
        th, om = pair.primary
        assert self.law is not None and self.pub is not None
        sigma = self.law.stress_setpoint(th, om, *pair.secondary)
        pair.done()
        if not math.isfinite(sigma):        # finite inputs cannot give this; never publish it
            return self._reject(f'non-finite stress set-point from {pair.primary}')
        self.pub.publish(self._w.fill(t, sigma))
        self.published += 1

    def _reject(self, reason: str) -> None:
        self.rejected += 1
        self.warn('rejected', f'rejected input: {reason}')

    def update_diagnostics(self) -> None:
        """Refresh the diagnostics values from the node's counters."""
        assert self.law is not None and self.diag is not None
        v = self.diag.values
        v['surface'] = self.law.surface
        v['saturated'] = self.law.saturated
        self.diag.update_counts(published=self.published, rejected_inputs=self.rejected,
                                stale_inputs=self.stale, late_inputs=self.late)


def main(args: list[str] | None = None) -> int:
    """Console entry point."""
    return run_node(SmaSlidingModeNode, args)


if __name__ == '__main__':
    raise SystemExit(main())

# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
sma_sliding_mode: angle set-point + state estimate -> wire stress set-point (eq. 14).

With ``use_heating_limit`` (default) each state estimate is joined with sma_ekf's
``heating_limit`` of the same stamp, and beside each stress set-point the node publishes
``voltage_limit``: the governor's approach limit, and its hold limit too while the arm
holds its set-point (:meth:`~..sma.sliding_mode.SlidingModeController.holding`).

lambda, K and Phi are live-tunable (``ros2 param set``). In real time a set-point that
has not arrived fresh for ``loop.input_timeout`` when an estimate comes (by the node's
monotonic clock, :mod:`.timing`) stops the output (the stress PID then commands 0 V) and
raises an ERROR diagnostic; an estimate that took input_timeout longer to come than its
stream's fastest is late and not acted on. An input that is non-finite, repeated, out of
order or stamped more than ``loop.max_clock_offset`` ahead of the node clock is refused
(counted, diagnostic, throttled log line); the last good inputs are kept.

A lifecycle node (:class:`~.lifecycle.ManagedNode`): activate forgets the inputs seen
before; while inactive the inputs are ignored and no set-point is published (the stress
PID goes stale and commands 0 V).
"""

from __future__ import annotations

import math
from typing import Any

from rclpy.publisher import Publisher
from sensor_msgs.msg import FluidPressure, JointState

from .endpoints import Endpoints
from .messages import (HEATING_LIMIT_NAMES, InputError, NamedWriter, read_joint, read_named,
                       ScalarWriter, VOLTAGE_LIMIT_NAMES)
from .runtime import run_node
from .sync import Attached, PairedNode
from ..sma.governor import HeatingLimits, voltage_limit
from ..sma.params import LoopParams, SmaSlidingModeConfig
from ..sma.sliding_mode import SlidingModeController

__all__ = ['SmaSlidingModeNode', 'main']


class SmaSlidingModeNode(PairedNode[SmaSlidingModeConfig]):
    """Sliding-mode outer loop node."""

    def __init__(self, **node_kwargs: Any) -> None:
        """Create the lifecycle node, unconfigured."""
        super().__init__('sma_sliding_mode', 'sliding mode', **node_kwargs)
        self.loop = LoopParams()
        self.law: SlidingModeController | None = None
        self.pub: Publisher | None = None
        self._w = ScalarWriter(FluidPressure)
        self._w_limit = NamedWriter(VOLTAGE_LIMIT_NAMES, 'effort')
        self.pub_limit: Publisher | None = None
        self._estimate = Attached(True)
        self.holding = False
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
        self._estimate = Attached(cfg.use_heating_limit)
        self.pub_limit = None
        if cfg.use_heating_limit:
            self.pub_limit = endpoints.publisher(JointState, 'voltage_limit')
            endpoints.gated_subscription(JointState, 'heating_limit', self._on_limit)
        endpoints.gated_subscription(JointState, 'state_estimate', self._on_estimate)
        endpoints.gated_subscription(JointState, 'angle_setpoint', self._on_setpoint)
        self.configure_pair(cfg.loop.lockstep, cfg.loop.input_timeout,
                            cfg.loop.max_clock_offset)
        self.stale = self.published = 0

    def activate_node(self) -> None:
        """Forget the inputs seen before: act on fresh ones only."""
        self.inputs = self.new_pair()

    def on_parameters_changed(self, cfg: SmaSlidingModeConfig) -> None:
        """Retune the law (its gains are the live parameters)."""
        assert self.law is not None
        self.law.set_params(cfg.smc)

    def _on_estimate(self, msg: JointState) -> None:
        try:
            t, th, om, _ = read_joint(msg, self.loop.joint_name, need_velocity=True)
        except InputError as exc:
            return self.reject(f'state_estimate: {exc}')
        self._primary(self._estimate.value(t, (th, om)))

    def _on_limit(self, msg: JointState) -> None:
        try:
            t, (approach, hold) = read_named(msg, HEATING_LIMIT_NAMES, 'effort')
        except InputError as exc:
            return self.reject(f'heating_limit: {exc}')
        self._primary(self._estimate.attachment(t, HeatingLimits(approach, hold)))

    def _primary(self, joined: tuple[float, Any, HeatingLimits | None] | None) -> None:
        if joined is not None:
            t, (th, om), limits = joined
            self.store(True, t, (th, om, limits), 'state_estimate')

    def _on_setpoint(self, msg: JointState) -> None:
        try:
            t, th, om, acc = read_joint(msg, self.loop.joint_name)
        except InputError as exc:
            return self.reject(f'angle_setpoint: {exc}')
        self.store(False, t, (th, om, acc), 'angle_setpoint')

    def run_pair(self) -> None:
        """Estimate (primary) and set-point -> stress set-point (eq. 14)."""
        pair = self.inputs
        t = pair.t_primary
        if not pair.lockstep and pair.primary_clock.late:
            self.late += 1      # waited upstream or in a queue past the timeout: not acted on
            return
        if not pair.lockstep and pair.secondary_age() > self.loop.input_timeout:
            self.stale += 1
            return
        th, om, limits = pair.primary
        assert self.law is not None and self.pub is not None
        sigma = self.law.stress_setpoint(th, om, *pair.secondary)
        pair.done()
        if not math.isfinite(sigma):        # finite inputs cannot give this; never publish it
            return self.reject(f'non-finite stress set-point from {pair.primary}')
        if self.pub_limit is not None and limits is not None:
            self.holding = self.law.holding(th, pair.secondary[0])
            self.pub_limit.publish(self._w_limit.fill(t, voltage_limit(limits, self.holding)))
        self.pub.publish(self._w.fill(t, sigma))
        self.published += 1

    def update_diagnostics(self) -> None:
        """Refresh the diagnostics values from the node's counters."""
        assert self.law is not None and self.diag is not None
        v = self.diag.values
        v['surface'] = self.law.surface
        v['saturated'] = self.law.saturated
        v['holding'] = self.holding
        self.diag.update_counts(published=self.published, rejected_inputs=self.rejected,
                                stale_inputs=self.stale, clock=self.lead,
                                dropped=self.dropped(),
                                late_inputs=self.late, clock_steps=self.inputs.clock_steps())


def main(args: list[str] | None = None) -> int:
    """Console entry point."""
    return run_node(SmaSlidingModeNode, args)


if __name__ == '__main__':
    raise SystemExit(main())

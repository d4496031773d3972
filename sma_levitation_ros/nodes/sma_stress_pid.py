# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
sma_stress_pid: stress set-point + stress estimate -> wire voltage (the amplifier edge).

The output is clamped to [0, max_voltage] (read_only) whatever the PID computed. In real
time a watchdog commands 0 V while the set-point or the estimate is older than
input_timeout, with an ERROR diagnostic; output resumes when fresh inputs return.
An input that is non-finite, stamped in the future or back in time is refused (counted,
WARN diagnostic, throttled log line; the last good state is kept); a jump forward of
more than input_timeout between samples is integrated over input_timeout only.
PID gains are live-tunable.

A lifecycle node (:class:`~.lifecycle.ManagedNode`; ``autostart: true`` configures and
activates it at start-up): configure reads the parameters and builds the PID and the
topics; activate starts the PID afresh; deactivate commands 0 V once, after which the
inputs are ignored and nothing is published (the watchdog too is off); cleanup and
shutdown (from active: 0 V first) release the topics and parameters.
"""

from __future__ import annotations

import math
from typing import Any

from sensor_msgs.msg import FluidPressure
from std_msgs.msg import Float64

from .common import (Diagnostics, now_sec, ParamBinding, qos_control, qos_override, qos_publisher,
                     run_node, ThrottledWarnings)
from .lifecycle import ManagedNode
from .messages import InputError, read_scalar
from .sync import InputPair
from ..control.pid import Pid
from ..sma.params import StressPidParams

__all__ = ['VoltageCommandNode', 'SmaStressPidNode', 'main']

#: dt of the first sample after a (re)start (s): the PID has no previous stamp
FIRST_DT = 1e-3


class VoltageCommandNode(ManagedNode):
    """
    Base of the nodes that command the wire amplifier: clamp, watchdog, diagnostics.

    Subclasses extend :meth:`configure_node` with their input subscriptions.
    """

    #: the input that arrives once per sample (its rate is checked on /diagnostics)
    SAMPLE_INPUT = 'stress_estimate'

    def __init__(self, name: str, cls: type, label: str, **node_kwargs: Any) -> None:
        """Create the lifecycle node with parameters of ``cls`` (gains live)."""
        self._params_cls = cls
        self._label = label
        super().__init__(name, **node_kwargs)

    def configure_node(self) -> None:
        """Declare parameters (gains live), build the PID, create output and watchdog."""
        self.params = ParamBinding(self, self._params_cls, live=('pid.',),
                                   on_change=self._retune)
        cfg = self.params.value
        self.loop = cfg.loop
        # real time: one per-sample input per sample (diagnostics WARN below 90 % of it)
        self.expected_input_rate = (None if cfg.loop.lockstep
                                    else cfg.loop.expected_rate or None)
        self.expected_rate_topics = (self.SAMPLE_INPUT,)
        self.max_voltage = cfg.max_voltage
        self.pid = Pid(cfg.pid)
        self.inputs = InputPair(cfg.loop.lockstep)
        self.pub = self.create_publisher(Float64, 'wire_voltage', qos_publisher(),
                                         qos_overriding_options=qos_override())
        self._out = Float64()
        self.t_prev: float | None = None
        self.published = 0
        self.rejected = 0
        self.stale = 0
        self.time_jumps = 0
        self.late = 0
        self.clamped = 0
        self.safe = False
        self.diag = Diagnostics(self, self._label)
        self.warn = ThrottledWarnings(self)
        self.create_timer(1.0, self.update_diagnostics)
        if not cfg.loop.lockstep:
            self.create_timer(min(0.01, cfg.loop.input_timeout / 2), self._watchdog)

    def activate_node(self) -> None:
        """Start the PID afresh, forget the inputs seen before."""
        self.pid.reset(0.0)
        self.t_prev = None
        self.inputs = InputPair(self.loop.lockstep)

    def deactivate_node(self) -> None:
        """Command 0 V once (the safe output) and reset the PID."""
        self.pid.reset(0.0)
        self.t_prev = None
        self.safe = True
        self.publish(0.0)
        self.get_logger().info('deactivated: commanded 0 V')

    def _retune(self, cfg: StressPidParams) -> None:
        self.pid.set_params(cfg.pid)

    def command(self, t: float, setpoint: float, measurement: float) -> None:
        """
        Run the PID for the sample stamped t and publish the clamped voltage.

        Real time: an input older than input_timeout when it is handled (it waited in a
        queue while this process stalled) is not acted on, counted as a late input.
        """
        if not self.loop.lockstep and self.inputs.now - t > self.loop.input_timeout:
            self.late += 1
            return
        dt = FIRST_DT if self.t_prev is None else t - self.t_prev
        if dt <= 0.0:
            self._reject(f'input stamp went back or repeated (dt={dt:.3g} s)')
            return
        if dt > self.loop.input_timeout:    # a gap in the stamps: do not integrate over it
            self.time_jumps += 1
            self.warn('input', f'input stamps jumped {dt:.3g} s: integrated over '
                      f'{self.loop.input_timeout:g} s only')
            dt = self.loop.input_timeout
        self.t_prev = t
        v = self.pid.update(setpoint, measurement, dt)
        self.inputs.done()
        self.safe = False
        self.publish(v)

    def publish(self, v: float) -> None:
        """Publish a voltage, clamped to [0, max_voltage]; a NaN becomes 0 V."""
        if not math.isfinite(v):
            v = 0.0
        out = min(max(v, 0.0), self.max_voltage)
        self.clamped += out != v
        self._out.data = out
        self.pub.publish(self._out)
        self.published += 1

    def _watchdog(self) -> None:
        if not self.active:
            return
        now = now_sec(self)
        oldest = min(self.inputs.t_primary, self.inputs.t_secondary)
        if now - oldest > self.loop.input_timeout:
            if not self.safe and self.published:
                self.get_logger().error('inputs stale: commanding 0 V')
            self.safe = True
            self.stale += 1
            self.pid.reset(0.0)
            self.t_prev = None
            self.publish(0.0)

    def _reject(self, reason: str) -> None:
        self.rejected += 1
        self.warn('rejected', f'rejected input: {reason}')

    def update_diagnostics(self) -> None:
        """Refresh the diagnostics values from the node's counters."""
        self.diag.update_counts(published=self.published, rejected_inputs=self.rejected,
                                stale_inputs=self.stale, voltage_V=self._out.data,
                                saturated=self.pid.saturated, clamped_outputs=self.clamped,
                                time_jumps=self.time_jumps, late_inputs=self.late,
                                safe_output=self.safe)


class SmaStressPidNode(VoltageCommandNode):
    """Inner loop: stress PID."""

    def __init__(self, **node_kwargs: Any) -> None:
        """Create the lifecycle node (configured and active with autostart)."""
        super().__init__('sma_stress_pid', StressPidParams, 'stress PID', **node_kwargs)

    def configure_node(self) -> None:
        """Create the PID node's output and its two stress inputs."""
        super().configure_node()
        qos = qos_control(self.loop.lockstep)
        opts = qos_override()
        self.create_subscription(FluidPressure, 'stress_setpoint', self._on_setpoint, qos,
                                 qos_overriding_options=opts)
        self.create_subscription(FluidPressure, 'stress_estimate', self._on_estimate, qos,
                                 qos_overriding_options=opts)

    def _on_setpoint(self, msg: FluidPressure) -> None:
        try:
            t, sigma_d = read_scalar(msg)
            ready = self.inputs.set_primary(t, sigma_d, now_sec(self))
        except InputError as exc:
            return self._reject(f'stress set-point: {exc}')
        if ready:
            self._run()

    def _on_estimate(self, msg: FluidPressure) -> None:
        try:
            t, sigma = read_scalar(msg)
            ready = self.inputs.set_secondary(t, sigma, now_sec(self))
        except InputError as exc:
            return self._reject(f'stress estimate: {exc}')
        if ready:
            self._run()

    def _run(self) -> None:
        pair = self.inputs
        if not pair.lockstep and pair.t_primary - pair.t_secondary > self.loop.input_timeout:
            return          # the watchdog commands 0 V
        self.command(pair.t_primary, pair.primary, pair.secondary)


def main(args: list[str] | None = None) -> int:
    """Console entry point."""
    return run_node(SmaStressPidNode, args)


if __name__ == '__main__':
    raise SystemExit(main())

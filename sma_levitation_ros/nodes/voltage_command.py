# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
The amplifier edge of the SMA arm: a lifecycle node that commands the wire voltage.

The output is clamped to [0, max_voltage] (read_only) whatever the PID computed. In real
time a watchdog commands 0 V while an input is older than input_timeout, with an ERROR
diagnostic; output resumes when fresh inputs return. An input that is non-finite,
stamped in the future or back in time is refused (counted, WARN diagnostic, throttled
log line; the last good state is kept); a jump forward of more than input_timeout
between samples is integrated over input_timeout only. PID gains are live-tunable.
Deactivate commands 0 V once, after which inputs are ignored and nothing is published
(the watchdog too is off). :mod:`.sma_stress_pid` and :mod:`.sma_position_pid` add
their inputs.
"""

from __future__ import annotations

import math
from typing import Any, TypeVar

from rclpy.publisher import Publisher
from std_msgs.msg import Float64

from .diagnostics import ThrottledWarnings
from .endpoints import Endpoints
from .lifecycle import ManagedNode
from .stamps import now_sec
from .sync import InputPair
from ..control.pid import Pid
from ..sma.params import PositionPidParams, StressPidParams

__all__ = ['VoltageCommandNode', 'FIRST_DT', 'safe_voltage']

#: dt of the first sample after a (re)start (s): the PID has no previous stamp
FIRST_DT = 1e-3

C = TypeVar('C', StressPidParams, PositionPidParams)


def safe_voltage(v: float, max_voltage: float) -> float:
    """Return ``v`` (V) clamped to the amplifier range [0, max_voltage]; a NaN gives 0 V."""
    return min(max(v, 0.0), max_voltage) if math.isfinite(v) else 0.0


class VoltageCommandNode(ManagedNode[C]):
    """
    Base of the nodes that command the wire amplifier: PID, clamp, watchdog, diagnostics.

    Subclasses add their two inputs in :meth:`configure_inputs` and call :meth:`command`
    when a pair of them is ready.

    :param executable: the node's name in the interface table.
    :param diagnostics_name: the name of its /diagnostics status.
    :param sample_input: the input that arrives once per sample (its rate is checked).
    """

    def __init__(self, executable: str, diagnostics_name: str, sample_input: str,
                 **node_kwargs: Any) -> None:
        """Create the lifecycle node, unconfigured."""
        super().__init__(executable, diagnostics_name, **node_kwargs)
        self.sample_input = sample_input
        self.lockstep = False
        self.input_timeout = 0.0
        self.max_voltage = 0.0
        self.pid: Pid | None = None
        self.inputs = InputPair(False)
        self.pub: Publisher | None = None
        self.warn = ThrottledWarnings(self)
        self._out = Float64()
        self.t_prev: float | None = None
        self.published = 0
        self.rejected = 0
        self.stale = 0
        self.time_jumps = 0
        self.late = 0
        self.clamped = 0
        self.safe = False

    def configure_node(self, cfg: C, endpoints: Endpoints) -> None:
        """Build the PID; create the output, the inputs and the real-time watchdog."""
        loop = cfg.loop
        self.lockstep = loop.lockstep
        self.input_timeout = loop.input_timeout
        # real time: one per-sample input per sample (diagnostics WARN below 90 % of it)
        self.input_stats.expected_rate = None if loop.lockstep else loop.expected_rate or None
        self.input_stats.checked = (self.sample_input,)
        self.max_voltage = cfg.max_voltage
        self.pid = Pid(cfg.pid)
        self.inputs = InputPair(loop.lockstep)
        self.pub = endpoints.publisher(Float64, 'wire_voltage')
        self._out = Float64()
        self.t_prev = None
        self.published = self.rejected = self.stale = self.time_jumps = 0
        self.late = self.clamped = 0
        self.safe = False
        self.configure_inputs(cfg, endpoints)
        if not loop.lockstep:
            endpoints.timer(min(0.01, loop.input_timeout / 2), self._watchdog)

    def configure_inputs(self, cfg: C, endpoints: Endpoints) -> None:
        """Create the node's two gated input subscriptions."""
        raise NotImplementedError

    def activate_node(self) -> None:
        """Start the PID afresh, forget the inputs seen before."""
        assert self.pid is not None
        self.pid.reset(0.0)
        self.t_prev = None
        self.inputs = InputPair(self.lockstep)

    def deactivate_node(self) -> None:
        """Command 0 V once (the safe output) and reset the PID."""
        assert self.pid is not None
        self.pid.reset(0.0)
        self.t_prev = None
        self.safe = True
        self.publish(0.0)
        self.get_logger().info('deactivated: commanded 0 V')

    def on_parameters_changed(self, cfg: C) -> None:
        """Retune the PID (its gains are the live parameters)."""
        assert self.pid is not None
        self.pid.set_params(cfg.pid)

    def command(self, t: float, setpoint: float, measurement: float,
                out_max: float | None = None) -> None:
        """
        Run the PID for the sample stamped t and publish the clamped voltage.

        :param out_max: this sample's upper output limit (V), if lower than the PID's.

        Real time: a pair whose inputs are input_timeout apart waits for the watchdog;
        an input older than input_timeout when it is handled (it waited in a queue while
        this process stalled) is not acted on, counted as a late input.
        """
        assert self.pid is not None
        pair = self.inputs
        if not self.lockstep:
            if pair.t_primary - pair.t_secondary > self.input_timeout:
                return          # the watchdog commands 0 V
            if pair.now - t > self.input_timeout:
                self.late += 1
                return
        dt = FIRST_DT if self.t_prev is None else t - self.t_prev
        if dt <= 0.0:
            self.reject(f'input stamp went back or repeated (dt={dt:.3g} s)')
            return
        if dt > self.input_timeout:    # a gap in the stamps: do not integrate over it
            self.time_jumps += 1
            self.warn('input', f'input stamps jumped {dt:.3g} s: integrated over '
                      f'{self.input_timeout:g} s only')
            dt = self.input_timeout
        self.t_prev = t
        v = self.pid.update(setpoint, measurement, dt, out_max=out_max)
        pair.done()
        self.safe = False
        self.publish(v)

    def publish(self, v: float) -> None:
        """Publish a voltage, clamped to [0, max_voltage]; a NaN becomes 0 V."""
        assert self.pub is not None
        out = safe_voltage(v, self.max_voltage)
        self.clamped += out != v
        self._out.data = out
        self.pub.publish(self._out)
        self.published += 1

    def _watchdog(self) -> None:
        if not self.active:
            return
        assert self.pid is not None
        now = now_sec(self)
        oldest = min(self.inputs.t_primary, self.inputs.t_secondary)
        if now - oldest > self.input_timeout:
            if not self.safe and self.published:
                self.get_logger().error('inputs stale: commanding 0 V')
            self.safe = True
            self.stale += 1
            self.pid.reset(0.0)
            self.t_prev = None
            self.publish(0.0)

    def reject(self, reason: str) -> None:
        """Count and log a refused input."""
        self.rejected += 1
        self.warn('rejected', f'rejected input: {reason}')

    def update_diagnostics(self) -> None:
        """Refresh the diagnostics values from the node's counters."""
        assert self.diag is not None and self.pid is not None
        self.diag.update_counts(published=self.published, rejected_inputs=self.rejected,
                                stale_inputs=self.stale, voltage_V=self._out.data,
                                saturated=self.pid.saturated, clamped_outputs=self.clamped,
                                time_jumps=self.time_jumps, late_inputs=self.late,
                                safe_output=self.safe)

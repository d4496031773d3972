# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
The amplifier edge of the SMA arm: a lifecycle node that commands the wire voltage.

The output is clamped to [0, max_voltage] (read_only) whatever the PID computed. In real
time a watchdog commands 0 V while an input has not arrived fresh for input_timeout (by
the node's monotonic clock: no synchronised clocks needed, :mod:`.timing`), with an
ERROR diagnostic; output resumes when fresh inputs return. An input that is non-finite,
repeated, out of order or stamped more than ``loop.max_clock_offset`` ahead of the node
clock is refused (counted, diagnostic, throttled log line; the last good state is kept);
a jump of the stamps by more than input_timeout that the arrivals show too (a gap) is
integrated over input_timeout only; a step of the sender's clock is bridged by the
arrival interval. PID gains are live-tunable.
Deactivate commands 0 V once, after which inputs are ignored and nothing is published
(the watchdog too is off). :mod:`.sma_stress_pid` and :mod:`.sma_position_pid` add
their inputs.
"""

from __future__ import annotations

import math
from typing import Any, TypeVar

from rclpy.publisher import Publisher
from std_msgs.msg import Float64

from .endpoints import Endpoints
from .sync import PairedNode
from ..control.pid import Pid
from ..sma.params import PositionPidParams, StressPidParams

__all__ = ['VoltageCommandNode', 'FIRST_DT', 'safe_voltage']

#: dt of the first sample after a (re)start (s): the PID has no previous stamp
FIRST_DT = 1e-3

C = TypeVar('C', StressPidParams, PositionPidParams)


def safe_voltage(v: float, max_voltage: float) -> float:
    """Return ``v`` (V) clamped to the amplifier range [0, max_voltage]; a NaN gives 0 V."""
    return min(max(v, 0.0), max_voltage) if math.isfinite(v) else 0.0


class VoltageCommandNode(PairedNode[C]):
    """
    Base of the nodes that command the wire amplifier: PID, clamp, watchdog, diagnostics.

    Subclasses add their two inputs in :meth:`configure_inputs`, hand each message's
    stamp and value to :meth:`~.sync.PairedNode.store` and implement
    :meth:`~.sync.PairedNode.run_pair`, which calls :meth:`command`.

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
        self.pub: Publisher | None = None
        self._out = Float64()
        self.t_prev: float | None = None
        self.published = 0
        self.stale = 0
        self.time_jumps = 0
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
        self.configure_pair(loop.lockstep, loop.input_timeout, loop.max_clock_offset)
        self.pub = endpoints.publisher(Float64, 'wire_voltage')
        self._out = Float64()
        self.t_prev = None
        self.published = self.stale = self.time_jumps = self.clamped = 0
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
        self.inputs = self.new_pair()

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

    def command(self, setpoint: float, measurement: float,
                out_max: float | None = None) -> None:
        """
        Run the PID for the stored pair's sample and publish the clamped voltage.

        :param out_max: this sample's upper output limit (V), if lower than the PID's.

        Real time: a primary input that took input_timeout longer to come than its
        stream's fastest (it waited upstream or in a queue while a process stalled) is
        not acted on, counted as a late input; a pair whose inputs arrived input_timeout
        apart waits for the watchdog. dt comes from the primary's stamps
        (bridged over a step of its sender's clock).
        """
        assert self.pid is not None
        pair = self.inputs
        if not self.lockstep:
            if pair.primary_clock.late:
                self.late += 1
                return
            if pair.secondary_age() > self.input_timeout:
                return          # the watchdog commands 0 V
        t = pair.t_continuous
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
        if self.monotonic() - self.inputs.oldest_fresh() > self.input_timeout:
            if not self.safe and self.published:
                self.get_logger().error('inputs stale: commanding 0 V')
            self.safe = True
            self.stale += 1
            self.pid.reset(0.0)
            self.t_prev = None
            self.publish(0.0)

    def update_diagnostics(self) -> None:
        """Refresh the diagnostics values from the node's counters."""
        assert self.diag is not None and self.pid is not None
        self.diag.update_counts(published=self.published, rejected_inputs=self.rejected,
                                stale_inputs=self.stale, clock=self.lead,
                                dropped=self.dropped(),
                                clock_steps=self.inputs.clock_steps(),
                                voltage_V=self._out.data,
                                saturated=self.pid.saturated, clamped_outputs=self.clamped,
                                time_jumps=self.time_jumps, late_inputs=self.late,
                                safe_output=self.safe)

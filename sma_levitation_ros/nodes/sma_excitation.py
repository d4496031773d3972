# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
sma_excitation: plays a voltage programme on ``wire_voltage`` for identification, with stops.

The programme (:mod:`..sma.excitation`) starts at the first ``joint_states`` sample after
activation; programme time is that sample's stamp subtracted from each sample's. Each
sample gets one command: the programme's voltage, or 0 V while a safety stop holds
(:class:`~..sma.excitation.Excitation`: the angle outside ``[min_angle, max_angle]``, or
``temperature_estimate`` above ``max_temperature``), clamped to ``[0, max_voltage]``;
after the programme 0 V. Real time: the latest ``temperature_estimate`` younger than
``loop.input_timeout`` is used (none: no temperature stop), and a watchdog commands 0 V
while no ``joint_states`` has arrived for ``loop.input_timeout`` (ages by arrival on the
node's monotonic clock, programme time from the stamps bridged over a step of the
sensor's clock: :mod:`.timing`). Lockstep: each sample's
command waits for that sample's ``temperature_estimate`` (``sma_ekf`` runs beside it), as
the core engine's open-loop run (:mod:`..sma.open_loop`) computes it. Deactivate,
SIGINT and SIGTERM command 0 V once; activating again restarts the programme.
"""

from __future__ import annotations

import math
from typing import Any

from rclpy.publisher import Publisher
from sensor_msgs.msg import JointState, Temperature
from std_msgs.msg import Float64

from .diagnostics import ThrottledWarnings
from .endpoints import Endpoints
from .lifecycle import ManagedNode
from .messages import ClockOffsetError, InputError, read_joint, read_scalar
from .runtime import run_node
from .stamps import now_sec
from .sync import InputPair
from .timing import InputClock, LeadCheck
from .voltage_command import safe_voltage
from ..sma.excitation import Excitation
from ..sma.params import SmaExcitationConfig

__all__ = ['SmaExcitationNode', 'main']


class SmaExcitationNode(ManagedNode[SmaExcitationConfig]):
    """Open-loop excitation source with safety stops."""

    def __init__(self, **node_kwargs: Any) -> None:
        """Create the lifecycle node, unconfigured."""
        super().__init__('sma_excitation', 'excitation', **node_kwargs)
        self.cfg = SmaExcitationConfig()
        self.guard: Excitation | None = None
        self.pub: Publisher | None = None
        self.lead = LeadCheck(math.inf)
        self.inputs = InputPair(True, self.lead)
        #: real time: joint_states' stamps and arrivals
        self.clock = InputClock()
        self.warn = ThrottledWarnings(self)
        self._out = Float64()
        self.t0: float | None = None
        self.t_last = -math.inf          # stamp of the latest sample acted on
        self.t_measured = -math.inf      # arrival (monotonic s) of the latest joint_states
        #: real time: (arrival, monotonic s; degC) of the latest temperature_estimate
        self.temperature: tuple[float, float] | None = None
        self.published = self.rejected = self.stale = 0
        self.safe = False
        self.ended = False

    def configure_node(self, cfg: SmaExcitationConfig, endpoints: Endpoints) -> None:
        """Parse the programme, create the output, the inputs and the real-time watchdog."""
        self.cfg = cfg
        loop = cfg.loop
        self.input_stats.expected_rate = None if loop.lockstep else loop.expected_rate or None
        self.input_stats.checked = ('joint_states',)
        self.guard = cfg.excitation()
        self.lead = LeadCheck(loop.max_clock_offset)
        self.pub = endpoints.publisher(Float64, 'wire_voltage')
        self.published = self.rejected = self.stale = 0
        endpoints.gated_subscription(JointState, 'joint_states', self._on_measurement)
        endpoints.gated_subscription(Temperature, 'temperature_estimate', self._on_temperature)
        if not loop.lockstep:
            endpoints.timer(min(0.01, loop.input_timeout / 2), self._watchdog)

    def activate_node(self) -> None:
        """Start the programme afresh at the next sample."""
        self.guard = self.cfg.excitation()
        self.inputs = InputPair(True, self.lead)
        self.clock = InputClock()
        self.t0 = None
        self.t_last = -math.inf
        self.t_measured = self.monotonic()   # the watchdog waits input_timeout for a sample
        self.temperature = None
        self.safe = False
        self.ended = False

    def deactivate_node(self) -> None:
        """Command 0 V once (the safe output)."""
        self.safe = True
        self.publish(0.0)
        self.get_logger().info('deactivated: commanded 0 V')

    def _on_measurement(self, msg: JointState) -> None:
        try:
            t, theta, _, _ = read_joint(msg, self.cfg.loop.joint_name)
            now, arrival = now_sec(self), self.monotonic()
            if self.cfg.loop.lockstep:
                if self.inputs.set_primary(t, theta, now, arrival):
                    self._run()
                return
            self.lead(t, now)
            t = self.clock.accept(t, arrival)
        except InputError as exc:
            return self.reject(f'joint_states: {exc}', clock=isinstance(exc, ClockOffsetError))
        if self.clock.stepped:
            self.warn('step', f"joint_states: the sensor's clock stepped "
                      f'{self.clock.stepped:+.3g} s: bridged by the arrival time')
        self.t_measured = arrival
        temp = self.temperature
        fresh = temp is not None and arrival - temp[0] <= self.cfg.loop.input_timeout
        self.step(t, theta, temp[1] if fresh and temp is not None else None)

    def _on_temperature(self, msg: Temperature) -> None:
        try:
            t, temperature = read_scalar(msg)
            now, arrival = now_sec(self), self.monotonic()
            if self.cfg.loop.lockstep:
                if self.inputs.set_secondary(t, temperature, now, arrival):
                    self._run()
                return
            self.lead(t, now)
        except InputError as exc:
            return self.reject(f'temperature_estimate: {exc}',
                               clock=isinstance(exc, ClockOffsetError))
        self.temperature = (arrival, temperature)

    def _run(self) -> None:
        pair = self.inputs
        pair.done()
        self.step(pair.t_primary, pair.primary, pair.secondary)

    def step(self, t: float, theta: float, temperature: float | None) -> None:
        """
        Command the voltage for the sample at ``t`` (s), angle ``theta`` (rad).

        :param t: the sample's stamp (real time: on joint_states' continuous timeline).
        """
        guard = self.guard
        assert guard is not None
        if self.t0 is None:
            self.t0 = t
        self.t_last = t
        tp = t - self.t0
        stopped = guard.stopped
        v = guard.command(tp, theta, temperature)
        if guard.stopped and not stopped:
            self.get_logger().warning(f'safety stop at {tp:.3f} s: {guard.stop_reason}: 0 V')
        elif stopped and not guard.stopped:
            self.get_logger().info(f'programme resumed at {tp:.3f} s')
        if not self.ended and guard.finished(tp):
            self.ended = True
            self.get_logger().info(f'programme {guard.programme.spec} ended: 0 V from now on')
        self.safe = False
        self.publish(v)

    def publish(self, v: float) -> None:
        """Publish a voltage, clamped to [0, max_voltage]; a NaN becomes 0 V."""
        assert self.pub is not None
        self._out.data = safe_voltage(v, self.cfg.max_voltage)
        self.pub.publish(self._out)
        self.published += 1

    def _watchdog(self) -> None:
        if not self.active:
            return
        if self.monotonic() - self.t_measured > self.cfg.loop.input_timeout:
            if not self.safe and self.published:
                self.get_logger().error('joint_states stale: commanding 0 V')
            self.safe = True
            self.stale += 1
            self.publish(0.0)

    def reject(self, reason: str, *, clock: bool = False) -> None:
        """Count and log a refused input (``clock``: its stamp is too far ahead: an error)."""
        self.rejected += 1
        self.warn('clock' if clock else 'rejected', f'rejected input: {reason}', error=clock)

    def update_diagnostics(self) -> None:
        """Refresh the diagnostics values from the node's counters."""
        assert self.diag is not None
        guard = self.guard
        self.diag.update_counts(
            published=self.published, rejected_inputs=self.rejected, stale_inputs=self.stale,
            clock=self.lead, dropped={'rejected': self.rejected - self.lead.refused},
            clock_steps=self.clock.steps,
            voltage_V=self._out.data, safe_output=self.safe,
            programme=guard.programme.spec if guard else '',
            programme_time_s=(self.t_last - self.t0) if self.t0 is not None else 0.0,
            programme_ended=self.ended, safety_stops=len(guard.stops) if guard else 0,
            stop_reason=guard.stop_reason if guard else '')


def main(args: list[str] | None = None) -> int:
    """Console entry point."""
    return run_node(SmaExcitationNode, args)


if __name__ == '__main__':
    raise SystemExit(main())

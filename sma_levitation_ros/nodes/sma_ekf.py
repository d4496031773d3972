# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
sma_ekf: angle measurements and the applied voltage -> theta, omega, sigma, T estimates.

Besides the state it publishes what the filter learns about the wire's heat balance
(``heat_balance_estimate``: the relative error of the convective loss and the offset of
the ambient temperature) and the heating governor's two voltage limits
(``heating_limit``, :mod:`..sma.governor`), which sma_sliding_mode passes on.

dt comes from the measurement stamps. The prediction over a measurement interval uses,
first choice, the voltage the amplifier applied over it, when the measurement carries it
(joint_states effort, V: the simulator's does, a rig whose DAQ samples the amplifier's
output monitor can): the filter then heats the wire as the amplifier did, whatever
commands were lost or late on the way. A measurement without effort (an encoder alone)
is predicted with the commands on ``wire_voltage``: in lockstep the one that answered
the previous estimate (the measurement is fused only once it has arrived); in real time
the node keeps the commands with their arrival times (its monotonic clock), maps the
measurement interval onto that clock through the measurements' own arrivals
(:meth:`.timing.InputClock.to_arrival`, no synchronised clocks needed) and predicts
piecewise, each stretch of the interval with the command then in force, a command older
than command_timeout taken as 0 V, as the amplifier takes it.

Voltages are clamped to the amplifier range [0, max_voltage] before they are used, as the
amplifier clamps them. A non-finite value, unknown joint, a stamp repeated, back in time
or more than ``loop.max_clock_offset`` ahead of the node clock is refused (counted,
diagnostic, throttled log line; the filter keeps its state); a gap between measurements
longer than ``loop.input_timeout`` restarts the filter instead of predicting through it.
In real time a step of the sensor's clock is bridged by the arrival interval
(:class:`~.timing.InputClock`), not taken for a gap.

A lifecycle node (:class:`~.lifecycle.ManagedNode`): activate restarts the filter from
rest; while inactive the inputs are ignored and no estimate is published.
"""

from __future__ import annotations

from collections import deque
import math
from typing import Any

from rclpy.publisher import Publisher
from sensor_msgs.msg import FluidPressure, JointState, Temperature
from std_msgs.msg import Float64

from .diagnostics import OK, ThrottledWarnings, WARN
from .endpoints import Endpoints
from .lifecycle import ManagedNode
from .messages import (ClockOffsetError, HEAT_BALANCE_NAMES, HEATING_LIMIT_NAMES,
                       InputError, JointWriter, NamedWriter, read_joint, ScalarWriter)
from .runtime import run_node
from .stamps import now_sec
from .timing import InputClock, LeadCheck
from ..sma.ekf import SmaEkf
from ..sma.governor import HeatingGovernor
from ..sma.params import EstimatorLoopParams, SmaEkfConfig

__all__ = ['SmaEkfNode', 'main']

#: prediction sub-step for long gaps (s)
MAX_STEP_S = 1e-3
#: real time: commands kept for piecewise prediction
HISTORY = 256


class SmaEkfNode(ManagedNode[SmaEkfConfig]):
    """EKF node."""

    def __init__(self, **node_kwargs: Any) -> None:
        """Create the lifecycle node, unconfigured."""
        super().__init__('sma_ekf', 'estimator', **node_kwargs)
        self.loop = EstimatorLoopParams()
        self.max_voltage = 0.0
        self.command_timeout = 0.0
        self.ekf: SmaEkf | None = None
        self.governor: HeatingGovernor | None = None
        self.pub_state: Publisher | None = None
        self.pub_balance: Publisher | None = None
        self.pub_limit: Publisher | None = None
        self.pub_stress: Publisher | None = None
        self.pub_temp: Publisher | None = None
        self._w_state = JointWriter('')
        self._w_stress = ScalarWriter(FluidPressure)
        self._w_temp = ScalarWriter(Temperature)
        self._w_balance = NamedWriter(HEAT_BALANCE_NAMES, 'position')
        self._w_limit = NamedWriter(HEATING_LIMIT_NAMES, 'effort')
        self._limits = (0.0, 0.0)
        self.warn = ThrottledWarnings(self)
        self.lead = LeadCheck(math.inf)
        #: real time: the measurements' stamps and arrivals
        self.clock = InputClock()
        self.voltage = 0.0
        #: real time: (arrival time, monotonic s, voltage) of recent commands, oldest first
        self._history: deque[tuple[float, float]] = deque(maxlen=HISTORY)
        self._v_at_last = (-math.inf, 0.0)    # (arrival s, V) of the command in force
        self.t_last: float | None = None
        self._pending: tuple[float, float, float | None] | None = None
        self._voltages_since_estimate = 0
        self.from_applied = 0      # measurement intervals predicted with the applied voltage
        self.from_commands = 0     # ... with the commands (the measurement had no effort)
        self.rejected = 0
        self.clamped = 0

    def configure_node(self, cfg: SmaEkfConfig, endpoints: Endpoints) -> None:
        """Build the filter, create topics."""
        self.loop = cfg.loop
        # real time: one joint_states per sample (diagnostics WARN below 90 % of it)
        self.input_stats.expected_rate = (None if cfg.loop.lockstep
                                          else cfg.loop.expected_rate or None)
        self.input_stats.checked = ('joint_states',)
        self.max_voltage = cfg.max_voltage
        self.command_timeout = cfg.command_timeout
        self.ekf = SmaEkf(cfg.model, cfg.ekf)
        self.governor = HeatingGovernor(cfg.governor, cfg.max_voltage)
        self.pub_state = endpoints.publisher(JointState, 'state_estimate')
        self.pub_balance = endpoints.publisher(JointState, 'heat_balance_estimate')
        self.pub_limit = endpoints.publisher(JointState, 'heating_limit')
        self.pub_stress = endpoints.publisher(FluidPressure, 'stress_estimate')
        self.pub_temp = endpoints.publisher(Temperature, 'temperature_estimate')
        endpoints.gated_subscription(JointState, 'joint_states', self._on_measurement)
        endpoints.gated_subscription(Float64, 'wire_voltage', self._on_voltage)
        self._w_state = JointWriter(cfg.loop.joint_name)
        self.lead = LeadCheck(cfg.loop.max_clock_offset)
        self.from_applied = self.from_commands = self.rejected = self.clamped = 0
        self._restart()

    def activate_node(self) -> None:
        """Restart the filter from rest: the arm moved while the node was inactive."""
        self._restart()

    def _restart(self) -> None:
        assert self.ekf is not None
        self.ekf.reset()
        self.voltage = 0.0
        self._history.clear()
        self._v_at_last = (-math.inf, 0.0)
        self.t_last = None
        self._pending = None
        self._voltages_since_estimate = 0
        self.clock = InputClock()

    def _on_voltage(self, msg: Float64) -> None:
        v = msg.data
        if not math.isfinite(v):
            self._reject('non-finite voltage')
            return
        self.voltage = self._clamp(v)
        self.clamped += self.voltage != v
        if not self.loop.lockstep:
            self._history.append((self.monotonic(), self.voltage))
        self._voltages_since_estimate += 1
        if self._pending is not None:
            pending = self._pending
            self._pending = None
            self._fuse(*pending)

    def _on_measurement(self, msg: JointState) -> None:
        try:
            t, y, _, effort = read_joint(msg, self.loop.joint_name)
            self.lead(t, now_sec(self))
            if not self.loop.lockstep:      # dt from the stamps, bridged over clock steps
                self.clock.accept(t, self.monotonic())
        except InputError as exc:
            self._reject(f'joint_states: {exc}', clock=isinstance(exc, ClockOffsetError))
            return
        if not self.loop.lockstep and self.clock.stepped:
            self.warn('step', f"joint_states: the sensor's clock stepped "
                      f'{self.clock.stepped:+.3g} s: bridged by the arrival time')
        applied = self._clamp(effort) if len(msg.effort) else None
        if (applied is None and self.loop.lockstep and self.t_last is not None
                and not self._voltages_since_estimate):
            if self._pending is not None:      # the command never came: use the held one
                self._fuse(*self._pending)
            self._pending = (t, y, None)
            return
        self._fuse(t, y, applied)

    def _fuse(self, stamp: float, y: float, applied: float | None) -> None:
        """
        Predict to the measurement stamped ``stamp`` (s), update with it, publish.

        Real time: dt and the stretches of the piecewise prediction are on the
        measurements' continuous timeline (the last one :attr:`clock` accepted).
        """
        ekf = self.ekf
        assert ekf is not None and self.diag is not None
        lockstep = self.loop.lockstep
        t = stamp if lockstep else self.clock.t
        if self.t_last is not None:
            dt = t - self.t_last
            if dt <= 0.0:
                self._reject(f'measurement stamp went back or repeated (dt={dt:.3g} s)')
                return
            if dt > self.loop.input_timeout:
                ekf.reset()
                self.warn('gap', f'joint_states: gap of {dt:.3g} s: filter reset')
            elif applied is not None:
                self.from_applied += 1
                self._predict(applied, dt)
                if not lockstep:            # keeps the command in force current
                    a = self.clock.to_arrival(t)
                    self._predict_piecewise(a, a)
            else:
                self.from_commands += 1
                if lockstep:
                    self._predict(self.voltage, dt)
                else:
                    self._predict_piecewise(self.clock.to_arrival(self.t_last),
                                            self.clock.to_arrival(t))
        ekf.update(y)
        self.t_last = t
        self._voltages_since_estimate = 0
        x, p = ekf.x, ekf.P
        assert self.pub_state and self.pub_stress and self.pub_temp and self.governor
        assert self.pub_balance and self.pub_limit
        limits = self.governor.limits(ekf)
        self._limits = (limits.approach, limits.hold)
        self.pub_limit.publish(self._w_limit.fill(stamp, *self._limits))
        self.pub_balance.publish(self._w_balance.fill(stamp, float(x[5]), float(x[6])))
        self.pub_state.publish(self._w_state.fill(stamp, float(x[0]), float(x[1])))
        self.pub_stress.publish(self._w_stress.fill(stamp, float(x[2]), float(p[2, 2])))
        self.pub_temp.publish(self._w_temp.fill(stamp, float(x[3]), float(p[3, 3])))

    def _clamp(self, voltage: float) -> float:
        """Clamp to the amplifier range [0, max_voltage], as the amplifier does."""
        return min(max(voltage, 0.0), self.max_voltage)

    def _predict(self, voltage: float, dt: float) -> None:
        assert self.ekf is not None
        # within 0.1 % of a whole number of sub-steps: no more (real-time stamps near
        # 1.8e9 s resolve 0.24 us, and a period of 1.0002 ms is one step, not two)
        steps = max(1, math.ceil(dt / MAX_STEP_S - 1e-3))
        for _ in range(steps):
            self.ekf.predict(voltage, dt / steps)

    def _predict_piecewise(self, t0: float, t1: float) -> None:
        """
        Predict from t0 to t1 (the node's monotonic clock) with the commands then in force.

        Then forget the commands that are no longer needed.
        """
        hist = self._history
        t_v, v = self._v_at_last
        start = t0
        while hist and hist[0][0] <= t0:      # arrived before the interval: in force
            t_v, v = hist.popleft()
        while hist and hist[0][0] < t1:
            t_cmd, v_next = hist.popleft()
            if t_cmd > start:
                self._predict_held(t_v, v, start, t_cmd)
                start = t_cmd
            t_v, v = t_cmd, v_next
        self._predict_held(t_v, v, start, t1)
        self._v_at_last = (t_v, v)

    def _predict_held(self, t_v: float, v: float, start: float, stop: float) -> None:
        """
        Predict from start to stop with the command v that arrived at t_v.

        From t_v + command_timeout on with 0 V, as the amplifier does when its command
        goes stale (a dead controller): the estimate keeps tracking a cooling wire.
        """
        expiry = t_v + self.command_timeout
        if expiry < stop:
            if expiry > start:
                self._predict(v, expiry - start)
            start, v = max(start, expiry), 0.0
        if stop > start:
            self._predict(v, stop - start)

    def _reject(self, reason: str, *, clock: bool = False) -> None:
        assert self.diag is not None
        self.rejected += 1
        self.warn('clock' if clock else 'rejected', f'rejected input: {reason}', error=clock)

    def update_diagnostics(self) -> None:
        """Refresh the diagnostics values from the node's counters."""
        assert self.ekf is not None and self.diag is not None
        h = self.ekf.health
        v = self.diag.values
        v['updates'] = h.updates
        v['gated_measurements'] = h.gated
        v['clamped_commands'] = self.clamped
        v['intervals_predicted_with_applied_voltage'] = self.from_applied
        v['intervals_predicted_with_commands'] = self.from_commands
        v['filter_resets'] = h.resets
        v['covariance_trace'] = float(self.ekf.P.trace())
        v['last_nis'] = self.ekf.last_nis
        v['loss_scale_error'] = float(self.ekf.x[5])
        v['ambient_offset_degC'] = float(self.ekf.x[6])
        v['onset_corrections'] = h.onset_corrections
        v['before_first_transformation'] = self.ekf.on_virgin_curve
        v['heating_limit_approach_V'] = self._limits[0]
        v['heating_limit_hold_V'] = self._limits[1]
        refused = self.rejected + h.rejected_inputs
        self.diag.update_counts(published=h.updates, rejected_inputs=refused, stale_inputs=0,
                                clock=self.lead,
                                dropped={'rejected': refused - self.lead.refused},
                                clock_steps=self.clock.steps)
        if self.diag.level != OK:
            pass
        elif h.resets:
            self.diag.report(WARN, 'numerical reset happened')
        else:
            self.diag.report(OK, 'estimating')


def main(args: list[str] | None = None) -> int:
    """Console entry point."""
    return run_node(SmaEkfNode, args)


if __name__ == '__main__':
    raise SystemExit(main())

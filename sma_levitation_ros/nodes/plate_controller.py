# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
The plate controller node (the amplifier edge), shared by plate_modal_lqr and plate_one_dof.

gap_sensors (gaps and dynamic coil currents of the five units) -> the core controller's
``update(y)`` -> coil_voltage (five dynamic voltages). The output is clamped to the
read-only amplifier limit (total voltage R I0 + v within +-max_voltage) whatever the
controller computed, and is never NaN. An input with a NaN, arrays of the wrong length,
names other than gap_1..gap_5, a stamp back in time or more than ``loop.max_clock_offset``
ahead of the node clock is refused (counted, diagnostic, throttled log line; the last
good output stays). In real time, while no fresh gap input has arrived for input_timeout
(by the node's monotonic clock, :mod:`.timing`: no synchronised clocks needed), the node
stops commanding and raises an ERROR diagnostic at once; a sample that took input_timeout
longer to come than the stream's fastest is late and not computed; a step of the
sensors' clock is bridged. Without measurements no command is safe (zero
dynamic voltage, the bias currents only, lets the plate touch down in about 0.1 s), so
the amplifiers' own command timeout takes over (plate_sim: its local 1-DOF fallback).
The estimator restarts from the equilibrium when fresh input returns. In lockstep the
controller runs once per sample stamp; a jump of the stamps by more than input_timeout
restarts the estimator too.

A lifecycle node (:class:`~.lifecycle.ManagedNode`): activate restarts the estimator
from the equilibrium; deactivate stops commanding, the documented safe behaviour (the
amplifiers' command timeout takes over), and the inputs are then ignored.
"""

from __future__ import annotations

import math
from typing import Any, Callable, TypeVar

import numpy as np
from rclpy.publisher import Publisher
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from .diagnostics import ThrottledWarnings
from .endpoints import Endpoints
from .lifecycle import ManagedNode
from .messages import check_order, ClockOffsetError, InputError, read_stamp
from .parameters import StartupError
from .plate_sim import coil_voltage_msg, GAP_NAMES
from .runtime import run_node
from .stamps import now_sec
from .timing import InputClock, LeadCheck
from ..levitation.controllers import DiscreteLqg
from ..levitation.model import ModelError, N_UNITS
from ..levitation.params import PlateLoopParams, PlateModalLqrConfig

__all__ = ['read_gap_sensors', 'PlateControllerNode', 'controller_main']

C = TypeVar('C', bound=PlateModalLqrConfig)

#: finite readings beyond these are not gaps or coil currents of a rig: refused
GAP_BOUND = 1.0          # m
CURRENT_BOUND = 1e3      # A


def read_gap_sensors(msg: JointState) -> tuple[float, np.ndarray]:
    """
    (stamp s, y = [z_1..5 (m), i_1..5 (A)]) of a gap_sensors message, in unit order.

    :raises InputError: names other than gap_1..gap_5, arrays of the wrong length, a
        malformed stamp, or a non-finite value or one beyond GAP_BOUND / CURRENT_BOUND.
    """
    names = list(msg.name)
    if sorted(names) != sorted(GAP_NAMES) or len(names) != N_UNITS:
        raise InputError(f'names {names} are not {list(GAP_NAMES)}')
    if len(msg.position) != N_UNITS or len(msg.effort) != N_UNITS:
        raise InputError(f'{len(msg.position)} positions and {len(msg.effort)} efforts '
                         f'for {N_UNITS} gaps')
    y = np.empty(2 * N_UNITS)
    if names == list(GAP_NAMES):
        y[:N_UNITS] = msg.position
        y[N_UNITS:] = msg.effort
    else:
        order = [names.index(n) for n in GAP_NAMES]
        pos, eff = list(msg.position), list(msg.effort)
        y[:N_UNITS] = [pos[j] for j in order]
        y[N_UNITS:] = [eff[j] for j in order]
    if not np.all(np.isfinite(y)):
        raise InputError('non-finite gap or current')
    if np.abs(y[:N_UNITS]).max() > GAP_BOUND or np.abs(y[N_UNITS:]).max() > CURRENT_BOUND:
        raise InputError(f'gap or current beyond {GAP_BOUND:g} m / {CURRENT_BOUND:g} A')
    return read_stamp(msg.header.stamp), y


class PlateControllerNode(ManagedNode[C]):
    """
    Gap sensors -> dynamic coil voltages, through a core DiscreteLqg.

    :param executable: the node's name in the interface table.
    :param factory: builds the controller from the node's parameters.
    :param diagnostics_name: the name of its /diagnostics status.
    """

    def __init__(self, executable: str, factory: Callable[[C], DiscreteLqg],
                 diagnostics_name: str, **node_kwargs: Any) -> None:
        """Create the lifecycle node, unconfigured."""
        super().__init__(executable, diagnostics_name, **node_kwargs)
        self.factory = factory
        self.loop = PlateLoopParams()
        self.ctrl: DiscreteLqg | None = None
        self.pub: Publisher | None = None
        self._out = coil_voltage_msg()
        self.warn = ThrottledWarnings(self)
        self.lead = LeadCheck(math.inf)
        self.clock = InputClock()         # real time: the gap samples' stamps and arrivals
        self.v = np.zeros(N_UNITS)
        self.t_done = -math.inf           # stamp of the last computed sample
        self.published = 0
        self.saturated_commands = 0     # commands the controller clamped to its limits
        self.rejected = 0
        self.late = 0
        self.repeated = 0
        self.time_jumps = 0
        self.stale = 0
        self.safe = False

    def configure_node(self, cfg: C, endpoints: Endpoints) -> None:
        """Build the controller (parameters all start-up only), create topics."""
        try:
            self.ctrl = self.factory(cfg)
        except ModelError as exc:
            raise StartupError(f'{self.get_name()}: {exc}') from None
        self.loop = cfg.loop
        # real time: one gap sample per period (lockstep runs at the speed it can)
        self.input_stats.expected_rate = None if cfg.loop.lockstep else cfg.sample_rate
        self.pub = endpoints.publisher(Float64MultiArray, 'coil_voltage')
        endpoints.gated_subscription(JointState, 'gap_sensors', self._on_gaps)
        self.v[:] = 0.0
        self.t_done = -math.inf
        self.lead = LeadCheck(cfg.loop.max_clock_offset)
        self.clock = InputClock(late_after=cfg.loop.input_timeout)
        self.published = self.saturated_commands = self.rejected = self.late = 0
        self.repeated = self.time_jumps = self.stale = 0
        self.safe = False
        if not cfg.loop.lockstep:
            endpoints.timer(min(0.01, cfg.loop.input_timeout / 2), self._watchdog)

    def activate_node(self) -> None:
        """Restart the estimator from the equilibrium; wait for a fresh input."""
        assert self.ctrl is not None
        self.ctrl.reset()
        self.clock = InputClock(late_after=self.loop.input_timeout)
        self.t_done = -math.inf

    def deactivate_node(self) -> None:
        """Stop commanding: the amplifiers' command timeout takes over."""
        self.safe = True
        self.get_logger().info("deactivated: no command (the amplifiers' command timeout "
                               'takes over)')

    def _on_gaps(self, msg: JointState) -> None:
        assert self.ctrl is not None
        lockstep = self.loop.lockstep
        try:
            t, y = read_gap_sensors(msg)
            self.lead(t, now_sec(self))
            if lockstep:
                check_order(t, self.t_done)
            else:                       # refuses a repeat too
                self.clock.accept(t, self.monotonic())
        except InputError as exc:
            return self._reject(f'gap_sensors: {exc}', clock=isinstance(exc, ClockOffsetError))
        if lockstep and t == self.t_done:   # a resent sample: computed already
            self.repeated += 1
            return
        if not lockstep:
            if self.clock.stepped:
                self.warn('step', "gap_sensors: the sensors' clock stepped "
                          f'{self.clock.stepped:+.3g} s: bridged by the arrival time')
            if self.clock.late:
                self.late += 1          # waited upstream or in a queue: not computed
                return
        if self.safe:                   # fresh input after a stale spell: start over
            self.ctrl.reset()
            self.safe = False
        elif (self.loop.lockstep and self.published
              and t - self.t_done > self.loop.input_timeout):
            self.time_jumps += 1        # a jump of the sample stamps: the estimate is stale
            self.warn('gap_sensors', f'gap_sensors stamps jumped {t - self.t_done:.3g} s: '
                      'estimator restarted')
            self.ctrl.reset()
        self.t_done = t
        self.publish(self.ctrl.update(y))
        self.saturated_commands += self.ctrl.saturated

    def publish(self, v: np.ndarray) -> None:
        """Publish dynamic voltages, clamped to the amplifier; a NaN becomes 0 V."""
        ctrl = self.ctrl
        assert ctrl is not None and self.pub is not None
        out = np.where(np.isfinite(v), v, 0.0)
        np.clip(out, ctrl.v_min, ctrl.v_max, out=out)
        self.v[:] = out
        self._out.data = out.tolist()
        self.pub.publish(self._out)
        self.published += 1

    def _watchdog(self) -> None:
        if not self.active:
            return
        if self.clock.age(self.monotonic()) > self.loop.input_timeout:
            self.stale += 1
            if not self.safe:
                self.safe = True
                if self.published:
                    self.get_logger().error("gap input stale: no command (the amplifiers' "
                                            'command timeout takes over)')
                assert self.diag is not None
                self.update_diagnostics()         # the ERROR goes out at once, not in 1 s
                self.diag.publish()

    def _reject(self, reason: str, *, clock: bool = False) -> None:
        self.rejected += 1
        self.warn('clock' if clock else 'rejected', f'rejected input: {reason}', error=clock)

    def update_diagnostics(self) -> None:
        """Refresh the diagnostics values from the node's counters."""
        assert self.ctrl is not None and self.diag is not None
        self.diag.update_counts(published=self.published, rejected_inputs=self.rejected,
                                stale_inputs=self.stale, clock=self.lead,
                                dropped={'rejected': self.rejected - self.lead.refused,
                                         'late': self.late},
                                late_inputs=self.late, clock_steps=self.clock.steps,
                                repeated_inputs=self.repeated,
                                time_jumps=self.time_jumps,
                                max_abs_voltage_V=float(np.max(np.abs(self.v))),
                                saturated=self.ctrl.saturated,
                                saturated_commands=self.saturated_commands,
                                safe_output=self.safe)


def controller_main(cls: type[PlateControllerNode], args: list[str] | None = None) -> int:
    """Console entry point of a controller node class."""
    return run_node(cls, args)

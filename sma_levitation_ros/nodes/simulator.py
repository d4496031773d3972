# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Time keeping shared by the simulator nodes: lockstep with resends, or real time.

Lockstep: publishes the sample (and /clock, every CLOCK_PERIOD_S of simulated time), and
advances one sample when the command for it has arrived; after ``lockstep_timeout`` of
wall time (the first sample: ``lockstep_start_timeout``, while the loop's endpoints may
still be matching) it counts a missed deadline and publishes the same sample again
(``lockstep_resends`` times) before advancing with the last command. Real time: a timer
on the monotonic clock steps the plant at its rate, catching up after late ticks (up to
MAX_CATCH_UP samples per tick; a longer stall is skipped and counted as an overrun), and
from the first sample whose time is more than ``command_timeout`` after the last
command's arrival the plant's safe command holds (also inside a catch-up: a stall of the
simulator does not stretch the timeout).

A real-time sample is stamped as a DAQ stamps it, with the ROS clock's time of the
instant it represents (not of its publication): the sample's monotonic time plus the
ROS clock's offset from the monotonic clock, measured at each tick. A change of that
offset (NTP slewing, drift) is followed smoothly, at most STAMP_SLEW of a period per
sample, so stamp differences stay within that of whole periods and an estimator
integrating over them integrates the plant's time; a change of more than
STAMP_STEP_S (the ROS clock was stepped) is followed at once, counted and logged.
Both stop at ``stop_time``; ``~/start`` starts.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np
from rclpy.node import Node
from rclpy.timer import Timer
from rosgraph_msgs.msg import Clock
from std_srvs.srv import Trigger

from .diagnostics import ERROR, OK, ThrottledWarnings, too_many_dropped, WARN
from .endpoints import Endpoints
from .parameters import ParamBinding
from .stamps import sec_to_stamp
from .. import interfaces
from ..sma.params import SimNodeParams

__all__ = ['SimulatorNode']

#: late real-time ticks catch up at most this many samples (0.1 s at 1 kHz)
MAX_CATCH_UP = 100
#: command latency percentiles are over this many most recent samples
LATENCY_WINDOW = 16384
#: lockstep: /clock goes out with the first sample and then once per this much simulated
#: time (s). The other nodes' clocks drive only their diagnostics timers and the check
#: that a stamp is not ahead of the clock (by 1 s), so they need no tick per sample;
#: each /clock costs every sim-time node a message and a callback.
CLOCK_PERIOD_S = 0.01
#: real time: a change of the ROS clock's offset from the monotonic clock of more than
#: this (s) is a step of the ROS clock: the stamps follow it at once
STAMP_STEP_S = 1e-3
#: ... a smaller one is followed at this fraction of the difference per tick, at most
#: STAMP_SLEW of a sample period per sample
STAMP_GAIN = 0.01
STAMP_SLEW = 0.01
#: an offset measurement whose two monotonic reads are further apart than this (s; the
#: process was preempted between them) is not used
OFFSET_READ_S = 50e-6


class SimulatorNode(Node):
    """
    Base of the simulators: parameters, endpoints, diagnostics and the time keeping.

    A subclass calls ``super().__init__(executable)``, builds its plant from
    ``self.params.value`` and its endpoints through ``self.endpoints``, implements the
    four plant hooks and ends its ``__init__`` with :meth:`keep_time`.

    :param executable: the node's name in the interface table.
    :raises StartupError: a bad parameter file or value; says why.
    """

    def __init__(self, executable: str, **node_kwargs: Any) -> None:
        """Declare the parameters; create the diagnostics and ``~/start``."""
        exe = interfaces.executable(executable)
        super().__init__(exe.node_name, **node_kwargs)
        #: the node's monotonic clock (s): sample times, command arrivals; tests inject one
        self.monotonic = time.monotonic
        self.params = ParamBinding(self, exe.config, is_live=exe.is_live)
        node_cfg: SimNodeParams = self.params.value.node
        self.node_cfg = node_cfg
        self.endpoints = Endpoints(self, exe, lockstep=node_cfg.lockstep)
        self.diag = self.endpoints.diagnostics('simulator', self._diagnostics_tick)
        self.warn = ThrottledWarnings(self)
        self.dt = 0.0
        self.k = 0
        self.command_wall = -math.inf
        self.commands = 0
        self.rejected = 0
        self.missed = 0
        self.resent = 0
        self._resends = 0
        self.on_time = 0
        self.samples = 0
        self._commands_since_tick = 0
        self.answered = 0
        self.answered_within_period = 0
        self._answered_this = True
        self._latency = np.zeros(LATENCY_WINDOW)
        self.running = False
        self.finished = False
        self._waiting_since = 0.0
        self._t0_wall = 0.0
        #: real time: the ROS clock minus the monotonic clock (s) the stamps use
        self.stamp_offset = 0.0
        self.clock_steps = 0
        self._received = self._dropped = 0      # commands at the last diagnostics
        self.overruns = 0
        self.stale_spells = 0
        self.stale_since = 0.0      # ROS time (s) the latest stale spell began; 0: none yet
        self.command_stale = False
        self._timer: Timer | None = None
        self._pub_clock = (self.endpoints.publisher(Clock, '/clock') if node_cfg.lockstep
                           else None)
        self._clock_msg = Clock()
        self._clock_every = 1
        self.create_service(Trigger, '~/start', self._on_start)

    def timing_summary(self) -> str:
        """Return how the simulator keeps time, for its start-up line."""
        mode = ('lockstep (publishes /clock, one sample per command)'
                if self.node_cfg.lockstep else 'real time')
        state = 'running' if self.running else 'waiting for ~/start'
        return f'{mode}, {1.0 / self.dt:g} Hz samples, {state}'

    def keep_time(self, dt: float) -> None:
        """
        Keep time with sample period ``dt`` (s): the lockstep watchdog; autostart if asked.

        Call at the end of the subclass's ``__init__``, when plant and publishers exist.
        """
        self.dt = dt
        self._clock_every = max(1, int(round(CLOCK_PERIOD_S / dt)))
        if self.node_cfg.lockstep:
            self._timer = self.endpoints.timer(min(0.05, self.node_cfg.lockstep_timeout / 4),
                                               self._lockstep_watchdog)
        if self.node_cfg.autostart:
            self.start()

    # ------------------------------------------------------------ plant hooks
    def step_plant(self) -> bool:
        """Advance the plant one sample with the held command; True ends the run."""
        raise NotImplementedError

    def publish_sample(self, t: float) -> None:
        """Measure and publish the current sample stamped ``t`` (s)."""
        raise NotImplementedError

    def resend_sample(self) -> None:
        """Publish the current sample's measurement again, unchanged."""
        raise NotImplementedError

    def hold_safe_command(self) -> None:
        """Replace the held command by the safe one (once per stale spell, real time)."""
        raise NotImplementedError

    def update_diag(self) -> None:
        """Counters of the time keeping; subclasses add their own and call this."""
        v = self.diag.values
        v['sim_time_s'] = self.sim_time
        v['samples'] = self.samples
        v['commands'] = self.commands
        v['samples_with_command'] = self.on_time
        v['missed_deadlines'] = self.missed
        v['resent_samples'] = self.resent
        v['rejected_commands'] = self.rejected
        v['overrun_samples'] = self.overruns
        v['ros_clock_steps'] = self.clock_steps
        v['stale_command_spells'] = self.stale_spells
        # as text: a float status value has 6 significant digits, too few for a stamp
        v['last_stale_spell_start_s'] = f'{self.stale_since:.6f}'
        v['samples_answered'] = self.answered
        v['samples_answered_within_period'] = self.answered_within_period
        n = min(self.answered, LATENCY_WINDOW)
        if n:
            p50, p99 = np.percentile(self._latency[:n], (50.0, 99.0))
            v['command_latency_p50_ms'] = 1e3 * float(p50)
            v['command_latency_p99_ms'] = 1e3 * float(p99)

    def _diagnostics_tick(self) -> None:
        """Before each status: the counters, and ERROR on too many refused commands."""
        self.update_diag()
        received, dropped = self.commands + self.rejected, self.rejected
        new_received, new_dropped = received - self._received, dropped - self._dropped
        self._received, self._dropped = received, dropped
        if self.diag.level != ERROR and too_many_dropped(new_dropped, new_received):
            self.diag.report(ERROR, f'{new_dropped} of {new_received} commands refused in '
                             'the last period')

    # ------------------------------------------------------------------ control
    def start(self) -> bool:
        """Begin stepping (idempotent)."""
        if self.running:
            return False
        self.running = True
        self._t0_wall = self.monotonic()
        offset = self._clock_offset()
        self.stamp_offset = offset if offset is not None else self._ros_now() - self._t0_wall
        if not self.node_cfg.lockstep:
            self._timer = self.endpoints.timer(self.dt, self._realtime_tick)
        self._publish()
        self.diag.report(OK, 'running')
        return True

    def _on_start(self, request: Trigger.Request, response: Trigger.Response
                  ) -> Trigger.Response:
        response.success = self.start()
        response.message = 'started' if response.success else 'already running'
        return response

    @property
    def sim_time(self) -> float:
        """Return the simulated time of the current sample (s)."""
        return self.k * self.dt

    def command_received(self) -> None:
        """
        Book a valid command the subclass has just stored; in lockstep, advance.

        The first command after a sample answers it: its latency is the wall time
        since the sample was published. The first command of all is logged.
        """
        now = self.command_wall = self.monotonic()
        if not self.commands:
            self.get_logger().info('inputs arriving: the first command')
        self.commands += 1
        self.command_stale = False
        if not self._answered_this:
            self._answered_this = True
            latency = now - self._waiting_since
            self._latency[self.answered % LATENCY_WINDOW] = latency
            self.answered += 1
            self.answered_within_period += latency <= self.dt
        self._commands_since_tick += 1
        if self.node_cfg.lockstep and self.running and not self.finished:
            self.on_time += 1
            self._advance()

    # -------------------------------------------------------------------- steps
    def _at_stop(self) -> bool:
        stop = self.node_cfg.stop_time
        return stop > 0.0 and self.sim_time >= stop - 0.5 * self.dt

    def _advance(self) -> None:
        self._resends = 0
        if self.step_plant():
            return self._end_run()
        self.k += 1
        if self._at_stop():
            self.finished = True
            self._publish()
            self.diag.report(OK, f'finished at {self.sim_time:.3f} s')
            self.update_diag()
            self.diag.publish()             # the final counts now, not at the next tick
            return
        self._publish()

    def _end_run(self) -> None:
        """Stop and report at once: the plant ended the run (e.g. a touchdown)."""
        self.finished = True
        self.update_diag()
        self.diag.publish()

    def _lockstep_watchdog(self) -> None:
        if not self.running or self.finished:
            return
        cfg = self.node_cfg
        timeout, first = cfg.lockstep_timeout, cfg.lockstep_start_timeout
        if self.k == 0 and not self.answered and not self._resends:
            # the first sample: the nodes may still be matching their endpoints; it
            # reaches each reader when it matches (transient-local), a resend would
            # only repeat it
            timeout = first
        if self.monotonic() - self._waiting_since > timeout:
            self.missed += 1
            self.diag.report(WARN, f'missed deadline at t={self.sim_time:.3f} s')
            if self._resends < cfg.lockstep_resends:
                self._resends += 1
                self.resent += 1
                self.resend_sample()
                self._waiting_since = self.monotonic()
            else:
                self._advance()
        self.update_diag()

    def _realtime_tick(self) -> None:
        if self.finished:
            if self._timer is not None:
                self._timer.cancel()
            return
        if self._commands_since_tick:
            self.on_time += 1
        self._commands_since_tick = 0
        now = self.monotonic()
        if now - self.command_wall <= self.node_cfg.command_timeout:
            self.diag.report(OK, 'running')
        behind = int((now - self._t0_wall) / self.dt) - self.k
        if behind > MAX_CATCH_UP:       # a stall longer than the catch-up: skip it
            skipped = behind - MAX_CATCH_UP
            self.overruns += skipped
            self._t0_wall += skipped * self.dt
            behind = MAX_CATCH_UP
        if behind < 1:                  # an early tick: the plant is not behind
            return
        self._follow_ros_clock(behind)
        timeout = self.node_cfg.command_timeout
        for _ in range(behind):
            # the sample's own wall time: after a stall of this process the catch-up
            # goes safe where the amplifier's timeout would have, not at the next tick
            if (not self.command_stale
                    and self._t0_wall + self.k * self.dt - self.command_wall > timeout):
                self._go_safe()
            if self.step_plant():
                return self._end_run()
            self.k += 1
        if self._at_stop():
            self.finished = True
            self.diag.report(OK, f'finished at {self.sim_time:.3f} s')
        self._publish()
        if self.finished or self.samples % 100 == 0:
            self.update_diag()

    def _go_safe(self) -> None:
        """Begin a stale spell: the safe command, an ERROR published at once."""
        self.command_stale = True
        self.stale_spells += 1
        self.stale_since = self._stamp()                  # the sample the timeout hit
        self.hold_safe_command()
        self.diag.report(ERROR, 'command stale: safe command')
        self.update_diag()
        self.diag.publish()

    def _publish(self) -> None:
        t = self.sim_time if self.node_cfg.lockstep else self._stamp()
        self.samples += 1
        if self._pub_clock is not None and (self.k % self._clock_every == 0
                                            or self.finished):
            sec_to_stamp(t, self._clock_msg.clock)
            self._pub_clock.publish(self._clock_msg)
        self.publish_sample(t)
        self._waiting_since = self.monotonic()
        self._answered_this = False

    # --------------------------------------------------------- real-time stamps
    def _ros_now(self) -> float:
        """Return the node's ROS clock (s)."""
        return self.get_clock().now().nanoseconds * 1e-9

    def _stamp(self) -> float:
        """Return the ROS time (s) of the current sample's instant."""
        return self._t0_wall + self.sim_time + self.stamp_offset

    def _clock_offset(self) -> float | None:
        """Measure the ROS clock minus the monotonic clock (s); None if preempted."""
        m0 = self.monotonic()
        ros = self._ros_now()
        m1 = self.monotonic()
        if m1 - m0 > OFFSET_READ_S:
            return None
        return ros - 0.5 * (m0 + m1)

    def _follow_ros_clock(self, samples: int) -> None:
        """Move the stamps' offset toward the ROS clock's (``samples`` about to be made)."""
        offset = self._clock_offset()
        if offset is None:
            return
        err = offset - self.stamp_offset
        if abs(err) > STAMP_STEP_S:
            self.stamp_offset = offset
            self.clock_steps += 1
            self.warn('ros clock', f'the ROS clock stepped {err:+.6f} s against the '
                      'monotonic clock: the sample stamps follow it')
            return
        limit = STAMP_SLEW * self.dt * samples
        self.stamp_offset += min(max(STAMP_GAIN * err, -limit), limit)

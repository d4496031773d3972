# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Real-time inputs judged in time without synchronised clocks.

A node's clock and the clocks of the nodes it hears from are not assumed to agree: two
machines differ by an offset, drift apart, and NTP slews or steps either. So how old an
input is, is judged by its arrival on the receiving node's own monotonic clock, and the
stamps give only the intervals between samples (dt) and their order. One
:class:`InputClock` per input stream keeps:

- **age**: the arrival of the stream's last fresh message; a node's watchdog compares it
  with its ``input_timeout``;
- **lag**: the stream's *offset floor* is the least (arrival - stamp) it has shown,
  raised by :data:`DRIFT_ALLOWANCE` per second between messages so that it follows a
  sender whose clock runs slow. A message's lag above the floor is how much longer than
  the stream's fastest message it took to be handled (it waited upstream or in a queue
  while a process stalled); above ``late_after`` it is late and not acted on. A constant
  delay cannot be told from a clock offset, so only a change of delay counts;
- **steps**: a stamp more than ``step`` behind the stream's last one, or more than
  ``step`` earlier than the floor allows (a forward jump), is a step of the sender's
  clock. The stream's timeline is bridged over it with the arrival interval, so dt stays
  a sample period and nothing is refused after it. A stamp equal to the last one, or
  behind it by less than ``step``, is refused (repeated or out of order).

The one comparison with the node's own clock is :class:`LeadCheck`: a stamp further
ahead of it than ``loop.max_clock_offset`` is refused, counted and reported (ERROR).
"""

from __future__ import annotations

import math

from .messages import check_lead, ClockOffsetError, InputError

__all__ = ['InputClock', 'LeadCheck', 'CLOCK_STEP_S', 'DRIFT_ALLOWANCE', 'STREAM_SETTLE_S']

#: a stamp this far (s) behind its stream's last one, or this much earlier than the
#: stream's offset floor allows, is a step of the sender's clock (less: out of order)
CLOCK_STEP_S = 0.005
#: the offset floor rises by this much per second between messages (2000 ppm): a
#: sender's clock running slow against the receiver's by up to this does not make its
#: inputs late
DRIFT_ALLOWANCE = 2e-3
#: seconds after a stream's first message in which a message ahead of the fastest path
#: so far lowers that floor instead of counting as a step of the sender's clock
STREAM_SETTLE_S = 0.1


class InputClock:
    """
    One input stream's stamps and arrivals: dt and order, age, lag, clock steps.

    :param late_after: a message whose lag exceeds this (s) is late (default: never).
    :param step: the clock-step threshold (s), at most ``late_after``.
    """

    def __init__(self, late_after: float = math.inf, step: float = CLOCK_STEP_S) -> None:
        """No message yet."""
        self.late_after = late_after
        self.step = min(step, late_after)
        #: the last message's stamp (s) as sent, its arrival (monotonic s) and its stamp
        #: on the stream's continuous timeline (bridged over the sender's clock steps)
        self.stamp: float | None = None
        self.arrival = -math.inf
        self.t = -math.inf
        #: the arrival of the last message that was not late (monotonic s)
        self.fresh = -math.inf
        #: the last message's lag (s) and whether it was late
        self.lag = 0.0
        self.late = False
        #: steps of the sender's clock seen, the last one's size (s, + ahead), and the
        #: size of a step the last message made (0.0: none)
        self.steps = 0
        self.last_step = 0.0
        self.stepped = 0.0
        self._floor = 0.0
        self._first = 0.0
        self._correction = 0.0

    def accept(self, stamp: float, arrival: float) -> float:
        """
        Take a message stamped ``stamp`` (s) that arrived at ``arrival`` (monotonic s).

        Sets :attr:`lag`, :attr:`late` and :attr:`stepped`.

        :return: the stamp on the stream's continuous timeline: differences of these are
            the stamps' differences, or the arrival interval across a step of the
            sender's clock.
        :raises InputError: the stamp repeats the last one or is behind it by less than
            a step; the stream is left as it was.
        """
        t = stamp + self._correction
        self.stepped = 0.0
        if self.stamp is None:
            self._floor = arrival - t
            self._first = arrival
        else:
            dt_stamp = stamp - self.stamp
            if -self.step < dt_stamp <= 0.0:
                raise InputError(f'stamp repeated or out of order ({stamp:.6f} s after '
                                 f'{self.stamp:.6f} s)')
            dt_arrival = max(arrival - self.arrival, 0.0)
            floor = self._floor + DRIFT_ALLOWANCE * dt_arrival
            # ahead of the fastest path so far by a step: the sender's clock stepped
            # forward, unless the stream has barely begun (its first messages may have
            # waited, e.g. for a receiver still busy starting: their lag is no floor)
            ahead = (arrival - t - floor < -self.step
                     and arrival - self._first > STREAM_SETTLE_S)
            if dt_stamp <= -self.step or ahead:
                bridged = self.t + max(dt_arrival, 1e-9)
                self._correction += bridged - t
                t = bridged
                self.stepped = self.last_step = dt_stamp - dt_arrival
                self.steps += 1
            self._floor = min(floor, arrival - t)
        self.lag = arrival - t - self._floor
        self.late = self.lag > self.late_after
        self.stamp, self.arrival, self.t = stamp, arrival, t
        if not self.late:
            self.fresh = arrival
        return t

    def age(self, now: float) -> float:
        """Return the seconds from the last fresh message's arrival to ``now`` (monotonic)."""
        return now - self.fresh

    def to_arrival(self, t: float) -> float:
        """Map a time on the stream's timeline to the receiver's monotonic clock (s)."""
        return t + self._floor


class LeadCheck:
    """
    How far a node's input stamps are ahead of its own clock; refuses the ones too far.

    :param max_lead: ``loop.max_clock_offset`` (s).
    """

    def __init__(self, max_lead: float) -> None:
        """Nothing seen yet."""
        self.max_lead = max_lead
        #: inputs refused, and the lead (s) of the last one refused
        self.refused = 0
        self.refused_lead = 0.0
        #: the largest lead (s) of any input since :meth:`take_max`
        self.max_seen = -math.inf

    def __call__(self, stamp: float, now: float) -> None:
        """
        Check a stamp (s) against the node clock's ``now`` (s).

        :raises ClockOffsetError: more than ``max_lead`` ahead (counted).
        """
        try:
            lead = check_lead(stamp, now, self.max_lead)
        except ClockOffsetError as exc:
            self.refused += 1
            self.refused_lead = exc.lead
            self.max_seen = max(self.max_seen, exc.lead)
            raise
        if lead > self.max_seen:
            self.max_seen = lead

    def take_max(self) -> float | None:
        """Return the largest lead (s) since the last call (None: no input), and restart."""
        m, self.max_seen = self.max_seen, -math.inf
        return None if m == -math.inf else m

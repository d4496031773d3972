# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""What a node reports: its /diagnostics status, and warning lines that cannot flood."""

from __future__ import annotations

from dataclasses import dataclass, field
import math
import time
from typing import Any, Callable, Mapping, TYPE_CHECKING

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node
from rclpy.publisher import Publisher

from .messages import MAX_CLOCK_OFFSET_PARAMETER
from ..interfaces import DROPPED_SHARE_ERROR

if TYPE_CHECKING:
    from .timing import LeadCheck

__all__ = ['OK', 'WARN', 'ERROR', 'DROPPED_SHARE_ERROR', 'InputStats', 'Diagnostics',
           'ThrottledWarnings', 'too_many_dropped']

OK = DiagnosticStatus.OK
WARN = DiagnosticStatus.WARN
ERROR = DiagnosticStatus.ERROR

#: a checked input slower than this fraction of its expected rate makes the status WARN
SLOW_INPUT_FRACTION = 0.9


def too_many_dropped(dropped: int, received: int) -> bool:
    """Say whether ``dropped`` of ``received`` inputs is more than DROPPED_SHARE_ERROR."""
    return received > 0 and dropped > DROPPED_SHARE_ERROR * received


@dataclass
class InputStats:
    """What a lifecycle node's gated inputs did, for its diagnostics."""

    #: messages received per input topic (active or not): the input rates
    counts: dict[str, int] = field(default_factory=dict)
    #: messages received while the node was not active
    ignored: int = 0
    #: the rate each checked input should arrive at (Hz); None: not checked
    expected_rate: float | None = None
    #: the inputs whose rate is checked; empty: every input
    checked: tuple[str, ...] = ()

    def received(self) -> int:
        """Return the messages received while active (acted on or dropped)."""
        return sum(self.counts.values()) - self.ignored

    def missing(self) -> list[str]:
        """Return the inputs that have not delivered a message yet."""
        return [t for t, n in self.counts.items() if n == 0]


class Diagnostics:
    """
    One DiagnosticStatus of a node on /diagnostics.

    Callers set ``level`` / ``message`` through :meth:`report` (cheap: no message is
    built until :meth:`publish`) and keep their counters in ``values``. With a
    ``lifecycle_state`` (a lifecycle node) the status also carries ``lifecycle_state``,
    ``ignored_inputs`` and the rate of each input (``input_rate_hz.TOPIC``) from
    ``inputs``, WARN when a checked one is below 90 % of its expected rate; while the
    node is not active the level is OK and the message says so.

    :param node: the node (clock, names).
    :param name: the status name after the node's fully qualified name.
    :param publisher: a /diagnostics publisher.
    :param lifecycle_state: returns the node's lifecycle state label.
    :param inputs: the node's input counters (with ``lifecycle_state``).
    """

    def __init__(self, node: Node, name: str, publisher: Publisher, *,
                 lifecycle_state: Callable[[], str] | None = None,
                 inputs: InputStats | None = None) -> None:
        """Report nothing yet: level OK, message 'starting'."""
        self._node = node
        self._pub = publisher
        self._lifecycle_state = lifecycle_state
        self._inputs = inputs if inputs is not None else InputStats()
        self.name = f'{node.get_fully_qualified_name()}: {name}'
        self.level = OK
        self.message = 'starting'
        self.values: dict[str, Any] = {}
        #: (wall time, input counts) of the previous status: the input-rate window
        self._rate_last: tuple[float, dict[str, int]] | None = None
        #: inputs received and dropped (by reason) at the previous update_counts
        self._received = self._inputs.received()
        self._dropped: dict[str, int] = {}

    def update_counts(self, published: int, rejected_inputs: int, stale_inputs: int, *,
                      dropped: Mapping[str, int] | None = None,
                      clock: LeadCheck | None = None, **more: Any) -> None:
        """
        Set counters and derive the level from what changed since the last call.

        ERROR while inputs are stale, when inputs were refused for a stamp too far ahead
        of this node's clock (the message names the offset and ``loop.max_clock_offset``),
        or when more than DROPPED_SHARE_ERROR of the inputs received were dropped; WARN
        when any input was dropped or nothing was published yet (naming the inputs not
        seen yet); OK otherwise.

        :param dropped: cumulative counts of dropped inputs by reason, e.g.
            ``{'rejected': 3, 'late': 1}`` (default: ``rejected_inputs`` alone); the
            inputs received are those of the node's InputStats.
        :param clock: the node's lead check (its refusals are dropped inputs too).
        """
        prev = self.values
        drops = dict(dropped) if dropped is not None else {'rejected': rejected_inputs}
        if clock is not None:
            drops['clock offset'] = clock.refused
            more['clock_offset_refused_inputs'] = clock.refused
            lead = clock.take_max()
            if lead is not None:
                more['max_stamp_lead_s'] = lead
        new_drops = {k: n - int(self._dropped.get(k, 0)) for k, n in drops.items()}
        self._dropped = drops
        received = self._inputs.received()
        new_received, self._received = received - self._received, received
        new_dropped = sum(new_drops.values())
        new_stale = stale_inputs - int(prev.get('stale_inputs', 0))
        prev.update(published=published, rejected_inputs=rejected_inputs,
                    stale_inputs=stale_inputs, dropped_inputs=sum(drops.values()), **more)
        why = ', '.join(f'{n} {k}' for k, n in new_drops.items() if n)
        if new_stale > 0:
            self.report(ERROR, f'{new_stale} stale inputs in the last period: safe output')
        elif new_drops.get('clock offset', 0) > 0:
            assert clock is not None
            self.report(ERROR, f"{new_drops['clock offset']} inputs refused in the last "
                        f'period: stamped {clock.refused_lead:.3g} s ahead of this '
                        f"node's clock, more than {MAX_CLOCK_OFFSET_PARAMETER} "
                        f'({clock.max_lead:g} s)')
        elif too_many_dropped(new_dropped, new_received):
            self.report(ERROR, f'{new_dropped} of {new_received} inputs dropped in the last '
                        f'period ({why})')
        elif new_dropped > 0:
            self.report(WARN, f'{new_dropped} inputs dropped in the last period ({why})')
        elif published == 0:
            missing = self._inputs.missing()
            self.report(WARN, 'waiting for inputs' + (f': {", ".join(missing)}'
                                                      if missing else ''))
        else:
            self.report(OK, 'running')

    def report(self, level: int, message: str) -> None:
        """Set the current level and message."""
        self.level = level
        self.message = message

    def _input_rates(self, counts: dict[str, int]) -> dict[str, float]:
        """Messages per second of each input since the previous status (wall clock)."""
        now = time.monotonic()
        last = self._rate_last
        self._rate_last = (now, dict(counts))
        if last is None or now <= last[0]:
            return {}
        dt = now - last[0]
        return {t: (c - last[1].get(t, 0)) / dt for t, c in counts.items()}

    def publish(self) -> None:
        """Send the status now."""
        level, message, values = self.level, self.message, self.values
        if self._lifecycle_state is not None:
            state = self._lifecycle_state()
            inputs = self._inputs
            values = {**values, 'lifecycle_state': state, 'ignored_inputs': inputs.ignored}
            rates = self._input_rates(inputs.counts)
            for topic, rate in rates.items():
                values[f'input_rate_hz.{topic}'] = rate
            expected = inputs.expected_rate
            if expected:
                values['expected_input_rate_hz'] = expected
                checked = inputs.checked or tuple(rates)
                slow = [t for t, r in rates.items()
                        if t in checked and r < SLOW_INPUT_FRACTION * expected]
                if slow and state == 'active' and level == OK:
                    level, message = WARN, (f'{slow[0]} at {rates[slow[0]]:.4g} Hz, '
                                            f'expected {expected:g} Hz')
            if state != 'active':
                level, message = OK, f'{state}: no output (lifecycle)'
        arr = DiagnosticArray()
        arr.header.stamp = self._node.get_clock().now().to_msg()
        st = DiagnosticStatus(level=level, name=self.name, message=message,
                              hardware_id=self._node.get_name())
        st.values = [KeyValue(key=k, value=_fmt(v)) for k, v in values.items()]
        arr.status = [st]
        self._pub.publish(arr)


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return f'{v:.6g}'
    return str(v)


class ThrottledWarnings:
    """
    At most one warning line per key and period, with the count of the ones held back.

    rclpy's ``throttle_duration_sec`` inspects the caller's frame on every call, even
    when it suppresses the line (about 3 ms per call), so a flood of bad messages would
    eat a node's loop; this checks the clock first.
    """

    def __init__(self, node: Node, period: float = 1.0) -> None:
        """Warn through ``node``'s logger, once per ``period`` (s) per key."""
        self._logger = node.get_logger()
        self._period = period
        self._last: dict[str, float] = {}
        self._held: dict[str, int] = {}

    def __call__(self, key: str, text: str, *, error: bool = False) -> None:
        """Log ``text`` (an error if ``error``) unless ``key`` logged less than a period ago."""
        now = time.monotonic()
        if now - self._last.get(key, -math.inf) < self._period:
            self._held[key] = self._held.get(key, 0) + 1
            return
        held = self._held.pop(key, 0)
        self._last[key] = now
        line = text + (f' ({held} more like it held back)' if held else '')
        if error:
            self._logger.error(line)
        else:
            self._logger.warning(line)

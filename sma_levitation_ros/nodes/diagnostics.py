# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""What a node reports: its /diagnostics status, and warning lines that cannot flood."""

from __future__ import annotations

from dataclasses import dataclass, field
import math
import time
from typing import Any, Callable

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node
from rclpy.publisher import Publisher

__all__ = ['OK', 'WARN', 'ERROR', 'InputStats', 'Diagnostics', 'ThrottledWarnings']

OK = DiagnosticStatus.OK
WARN = DiagnosticStatus.WARN
ERROR = DiagnosticStatus.ERROR

#: a checked input slower than this fraction of its expected rate makes the status WARN
SLOW_INPUT_FRACTION = 0.9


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

    def update_counts(self, published: int, rejected_inputs: int, stale_inputs: int,
                      **more: Any) -> None:
        """
        Set counters and derive the level from what changed since the last call.

        ERROR while inputs are stale, WARN when inputs were rejected in the period or
        nothing was published yet, OK otherwise.
        """
        prev = self.values
        new_rejects = rejected_inputs - int(prev.get('rejected_inputs', 0))
        new_stale = stale_inputs - int(prev.get('stale_inputs', 0))
        prev.update(published=published, rejected_inputs=rejected_inputs,
                    stale_inputs=stale_inputs, **more)
        if new_stale > 0:
            self.report(ERROR, f'{new_stale} stale inputs in the last period: safe output')
        elif new_rejects > 0:
            self.report(WARN, f'{new_rejects} inputs rejected in the last period')
        elif published == 0:
            self.report(WARN, 'waiting for inputs')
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

    def __call__(self, key: str, text: str) -> None:
        """Log ``text`` unless a line of ``key`` went out less than a period ago."""
        now = time.monotonic()
        if now - self._last.get(key, -math.inf) < self._period:
            self._held[key] = self._held.get(key, 0) + 1
            return
        held = self._held.pop(key, 0)
        self._last[key] = now
        self._logger.warning(text + (f' ({held} more like it held back)' if held else ''))

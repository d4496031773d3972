# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Pairing two stamped inputs of a controller, in real time or in lockstep."""

from __future__ import annotations

import math
from typing import Any, TypeVar

from .diagnostics import ThrottledWarnings
from .lifecycle import ManagedNode
from .messages import check_order, ClockOffsetError, InputError
from .stamps import now_sec
from .timing import InputClock, LeadCheck
from ..params import Params

__all__ = ['InputPair', 'PairedNode', 'Attached']

P = TypeVar('P', bound=Params)


class InputPair:
    """
    Latest value and stamp of a primary and a secondary input.

    Real time: the controller runs on each primary input with the latest secondary one;
    each input's :class:`~.timing.InputClock` orders its stamps and judges its lag and
    age by arrival on the node's monotonic clock, so the two senders' clocks need not
    agree. Lockstep: it runs once per stamp, when both inputs carry that same stamp,
    whichever arrives last; this makes the loop deterministic, and a stamp older than
    its input's last one is refused. In both, a stamp too far ahead of the node clock is
    refused (:class:`~.timing.LeadCheck`); a refused input leaves the pair as it was.

    :param lockstep: pair by equal stamps.
    :param lead: the node's lead check (``loop.max_clock_offset``).
    :param late_after: real time: an input whose lag exceeds this (s) is late.
    """

    def __init__(self, lockstep: bool, lead: LeadCheck | None = None,
                 late_after: float = math.inf) -> None:
        """Empty pair."""
        self.lockstep = lockstep
        self.lead = lead if lead is not None else LeadCheck(math.inf)
        self.primary: Any = None
        self.secondary: Any = None
        #: the stamps as sent (s)
        self.t_primary = -1.0
        self.t_secondary = -1.0
        self.t_done = -1.0
        #: real time: each input's stamps and arrivals
        self.primary_clock = InputClock(late_after)
        self.secondary_clock = InputClock(late_after)
        #: the primary's stamp on its continuous timeline (s): dt comes from these
        self.t_continuous = -1.0

    def set_primary(self, t: float, value: Any, now: float, arrival: float) -> bool:
        """
        Store; True if the controller should run now.

        :param now: the node clock (s).
        :param arrival: the node's monotonic clock (s).
        :raises InputError: a stamp in the future, going back or (real time) repeated.
        """
        self.lead(t, now)
        if self.lockstep:
            check_order(t, self.t_primary)
            self.t_continuous = t
        else:
            self.t_continuous = self.primary_clock.accept(t, arrival)
        self.primary = value
        self.t_primary = t
        if not self.lockstep:
            return self.secondary is not None
        return self._ready()

    def set_secondary(self, t: float, value: Any, now: float, arrival: float) -> bool:
        """
        Store; True if the controller should run now (lockstep only).

        :param now: the node clock (s).
        :param arrival: the node's monotonic clock (s).
        :raises InputError: a stamp in the future, going back or (real time) repeated.
        """
        self.lead(t, now)
        if self.lockstep:
            check_order(t, self.t_secondary)
        else:
            self.secondary_clock.accept(t, arrival)
        self.secondary = value
        self.t_secondary = t
        return self.lockstep and self._ready()

    def store(self, primary: bool, t: float, value: Any, now: float, arrival: float) -> bool:
        """
        Store the primary or the secondary input; True if the controller should run now.

        :raises InputError: as :meth:`set_primary` and :meth:`set_secondary`.
        """
        if primary:
            return self.set_primary(t, value, now, arrival)
        return self.set_secondary(t, value, now, arrival)

    def stepped(self, primary: bool) -> float:
        """Return the step of the sender's clock the input just stored made (s; 0.0: none)."""
        return (self.primary_clock if primary else self.secondary_clock).stepped

    def clock_steps(self) -> int:
        """Return the steps of the senders' clocks seen on both inputs."""
        return self.primary_clock.steps + self.secondary_clock.steps

    def secondary_age(self) -> float:
        """Return the seconds from the secondary's last fresh arrival to the primary's arrival."""
        return self.primary_clock.arrival - self.secondary_clock.fresh

    def oldest_fresh(self) -> float:
        """Return the older of the two inputs' last fresh arrivals (monotonic s)."""
        return min(self.primary_clock.fresh, self.secondary_clock.fresh)

    def _ready(self) -> bool:
        if self.primary is None or self.secondary is None:
            return False
        if abs(self.t_primary - self.t_secondary) > 1e-6 or self.t_primary <= self.t_done:
            return False
        return True

    def done(self) -> None:
        """Mark the current primary stamp as computed."""
        self.t_done = self.t_primary


class PairedNode(ManagedNode[P]):
    """
    A lifecycle node that computes from a pair of inputs (:class:`InputPair`).

    Subclasses call :meth:`configure_pair` in ``configure_node``, hand each message's
    stamp and value to :meth:`store` and implement :meth:`run_pair`.
    """

    def __init__(self, executable: str, diagnostics_name: str, **node_kwargs: Any) -> None:
        """Create the lifecycle node, unconfigured."""
        super().__init__(executable, diagnostics_name, **node_kwargs)
        self.lead = LeadCheck(math.inf)
        self.inputs = InputPair(False)
        self.warn = ThrottledWarnings(self)
        self.rejected = 0
        self.late = 0
        self._pair_settings = (False, math.inf)

    def configure_pair(self, lockstep: bool, input_timeout: float,
                       max_clock_offset: float) -> None:
        """
        Start an empty pair and zero the counters.

        :param input_timeout: real time: a primary input that lags more is late (s).
        :param max_clock_offset: ``loop.max_clock_offset`` (s).
        """
        self.lead = LeadCheck(max_clock_offset)
        self._pair_settings = (lockstep, input_timeout)
        self.inputs = self.new_pair()
        self.rejected = self.late = 0

    def new_pair(self) -> InputPair:
        """Return an empty pair with the configured settings (activate forgets inputs)."""
        lockstep, input_timeout = self._pair_settings
        return InputPair(lockstep, self.lead, late_after=input_timeout)

    def store(self, primary: bool, t: float, value: Any, what: str) -> None:
        """
        Store the primary or the secondary input, stamped t; :meth:`run_pair` when ready.

        A refused input is counted and logged (:meth:`reject`); a step of its sender's
        clock is logged.
        """
        try:
            ready = self.inputs.store(primary, t, value, now_sec(self), self.monotonic())
        except InputError as exc:
            return self.reject(f'{what}: {exc}', clock=isinstance(exc, ClockOffsetError))
        step = self.inputs.stepped(primary)
        if step:
            self.warn('step', f"{what}: the sender's clock stepped {step:+.3g} s: bridged "
                      'by the arrival time')
        if ready:
            self.run_pair()

    def run_pair(self) -> None:
        """Compute from the stored pair (the subclass says which input is which)."""
        raise NotImplementedError

    def reject(self, reason: str, *, clock: bool = False) -> None:
        """Count and log a refused input (``clock``: its stamp is too far ahead: an error)."""
        self.rejected += 1
        self.warn('clock' if clock else 'rejected', f'rejected input: {reason}', error=clock)

    def dropped(self) -> dict[str, int]:
        """Return the inputs dropped so far by reason (the clock refusals are the lead's)."""
        return {'rejected': self.rejected - self.lead.refused, 'late': self.late}


class Attached:
    """
    A stamped input joined with the one its publisher sends beside it (the same stamp).

    :meth:`value` and :meth:`attachment` store their message's content; each returns
    ``(t, value, attachment)`` once both of one stamp are there (then forgets the value),
    else None. Without ``attach`` the value passes alone, its attachment None.
    """

    def __init__(self, attach: bool) -> None:
        """Empty."""
        self.attach = attach
        self._value: tuple[float, Any] | None = None
        self._attachment: tuple[float, Any] | None = None

    def value(self, t: float, value: Any) -> tuple[float, Any, Any] | None:
        """Store the value stamped t; the joined triple if complete."""
        self._value = (t, value)
        return self._join()

    def attachment(self, t: float, value: Any) -> tuple[float, Any, Any] | None:
        """Store the attachment stamped t; the joined triple if complete."""
        self._attachment = (t, value)
        return self._join()

    def _join(self) -> tuple[float, Any, Any] | None:
        if self._value is None:
            return None
        t, value = self._value
        extra = None
        if self.attach:
            if self._attachment is None or self._attachment[0] != t:
                return None
            extra = self._attachment[1]
        self._value = None
        return t, value, extra

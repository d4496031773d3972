# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Pairing two stamped inputs of a controller, in real time or in lockstep."""

from __future__ import annotations

from typing import Any

from .messages import check_stamp

__all__ = ['InputPair', 'Attached']


class InputPair:
    """
    Latest value and stamp of a primary and a secondary input.

    Real time: the controller runs on each primary input with the latest secondary one.
    Lockstep: it runs once per stamp, when both inputs carry that same stamp, whichever
    arrives last; this makes the loop deterministic. A stamp in the future of the node
    clock, or older than its input's last one, is refused (:func:`.messages.check_stamp`)
    and leaves the pair as it was.
    """

    def __init__(self, lockstep: bool) -> None:
        """Empty pair."""
        self.lockstep = lockstep
        self.primary: Any = None
        self.secondary: Any = None
        self.t_primary = -1.0
        self.t_secondary = -1.0
        self.t_done = -1.0
        #: the node clock (s) when the latest input was stored
        self.now = -1.0

    def set_primary(self, t: float, value: Any, now: float) -> bool:
        """
        Store; True if the controller should run now.

        :param now: the node clock (s).
        :raises InputError: a stamp in the future or going back.
        """
        check_stamp(t, self.t_primary, now)
        self.now = now
        self.primary = value
        self.t_primary = t
        if not self.lockstep:
            return self.secondary is not None
        return self._ready()

    def set_secondary(self, t: float, value: Any, now: float) -> bool:
        """
        Store; True if the controller should run now (lockstep only).

        :param now: the node clock (s).
        :raises InputError: a stamp in the future or going back.
        """
        check_stamp(t, self.t_secondary, now)
        self.now = now
        self.secondary = value
        self.t_secondary = t
        return self.lockstep and self._ready()

    def _ready(self) -> bool:
        if self.primary is None or self.secondary is None:
            return False
        if abs(self.t_primary - self.t_secondary) > 1e-6 or self.t_primary <= self.t_done:
            return False
        return True

    def done(self) -> None:
        """Mark the current primary stamp as computed."""
        self.t_done = self.t_primary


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

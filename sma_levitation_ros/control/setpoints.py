# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Angle reference trajectories parsed from a one-line SPEC string.

Angles are in degrees in the SPEC and in radians out of :meth:`Reference.sample`.
Grammar (kinds are case-sensitive; whitespace is allowed around numbers)::

    step:DEG                           DEG for t >= 0
    steps:DEG1,DEG2@PERIOD_S           DEG1 on [0, P), DEG2 on [P, 2P), DEG1 on [2P, 3P), ...
    ramp:DEG0,DEG1@SLOPE_DEG_PER_S     DEG0 at t = 0, towards DEG1 at SLOPE deg/s, then hold
    sine:MEAN_DEG,AMP_DEG,OMEGA_RAD_PER_S   MEAN + AMP sin(OMEGA t)

For ``t < 0`` every reference returns its initial value with zero derivatives.
"""

from __future__ import annotations

import math
import re
from typing import Callable, Mapping

__all__ = [
    'SpecError', 'SpecValue', 'format_number', 'split_kind', 'Reference', 'StepReference',
    'StepsReference', 'RampReference', 'SineReference', 'parse_reference', 'KINDS',
]

KINDS = ('step', 'steps', 'ramp', 'sine')
_USAGE = {
    'step': 'step:DEG',
    'steps': 'steps:DEG1,DEG2@PERIOD_S',
    'ramp': 'ramp:DEG0,DEG1@SLOPE_DEG_PER_S',
    'sine': 'sine:MEAN_DEG,AMP_DEG,OMEGA_RAD_PER_S',
}
_NUMBER = re.compile(r'[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?')
_RAD = math.pi / 180.0
_sin = math.sin
_cos = math.cos


class SpecError(ValueError):
    """
    A reference SPEC is malformed or out of range; the one-line message names it.

    :ivar reason: the message without the ``bad reference '<spec>': `` prefix.
    """

    def __init__(self, message: str, reason: str = '') -> None:
        """Create with the full one-line ``message`` and its bare ``reason``."""
        super().__init__(message)
        self.reason = reason or message


def format_number(x: float) -> str:
    """Shortest text of ``x`` that reads back equal (``%g`` when it does)."""
    text = f'{x:g}'
    return text if float(text) == x else repr(x)


_fmt = format_number


def _fail(spec: object, reason: str) -> SpecError:
    return SpecError(f'bad reference {spec!r}: {reason}', reason)


class SpecValue:
    """
    A value parsed from a one-line SPEC: equal when the normalised SPECs are.

    :ivar spec: the normalised SPEC; ``PARSER`` names the function that parses it.
    """

    __slots__ = ()
    spec: str
    PARSER = ''

    def __repr__(self) -> str:
        """Return ``PARSER('<spec>')``."""
        return f'{self.PARSER}({self.spec!r})'

    def __eq__(self, other: object) -> bool:
        """Equal if of the same type with the same normalised SPEC."""
        return type(other) is type(self) and other.spec == self.spec

    def __hash__(self) -> int:
        """Hash of the normalised SPEC."""
        return hash(self.spec)


class Reference(SpecValue):
    """
    Base of the reference trajectories.

    :ivar kind: one of :data:`KINDS`.
    :ivar spec: the normalised SPEC string (re-parses to an equal reference).
    """

    __slots__ = ('spec',)
    spec: str
    kind = ''
    PARSER = 'parse_reference'

    def sample(self, t: float) -> tuple[float, float, float]:
        """
        Return ``(theta_d, theta_d_dot, theta_d_ddot)`` at time ``t``.

        :param t: time (s).

        :return: Angle (rad), rate (rad/s) and acceleration (rad/s^2), derivatives analytic.
        """
        raise NotImplementedError

    def targets(self) -> list[float]:
        """Distinct constant hold values (rad), in order of first appearance."""
        raise NotImplementedError

    def segments(self, duration: float) -> list[tuple[float, float, float]]:
        """
        Constant-target segments within ``[0, duration]``.

        :param duration: end of the time window (s), finite and >= 0.

        :return: ``(t_start, t_end, target_rad)`` tuples in time order.

        :raises ValueError: ``duration`` is negative or not finite.
        """
        raise NotImplementedError

    def degrees(self) -> tuple[float, ...]:
        """Every extreme angle the trajectory reaches (deg), for range checks."""
        raise NotImplementedError


def _check_duration(duration: float) -> float:
    duration = float(duration)
    if not (math.isfinite(duration) and duration >= 0.0):
        raise ValueError(f'duration={duration!r} must be finite and >= 0')
    return duration


def _require_finite(spec: str, **values: float) -> None:
    for name, value in values.items():
        if not math.isfinite(value):
            raise _fail(spec, f'{name}={value!r} is not finite')


class StepReference(Reference):
    """Constant angle ``DEG`` for all ``t``."""

    __slots__ = ('deg', '_rad')
    kind = 'step'

    def __init__(self, deg: float) -> None:
        """
        Create ``step:DEG``.

        :param deg: hold angle (deg).

        :raises SpecError: ``deg`` is not finite.
        """
        self.deg = float(deg)
        self.spec = f'step:{_fmt(self.deg)}'
        _require_finite(self.spec, DEG=self.deg)
        self._rad = self.deg * _RAD

    def sample(self, t: float) -> tuple[float, float, float]:
        """See :meth:`Reference.sample`."""
        return (self._rad, 0.0, 0.0)

    def targets(self) -> list[float]:
        """See :meth:`Reference.targets`."""
        return [self._rad]

    def segments(self, duration: float) -> list[tuple[float, float, float]]:
        """See :meth:`Reference.segments`."""
        duration = _check_duration(duration)
        return [(0.0, duration, self._rad)] if duration > 0.0 else []

    def degrees(self) -> tuple[float, ...]:
        """See :meth:`Reference.degrees`."""
        return (self.deg,)


class StepsReference(Reference):
    """Square wave alternating ``DEG1`` and ``DEG2`` every ``PERIOD_S`` seconds."""

    __slots__ = ('deg1', 'deg2', 'period', '_r1', '_r2')
    kind = 'steps'

    def __init__(self, deg1: float, deg2: float, period: float) -> None:
        """
        Create ``steps:DEG1,DEG2@PERIOD_S``.

        :param deg1: angle on even periods, starting at t = 0 (deg).
        :param deg2: angle on odd periods (deg).
        :param period: hold time of each value (s), > 0.

        :raises SpecError: a value is not finite or ``period <= 0``.
        """
        self.deg1 = float(deg1)
        self.deg2 = float(deg2)
        self.period = float(period)
        self.spec = f'steps:{_fmt(self.deg1)},{_fmt(self.deg2)}@{_fmt(self.period)}'
        _require_finite(self.spec, DEG1=self.deg1, DEG2=self.deg2, PERIOD_S=self.period)
        if not self.period > 0.0:
            raise _fail(self.spec, 'PERIOD_S must be > 0')
        self._r1 = self.deg1 * _RAD
        self._r2 = self.deg2 * _RAD

    def sample(self, t: float) -> tuple[float, float, float]:
        """See :meth:`Reference.sample`."""
        if t < 0.0 or int(t // self.period) % 2 == 0:
            return (self._r1, 0.0, 0.0)
        return (self._r2, 0.0, 0.0)

    def targets(self) -> list[float]:
        """See :meth:`Reference.targets`."""
        return [self._r1] if self._r1 == self._r2 else [self._r1, self._r2]

    def segments(self, duration: float) -> list[tuple[float, float, float]]:
        """See :meth:`Reference.segments`."""
        duration = _check_duration(duration)
        out = []
        k = 0
        while k * self.period < duration:
            t0 = k * self.period
            t1 = min((k + 1) * self.period, duration)
            out.append((t0, t1, self._r2 if k % 2 else self._r1))
            k += 1
        return out

    def switch_times(self, duration: float) -> list[float]:
        """Return the times in ``(0, duration)`` at which the target switches (s)."""
        return [seg[0] for seg in self.segments(duration)[1:]]

    def degrees(self) -> tuple[float, ...]:
        """See :meth:`Reference.degrees`."""
        return (self.deg1, self.deg2)


class RampReference(Reference):
    """Ramp from ``DEG0`` at t = 0 to ``DEG1`` at ``SLOPE`` deg/s, then hold ``DEG1``."""

    __slots__ = ('deg0', 'deg1', 'slope', 'ramp_end', '_r0', '_r1', '_rate')
    kind = 'ramp'

    def __init__(self, deg0: float, deg1: float, slope: float) -> None:
        """
        Create ``ramp:DEG0,DEG1@SLOPE_DEG_PER_S``.

        :param deg0: start angle (deg).
        :param deg1: final angle (deg).
        :param slope: ramp speed (deg/s), > 0; the sign of the motion is that of
            ``deg1 - deg0``.

        :raises SpecError: a value is not finite or ``slope <= 0``.

        :ivar ramp_end: time at which the ramp reaches ``deg1`` (s).
        """
        self.deg0 = float(deg0)
        self.deg1 = float(deg1)
        self.slope = float(slope)
        self.spec = f'ramp:{_fmt(self.deg0)},{_fmt(self.deg1)}@{_fmt(self.slope)}'
        _require_finite(self.spec, DEG0=self.deg0, DEG1=self.deg1,
                        SLOPE_DEG_PER_S=self.slope)
        if not self.slope > 0.0:
            raise _fail(self.spec, 'SLOPE_DEG_PER_S must be > 0')
        self.ramp_end = abs(self.deg1 - self.deg0) / self.slope
        self._r0 = self.deg0 * _RAD
        self._r1 = self.deg1 * _RAD
        self._rate = math.copysign(self.slope * _RAD, self.deg1 - self.deg0)

    def sample(self, t: float) -> tuple[float, float, float]:
        """See :meth:`Reference.sample`."""
        if t < 0.0:
            return (self._r0, 0.0, 0.0)
        if t < self.ramp_end:
            return (self._r0 + self._rate * t, self._rate, 0.0)
        return (self._r1, 0.0, 0.0)

    def targets(self) -> list[float]:
        """See :meth:`Reference.targets`."""
        return [self._r1]

    def segments(self, duration: float) -> list[tuple[float, float, float]]:
        """See :meth:`Reference.segments`."""
        duration = _check_duration(duration)
        if self.ramp_end < duration:
            return [(self.ramp_end, duration, self._r1)]
        return []

    def degrees(self) -> tuple[float, ...]:
        """See :meth:`Reference.degrees`."""
        return (self.deg0, self.deg1)


class SineReference(Reference):
    """``MEAN + AMP sin(OMEGA t)`` for t >= 0, ``MEAN`` before."""

    __slots__ = ('mean', 'amp', 'omega', '_rm', '_ra', '_rw', '_rww')
    kind = 'sine'

    def __init__(self, mean: float, amp: float, omega: float) -> None:
        """
        Create ``sine:MEAN_DEG,AMP_DEG,OMEGA_RAD_PER_S``.

        :param mean: centre angle (deg).
        :param amp: amplitude (deg), >= 0.
        :param omega: angular frequency (rad/s), > 0.

        :raises SpecError: a value is not finite, ``amp < 0`` or ``omega <= 0``.
        """
        self.mean = float(mean)
        self.amp = float(amp)
        self.omega = float(omega)
        self.spec = f'sine:{_fmt(self.mean)},{_fmt(self.amp)},{_fmt(self.omega)}'
        _require_finite(self.spec, MEAN_DEG=self.mean, AMP_DEG=self.amp,
                        OMEGA_RAD_PER_S=self.omega)
        if not self.amp >= 0.0:
            raise _fail(self.spec, 'AMP must be >= 0')
        if not self.omega > 0.0:
            raise _fail(self.spec, 'OMEGA must be > 0')
        self._rm = self.mean * _RAD
        self._ra = self.amp * _RAD
        self._rw = self._ra * self.omega
        self._rww = self._rw * self.omega

    def sample(self, t: float) -> tuple[float, float, float]:
        """See :meth:`Reference.sample`."""
        if t < 0.0:
            return (self._rm, 0.0, 0.0)
        wt = self.omega * t
        s = _sin(wt)
        return (self._rm + self._ra * s, self._rw * _cos(wt), -self._rww * s)

    def targets(self) -> list[float]:
        """See :meth:`Reference.targets`."""
        return []

    def segments(self, duration: float) -> list[tuple[float, float, float]]:
        """See :meth:`Reference.segments`."""
        _check_duration(duration)
        return []

    def degrees(self) -> tuple[float, ...]:
        """See :meth:`Reference.degrees`."""
        return (self.mean - self.amp, self.mean + self.amp)


def _number(spec: str, text: str, name: str) -> float:
    text = text.strip()
    try:
        value: float | None = float(text)
    except ValueError:
        value = None
    if value is not None and _NUMBER.fullmatch(text) and math.isfinite(value):
        return value
    if value is not None and not math.isfinite(value):
        raise _fail(spec, f'{name}={text!r} is not finite')
    raise _fail(spec, f'{name}={text!r} is not a number')


def _fields(spec: str, kind: str, body: str, names: tuple[str, ...],
            with_at: bool) -> list[float]:
    """Split ``body`` as ``a,b[,c]`` or ``a,b@c`` and parse the numbers."""
    usage = f'expected {_USAGE[kind]}'
    if not with_at:
        if '@' in body:
            raise _fail(spec, usage)
        parts = body.split(',')
    else:
        halves = body.split('@')
        if len(halves) != 2:
            raise _fail(spec, usage)
        parts = halves[0].split(',') + [halves[1]]
        if halves[1].count(',') or len(parts) != len(names):
            raise _fail(spec, usage)
    if len(parts) != len(names) or any(not p.strip() for p in parts):
        raise _fail(spec, usage)
    return [_number(spec, p, n) for p, n in zip(parts, names)]


def split_kind(text: str, usage: Mapping[str, str],
               fail: Callable[[str], SpecError]) -> tuple[str, str]:
    """
    Split ``KIND:ARGS`` into the kind and the rest.

    :param usage: ``{kind: usage text}`` of the known kinds, in the order to list them.
    :param fail: makes the error from a reason (the caller's prefix and SPEC).
    :raises SpecError: no ``:`` or an unknown kind.
    """
    known = ', '.join(usage)
    kind, sep, body = text.strip().partition(':')
    kind = kind.strip()
    if not sep:
        if kind in usage:
            raise fail(f'expected {usage[kind]}')
        raise fail(f'expected KIND:ARGS with KIND one of {known}')
    if kind not in usage:
        raise fail(f'unknown kind {kind!r} (known: {known})')
    return kind, body


def _bounds_text(lo: float | None, hi: float | None) -> str:
    left = '-inf' if lo is None else _fmt(lo)
    right = 'inf' if hi is None else _fmt(hi)
    return f'[{left}, {right}]°'


def parse_reference(spec: str, *, min_deg: float | None = None,
                    max_deg: float | None = None) -> Reference:
    """
    Parse a reference SPEC (see the module docstring for the grammar).

    :param spec: e.g. ``'steps:10,40@2'``.
    :param min_deg: optional lower end of the inclusive range (deg) that every angle the
        trajectory can reach must lie in (for a sine: ``MEAN +- AMP``).
    :param max_deg: optional upper end of that range (deg).

    :return: A :class:`Reference` whose ``spec`` is the normalised SPEC.

    :raises SpecError: malformed SPEC, non-finite or out-of-range value (one-line message
        quoting the SPEC).
    :raises ValueError: ``min_deg > max_deg`` or a bound is not finite.
    """
    for name, bound in (('min_deg', min_deg), ('max_deg', max_deg)):
        if bound is not None and not math.isfinite(bound):
            raise ValueError(f'{name}={bound!r} is not finite')
    if min_deg is not None and max_deg is not None and min_deg > max_deg:
        raise ValueError(f'min_deg={min_deg!r} > max_deg={max_deg!r}')
    if not isinstance(spec, str):
        raise _fail(spec, 'expected a string')
    kind, body = split_kind(spec, _USAGE, lambda reason: _fail(spec, reason))
    if ':' in body:
        raise _fail(spec, f'expected {_USAGE[kind]}')
    ref: Reference
    try:
        if kind == 'step':
            if ',' in body or '@' in body or not body.strip():
                raise _fail(spec, f'expected {_USAGE[kind]}')
            ref = StepReference(_number(spec, body, 'DEG'))
        elif kind == 'steps':
            ref = StepsReference(*_fields(spec, kind, body, ('DEG1', 'DEG2', 'PERIOD_S'), True))
        elif kind == 'ramp':
            ref = RampReference(*_fields(spec, kind, body,
                                         ('DEG0', 'DEG1', 'SLOPE_DEG_PER_S'), True))
        else:
            ref = SineReference(*_fields(spec, kind, body,
                                         ('MEAN_DEG', 'AMP_DEG', 'OMEGA_RAD_PER_S'), False))
    except SpecError as exc:
        # Constructors name the normalised spec; report the spec as written.
        raise _fail(spec, exc.reason) from None
    labels: tuple[str, ...]
    if ref.kind == 'sine':
        labels = ('MEAN-AMP', 'MEAN+AMP')
    else:
        labels = ('',) * len(ref.degrees())
    for label, deg in zip(labels, ref.degrees()):
        if (min_deg is not None and deg < min_deg) or (max_deg is not None and deg > max_deg):
            what = f'{label} = {_fmt(deg)}°' if label else f'{_fmt(deg)}°'
            raise _fail(spec, f'{what} is outside {_bounds_text(min_deg, max_deg)}')
    return ref

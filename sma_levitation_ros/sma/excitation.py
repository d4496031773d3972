# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Open-loop voltage programmes for system identification, and their safety stops.

A programme is parsed from a one-line SPEC (volts and seconds; kinds case-sensitive)::

    steps:V1,V2,...@PERIOD_S             V1 on [0, P), V2 on [P, 2P), ..., then ended
    ramp:V0,V1,...@SLOPE_V_PER_S         straight lines through V0, V1, ... at SLOPE V/s
    pulses:V_FIRST,V_LAST,V_STEP@ON_S,OFF_S
                                         0 V for OFF_S, then V_FIRST for ON_S and 0 V for
                                         OFF_S, V_FIRST + V_STEP ..., up to V_LAST
    prbs:MEAN_V,AMP_V@BIT_S,DURATION_S[,SEED]
                                         MEAN +- AMP switched by a 15-bit maximum-length
                                         shift register (SEED 1..32767, default 1), one
                                         bit per BIT_S, for DURATION_S
    SPEC+SPEC+...                        one after the other

Every programme has a finite duration; after it (and before t = 0) it gives 0 V.
:meth:`Programme.sample` is a pure function of time, so a node can publish a programme
sample by sample. :class:`Excitation` adds the safety stops an excitation run keeps.
"""

from __future__ import annotations

import bisect
import math
from typing import Sequence

from ..control.setpoints import format_number as _fmt, SpecError, SpecValue, split_kind

__all__ = ['DEFAULT_PROGRAMME', 'Excitation', 'KINDS', 'Programme', 'parse_programme']

KINDS = ('steps', 'ramp', 'pulses', 'prbs')
_USAGE = {
    'steps': 'steps:V1,V2,...@PERIOD_S',
    'ramp': 'ramp:V0,V1,...@SLOPE_V_PER_S',
    'pulses': 'pulses:V_FIRST,V_LAST,V_STEP@ON_S,OFF_S',
    'prbs': 'prbs:MEAN_V,AMP_V@BIT_S,DURATION_S[,SEED]',
}
#: the shipped identification programme (116 s): heating pulses of rising voltage, each
#: followed by a pause that lets the wire cool. The pulses below the transformation give
#: the heat balance (the angle follows the wire's thermal expansion); the later ones
#: transform the wire, and under the safety stops the arm cycles through the hysteresis.
DEFAULT_PROGRAMME = 'pulses:4,10.5,0.5@4,4'
#: longest programme (s) and most PRBS bits
MAX_DURATION_S = 1e5
MAX_BITS = 10 ** 6
_LFSR_BITS = 15


def _fail(spec: object, reason: str) -> SpecError:
    return SpecError(f'bad programme {spec!r}: {reason}', reason)


class Programme(SpecValue):
    """
    Base of the voltage programmes.

    :ivar kind: one of :data:`KINDS`, or ``'sequence'``.
    :ivar spec: the normalised SPEC (re-parses to an equal programme).
    :ivar duration: length of the programme (s); it gives 0 V from then on.
    """

    kind = ''
    spec = ''
    duration = 0.0
    PARSER = 'parse_programme'

    def sample(self, t: float) -> float:
        """Return the voltage (V) at programme time ``t`` (s); 0 V outside [0, duration)."""
        if not 0.0 <= t < self.duration:
            return 0.0
        return self._at(t)

    def _at(self, t: float) -> float:
        raise NotImplementedError

    def levels(self) -> tuple[float, ...]:
        """Every extreme voltage the programme reaches (V), for range checks."""
        raise NotImplementedError


class StepsProgramme(Programme):
    """A staircase: each value held for one period, once."""

    kind = 'steps'

    def __init__(self, values: Sequence[float], period: float) -> None:
        """
        Create ``steps:V1,V2,...@PERIOD_S``.

        :param values: voltages (V), at least one.
        :param period: hold time of each value (s), > 0.
        """
        self.values = tuple(float(v) for v in values)
        self.period = float(period)
        self.spec = f'steps:{",".join(map(_fmt, self.values))}@{_fmt(self.period)}'
        if not self.period > 0.0:
            raise _fail(self.spec, 'PERIOD_S must be > 0')
        self.duration = self.period * len(self.values)

    def _at(self, t: float) -> float:
        return self.values[min(int(t // self.period), len(self.values) - 1)]

    def levels(self) -> tuple[float, ...]:
        """See :meth:`Programme.levels`."""
        return (min(self.values), max(self.values))


class RampProgramme(Programme):
    """Straight lines through the given voltages at one slope."""

    kind = 'ramp'

    def __init__(self, values: Sequence[float], slope: float) -> None:
        """
        Create ``ramp:V0,V1,...@SLOPE_V_PER_S``.

        :param values: corner voltages (V), at least two.
        :param slope: rate of change (V/s), > 0.
        """
        self.values = tuple(float(v) for v in values)
        self.slope = float(slope)
        self.spec = f'ramp:{",".join(map(_fmt, self.values))}@{_fmt(self.slope)}'
        if len(self.values) < 2:
            raise _fail(self.spec, f'expected {_USAGE["ramp"]} with at least two values')
        if not self.slope > 0.0:
            raise _fail(self.spec, 'SLOPE_V_PER_S must be > 0')
        self._times = [0.0]
        for a, b in zip(self.values, self.values[1:]):
            self._times.append(self._times[-1] + abs(b - a) / self.slope)
        self.duration = self._times[-1]

    def _at(self, t: float) -> float:
        i = min(bisect.bisect_right(self._times, t), len(self.values) - 1)
        t0, t1 = self._times[i - 1], self._times[i]
        a, b = self.values[i - 1], self.values[i]
        return a + (b - a) * (t - t0) / (t1 - t0) if t1 > t0 else b

    def levels(self) -> tuple[float, ...]:
        """See :meth:`Programme.levels`."""
        return (min(self.values), max(self.values))


class PulsesProgramme(Programme):
    """Pulses of rising voltage, each followed by a pause at 0 V; a pause first."""

    kind = 'pulses'

    def __init__(self, first: float, last: float, step: float, on: float, off: float) -> None:
        """
        Create ``pulses:V_FIRST,V_LAST,V_STEP@ON_S,OFF_S``.

        :param first: voltage of the first pulse (V).
        :param last: voltage of the last pulse (V); the levels are ``first + k step`` up
            to ``last`` (inclusive, within 1e-9 V).
        :param step: voltage increment (V), > 0 (``first > last`` counts down).
        :param on: pulse length (s), > 0.
        :param off: pause before each pulse and after the last (s), > 0.
        """
        self.first, self.last, self.step = float(first), float(last), float(step)
        self.on, self.off = float(on), float(off)
        self.spec = (f'pulses:{_fmt(self.first)},{_fmt(self.last)},{_fmt(self.step)}'
                     f'@{_fmt(self.on)},{_fmt(self.off)}')
        if not self.step > 0.0:
            raise _fail(self.spec, 'V_STEP must be > 0')
        if not (self.on > 0.0 and self.off > 0.0):
            raise _fail(self.spec, 'ON_S and OFF_S must be > 0')
        count = int(math.floor(abs(self.last - self.first) / self.step + 1e-9)) + 1
        if count > MAX_BITS:
            raise _fail(self.spec, f'{count} pulses are more than {MAX_BITS}')
        sign = 1.0 if self.last >= self.first else -1.0
        self.values = tuple(self.first + sign * k * self.step for k in range(count))
        self.duration = self.off + count * (self.on + self.off)

    def _at(self, t: float) -> float:
        k, phase = divmod(t - self.off, self.on + self.off)
        if t < self.off or phase >= self.on:
            return 0.0
        return self.values[min(int(k), len(self.values) - 1)]

    def levels(self) -> tuple[float, ...]:
        """See :meth:`Programme.levels`."""
        return (0.0, min(self.values), max(self.values))


def lfsr_bits(seed: int, count: int) -> list[int]:
    """
    Return ``count`` bits of the 15-bit maximum-length sequence (x^15 + x^14 + 1).

    :param seed: initial register state, 1..32767 (period 32767 bits).
    """
    state = seed
    out = []
    for _ in range(count):
        bit = ((state >> 14) ^ (state >> 13)) & 1
        out.append(state & 1)
        state = ((state << 1) | bit) & 0x7FFF
    return out


class PrbsProgramme(Programme):
    """A pseudo-random binary sequence between MEAN - AMP and MEAN + AMP."""

    kind = 'prbs'

    def __init__(self, mean: float, amp: float, bit: float, duration: float,
                 seed: int = 1) -> None:
        """
        Create ``prbs:MEAN_V,AMP_V@BIT_S,DURATION_S[,SEED]``.

        :param mean: centre voltage (V).
        :param amp: half the distance between the two levels (V), >= 0.
        :param bit: bit length (s), > 0: the shortest hold.
        :param duration: programme length (s), > 0.
        :param seed: shift-register start, 1..32767.
        """
        self.mean, self.amp = float(mean), float(amp)
        self.bit, self.duration, self.seed = float(bit), float(duration), seed
        self.spec = (f'prbs:{_fmt(self.mean)},{_fmt(self.amp)}@{_fmt(self.bit)},'
                     f'{_fmt(self.duration)},{seed}')
        if not self.amp >= 0.0:
            raise _fail(self.spec, 'AMP_V must be >= 0')
        if not (self.bit > 0.0 and self.duration > 0.0):
            raise _fail(self.spec, 'BIT_S and DURATION_S must be > 0')
        if not 1 <= seed < 2 ** _LFSR_BITS:
            raise _fail(self.spec, f'SEED={seed} is outside [1, {2 ** _LFSR_BITS - 1}]')
        count = math.ceil(self.duration / self.bit)
        if count > MAX_BITS:
            raise _fail(self.spec, f'{count} bits are more than {MAX_BITS}')
        self._bits = lfsr_bits(seed, count)

    def _at(self, t: float) -> float:
        bit = self._bits[min(int(t // self.bit), len(self._bits) - 1)]
        return self.mean + self.amp if bit else self.mean - self.amp

    def levels(self) -> tuple[float, ...]:
        """See :meth:`Programme.levels`."""
        return (self.mean - self.amp, self.mean + self.amp)


class SequenceProgramme(Programme):
    """Programmes one after the other."""

    kind = 'sequence'

    def __init__(self, parts: Sequence[Programme]) -> None:
        """Play ``parts`` in order; each starts when the one before has ended."""
        self.parts = tuple(parts)
        self.spec = '+'.join(p.spec for p in self.parts)
        self._starts = [0.0]
        for p in self.parts:
            self._starts.append(self._starts[-1] + p.duration)
        self.duration = self._starts[-1]

    def _at(self, t: float) -> float:
        i = bisect.bisect_right(self._starts, t) - 1
        return self.parts[i].sample(t - self._starts[i])

    def levels(self) -> tuple[float, ...]:
        """See :meth:`Programme.levels`."""
        return tuple(v for p in self.parts for v in p.levels())


def _number(spec: str, text: str, name: str) -> float:
    text = text.strip()
    try:
        value = float(text)
    except ValueError:
        raise _fail(spec, f'{name}={text!r} is not a number') from None
    if not math.isfinite(value):
        raise _fail(spec, f'{name}={text!r} is not finite')
    return value


def _split(spec: str, kind: str, body: str) -> tuple[list[str], list[str]]:
    halves = body.split('@')
    if len(halves) != 2 or not halves[0].strip() or not halves[1].strip():
        raise _fail(spec, f'expected {_USAGE[kind]}')
    return halves[0].split(','), halves[1].split(',')


def _parse_one(spec: str, part: str) -> Programme:
    kind, body = split_kind(part, _USAGE, lambda reason: _fail(spec, reason))
    left, right = _split(spec, kind, body)
    usage = f'expected {_USAGE[kind]}'
    if kind in ('steps', 'ramp'):
        if len(right) != 1:
            raise _fail(spec, usage)
        values = [_number(spec, v, f'V{i}' if kind == 'ramp' else f'V{i + 1}')
                  for i, v in enumerate(left)]
        if kind == 'steps':
            return StepsProgramme(values, _number(spec, right[0], 'PERIOD_S'))
        return RampProgramme(values, _number(spec, right[0], 'SLOPE_V_PER_S'))
    if kind == 'pulses':
        if len(left) != 3 or len(right) != 2:
            raise _fail(spec, usage)
        v = [_number(spec, x, n) for x, n in zip(left, ('V_FIRST', 'V_LAST', 'V_STEP'))]
        t = [_number(spec, x, n) for x, n in zip(right, ('ON_S', 'OFF_S'))]
        return PulsesProgramme(*v, *t)
    if len(left) != 2 or len(right) not in (2, 3):
        raise _fail(spec, usage)
    mean, amp = (_number(spec, x, n) for x, n in zip(left, ('MEAN_V', 'AMP_V')))
    bit, duration = (_number(spec, x, n) for x, n in zip(right, ('BIT_S', 'DURATION_S')))
    seed = 1
    if len(right) == 3:
        value = _number(spec, right[2], 'SEED')
        if not value.is_integer():
            raise _fail(spec, f'SEED={right[2].strip()!r} is not an integer')
        seed = int(value)
    return PrbsProgramme(mean, amp, bit, duration, seed)


def parse_programme(spec: str, *, max_voltage: float | None = None) -> Programme:
    """
    Parse a voltage programme SPEC (see the module docstring for the grammar).

    :param spec: e.g. ``'pulses:4,10.5,0.5@4,4'`` or ``'steps:0,6@2+prbs:6,1@0.5,20'``.
    :param max_voltage: if given, every level must lie in ``[0, max_voltage]`` (V).

    :return: A :class:`Programme` whose ``spec`` is the normalised SPEC.

    :raises SpecError: malformed SPEC, non-finite or out-of-range value, or a programme
        longer than :data:`MAX_DURATION_S` (one-line message quoting the SPEC).
    """
    if not isinstance(spec, str):
        raise _fail(spec, 'expected a string')
    try:
        parts = [_parse_one(spec, p) for p in spec.split('+')]
    except SpecError as exc:
        raise _fail(spec, exc.reason) from None
    prog = parts[0] if len(parts) == 1 else SequenceProgramme(parts)
    if prog.duration > MAX_DURATION_S:
        raise _fail(spec, f'{_fmt(prog.duration)} s is longer than {_fmt(MAX_DURATION_S)} s')
    hi = math.inf if max_voltage is None else max_voltage
    for v in prog.levels():
        if not 0.0 <= v <= hi:
            raise _fail(spec, f'{_fmt(v)} V is outside [0, {_fmt(hi)}] V')
    return prog


class Excitation:
    """
    A programme with its safety stops, sample by sample (what an excitation node runs).

    The output is 0 V while stopped. A stop begins when the measured angle is not finite
    or leaves ``[min_angle, max_angle]``, or the temperature (an estimate, if there is
    one) passes ``max_temperature``. Unless ``latch``, the programme resumes (its clock
    never stops) once the angle is back within ``[min_angle, resume_angle]`` and the
    temperature below ``max_temperature - temperature_hysteresis``.
    """

    def __init__(self, programme: Programme, *, min_angle: float, max_angle: float,
                 resume_angle: float, max_temperature: float,
                 temperature_hysteresis: float, latch: bool, max_voltage: float) -> None:
        """
        Guard ``programme``; angles in rad, temperatures in degC, voltage in V.

        :raises ValueError: ``min_angle <= resume_angle <= max_angle`` does not hold.
        """
        if not min_angle <= resume_angle <= max_angle:
            raise ValueError('angles must satisfy min_angle <= resume_angle <= max_angle')
        self.programme = programme
        self.min_angle, self.max_angle = min_angle, max_angle
        self.resume_angle = resume_angle
        self.max_temperature = max_temperature
        self.resume_temperature = max_temperature - temperature_hysteresis
        self.latch = latch
        self.max_voltage = max_voltage
        #: why the output is 0 V now ('' while the programme plays)
        self.stop_reason = ''
        #: (time, reason) of every stop
        self.stops: list[tuple[float, str]] = []

    @property
    def stopped(self) -> bool:
        """Return True while a safety stop holds the output at 0 V."""
        return bool(self.stop_reason)

    def finished(self, t: float) -> bool:
        """Return True once programme time ``t`` (s) is past the programme's end."""
        return t >= self.programme.duration

    def command(self, t: float, angle: float, temperature: float | None = None) -> float:
        """
        Return the voltage to apply after a sample.

        :param t: programme time of the sample (s).
        :param angle: measured angle (rad).
        :param temperature: the wire temperature estimate (degC), or None without one.
        """
        hot = temperature is not None and math.isfinite(temperature) \
            and temperature > self.max_temperature
        out = not (math.isfinite(angle) and self.min_angle <= angle <= self.max_angle)
        if not self.stopped and (out or hot):
            self.stop_reason = (f'angle {math.degrees(angle):.1f} deg outside '
                                f'[{math.degrees(self.min_angle):g}, '
                                f'{math.degrees(self.max_angle):g}] deg' if out else
                                f'temperature {temperature:.1f} degC above '
                                f'{self.max_temperature:g} degC')
            self.stops.append((t, self.stop_reason))
        elif self.stopped and not self.latch:
            cool = temperature is None or not math.isfinite(temperature) \
                or temperature < self.resume_temperature
            if math.isfinite(angle) and self.min_angle <= angle <= self.resume_angle and cool:
                self.stop_reason = ''
        if self.stopped:
            return 0.0
        return min(max(self.programme.sample(t), 0.0), self.max_voltage)

# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Message conversion shared by the nodes: validated reads, allocation-free writes."""

from __future__ import annotations

import math

from builtin_interfaces.msg import Time as TimeMsg
from sensor_msgs.msg import FluidPressure, JointState, Temperature

from .stamps import sec_to_stamp, stamp_to_sec

__all__ = ['HEAT_BALANCE_NAMES', 'HEATING_LIMIT_NAMES', 'VOLTAGE_LIMIT_NAMES',
           'InputError', 'ClockOffsetError', 'check_lead', 'check_order', 'read_stamp',
           'read_joint', 'read_scalar', 'read_named', 'JointWriter', 'NamedWriter',
           'ScalarWriter']

#: heat_balance_estimate: JointState names, values in position (1, degC)
HEAT_BALANCE_NAMES = ('loss_scale_error', 'ambient_offset')
#: heating_limit: JointState names, values in effort (V)
HEATING_LIMIT_NAMES = ('approach', 'hold')
#: voltage_limit: JointState name, the value in effort (V)
VOLTAGE_LIMIT_NAMES = ('limit',)

#: finite values beyond these are not readings of this arm: refused as malformed
ANGLE_BOUND = 2.0 * math.pi         # rad (a full turn)
RATE_BOUND = 1e3                    # rad/s
ACCELERATION_BOUND = 1e6            # rad/s^2
STRESS_BOUND = 1e10                 # Pa (ten times any wire's strength)

#: the parameter that sets how far a stamp may be ahead of the receiving node's clock
MAX_CLOCK_OFFSET_PARAMETER = 'loop.max_clock_offset'


class InputError(ValueError):
    """A malformed or non-finite input message; the message says what was wrong."""


class ClockOffsetError(InputError):
    """A stamp too far ahead of the node's clock: the clocks disagree; says by how much."""

    def __init__(self, lead: float, max_lead: float) -> None:
        """Name the measured offset ``lead`` (s) and the tolerance ``max_lead`` (s)."""
        super().__init__(f"stamp {lead:.3g} s ahead of this node's clock, more than "
                         f'{MAX_CLOCK_OFFSET_PARAMETER} ({max_lead:g} s): the clocks '
                         'disagree (not synchronised, or use_sim_time without /clock?)')
        self.lead = lead


def check_lead(t: float, now: float, max_lead: float) -> float:
    """
    Refuse a stamp ``t`` (s) more than ``max_lead`` ahead of the node clock's ``now``.

    The one check that compares a sender's clock with the receiver's: it catches clocks
    that disagree beyond ``loop.max_clock_offset`` (and a node on sim time that gets no
    /clock, whose clock reads 0).

    :return: the lead ``t - now`` (s; negative: the stamp is behind).
    :raises ClockOffsetError: the stamp is too far ahead.
    """
    lead = t - now
    if lead > max_lead:
        raise ClockOffsetError(lead, max_lead)
    return lead


def check_order(t: float, t_last: float) -> None:
    """
    Refuse a lockstep stamp ``t`` (s) before the stream's last one ``t_last``.

    An equal stamp (a resent sample) passes; callers decide what a repeat means. Real-time
    streams are ordered by :class:`.timing.InputClock` instead.

    :raises InputError: the stamp went back in time.
    """
    if t < t_last:
        raise InputError(f'stamp went back in time ({t:.6f} s after {t_last:.6f} s)')


def read_stamp(stamp: TimeMsg) -> float:
    """
    Seconds of a header stamp.

    :raises InputError: nanosec >= 1e9 (not a normalised builtin_interfaces/Time).
    """
    if stamp.nanosec >= 1_000_000_000:
        raise InputError(f'stamp nanosec={stamp.nanosec} is not below 1e9')
    return stamp_to_sec(stamp)


def read_joint(msg: JointState, name: str, *, need_velocity: bool = False,
               need_effort: bool = False) -> tuple[float, float, float, float]:
    """
    (stamp s, position, velocity, effort) of joint ``name`` in a JointState.

    Missing velocity/effort read as 0 unless required. Position is an angle (rad),
    velocity its rate, effort an angular acceleration (the set-point's feed-forward).

    :raises InputError: unknown joint, arrays of the wrong length, a malformed stamp, or
        a non-finite value or one beyond ANGLE_BOUND, RATE_BOUND, ACCELERATION_BOUND.
    """
    try:
        i = msg.name.index(name)           # a list (or tuple): no copy per message
    except ValueError:
        raise InputError(f'no joint {name!r} in {list(msg.name)}') from None
    n = len(msg.name)
    if len(msg.position) != n:
        raise InputError(f'{len(msg.position)} positions for {n} names')
    vel = eff = 0.0
    if len(msg.velocity):
        if len(msg.velocity) != n:
            raise InputError(f'{len(msg.velocity)} velocities for {n} names')
        vel = msg.velocity[i]
    elif need_velocity:
        raise InputError('no velocity')
    if len(msg.effort):
        if len(msg.effort) != n:
            raise InputError(f'{len(msg.effort)} efforts for {n} names')
        eff = msg.effort[i]
    elif need_effort:
        raise InputError('no effort')
    pos = msg.position[i]
    t = read_stamp(msg.header.stamp)
    if not (math.isfinite(pos) and math.isfinite(vel) and math.isfinite(eff)):
        raise InputError(f'non-finite value in joint {name!r}')
    if abs(pos) > ANGLE_BOUND or abs(vel) > RATE_BOUND or abs(eff) > ACCELERATION_BOUND:
        raise InputError(f'joint {name!r} value beyond its physical bound '
                         f'(position {pos:.3g}, velocity {vel:.3g}, effort {eff:.3g})')
    return t, float(pos), float(vel), float(eff)


def read_scalar(msg: FluidPressure | Temperature) -> tuple[float, float]:
    """
    (stamp s, value) of a FluidPressure (Pa) or Temperature (degC) message.

    :raises InputError: a non-finite value, a stress beyond STRESS_BOUND, or a
        malformed stamp.
    """
    pressure = isinstance(msg, FluidPressure)
    value = msg.fluid_pressure if pressure else msg.temperature
    if not math.isfinite(value):
        raise InputError('non-finite value')
    if pressure and abs(value) > STRESS_BOUND:
        raise InputError(f'stress {value:.3g} Pa beyond {STRESS_BOUND:g} Pa')
    return read_stamp(msg.header.stamp), float(value)


class JointWriter:
    """One reusable JointState for a single named joint."""

    def __init__(self, name: str, *, velocity: bool = True, effort: bool = False) -> None:
        """Message with ``name`` and the chosen fields."""
        self.msg = JointState()
        self.msg.name = [name]
        self.msg.position = [0.0]
        self.msg.velocity = [0.0] if velocity else []
        self.msg.effort = [0.0] if effort else []
        self._velocity = velocity
        self._effort = effort

    def fill(self, t: float, position: float, velocity: float = 0.0,
             effort: float = 0.0) -> JointState:
        """Set stamp and values; return the message (never NaN: callers check)."""
        m = self.msg
        sec_to_stamp(t, m.header.stamp)
        m.position[0] = position
        if self._velocity:
            m.velocity[0] = velocity
        if self._effort:
            m.effort[0] = effort
        return m


class ScalarWriter:
    """One reusable FluidPressure (Pa) or Temperature (degC) message."""

    def __init__(self, kind: type[FluidPressure] | type[Temperature]) -> None:
        """Message of ``kind``."""
        self.msg = kind()
        self._pressure = kind is FluidPressure

    def fill(self, t: float, value: float, variance: float = 0.0) -> FluidPressure | Temperature:
        """Set stamp, value and variance; return the message."""
        m = self.msg
        sec_to_stamp(t, m.header.stamp)
        if self._pressure:
            m.fluid_pressure = value
        else:
            m.temperature = value
        m.variance = variance
        return m


class NamedWriter:
    """One reusable JointState carrying named values in one field (position or effort)."""

    def __init__(self, names: tuple[str, ...], field: str) -> None:
        """Message with ``names``, their values in ``field`` and the other fields empty."""
        self.msg = JointState()
        self.msg.name = list(names)
        setattr(self.msg, field, [0.0] * len(names))
        self._values = getattr(self.msg, field)      # the message's own array, set in place

    def fill(self, t: float, *values: float) -> JointState:
        """Set stamp and values (never NaN: callers check); return the message."""
        sec_to_stamp(t, self.msg.header.stamp)
        for i, v in enumerate(values):
            self._values[i] = v
        return self.msg


def read_named(msg: JointState, names: tuple[str, ...], field: str) -> tuple[float, list[float]]:
    """
    (stamp s, values) of ``names`` in ``field`` of a JointState written by :class:`NamedWriter`.

    :raises InputError: a name missing, arrays of the wrong length, a malformed stamp or a
        non-finite value.
    """
    have = list(msg.name)
    values = getattr(msg, field)
    if len(values) != len(have):
        raise InputError(f'{len(values)} values in {field} for {len(have)} names')
    out = []
    for name in names:
        try:
            v = float(values[have.index(name)])
        except ValueError:
            raise InputError(f'no {name!r} in {have}') from None
        if not math.isfinite(v):
            raise InputError(f'{name} is {v}')
        out.append(v)
    return read_stamp(msg.header.stamp), out

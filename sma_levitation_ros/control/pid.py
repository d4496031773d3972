# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Discrete PID controller with filtered derivative on the measurement and anti-windup.

The controller is written for pure-Python simulation loops at 1-10 kHz: :meth:`Pid.update`
uses float scalar math only and allocates nothing.

Control law at each call (``e = setpoint - measurement``)::

    P = kp * e
    D = kd * Df,   Df = low-pass(-(d measurement / dt), derivative_filter_tau)
    u_raw = feedforward + P + I + D
    u = clamp(u_raw, out_min, out_max)
    I += (ki * e + kb * (u - u_raw)) * dt            (kb = antiwindup_gain > 0)
    I += ki * e * dt unless u_raw is beyond a limit in the direction of e   (kb = 0)

The integral term ``I`` is stored in output units, so changing ``ki`` on the fly is
bumpless. The derivative acts on the measurement only (no kick on set-point steps) and
is zero on the first call after :meth:`Pid.reset`. The derivative filter is the
backward-Euler discretisation of ``tau * Df' + Df = raw``, stable for any ``dt``.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

from ..params import param, ParamError, Params

__all__ = ['PidParams', 'Pid']

_isfinite = math.isfinite


@dataclass(frozen=True)
class PidParams(Params):
    """
    Gains, filter and limits of a :class:`Pid`.

    Gains are non-negative (direct action: a positive error raises the output); negate
    set-point and measurement for a reverse-acting plant. The default anti-windup is
    conditional integration (``antiwindup_gain = 0``), which needs no tuning; for
    back-calculation ``antiwindup_gain ~ ki / kp`` (``1 / Ti``) is a good start.
    """

    kp: float = param(1.0, unit='', lo=0.0,
                      description='proportional gain (output units per error unit)')
    ki: float = param(0.0, unit='1/s', lo=0.0,
                      description='integral gain (output units per error unit and second)')
    kd: float = param(0.0, unit='s', lo=0.0,
                      description='derivative gain on -measurement '
                                  '(output units per error unit/s)')
    derivative_filter_tau: float = param(
        0.01, unit='s', lo=0.0,
        description='time constant of the first-order low-pass on the derivative (0: none)')
    antiwindup_gain: float = param(
        0.0, unit='1/s', lo=0.0,
        description='back-calculation gain kb; 0 selects conditional integration')
    out_min: float = param(0.0, unit='', description='lower output limit (output units)')
    out_max: float = param(1.0, unit='', description='upper output limit (output units)')

    def validate(self) -> None:
        """
        Check ``out_min < out_max``.

        :raises ParamError: the output limits are empty or inverted.
        """
        if not self.out_min < self.out_max:
            raise ParamError(f'out_min={self.out_min:g} must be < out_max={self.out_max:g}')


class Pid:
    """
    PID controller; see the module docstring for the control law.

    :ivar last_output: output of the last accepted :meth:`update` (output units).
    :ivar saturated: True if that output was clamped to ``out_min`` or ``out_max``.
    :ivar p: proportional term of that output.
    :ivar i: integral term of that output.
    :ivar d: derivative term of that output.
    :ivar rejected: number of :meth:`update` calls rejected for a bad ``dt`` or a
        non-finite input (lifetime counter, not cleared by :meth:`reset`).
    """

    __slots__ = ('_params', '_kp', '_ki', '_kd', '_tau', '_kb', '_lo', '_hi',
                 '_integral', '_dfilt', '_prev_meas', '_primed',
                 'last_output', 'saturated', 'p', 'i', 'd', 'rejected')

    def __init__(self, params: PidParams | None = None) -> None:
        """
        Create a controller at rest with output 0 clamped into the limits.

        :param params: gains and limits (defaults: ``PidParams()``).
        """
        self._apply(PidParams() if params is None else params)
        self.rejected = 0
        self.reset()

    @property
    def params(self) -> PidParams:
        """Return the current parameters."""
        return self._params

    def set_params(self, params: PidParams) -> None:
        """
        Retune live, keeping the integrator and derivative-filter state.

        The integral term is kept in output units, so a new ``ki`` does not move the
        output; new ``kp``/``kd`` act on the next error/derivative as usual.

        :raises TypeError: ``params`` is not a PidParams.
        """
        self._apply(params)

    def _apply(self, params: PidParams) -> None:
        if not isinstance(params, PidParams):
            raise TypeError(f'expected PidParams, got {type(params).__name__}')
        self._params = params
        self._kp = float(params.kp)
        self._ki = float(params.ki)
        self._kd = float(params.kd)
        self._tau = float(params.derivative_filter_tau)
        self._kb = float(params.antiwindup_gain)
        self._lo = float(params.out_min)
        self._hi = float(params.out_max)

    def reset(self, output: float = 0.0) -> None:
        """
        Clear the state, bumplessly.

        The integrator is set so that the next output equals ``output`` (clamped into
        the limits) when the error and feedforward are zero; the next derivative is 0.

        :param output: output to resume from (output units); non-finite means 0.
        """
        output = float(output)
        if not _isfinite(output):
            output = 0.0
        output = min(max(output, self._lo), self._hi)
        self._integral = output
        self._dfilt = 0.0
        self._prev_meas = 0.0
        self._primed = False
        self.last_output = output
        self.saturated = False
        self.p = 0.0
        self.i = output
        self.d = 0.0

    def update(self, setpoint: float, measurement: float, dt: float,
               feedforward: float = 0.0, out_max: float | None = None) -> float:
        """
        Advance one step and return the clamped output.

        :param setpoint: desired value (measurement units).
        :param measurement: measured value (measurement units).
        :param dt: time since the previous call (s), > 0.
        :param feedforward: added to the output before clamping (output units).
        :param out_max: upper output limit of this step only (a governor's), taken if it
            is below the configured ``out_max`` and not below ``out_min``; the
            anti-windup acts on it like on the configured limit.

        :return: Output in ``[out_min, out_max]``. If ``dt`` is not a finite positive number
            or an input is not finite, the last output is returned, the state is left
            unchanged and ``rejected`` is incremented.
        """
        if not (dt > 0.0 and _isfinite(setpoint + measurement + feedforward + dt)):
            self.rejected += 1
            return self.last_output
        e = setpoint - measurement
        p = self._kp * e
        if self._primed:
            raw = (self._prev_meas - measurement) / dt
            tau = self._tau
            if tau > 0.0:
                df = self._dfilt + dt / (tau + dt) * (raw - self._dfilt)
            else:
                df = raw
        else:
            df = 0.0
        d = self._kd * df
        i = self._integral
        u_raw = feedforward + p + i + d
        hi = self._hi
        lo = self._lo
        if out_max is not None and lo <= out_max < hi:
            hi = out_max
        if u_raw > hi:
            u = hi
            sat = True
        elif u_raw < lo:
            u = lo
            sat = True
        else:
            u = u_raw
            sat = False
        kb = self._kb
        if kb > 0.0:
            i_next = i + (self._ki * e + kb * (u - u_raw)) * dt
        elif sat and ((u_raw > hi and e > 0.0) or (u_raw < lo and e < 0.0)):
            i_next = i
        else:
            i_next = i + self._ki * e * dt
        if not (_isfinite(u_raw) and _isfinite(i_next)):
            self.rejected += 1
            return self.last_output
        self._integral = i_next
        self._dfilt = df
        self._prev_meas = measurement
        self._primed = True
        self.p = p
        self.i = i
        self.d = d
        self.saturated = sat
        self.last_output = u
        return u

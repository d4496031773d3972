# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Discrete PID controller with filtered derivative on the measurement and anti-windup.

The law is one compiled function (:func:`pid_update`, numba) on two float arrays, called
by :meth:`Pid.update` and by compiled sample loops alike; it allocates nothing.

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

from numba import njit
import numpy as np

from ..params import param, ParamError, Params

__all__ = ['PidParams', 'Pid', 'pid_update']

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


# parameter array of the kernel (:meth:`Pid._apply`)
G_KP, G_KI, G_KD, G_TAU, G_KB, G_LO, G_HI = range(7)
N_GAINS = 7
# state array of the kernel: integrator, derivative filter, previous measurement, primed
# (1.0 after the first accepted call), then the last accepted output and its terms, the
# saturation flag and the rejected-call counter
(S_INTEGRAL, S_DFILT, S_PREV, S_PRIMED, S_LAST, S_P, S_I, S_D, S_SATURATED,
 S_REJECTED) = range(10)
N_STATE = 10


@njit(cache=True, nogil=True, error_model='numpy')
def pid_update(g, s, setpoint, measurement, dt, feedforward, out_max):
    """
    One step of the control law (module docstring) on the arrays of a :class:`Pid`.

    :param g: gains and limits (``G_*``).
    :param s: state (``S_*``), updated in place.
    :param out_max: this step's upper limit (see :meth:`Pid.update`); NaN: none.
    :return: the output; on a rejected call the last output (state unchanged, the
        counter ``s[S_REJECTED]`` incremented).
    """
    if not (dt > 0.0 and math.isfinite(setpoint + measurement + feedforward + dt)):
        s[S_REJECTED] += 1.0
        return s[S_LAST]
    e = setpoint - measurement
    p = g[G_KP] * e
    if s[S_PRIMED] != 0.0:
        raw = (s[S_PREV] - measurement) / dt
        tau = g[G_TAU]
        if tau > 0.0:
            df = s[S_DFILT] + dt / (tau + dt) * (raw - s[S_DFILT])
        else:
            df = raw
    else:
        df = 0.0
    d = g[G_KD] * df
    i = s[S_INTEGRAL]
    u_raw = feedforward + p + i + d
    hi = g[G_HI]
    lo = g[G_LO]
    if lo <= out_max < hi:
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
    kb = g[G_KB]
    if kb > 0.0:
        i_next = i + (g[G_KI] * e + kb * (u - u_raw)) * dt
    elif sat and ((u_raw > hi and e > 0.0) or (u_raw < lo and e < 0.0)):
        i_next = i
    else:
        i_next = i + g[G_KI] * e * dt
    if not (math.isfinite(u_raw) and math.isfinite(i_next)):
        s[S_REJECTED] += 1.0
        return s[S_LAST]
    s[S_INTEGRAL] = i_next
    s[S_DFILT] = df
    s[S_PREV] = measurement
    s[S_PRIMED] = 1.0
    s[S_P] = p
    s[S_I] = i
    s[S_D] = d
    s[S_SATURATED] = 1.0 if sat else 0.0
    s[S_LAST] = u
    return u


_warm = False


def warm_up() -> None:
    """Load (or compile) :func:`pid_update` now, not at the first sample (idempotent)."""
    global _warm
    if not _warm:
        g = np.zeros(N_GAINS)
        g[G_HI] = 1.0
        pid_update(g, np.zeros(N_STATE), 0.0, 0.0, 1.0, 0.0, math.nan)
        _warm = True


class Pid:
    """
    PID controller; see the module docstring for the control law.

    The law is the compiled :func:`pid_update` on two float arrays, ``gains``
    (``G_*``) and ``state`` (``S_*``), which compiled loops pass to it directly.

    :ivar last_output: output of the last accepted :meth:`update` (output units).
    :ivar saturated: True if that output was clamped to ``out_min`` or ``out_max``.
    :ivar p: proportional term of that output.
    :ivar i: integral term of that output.
    :ivar d: derivative term of that output.
    :ivar rejected: number of :meth:`update` calls rejected for a bad ``dt`` or a
        non-finite input (lifetime counter, not cleared by :meth:`reset`).
    """

    __slots__ = ('_params', 'gains', 'state')

    def __init__(self, params: PidParams | None = None) -> None:
        """
        Create a controller at rest with output 0 clamped into the limits.

        :param params: gains and limits (defaults: ``PidParams()``).
        """
        warm_up()
        self.gains = np.zeros(N_GAINS)
        self.state = np.zeros(N_STATE)
        self._apply(PidParams() if params is None else params)
        self.reset()

    @property
    def params(self) -> PidParams:
        """Return the current parameters."""
        return self._params

    @property
    def last_output(self) -> float:
        """Return the output of the last accepted update."""
        return float(self.state[S_LAST])

    @property
    def saturated(self) -> bool:
        """Return True if that output was clamped."""
        return bool(self.state[S_SATURATED] != 0.0)

    @property
    def p(self) -> float:
        """Return the proportional term of that output."""
        return float(self.state[S_P])

    @property
    def i(self) -> float:
        """Return the integral term of that output."""
        return float(self.state[S_I])

    @property
    def d(self) -> float:
        """Return the derivative term of that output."""
        return float(self.state[S_D])

    @property
    def rejected(self) -> int:
        """Return the number of rejected update calls (lifetime)."""
        return int(self.state[S_REJECTED])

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
        self.gains[:] = (params.kp, params.ki, params.kd, params.derivative_filter_tau,
                         params.antiwindup_gain, params.out_min, params.out_max)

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
        output = min(max(output, float(self.gains[G_LO])), float(self.gains[G_HI]))
        s = self.state
        rejected = s[S_REJECTED]
        s[:] = 0.0
        s[S_INTEGRAL] = s[S_LAST] = s[S_I] = output
        s[S_REJECTED] = rejected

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
        return pid_update(self.gains, self.state, float(setpoint), float(measurement),
                          float(dt), float(feedforward),
                          math.nan if out_max is None else float(out_max))

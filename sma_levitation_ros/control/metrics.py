# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Post-processing metrics of logged responses: step metrics, RMS, JSON-safe reports.

This is offline code (numpy allowed); nothing here runs inside the simulation step.
Crossing times are linearly interpolated between samples.
"""

from __future__ import annotations

from collections.abc import Mapping
import math
from typing import Any

import numpy as np

__all__ = ['MetricsError', 'step_metrics', 'rms', 'rms_error', 'lag_compensated_rms_error',
           'json_safe']


class MetricsError(ValueError):
    """Invalid input to a metric; the message gives the reason."""


def _as_1d(name: str, values: Any) -> np.ndarray:
    arr = np.asarray(values, dtype=float)
    if arr.ndim != 1:
        raise MetricsError(f'{name} must be 1-D, got shape {arr.shape}')
    if not np.all(np.isfinite(arr)):
        raise MetricsError(f'{name} contains non-finite values')
    return arr


def _check_scalar(name: str, value: float, *, positive: bool = False) -> float:
    value = float(value)
    if not math.isfinite(value) or (positive and value <= 0.0):
        raise MetricsError(f'{name}={value!r} must be finite' + (' and > 0' if positive else ''))
    return value


def _first_crossing(t: np.ndarray, s: np.ndarray, level: float) -> float:
    """First time ``s`` reaches ``level`` (``s`` rising towards it), interpolated."""
    idx = np.flatnonzero(s >= level)
    if idx.size == 0:
        return math.inf
    k = int(idx[0])
    if k == 0:
        return float(t[0])
    s0, s1 = s[k - 1], s[k]
    return float(t[k - 1] + (t[k] - t[k - 1]) * (level - s0) / (s1 - s0))


def step_metrics(t: Any, y: Any, target: float, y0: float, *, t_step: float = 0.0,
                 t_end: float | None = None, band: float = 0.02,
                 tail: float = 1.0) -> dict[str, float]:
    """
    Classic step-response metrics over the window ``[t_step, t_end]``.

    :param t: sample times (s), shape (N,), non-decreasing.
    :param y: response, shape (N,), any unit.
    :param target: final value of the step (unit of ``y``).
    :param y0: value before the step (unit of ``y``); must differ from ``target``.
    :param t_step: time of the step (s); times are reported relative to it.
    :param t_end: end of the window (s); default the last sample time.
    :param band: settling band as a fraction of ``|target - y0|`` (> 0).
    :param tail: length of the final stretch of the window averaged for the steady-state
        error (s, > 0); the whole window if it is shorter.

    :return: ``settling_time`` (s after ``t_step``; first time after which
        ``|y - target| <= band |target - y0|`` holds up to ``t_end``; 0 if always
        within, ``math.inf`` if the last sample is outside), ``overshoot`` (% of
        ``|target - y0|`` beyond ``target`` in the step direction, >= 0),
        ``steady_state_error`` (mean of ``y - target`` over the tail, unit of ``y``),
        ``rise_time`` (10 % to 90 % of the step, s; ``math.inf`` if 90 % is never
        reached).

    :raises MetricsError: (a ValueError) mismatched lengths, fewer than 2 samples in the
        window, non-finite data, decreasing times, ``target == y0`` or bad options.
    """
    t = _as_1d('t', t)
    y = _as_1d('y', y)
    if t.shape != y.shape:
        raise MetricsError(f't and y differ in length ({t.size} != {y.size})')
    if t.size < 2:
        raise MetricsError(f'need at least 2 samples, got {t.size}')
    if np.any(np.diff(t) < 0.0):
        raise MetricsError('t must be non-decreasing')
    target = _check_scalar('target', target)
    y0 = _check_scalar('y0', y0)
    t_step = _check_scalar('t_step', t_step)
    band = _check_scalar('band', band, positive=True)
    tail = _check_scalar('tail', tail, positive=True)
    t_end = float(t[-1]) if t_end is None else _check_scalar('t_end', t_end)
    delta = target - y0
    if delta == 0.0:
        raise MetricsError(f'target == y0 == {target!r}: the step has no size')
    mask = (t >= t_step) & (t <= t_end)
    if np.count_nonzero(mask) < 2:
        raise MetricsError(
            f'window [{t_step:g}, {t_end:g}] s holds fewer than 2 samples')
    tw = t[mask]
    yw = y[mask]
    size = abs(delta)
    direction = 1.0 if delta > 0.0 else -1.0

    err = yw - target
    tol = band * size
    outside = np.flatnonzero(np.abs(err) > tol)
    if outside.size == 0:
        settling = 0.0
    elif outside[-1] == err.size - 1:
        settling = math.inf
    else:
        k = int(outside[-1])
        e0, e1 = err[k], err[k + 1]
        edge = tol if e0 > 0.0 else -tol
        frac = (e0 - edge) / (e0 - e1)
        settling = float(tw[k] + (tw[k + 1] - tw[k]) * frac) - t_step

    overshoot = max(0.0, float(np.max(direction * err))) / size * 100.0

    tail_mask = tw >= tw[-1] - tail
    sse = float(np.mean(err[tail_mask]))

    progress = direction * (yw - y0) / size
    t10 = _first_crossing(tw, progress, 0.1)
    t90 = _first_crossing(tw, progress, 0.9)
    rise = t90 - t10 if math.isfinite(t90) else math.inf

    return {
        'settling_time': settling,
        'overshoot': overshoot,
        'steady_state_error': sse,
        'rise_time': rise,
    }


def rms(values: Any) -> float:
    """
    Root mean square of a 1-D array-like (same unit as the values).

    :raises MetricsError: empty or non-finite input.
    """
    v = _as_1d('values', values)
    if v.size == 0:
        raise MetricsError('rms of an empty sequence')
    return float(math.sqrt(np.mean(v * v)))


def rms_error(t: Any, y: Any, ref: Any, *, t_from: float = 0.0) -> float:
    """
    RMS of ``y - ref`` over the samples with ``t >= t_from``.

    :param t: sample times (s), shape (N,).
    :param y: response, shape (N,).
    :param ref: reference, shape (N,), or a scalar for a constant reference.
    :param t_from: start of the evaluated stretch (s).

    :return: RMS error (unit of ``y``); samples are equally weighted.

    :raises MetricsError: mismatched shapes, non-finite data or no sample at ``t >= t_from``.
    """
    t = _as_1d('t', t)
    y = _as_1d('y', y)
    r = np.asarray(ref, dtype=float)
    if r.ndim == 0:
        r = np.full_like(y, float(r))
    r = _as_1d('ref', r)
    if not t.shape == y.shape == r.shape:
        raise MetricsError(
            f't, y and ref differ in length ({t.size}, {y.size}, {r.size})')
    t_from = _check_scalar('t_from', t_from)
    mask = t >= t_from
    if not np.any(mask):
        raise MetricsError(f'no sample at t >= {t_from:g} s')
    return rms(y[mask] - r[mask])


def lag_compensated_rms_error(t: Any, y: Any, ref: Any, *, t_from: float = 0.0,
                              max_lag: float, resolution: float = 1e-3
                              ) -> tuple[float, float]:
    """
    Smallest RMS of ``y(t) - ref(t - lag)`` over lags in ``[0, max_lag]``, and that lag.

    The reference is delayed by linear interpolation between its samples (held at its
    first value before ``t[0]``); the error is evaluated over ``t >= t_from``. The lag
    is searched on a grid of 10 ``resolution`` steps, then refined to ``resolution``
    around the best coarse lag (the RMS is smooth in the lag for a tracked sine).

    :param t: sample times (s), shape (N,), increasing.
    :param y: response, shape (N,).
    :param ref: reference, shape (N,).
    :param t_from: start of the evaluated stretch (s).
    :param max_lag: largest lag searched (s, > 0).
    :param resolution: lag resolution (s, > 0).

    :return: ``(rms, lag)``: the RMS error (unit of ``y``) and the lag (s) that gives it.

    :raises MetricsError: mismatched shapes, non-finite data, times not increasing, no
        sample at ``t >= t_from`` or bad options.
    """
    t = _as_1d('t', t)
    y = _as_1d('y', y)
    r = _as_1d('ref', ref)
    if not t.shape == y.shape == r.shape:
        raise MetricsError(
            f't, y and ref differ in length ({t.size}, {y.size}, {r.size})')
    if np.any(np.diff(t) <= 0.0):
        raise MetricsError('t must be increasing')
    t_from = _check_scalar('t_from', t_from)
    max_lag = _check_scalar('max_lag', max_lag, positive=True)
    resolution = _check_scalar('resolution', resolution, positive=True)
    mask = t >= t_from
    if not np.any(mask):
        raise MetricsError(f'no sample at t >= {t_from:g} s')
    tm, ym = t[mask], y[mask]

    def error(lag: float) -> float:
        return float(np.sqrt(np.mean((ym - np.interp(tm - lag, t, r)) ** 2)))

    coarse = 10.0 * resolution
    lags = np.arange(0.0, max_lag + 0.5 * coarse, coarse).clip(max=max_lag)
    best = min(lags, key=error)
    fine = np.unique((best + resolution * np.arange(-10, 11)).clip(0.0, max_lag))
    lag = float(min(fine, key=error))
    return error(lag), lag


def json_safe(obj: Any) -> Any:
    """
    Copy of ``obj`` that :func:`json.dumps` accepts with ``allow_nan=False``.

    Non-finite floats (``inf`` = never settled/reached, ``nan``) become ``None`` (JSON
    ``null``): strict JSON has no infinity and readers should treat ``null`` as "not
    reached / undefined". Mappings, lists, tuples and numpy arrays are converted
    recursively (tuples and arrays to lists); numpy scalars to Python scalars; mapping
    keys are kept if str/int/float/bool/None, else converted with ``str``.
    """
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        value = float(obj)
        return value if math.isfinite(value) else None
    if isinstance(obj, Mapping):
        return {(k if isinstance(k, (str, int, float, bool)) or k is None else str(k)):
                json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return [json_safe(v) for v in obj.tolist()]
    return obj

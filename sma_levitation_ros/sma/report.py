# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Scores of an SMA run (report.json) and its time series (timeseries.csv)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from .closed_loop import COLUMNS
from .params import WireParams
from ..control.metrics import lag_compensated_rms_error, rms_error, step_metrics
from ..control.setpoints import Reference
from ..tables import read_table, write_table

__all__ = ['CSV_COLUMNS', 'TARGETS', 'TRACK_FROM_S', 'score_run', 'step_segments',
           'tracking_errors', 'tracking_from', 'write_csv', 'read_csv']

#: timeseries.csv columns: those the closed loop records
CSV_COLUMNS = COLUMNS

#: what a run must meet: steps (issue #2; the paper settles in under 4 s), tracking, heat
TARGETS = {'settling_time_s': 4.0, 'overshoot_percent': 5.0, 'steady_state_error_deg': 0.2,
           'rms_tracking_error_deg': 1.0, 'lag_compensated_rms_error_deg': 1.0,
           'lag_s': 0.3, 'temperature_above_af_degC': 10.0}
#: tracking errors are taken from this time on (s; half the run if shorter): the arm
#: starts at rest at 0 deg, wherever the reference starts
TRACK_FROM_S = 2.0
#: settling band, a fraction of the step
STEP_BAND = 0.02
#: the longest lag searched for a sine (s), at most a quarter of its period
MAX_SINE_LAG_S = 1.0


def write_csv(data: Mapping[str, np.ndarray], path: Path) -> None:
    """Write the run as CSV with a header row (undefined values as ``nan``)."""
    write_table(path, data, CSV_COLUMNS)


def read_csv(path: Path) -> dict[str, np.ndarray]:
    """Read a timeseries.csv back into ``{column: array}``."""
    return read_table(path)


def tracking_from(t_end: float) -> float:
    """Start of the tracking errors of a run ending at ``t_end`` (s): TRACK_FROM_S or half."""
    return min(TRACK_FROM_S, 0.5 * float(t_end))


def step_segments(data: Mapping[str, np.ndarray], reference: Reference,
                  duration: float) -> list[dict[str, float]]:
    """
    Step metrics of every change of target of a ``step`` or ``steps`` reference.

    Consecutive segments with one target are one step; the first step starts from the
    arm's initial angle, each later one from the previous target. Each step is scored
    in its own segment: 2 % settling time from the segment start (``inf`` if the angle
    is outside the band when the segment, or the run, ends), overshoot in percent of
    the step, steady-state error as the mean error over the segment's last quarter (at
    most 1 s), 10-90 % rise time, peak temperature. A segment with fewer than two
    samples is left out.

    :param data: the run's columns (``t``, ``theta``, ``T``; SI units, degC).
    :param reference: the run's reference; other kinds give no steps.
    :param duration: length of the run (s).

    :return: one dict per step: ``t_start``, ``t_end`` (s), ``from_deg``, ``target_deg``,
        ``settling_time_s``, ``overshoot_percent``, ``steady_state_error_deg``,
        ``rise_time_s``, ``peak_temperature_degC``.
    """
    if reference.kind not in ('step', 'steps'):
        return []
    t = np.asarray(data['t'], dtype=float)
    theta = np.asarray(data['theta'], dtype=float)
    temp = np.asarray(data['T'], dtype=float)
    merged: list[tuple[float, float, float]] = []
    for start, end, target in reference.segments(duration):
        if merged and merged[-1][2] == target:
            merged[-1] = (merged[-1][0], end, target)
        else:
            merged.append((start, end, target))
    out = []
    y0 = float(theta[0])
    for start, end, target in merged:
        window = (t >= start) & (t <= end)
        if abs(target - y0) < 1e-9 or np.count_nonzero(window) < 2:
            y0 = target
            continue
        m = step_metrics(t, theta, target, y0, t_step=start, t_end=end, band=STEP_BAND,
                         tail=min(1.0, 0.25 * (end - start)))
        out.append({'t_start': start, 't_end': end, 'from_deg': math.degrees(y0),
                    'target_deg': math.degrees(target),
                    'settling_time_s': m['settling_time'],
                    'overshoot_percent': m['overshoot'],
                    'steady_state_error_deg': math.degrees(m['steady_state_error']),
                    'rise_time_s': m['rise_time'],
                    'peak_temperature_degC': float(np.max(temp[window]))})
        y0 = target
    return out


def tracking_errors(data: Mapping[str, np.ndarray], reference: Reference) -> dict[str, Any]:
    """
    Angle tracking errors of a run, from :data:`TRACK_FROM_S` (half the run if shorter).

    Samples without a reference (a real-time bag may start before the first set-point)
    are left out. For a sine also the lag-compensated error: the smallest RMS of
    ``theta(t) - theta_ref(t - lag)`` over lags up to a quarter period (at most
    :data:`MAX_SINE_LAG_S`), and that lag.

    :return: ``tracking_from_s``, ``rms_tracking_error_deg``, ``max_abs_tracking_error_deg``
        and for a sine ``lag_compensated_rms_error_deg``, ``lag_s``.
    """
    t = np.asarray(data['t'], dtype=float)
    theta = np.asarray(data['theta'], dtype=float)
    ref = np.asarray(data['theta_ref'], dtype=float)
    ok = np.isfinite(theta) & np.isfinite(ref)
    t, y, r = t[ok], np.degrees(theta[ok]), np.degrees(ref[ok])
    t_from = tracking_from(t[-1])
    out: dict[str, Any] = {
        'tracking_from_s': t_from,
        'rms_tracking_error_deg': rms_error(t, y, r, t_from=t_from),
        'max_abs_tracking_error_deg': float(np.max(np.abs(y - r)[t >= t_from])),
    }
    if reference.kind == 'sine':
        omega = float(getattr(reference, 'omega'))
        rms, lag = lag_compensated_rms_error(
            t, y, r, t_from=t_from, max_lag=min(MAX_SINE_LAG_S, 0.5 * math.pi / omega))
        out.update(lag_compensated_rms_error_deg=rms, lag_s=lag)
    return out


def score_run(data: Mapping[str, np.ndarray], reference: Reference,
              wire: WireParams) -> dict[str, Any]:
    """
    Metrics of one run and the :data:`TARGETS` it meets.

    Every reference kind has a tracking criterion: ``step`` and ``steps`` runs are
    scored step by step (:func:`step_segments`; the top-level figures are the worst
    step); a ramp, or a step reference that never changes the arm's target, by its RMS
    tracking error; a sine by its lag-compensated RMS error and the lag
    (:func:`tracking_errors`). Every run must keep the wire within
    ``temperature_above_af_degC`` of the stress-shifted A_f.
    """
    t = np.asarray(data['t'])
    duration = float(t[-1])
    segments = step_segments(data, reference, duration)
    sigma = np.asarray(data['sigma'])
    af_shifted = wire.austenite_finish + sigma / wire.stress_influence_austenite
    theta, ref = np.asarray(data['theta']), np.asarray(data['theta_ref'])
    ok = np.isfinite(theta) & np.isfinite(ref)
    volts = np.asarray(data['V'], dtype=float)
    report: dict[str, Any] = {
        **tracking_errors(data, reference),
        'rms_tracking_error_whole_run_deg': math.degrees(
            rms_error(t[ok], theta[ok], ref[ok])),
        'samples_without_reference': int(np.count_nonzero(~ok)),
        'peak_temperature_degC': float(np.max(data['T'])),
        'peak_temperature_above_af_degC': float(np.max(np.asarray(data['T']) - af_shifted)),
        'peak_voltage_V': (float(np.nanmax(volts)) if np.isfinite(volts).any()
                           else math.nan),
        'rms_stress_estimation_error_MPa': float(
            np.sqrt(np.mean((sigma - np.asarray(data['sigma_hat'])) ** 2)) / 1e6),
        'segments': segments,
    }
    checks = {'temperature_above_af_degC': report['peak_temperature_above_af_degC']
              <= TARGETS['temperature_above_af_degC']}
    if segments:
        report['settling_time_s'] = max(s['settling_time_s'] for s in segments)
        report['overshoot_percent'] = max(s['overshoot_percent'] for s in segments)
        report['steady_state_error_deg'] = max(
            (s['steady_state_error_deg'] for s in segments), key=abs)
        checks['settling_time_s'] = report['settling_time_s'] <= TARGETS['settling_time_s']
        checks['overshoot_percent'] = (report['overshoot_percent']
                                       <= TARGETS['overshoot_percent'])
        checks['steady_state_error_deg'] = (abs(report['steady_state_error_deg'])
                                            <= TARGETS['steady_state_error_deg'])
    elif reference.kind == 'sine':
        for key in ('lag_compensated_rms_error_deg', 'lag_s'):
            checks[key] = report[key] <= TARGETS[key]
    else:
        checks['rms_tracking_error_deg'] = (report['rms_tracking_error_deg']
                                            <= TARGETS['rms_tracking_error_deg'])
    report['targets'] = {k: TARGETS[k] for k in checks}
    report['targets_met'] = checks
    report['all_targets_met'] = all(checks.values())
    return report

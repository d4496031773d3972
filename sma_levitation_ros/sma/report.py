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
from ..control.metrics import rms_error, step_metrics
from ..control.setpoints import Reference
from ..tables import read_table, write_table

__all__ = ['CSV_COLUMNS', 'TARGETS', 'score_run', 'write_csv', 'read_csv']

#: timeseries.csv columns: those the closed loop records
CSV_COLUMNS = COLUMNS

#: regulation targets of issue #2 (the paper: settling under 4 s)
TARGETS = {'settling_time_s': 4.0, 'overshoot_percent': 5.0, 'steady_state_error_deg': 0.2,
           'temperature_above_af_degC': 10.0}


def write_csv(data: Mapping[str, np.ndarray], path: Path) -> None:
    """Write the run as CSV with a header row (undefined values as ``nan``)."""
    write_table(path, data, CSV_COLUMNS)


def read_csv(path: Path) -> dict[str, np.ndarray]:
    """Read a timeseries.csv back into ``{column: array}``."""
    return read_table(path)


def score_run(data: Mapping[str, np.ndarray], reference: Reference,
              wire: WireParams) -> dict[str, Any]:
    """
    Metrics of one run.

    Constant-target segments of the reference are scored as steps (2 % settling time
    from the segment start, overshoot in percent of the step, steady-state error over
    the segment's last second); the top-level figures are the worst segment. Ramps and
    sines are scored by RMS tracking error, over the whole run and after the first 2 s
    (the arm starts at rest at 0 deg).
    """
    t = np.asarray(data['t'])
    theta = np.asarray(data['theta'])
    duration = float(t[-1])
    segments = []
    y0 = float(theta[0])
    steps = reference.segments(duration) if reference.kind in ('step', 'steps') else []
    for start, end, target in steps:
        if end - start < 2.0 or abs(target - y0) < 1e-9:
            y0 = target
            continue
        m = step_metrics(t, theta, target, y0, t_step=start, t_end=end,
                         tail=min(1.0, 0.25 * (end - start)))
        segments.append({'t_start': start, 't_end': end, 'from_deg': math.degrees(y0),
                         'target_deg': math.degrees(target),
                         'settling_time_s': m['settling_time'],
                         'overshoot_percent': m['overshoot'],
                         'steady_state_error_deg': math.degrees(m['steady_state_error']),
                         'rise_time_s': m['rise_time']})
        y0 = target
    sigma = np.asarray(data['sigma'])
    af_shifted = wire.austenite_finish + sigma / wire.stress_influence_austenite
    ref = np.asarray(data['theta_ref'])
    ok = np.isfinite(theta) & np.isfinite(ref)     # a real-time bag may start before the
    tr, yr, rr = t[ok], theta[ok], ref[ok]          # first set-point arrives
    report: dict[str, Any] = {
        'rms_tracking_error_deg': math.degrees(rms_error(tr, yr, rr)),
        'rms_tracking_error_after_2s_deg': (
            math.degrees(rms_error(tr, yr, rr, t_from=2.0)) if duration > 2.0 else None),
        'samples_without_reference': int(np.count_nonzero(~ok)),
        'peak_temperature_degC': float(np.max(data['T'])),
        'peak_temperature_above_af_degC': float(np.max(np.asarray(data['T']) - af_shifted)),
        'peak_voltage_V': float(np.max(data['V'])),
        'rms_stress_estimation_error_MPa': float(
            np.sqrt(np.mean((sigma - np.asarray(data['sigma_hat'])) ** 2)) / 1e6),
        'segments': segments,
    }
    if segments:
        report['settling_time_s'] = max(s['settling_time_s'] for s in segments)
        report['overshoot_percent'] = max(s['overshoot_percent'] for s in segments)
        report['steady_state_error_deg'] = max(
            (s['steady_state_error_deg'] for s in segments), key=abs)
    checks = {'temperature_above_af_degC': report['peak_temperature_above_af_degC']
              <= TARGETS['temperature_above_af_degC']}
    if segments:
        checks['settling_time_s'] = report['settling_time_s'] <= TARGETS['settling_time_s']
        checks['overshoot_percent'] = (report['overshoot_percent']
                                       <= TARGETS['overshoot_percent'])
        checks['steady_state_error_deg'] = (abs(report['steady_state_error_deg'])
                                            <= TARGETS['steady_state_error_deg'])
    report['targets'] = TARGETS
    report['targets_met'] = checks
    report['all_targets_met'] = all(checks.values())
    return report

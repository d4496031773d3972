# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Tests of the response metrics against analytic step responses."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from sma_levitation_ros.control.metrics import (
    json_safe, lag_compensated_rms_error, MetricsError, rms, rms_error, step_metrics,
)

DT = 1e-3
TAU = 0.5


def first_order(t, tau=TAU):
    return 1.0 - np.exp(-t / tau)


def second_order(t, zeta, wn):
    wd = wn * math.sqrt(1.0 - zeta ** 2)
    phi = math.acos(zeta)
    return 1.0 - np.exp(-zeta * wn * t) / math.sqrt(1.0 - zeta ** 2) * np.sin(wd * t + phi)


def test_first_order_response():
    t = np.arange(0.0, 10 * TAU + DT / 2, DT)
    m = step_metrics(t, first_order(t), 1.0, 0.0, band=0.02, tail=1.0)
    assert set(m) == {'settling_time', 'overshoot', 'steady_state_error', 'rise_time'}
    assert m['settling_time'] == pytest.approx(TAU * math.log(50), abs=DT)
    assert m['rise_time'] == pytest.approx(TAU * math.log(9), abs=DT)
    assert m['overshoot'] == 0.0
    # Mean of -exp(-t/tau) over [4 tau, 5 tau] ... here [t_end - 1 s, t_end] = [4, 5] s.
    expected = -TAU * (math.exp(-4.0 / TAU) - math.exp(-5.0 / TAU)) / 1.0
    assert m['steady_state_error'] == pytest.approx(expected, rel=1e-2)


def test_band_and_scaling():
    t = np.arange(0.0, 5.0, DT)
    y = 3.0 + 2.0 * first_order(t)  # from 3 to 5: same times as the unit response
    m = step_metrics(t, y, 5.0, 3.0, band=0.05)
    assert m['settling_time'] == pytest.approx(TAU * math.log(20), abs=DT)
    assert m['rise_time'] == pytest.approx(TAU * math.log(9), abs=DT)


def test_downward_step_and_t_step_offset():
    t = np.arange(0.0, 6.0, DT)
    t_step = 1.0
    y = np.where(t < t_step, 2.0, 2.0 - 2.0 * first_order(np.clip(t - t_step, 0, None)))
    m = step_metrics(t, y, 0.0, 2.0, t_step=t_step)
    assert m['settling_time'] == pytest.approx(TAU * math.log(50), abs=DT)
    assert m['rise_time'] == pytest.approx(TAU * math.log(9), abs=DT)
    assert m['overshoot'] == 0.0


@pytest.mark.parametrize('zeta, wn', [(0.3, 2.0), (0.6, 5.0)])
def test_underdamped_second_order(zeta, wn):
    t = np.arange(0.0, 30.0, DT)
    y = second_order(t, zeta, wn)
    m = step_metrics(t, y, 1.0, 0.0, tail=2.0)
    expected = 100.0 * math.exp(-math.pi * zeta / math.sqrt(1.0 - zeta ** 2))
    assert m['overshoot'] == pytest.approx(expected, rel=1e-4)
    # Settles: after the first peak, before the 2 % envelope bound.
    t_peak = math.pi / (wn * math.sqrt(1.0 - zeta ** 2))
    envelope = -math.log(0.02 * math.sqrt(1.0 - zeta ** 2)) / (zeta * wn)
    assert t_peak < m['settling_time'] <= envelope + DT
    # And is actually within the band from then on.
    after = t >= m['settling_time'] + DT
    assert np.all(np.abs(y[after] - 1.0) <= 0.02 + 1e-9)
    assert abs(m['steady_state_error']) < 1e-6
    assert 0.0 < m['rise_time'] < t_peak


def test_overshoot_on_downward_step_is_positive():
    t = np.arange(0.0, 30.0, DT)
    y = 1.0 - second_order(t, 0.3, 2.0)  # from 1 down to 0, undershooting below 0
    m = step_metrics(t, y, 0.0, 1.0)
    assert m['overshoot'] == pytest.approx(100 * math.exp(-math.pi * 0.3 / math.sqrt(0.91)),
                                           rel=1e-4)


def test_never_settles():
    t = np.arange(0.0, 10.0, DT)
    short = 0.5 * (1.0 - np.exp(-t))  # reaches only half of the step
    m = step_metrics(t, short, 1.0, 0.0)
    assert m['settling_time'] == math.inf
    assert m['rise_time'] == math.inf
    assert m['steady_state_error'] == pytest.approx(-0.5, abs=1e-3)
    ringing = 1.0 + 0.1 * np.sin(5.0 * t)  # undamped oscillation about the target
    assert step_metrics(t, ringing, 1.0, 0.0)['settling_time'] == math.inf


def test_always_within_band():
    t = np.linspace(0.0, 2.0, 201)
    m = step_metrics(t, np.full_like(t, 1.001), 1.0, 0.0)
    assert m['settling_time'] == 0.0
    assert m['overshoot'] == pytest.approx(0.1)
    assert m['steady_state_error'] == pytest.approx(0.001)


def test_t_end_limits_window():
    t = np.arange(0.0, 10.0, DT)
    y = first_order(t)
    # Window ends before the response settles.
    assert step_metrics(t, y, 1.0, 0.0, t_end=1.0)['settling_time'] == math.inf


@pytest.mark.parametrize('args, kwargs, needle', [
    (([0, 1, 2], [0, 1], 1.0, 0.0), {}, 'length'),
    (([0.0], [0.0], 1.0, 0.0), {}, 'at least 2'),
    (([0, 1, 2], [0, 1, 1], 1.0, 1.0), {}, 'target == y0'),
    (([0, 1, 2], [0, 1, 1], 1.0, 0.0), {'t_step': 5.0}, 'window'),
    (([0, 1, 2], [0, np.nan, 1], 1.0, 0.0), {}, 'non-finite'),
    (([0, 2, 1], [0, 1, 1], 1.0, 0.0), {}, 'non-decreasing'),
    (([0, 1, 2], [0, 1, 1], 1.0, 0.0), {'band': 0.0}, 'band'),
    (([0, 1, 2], [0, 1, 1], 1.0, 0.0), {'tail': -1.0}, 'tail'),
])
def test_step_metrics_validation(args, kwargs, needle):
    with pytest.raises(ValueError, match=needle):
        step_metrics(*args, **kwargs)


def test_rms():
    assert rms([3.0, 4.0]) == pytest.approx(math.sqrt(12.5))
    t = np.arange(0.0, 2 * math.pi, 2 * math.pi / 1000)
    assert rms(2.0 * np.sin(t)) == pytest.approx(2.0 / math.sqrt(2.0), rel=1e-9)
    with pytest.raises(MetricsError):
        rms([])


def test_rms_error():
    t = np.arange(0.0, 4.0, 0.5)
    y = np.where(t < 2.0, 10.0, 1.0 + np.array([1, -1] * 4, dtype=float))
    assert rms_error(t, y, 1.0, t_from=2.0) == pytest.approx(1.0)
    assert rms_error(t, y, np.ones_like(t), t_from=2.0) == pytest.approx(1.0)
    assert rms_error(t, y, y) == 0.0
    with pytest.raises(ValueError, match='no sample'):
        rms_error(t, y, 1.0, t_from=10.0)
    with pytest.raises(ValueError, match='length'):
        rms_error(t, y, [1.0, 2.0])


@pytest.mark.parametrize('lag, gain', [(0.137, 1.0), (0.0, 1.0), (0.0424, 0.8)])
def test_lag_compensated_error_of_a_delayed_attenuated_sine(lag, gain):
    omega = 2.0
    t = np.arange(0.0, 20.0, DT)
    ref = np.sin(omega * t)
    y = gain * np.sin(omega * (t - lag))
    err, found = lag_compensated_rms_error(t, y, ref, t_from=2.0, max_lag=0.6)
    assert found == pytest.approx(lag, abs=DT)
    # what is left is the amplitude error (1 - gain) sin: RMS (1 - gain) / sqrt(2)
    assert err == pytest.approx((1.0 - gain) / math.sqrt(2.0), abs=2e-3)
    assert err <= rms_error(t, y, ref, t_from=2.0)


def test_lag_compensated_error_searches_only_up_to_max_lag():
    t = np.arange(0.0, 1.0 + 4.0 * math.pi, DT)      # two periods from t_from = 1 s
    ref = np.sin(t)
    y = np.sin(t - 0.5)
    err, found = lag_compensated_rms_error(t, y, ref, t_from=1.0, max_lag=0.2)
    assert found == pytest.approx(0.2)
    # sin(t - 0.5) - sin(t - 0.2) = -2 sin(0.15) cos(t - 0.35): RMS sqrt(2) sin(0.15)
    assert err == pytest.approx(math.sqrt(2.0) * math.sin(0.15), rel=2e-3)


@pytest.mark.parametrize('kwargs, needle', [
    ({'max_lag': 0.0}, 'max_lag'), ({'max_lag': 1.0, 'resolution': -1.0}, 'resolution'),
    ({'max_lag': 1.0, 't_from': 99.0}, 'no sample'),
])
def test_lag_compensated_error_validation(kwargs, needle):
    t = np.arange(0.0, 2.0, DT)
    with pytest.raises(MetricsError, match=needle):
        lag_compensated_rms_error(t, np.sin(t), np.sin(t), **kwargs)
    with pytest.raises(MetricsError, match='increasing'):
        lag_compensated_rms_error(t[::-1], t, t, max_lag=1.0)


def test_json_safe():
    report = {
        'settling_time': math.inf, 'overshoot': np.float64(3.5), 'n': np.int64(4),
        'ok': np.bool_(True), 'bad': [math.nan, 1.0, (-math.inf, 'x')],
        'arr': np.array([1.0, np.inf]), 'nested': {'x': {'y': np.float32('nan')}},
    }
    safe = json_safe(report)
    text = json.dumps(safe, allow_nan=False)
    back = json.loads(text)
    assert back == {
        'settling_time': None, 'overshoot': 3.5, 'n': 4, 'ok': True,
        'bad': [None, 1.0, [None, 'x']], 'arr': [1.0, None], 'nested': {'x': {'y': None}},
    }
    assert report['settling_time'] == math.inf  # input not modified

# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The run score (report.json): every reference kind has a tracking criterion that can fail."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from sma_levitation_ros.control.setpoints import parse_reference
from sma_levitation_ros.params import replace_flat
from sma_levitation_ros.sma.closed_loop import simulate
from sma_levitation_ros.sma.config import SmaConfig
from sma_levitation_ros.sma.params import WireParams
from sma_levitation_ros.sma.report import score_run, TARGETS

DT = 1e-3
WIRE = WireParams()


def run_of(spec: str, duration: float, theta_of) -> dict[str, np.ndarray]:
    """Return a run's columns: the angle ``theta_of(t, theta_ref)`` (rad), a cool wire."""
    ref = parse_reference(spec)
    t = np.arange(0.0, duration + DT / 2, DT)
    theta_ref = np.array([ref.sample(x)[0] for x in t])
    n = t.size
    return {'t': t, 'theta': theta_of(t, theta_ref), 'theta_ref': theta_ref,
            'T': np.full(n, 60.0), 'sigma': np.full(n, 170e6),
            'sigma_hat': np.full(n, 170e6), 'V': np.full(n, 5.0)}


def first_order_steps(tau: float):
    """Return an arm that follows every change of target as a first-order lag of tau s."""
    def theta(t, ref):
        out = np.empty_like(ref)
        y = 0.0
        for k, r in enumerate(ref):
            out[k] = y
            y += (r - y) * (1.0 - math.exp(-DT / tau))
        return out
    return theta


def score(spec: str, duration: float, theta_of) -> dict:
    return score_run(run_of(spec, duration, theta_of), parse_reference(spec), WIRE)


def test_steps_are_scored_in_every_segment_however_short():
    # a 0.3 s lag settles in 0.3 ln 50 = 1.17 s: inside 5 s segments, not inside 1 s ones
    slow = first_order_steps(0.3)
    ok = score('steps:0,45@5', 20.0, slow)
    assert ok['all_targets_met'] and len(ok['segments']) == 3     # 0 -> 45 -> 0 -> 45
    assert ok['settling_time_s'] == pytest.approx(0.3 * math.log(50.0), abs=2 * DT)
    short = score('steps:0,45@1', 6.0, slow)
    assert len(short['segments']) == 5
    assert short['settling_time_s'] == math.inf
    assert not short['targets_met']['settling_time_s'] and not short['all_targets_met']
    # consecutive equal targets are one step
    assert len(score('steps:30,30@1', 6.0, slow)['segments']) == 1


@pytest.mark.parametrize('offset_deg, met', [(0.5, True), (2.0, False)])
def test_a_ramp_is_scored_by_its_rms_tracking_error(offset_deg, met):
    r = score('ramp:0,50@10', 10.0, lambda t, ref: ref + math.radians(offset_deg))
    assert r['rms_tracking_error_deg'] == pytest.approx(offset_deg, rel=1e-9)
    assert r['targets_met'] == {'temperature_above_af_degC': True,
                                'rms_tracking_error_deg': met}
    assert r['all_targets_met'] is met


def test_a_step_that_never_changes_the_target_is_scored_as_tracking():
    r = score('step:0', 3.0, lambda t, ref: ref + math.radians(3.0) * (t > 0.5))
    assert r['segments'] == [] and not r['targets_met']['rms_tracking_error_deg']


@pytest.mark.parametrize('lag, gain, met', [
    (0.1, 1.0, True),        # a pure lag is allowed up to TARGETS['lag_s']
    (0.5, 1.0, False),       # too late
    (0.1, 0.8, False),       # 3 deg of the 15 deg amplitude missing: 2.1 deg RMS
])
def test_a_sine_is_scored_by_its_lag_and_lag_compensated_error(lag, gain, met):
    omega = 2.0

    def theta(t, ref):
        return math.radians(30.0) + gain * math.radians(15.0) * np.sin(omega * (t - lag))
    r = score('sine:30,15,2', 2.0 + 6.0 * math.pi, theta)     # whole periods after 2 s
    assert r['lag_s'] == pytest.approx(lag, abs=1.5 * DT)
    assert r['lag_compensated_rms_error_deg'] == pytest.approx(
        (1.0 - gain) * 15.0 / math.sqrt(2.0), abs=0.01)
    assert r['rms_tracking_error_deg'] > 1.0          # uncompensated, every case misses
    assert r['all_targets_met'] is met
    assert set(r['targets_met']) == {'temperature_above_af_degC',
                                     'lag_compensated_rms_error_deg', 'lag_s'}


def test_the_closed_loop_tracks_the_slow_sine_and_misses_the_fast_one():
    """Cooling limits speed (the paper's Figs. 11-12): the score says so."""
    cfg = SmaConfig()
    met = {}
    for omega in (0.6, 2.0):
        spec = f'sine:30,15,{omega:g}'
        r = score_run(simulate(cfg, parse_reference(spec), 'smc', 20.0),
                      parse_reference(spec), cfg.sim.wire)
        met[omega] = r['all_targets_met']
        print(spec, {k: r[k] for k in ('rms_tracking_error_deg', 'lag_s',
                                       'lag_compensated_rms_error_deg')})
        if omega == 2.0:
            assert r['lag_compensated_rms_error_deg'] > TARGETS['lag_compensated_rms_error_deg']
    assert met == {0.6: True, 2.0: False}


def test_the_wire_temperature_is_a_target_of_every_run():
    hot = run_of('ramp:0,50@10', 10.0, lambda t, ref: ref)
    af = WIRE.austenite_finish + 170e6 / WIRE.stress_influence_austenite
    hot['T'][5000] = af + TARGETS['temperature_above_af_degC'] + 0.5
    r = score_run(hot, parse_reference('ramp:0,50@10'), WIRE)
    assert r['peak_temperature_above_af_degC'] == pytest.approx(10.5)
    assert r['targets_met'] == {'temperature_above_af_degC': False,
                                'rms_tracking_error_deg': True}


def test_peak_voltage_ignores_an_unknown_last_applied_voltage():
    data = run_of('step:40', 2.0, first_order_steps(0.3))
    data['V'][-1] = math.nan            # the ros engine: nothing applied after the last one
    data['V'][10] = 12.5
    assert score_run(data, parse_reference('step:40'), WIRE)['peak_voltage_V'] == 12.5


def test_the_table_records_the_applied_voltage_and_the_command():
    """Above the cut-off temperature the amplifier applies 0 V whatever is commanded."""
    cfg = SmaConfig()
    cfg = dataclasses.replace(cfg, sim=replace_flat(cfg.sim, {'sensor.max_temperature': 90.0}))
    data = simulate(cfg, parse_reference('step:60'), 'smc', 4.0)
    hot = data['T'] > 90.0
    assert np.count_nonzero(hot) > 10                   # the 60 deg step runs hotter
    assert np.all(data['V'][hot] == 0.0)                # cut off
    assert data['V_cmd'][hot].max() > 5.0               # while the PID asks for more
    ok = data['T'] < 85.0                               # below the hysteresis: as commanded
    np.testing.assert_array_equal(data['V'][ok], data['V_cmd'][ok])


def test_the_wire_margin_to_the_shifted_af_the_readme_gives():
    """Figs. 5-6: sliding mode >= 4 degC below A_f(sigma); the position PID 7 above at 60."""
    cfg = SmaConfig()
    ref = parse_reference('step:60')
    smc = score_run(simulate(cfg, ref, 'smc', 10.0), ref, cfg.sim.wire)
    pid = score_run(simulate(cfg, ref, 'pid', 10.0), ref, cfg.sim.wire)
    assert smc['peak_temperature_above_af_degC'] <= -4.0 and smc['all_targets_met']
    assert pid['peak_temperature_above_af_degC'] == pytest.approx(7.0, abs=0.5)
    assert not pid['targets_met']['overshoot_percent']

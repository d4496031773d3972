# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
The SMA loop on plants that are not its model (core engine, deterministic).

The uncertainty set U perturbs only the simulator's copy (and the sliding-mode law's arm
copy); the estimator and the controllers keep the shipped parameters.
"""

from __future__ import annotations

from dataclasses import replace
import math

import numpy as np
import pytest
from sma_levitation_ros.cli import main
from sma_levitation_ros.control.setpoints import parse_reference
from sma_levitation_ros.params import replace_flat
from sma_levitation_ros.sma import kernels
from sma_levitation_ros.sma.closed_loop import simulate
from sma_levitation_ros.sma.config import SmaConfig
from sma_levitation_ros.sma.ekf import SmaEkf
from sma_levitation_ros.sma.governor import HeatingGovernor, HeatingLimits, voltage_limit
from sma_levitation_ros.sma.model import SmaModel
from sma_levitation_ros.sma.params import (EkfParams, HeatingGovernorParams, SensorParams,
                                           SlidingModeParams, SmaModelParams)
from sma_levitation_ros.sma.plant import SmaArmPlant
from sma_levitation_ros.sma.robustness import (apply, corner_cases, random_cases,
                                               run_cases, summarize, UNCERTAINTY_SET)
from sma_levitation_ros.sma.sliding_mode import SlidingModeController

PARAMS = SmaModelParams()
DT = 1e-3


# ------------------------------------------------------------------ the targets of U

def test_every_corner_of_the_uncertainty_set_meets_the_step_targets():
    rows = run_cases(SmaConfig(), corner_cases((40.0,)), jobs=2)
    assert len(rows) == 1 + 2 * len(UNCERTAINTY_SET)
    for r in rows:
        print(f"{r['label']:36s} settle {r['settling_time_s']:5.2f} s  overshoot "
              f"{r['overshoot_percent']:5.2f} %  ess {r['steady_state_error_deg']:+.3f} deg  "
              f"T_max {r['peak_temperature_degC']:5.1f} C")
    failed = [r['label'] for r in rows if not r['passed']]
    assert not failed, failed
    for r in rows:     # what passed means, restated: settle 4 s, 5 %, 0.2 deg, no cut-off
        assert r['settling_time_s'] <= 4.0 and r['overshoot_percent'] <= 5.0
        assert abs(r['steady_state_error_deg']) <= 0.2
        assert r['cutoffs'] == 0 and not r['ran_away']
        assert r['peak_temperature_above_af_degC'] <= 10.0


def test_draws_of_all_of_the_uncertainty_set_at_once():
    """A small fixed draw set: none runs away or cuts off; most meet every target."""
    rows = run_cases(SmaConfig(), random_cases(12, seed=5), jobs=2)
    s = summarize(rows)
    print(f"pass rate {s['draw_pass_rate']:.3f}; worst: {s['worst'][:2]}")
    assert s['draws'] == 12
    assert s['draws_ran_away'] == 0 and s['draws_cut_off'] == 0
    assert all(r['peak_temperature_above_af_degC'] <= 10.0 for r in rows)
    assert s['draw_pass_rate'] >= 10 / 12


GOVERNOR_OFF = {'governor.hold_margin': 0.0, 'governor.kinetics_std': 0.0,
                'governor.calibrated_std': 0.0, 'governor.margin_std': 0.0,
                'governor.rate': 1e4}
BIASES_OFF = {'ekf.q_loss': 0.0, 'ekf.initial_std_loss': 0.0, 'ekf.q_ambient': 0.0,
              'ekf.onset_std': 0.0, 'ekf.max_temperature_step': 0.0}


def _corners_failed(ekf_changes, smc_changes, labels):
    cfg = SmaConfig()
    cfg = replace(cfg, ekf=replace_flat(cfg.ekf, ekf_changes),
                  sliding_mode=replace_flat(cfg.sliding_mode, smc_changes))
    rows = run_cases(cfg, [c for c in corner_cases((40.0,)) if c.label in labels], jobs=2)
    assert len(rows) == len(labels)
    return {r['label']: r for r in rows if not r['passed']}


def test_without_the_governor_a_warm_room_runs_away():
    failed = _corners_failed(GOVERNOR_OFF, {}, ('ambient_degC=35',))
    assert failed['ambient_degC=35']['ran_away']


def test_the_loop_without_its_robust_parts_fails_the_heat_balance_corners():
    """Bias states, onset, T-step bound, governor and over-travel off: the 0.4.0 loop."""
    labels = ('h0_scale=0.7', 'h0_scale=1.3', 'ambient_degC=10', 'ambient_degC=35')
    failed = _corners_failed({**GOVERNOR_OFF, **BIASES_OFF}, {'smc.over_travel': 0.0}, labels)
    assert set(failed) == set(labels)
    assert all(r['overshoot_percent'] > 100.0 for r in failed.values())


# ------------------------------------------------------------------ the estimator

@pytest.mark.parametrize('values', [{'ambient_degC': 35.0}, {'ambient_degC': 10.0},
                                    {'h0_scale': 0.7}, {'h0_scale': 1.3},
                                    {'transformation_shift_degC': 5.0}],
                         ids=lambda v: next(iter(v.items())).__repr__())
def test_ekf_tracks_a_plant_that_is_not_its_model(values):
    cfg = apply(SmaConfig(), values)
    d = simulate(cfg, parse_reference('step:40'), 'smc', 8.0, consistency=True)
    late = d['t'] > 4.0
    e_theta = math.degrees(float(np.abs(d['theta_hat'] - d['theta'])[late].max()))
    e_sigma = float(np.abs(d['sigma_hat'] - d['sigma'])[late].max())
    e_temp = float(np.abs(d['T_hat'] - d['T'])[late].max())
    print(f'{values}: theta {e_theta:.3f} deg, sigma {e_sigma / 1e6:.2f} MPa, T {e_temp:.2f} C,'
          f' mean NIS {d["nis"].mean():.2f}')
    assert e_theta < 0.15                      # 1.5 noise std
    assert e_sigma < 3e6                       # 2 % of the holding stress
    # T is seen through the kinetics: a shifted band shifts the inferred T by the shift
    shift = abs(values.get('transformation_shift_degC', 0.0))
    assert e_temp < shift + 4.0
    assert 0.8 < d['nis'].mean() < 1.25        # the innovations are as the filter expects


def test_heating_curve_temperature_inverts_the_kinetics():
    """On the first heating curve and on a minor one (xi_M 0.9, capped at 0.8)."""
    for xi_m, cap, fractions in ((1.0, 1.0, (0.99, 0.6, 0.05)), (0.9, 0.8, (0.79, 0.5, 0.1))):
        for xi in fractions:
            ekf = SmaEkf(PARAMS, EkfParams())
            m = ekf.mem.array
            m[kernels.M_HEATING], m[kernels.M_XI_M], m[kernels.M_CAP] = 1.0, xi_m, cap
            ekf.x[4] = xi
            temp = ekf.heating_curve_temperature()
            assert temp > PARAMS.wire.austenite_start
            got = kernels.xi_branch(ekf.model.c, m, float(ekf.x[2]), temp)[0]
            assert got == pytest.approx(xi, abs=1e-9)


def test_ekf_learns_the_heat_balance_of_a_warmer_room_in_a_hold():
    """Below the band, at a held voltage, the loss bias makes T-hat the true T."""
    warm = replace(PARAMS, wire=replace(PARAMS.wire, ambient_temperature=28.0))
    plant = SmaArmPlant(warm, SensorParams(seed=4))
    ekf = SmaEkf(PARAMS, EkfParams())
    volts = 2.0                                # about 45 degC: below the A band
    for k in range(int(60.0 / DT)):
        y = plant.measure()
        if k:
            ekf.predict(volts, DT)
        ekf.update(y)
        plant.step(volts, DT)
    # the temperature is seen only through the heat balance here: compare the loss
    c = ekf.model.c
    temp, beta, delta = ekf.x[3], ekf.x[5], ekf.x[6]
    model_loss = (1 + beta) * (c[kernels.C_H0] + c[kernels.C_H2] * temp ** 2) * (
        temp - c[kernels.C_T_AMB] - delta)
    true_t = plant.x[3]
    true_loss = (c[kernels.C_H0] + c[kernels.C_H2] * true_t ** 2) * (true_t - 28.0)
    print(f'T {true_t:.2f} C, T-hat {temp:.2f} C, beta {beta:+.3f}, delta {delta:+.2f} C')
    assert abs(model_loss - true_loss) < 0.02 * true_loss     # the power balance closes
    assert abs(temp - 20.0 - (true_t - 20.0)) < abs(true_t - 20.0)


def test_ekf_in_a_colder_room_places_t_hat_on_the_curve_at_the_first_transformation():
    """
    A wire 10 degC colder than the model reaches the band later than T-hat does.

    Before the first transformation the filter predicts none, so xi-hat and beta-hat stay
    put while the wire does not move; when it moves, T-hat comes down onto the curve.
    """
    cold = replace(PARAMS, wire=replace(PARAMS.wire, ambient_temperature=10.0))
    plant = SmaArmPlant(cold, SensorParams(seed=3))
    ekf = SmaEkf(PARAMS, EkfParams())
    volts, onset, worst = 11.0, None, 0.0          # about 50 degC/s through the band
    for k in range(int(3.0 / DT)):
        y = plant.measure()
        if k:
            ekf.predict(volts, DT)
        ekf.update(y)
        if onset is None and ekf.health.onset_corrections:
            onset = (plant.x[3], float(ekf.x[3]), plant.xi)
        if onset is None:                           # T-hat runs about 10 degC ahead
            worst = max(worst, abs(float(ekf.x[5])), 1.0 - ekf.xi)
        plant.step(volts, DT)
        if plant.xi < 0.9:
            break
    assert onset is not None, 'the first transformation was not seen'
    true_t, t_hat, xi = onset
    print(f'onset at T {true_t:.2f} C, T-hat {t_hat:.2f} C, xi {xi:.4f}; '
          f'largest |beta|, 1 - xi-hat before it: {worst:.3f}')
    assert xi > 0.98                                # seen at the start of the motion
    assert abs(t_hat - true_t) < 2.0                # not the 10 degC it ran ahead
    assert worst < 0.1                              # main: beta-hat 0.8, xi-hat 0.98
    assert ekf.health.onset_corrections == 1
    assert abs(float(ekf.x[3]) - plant.x[3]) < 3.0  # and it keeps T-hat there


def test_a_colder_room_at_a_small_step_meets_the_targets():
    """Ambient 10 degC (model 20) at 20 deg: T-hat ahead of the wire must not heat past it."""
    rows = run_cases(SmaConfig(), [c for c in corner_cases((20.0,))
                                   if c.label == 'ambient_degC=10'], jobs=1)
    r, = rows
    print(f"settle {r['settling_time_s']:.2f} s, overshoot {r['overshoot_percent']:.2f} %")
    assert r['passed']
    assert r['overshoot_percent'] <= 5.0 and r['settling_time_s'] <= 4.0


# ------------------------------------------------------------------ the governor

def _ekf_at(temp: float, xi: float = 1.0) -> SmaEkf:
    ekf = SmaEkf(PARAMS, EkfParams())
    ekf.x[3] = temp
    ekf.x[4] = xi
    return ekf


def test_governor_limits_heat_at_their_rates_in_the_estimators_heat_balance():
    gp = HeatingGovernorParams()
    gov = HeatingGovernor(gp, 20.0)
    model = SmaModel(PARAMS)
    start = PARAMS.wire.austenite_start + SmaEkf(PARAMS, EkfParams()).x[2] / \
        PARAMS.wire.stress_influence_austenite
    cold = gov.limits(_ekf_at(25.0))
    assert cold.approach == 20.0                           # far below: nothing limits
    near = _ekf_at(start - 5.0)
    lim = gov.limits(near)
    assert lim.approach < 20.0
    x = near.x

    def dtemp(volts: float) -> float:
        return model.derivatives_xi(*x[:5], volts, near.mem, x[5], x[6])[3]
    assert dtemp(lim.approach) == pytest.approx(gp.rate, rel=1e-9)
    want = (start - gp.hold_margin - x[3]) / gp.hold_time
    assert dtemp(lim.hold) == pytest.approx(want, rel=1e-9)
    above = gov.limits(_ekf_at(start + 2.0))
    assert above.hold == 0.0                                # past the margin: cool
    assert voltage_limit(HeatingLimits(5.0, 3.0), True) == 3.0
    assert voltage_limit(HeatingLimits(5.0, 3.0), False) == 5.0


def test_sliding_mode_over_travel_stops_heating_far_above_the_set_point():
    p = SlidingModeParams()
    law = SlidingModeController(PARAMS.arm, PARAMS.transmission, p)
    th_d = math.radians(40.0)
    assert law.stress_setpoint(th_d + 1.01 * p.over_travel, 0.0, th_d, 0.0, 0.0) == 0.0
    assert law.saturated
    inside = law.stress_setpoint(th_d + 0.99 * p.over_travel, 0.0, th_d, 0.0, 0.0)
    off = SlidingModeController(PARAMS.arm, PARAMS.transmission,
                                SlidingModeParams(over_travel=0.0))
    assert inside == off.stress_setpoint(th_d + 0.99 * p.over_travel, 0.0, th_d, 0.0, 0.0)


# ------------------------------------------------------------------ simulator non-idealities

def test_encoder_quantises_the_measured_angle():
    plant = SmaArmPlant(PARAMS, SensorParams(encoder_counts_per_turn=4096, seed=2))
    lsb = 2.0 * math.pi / 4096
    for _ in range(200):
        plant.step(6.0, DT)
        y = plant.measure()
        assert y / lsb == pytest.approx(round(y / lsb), abs=1e-9)
        assert abs(y - plant.x[0]) < lsb + 6 * SensorParams().angle_noise_std


def test_amplifier_applies_commands_late_and_in_dac_steps():
    plant = SmaArmPlant(PARAMS, SensorParams(transport_delay=2, dac_resolution=0.1))
    applied = []
    commands = [1.23, 4.56, 7.89, 2.0, 3.14]
    for v in commands:
        plant.step(v, DT)
        applied.append(plant.voltage)
    assert applied[:2] == [0.0, 0.0]
    assert applied[2:] == pytest.approx([1.2, 4.6, 7.9])


# ------------------------------------------------------------------ the command

def test_robustness_command_writes_its_outputs(tmp_path):
    out = tmp_path / 'mc'
    assert main(['robustness', '--samples', '2', '--no-corners', '--duration', '4',
                 '--jobs', '1', '--out', str(out)]) == 0
    for name in ('cases.csv', 'summary.json', 'scatter.png', 'pass_rate.png'):
        assert (out / name).stat().st_size > 0, name
    lines = (out / 'cases.csv').read_text().splitlines()
    assert len(lines) == 3 and 'passed' in lines[0]


@pytest.mark.parametrize('argv', [['--samples', '-1'], ['--controller', 'lqr'],
                                  ['--duration', 'x']])
def test_robustness_command_refuses_bad_options(tmp_path, capsys, argv):
    assert main(['robustness', *argv, '--out', str(tmp_path / 'x')]) == 2
    assert not (tmp_path / 'x').exists()
    assert len(capsys.readouterr().err.strip().splitlines()) <= 2

# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Tests of the SMA arm EKF on simulated data: consistency, recovery, input safety.

The truth is the simulated plant with the shipped parameters and angle noise on
(fixed seed); the filter sees only the applied voltage and the noisy angle. The filter
state is [theta, omega, sigma, T, xi]; the true xi is the plant's fraction on its branch.
"""

from __future__ import annotations

import math
import random

import numpy as np

import pytest

from scipy.stats import chi2

from sma_levitation_ros.sma.ekf import SmaEkf
from sma_levitation_ros.sma.params import EkfParams, SensorParams, SmaModelParams
from sma_levitation_ros.sma.plant import SmaArmPlant

DT = 1e-3
PARAMS = SmaModelParams()
N_STATES = 5                      # theta, omega, sigma, T, xi


def profile(t: float) -> float:
    """Open-loop voltage: into the A band (arm lifts), hold, then cool back through M."""
    if t < 1.2:
        return 10.0
    if t < 2.5:
        return 7.0
    return 5.0


def truth(plant: SmaArmPlant) -> np.ndarray:
    """Return the true value of the filter state [theta, omega, sigma, T, xi]."""
    return np.array([*plant.x, plant.state.xi])


def run_beside(duration: float, seed: int = 7, voltage=profile):
    """Plant and filter side by side; returns per-sample records (arrays)."""
    plant = SmaArmPlant(PARAMS, SensorParams(seed=seed))
    ekf = SmaEkf(PARAMS, EkfParams())
    rec = {k: [] for k in ('t', 'err', 'std', 'nees', 'nis', 'xi', 'theta')}
    volts = 0.0
    for k in range(int(round(duration / DT)) + 1):
        t = k * DT
        y = plant.measure()
        if k:
            ekf.predict(volts, DT)
        ekf.update(y)
        err = ekf.x[:N_STATES] - truth(plant)
        rec['t'].append(t)
        rec['err'].append(err)
        rec['std'].append(np.sqrt(np.diag(ekf.P)[:N_STATES]))
        rec['nees'].append(float(err @ np.linalg.solve(ekf.P[:N_STATES, :N_STATES], err)))
        rec['nis'].append(ekf.last_nis)
        rec['xi'].append(plant.state.xi)
        rec['theta'].append(plant.x[0])
        volts = voltage(t)
        plant.step(volts, DT)
    return {k: np.array(v) for k, v in rec.items()}, plant, ekf


def test_filter_is_consistent_through_the_transformation():
    rec, _, ekf = run_beside(5.0)
    # The scenario does what it claims: the arm lifts and the wire transforms both ways.
    assert math.degrees(rec['theta'].max()) > 20.0
    assert rec['xi'].min() < 0.8
    assert rec['xi'][-1] > rec['xi'].min() + 0.1
    warm = rec['t'] >= 0.5
    nees = rec['nees'][warm]
    nis = rec['nis'][warm]
    inside = np.abs(rec['err'][warm]) <= 3.0 * rec['std'][warm]
    frac = inside.mean(axis=0)
    nees_99 = chi2.ppf(0.99, N_STATES)
    above = float(np.mean(nees > nees_99))
    print(f'mean NEES {nees.mean():.3f} (dof {N_STATES}), largest {nees.max():.2f}, '
          f'fraction above chi2({N_STATES}) 99 % = {nees_99:.2f}: {above:.4f}; '
          f'mean NIS {nis.mean():.3f}; within 3 std (theta, omega, sigma, T, xi): '
          f'{np.round(frac, 4)}')
    assert rec['err'].shape[1] == N_STATES
    assert np.all(np.isfinite(nees))
    # Not overconfident: the mean NEES of a consistent filter is dof; allow 3 dof.
    assert nees.mean() <= 3.0 * N_STATES
    assert above <= 0.02
    for i in (0, 2, 3, 4):                    # theta, sigma, T, xi
        assert frac[i] >= 0.95
    assert 0.5 <= nis.mean() <= 2.0
    assert ekf.health.updates > 4900
    assert ekf.health.gated < 5


@pytest.mark.parametrize('offset', [20e6, -20e6])
def test_recovers_from_wrong_initial_stress(offset):
    plant = SmaArmPlant(PARAMS, SensorParams(seed=3))
    while plant.time < 2.0 - 1e-9:                # arm in the air, inside the A band
        plant.step(profile(plant.time), DT)
    assert math.degrees(plant.x[0]) > 10.0
    assert 0.1 < plant.state.xi < 0.95
    ekf = SmaEkf(PARAMS, EkfParams())
    ekf.x[:N_STATES] = truth(plant) + np.array([0.0, 0.0, offset, 0.0, 0.0])
    ekf.mem = plant.mem.copy()
    for k in range(501):
        y = plant.measure()
        if k:
            ekf.predict(7.0, DT)
        ekf.update(y)
        if k == 0:
            assert abs(ekf.x[2] - plant.x[2]) > 15e6
        plant.step(7.0, DT)
    err = abs(ekf.x[2] - plant.x[2])
    print(f'stress error after 0.5 s: {err / 1e6:.3f} MPa')
    assert err < 2e6


def _snapshot(ekf: SmaEkf):
    return ekf.x.copy(), ekf.P.copy(), ekf.mem.copy()


def _assert_unchanged(ekf: SmaEkf, snap):
    x, p, mem = snap
    np.testing.assert_array_equal(ekf.x, x)
    np.testing.assert_array_equal(ekf.P, p)
    assert ekf.mem == mem


def test_non_finite_inputs_are_refused_and_counted():
    rec_ekf = run_beside(1.5)[2]            # a filter in the middle of a run
    ekf = rec_ekf
    for bad in (math.nan, math.inf, -math.inf):
        snap = _snapshot(ekf)
        before = ekf.health.rejected_inputs
        assert ekf.update(bad) is False
        assert ekf.health.rejected_inputs == before + 1
        _assert_unchanged(ekf, snap)
    for volts, dt in ((math.nan, DT), (math.inf, DT), (7.0, 0.0), (7.0, -DT), (7.0, math.nan),
                      (7.0, math.inf)):
        snap = _snapshot(ekf)
        before = ekf.health.rejected_inputs
        assert ekf.predict(volts, dt) is False
        assert ekf.health.rejected_inputs == before + 1
        _assert_unchanged(ekf, snap)
    # step() with a bad input refuses that part and keeps going.
    snap = _snapshot(ekf)
    before = ekf.health.rejected_inputs
    ekf.step(math.nan, DT, math.nan)
    assert ekf.health.rejected_inputs == before + 2
    _assert_unchanged(ekf, snap)
    # And the filter keeps working, never producing a NaN.
    rng = random.Random(5)
    theta = float(ekf.x[0])
    for _ in range(500):
        volts = rng.choice([7.0, math.nan, 7.0, 7.0])
        meas = rng.choice([theta, math.nan, math.inf, theta, theta])
        ekf.step(volts, rng.choice([DT, DT, 0.0]), meas)
        assert np.all(np.isfinite(ekf.x))
        assert np.all(np.isfinite(ekf.P))


def test_outlier_measurement_is_gated():
    _, plant, ekf = run_beside(2.0)
    assert EkfParams().gate_max_consecutive >= 2      # two outliers are not yet persistent
    assert ekf.x[0] > math.radians(10.0)
    ekf.predict(7.0, DT)
    snap = _snapshot(ekf)
    std = math.sqrt(ekf.P[0, 0] + EkfParams().angle_noise_std ** 2)
    gated = ekf.health.gated
    updates = ekf.health.updates
    for sign in (1.0, -1.0):
        assert ekf.update(float(ekf.x[0]) + sign * 50.0 * std) is False
    assert ekf.health.gated == gated + 2
    assert ekf.health.updates == updates
    assert ekf.last_nis > EkfParams().gate_sigma ** 2
    _assert_unchanged(ekf, snap)
    # A plausible measurement right after is fused normally.
    assert ekf.update(plant.measure()) is True
    assert ekf.health.updates == updates + 1
    assert abs(ekf.x[0] - plant.x[0]) < math.radians(0.5)
    assert ekf.health.reacquired == 0


def test_persistent_offset_is_reacquired_and_tracked():
    """
    A lasting 50-sigma shift of the angle is re-acquired, not rejected forever.

    A shift that persists (sensor re-zeroed, arm knocked) is not an outlier: after
    gate_max_consecutive gated samples the filter re-acquires and follows the shifted
    angle instead of rejecting every measurement from then on.
    """
    params = EkfParams()
    n_gate = params.gate_max_consecutive
    noise = params.angle_noise_std
    _, plant, ekf = run_beside(2.0)
    assert ekf.x[0] > math.radians(10.0)
    assert ekf.health.gated == 0
    std = math.sqrt(ekf.P[0, 0] + noise ** 2)
    offset = 50.0 * std
    errors = []
    for k in range(n_gate + 1 + 500):
        ekf.predict(7.0, DT)
        snap = _snapshot(ekf)
        fused = ekf.update(plant.measure() + offset)
        errors.append(float(ekf.x[0]) - (plant.x[0] + offset))
        if k < n_gate:                  # still looks like an outlier: gated, untouched
            assert fused is False
            assert ekf.health.reacquired == 0
            _assert_unchanged(ekf, snap)
        else:                           # re-acquired at sample n_gate, then fused
            assert fused is True, f'measurement {k} rejected after re-acquisition'
            assert ekf.health.reacquired == 1
        assert np.all(np.isfinite(ekf.x)) and np.all(np.isfinite(ekf.P))
        plant.step(7.0, DT)
    errors = np.abs(np.array(errors))
    print(f'offset {math.degrees(offset):.2f} deg; estimate minus shifted angle: '
          f'{math.degrees(errors[n_gate - 1]):.3f} deg before, '
          f'{math.degrees(errors[n_gate]):.4f} deg at the re-acquisition, '
          f'largest after {math.degrees(errors[n_gate:].max()):.4f} deg '
          f'(noise std {math.degrees(noise):.3f} deg)')
    assert errors[n_gate - 1] > 40.0 * std            # the gated samples moved nothing
    assert errors[n_gate] < 3.0 * noise               # jumps to the shifted angle
    assert errors[n_gate:].max() < 3.0 * noise        # and stays on it
    assert ekf.health.gated == n_gate + 1


def _is_spd(p: np.ndarray) -> bool:
    """Positive definite via the correlation matrix (P spans 1e-12 .. 1e12)."""
    d = np.sqrt(np.diag(p))
    if not np.all(d > 0.0):
        return False
    corr = p / np.outer(d, d)
    return bool(np.linalg.eigvalsh(corr).min() > 0.0)


def test_covariance_stays_symmetric_positive_definite():
    rng = random.Random(11)
    plant = SmaArmPlant(PARAMS, SensorParams(seed=11))
    ekf = SmaEkf(PARAMS, EkfParams())
    volts, hold = 0.0, 0
    min_corr_eig = math.inf
    for k in range(20000):
        if hold == 0:
            volts = rng.uniform(0.0, 12.0)
            hold = rng.randint(100, 1500)
        hold -= 1
        y = plant.measure()
        if k:
            ekf.predict(volts, DT)
        ekf.update(y)
        plant.step(volts, DT)
        p = ekf.P
        assert np.array_equal(p, p.T)
        if k % 10 == 0 and k:     # delta starts with variance 0 (initial_std_ambient)
            assert _is_spd(p), f'P lost positive definiteness at step {k}'
            d = np.sqrt(np.diag(p))
            min_corr_eig = min(min_corr_eig,
                               float(np.linalg.eigvalsh(p / np.outer(d, d)).min()))
        assert np.all(np.isfinite(ekf.x))
    np.linalg.cholesky(ekf.P / np.outer(np.sqrt(np.diag(ekf.P)), np.sqrt(np.diag(ekf.P))))
    print(f'smallest eigenvalue of the correlation matrix over the run: {min_corr_eig:.3e}')

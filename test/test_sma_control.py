# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Tests of the SMA arm controllers: the sliding-mode law and the closed loop.

The sliding-mode law is checked against the arm's equation of motion (eq. 1) written
out here; the closed loop runs the shipped configuration (EKF in the loop, angle
noise on) through :func:`closed_loop.simulate` in simulated time.
"""

from __future__ import annotations

import functools
import math
import random

import numpy as np

import pytest

from sma_levitation_ros.control.metrics import step_metrics
from sma_levitation_ros.control.setpoints import parse_reference
from sma_levitation_ros.sma import closed_loop
from sma_levitation_ros.sma.params import SlidingModeParams, SmaModelParams
from sma_levitation_ros.sma.sliding_mode import SlidingModeController

PARAMS = SmaModelParams()


def arm_acceleration(theta: float, omega: float, sigma: float) -> float:
    """Eq. 1: I_e theta'' = n r_p A sigma - M g L_c cos(theta) - k_t theta - tau_s0 - c w."""
    a, tr = PARAMS.arm, PARAMS.transmission
    area = math.pi * tr.wire_diameter ** 2 / 4.0
    torque = (tr.wire_count * tr.pulley_radius * area * sigma
              - a.gravity_torque * math.cos(theta) - a.spring_stiffness * theta
              - a.spring_preload - a.damping * omega)
    return torque / a.inertia


def stress_for_torque(torque: float) -> float:
    tr = PARAMS.transmission
    return torque / (tr.wire_count * tr.pulley_radius * math.pi * tr.wire_diameter ** 2 / 4.0)


# ------------------------------------------------------------ sliding-mode law

def _random_state(rng: random.Random, inside: bool, smc: SlidingModeParams):
    """(theta, omega, theta_d, omega_d, accel_d) with s inside or outside the layer."""
    lam, phi = smc.surface_slope, smc.boundary_layer
    theta = rng.uniform(0.05, 1.4)
    omega = rng.uniform(-2.0, 2.0)
    de = rng.uniform(-1.0, 1.0)
    if inside:
        s = rng.uniform(-0.95, 0.95) * phi
    else:
        s = math.copysign(rng.uniform(1.05, 20.0) * phi, rng.uniform(-1.0, 1.0))
    e = (s - de) / lam
    return theta, omega, theta - e, omega - de, rng.uniform(-10.0, 10.0)


@pytest.mark.parametrize('inside', [True, False], ids=['inside_layer', 'outside_layer'])
def test_sliding_mode_law_gives_reaching_condition(inside):
    smc = SlidingModeParams(over_travel=0.0)          # the paper's law alone
    ctrl = SlidingModeController(PARAMS.arm, PARAMS.transmission, smc)
    lam, phi, gain = smc.surface_slope, smc.boundary_layer, smc.gain
    inertia = PARAMS.arm.inertia
    rng = random.Random(1234 + inside)
    checked = 0
    for _ in range(400):
        th, om, th_d, om_d, acc_d = _random_state(rng, inside, smc)
        sigma_d = ctrl.stress_setpoint(th, om, th_d, om_d, acc_d)
        assert math.isfinite(sigma_d)
        if not 0.0 < sigma_d < smc.max_stress:
            continue
        assert not ctrl.saturated
        e, de = th - th_d, om - om_d
        s = de + lam * e
        assert ctrl.surface == pytest.approx(s, rel=1e-12, abs=1e-12)
        accel = arm_acceleration(th, om, sigma_d)
        s_dot = accel - acc_d + lam * de
        sat = max(-1.0, min(1.0, s / phi))
        expected = -gain / inertia * sat
        assert s_dot == pytest.approx(expected, abs=1e-7 * (abs(accel) + 1.0))
        assert (abs(s) <= phi) == inside
        if not inside:
            assert s * s_dot < 0.0
            assert abs(s_dot) == pytest.approx(gain / inertia, rel=1e-6)
        checked += 1
    assert checked >= 350


def test_sliding_mode_stress_is_clamped_and_finite():
    smc = SlidingModeParams()
    ctrl = SlidingModeController(PARAMS.arm, PARAMS.transmission, smc)
    theta = math.radians(40.0)
    # A large commanded deceleration demands a negative (pushing) torque: floored at 0.
    sigma = ctrl.stress_setpoint(theta, 0.0, theta, 0.0, -500.0)
    demanded = (PARAMS.arm.gravity_torque * math.cos(theta) + PARAMS.arm.spring_stiffness
                * theta + PARAMS.arm.spring_preload + PARAMS.arm.inertia * -500.0)
    assert demanded < 0.0
    assert sigma == 0.0
    assert ctrl.saturated
    # A large commanded acceleration exceeds the stress limit: clamped to max_stress.
    sigma = ctrl.stress_setpoint(theta, 0.0, theta, 0.0, 500.0)
    demanded = (PARAMS.arm.gravity_torque * math.cos(theta) + PARAMS.arm.spring_stiffness
                * theta + PARAMS.arm.spring_preload + PARAMS.arm.inertia * 500.0)
    assert stress_for_torque(demanded) > smc.max_stress
    assert sigma == smc.max_stress
    assert ctrl.saturated
    # Far below the set-point with K > 0 the sliding term adds, far above it removes.
    hold = ctrl.stress_setpoint(theta, 0.0, theta, 0.0, 0.0)
    assert hold == pytest.approx(stress_for_torque(
        PARAMS.arm.gravity_torque * math.cos(theta) + PARAMS.arm.spring_stiffness * theta
        + PARAMS.arm.spring_preload), rel=1e-12)
    assert ctrl.stress_setpoint(theta, 0.0, theta + 1.0, 0.0, 0.0) > hold
    assert ctrl.stress_setpoint(theta, 0.0, theta - 1.0, 0.0, 0.0) < hold
    # Never NaN, whatever the inputs.
    rng = random.Random(99)
    specials = [math.nan, math.inf, -math.inf, 1e300, -1e300, 0.0]
    for _ in range(300):
        args = [rng.choice(specials) if rng.random() < 0.3 else rng.uniform(-50.0, 50.0)
                for _ in range(5)]
        if math.isinf(args[0]):
            args[0] = math.nan
        value = ctrl.stress_setpoint(*args)
        assert math.isfinite(value)
        assert 0.0 <= value <= smc.max_stress


@pytest.mark.parametrize('theta', [math.inf, -math.inf])
def test_sliding_mode_infinite_angle_gives_finite_stress(theta):
    smc = SlidingModeParams()
    ctrl = SlidingModeController(PARAMS.arm, PARAMS.transmission, smc)
    value = ctrl.stress_setpoint(theta, 0.0, 0.5, 0.0, 0.0)
    assert math.isfinite(value)
    assert 0.0 <= value <= smc.max_stress


# ------------------------------------------------------------ closed loop

CFG = closed_loop.SmaConfig()
STEP_DURATION = 8.0


@functools.lru_cache(maxsize=None)
def step_run(controller: str, deg: float):
    out = closed_loop.simulate(CFG, parse_reference(f'step:{deg:g}'), controller, STEP_DURATION)
    metrics = step_metrics(out['t'], np.degrees(out['theta']), deg, 0.0)
    return out, metrics


@pytest.mark.parametrize('deg', [20.0, 30.0, 40.0, 50.0, 60.0])
def test_sliding_mode_regulates_every_setpoint(deg):
    out, m = step_run('smc', deg)
    print(f'smc {deg:g} deg: settling {m["settling_time"]:.3f} s, overshoot '
          f'{m["overshoot"]:.2f} %, steady-state error {m["steady_state_error"]:+.4f} deg')
    assert np.all(np.isfinite(out['V']))
    assert m['settling_time'] <= 3.0
    assert m['overshoot'] <= 5.0
    assert abs(m['steady_state_error']) <= 0.2
    w = CFG.sim.wire
    limit = w.austenite_finish + out['sigma'] / w.stress_influence_austenite + 10.0
    excess = out['T'] - limit
    assert excess.max() <= 0.0, f'wire {excess.max():.2f} degC above A_f(sigma) + 10'
    assert out['V'].min() >= 0.0
    assert out['V'].max() <= CFG.sim.sensor.max_voltage


def test_position_pid_is_worse_than_sliding_mode_at_20_or_60_deg():
    worse = []
    for deg in (20.0, 60.0):
        _, smc = step_run('smc', deg)
        _, pid = step_run('pid', deg)
        print(f'{deg:g} deg: smc settling {smc["settling_time"]:.3f} s overshoot '
              f'{smc["overshoot"]:.2f} %; pid settling {pid["settling_time"]:.3f} s '
              f'overshoot {pid["overshoot"]:.2f} %')
        worse.append(pid['settling_time'] > smc['settling_time']
                     or pid['overshoot'] > smc['overshoot'])
    assert any(worse)


def test_square_wave_reference_through_the_runner_api():
    ref = parse_reference('steps:0,45@4')
    duration = 16.0
    out = closed_loop.simulate(CFG, ref, 'smc', duration)
    t = out['t']
    segments = ref.segments(duration)
    assert len(segments) == 4
    for t0, _, target in segments:
        k = int(np.searchsorted(t, t0 + 3.0))
        assert out['theta_ref'][k] == pytest.approx(target)
        got = math.degrees(out['theta'][k])
        print(f'segment at {t0:g} s: theta {got:.3f} deg, target {math.degrees(target):g} deg')
        assert got == pytest.approx(math.degrees(target), abs=1.0)
    assert np.all(np.isfinite(out['theta_hat']))

# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Tests of the PID controller against closed-loop and open-loop known behaviour."""

from __future__ import annotations

import dataclasses
import math
import random

import pytest

from sma_levitation_ros.control.pid import Pid, PidParams
from sma_levitation_ros.params import ParamError

DT = 1e-3


def first_order_loop(step, setpoint: float, duration: float, dt: float = DT):
    """
    Close ``step(setpoint, x, dt) -> u`` around x' = -x + u (exact ZOH), x(0) = 0.

    :return: (final x, peak x, list of u).
    """
    a = math.exp(-dt)
    x = 0.0
    peak = 0.0
    us = []
    for _ in range(round(duration / dt)):
        u = step(setpoint, x, dt)
        us.append(u)
        x = a * x + (1.0 - a) * u
        peak = max(peak, x)
    return x, peak, us


def wide(**kw) -> PidParams:
    """Return PidParams with limits that never bind."""
    return PidParams(out_min=-1e6, out_max=1e6, **kw)


def test_p_only_has_known_steady_state_error():
    kp = 3.0
    x, _, _ = first_order_loop(Pid(wide(kp=kp)).update, 1.0, 10.0)
    # x_ss = kp / (1 + kp) * r for x' = -x + kp (r - x).
    assert x == pytest.approx(kp / (1.0 + kp), abs=1e-9)


def test_integral_action_removes_steady_state_error():
    pid = Pid(wide(kp=2.0, ki=5.0))
    x, _, us = first_order_loop(pid.update, 0.5, 15.0)
    assert x == pytest.approx(0.5, abs=1e-6)
    assert us[-1] == pytest.approx(0.5, abs=1e-5)  # u = x at equilibrium
    assert pid.i == pytest.approx(0.5, abs=1e-5)
    assert not pid.saturated


class NaiveClampedPi:
    """Reference PI without any anti-windup: the integrator always integrates."""

    def __init__(self, kp: float, ki: float, lo: float, hi: float) -> None:
        self.kp, self.ki, self.lo, self.hi, self.acc = kp, ki, lo, hi, 0.0

    def __call__(self, r: float, y: float, dt: float) -> float:
        e = r - y
        self.acc += e * dt
        return min(max(self.kp * e + self.ki * self.acc, self.lo), self.hi)


@pytest.mark.parametrize('kb', [4.0, 0.0])
def test_antiwindup_reduces_overshoot(kb):
    kp, ki, r = 2.0, 8.0, 0.9  # needs u = 0.9 of a [0, 1] actuator: saturates at first
    _, peak_naive, _ = first_order_loop(NaiveClampedPi(kp, ki, 0.0, 1.0), r, 10.0)
    pid = Pid(PidParams(kp=kp, ki=ki, antiwindup_gain=kb, out_min=0.0, out_max=1.0))
    x, peak, us = first_order_loop(pid.update, r, 10.0)
    over_naive = (peak_naive - r) / r
    over = (peak - r) / r
    assert us[0] == 1.0  # the actuator does saturate
    assert over_naive > 0.08
    assert over < 0.5 * over_naive
    assert x == pytest.approx(r, abs=1e-4)


def test_conditional_integration_freezes_while_saturated_with_error():
    pid = Pid(PidParams(kp=1.0, ki=10.0, antiwindup_gain=0.0, out_min=0.0, out_max=1.0))
    for _ in range(1000):
        u = pid.update(5.0, 0.0, DT)  # e = 5: u_raw = 5 > out_max
    assert u == 1.0 and pid.saturated
    assert pid.i == 0.0  # never integrated
    # Error reverses sign while still saturated high: integration resumes (downwards).
    pid.reset(1.0)
    pid.update(-0.5, 0.0, DT)
    pid.update(-0.5, 0.0, DT)
    assert pid.i < 1.0


def test_back_calculation_bounds_integrator_while_saturated():
    kp, ki, kb, e = 1.0, 10.0, 5.0, 5.0
    pid = Pid(PidParams(kp=kp, ki=ki, antiwindup_gain=kb, out_min=0.0, out_max=1.0))
    for _ in range(20000):
        pid.update(e, 0.0, DT)
    # Equilibrium of I' = ki e + kb (u_max - (kp e + I)) = 0.
    expected = ki * e / kb + 1.0 - kp * e
    assert pid.i == pytest.approx(expected, rel=1e-6)


def test_no_derivative_kick_on_setpoint_step():
    kp = 0.5
    pid = Pid(wide(kp=kp, kd=2.0, derivative_filter_tau=0.01))
    for _ in range(200):
        u0 = pid.update(0.0, 0.2, DT)
    u1 = pid.update(1.0, 0.2, DT)
    assert pid.d == 0.0
    assert u1 - u0 == pytest.approx(kp * 1.0, abs=1e-12)


def test_first_call_after_reset_has_zero_derivative():
    pid = Pid(wide(kp=0.0, kd=1.0, derivative_filter_tau=0.0))
    assert pid.update(0.0, 123.0, DT) == 0.0
    assert pid.update(0.0, 123.0 + 1e-3, DT) == pytest.approx(-1.0)
    pid.reset()
    assert pid.update(0.0, -50.0, DT) == 0.0


@pytest.mark.parametrize('tau', [0.0, 0.05])
def test_filtered_derivative_of_ramp_converges(tau):
    kd, slope = 2.0, 3.0
    pid = Pid(wide(kp=0.0, kd=kd, derivative_filter_tau=tau))
    n = round(1.0 / DT)
    outs = [pid.update(0.0, slope * k * DT, DT) for k in range(n + 1)]
    assert outs[-1] == pytest.approx(-kd * slope, rel=1e-6)
    if tau > 0.0:
        # First-order lag: 1 - 1/e of the final value one time constant after the start.
        k_tau = round(tau / DT)
        assert outs[k_tau] == pytest.approx(-kd * slope * (1 - math.exp(-1)), rel=0.02)


@pytest.mark.parametrize('bad', [
    {'dt': 0.0}, {'dt': -1e-3}, {'dt': math.nan}, {'dt': math.inf},
    {'setpoint': math.nan}, {'measurement': math.inf}, {'measurement': -math.inf},
    {'feedforward': math.nan},
])
def test_bad_inputs_hold_last_output_and_state(bad):
    params = PidParams(kp=1.0, ki=2.0, kd=0.1, out_min=-5.0, out_max=5.0)
    a, b = Pid(params), Pid(params)
    for k in range(10):
        a.update(1.0, 0.1 * k, DT)
        b.update(1.0, 0.1 * k, DT)
    args = {'setpoint': 1.0, 'measurement': 0.3, 'dt': DT, 'feedforward': 0.0}
    args.update(bad)
    held = a.update(**args)
    assert held == b.last_output and not math.isnan(held)
    assert a.rejected == 1 and b.rejected == 0
    assert a.update(1.0, 1.05, DT) == b.update(1.0, 1.05, DT)  # state untouched


def test_output_always_within_limits():
    rng = random.Random(7)
    params = PidParams(kp=5.0, ki=30.0, kd=0.01, derivative_filter_tau=0.002,
                       antiwindup_gain=0.0, out_min=-0.3, out_max=0.7)
    for pid in (Pid(params), Pid(dataclasses.replace(params, antiwindup_gain=20.0))):
        n_sat = 0
        for _ in range(5000):
            ff = rng.uniform(-1.0, 1.0)
            u = pid.update(rng.uniform(-0.2, 0.2), rng.gauss(0.0, 0.1),
                           rng.choice([DT, 1e-5, 0.1]), ff)
            raw = ff + pid.p + pid.i + pid.d
            assert -0.3 <= u <= 0.7
            assert pid.saturated == (raw > 0.7 or raw < -0.3)
            if not pid.saturated:
                assert u == raw
            n_sat += pid.saturated
        assert 500 < n_sat < 4500, n_sat  # both regimes exercised


def test_saturated_flag_and_terms():
    pid = Pid(PidParams(kp=2.0, out_min=-1.0, out_max=1.0))
    u = pid.update(0.25, 0.0, DT, feedforward=0.1)
    assert u == pytest.approx(0.6) and not pid.saturated
    assert (pid.p, pid.i, pid.d) == (0.5, 0.0, 0.0)
    assert pid.update(3.0, 0.0, DT) == 1.0 and pid.saturated
    assert pid.update(-3.0, 0.0, DT) == -1.0 and pid.saturated


def test_set_params_new_ki_is_bumpless():
    base = PidParams(kp=1.0, ki=4.0, out_min=-10.0, out_max=10.0)
    a, b = Pid(base), Pid(base)
    for k in range(500):
        a.update(1.0, 0.3 + 1e-3 * k, DT)
        b.update(1.0, 0.3 + 1e-3 * k, DT)
    a.set_params(PidParams(kp=1.0, ki=40.0, out_min=-10.0, out_max=10.0))
    assert a.params.ki == 40.0
    # The next output is unchanged by the new ki; later steps integrate 10x faster.
    assert a.update(1.0, 0.8, DT) == b.update(1.0, 0.8, DT)
    a.update(1.0, 0.8, DT)
    b.update(1.0, 0.8, DT)
    assert a.update(1.0, 0.8, DT) - b.update(1.0, 0.8, DT) == pytest.approx(
        2 * (40.0 - 4.0) * 0.2 * DT, rel=1e-9)


def test_reset_is_bumpless_and_clamped():
    pid = Pid(PidParams(kp=1.0, ki=1.0, out_min=0.0, out_max=1.0))
    pid.reset(0.4)
    assert pid.last_output == 0.4
    assert pid.update(0.7, 0.7, DT) == pytest.approx(0.4)
    pid.reset(5.0)
    assert pid.last_output == 1.0
    assert pid.update(0.0, 0.0, DT) == 1.0


def test_set_params_rejects_wrong_type():
    with pytest.raises(TypeError):
        Pid(PidParams()).set_params({'kp': 1.0})  # type: ignore[arg-type]


@pytest.mark.parametrize('kwargs, needle', [
    ({'out_min': 1.0, 'out_max': 1.0}, 'out_min=1'),
    ({'out_min': 2.0, 'out_max': -1.0}, 'out_max=-1'),
    ({'kp': -1.0}, 'kp=-1'),
    ({'ki': math.nan}, 'ki='),
    ({'derivative_filter_tau': -0.1}, 'derivative_filter_tau'),
    ({'antiwindup_gain': -1.0}, 'antiwindup_gain'),
    ({'out_max': math.inf}, 'out_max'),
])
def test_params_validation(kwargs, needle):
    with pytest.raises(ParamError, match=needle):
        PidParams(**kwargs)

# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Physics tests of the SMA arm model and its simulated plant (docs/sma_model.md).

Every expected value is computed here from the parameters and the physics (heat
balance, energy conservation, linearised vibration, analytic extrema, finite
differences), never by calling the formula under test a second time.
"""

from __future__ import annotations

import dataclasses
import math
import random

import numpy as np

import pytest

from scipy.optimize import brentq

from sma_levitation_ros.sma.model import PhaseMemory, SmaModel
from sma_levitation_ros.sma.params import SensorParams, SmaModelParams
from sma_levitation_ros.sma.plant import SmaArmPlant

DT = 1e-3
PARAMS = SmaModelParams()


def quiet_sensor(**changes) -> SensorParams:
    """Sensor without angle noise (the tests here look at the true state)."""
    return SensorParams(angle_noise_std=0.0, **changes)


def make_plant(params: SmaModelParams = PARAMS, **sensor) -> SmaArmPlant:
    return SmaArmPlant(params, quiet_sensor(**sensor))


def wire_constants(params: SmaModelParams = PARAMS) -> dict[str, float]:
    """Wire constants from the raw parameters: R, m c_p, A_c, A, n r_p A, n r_p / l0."""
    tr, w = params.transmission, params.wire
    area = math.pi * tr.wire_diameter ** 2 / 4.0
    return {
        'R': w.resistance_per_length * w.length,
        'mcp': w.density * area * w.length * w.specific_heat,
        'Ac': math.pi * tr.wire_diameter * w.length,
        'area': area,
        'k_sigma': tr.wire_count * tr.pulley_radius * area,
        'strain_per_rad': tr.wire_count * tr.pulley_radius / w.length,
    }


def load_torque(theta: float, params: SmaModelParams = PARAMS) -> float:
    """Gravity plus bias spring torque, written out from eq. 1."""
    a = params.arm
    return a.gravity_torque * math.cos(theta) + a.spring_stiffness * theta + a.spring_preload


def effective_temperature(x, c: float) -> float:
    """Stress-shifted temperature T - sigma / C that the phase kinetics see."""
    return x[3] - x[2] / c


# ------------------------------------------------------------------ heat balance

def test_steady_temperature_balances_joule_heat_and_convection():
    w = PARAMS.wire
    k = wire_constants()
    volts = 5.0

    def balance(temp):
        h = w.h0 + w.h2 * temp ** 2
        return volts ** 2 / k['R'] - h * k['Ac'] * (temp - w.ambient_temperature)

    expected = brentq(balance, w.ambient_temperature, w.ambient_temperature + 500.0,
                      xtol=1e-12)
    # 5 V must stay below any transformation for the test to be about heat only.
    sigma0 = load_torque(0.0) / k['k_sigma']
    assert expected < w.austenite_start + sigma0 / w.stress_influence_austenite - 10.0

    plant = make_plant()
    for _ in range(int(round(20.0 / DT))):     # about 12 cooling time constants
        plant.step(volts, DT)
    assert plant.x[3] == pytest.approx(expected, abs=0.01)
    assert plant.state.xi == 1.0
    assert SmaModel(PARAMS).steady_temperature(volts) == pytest.approx(expected, abs=1e-6)
    for v in (0.0, 2.0, 9.0, 15.0):
        ref = brentq(lambda t: v ** 2 / k['R'] - (w.h0 + w.h2 * t * t) * k['Ac']
                     * (t - w.ambient_temperature),
                     w.ambient_temperature - 1e-9, w.ambient_temperature + 1000.0,
                     xtol=1e-12)
        assert SmaModel(PARAMS).steady_temperature(v) == pytest.approx(ref, abs=1e-6)


def test_energy_balance_over_heating_then_cooling():
    w = PARAMS.wire
    k = wire_constants()
    plant = make_plant()
    # Slack enough that thermal expansion never lifts the arm off the stop.
    plant.x = (0.0, 0.0, 100e6, w.ambient_temperature)
    schedule = [5.0] * 3000 + [0.0] * 3000
    temps = [plant.x[3]]
    heat_in = 0.0
    for volts in schedule:
        plant.step(volts, DT)
        heat_in += volts ** 2 / k['R'] * DT          # voltage is held over the sample
        temps.append(plant.x[3])
        assert plant.x[0] == 0.0
    temps = np.array(temps)
    t = DT * np.arange(temps.size)
    convected = np.trapezoid(
        (w.h0 + w.h2 * temps ** 2) * k['Ac'] * (temps - w.ambient_temperature), t)
    stored = k['mcp'] * (temps[-1] - temps[0])
    assert temps.max() > w.ambient_temperature + 25.0        # a real heating-cooling run
    assert stored > 0.0
    assert stored == pytest.approx(heat_in - convected, rel=0.01)
    # Also at the switch (end of heating), where most of the energy is stored.
    mid = 3000
    stored_mid = k['mcp'] * (temps[mid] - temps[0])
    conv_mid = np.trapezoid(
        (w.h0 + w.h2 * temps[:mid + 1] ** 2) * k['Ac']
        * (temps[:mid + 1] - w.ambient_temperature), t[:mid + 1])
    assert stored_mid == pytest.approx(5.0 ** 2 / k['R'] * 3.0 - conv_mid, rel=0.01)


def test_cooling_time_constant():
    params = dataclasses.replace(PARAMS, wire=dataclasses.replace(PARAMS.wire, h2=0.0))
    w = params.wire
    k = wire_constants(params)
    tau = k['mcp'] / (w.h0 * k['Ac'])
    assert 1.0 < tau < 3.0                            # Flexinol data: about 2 s
    plant = make_plant(params)
    t_hot = 55.0
    plant.x = (0.0, 0.0, load_torque(0.0) / k['k_sigma'], t_hot)
    # No transformation: the cooling branch is fully martensitic below M_f + sigma/C_M.
    assert t_hot < w.martensite_finish + plant.x[2] / w.stress_influence_martensite
    target = w.ambient_temperature + math.exp(-1.0) * (t_hot - w.ambient_temperature)
    prev_t, prev_temp = 0.0, t_hot
    crossing = None
    while plant.time < 3.0 * tau:
        plant.step(0.0, DT)
        assert plant.state.xi == 1.0
        temp = plant.x[3]
        if crossing is None and temp <= target:
            crossing = prev_t + (plant.time - prev_t) * (prev_temp - target) / (prev_temp - temp)
        prev_t, prev_temp = plant.time, temp
    assert crossing is not None
    assert crossing == pytest.approx(tau, rel=0.02)


# ----------------------------------------------------------------- Fig. 2, Fig. 4

def test_static_stress_has_interior_maximum_fig2():
    a = PARAMS.arm
    k = wire_constants()
    model = SmaModel(PARAMS)
    theta_star = math.asin(a.spring_stiffness / a.gravity_torque)
    assert 25.0 < math.degrees(theta_star) < 29.0
    grid = np.radians(np.arange(0.0, 90.0 + 1e-9, 0.01))
    values = np.array([model.static_stress(th) for th in grid])
    for th in (0.0, 0.3, theta_star, 1.0):
        expected = (a.gravity_torque * math.cos(th) + a.spring_stiffness * th
                    + a.spring_preload) / k['k_sigma']
        assert model.static_stress(th) == pytest.approx(expected, rel=1e-12)
    i = int(np.argmax(values))
    assert 0 < i < grid.size - 1
    assert grid[i] == pytest.approx(theta_star, abs=math.radians(0.02))
    peak = model.static_stress(theta_star)
    assert model.static_stress(0.0) < peak
    assert model.static_stress(math.radians(60.0)) < peak


def _final_angle_deg(volts: float, duration: float = 20.0) -> float:
    plant = make_plant()
    for _ in range(int(round(duration / DT))):
        plant.step(volts, DT)
    return math.degrees(plant.x[0])


def test_open_loop_calibration_fig4():
    low = _final_angle_deg(6.5)
    a = _final_angle_deg(7.0)
    b = _final_angle_deg(7.2)
    print(f'20 s at 6.5 V: {low:.2f} deg, 7.0 V: {a:.2f} deg, 7.2 V: {b:.2f} deg')
    assert abs(b - a) > 10.0
    assert 0.0 <= low < 3.0


# ------------------------------------------------------------------ limits

def test_stop_and_slack_limits_under_random_voltages():
    rng = random.Random(20260)
    plant = make_plant()
    n_steps = 0
    lifted = False
    while plant.time < 12.0:
        volts = rng.uniform(0.0, 20.0)
        for _ in range(rng.randint(20, 400)):
            plant.step(volts, DT)
            n_steps += 1
            th, om, sg, tp = plant.x
            xi = plant.state.xi
            assert all(math.isfinite(v) for v in plant.x)
            assert th >= 0.0
            assert sg >= 0.0
            assert 0.0 <= xi <= 1.0
            lifted = lifted or th > 0.1
    assert lifted                        # the run did move the arm
    assert n_steps >= 12000


def test_arm_stays_on_stop_without_voltage():
    plant = make_plant()
    start = plant.x
    for _ in range(5000):
        plant.step(0.0, DT)
        assert plant.x[0] == 0.0
        assert plant.x[1] == 0.0
    assert plant.x == start


# --------------------------------------------------------- elastic vibration

def test_elastic_oscillation_frequency_and_damping():
    """
    Small vibration of the arm on the martensitic wire: sigma' = D_M eps'.

    With V = 0 at ambient temperature, T' = 0 and xi = 1, so the wire is a linear
    spring: sigma = sigma_0 - D_M (n r_p / l0)(theta - theta_0). Linearising eq. 1
    around the equilibrium theta_eq gives I_e theta'' + c theta' + k_eff theta = 0 with
    k_eff = n r_p A D_M n r_p / l0 + k_t - M g L_c sin(theta_eq).
    """
    a, w = PARAMS.arm, PARAMS.wire
    k = wire_constants()
    theta0 = math.radians(20.0)
    sigma0 = load_torque(theta0) / k['k_sigma'] + 1e6       # lift by 1 MPa

    def net_torque(th):
        sigma = sigma0 - w.modulus_martensite * k['strain_per_rad'] * (th - theta0)
        return k['k_sigma'] * sigma - load_torque(th)

    theta_eq = brentq(net_torque, theta0, theta0 + 0.1, xtol=1e-15)
    k_eff = (k['k_sigma'] * w.modulus_martensite * k['strain_per_rad']
             + a.spring_stiffness - a.gravity_torque * math.sin(theta_eq))
    omega_n = math.sqrt(k_eff / a.inertia)
    zeta = a.damping / (2.0 * math.sqrt(k_eff * a.inertia))
    omega_d = omega_n * math.sqrt(1.0 - zeta ** 2)

    plant = make_plant()
    plant.x = (theta0, 0.0, sigma0, w.ambient_temperature)
    t, y = [0.0], [theta0 - theta_eq]
    while plant.time < 1.2:
        plant.step(0.0, DT)
        assert plant.x[0] > 0.0
        assert plant.x[3] == w.ambient_temperature
        assert plant.state.xi == 1.0
        t.append(plant.time)
        y.append(plant.x[0] - theta_eq)
    t, y = np.array(t), np.array(y)

    idx = np.flatnonzero(np.sign(y[:-1]) * np.sign(y[1:]) < 0)
    crossings = t[idx] - y[idx] * (t[idx + 1] - t[idx]) / (y[idx + 1] - y[idx])
    assert crossings.size >= 6
    half_period = np.mean(np.diff(crossings[:6]))
    omega_meas = math.pi / half_period
    assert omega_meas == pytest.approx(omega_d, rel=0.02)

    # Successive extrema, half a period apart: log decrement pi zeta / sqrt(1 - zeta^2).
    mag = np.abs(y)
    peaks = [i for i in range(1, y.size - 1) if mag[i] >= mag[i - 1] and mag[i] > mag[i + 1]]
    assert len(peaks) >= 5
    amps = mag[peaks[:5]]
    delta = float(np.mean(np.log(amps[:-1] / amps[1:])))
    zeta_meas = delta / math.sqrt(math.pi ** 2 + delta ** 2)
    assert zeta_meas == pytest.approx(zeta, rel=0.10)
    assert omega_meas / math.sqrt(1.0 - zeta_meas ** 2) == pytest.approx(omega_n, rel=0.02)
    print(f'omega_n = {omega_n:.3f} rad/s, zeta = {zeta:.4f}; measured omega_d = '
          f'{omega_meas:.3f} (expected {omega_d:.3f}), zeta = {zeta_meas:.4f}')


# ------------------------------------------------------------------ hysteresis

def _xi_step_bound(x0, x1) -> float:
    """
    Largest |delta xi| the cosine kinetics allow between two states.

    On either branch xi = amp cos(a (T - sigma / C) + const) + const with amp <= 1/2,
    so |delta xi| <= a / 2 |delta (T - sigma / C)|; a jump beyond that is a
    discontinuity.
    """
    w = PARAMS.wire
    a_a = math.pi / (w.austenite_finish - w.austenite_start)
    a_m = math.pi / (w.martensite_start - w.martensite_finish)
    d_a = abs((x1[3] - x0[3]) - (x1[2] - x0[2]) / w.stress_influence_austenite)
    d_m = abs((x1[3] - x0[3]) - (x1[2] - x0[2]) / w.stress_influence_martensite)
    return 0.5 * max(a_a * d_a, a_m * d_m)


def test_hysteresis_is_continuous_through_reversals():
    plant = make_plant()
    schedule = [(10.0, 1.2), (0.0, 0.3), (7.1, 1.0), (0.0, 0.5), (6.9, 1.5), (0.0, 0.2),
                (7.1, 1.0), (0.0, 0.8), (6.9, 1.0), (0.0, 1.5), (7.1, 1.5), (0.0, 3.0)]
    xi_prev, x_prev, branch_prev = plant.state.xi, plant.x, plant.mem.heating
    reversals_mid = 0
    theta_range = [math.inf, -math.inf]
    for volts, duration in schedule:
        for _ in range(int(round(duration / DT))):
            plant.step(volts, DT)
            xi = plant.state.xi
            dxi = abs(xi - xi_prev)
            assert dxi < 0.02
            assert dxi <= 1.05 * _xi_step_bound(x_prev, plant.x) + 1e-9
            if plant.mem.heating != branch_prev and 0.05 < xi < 0.95:
                reversals_mid += 1
            theta_range = [min(theta_range[0], plant.x[0]), max(theta_range[1], plant.x[0])]
            xi_prev, x_prev, branch_prev = xi, plant.x, plant.mem.heating
    assert reversals_mid >= 4
    assert theta_range[1] - theta_range[0] > math.radians(10.0)   # the arm moved too


def _heat_until_reversal(plant: SmaArmPlant) -> tuple[float, float]:
    """
    Heat at 10 V for 1.2 s (into the A band), then V = 0 until the branch flips.

    Returns xi and the stress-shifted temperature T - sigma / C_A at the reversal.
    """
    w = PARAMS.wire
    while plant.time < 1.2 - 1e-9:
        plant.step(10.0, DT)
    assert plant.mem.heating
    while plant.mem.heating:
        plant.step(0.0, DT)
        assert plant.time < 2.0
    xi = plant.state.xi
    assert 0.1 < xi < 0.95                         # mid-transformation
    return xi, effective_temperature(plant.x, w.stress_influence_austenite)


def test_cooling_after_partial_heating_is_flat_until_shifted_ms():
    w = PARAMS.wire
    plant = make_plant()
    xi_rev, _ = _heat_until_reversal(plant)
    flat_steps = 0
    while effective_temperature(plant.x, w.stress_influence_martensite) > w.martensite_start:
        plant.step(0.0, DT)
        if effective_temperature(plant.x, w.stress_influence_martensite) > w.martensite_start:
            assert plant.state.xi == pytest.approx(xi_rev, abs=1e-12)
            flat_steps += 1
        assert plant.time < 10.0
    assert flat_steps > 100
    # Below the stress-shifted M_s the reverse transformation does run.
    while effective_temperature(plant.x, w.stress_influence_martensite) \
            > 0.5 * (w.martensite_start + w.martensite_finish):
        plant.step(0.0, DT)
        assert plant.time < 10.0
    assert plant.state.xi > xi_rev + 0.02


def test_reheating_does_not_transform_below_previous_reversal():
    w = PARAMS.wire
    plant = make_plant()
    xi_rev, teff_rev = _heat_until_reversal(plant)
    while effective_temperature(plant.x, w.stress_influence_austenite) > teff_rev - 2.0:
        plant.step(0.0, DT)
    assert plant.state.xi == pytest.approx(xi_rev, abs=1e-12)      # flat part, see above
    # Reheat: up to the stress-shifted temperature where heating stopped nothing may change.
    worst = 0.0
    while effective_temperature(plant.x, w.stress_influence_austenite) < teff_rev - 0.05:
        plant.step(10.0, DT)
        worst = max(worst, abs(plant.state.xi - xi_rev))
    print(f'xi at the reversal {xi_rev:.4f}; back at T - sigma/C_A = {teff_rev:.2f} - 0.05 '
          f'degC: {plant.state.xi:.4f} (largest change {worst:.4f})')
    assert worst <= 0.005


def test_temperature_dither_stays_inside_major_loop():
    w = PARAMS.wire
    a_a = math.pi / (w.austenite_finish - w.austenite_start)
    plant = make_plant()
    _, teff_rev = _heat_until_reversal(plant)
    heat = False
    teff_max = -math.inf
    for _ in range(6000):               # bang-bang thermostat 0.5-2 degC below the reversal
        teff = effective_temperature(plant.x, w.stress_influence_austenite)
        heat = (heat or teff <= teff_rev - 2.0) and teff < teff_rev - 0.5
        plant.step(10.0 if heat else 0.0, DT)
        teff_max = max(teff_max, effective_temperature(plant.x, w.stress_influence_austenite))
    # Full heating on the major loop to teff_max leaves at least this much martensite.
    phase = min(max(a_a * (teff_max - w.austenite_start), 0.0), math.pi)
    xi_major = 0.5 * (math.cos(phase) + 1.0)
    print(f'after dither: xi = {plant.state.xi:.3f}, major heating curve at the highest '
          f'T - sigma/C_A ({teff_max:.2f} degC): {xi_major:.3f}')
    assert plant.state.xi >= xi_major - 0.02


# ------------------------------------------------------------------ integrator

def _smooth_run(substeps: int) -> np.ndarray:
    """Free arm on martensite at 4 V: no stop contact, no transformation."""
    plant = make_plant(substeps=substeps)
    theta0 = math.radians(20.0)
    plant.x = (theta0, 0.0, load_torque(theta0) / wire_constants()['k_sigma'] + 5e6, 40.0)
    for _ in range(100):
        plant.step(4.0, 0.01)
        assert plant.x[0] > 0.0
        assert plant.state.xi == 1.0
    return np.array(plant.x)


def test_rk4_order_on_smooth_dynamics():
    scale = np.array([1.0, 10.0, 1e8, 100.0])        # rad, rad/s, Pa, degC
    ref = _smooth_run(64)
    errs = [float(np.max(np.abs(_smooth_run(n) - ref) / scale)) for n in (1, 2, 4, 8)]
    print('RK4 errors at substeps 1, 2, 4, 8:', errs)
    for coarse, fine in zip(errs, errs[1:]):
        assert coarse >= 8.0 * fine


def _transformation_run(substeps: int) -> np.ndarray:
    """
    7.2 V step on a wire preheated to 2 degC below the stress-shifted A_s.

    From ambient, 7.2 V needs about 10 s to reach the band; preheating puts the
    transformation (and the lift-off from the stop) inside the 3 s window.
    """
    w = PARAMS.wire
    plant = make_plant(substeps=substeps)
    sigma0 = plant.x[2]
    plant.x = (0.0, 0.0, sigma0,
               w.austenite_start + sigma0 / w.stress_influence_austenite - 2.0)
    # Martensite heated from cold: the heating branch with xi_M = 1 (below A_s, xi = 1).
    plant.mem = PhaseMemory(heating=True, xi_m=1.0, xi_a=0.0)
    assert plant.state.xi == 1.0
    out = np.empty(3000)
    for i in range(out.size):
        plant.step(7.2, DT)
        out[i] = plant.x[0]
    return out


def test_rk4_accuracy_through_transformation():
    ref = _transformation_run(64)
    assert math.degrees(ref.max()) > 20.0              # the 7.2 V step does transform
    errs = {n: math.degrees(float(np.max(np.abs(_transformation_run(n) - ref))))
            for n in (1, 2, 4, 8)}
    print('max theta error (deg) vs substeps=64:', errs)
    assert errs[SensorParams().substeps] < 1e-6        # the README's claim
    assert errs[1] > errs[2] > errs[4] > errs[8]


# ------------------------------------------------- estimator form: Jacobian

#: rad, rad/s, Pa, degC, -, -, degC
_FD_STEPS = np.array([1e-6, 1e-5, 1e2, 1e-5, 1e-7, 1e-6, 1e-5])
_SCALES = np.array([1.0, 10.0, 1e8, 100.0, 1.0, 0.1, 10.0])
#: the heat-balance states at which the Jacobian is checked (beta, delta degC)
_BIAS = (0.1, 2.0)
_XI_OFFSET = 0.03                                      # "slightly off the curve"


def _fd_jacobian_xi(model: SmaModel, x, volts: float, mem: PhaseMemory) -> np.ndarray:
    """Central differences of derivatives_xi over (theta, omega, sigma, T, xi, beta, delta)."""
    jac = np.zeros((7, 7))
    x7 = [*x, *_BIAS]
    for j in range(7):
        xp, xm = list(x7), list(x7)
        xp[j] += _FD_STEPS[j]
        xm[j] -= _FD_STEPS[j]
        fp = np.array(model.derivatives_xi(*xp[:5], volts, mem.copy(), *xp[5:]))
        fm = np.array(model.derivatives_xi(*xm[:5], volts, mem.copy(), *xm[5:]))
        jac[:5, j] = (fp - fm) / (2.0 * _FD_STEPS[j])
    return jac


def _jacobian_cases():
    """(name, (theta, omega, sigma, T), V, memory, inside the band) for each regime."""
    model = SmaModel(PARAMS)
    th = math.radians(30.0)
    sig = model.static_stress(th)
    w = PARAMS.wire
    a_lo = w.austenite_start + sig / w.stress_influence_austenite
    a_hi = w.austenite_finish + sig / w.stress_influence_austenite
    m_lo = w.martensite_finish + sig / w.stress_influence_martensite
    m_hi = w.martensite_start + sig / w.stress_influence_martensite
    return [
        ('free, cooling, cold', (th, 0.3, sig + 3e6, 40.0), 5.0, PhaseMemory(False, 1.0, 0.0),
         False),
        ('heating, below A band', (th, -0.2, sig - 2e6, a_lo - 20.0), 8.0,
         PhaseMemory(True, 1.0, 0.0), False),
        ('heating, inside A band', (th, 0.4, sig + 1e6, 0.5 * (a_lo + a_hi)), 8.0,
         PhaseMemory(True, 0.9, 0.0), True),
        ('heating, inside A band, low', (th, -0.1, sig, a_lo + 2.0), 3.0,
         PhaseMemory(True, 1.0, 0.0), True),
        ('heating, above A band', (th, 0.1, sig, a_hi + 9.0), 8.0,
         PhaseMemory(True, 0.9, 0.0), False),
        ('cooling, above M band', (th, -0.3, sig, m_hi + 15.0), 0.0,
         PhaseMemory(False, 1.0, 0.2), False),
        ('cooling, inside M band', (th, -0.3, sig - 1e6, 0.5 * (m_lo + m_hi)), 0.0,
         PhaseMemory(False, 1.0, 0.2), True),
        ('cooling, below M band', (th, 0.2, sig, m_lo - 8.0), 2.0,
         PhaseMemory(False, 1.0, 0.2), False),
    ]


def _xi_cases():
    """Every regime with xi on its branch's curve and slightly off it."""
    model = SmaModel(PARAMS)
    cases = []
    for name, x, volts, mem, in_band in _jacobian_cases():
        on_curve = model.xi(x[2], x[3], mem)[0]
        off = on_curve - _XI_OFFSET if on_curve > 0.5 else on_curve + _XI_OFFSET
        cases.append((f'{name}, xi on curve', (*x, on_curve), volts, mem, in_band))
        cases.append((f'{name}, xi off curve', (*x, off), volts, mem, in_band))
    return cases


@pytest.mark.parametrize('name,x,volts,mem,in_band', _xi_cases(),
                         ids=[c[0] for c in _xi_cases()])
def test_jacobian_xi_matches_finite_differences(name, x, volts, mem, in_band):
    model = SmaModel(PARAMS)
    _, xi_t, _ = model.xi(x[2], x[3], mem)
    assert (xi_t != 0.0) == in_band                  # the case is where it claims to be
    assert x[0] > 0.0 and x[2] > 0.0                 # off the stop, wire taut
    assert 0.0 <= x[4] <= 1.0
    jac = np.array(model.jacobian_xi(*x, volts, mem, *_BIAS))
    assert jac.shape == (7, 7)
    assert np.all(np.isfinite(jac))
    fd = _fd_jacobian_xi(model, x, volts, mem)
    # Compare in scaled units so that a tolerance means the same for every entry.
    scaled = _SCALES[None, :] / _SCALES[:, None]
    js, fs = jac * scaled, fd * scaled
    atol = 1e-7 * np.max(np.abs(fs))
    np.testing.assert_allclose(js, fs, rtol=1e-4, atol=atol)
    # The moduli depend on the state xi: sigma' depends on xi wherever the arm moves or
    # the wire heats (eq. 3, D(xi) and Omega(xi)).
    assert abs(fd[2, 4]) > 0.0
    if in_band:
        # The phase coupling makes sigma' depend on T beyond Theta T', and xi' depends on
        # the thermal state.
        assert abs(fd[2, 3]) > 0.0
        assert abs(fd[4, 3]) > 0.0
    else:
        # Flat part of the hysteresis: the kinetics do not move xi.
        np.testing.assert_array_equal(jac[4], np.zeros(7))
    # The heat balance: T' falls with the loss scale and rises with the ambient offset.
    assert fd[3, 5] < 0.0 < fd[3, 6]
    np.testing.assert_array_equal(jac[5:], np.zeros((2, 7)))


def _xi_rate(model: SmaModel, mem: PhaseMemory, sigma: float, temp: float,
             dsigma: float, dtemp: float) -> float:
    """Return xi' along the motion: the branch's curve differenced along (sigma', T')."""
    h = 1e-6                                               # s
    ahead = model.xi(sigma + dsigma * h, temp + dtemp * h, mem.copy())[0]
    behind = model.xi(sigma - dsigma * h, temp - dtemp * h, mem.copy())[0]
    return (ahead - behind) / (2.0 * h)


@pytest.mark.parametrize('name,x,volts,mem,in_band', _jacobian_cases(),
                         ids=[c[0] for c in _jacobian_cases()])
def test_plant_rates_satisfy_eqs_1_3_and_6(name, x, volts, mem, in_band):
    """
    The plant's rates solve the model's equations, written out here from the parameters.

    Eq. 1 (arm), eq. 6 (heat) and eq. 3 in its implicit form sigma' = D eps' + Theta T'
    + Omega xi', with xi' from a difference of the kinetics along the motion: the code
    solves eq. 3 for sigma' in closed form, this checks that the solution satisfies it.
    """
    model = SmaModel(PARAMS)
    xi = model.xi(x[2], x[3], mem)[0]
    rates = model.derivatives(*x, volts, mem.copy())
    dxi = _xi_rate(model, mem, x[2], x[3], rates[2], rates[3])
    if in_band:
        assert abs(dxi) > 1e-3                            # the wire is transforming
    else:
        assert dxi == 0.0
    _assert_eqs_1_3_6(x, volts, xi, rates, dxi)


def _assert_eqs_1_3_6(x, volts: float, xi: float, rates, dxi: float) -> None:
    """Assert (theta', omega', sigma', T') solve eqs. 1, 3 and 6 at x with xi and xi'."""
    a, w = PARAMS.arm, PARAMS.wire
    k = wire_constants()
    theta, omega, sigma, temp = x
    dtheta, domega, dsigma, dtemp = rates[:4]
    torque = k['k_sigma'] * sigma - load_torque(theta) - a.damping * omega
    assert dtheta == omega
    assert domega == pytest.approx(torque / a.inertia, rel=1e-12)
    h = w.h0 + w.h2 * temp ** 2
    assert dtemp == pytest.approx(
        (volts ** 2 / k['R'] - h * k['Ac'] * (temp - w.ambient_temperature)) / k['mcp'],
        rel=1e-12)
    modulus = w.modulus_austenite + xi * (w.modulus_martensite - w.modulus_austenite)
    eps_rate = -k['strain_per_rad'] * omega
    rhs = (modulus * eps_rate + w.thermal_coefficient * dtemp
           - w.max_recoverable_strain * modulus * dxi)
    assert dsigma == pytest.approx(rhs, rel=1e-5, abs=1e-3)   # Pa/s; xi' by differences


@pytest.mark.parametrize('name,x,volts,mem,in_band', _jacobian_cases(),
                         ids=[c[0] for c in _jacobian_cases()])
def test_estimator_form_on_the_curve_adds_the_kinetics_rate(name, x, volts, mem, in_band):
    """
    With xi = xi(sigma, T) on the branch, derivatives_xi gives the plant's eqs. and xi'.

    xi' is computed here by the chain rule along the motion (:func:`_xi_rate`).
    """
    model = SmaModel(PARAMS)
    xi = model.xi(x[2], x[3], mem)[0]
    rates = model.derivatives_xi(*x, xi, volts, mem.copy())
    assert len(rates) == 5
    _assert_eqs_1_3_6(x, volts, xi, rates, rates[4])
    chain = _xi_rate(model, mem, x[2], x[3], rates[2], rates[3])
    if in_band:
        assert abs(chain) > 1e-3                           # the wire is transforming
    else:
        assert chain == 0.0
    assert rates[4] == pytest.approx(chain, rel=1e-6, abs=1e-12)


def test_ekf_kernel_refuses_too_small_scratch():
    """A (4, n, n) scratch is refused: numba does not bounds-check, it would overrun."""
    from sma_levitation_ros.sma import kernels
    model = SmaModel(PARAMS)
    mem = PhaseMemory()
    n = kernels.N_EKF
    x = np.array([0.1, 0.0, 1.7e8, 30.0, 1.0, 0.0, 0.0])
    with pytest.raises(ValueError, match=r'work must have shape \(5, N_EKF, N_EKF\)'):
        kernels.ekf_predict(model.c, mem.array, x, np.eye(n), np.zeros(n), 0.0, 1.0, 1e-3,
                            1, np.zeros((4, n, n)))
    assert kernels.ekf_predict(model.c, mem.array, x, np.eye(n), np.zeros(n), 0.0, 1.0,
                               1e-3, 1, np.zeros((5, n, n)))

# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Plate controllers and closed loop: modal LQR against the 1-DOF baseline.

On the five-mode plant (the controllers' own design model): linear checks (observer
convergence, closed-loop stability, the stationary gap std of the linear loop by the
discrete Lyapunov equation) and 20 s nonlinear runs with the shipped disturbance and
noise seeds: no touchdown; with the plate bent to 7 deg the 1-DOF loop shows a spectrum
peak near the first elastic mode that the modal LQR lowers by >= 6 dB, and the modal
LQR gives the smaller gap std at sensor 1. On the shipped shell plant (modes the
controllers do not know): both levitate 20 s, the runs follow the linear theory, and
the modal LQR with its shipped design (heavier weights and design force noise than the
1-DOF's) gives the smaller std at sensor 1, flat and bent; with the 1-DOF's weights and
noise levels its linear loop is unstable near 5 deg.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

import pytest

from scipy.linalg import solve_discrete_lyapunov

from sma_levitation_ros.levitation import closed_loop as cl
from sma_levitation_ros.levitation.config import PlateConfig
from sma_levitation_ros.levitation.controllers import modal_lqr, one_dof
from sma_levitation_ros.levitation.lqrd import c2d_zoh
from sma_levitation_ros.levitation.model import ModelError, PlateModel
from sma_levitation_ros.params import replace_flat

SHELL = PlateConfig()
#: the five-mode plant: the plant the controllers are designed for
CFG = PlateConfig(sim=replace_flat(SHELL.sim, {'model.kind': 'five-mode'}),
                  modal_lqr=SHELL.modal_lqr, one_dof=SHELL.one_dof)
TILT7 = math.radians(7.0)
DURATION = 20.0


def _runs(cfg):
    out = {}
    for tilt in (0.0, TILT7):
        for ctrl in cl.CONTROLLERS:
            res = cl.simulate(cfg, ctrl, tilt, DURATION)
            out[tilt, ctrl] = (res, cl.score(res, cl.with_tilt(cfg, tilt)))
    return out


@pytest.fixture(scope='module')
def runs():
    return _runs(CFG)


@pytest.fixture(scope='module')
def shell_runs():
    return _runs(SHELL)


def _linear_loop(cfg, controller):
    """
    Close the plant's linear model (ZOH) with the controller's state space.

    Returns (A, B, Cz): inputs [centre force (N), gap noise (5, m), current noise (5, A)].
    """
    sim, ctrl = cl.build(cfg, controller)
    lin = sim.model.linear()
    ts = sim.sample_period
    phi, g = c2d_zoh(lin.a, np.column_stack([lin.b, lin.e_point]), ts)
    gamma, gd = g[:, :5], g[:, 5]
    ac, bc, cc, dc = ctrl.state_space()
    cm = lin.c_measured
    n, nc = 15, ac.shape[0]
    a = np.block([[phi + gamma @ dc @ cm, gamma @ cc], [bc @ cm, ac]])
    b = np.zeros((n + nc, 11))
    b[:n, 0] = gd
    b[:n, 1:] = gamma @ dc
    b[n:, 1:] = bc
    cz = np.zeros((5, n + nc))
    cz[:, :n] = lin.c
    return a, b, cz


def test_observer_recovers_the_state_of_the_linear_plant():
    model = PlateModel(CFG.sim.plate, CFG.sim.units, CFG.sim.magnet)
    lin = model.linear()
    ctrl = modal_lqr(CFG.modal_lqr)
    phi, gamma = c2d_zoh(lin.a, lin.b, ctrl.sample_period)
    rng = np.random.default_rng(4)
    x = rng.standard_normal(15) * np.r_[np.full(5, 1e-4), np.full(5, 1e-3), np.full(5, 1e-3)]
    err0 = None
    for k in range(900):            # the slowest closed-loop pole is about -19 /s
        v = ctrl.update(lin.c_measured @ x).copy()
        err = np.abs(ctrl.x_est - x).max()
        err0 = err if err0 is None else err0
        x = phi @ x + gamma @ v
    assert err < 1e-6 * err0
    assert np.abs(x).max() < 1e-3 * 1e-4          # and the loop regulates it away


@pytest.mark.parametrize('tilt', [0.0, TILT7])
@pytest.mark.parametrize('controller', cl.CONTROLLERS)
def test_linear_closed_loops_are_stable(tilt, controller):
    modes = cl.closed_loop_modes(cl.with_tilt(CFG, tilt), controller)
    assert modes['stable'] and modes['max_abs_z'] < 1.0
    assert 0.0 < modes['elastic_damping'] < 1.0
    # the modal LQR's heavy weights move the bending mode to about 42 Hz flat
    assert 1.0 < modes['elastic_frequency'] < 60.0


def test_modal_lqr_damps_the_elastic_mode_better_when_bent():
    cfg = cl.with_tilt(CFG, TILT7)
    modal = cl.closed_loop_modes(cfg, 'modal-lqr')
    base = cl.closed_loop_modes(cfg, 'one-dof')
    assert base['elastic_damping'] < 0.3 < 0.6 < modal['elastic_damping']


def test_both_loops_levitate_20_s_without_touchdown(runs):
    for (tilt, ctrl), (res, sc) in runs.items():
        assert res['touchdown'] is None, (tilt, ctrl)
        assert sc['touchdowns'] == 0
        assert res['t'][-1] == pytest.approx(DURATION)
        assert set(cl.COLUMNS) <= set(res)
        assert all(np.all(np.isfinite(res[c])) for c in cl.COLUMNS)
        assert sc['min_clearance'] > 3e-3          # gaps stay within 5 +- 0.5 mm
        assert res['saturated_samples'] == 0


def test_simulated_std_matches_the_linear_theory(runs):
    s = CFG.sim
    noise = np.r_[s.disturbance.force_std, np.full(5, s.sensor.gap_noise_std),
                  np.full(5, s.sensor.current_noise_std)]
    for ctrl in cl.CONTROLLERS:
        a, b, cz = _linear_loop(CFG, ctrl)
        bn = b * noise
        p = solve_discrete_lyapunov(a, bn @ bn.T)
        std_lin = np.sqrt(np.diag(cz @ p @ cz.T))
        std_sim = runs[0.0, ctrl][1]['std']
        # 18 s of data: the sample std is within about 10 % of the stationary value
        assert std_sim == pytest.approx(std_lin, rel=0.15)
        # the package's stationary std, against the nonlinear simulation at both tilts
        for tilt in (0.0, TILT7):
            assert runs[tilt, ctrl][1]['std'] == pytest.approx(
                cl.linear_gap_std(cl.with_tilt(CFG, tilt), ctrl), rel=0.15), (tilt, ctrl)


def test_bent_plate_one_dof_peak_is_lowered_by_the_modal_lqr(runs):
    base = runs[TILT7, 'one-dof'][1]
    modal = runs[TILT7, 'modal-lqr'][1]
    lo, hi = base['band']
    assert lo < 4.14 < hi
    assert 20.0 * math.log10(base['peak'] / modal['peak']) >= 6.0
    assert 20.0 * math.log10(base['elastic_amplitude'] / modal['elastic_amplitude']) >= 6.0
    assert modal['std'][0] < base['std'][0]
    # the 1-DOF peak is a resonance of the elastic mode: its linear closed-loop pole
    # is lightly damped and its half-power band (f (1 +- zeta)) reaches the scored band
    el = cl.closed_loop_modes(cl.with_tilt(CFG, TILT7), 'one-dof')
    f_el, zeta = el['elastic_frequency'], el['elastic_damping']
    assert zeta < 0.3 and f_el * (1 - zeta) < hi and f_el * (1 + zeta) > lo
    # the run's own resonance: an interior maximum of its spectrum in the band, within a
    # resolution bin (0.5 Hz) or two of the linear loop's, and above the modal LQR there
    assert base['resonance_kind'] == 'interior maximum'
    assert lo < base['resonance_frequency'] < hi
    f, amp = cl.amplitude_spectrum(modal_run_z1(runs), 1e-3, 2.0)
    assert 20 * math.log10(base['resonance'] / cl.spectrum_at(
        f, amp, base['resonance_frequency'], 2.0)) >= 6.0


def modal_run_z1(runs):
    res = runs[TILT7, 'modal-lqr'][0]
    return res['z1'][res['t'] >= 2.0]


def test_elastic_pole_is_the_resonance_of_the_frequency_response():
    # independent of the eigen-analysis: the bent 1-DOF loop's frequency response from a
    # load shaped as the first bending mode to the bending coordinate, by linear solves
    # of (z I - A) X = B, peaks at f sqrt(1 - 2 zeta^2), half-power width about 2 zeta f
    cfg = cl.with_tilt(CFG, TILT7)
    loop = cl.linear_closed_loop(cfg, 'one-dof')
    modes = cl.closed_loop_modes(cfg, 'one-dof', loop)
    f_n, zeta = modes['elastic_frequency'], modes['elastic_damping']
    lin = loop.model.linear()
    m = loop.model.count
    load = np.zeros(lin.a.shape[0])
    load[m + 4] = 1.0 / loop.model.mass[4]
    _, g = c2d_zoh(lin.a, load[:, None], loop.sample_period)
    b = np.zeros(loop.a.shape[0])
    b[:lin.a.shape[0]] = g[:, 0]
    c = np.zeros(loop.a.shape[0])
    c[4] = 1.0
    freqs = np.linspace(1.0, 15.0, 1401)
    eye = np.eye(loop.a.shape[0])
    mag = np.array([abs(c @ np.linalg.solve(np.exp(2j * math.pi * fk * loop.sample_period)
                                            * eye - loop.a, b)) for fk in freqs])
    k = int(np.argmax(mag))
    assert freqs[k] == pytest.approx(f_n * math.sqrt(1 - 2 * zeta ** 2), rel=0.05)
    half = freqs[mag >= mag[k] / math.sqrt(2.0)]
    assert (half[-1] - half[0]) / f_n == pytest.approx(2 * zeta, rel=0.2)


def test_flat_plate_modal_lqr_is_better_too(runs):
    # flat, the 1-DOF bending mode is well damped (no resonance in the band), but its
    # response at the elastic frequency is still clearly above the modal LQR's
    base = runs[0.0, 'one-dof'][1]
    modal = runs[0.0, 'modal-lqr'][1]
    assert base['elastic_damping'] > 0.5
    assert 20.0 * math.log10(base['elastic_amplitude'] / modal['elastic_amplitude']) >= 3.0
    assert modal['std'][0] < base['std'][0]


@pytest.mark.parametrize('controller', cl.CONTROLLERS)
def test_linear_spectrum_integrates_to_the_stationary_variance(controller):
    # Parseval: the expected Welch amplitude spectrum, turned back into a density and
    # integrated to the Nyquist frequency, is the Lyapunov variance of the linear loop
    cfg = cl.with_tilt(CFG, TILT7)
    loop = cl.linear_closed_loop(cfg, controller)
    var = cl.linear_gap_std(cfg, controller, loop=loop)[0] ** 2
    ts, segment = loop.sample_period, 2.0
    f = np.linspace(0.0, 0.5 / ts * (1 - 1e-9), 100001)
    amp = cl.linear_amplitude_spectrum(cfg, controller, f, segment, loop=loop)
    win = np.hanning(int(round(segment / ts)))
    psd = amp ** 2 * win.sum() ** 2 / (4.0 * np.sum(win ** 2))
    assert 2.0 * np.trapezoid(psd, f) * ts == pytest.approx(var, rel=1e-3)
    with pytest.raises(ValueError, match='frequencies'):
        cl.linear_amplitude_spectrum(cfg, controller, [600.0], segment)
    with pytest.raises(ValueError, match='unstable'):
        cl.linear_gap_std(cfg, controller, loop=dataclasses.replace(loop, a=1.01 * np.eye(
            loop.a.shape[0])))


def test_measured_spectra_follow_the_linear_loop(runs):
    # the nonlinear runs' Welch spectra scatter around the linear loop's expectation;
    # over a few-hertz band the 18 s of data average to within about 15 %
    for (tilt, ctrl), (res, _) in runs.items():
        cfg = cl.with_tilt(CFG, tilt)
        z = res['z1'][res['t'] >= 2.0]
        f, amp = cl.amplitude_spectrum(z, res['sample_period'], 2.0)
        for lo, hi in ((0.5, 2.5), (2.9, 5.4), (5.5, 10.0), (10.0, 20.0)):
            sel = (f >= lo) & (f <= hi)
            lin = cl.linear_amplitude_spectrum(cfg, ctrl, f[sel], 2.0)
            ratio = np.sqrt(np.mean(amp[sel] ** 2) / np.mean(lin ** 2))
            assert ratio == pytest.approx(1.0, abs=0.25), (tilt, ctrl, lo, hi)


def test_amplitude_spectrum_scaling():
    ts = 1e-3
    t = np.arange(20000) * ts
    x = 3e-6 * np.sin(2 * math.pi * 4.25 * t)
    f, amp = cl.amplitude_spectrum(x, ts, 2.0)
    k = int(np.argmax(amp))
    assert f[k] == pytest.approx(4.25, abs=0.5)
    assert amp[k] == pytest.approx(3e-6, rel=0.2)


def test_voltage_limits_are_respected():
    tight = PlateConfig(
        sim=replace_flat(CFG.sim, {'amplifier.max_voltage': 7.7,
                                   'disturbance.force_std': 1.0}),
        modal_lqr=replace_flat(CFG.modal_lqr, {'max_voltage': 7.7}),
        one_dof=replace_flat(CFG.one_dof, {'max_voltage': 7.7}))
    res = cl.simulate(tight, 'modal-lqr', 0.0, 1.0)
    bias = PlateModel(CFG.sim.plate, CFG.sim.units, CFG.sim.magnet).op.bias_voltage
    for n in range(5):
        total = res[f'v{n + 1}'] + bias[n]
        assert np.all(np.abs(total) <= 7.7 + 1e-12)
    assert res['saturated_samples'] > 0
    assert all(np.all(np.isfinite(res[c])) for c in cl.COLUMNS)


def test_runs_are_deterministic_and_seeded():
    a = cl.simulate(CFG, 'one-dof', 0.0, 0.5)
    b = cl.simulate(CFG, 'one-dof', 0.0, 0.5)
    assert np.array_equal(a['z1'], b['z1']) and np.array_equal(a['v5'], b['v5'])
    other = PlateConfig(sim=replace_flat(CFG.sim, {'disturbance.seed': 99}),
                        modal_lqr=CFG.modal_lqr, one_dof=CFG.one_dof)
    c = cl.simulate(other, 'one-dof', 0.0, 0.5)
    assert not np.array_equal(a['z1'], c['z1'])


def test_both_loops_levitate_the_shell_plate(shell_runs):
    for (tilt, ctrl), (res, sc) in shell_runs.items():
        assert res['touchdown'] is None, (tilt, ctrl)
        assert res['t'][-1] == pytest.approx(DURATION)
        assert sc['min_clearance'] > 3e-3 and res['saturated_samples'] == 0
        # the nonlinear run follows the linear loop of the shell plant (18 s of data)
        assert sc['std'] == pytest.approx(
            cl.linear_gap_std(cl.with_tilt(SHELL, tilt), ctrl), rel=0.15), (tilt, ctrl)
    # modes the design models do not have: the shipped modal LQR is still the better
    # loop, by more than the runs' scatter (15 %), and bent it does better than flat
    for tilt in (0.0, TILT7):
        base, modal = shell_runs[tilt, 'one-dof'][1], shell_runs[tilt, 'modal-lqr'][1]
        assert modal['std'][0] < 0.8 * base['std'][0], tilt
    assert shell_runs[TILT7, 'modal-lqr'][1]['std'][0] < 0.8 * shell_runs[
        0.0, 'modal-lqr'][1]['std'][0]


def _shell_linear_std(cfg, ctrl, deg):
    """Stationary std at sensor 1 of the shell plant's linear loop (m), None if unstable."""
    c = cl.with_tilt(cfg, math.radians(deg))
    loop = cl.linear_closed_loop(c, ctrl)
    if not cl.closed_loop_modes(c, ctrl, loop)['stable']:
        return None
    return float(cl.linear_gap_std(c, ctrl, loop)[0])


def test_shipped_modal_lqr_beats_the_1dof_on_the_shell_plant_at_every_tilt():
    # linear loops of the shell plant (16 modes the design does not all know): the
    # shipped modal LQR is stable at the seed's tilts and where the 1-DOF-weighted design
    # is not (near flat, where the held plate buckles, and 4.7..5 deg), below the
    # 1-DOF loop's std at each
    for deg in (0.0, 0.25, 2.0, 4.0, 4.85, 5.0, 6.0, 7.0, 8.0, 8.5):
        base = _shell_linear_std(SHELL, 'one-dof', deg)
        modal = _shell_linear_std(SHELL, 'modal-lqr', deg)
        assert base is not None and modal is not None, deg
        assert modal < base, deg


def test_the_modal_lqr_design_parameters_act():
    # the same 15-state design with the 1-DOF loop's weights and observer noise levels:
    # a closed-loop mode near 44 Hz grows at 4.85 deg (spillover of the bent plate's
    # modes above the five-mode model); the shipped observer noise alone stabilises it
    like_one_dof = {'lqr.q': SHELL.one_dof.lqr.q, 'lqr.q_s': SHELL.one_dof.lqr.q_s,
                    'observer.force_std': SHELL.one_dof.observer.force_std}
    assert SHELL.modal_lqr.observer.force_std > 10 * SHELL.one_dof.observer.force_std
    old = PlateConfig(sim=SHELL.sim, modal_lqr=replace_flat(SHELL.modal_lqr, like_one_dof),
                      one_dof=SHELL.one_dof)
    c = cl.with_tilt(old, math.radians(4.85))
    modes = cl.closed_loop_modes(c, 'modal-lqr')
    assert not modes['stable']
    p = modes['poles'][int(np.argmax(modes['poles'].real))]
    assert 40.0 < abs(p.imag) / (2 * math.pi) < 50.0
    noise = PlateConfig(sim=SHELL.sim, modal_lqr=replace_flat(old.modal_lqr, {
        'observer.force_std': SHELL.modal_lqr.observer.force_std}), one_dof=SHELL.one_dof)
    assert _shell_linear_std(noise, 'modal-lqr', 4.85) is not None


def test_one_dof_units_carry_their_static_share():
    ctrl = one_dof(CFG.one_dof)
    assert ctrl.gain.shape == (5, 15)
    # block structure: unit n uses only its own gap, velocity and current
    for n in range(5):
        own = [n, 5 + n, 10 + n]
        others = [j for j in range(15) if j not in own]
        assert np.all(ctrl.gain[n, others] == 0.0)


def test_no_equilibrium_past_the_natural_deflection_angle():
    with pytest.raises(ModelError):
        cl.simulate(CFG, 'modal-lqr', math.radians(10.0), 0.1)
    reason = cl.try_simulate(CFG, 'one-dof', math.radians(10.0), 0.1)
    assert isinstance(reason, str) and 'natural deflection angle 8.53 deg' in reason
    with pytest.raises(ValueError):
        cl.simulate(CFG, 'pid', 0.0, 0.1)

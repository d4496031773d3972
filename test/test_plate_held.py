# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Late commands held by the amplifiers: the core engine's held samples and their theory.

A real-time loop that misses a deadline leaves the amplifiers on the previous command.
``simulate(hold_probability=p)`` replays that in the core engine, deterministically;
``linear_held_gap_std`` gives the stationary gap std of the linear loop with each
command held with probability p (the covariance of a switched linear system). The two are
independent (a compiled nonlinear RK4 run against a linear fixed point) and must agree;
with p = 0 the theory is the discrete Lyapunov solution. The design that meets the
bending targets in the core engine with the sensors' noise levels in its observer (the
design of 0ded862) loses its small std as soon as a few commands are held, as it did in
real time; the shipped design, whose observer assumes more gap and voltage noise, keeps it.
"""

from __future__ import annotations

import math

import numpy as np

import pytest

from sma_levitation_ros.levitation import closed_loop as cl
from sma_levitation_ros.levitation.config import PlateConfig
from sma_levitation_ros.params import replace_flat

SHELL = PlateConfig()
FIVE = PlateConfig(sim=replace_flat(SHELL.sim, {'model.kind': 'five-mode'}),
                   modal_lqr=SHELL.modal_lqr, one_dof=SHELL.one_dof)
#: the shipped modal LQR weights with the sensors' noise levels in the observer: it meets
#: the bending targets in the core engine only
FAST = {'lqr.q': 7e7, 'lqr.q_s': 2e5, 'observer.force_std': 5.0, 'observer.gap_std': 1e-6,
        'observer.voltage_std': 0.01}


def _with_modal(cfg: PlateConfig, changes: dict) -> PlateConfig:
    return PlateConfig(sim=cfg.sim, modal_lqr=replace_flat(cfg.modal_lqr, changes),
                       one_dof=cfg.one_dof)


def _run_std(cfg, ctrl, p, seed=3):
    res = cl.simulate(cfg, ctrl, None, 20.0, hold_probability=p, hold_seed=seed)
    assert res['touchdown'] is None
    return cl.score(res, cfg)['std'], res


@pytest.mark.parametrize('cfg, ctrl', [(FIVE, 'modal-lqr'), (FIVE, 'one-dof'),
                                       (SHELL, 'modal-lqr')])
def test_held_theory_without_holds_is_the_lyapunov_solution(cfg, ctrl):
    loop = cl.linear_closed_loop(cfg, ctrl)
    assert cl.linear_held_gap_std(cfg, ctrl, 0.0, loop) == pytest.approx(
        cl.linear_gap_std(cfg, ctrl, loop), rel=1e-9)


@pytest.mark.parametrize('cfg, ctrl, changes, p', [
    (FIVE, 'modal-lqr', {}, 0.1),
    (SHELL, 'one-dof', {}, 0.1),
    (SHELL, 'modal-lqr', FAST, 0.05),
])
def test_core_engine_with_held_commands_follows_the_held_theory(cfg, ctrl, changes, p):
    cfg = _with_modal(cfg, changes)
    std, res = _run_std(cfg, ctrl, p)
    n = res['t'].size
    # the draw holds about p of the samples (binomial, 5 sigma)
    assert abs(res['held_samples'] - p * n) < 5.0 * math.sqrt(n * p * (1.0 - p))
    theory = cl.linear_held_gap_std(cfg, ctrl, p)
    # 18 s of data: the estimate scatters by up to 10 % (two seeds measured), the
    # nonlinearity adds a little, most at the lightly loaded centre unit
    assert std[:4] == pytest.approx(theory[:4], rel=0.15)
    assert std[4] == pytest.approx(theory[4], rel=0.2)
    # and the holds matter at the corners: they raise the std by more than that
    assert np.all(std[:4] > 1.2 * cl.linear_gap_std(cfg, ctrl)[:4])


def test_the_shipped_observer_tolerates_held_commands_the_sensor_noise_one_does_not():
    # 5 % of the commands held: the shipped design's std at sensor 1 (flat shell plate)
    # rises less than 3x and stays below 10 um; with the sensors' noise levels in its
    # observer the same weights rise more than 10x, and at 50 % that loop has no
    # stationary std at all (not mean-square stable)
    shipped = cl.linear_held_gap_std(SHELL, 'modal-lqr', 0.05)[0]
    assert shipped < min(3.0 * cl.linear_gap_std(SHELL, 'modal-lqr')[0], 10e-6)
    fast = _with_modal(SHELL, FAST)
    assert cl.linear_held_gap_std(fast, 'modal-lqr', 0.05)[0] > 10.0 * cl.linear_gap_std(
        fast, 'modal-lqr')[0]
    with pytest.raises(ValueError, match='not mean-square stable'):
        cl.linear_held_gap_std(fast, 'modal-lqr', 0.5)


def test_held_samples_are_seeded_and_zero_holds_change_nothing():
    a = cl.simulate(FIVE, 'one-dof', None, 1.0, hold_probability=0.2, hold_seed=1)
    b = cl.simulate(FIVE, 'one-dof', None, 1.0, hold_probability=0.2, hold_seed=1)
    c = cl.simulate(FIVE, 'one-dof', None, 1.0, hold_probability=0.2, hold_seed=2)
    base = cl.simulate(FIVE, 'one-dof', None, 1.0)
    assert np.array_equal(a['z1'], b['z1']) and not np.array_equal(a['z1'], c['z1'])
    assert base['held_samples'] == 0 and a['held_samples'] > 0
    # a held sample applies the previous sample's voltages
    v = np.stack([a[f'v{n}'] for n in range(1, 6)], axis=1)
    repeats = np.count_nonzero(np.all(v[1:] == v[:-1], axis=1))
    assert repeats >= a['held_samples'] - 1


@pytest.mark.parametrize('p', [-0.1, 1.0, math.nan])
def test_hold_probability_outside_0_1_is_refused(p):
    with pytest.raises(ValueError, match='hold_probability'):
        cl.simulate(FIVE, 'one-dof', None, 0.1, hold_probability=p)
    with pytest.raises(ValueError, match='hold_probability'):
        cl.linear_held_gap_std(FIVE, 'one-dof', p)

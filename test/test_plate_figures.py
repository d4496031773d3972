# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
`sma-levitation figures plate`: every figure written, and the physics in figures.json.

A reduced run (4 s per closed loop, the seed's Fig. 9 tilts, a 2 x 1 weight grid and a
four-tilt grid for the modal-frequency and tilt-effect figures): short, so only what
2 s of scored data settles firmly is asserted on the runs (std ordering, statuses); the
spectral claims are checked on the linear loops, which do not depend on duration.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

import pytest

from sma_levitation_ros.cli import main
from sma_levitation_ros.levitation import figures as pf, report
from sma_levitation_ros.levitation.config import PlateConfig

PNG_MAGIC = b'\x89PNG\r\n\x1a\n'
DURATION = 4.0
GRID = (0.0, 0.5, 4.0, 7.0)
DESIGN_TILTS = (0.0, 4.85, 7.0)


@pytest.fixture(scope='module')
def figures(tmp_path_factory):
    out = tmp_path_factory.mktemp('plate_figures') / 'out'
    mp = pytest.MonkeyPatch()
    mp.setattr(pf, 'SWEEP_Q', (1e5, 1e7))         # the CLI uses the module's grids
    mp.setattr(pf, 'SWEEP_Q_S', (1e3,))
    mp.setattr(pf, 'STD_TILTS_DEG', (0.0, 5.0, 7.0, 10.0))
    mp.setattr(pf, 'GRID_TILTS_DEG', GRID)
    mp.setattr(pf, 'CUTOFFS_HZ', (20.0, 100.0))
    mp.setattr(pf, 'CUTOFF_TILTS_DEG', (7.0,))
    mp.setattr(pf, 'DESIGN_Q', (5e6, 7e7))
    mp.setattr(pf, 'DESIGN_Q_S', (1e3,))
    mp.setattr(pf, 'DESIGN_FORCE_STD', (0.2,))
    mp.setattr(pf, 'DESIGN_TILTS_DEG', DESIGN_TILTS)
    mp.setattr(pf, 'DESIGN_CUTOFFS_HZ', (30.0, 40.0))
    mp.setattr(pf, 'DESIGN_LEVERS', ({'observer.force_std': 5.0},))
    # each run's run.png is test_plate_cli's; here it would only cost time
    mp.setattr(report, 'plot_run', lambda *args, **kw: None)
    try:
        assert main(['figures', 'plate', '--duration', str(DURATION), '--out', str(out)]) == 0
    finally:
        mp.undo()
    return out, json.loads((out / 'figures.json').read_text(),
                           parse_constant=lambda c: pytest.fail(f'non-JSON {c}'))


def test_every_figure_and_run_is_written(figures):
    out, result = figures
    assert set(pf.FIGURES) <= set(result)
    for name in pf.FIGURES:
        data = (out / f'{name}.png').read_bytes()
        assert result[name]['path'] == str(out / f'{name}.png')
        assert data[:8] == PNG_MAGIC and len(data) > 10_000, name
    assert result['settings']['duration_s'] == DURATION
    assert result['settings']['plants'] == ['shell', 'five-mode']
    for plant, curves in result['fig09_std_vs_tilt']['plants'].items():
        for rows in curves.values():
            for row in rows:
                if row['status'] == 'ok':
                    assert Path(row['run']).parent == out / 'runs' / plant
                    report = json.loads((Path(row['run']) / 'report.json').read_text())
                    assert report['std_m'][0] * 1e6 == pytest.approx(row['std_um'])
                    assert report['plant'] == plant


def test_std_against_tilt(figures):
    fig9 = figures[1]['fig09_std_vs_tilt']
    assert fig9['tilts_deg'] == [0.0, 5.0, 7.0, 10.0]
    natural = fig9['natural_deflection_angle_deg']
    assert 7.0 < natural < 10.0
    assert fig9['curves'] == fig9['plants']['shell']        # the configured plant first
    std = {}
    for plant, curves in fig9['plants'].items():
        for ctrl, rows in curves.items():
            assert [r['tilt_deg'] for r in rows] == fig9['tilts_deg']
            for r in rows:
                if r['tilt_deg'] > natural:            # past it nothing can levitate
                    assert r['status'] == 'no equilibrium' and 'std_um' not in r
                    assert 'natural deflection angle' in r['reason']
                elif r['status'] == 'ok':
                    assert math.isfinite(r['std_um']) and 0.0 < r['std_um'] < 100.0
                    std[plant, ctrl, r['tilt_deg']] = r['std_um']
                else:                                  # a touchdown carries no std
                    assert r['status'] == 'touchdown' and 'std_um' not in r
                    assert r['touchdown']['time'] < DURATION
    # the five-mode plant: the modal LQR the better at every tilt, both rise with tilt
    for deg in (0.0, 5.0, 7.0):
        assert std['five-mode', 'modal-lqr', deg] < std['five-mode', 'one-dof', deg]
    assert std['five-mode', 'one-dof', 7.0] > std['five-mode', 'one-dof', 0.0]
    # the shell plate: the modal LQR worst flat, lower bent, and the better loop
    assert std['shell', 'modal-lqr', 7.0] < 0.8 * std['shell', 'modal-lqr', 0.0]
    for deg in (0.0, 5.0, 7.0):
        assert std['shell', 'modal-lqr', deg] < std['shell', 'one-dof', deg]


def test_spectra_and_summary(figures):
    result = figures[1]
    summary = result['summary']
    assert set(summary) == {'shell', 'five-mode'}
    # seed plant, bent: the 1-DOF resonance inside the band, >= 6 dB over the modal LQR
    bent = summary['five-mode']['tilt7']
    base = bent['one-dof']
    assert base['linear_model_elastic_damping'] < 0.3 < bent['modal-lqr'][
        'linear_model_elastic_damping']
    assert bent['linear_peak_reduction_dB'] >= 6.0
    # flat, the 1-DOF loop has no resonance in the band on the seed plant (linear)
    flat = result['elastic_mode']['by_tilt'][0]
    assert flat['tilt_deg'] == 0.0 and not flat['one-dof']['linear_peak_is_resonance']
    # the figure of the configured plant says the same numbers as the summary
    fig8 = result['fig08_spectrum_tilt7']
    assert fig8['plant'] == 'shell'
    assert fig8['resonance_reduction_dB'] == pytest.approx(
        summary['shell']['tilt7']['resonance_reduction_dB'])
    for row in (fig8['curves']['one-dof'], fig8['curves']['modal-lqr']):
        lo, hi = fig8['band_Hz']
        if row['resonance_kind'] == 'interior maximum':
            assert lo < row['resonance_frequency_Hz'] < hi
        assert len(row['frequency_Hz']) == len(row['amplitude_um'])
        assert len(fig8['linear_frequency_Hz']) == len(row['linear_amplitude_um'])


def test_elastic_mode_and_the_1dof_design_masses(figures):
    em = figures[1]['elastic_mode']
    ok = [r for r in em['by_tilt'] if r['status'] == 'ok']
    assert [r['tilt_deg'] for r in ok] == [0.0, 5.0, 7.0]
    plate_mass = PlateConfig().sim.plate.density * 0.8 * 0.6 * 0.27e-3
    zeta_1dof = []
    for r in ok:
        # the static shares carry the whole weight, whatever the bend
        assert sum(r['design_mass_kg']) == pytest.approx(plate_mass, rel=1e-9)
        assert r['modal-lqr']['elastic_damping'] > r['one-dof']['elastic_damping']
        zeta_1dof.append(r['one-dof']['elastic_damping'])
    assert zeta_1dof == sorted(zeta_1dof, reverse=True)     # bending makes it worse
    flat, bent = ok[0], ok[-1]
    for d, m in zip(flat['design_mass_kg'], flat['dynamic_mass_kg']):
        assert d == pytest.approx(m, rel=0.15)               # flat: the lumped model fits
    assert bent['design_mass_kg'][4] < 0.5 * bent['dynamic_mass_kg'][4]
    # the magnets' negative stiffness exceeds the plate's on the bending coordinate: the
    # loops, not the plate, place that mode
    for r in ok:
        assert r['bending_magnet_stiffness_N_per_m'] > r['bending_plate_stiffness_N_per_m']
    assert bent['static_force_N'][4] < flat['static_force_N'][4]
    cases = em['weights']['cases']
    assert {(c['tilt_deg'], c['q'], c['q_s']) for c in cases} == {
        (t, q, 1e3) for t in (0.0, 7.0) for q in (1e5, 1e7)}
    for c in cases:
        assert c['one-dof']['stable'] and c['modal-lqr']['stable']
        if c['tilt_deg'] == 0.0:
            assert not c['one-dof']['linear_peak_is_resonance']


def test_modal_frequencies_against_tilt(figures):
    mf = figures[1]['modal_frequencies']
    assert mf['tilts_deg'] == list(GRID)
    lin = {r['tilt_deg']: r for r in mf['kirchhoff']}
    shell = {r['tilt_deg']: r for r in mf['shell']}
    assert all(r['status'] == 'ok' for r in mf['kirchhoff'] + mf['shell'])
    # a linear plate's frequencies do not depend on its bend; its x-bending is 2.2 Hz
    for deg in GRID:
        assert lin[deg]['frequencies_Hz'] == pytest.approx(lin[0.0]['frequencies_Hz'],
                                                           rel=1e-9)
        assert lin[deg]['x_bending_Hz'] == pytest.approx(2.22, abs=0.01)
    # the shell's x-bending: unstable alone flat, 4x stiffer than flat when bent 7 deg
    assert shell[0.0]['x_bending_Hz'] < 0.0
    assert shell[7.0]['x_bending_Hz'] > 4.0 * lin[7.0]['x_bending_Hz']
    assert shell[0.5]['buckled'] and not shell[0.0]['buckled'] and not shell[7.0]['buckled']
    assert mf['five-mode'] == pytest.approx([1.97, 4.14], abs=0.01)


def test_tilt_effects(figures):
    te = figures[1]['tilt_effects']
    rows = te['by_tilt']
    assert [r['tilt_deg'] for r in rows] == list(GRID)
    cfg = PlateConfig().sim
    weight = cfg.plate.density * 0.8 * 0.6 * 0.27e-3 * cfg.plate.gravity
    for r in rows:
        cos_t = math.cos(math.radians(r['tilt_deg']))
        for kind in ('five-mode', 'kirchhoff', 'shell'):
            f = np.array(r['force_N'][kind])
            # vertical balance: the tilted outer units' axial forces and the centre's
            assert f[:4].sum() * cos_t + f[4] == pytest.approx(weight, rel=1e-9)
        assert r['held_stiffness_N_per_m'] > 0.0
    # the bend unloads the centre unit on every plant
    for kind in ('five-mode', 'shell'):
        centre = [r['force_N'][kind][4] for r in rows if r['tilt_deg'] >= 0.5]
        assert centre == sorted(centre, reverse=True), kind
    # the five-mode plant's linear std rises with tilt for both loops
    for ctrl in ('one-dof', 'modal-lqr'):
        std = [r['linear_std_um']['five-mode'][ctrl] for r in rows]
        assert std == sorted(std), ctrl
        # simulated Fig. 9 points (2 s scored) on the linear curve of their plant
        for p in te['simulated_std_um']['five-mode'][ctrl]:
            if p['tilt_deg'] in GRID:
                lin = rows[GRID.index(p['tilt_deg'])]['linear_std_um']['five-mode'][ctrl]
                assert p['std_um'] == pytest.approx(lin, rel=0.35), (ctrl, p)


def test_bad_durations_are_refused(tmp_path, capsys):
    with pytest.raises(ValueError, match='settle_time'):
        pf.make_plate_figures(PlateConfig(), tmp_path / 'a', duration=3.0)
    with pytest.raises(ValueError, match='sweep_q'):
        pf.make_plate_figures(PlateConfig(), tmp_path / 'b', sweep_q=())
    out = tmp_path / 'never'
    assert main(['figures', 'plate', '--duration', '3', '--out', str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and 'shorter than the settle time' in err
    assert not out.exists()


def test_more_plate_modes_destabilise_both_controllers(figures):
    sweep = {r['max_frequency_Hz']: r for r in figures[1]['tilt_effects']['max_frequency_sweep']}
    assert set(sweep) == {20.0, 100.0}
    few, many = sweep[20.0], sweep[100.0]
    assert few['modes'] < many['modes']
    # the bent plate's modes up to 20 Hz: both loops hold it; up to 100 Hz: neither does,
    # a mode above the loops' band grows (spillover of modes the designs do not know)
    for ctrl in ('one-dof', 'modal-lqr'):
        assert few[ctrl]['std_um'] > 0.0
        assert many[ctrl]['unstable_growth_per_s'] > 0.0
        assert many[ctrl]['unstable_frequency_Hz'] > 40.0


def test_modal_lqr_design_sweep(figures):
    d = figures[1]['modal_lqr_design']
    assert d['tilts_deg'] == list(DESIGN_TILTS)
    keys = [f'{t:g}' for t in DESIGN_TILTS]
    one = d['one_dof_std_um']
    assert all(one[k] > 0.0 for k in keys)
    # the shipped design holds the shell plant with modes up to 30 and 40 Hz, below the
    # 1-DOF loop's std at every tilt of the sweep
    cfg = PlateConfig().modal_lqr
    assert d['shipped']['lqr.q'] == cfg.lqr.q and d['shipped']['lqr.q_s'] == cfg.lqr.q_s
    for row in d['shipped']['by_max_frequency']:
        assert row['stable_at_every_tilt'] and row['below_one_dof_at_every_tilt'], row
    # the 1-DOF's weights and noise levels: unstable at 4.85 deg (a mode near 44 Hz);
    # that design with the shipped observer noise is stable there
    like_one_dof, = [r for r in d['grid'] if r['changes']['lqr.q'] == 5e6]
    assert [u['tilt_deg'] for u in like_one_dof['unstable']] == [4.85]
    assert 40.0 < like_one_dof['unstable'][0]['frequency_Hz'] < 50.0
    assert like_one_dof['std_um']['4.85'] is None
    lever, = d['levers']
    assert lever['changes'] == {**d['one_dof_design'], 'observer.force_std': 5.0}
    assert lever['std_um']['4.85'] is not None and not lever['unstable']

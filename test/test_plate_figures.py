# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
`sma-levitation figures plate`: every figure written, and the physics in figures.json.

A reduced run (4 s per closed loop, a 2 x 1 weight grid): short, so only what 2 s of
scored data settles firmly is asserted on the runs (std ordering at 7 deg, statuses);
the spectral claims are checked on the linear loops, which do not depend on duration.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

import pytest

from sma_levitation_ros.cli import main
from sma_levitation_ros.levitation import figures as pf
from sma_levitation_ros.levitation.config import PlateConfig

PNG_MAGIC = b'\x89PNG\r\n\x1a\n'
DURATION = 4.0


@pytest.fixture(scope='module')
def figures(tmp_path_factory):
    out = tmp_path_factory.mktemp('plate_figures') / 'out'
    mp = pytest.MonkeyPatch()
    mp.setattr(pf, 'SWEEP_Q', (1e5, 1e7))         # the CLI uses the module's grid
    mp.setattr(pf, 'SWEEP_Q_S', (1e3,))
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
    for rows in result['fig09_std_vs_tilt']['curves'].values():
        for row in rows:
            if row['status'] == 'ok':
                assert Path(row['run']).parent == out / 'runs'
                report = json.loads((Path(row['run']) / 'report.json').read_text())
                assert report['std_m'][0] * 1e6 == pytest.approx(row['std_um'])


def test_std_against_tilt(figures):
    fig9 = figures[1]['fig09_std_vs_tilt']
    assert fig9['tilts_deg'] == [0.0, 5.0, 7.0, 10.0]
    natural = fig9['natural_deflection_angle_deg']
    assert 7.0 < natural < 10.0
    std = {}
    for ctrl, rows in fig9['curves'].items():
        assert [r['tilt_deg'] for r in rows] == fig9['tilts_deg']
        for r in rows:
            if r['tilt_deg'] > natural:            # past it nothing can levitate
                assert r['status'] == 'no equilibrium' and 'std_um' not in r
                assert 'natural deflection angle' in r['reason']
            else:
                assert r['status'] == 'ok'
                assert math.isfinite(r['std_um']) and 0.0 < r['std_um'] < 100.0
                std[ctrl, r['tilt_deg']] = r['std_um']
    assert std['modal-lqr', 7.0] < std['one-dof', 7.0]


def test_bent_plate_resonates_with_the_1dof_loop_only(figures):
    result = figures[1]
    bent = result['fig08_spectrum_tilt7']
    base, modal = bent['curves']['one-dof'], bent['curves']['modal-lqr']
    lo, hi = bent['band_Hz']
    assert base['linear_peak_is_resonance'] and lo < base['linear_peak_frequency_Hz'] < hi
    assert bent['linear_peak_reduction_dB'] >= 6.0
    assert base['closed_loop_elastic_damping'] < 0.3 < modal['closed_loop_elastic_damping']
    assert len(base['frequency_Hz']) == len(base['amplitude_um'])
    assert len(bent['linear_frequency_Hz']) == len(base['linear_amplitude_um'])
    # flat, the 1-DOF loop's band maximum is at the band edge: no resonance to lower
    flat = result['fig06_spectrum_tilt0']['curves']['one-dof']
    assert not flat['linear_peak_is_resonance']
    assert flat['closed_loop_elastic_damping'] > 0.5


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


def test_tilt_acts_only_through_the_magnets_operating_point(figures):
    tm = figures[1]['tilt_mechanism']
    natural = tm['natural_deflection_angle_deg']
    rows = tm['by_tilt']
    tilts = [r['tilt_deg'] for r in rows]
    assert len(rows) == pf.TILT_GRID_POINTS and tilts == sorted(tilts)
    assert tilts[0] == 0.0 and tilts[-1] == pytest.approx(natural * pf.TILT_GRID_END)
    cfg = PlateConfig().sim
    weight = cfg.plate.density * 0.8 * 0.6 * 0.27e-3 * cfg.plate.gravity
    flat = rows[0]
    for r in rows:
        f = np.array(r['static_force_N'])
        # vertical balance: the tilted outer units' axial forces and the centre's
        cos_t = math.cos(math.radians(r['tilt_deg']))
        assert f[:4].sum() * cos_t + f[4] == pytest.approx(weight, rel=1e-9)
        # F = k (I/Z)^2 at a fixed gap: k_i = 2 F / I grows as sqrt(F)
        ki = np.array(r['force_gain_N_per_A'])
        assert ki == pytest.approx(np.array(flat['force_gain_N_per_A'])
                                   * np.sqrt(f / np.array(flat['static_force_N'])), rel=1e-9)
        # a linear plate's stiffness does not depend on its static bend
        assert r['bending_plate_stiffness_N_per_m'] == pytest.approx(
            flat['bending_plate_stiffness_N_per_m'], rel=1e-12)
        assert r['bending_magnet_stiffness_N_per_m'] > r['bending_plate_stiffness_N_per_m']
    centre = [r['static_force_N'][4] for r in rows]
    assert centre == sorted(centre, reverse=True) and centre[-1] < 0.05 * centre[0]
    for ctrl in ('one-dof', 'modal-lqr'):
        std = [r['linear_std_um'][ctrl] for r in rows]
        assert None not in std
        assert std == sorted(std) and std[-1] > 3.0 * std[0], ctrl
        # the simulated Fig. 9 points (2 s scored here) follow the linear loop
        for p in tm['simulated_std_um'][ctrl]:
            lin = np.interp(p['tilt_deg'], tilts, std)
            assert p['std_um'] == pytest.approx(lin, rel=0.35), (ctrl, p)
        assert [p['tilt_deg'] for p in tm['simulated_std_um'][ctrl]] == [0.0, 5.0, 7.0]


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

# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Tests of the SMA figures: every paper figure is written, with plausible key numbers."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from sma_levitation_ros.control.setpoints import parse_reference
from sma_levitation_ros.sma.closed_loop import simulate
from sma_levitation_ros.sma.config import SmaConfig
from sma_levitation_ros.sma.figures import FIGURES, make_paper_figures, plot_timeseries

PNG_MAGIC = b'\x89PNG\r\n\x1a\n'
EXPECTED = (
    'fig02_static_stress', 'fig04_open_loop', 'fig05_smc_vs_pid', 'fig06_regulation',
    'fig07_stress_tracking', 'fig08_changing_steps', 'fig09_repeating_steps',
    'fig10_ramp', 'fig11_sine_slow', 'fig12_sine_fast', 'fig13_lambda', 'fig14_gain',
    'fig15_inertia', 'fig16_damping',
)


def assert_png(path: Path) -> None:
    assert path.is_file(), path
    data = path.read_bytes()
    assert data[:8] == PNG_MAGIC, path
    assert len(data) > 10_000, f'{path} is only {len(data)} bytes'


@pytest.fixture(scope='module')
def figures(tmp_path_factory):
    out = tmp_path_factory.mktemp('figures')
    return out, make_paper_figures(SmaConfig(), out, duration_scale=0.3)


def test_every_figure_is_written(figures):
    out, result = figures
    assert FIGURES == EXPECTED
    assert set(result) == set(EXPECTED)
    for name in EXPECTED:
        assert result[name]['path'] == str(out / f'{name}.png')
        assert_png(out / f'{name}.png')


def test_figures_json_matches_result(figures):
    out, result = figures
    text = (out / 'figures.json').read_text()
    parsed = json.loads(text, parse_constant=lambda c: pytest.fail(f'non-JSON {c}'))
    assert parsed == result


def test_static_stress_has_interior_maximum(figures):
    fig02 = figures[1]['fig02_static_stress']
    assert 15.0 < fig02['max_angle_deg'] < 40.0
    assert fig02['max_stress_MPa'] > fig02['stress_at_0deg_MPa']


def test_open_loop_voltages_differ(figures):
    curves = figures[1]['fig04_open_loop']['curves']
    assert curves['7.2 V']['final_angle_deg'] > curves['7.0 V']['final_angle_deg'] + 10.0


def test_sweeps_report_step_metrics(figures):
    result = figures[1]
    assert set(result['fig06_regulation']) == {'path', 'smc', 'pid'}
    assert set(result['fig06_regulation']['smc']) == {'20deg', '30deg', '40deg', '50deg',
                                                      '60deg'}
    for name, n in (('fig13_lambda', 3), ('fig14_gain', 4), ('fig15_inertia', 3),
                    ('fig16_damping', 3)):
        curves = result[name]['curves']
        assert len(curves) == n, name
        for scores in curves.values():
            assert {'settling_time_s', 'overshoot_percent', 'steady_state_error_deg',
                    'peak_temperature_degC'} <= set(scores)
    rms = result['fig11_sine_slow']['curves']['sine:30,15,0.6']['rms_tracking_error_deg']
    assert 0.0 <= rms < 45.0


def test_bad_duration_scale(tmp_path):
    with pytest.raises(ValueError, match='duration_scale'):
        make_paper_figures(SmaConfig(), tmp_path, duration_scale=0.0)


@pytest.mark.parametrize('controller', ['smc', 'pid'])
def test_plot_timeseries(tmp_path, controller):
    data = simulate(SmaConfig(), parse_reference('step:30'), controller, 1.0)
    path = tmp_path / 'sub' / f'{controller}.png'
    plot_timeseries(data, path, title=f'{controller} step 30°')
    assert_png(path)

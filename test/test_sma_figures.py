# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Tests of the SMA figures: every paper figure is written, with the README's numbers."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from sma_levitation_ros.control.setpoints import parse_reference
from sma_levitation_ros.sma.closed_loop import simulate
from sma_levitation_ros.sma.config import SmaConfig
from sma_levitation_ros.sma.figures import FIGURES, make_paper_figures, plot_timeseries
from untraced import untraced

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
    """Every figure at full length: the README's numbers (the plots cost more than the runs)."""
    out = tmp_path_factory.mktemp('figures')
    with untraced():
        return out, make_paper_figures(SmaConfig(), out, jobs=2)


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


# The README's "What it shows (measured)" table, figure by figure, to its printed
# precision: a change of the model, the controllers or the metrics that moves one of
# these numbers must change the README with it.

def test_fig02_static_stress(figures):
    fig = figures[1]['fig02_static_stress']
    assert fig['max_stress_MPa'] == pytest.approx(185.9, abs=0.05)
    assert fig['max_angle_deg'] == pytest.approx(27.1, abs=0.05)
    assert fig['stress_at_0deg_MPa'] == pytest.approx(169.5, abs=0.05)
    assert fig['stress_at_60deg_MPa'] == pytest.approx(165.9, abs=0.05)


def test_fig04_open_loop(figures):
    curves = figures[1]['fig04_open_loop']['curves']
    assert curves['7.0 V']['final_angle_deg'] == pytest.approx(12.0, abs=0.05)
    assert curves['7.2 V']['final_angle_deg'] == pytest.approx(98.6, abs=0.05)


def test_figs05_06_regulation(figures):
    fig = figures[1]['fig06_regulation']
    smc = [fig['smc'][f'{deg}deg'] for deg in (20, 30, 40, 50, 60)]
    assert [c['settling_time_s'] for c in smc] == pytest.approx(
        [1.97, 1.87, 1.90, 1.93, 1.97], abs=0.005)
    assert max(c['overshoot_percent'] for c in smc) <= 0.385
    assert max(abs(c['steady_state_error_deg']) for c in smc) <= 0.07
    assert max(c['peak_temperature_degC'] for c in smc) <= 96.35
    pid = fig['pid']
    assert pid['40deg']['settling_time_s'] == pytest.approx(5.4, abs=0.05)
    assert pid['40deg']['overshoot_percent'] == 0.0
    assert pid['20deg']['settling_time_s'] == pytest.approx(6.4, abs=0.05)
    assert pid['50deg']['overshoot_percent'] == pytest.approx(21.0, abs=0.5)
    assert pid['60deg']['overshoot_percent'] == pytest.approx(61.0, abs=0.5)
    assert max(c['peak_temperature_degC'] for c in pid.values()) == pytest.approx(107.0,
                                                                                  abs=0.5)


def test_fig09_repeating_steps(figures):
    curves = figures[1]['fig09_repeating_steps']['curves']
    steps = curves['steps:0,45@5']['steps']
    assert len(steps) == 3                                   # 0 -> 45 -> 0 -> 45
    assert max(s['settling_time_s'] for s in steps.values()) < 1.91
    assert len(curves['steps:45,60@5']['steps']) == 4


def test_fig10_ramps(figures):
    curves = figures[1]['fig10_ramp']['curves']
    assert curves['ramp:0,50@10']['rms_tracking_error_deg'] == pytest.approx(0.35, abs=0.005)
    assert curves['ramp:50,10@10+3s']['rms_tracking_error_deg'] == pytest.approx(1.4,
                                                                                 abs=0.05)


def test_figs11_12_sines(figures):
    slow = figures[1]['fig11_sine_slow']['curves']['sine:30,15,0.6']
    fast = figures[1]['fig12_sine_fast']['curves']['sine:30,15,2']
    assert slow['rms_tracking_error_deg'] == pytest.approx(0.34, abs=0.005)
    assert fast['rms_tracking_error_deg'] == pytest.approx(4.9, abs=0.05)
    assert slow['lag_compensated_rms_error_deg'] == pytest.approx(0.30, abs=0.005)
    assert slow['lag_s'] == pytest.approx(0.026, abs=0.0005)
    assert fast['lag_compensated_rms_error_deg'] == pytest.approx(4.7, abs=0.05)
    assert fast['lag_s'] == pytest.approx(0.057, abs=0.0005)


def test_fig13_lambda_trend(figures):
    """Larger lambda: faster (settling and rise); no overshoot at any."""
    curves = figures[1]['fig13_lambda']['curves']
    lam = [curves[f'lambda={x:g}'] for x in (1, 2, 3)]
    settling = [c['settling_time_s'] for c in lam]
    assert settling == pytest.approx([4.80, 2.80, 2.20], abs=0.005)
    rise = [c['rise_time_s'] for c in lam]
    assert rise[0] > rise[1] > rise[2]
    assert [c['overshoot_percent'] for c in lam] == pytest.approx([0.0, 0.0, 0.0], abs=0.05)


def test_fig14_gain_trend(figures):
    """Larger K: faster rise, overshoot below 0.4 %; K = 0.4 mN m settles, slowly."""
    curves = figures[1]['fig14_gain']['curves']
    k = [curves[f'K={x:g}mNm'] for x in (1, 5, 10)]
    assert [c['rise_time_s'] for c in k] == pytest.approx([1.60, 0.80, 0.77], abs=0.005)
    overshoot = [c['overshoot_percent'] for c in k]
    assert overshoot == pytest.approx([0.0, 0.14, 0.13], abs=0.05)
    slow = curves['K=0.4mNm']
    assert slow['rise_time_s'] == pytest.approx(3.69, abs=0.005)
    assert slow['settling_time_s'] == pytest.approx(5.7, abs=0.05)


def test_figs15_16_model_errors(figures):
    curves = [*figures[1]['fig15_inertia']['curves'].values(),
              *figures[1]['fig16_damping']['curves'].values()]
    assert len(curves) == 6
    settling = [c['settling_time_s'] for c in curves]
    assert min(settling) == pytest.approx(2.11, abs=0.005)
    assert max(settling) == pytest.approx(2.43, abs=0.005)
    assert max(c['overshoot_percent'] for c in curves) <= 0.11


def test_only_makes_the_named_figures(tmp_path):
    result = make_paper_figures(SmaConfig(), tmp_path, only=['fig02_static_stress'])
    assert set(result) == {'fig02_static_stress'}
    with pytest.raises(ValueError, match="unknown figure 'fig99'"):
        make_paper_figures(SmaConfig(), tmp_path, only=['fig99'])


def test_jobs_do_not_change_the_numbers(tmp_path):
    """The figures built side by side in worker processes are the ones built in turn."""
    names = ['fig02_static_stress', 'fig10_ramp']
    alone = make_paper_figures(SmaConfig(), tmp_path / 'a', only=names, duration_scale=0.2)
    pooled = make_paper_figures(SmaConfig(), tmp_path / 'b', only=names, duration_scale=0.2,
                                jobs=2)
    assert set(alone) == set(pooled) == set(names)
    for name in names:
        a, b = dict(alone[name]), dict(pooled[name])
        assert a.pop('path') != b.pop('path')
        assert a == b, name
        assert_png(tmp_path / 'b' / f'{name}.png')


def test_bad_duration_scale(tmp_path):
    with pytest.raises(ValueError, match='duration_scale'):
        make_paper_figures(SmaConfig(), tmp_path, duration_scale=0.0)


@pytest.mark.parametrize('controller', ['smc', 'pid'])
def test_plot_timeseries(tmp_path, controller):
    data = simulate(SmaConfig(), parse_reference('step:30'), controller, 1.0)
    path = tmp_path / 'sub' / f'{controller}.png'
    plot_timeseries(data, path, title=f'{controller} step 30°')
    assert_png(path)

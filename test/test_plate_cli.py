# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""`sma-levitation run plate --engine core`: outputs and refusals."""

from __future__ import annotations

import json

import numpy as np
import pytest

from sma_levitation_ros.cli import main
from sma_levitation_ros.levitation.closed_loop import COLUMNS
from sma_levitation_ros.tables import read_table


@pytest.mark.parametrize('controller', ['modal-lqr', 'one-dof'])
def test_plate_run_writes_timeseries_report_and_figure(tmp_path, controller):
    out = tmp_path / controller
    assert main(['run', 'plate', '--controller', controller, '--duration', '4',
                 '--out', str(out)]) == 0
    table = read_table(out / 'timeseries.csv')
    assert tuple(table) == COLUMNS
    assert len(table['t']) == 4001                     # 1 kHz, both ends
    assert np.isfinite(np.stack(list(table.values()))).all()
    report = json.loads((out / 'report.json').read_text())
    assert report['touchdowns'] == 0 and report['touchdown'] is None
    assert len(report['std_m']) == 5 and 0.0 < report['std_m'][0] < 1e-4
    assert 0.0 < report['linear_model_elastic_damping'] < 1.0
    assert 'not measured' in report['linear_model_note']
    assert report['plant'] == 'shell'
    if report['resonance_peak_kind'] == 'interior maximum':
        lo, hi = report['spectrum_band_Hz']
        assert lo < report['resonance_peak_frequency_Hz'] < hi
    else:
        assert report['resonance_peak_kind'] == 'at the linear elastic frequency'
        assert report['resonance_peak_frequency_Hz'] == report[
            'linear_model_elastic_frequency_Hz']
    assert report['resonance_peak_m'] > 0.0 and report['band_max_m'] > 0.0
    assert report['min_clearance_m'] > 0.0
    assert (out / 'run.png').read_bytes()[:4] == b'\x89PNG'


@pytest.mark.parametrize('args, message', [
    (['--tilt-deg', '12'], 'argument --tilt-deg: 12 deg is outside [0, 10] deg'),
    (['--tilt-deg', '10'], 'no equilibrium at tilt 10.00 deg'),
    (['--set', 'magnet.nominal_gapp=1'], 'unknown parameter'),
    (['--controller', 'lqg'], 'argument --controller: invalid'),
])
def test_plate_usage_errors_exit_2_and_write_nothing(tmp_path, capsys, args, message):
    out = tmp_path / 'never'
    assert main(['run', 'plate', '--duration', '1', '--out', str(out)] + args) == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and message in err
    assert not out.exists()


def test_plate_ros_engine_through_the_runner(tmp_path):
    out = tmp_path / 'ros'
    assert main(['run', 'plate', '--engine', 'ros', '--controller', 'modal-lqr',
                 '--duration', '1', '--out', str(out)]) == 0
    report = json.loads((out / 'report.json').read_text())
    assert report['ros']['samples'] == 1001
    assert report['ros']['missed_deadlines'] == report['ros']['resent_samples']
    assert report['touchdowns'] == 0
    # the controller's final count, as the core engine reports it
    assert report['saturated_samples'] == report['ros']['saturated_commands'] == 0
    assert (out / 'bag' / 'metadata.yaml').is_file()
    assert len(read_table(out / 'timeseries.csv')['t']) == 1001

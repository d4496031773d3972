# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The runner's command line: outputs of a run and its error handling."""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys

import pytest

from sma_levitation_ros.cli import main

REQUIRED = ('t,theta,theta_measured,theta_ref,omega,sigma,sigma_hat,sigma_ref,T,T_hat,xi,V'
            .split(','))


def test_run_writes_timeseries_report_and_figure(tmp_path):
    out = tmp_path / 'run'
    status = main(['run', 'sma', '--engine', 'core', '--reference', 'step:40',
                   '--controller', 'smc', '--duration', '5', '--out', str(out),
                   '--set', 'sensor.seed=3'])
    assert status == 0
    with open(out / 'timeseries.csv') as f:
        rows = list(csv.reader(f))
    header = rows[0]
    assert header[:len(REQUIRED)] == list(REQUIRED)
    assert len(rows) - 1 == 5001              # 1 kHz, both ends
    last = dict(zip(header, map(float, rows[-1])))
    assert last['t'] == pytest.approx(5.0)
    assert abs(math.degrees(last['theta']) - 40.0) < 0.5
    assert 0.0 <= last['V'] <= 20.0
    report = json.loads((out / 'report.json').read_text())
    for key in ('settling_time_s', 'overshoot_percent', 'steady_state_error_deg',
                'rms_tracking_error_deg', 'peak_temperature_degC', 'peak_voltage_V'):
        assert isinstance(report[key], float), key
    assert report['settling_time_s'] < 4.0
    assert report['overrides'] == ['sensor.seed=3']
    assert (out / 'run.png').read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'


@pytest.mark.parametrize('args, message', [
    (['--reference', 'step:95'], "bad reference 'step:95'"),
    (['--reference', 'stp:40'], "bad reference 'stp:40'"),
    (['--reference', 'ramp:0,40'], "bad reference 'ramp:0,40'"),
    (['--reference', 'step:40', '--set', 'arm.inertai=1'], 'unknown parameter'),
    (['--reference', 'step:40', '--set', 'sma_arm_sim.sensor.angle_noise_std=1'],
     'sensor.angle_noise_std=1 is outside [0, 0.1] rad'),
    (['--reference', 'step:40', '--duration', '-1'], 'argument --duration: -1 s is outside'),
    (['--reference', 'step:40', '--controller', 'lqr'], 'argument --controller: invalid'),
    (['--reference', 'step:40', '--params', 'missing.yaml'], 'missing.yaml'),
    (['--reference', 'step:40', '--compose'], '--compose needs --engine ros'),
    (['--reference', 'step:40', '--realtime'], '--realtime needs --engine ros'),
    (['--reference', 'voltage', '--controller', 'open-loop', '--engine', 'ros', '--compose'],
     '--compose: the open loop has no controllers to compose'),
])
def test_usage_errors_are_one_line_exit_2_and_write_nothing(tmp_path, capsys, args, message):
    out = tmp_path / 'never'
    status = main(['run', 'sma', '--out', str(out)] + args)
    err = capsys.readouterr().err
    assert status == 2
    assert err.count('\n') == 1 and err.startswith('sma-levitation: error: ')
    assert message in err
    assert not out.exists()


def test_help_describes_the_command(capsys):
    with pytest.raises(SystemExit) as exc:
        main(['--help'])
    assert exc.value.code == 0
    out = ' '.join(capsys.readouterr().out.split())       # argparse wraps lines
    assert 'run a closed loop, regenerate the paper figures, run the demo.' in out


def test_console_entry_point_exit_status(tmp_path):
    """The module runs as a program and returns 2 on a usage error."""
    proc = subprocess.run([sys.executable, '-m', 'sma_levitation_ros.cli', 'run', 'sma',
                           '--reference', 'sine:30,10', '--out', str(tmp_path / 'x')],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert "bad reference 'sine:30,10'" in proc.stderr


def test_a_ros2_run_params_file_runs_with_a_note_per_node_level_key(tmp_path, capsys):
    params = tmp_path / 'stack.yaml'
    params.write_text('/**/sma_ekf:\n  ros__parameters:\n    autostart: false\n')
    out = tmp_path / 'run'
    assert main(['run', 'sma', '--engine', 'core', '--reference', 'step:20', '--duration',
                 '0.5', '--params', str(params), '--out', str(out)]) == 0
    err = capsys.readouterr().err
    assert err.count('note: ') == 1
    assert 'sma_ekf: autostart: false applies to ros2 run only; the runner sets it' in err
    assert (out / 'report.json').exists()


def _core_for_ros(monkeypatch):
    """
    Let the demo's ros-engine run use the core engine.

    The demo's score and exit status are under test here, not DDS: the ros engine is
    tested against the core engine in test_sma_ros_loop.py (lockstep, equal to 1e-6 deg).
    """
    from sma_levitation_ros.engine import sma_ros
    from sma_levitation_ros.engine.common import RosRunStats
    from sma_levitation_ros.sma.closed_loop import simulate

    def run_core(cfg, spec, controller, duration, out, *, realtime=False, **_):
        from sma_levitation_ros.control.setpoints import parse_reference
        return simulate(cfg, parse_reference(spec), controller, duration), RosRunStats()
    monkeypatch.setattr(sma_ros, 'run_sma_ros', run_core)


@pytest.mark.parametrize('overrides, status, score', [
    ([], 0, '2/2'),
    # lambda = 0.3 1/s: the sliding surface decays with a 3.3 s time constant, so no step
    # settles within the demo's 8 s
    (['--set', 'smc.surface_slope=0.3'], 1, '0/2'),
])
def test_demo_exit_status_says_whether_the_score_is_full(tmp_path, capsys, monkeypatch,
                                                         overrides, status, score):
    from sma_levitation_ros import cli
    _core_for_ros(monkeypatch)
    monkeypatch.setattr(cli, 'DEMO_STEPS_DEG', (40,))     # fewer runs; 40 deg: both engines
    out = tmp_path / 'demo'
    assert main(['demo', '--out', str(out)] + overrides) == status
    captured = capsys.readouterr()
    saved = json.loads((out / 'score.json').read_text())
    assert saved['score'] == score
    assert saved['all_targets_met'] is (status == 0)
    if status:
        assert captured.err.count('\n') == 1
        assert f'score {score}: missed the targets: step:40, step:40 (ros engine)' in captured.err
    else:
        assert captured.err == ''


@pytest.mark.parametrize('args, message', [
    (['--nodes', 'sma_arm_sim'], "--nodes: 'sma_arm_sim' is not one of sma_setpoint"),
    (['--nodes', 'sma_ekf,sma_ekf'], "--nodes: 'sma_ekf' named twice"),
    (['--nodes', ','], '--nodes is empty'),
    (['--verbose'], "unexpected argument '--verbose'"),
])
def test_sma_composed_usage_errors_exit_2_with_one_line(capsys, args, message):
    from sma_levitation_ros.nodes import sma_composed
    assert sma_composed.main(args + ['--ros-args', '-r', '__ns:=/x']) == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and err.startswith('sma_composed: error: ')
    assert message in err


def test_sma_composed_holds_the_executables_node_classes(capsys):
    from sma_levitation_ros.nodes import sma_composed
    from sma_levitation_ros.nodes.sma_ekf import SmaEkfNode
    from sma_levitation_ros.nodes.sma_position_pid import SmaPositionPidNode
    assert sma_composed.factories(['sma_ekf', 'sma_position_pid']) == [
        SmaEkfNode, SmaPositionPidNode]
    assert sma_composed.main(['--help']) == 0
    assert '--nodes' in capsys.readouterr().out

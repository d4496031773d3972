# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The SMA loop as separate node processes over DDS, in lockstep, against the core engine."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from rosbags.highlevel import AnyReader
from sma_levitation_ros.cli import main
from sma_levitation_ros.control.metrics import step_metrics
from sma_levitation_ros.control.setpoints import parse_reference
from sma_levitation_ros.engine.sma_ros import run_sma_ros
from sma_levitation_ros.sma.closed_loop import simulate
from sma_levitation_ros.sma.config import SmaConfig
from sma_levitation_ros.sma.report import read_csv
from sma_levitation_ros.sma.robustness import apply
import yaml

CONTRACT = {
    'joint_states': 'sensor_msgs/msg/JointState', 'wire_voltage': 'std_msgs/msg/Float64',
    'angle_setpoint': 'sensor_msgs/msg/JointState',
    'state_estimate': 'sensor_msgs/msg/JointState',
    'stress_estimate': 'sensor_msgs/msg/FluidPressure',
    'temperature_estimate': 'sensor_msgs/msg/Temperature',
    'heat_balance_estimate': 'sensor_msgs/msg/JointState',
    'heating_limit': 'sensor_msgs/msg/JointState',
    'stress_setpoint': 'sensor_msgs/msg/FluidPressure',
    'true_state': 'sensor_msgs/msg/JointState', 'true_stress': 'sensor_msgs/msg/FluidPressure',
    'true_temperature': 'sensor_msgs/msg/Temperature',
    'true_martensite_fraction': 'std_msgs/msg/Float64',
}


@pytest.fixture(scope='module')
def ros_run(tmp_path_factory) -> Path:
    """One lockstep run through the runner: 40 deg step, 2.5 s."""
    out = tmp_path_factory.mktemp('ros') / 'run'
    status = main(['run', 'sma', '--engine', 'ros', '--reference', 'step:40',
                   '--controller', 'smc', '--duration', '2.5', '--out', str(out)])
    assert status == 0
    return out


def test_lockstep_nodes_add_nothing_to_the_core_loop(ros_run):
    ros = read_csv(ros_run / 'timeseries.csv')
    core = simulate(SmaConfig(), parse_reference('step:40'), 'smc', 2.5)
    assert len(ros['t']) == len(core['t']) == 2501
    rms = math.degrees(float(np.sqrt(np.mean((ros['theta'] - core['theta']) ** 2))))
    commands = np.abs(ros['V_cmd'] - core['V_cmd']).max()
    applied = np.abs(ros['V'][:-1] - core['V'][:-1]).max()   # the last: after the run
    print(f'true theta, ros vs core: {rms:.3g} deg RMS; commands {commands:.3g} V, '
          f'applied {applied:.3g} V apart')
    # deterministic: only rounding differs (measured 1.6e-8 deg RMS, 5e-8 V)
    assert rms <= 1e-6
    assert commands < 1e-6
    assert applied < 1e-6
    for col in ('theta_measured', 'sigma_hat', 'T_hat', 'sigma_ref', 'V_cmd', 'xi'):
        assert np.isfinite(ros[col]).all(), col
    assert np.isfinite(ros['V'][:-1]).all() and np.isnan(ros['V'][-1])


def test_run_reports_no_missed_deadline_and_no_lost_message(ros_run):
    report = json.loads((ros_run / 'report.json').read_text())
    stats = report['ros']
    # a deadline missed while nodes warm up is recovered by resending the same sample;
    # none may be skipped (that would change the run)
    assert stats['missed_deadlines'] == stats['resent_samples']
    assert stats['samples'] == 2501
    assert stats['commands'] >= 2500
    assert set(stats['exit_codes'].values()) == {0}, stats['exit_codes']
    for topic, n in stats['recorded_messages'].items():
        if topic.rsplit('/', 1)[-1] in CONTRACT and topic != '/sma_arm/wire_voltage':
            assert n == 2501, topic
    # the run's 2501 commands, then the stress PID's 0 V on its way out (SIGINT)
    with AnyReader([ros_run / 'bag']) as reader:
        conn = [c for c in reader.connections if c.topic == '/sma_arm/wire_voltage']
        volts = [reader.deserialize(raw, c.msgtype).data for c, _, raw in reader.messages(conn)]
    assert len(volts) == stats['recorded_messages']['/sma_arm/wire_voltage'] == 2502
    assert volts[-1] == 0.0 and max(volts[:-1]) > 1.0
    # their last messages (0 V, final diagnostics) acknowledged before the writers went:
    # the runner's Fast DDS profile (config/fastdds.xml; the default 3 s heartbeat
    # outlasted the 1 s wait for the /diagnostics writer of every managed node)
    for log in sorted((ros_run / 'logs').glob('*.log')):
        assert 'not acknowledged' not in log.read_text(), log.name


def test_bag_is_rosbag2_mcap_v9_with_the_contract_topics(ros_run):
    bag = ros_run / 'bag'
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['version'] == 9
    assert meta['storage_identifier'] == 'mcap'
    qos = {t['topic_metadata']['name']: t['topic_metadata']['offered_qos_profiles']
           for t in meta['topics_with_message_count']}
    assert all(qos.values())
    with AnyReader([bag]) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        for name, msgtype in CONTRACT.items():
            assert types[f'/sma_arm/{name}'] == msgtype
        assert types['/clock'] == 'rosgraph_msgs/msg/Clock'
        assert types['/diagnostics'] == 'diagnostic_msgs/msg/DiagnosticArray'
        conn = [c for c in reader.connections if c.topic == '/sma_arm/stress_estimate']
        msgs = [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages(conn)]
    assert 150e6 < msgs[-1].fluid_pressure < 200e6


@pytest.mark.parametrize('deg', [60.0])      # the hottest step (40 deg: ros_run)
def test_step_targets_hold_through_the_nodes(tmp_path, deg):
    table, stats = run_sma_ros(SmaConfig(), f'step:{deg:g}', 'smc', 3.5, tmp_path / 'run')
    m = step_metrics(table['t'], table['theta'], math.radians(deg), 0.0, tail=0.5)
    print(f'ros engine {deg:g} deg: {m}, {stats.as_dict()["real_time_factor"]:.2f}x real time')
    assert m['settling_time'] <= 3.0
    assert m['overshoot'] <= 5.0
    assert abs(math.degrees(m['steady_state_error'])) <= 0.2
    assert stats.missed_deadlines == stats.resent_samples


def test_composed_loop_is_the_separate_one(tmp_path):
    """--compose: EKF, sliding mode and stress PID in one process, the same samples."""
    out = tmp_path / 'run'
    assert main(['run', 'sma', '--engine', 'ros', '--compose', '--reference', 'step:40',
                 '--duration', '1.0', '--out', str(out)]) == 0
    report = json.loads((out / 'report.json').read_text())
    stats = report['ros']
    assert report['composed'] and set(stats['exit_codes']) == {
        'sma_arm_sim', 'sma_setpoint', 'sma_composed'}
    assert set(stats['exit_codes'].values()) == {0}, stats['exit_codes']
    assert stats['missed_deadlines'] == stats['resent_samples']
    ros = read_csv(out / 'timeseries.csv')
    core = simulate(SmaConfig(), parse_reference('step:40'), 'smc', 1.0)
    assert len(ros['t']) == len(core['t']) == 1001
    # as deterministic as the separate loop (only rounding differs)
    assert np.abs(ros['V_cmd'] - core['V_cmd']).max() < 1e-6
    assert np.abs(ros['V'][:-1] - core['V'][:-1]).max() < 1e-6    # the last: after the run
    assert np.isnan(ros['V'][-1])
    assert math.degrees(float(np.abs(ros['theta'] - core['theta']).max())) < 1e-5
    for topic, n in stats['recorded_messages'].items():
        if topic.rsplit('/', 1)[-1] in CONTRACT and topic != '/sma_arm/wire_voltage':
            assert n == 1001, topic
    assert stats['recorded_messages']['/sma_arm/wire_voltage'] == 1002   # and the last 0 V
    # each node read its own params-file section: the EKF's history override is its own
    logs = (out / 'logs' / 'sma_composed.log').read_text()
    assert 'unknown' not in logs and 'error' not in logs.lower(), logs


def test_position_pid_baseline_runs_over_dds(tmp_path):
    table, stats = run_sma_ros(SmaConfig(), 'step:40', 'pid', 1.0, tmp_path / 'run')
    core = simulate(SmaConfig(), parse_reference('step:40'), 'pid', 1.0)
    commands = np.abs(table['V_cmd'] - core['V_cmd']).max()
    print(f'position PID, ros vs core: commands {commands:.3g} V apart')
    assert commands < 1e-6                                   # measured 5e-14 V
    assert np.isnan(table['sigma_ref']).all()               # no stress loop in this one
    assert stats.missed_deadlines == stats.resent_samples
    # no controller waits for the EKF here: it still fuses every sample, as the core does
    assert stats.recorded['/sma_arm/temperature_estimate'] == len(core['t'])
    assert np.abs(table['T_hat'] - core['T_hat']).max() < 1e-6


def _write_realtime_bag(bag: Path, efforts: list[float | None], commands: list[float]
                        ) -> None:
    """joint_states (1 kHz stamps, effort as given) and wire_voltage at reception times."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import get_typestore, Stores
    ts = get_typestore(Stores.ROS2_JAZZY)
    js_t, f64_t = 'sensor_msgs/msg/JointState', 'std_msgs/msg/Float64'
    t0 = 1_000_000_000
    with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        js = w.add_connection('/sma_arm/joint_states', js_t, typestore=ts)
        wv = w.add_connection('/sma_arm/wire_voltage', f64_t, typestore=ts)
        for k, e in enumerate(efforts):
            stamp = t0 + k * 1_000_000
            msg = ts.types[js_t](
                header=ts.types['std_msgs/msg/Header'](
                    stamp=ts.types['builtin_interfaces/msg/Time'](sec=stamp // 10**9,
                                                                  nanosec=stamp % 10**9),
                    frame_id=''),
                name=['arm'], position=np.array([0.1]), velocity=np.array([], dtype=float),
                effort=np.array([] if e is None else [e], dtype=float))
            w.write(js, stamp + 300_000, ts.serialize_cdr(msg, js_t))
            # the command for sample k reaches the recorder late, after sample k + 1
            w.write(wv, stamp + 1_500_000, ts.serialize_cdr(
                ts.types[f64_t](data=commands[k]), f64_t))


def test_realtime_table_voltage_is_what_the_amplifier_applied(tmp_path):
    """Real time: V after each sample is the next sample's effort, not a late command."""
    from sma_levitation_ros.engine.sma_ros import bag_to_table
    commands = [5.0, 6.0, 7.0, 8.0, 9.0]
    applied = [0.0, 5.0, 0.0, 7.0, 8.0]        # sample 2 came after a command timeout
    _write_realtime_bag(tmp_path / 'a', applied, commands)
    table, _ = bag_to_table(tmp_path / 'a', lockstep=False)
    assert table['V'][:-1].tolist() == applied[1:] and math.isnan(table['V'][-1])
    # V_cmd: the command in force at each sample, by arrival
    assert math.isnan(table['V_cmd'][0]) and math.isnan(table['V_cmd'][1])
    assert table['V_cmd'][2:].tolist() == [5.0, 6.0, 7.0]
    # without effort (an encoder alone) what was applied is unknown
    _write_realtime_bag(tmp_path / 'b', [None] * 5, commands)
    table, _ = bag_to_table(tmp_path / 'b', lockstep=False)
    assert np.isnan(table['V']).all()
    assert table['V_cmd'][2:].tolist() == [5.0, 6.0, 7.0]


@pytest.mark.parametrize('corner', [{'ambient_degC': 35.0}, {'h0_scale': 0.7}],
                         ids=['ambient_35C', 'h0_x0.7'])
def test_lockstep_nodes_equal_the_core_loop_on_a_plant_that_is_not_its_model(tmp_path,
                                                                             corner):
    """The governor, the bias states and the hold run in the nodes as in the core."""
    cfg = apply(SmaConfig(), corner)
    table, stats = run_sma_ros(cfg, 'step:40', 'smc', 2.5, tmp_path / 'run')
    core = simulate(cfg, parse_reference('step:40'), 'smc', 2.5)
    assert len(table['t']) == len(core['t']) == 2501
    err_theta = math.degrees(float(np.abs(table['theta'] - core['theta']).max()))
    err_volts = float(np.abs(table['V_cmd'] - core['V_cmd']).max())
    print(f'{corner}: ros vs core {err_theta:.3g} deg, {err_volts:.3g} V')
    assert err_theta < 1e-6 and err_volts < 1e-6

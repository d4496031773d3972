# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The plate loop as separate node processes over DDS, in lockstep, against the core engine."""

from __future__ import annotations

import numpy as np
import pytest
from rosbags.highlevel import AnyReader
from sma_levitation_ros.engine.plate_ros import run_plate_ros
from sma_levitation_ros.levitation.closed_loop import COLUMNS, simulate
from sma_levitation_ros.levitation.config import PlateConfig
import yaml

DURATION = 2.0
N = 2001

CONTRACT = {
    '/plate/gap_sensors': 'sensor_msgs/msg/JointState',
    '/plate/coil_voltage': 'std_msgs/msg/Float64MultiArray',
    '/plate/modal_state': 'sensor_msgs/msg/JointState',
    '/clock': 'rosgraph_msgs/msg/Clock',
    '/diagnostics': 'diagnostic_msgs/msg/DiagnosticArray',
}


@pytest.fixture(scope='module', params=['modal-lqr', 'one-dof'])
def run(request, tmp_path_factory):
    out = tmp_path_factory.mktemp('plate') / request.param
    table, stats = run_plate_ros(PlateConfig(), request.param, None, DURATION, out)
    core = simulate(PlateConfig(), request.param, None, DURATION)
    print(f'{request.param}: {stats.as_dict()}')
    return request.param, out, table, stats, core


def test_lockstep_gaps_equal_the_core_engine(run):
    name, _, table, stats, core = run
    assert core['touchdown'] is None and stats.touchdown is None
    assert set(COLUMNS) <= set(table)
    assert len(table['t']) == len(core['t']) == N
    assert np.allclose(table['t'], core['t'], atol=1e-9)
    dz = max(np.abs(table[f'z{n}'] - core[f'z{n}']).max() for n in range(1, 6))
    dq = max(np.abs(table[f'q{n}'] - core[f'q{n}']).max() for n in range(1, 6))
    dv = max(np.abs(table[f'v{n}'] - core[f'v{n}']).max() for n in range(1, 6))
    # i: the true currents (modal_state effort), as in the core table; far below the
    # 1 mA current-sensor noise that separates them from the measured ones
    di = max(np.abs(table[f'i{n}'] - core[f'i{n}']).max() for n in range(1, 6))
    print(f'{name}: ros vs core max |dz| = {dz:.3g} m, |dq| = {dq:.3g} m, '
          f'|dv| = {dv:.3g} V, |di| = {di:.3g} A; wall {stats.wall_time_s:.2f} s')
    assert dz < 1e-9 and dq < 1e-9 and dv < 1e-9 and di < 1e-9
    assert stats.saturated_commands == core['saturated_samples']
    assert np.abs(core['i1']).max() > 1e-3          # the currents do move
    for c in COLUMNS:
        assert np.isfinite(table[c]).all(), c


def test_every_message_is_recorded_and_nothing_is_skipped(run):
    _, out, _, stats, _ = run
    assert stats.samples == N
    assert stats.commands >= N - 1
    assert stats.missed_deadlines == stats.resent_samples       # resent, never skipped
    assert set(stats.exit_codes.values()) == {0}, stats.exit_codes
    rec = stats.recorded
    assert rec['/plate/modal_state'] == N and rec['/plate/coil_voltage'] == N
    assert rec['/plate/gap_sensors'] == N + stats.resent_samples
    # /clock with the first sample, every 10 ms after it and with the last
    assert rec['/clock'] == len({k for k in range(N) if k % 10 == 0} | {N - 1})
    bag = out / 'bag'
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['version'] == 9 and meta['storage_identifier'] == 'mcap'
    with AnyReader([bag]) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
    assert all(types[t] == m for t, m in CONTRACT.items())


def test_saturated_commands_are_counted_as_the_core_counts_them(tmp_path):
    """
    Amplifiers with 0.1 V of headroom at the centre: saturation, then a fall.

    The controller reports its count in its final diagnostics (on SIGINT); the runner's
    figure is the core's, and both runs touch down at the same sample.
    """
    from sma_levitation_ros.params import replace_flat
    cfg = PlateConfig()
    tight = PlateConfig(
        sim=replace_flat(cfg.sim, {'amplifier.max_voltage': 7.7, 'disturbance.force_std': 1.0}),
        modal_lqr=replace_flat(cfg.modal_lqr, {'max_voltage': 7.7}),
        one_dof=replace_flat(cfg.one_dof, {'max_voltage': 7.7}))
    table, stats = run_plate_ros(tight, 'modal-lqr', None, 0.5, tmp_path / 'run')
    core = simulate(tight, 'modal-lqr', None, 0.5)
    assert core['saturated_samples'] > 10 and core['touchdown'] is not None
    assert stats.touchdown['time'] == pytest.approx(core['touchdown']['time'], abs=1e-9)
    assert stats.saturated_commands == core['saturated_samples']
    assert stats.as_dict()['saturated_commands'] == stats.saturated_commands

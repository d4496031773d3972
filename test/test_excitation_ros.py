# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""sma_excitation: its stops in real time (in-process); over DDS in lockstep, as the core."""

from __future__ import annotations

import json
import math

import numpy as np
from rostools import RosHarness
from sensor_msgs.msg import JointState, Temperature
from sma_levitation_ros.cli import main
from sma_levitation_ros.nodes.sma_excitation import SmaExcitationNode
from sma_levitation_ros.nodes.stamps import now_sec, sec_to_stamp
from sma_levitation_ros.params import replace_flat
from sma_levitation_ros.sma.bag import read_arm_bag
from sma_levitation_ros.sma.config import SmaConfig
from sma_levitation_ros.sma.open_loop import simulate_open_loop
from sma_levitation_ros.sma.report import read_csv

#: 20 V heats the wire past the temperature stop (the EKF's estimate, 105 degC) within
#: 0.3 s; the 12 V step after it is cut off too, as the arm stays above resume_angle
PROGRAMME = 'steps:20,0,12@0.5'


def test_ros_engine_open_loop_equals_the_core_run(tmp_path):
    out = tmp_path / 'run'
    status = main(['run', 'sma', '--engine', 'ros', '--controller', 'open-loop',
                   '--reference', f'voltage:{PROGRAMME}', '--out', str(out)])
    assert status == 0
    ros = read_csv(out / 'timeseries.csv')
    report = json.loads((out / 'report.json').read_text())
    cfg = SmaConfig()
    core = simulate_open_loop(cfg, replace_flat(cfg.excitation, {'programme': PROGRAMME}),
                              1.5)
    assert len(ros['t']) == len(core.table['t']) == 1501
    # the same command at every sample, the stop included
    assert np.abs(ros['V_cmd'] - core.table['V_cmd']).max() < 1e-12
    assert np.abs(ros['V'][:-1] - core.table['V'][:-1]).max() < 1e-12     # as applied
    assert report['safety_stop_count'] == len(core.stops) == 1
    assert 'temperature' in core.stops[0][1]
    stop = int(round(core.stops[0][0] * 1000))
    assert ros['V_cmd'][stop - 1] == 20.0 and ros['V_cmd'][stop] == 0.0
    assert (ros['V_cmd'][1000:] == 0.0).all()      # the 12 V step held off by the stop
    rms = math.degrees(float(np.sqrt(np.mean((ros['theta'] - core.table['theta']) ** 2))))
    assert rms < 1e-6
    assert np.abs(ros['T_hat'] - core.table['T_hat']).max() < 1e-5    # csv: 9 digits
    # what identify reads from this bag: the core run's angle and applied voltage
    rig = read_arm_bag(out / 'bag')
    assert rig.voltage_source == 'effort'
    assert np.abs(rig.angle - core.table['theta_measured']).max() < 1e-12
    assert np.abs(rig.voltage - core.applied).max() < 1e-12


def test_real_time_stops_resume_and_watchdog():
    """Real time: each stop gives 0 V at once, the programme resumes, stale input gives 0 V."""
    ros = RosHarness()
    try:
        node = ros.start(SmaExcitationNode, programme='steps:5@100', **{
            'loop.lockstep': False, 'loop.input_timeout': 0.2})
        subs = {s.topic_name.rsplit('/', 1)[-1]: s.callback for s in node.subscriptions}

        def sample(angle: float, temperature: float | None = None) -> float:
            t = now_sec(node)
            if temperature is not None:
                msg = Temperature(temperature=temperature)
                sec_to_stamp(t, msg.header.stamp)
                subs['temperature_estimate'](msg)
            js = JointState(name=['arm'], position=[angle])
            sec_to_stamp(t, js.header.stamp)
            n = node.published
            subs['joint_states'](js)
            assert node.published == n + 1          # one command per sample
            return node._out.data

        assert sample(0.01) == 5.0                  # no temperature estimate: no such stop
        assert sample(0.01, 120.0) == 0.0           # hot
        assert 'temperature' in node.guard.stop_reason
        assert sample(0.01, 101.0) == 0.0           # not cooled by the hysteresis yet
        assert sample(0.01, 99.0) == 5.0            # resumed
        assert sample(math.radians(61.0), 99.0) == 0.0     # above max_angle
        assert sample(math.radians(30.0), 99.0) == 0.0     # not back below resume_angle
        assert sample(math.radians(4.0), 99.0) == 5.0
        assert sample(math.radians(-6.0)) == 0.0    # below min_angle
        assert len(node.guard.stops) == 3
        ros.spin_for(0.25)                          # the temperature estimate is now stale
        assert sample(0.01) == 5.0                  # and is not used
        stale = node.stale
        assert ros.spin_until(lambda: node.stale > stale, timeout=5.0)    # no joint_states
        assert node._out.data == 0.0 and node.safe
    finally:
        ros.close()

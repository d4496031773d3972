# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Starting a node: the --params-file check, the start-up INFO line, the first-input line.

Every executable refuses a ``--params-file`` that does not exist with one line naming
the path and exit status 2, before rclpy reads it (rcl would raise a traceback, exit 1).
A node logs one INFO line once started (name, namespace, lockstep or real time, rate,
parameters file) and one when its inputs first arrive.
"""

from __future__ import annotations

import importlib
from pathlib import Path

import pytest
import rclpy
from rostools import RosHarness
from sensor_msgs.msg import FluidPressure
from sma_levitation_ros import interfaces as itf
from sma_levitation_ros.nodes.ros_args import params_files, RosArgsError
from sma_levitation_ros.nodes.runtime import announce, run_node
from sma_levitation_ros.nodes.sma_arm_sim import SmaArmSim
from sma_levitation_ros.nodes.sma_setpoint import SmaSetpointNode
from sma_levitation_ros.nodes.sma_stress_pid import SmaStressPidNode
from sma_levitation_ros.nodes.stamps import now_sec, sec_to_stamp
from sma_levitation_ros.resources import config_file

EXECUTABLES = [(e.name, e.module) for e in itf.EXECUTABLES] + [(t.name, t.module)
                                                               for t in itf.TOOLS]


@pytest.fixture
def ros():
    h = RosHarness()
    yield h
    h.close()


@pytest.mark.parametrize('name, module', EXECUTABLES, ids=[n for n, _ in EXECUTABLES])
def test_a_missing_params_file_is_one_line_and_exit_status_2(name, module, tmp_path, capfd):
    missing = tmp_path / 'no_such.yaml'
    main = importlib.import_module(module).main
    assert main(['--ros-args', '-r', '__ns:=/x', '--params-file', str(missing)]) == 2
    err = capfd.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(missing) in err[0] and 'no such file' in err[0], err
    assert main(['--ros-args', '--params-file']) == 2
    err = capfd.readouterr().err.strip().splitlines()
    assert len(err) == 1 and '--params-file needs a path' in err[0], err


def test_params_files_reads_every_ros_args_section(tmp_path):
    a, b = tmp_path / 'a.yaml', tmp_path / 'b.yaml'
    a.write_text('{}\n')
    b.write_text('{}\n')
    argv = ['--flag', '--params-file', 'not/ros/args', '--ros-args', '-p',
            '--params-file:=1', '--params-file', str(a), '--', '--ros-args',
            '--params-file', str(b)]
    assert params_files(argv) == [str(a), str(b)]
    with pytest.raises(RosArgsError, match='no such file'):
        params_files(['--ros-args', '--params-file', str(tmp_path / 'c.yaml')])


def test_run_node_logs_one_start_up_line_with_the_params_file(capfd):
    # the node ends its own spin once started: run_node returns 0 after the line
    def factory() -> SmaStressPidNode:
        node = SmaStressPidNode()
        node.create_timer(0.05, lambda: rclpy.try_shutdown())
        return node
    cfg = config_file('sma_arm.yaml')
    assert run_node(factory, ['--ros-args', '-r', '__ns:=/startup',
                              '--params-file', str(cfg)]) == 0
    lines = [ln for ln in capfd.readouterr().err.splitlines() if 'started ' in ln]
    assert len(lines) == 1
    assert lines[0].endswith('started sma_stress_pid in namespace /startup: active, real '
                             f'time, inputs expected at 1000 Hz; parameters from '
                             f'{Path(cfg).resolve()}')


def test_start_up_line_says_how_each_kind_of_node_keeps_time(ros, capfd):
    nodes = {
        'lockstep controller': ros.start(SmaStressPidNode, **{'loop.lockstep': True}),
        'real-time simulator': ros.start(SmaArmSim),
        'waiting simulator': ros.start(SmaArmSim, **{'node.autostart': False,
                                                     'node.lockstep': True}),
        'set-point': ros.start(SmaSetpointNode),
        'unconfigured': ros.start(SmaStressPidNode, autostart=False),
    }
    for node in nodes.values():
        announce(node, [])
    lines = [ln.split(': ', 1)[1] for ln in capfd.readouterr().err.splitlines()
             if 'started ' in ln]
    assert lines == [
        'started sma_stress_pid in namespace /test: active, lockstep (inputs paired by '
        'stamp, sim time); parameters from the defaults (no --params-file)',
        'started sma_arm_sim in namespace /test: real time, 1000 Hz samples, running; '
        'parameters from the defaults (no --params-file)',
        'started sma_arm_sim in namespace /test: lockstep (publishes /clock, one sample '
        'per command), 1000 Hz samples, waiting for ~/start; parameters from the defaults '
        '(no --params-file)',
        'started sma_setpoint in namespace /test: real time, 100 Hz, running; parameters '
        'from the defaults (no --params-file)',
        'started sma_stress_pid in namespace /test: unconfigured (autostart false: waiting '
        'for a lifecycle manager); parameters from the defaults (no --params-file)',
    ]


def test_first_inputs_are_logged_once_and_awaited_by_name(ros, capfd):
    node = ros.start(SmaStressPidNode, use_heating_limit=False)
    cb = {s.topic_name.rsplit('/', 1)[-1]: s.callback for s in node.subscriptions}

    def msg(value: float) -> FluidPressure:
        m = FluidPressure(fluid_pressure=value)
        sec_to_stamp(now_sec(node), m.header.stamp)
        return m
    cb['stress_setpoint'](msg(2e8))
    node.update_diagnostics()
    assert node.diag.message == 'waiting for inputs: stress_estimate'
    cb['stress_setpoint'](msg(2e8))
    assert 'inputs arriving' not in capfd.readouterr().err
    cb['stress_estimate'](msg(1.9e8))
    cb['stress_estimate'](msg(1.9e8))
    cb['stress_setpoint'](msg(2e8))
    lines = [ln for ln in capfd.readouterr().err.splitlines() if 'inputs arriving' in ln]
    assert len(lines) == 1 and 'inputs arriving: stress_setpoint, stress_estimate' in lines[0]

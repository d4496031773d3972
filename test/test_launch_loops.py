# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
The loop table the runner and the launch files share, and sma_start, without launch.

interfaces/loops.py says which nodes run and what each mode sets; sma_start starts a
held loop as the runner does. These run everywhere (launch_ros is not needed).
"""

from __future__ import annotations

import subprocess
import sys
import time

from diagnostic_msgs.msg import DiagnosticArray
import pytest
import rclpy
from rclpy.node import Node
from rostools import runner_spec
from sma_levitation_ros import interfaces as itf
from sma_levitation_ros.engine import loop as engine_loop
from sma_levitation_ros.engine.processes import NodeProcess, ros_env, stop_all
from sma_levitation_ros.interfaces import loops
from sma_levitation_ros.levitation import closed_loop as plate_closed_loop
from sma_levitation_ros.nodes.runtime import make_executor
from sma_levitation_ros.params import specs
from sma_levitation_ros.sma import closed_loop as sma_closed_loop

LOOPS = [(s, c) for s in loops.LOOPS for c in loops.controllers(s)]


def test_controllers_are_the_core_engines():
    assert loops.controllers('sma') == sma_closed_loop.CONTROLLERS + ('open-loop',)
    assert loops.controllers('plate') == plate_closed_loop.CONTROLLERS
    with pytest.raises(ValueError, match='smc, pid'):
        loops.loop_nodes('sma', 'lqr')
    with pytest.raises(ValueError, match='not one of sma, plate'):
        loops.controllers('crane')


def _endpoints(name, lockstep, direction):
    exe = itf.executable(name)
    return {e.topic for e in itf.endpoints(exe, lockstep=lockstep,
                                           use_sim_time=loops.uses_sim_time(name, lockstep))
            if e.direction == direction}


@pytest.mark.parametrize('system, controller', LOOPS)
@pytest.mark.parametrize('lockstep', [True, False])
def test_a_complete_graph_means_every_node_is_up(system, controller, lockstep):
    """
    Every node has a counted subscription, or is the one publisher of a needed topic.

    wait_for_graph wants the counted subscribers and a publisher of every needed topic
    but /clock: a missing node leaves one of them short.
    """
    need = loops.graph_needs(system, controller, lockstep)
    nodes = loops.loop_nodes(system, controller)
    assert nodes[0] == loops.simulator(system)
    for name in nodes:
        assert itf.executable(name).system == system
        subs = _endpoints(name, lockstep, itf.SUB)
        assert subs <= set(need), name
        only_publisher = {t for t in _endpoints(name, lockstep, itf.PUB) & set(need)
                          if t != '/clock'
                          and not any(t in _endpoints(n, lockstep, itf.PUB)
                                      for n in nodes if n != name)}
        assert subs or only_publisher, name
        # the simulator keeps wall time and drives /clock; the others follow it in lockstep
        assert loops.uses_sim_time(name, lockstep) == (lockstep and name != nodes[0])
    assert ('/clock' in need) == lockstep
    with_recorder = loops.graph_needs(system, controller, lockstep, recorder=True)
    recorded = loops.recorded_topics(system, controller, lockstep)
    assert set(need) <= set(recorded)
    assert {t: n - need.get(t, 0) for t, n in with_recorder.items()} == {
        t: 2 if t == '/clock' else 1 for t in recorded}


@pytest.mark.parametrize('system, controller', LOOPS)
@pytest.mark.parametrize('lockstep', [True, False])
def test_mode_settings_are_parameters_of_the_nodes(system, controller, lockstep):
    for name in loops.loop_nodes(system, controller):
        declared = {s.name for s in specs(itf.executable(name).config)}
        settings = loops.node_settings(system, name, lockstep)
        assert set(settings) <= declared, name
        assert settings[itf.executable(name).lockstep_parameter] is lockstep
    held = loops.started_nodes(system, lockstep)
    assert held[0] == loops.simulator(system)
    # in lockstep the set-point follows /clock; in real time it starts with the simulator
    assert ('sma_setpoint' in held) == (system == 'sma' and not lockstep)


def test_start_parameters_start_at_once_by_default():
    """A node with ~/start runs at once from the shipped defaults (a plain ros2 run works)."""
    for name, param in loops.START_PARAMETER.items():
        exe = itf.executable(name)
        assert '~/start' in [s.name for s in exe.services], name
        spec = {s.name: s for s in specs(exe.config)}[param]
        assert spec.default is True, name


def test_composition_holds_the_estimator_and_controllers():
    """--compose and compose:=true: one process for what is neither plant nor started."""
    assert loops.composition('sma', 'smc') == (
        'sma_composed', ('sma_ekf', 'sma_sliding_mode', 'sma_stress_pid'))
    assert loops.composition('sma', 'pid') == ('sma_composed', ('sma_ekf', 'sma_position_pid'))
    for system, controller in LOOPS:
        nodes = loops.loop_nodes(system, controller)
        try:
            name, members = loops.composition(system, controller)
        except ValueError as exc:
            assert system == 'plate' or 'sma_excitation' in nodes, exc
            continue
        held = set(loops.started_nodes(system, False, controller))
        assert set(members) == set(nodes) - held, (system, controller)
        assert set(members) <= set(next(c for c in itf.COMPOSITIONS
                                        if c.name == name).composable)
    with pytest.raises(ValueError, match='sma_excitation cannot be composed'):
        loops.composition('sma', 'open-loop')
    with pytest.raises(ValueError, match='plate: no composed mode'):
        loops.composition('plate', 'modal-lqr')


_HOLDER = ('import rclpy, sys, time; rclpy.init(domain_id=int(sys.argv[1])); '
           "n = rclpy.create_node('holder'); print('up', flush=True); time.sleep(60)")


def test_a_run_picks_a_domain_no_participant_here_holds(monkeypatch):
    """Two runs side by side on one machine get different domains."""
    held = engine_loop.free_domain_id()
    holder = subprocess.Popen([sys.executable, '-c', _HOLDER, str(held)],
                              stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout is not None and holder.stdout.readline() == 'up\n'
        assert engine_loop.domain_in_use(held)
        other = next(d for d in engine_loop.DOMAINS
                     if d != held and not engine_loop.domain_in_use(d))
        monkeypatch.setattr(engine_loop, 'DOMAINS', (held, other))
        assert {engine_loop.free_domain_id() for _ in range(10)} == {other}
    finally:
        holder.kill()
        holder.wait()
    deadline = time.monotonic() + 5.0                     # free again once it is gone
    while engine_loop.domain_in_use(held) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not engine_loop.domain_in_use(held)


def test_recorded_topics_have_a_publisher_in_the_mode():
    """sma_record --topics waits for each: pid has no stress set-point, real time no /clock."""
    smc = loops.recorded_topics('sma', 'smc', True)
    assert [t.name for t in itf.TOPICS['sma']] == list(smc)
    pid = loops.recorded_topics('sma', 'pid', False)
    assert 'stress_setpoint' not in pid and '/clock' not in pid and 'wire_voltage' in pid
    assert '/clock' in loops.recorded_topics('plate', 'one-dof', True)


# ------------------------------------------------------------------------------ sma_start
def _sma_start(*args, env=None, timeout=120):
    return subprocess.run([sys.executable, '-m', 'sma_levitation_ros.nodes.sma_start', *args],
                          capture_output=True, text=True, timeout=timeout, check=False,
                          env=env)


def test_sma_start_refuses_bad_arguments_in_one_line():
    for args in (['sma', 'lqr'], ['plate'], ['plate', 'one-dof', '--timeout', '-1']):
        proc = _sma_start(*args)
        assert proc.returncode == 2, (args, proc.stderr)
        assert proc.stderr.count('\n') == 1 and proc.stderr.startswith('sma_start: error:')
    assert 'smc, pid' in _sma_start('sma', 'lqr').stderr


def test_sma_start_gives_up_naming_what_is_missing():
    env = ros_env(engine_loop.free_domain_id())
    t0 = time.monotonic()
    proc = _sma_start('plate', 'one-dof', '--timeout', '1', '--ros-args', '-r', '__ns:=/lab',
                      env=env)
    assert proc.returncode == 1, proc.stderr
    assert time.monotonic() - t0 < 30
    line, = [x for x in proc.stderr.splitlines() if 'error' in x]   # beside its INFO line
    assert line.startswith('sma_start: error: graph incomplete after 1 s')
    assert '/lab/gap_sensors 0 of 1' in line and '/lab/coil_voltage' in line


def test_sma_start_starts_the_runners_held_loop(tmp_path, monkeypatch):
    """The runner's plate nodes without the runner: sma_start starts them, none misses a sample."""
    spec = runner_spec('plate', 'modal-lqr', True, 0.5, tmp_path, monkeypatch)
    domain = engine_loop.free_domain_id()
    env = ros_env(domain)
    procs = [NodeProcess(name, ros_args, env, tmp_path, args=args) for name, ros_args, args in
             engine_loop.node_commands(spec, tmp_path / 'history.yaml')]
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain)
    node = Node('probe', namespace=spec.namespace, context=context)
    executor = make_executor(context)
    executor.add_node(node)
    status = {}

    def on_diag(msg: DiagnosticArray) -> None:
        for st in msg.status:
            if 'plate_sim' in st.name:
                status.update({kv.key: kv.value for kv in st.values}, message=st.message)
    node.create_subscription(DiagnosticArray, '/diagnostics', on_diag, 50)
    starter = None
    try:
        starter = subprocess.Popen(
            [sys.executable, '-m', 'sma_levitation_ros.nodes.sma_start', 'plate', 'modal-lqr',
             '--lockstep', '--ros-args', '-r', f'__ns:={spec.namespace}'],
            env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        deadline = time.monotonic() + 120
        while not status.get('message', '').startswith('finished'):
            executor.spin_once(timeout_sec=0.1)
            engine_loop.check_alive(procs)
            assert time.monotonic() < deadline, (status, [p.log_tail() for p in procs])
        out, _ = starter.communicate(timeout=30)
        assert starter.returncode == 0, out
        assert 'started plate_sim' in out
        assert int(status['samples']) == spec.n_samples
        assert status['missed_deadlines'] == '0' and status['resent_samples'] == '0'
        assert int(status['samples_with_command']) == spec.n_samples - 1
    finally:
        if starter is not None and starter.poll() is None:
            starter.kill()
            starter.wait()
        codes = stop_all(procs)
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    assert all(code == 0 for code in codes.values()), codes

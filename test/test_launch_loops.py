# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
The loop table the runner and the launch files share, without launch.

interfaces/loops.py says which nodes run and what each mode sets. These run everywhere
(launch_ros is not needed).
"""

from __future__ import annotations

import pytest
from sma_levitation_ros import interfaces as itf
from sma_levitation_ros.interfaces import loops
from sma_levitation_ros.levitation import closed_loop as plate_closed_loop
from sma_levitation_ros.params import specs
from sma_levitation_ros.sma import closed_loop as sma_closed_loop

LOOPS = [(s, c) for s in loops.LOOPS for c in loops.controllers(s)]


def test_controllers_are_the_core_engines():
    assert loops.controllers('sma') == sma_closed_loop.CONTROLLERS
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


def test_recorded_topics_have_a_publisher_in_the_mode():
    """sma_record --topics waits for each: pid has no stress set-point, real time no /clock."""
    smc = loops.recorded_topics('sma', 'smc', True)
    assert [t.name for t in itf.TOPICS['sma']] == list(smc)
    pid = loops.recorded_topics('sma', 'pid', False)
    assert 'stress_setpoint' not in pid and '/clock' not in pid and 'wire_voltage' in pid
    assert '/clock' in loops.recorded_topics('plate', 'one-dof', True)

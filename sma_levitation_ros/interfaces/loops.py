# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
The closed loops as data: which nodes run together, and what each mode sets on them.

The runner (``sma-levitation run --engine ros``, :mod:`..engine.sma_ros`,
:mod:`..engine.plate_ros`) and the launch files (``launch/sma_arm.launch.py``,
``launch/plate.launch.py``, :mod:`..launching`) both read this module, so they start the
same nodes with the same mode settings and start them the same way: every node is
started with the simulator held, and once the graph is complete (:func:`graph_needs`)
the held nodes' ``~/start`` is called (:func:`started_nodes`).

No rclpy here.
"""

from __future__ import annotations

from typing import Any

from . import COMPOSITIONS, endpoints, executable, PUB, SUB, TOPICS

__all__ = ['LOOPS', 'START_PARAMETER', 'controllers', 'loop_nodes', 'simulator',
           'started_nodes', 'composition', 'node_settings', 'uses_sim_time', 'graph_needs',
           'recorded_topics']

#: system -> controller -> the node executables of its loop, simulator first; the first
#: controller of a system is its default
LOOPS: dict[str, dict[str, tuple[str, ...]]] = {
    'sma': {
        'smc': ('sma_arm_sim', 'sma_setpoint', 'sma_ekf', 'sma_sliding_mode',
                'sma_stress_pid'),
        'pid': ('sma_arm_sim', 'sma_setpoint', 'sma_ekf', 'sma_position_pid'),
        'open-loop': ('sma_arm_sim', 'sma_ekf', 'sma_excitation'),
    },
    'plate': {
        'modal-lqr': ('plate_sim', 'plate_modal_lqr'),
        'one-dof': ('plate_sim', 'plate_one_dof'),
    },
}

#: node with a ``~/start`` service -> the parameter that starts it at once when true
START_PARAMETER = {'sma_arm_sim': 'node.autostart', 'plate_sim': 'node.autostart',
                   'sma_setpoint': 'autostart'}


def controllers(system: str) -> tuple[str, ...]:
    """
    Return the controllers of ``system``, the default first.

    :raises ValueError: unknown system.
    """
    if system not in LOOPS:
        raise ValueError(f'system {system!r} is not one of {", ".join(LOOPS)}')
    return tuple(LOOPS[system])


def loop_nodes(system: str, controller: str) -> tuple[str, ...]:
    """
    Return the node executables of one loop, simulator first.

    :raises ValueError: unknown system or controller (the message names the choices).
    """
    choices = controllers(system)
    if controller not in choices:
        raise ValueError(f'{system}: controller {controller!r} is not one of '
                         + ', '.join(choices))
    return LOOPS[system][controller]


def simulator(system: str) -> str:
    """Return the simulator node of ``system`` (it keeps wall time and publishes /clock)."""
    return LOOPS[system][controllers(system)[0]][0]


def started_nodes(system: str, lockstep: bool,
                  controller: str | None = None) -> tuple[str, ...]:
    """
    Return the nodes held until the loop is complete, in the order they are started.

    The simulator; in real time also the set-point, so that the trajectory's t = 0 is the
    simulator's first sample (in lockstep it follows /clock and needs no start). Of the
    ``controller``'s loop, or of every loop of ``system`` when None.
    """
    loops = controllers(system) if controller is None else (controller,)
    nodes = dict.fromkeys(n for c in loops for n in loop_nodes(system, c))
    sim = simulator(system)
    return (sim,) + (() if lockstep else
                     tuple(n for n in nodes if n in START_PARAMETER and n != sim))


def composition(system: str, controller: str) -> tuple[str, tuple[str, ...]]:
    """
    Return the composed executable and the nodes it holds in ``controller``'s loop.

    The loop's estimator and controllers: every node but the simulator and those started
    through ``~/start`` (:data:`START_PARAMETER`), which keep their own processes.

    :raises ValueError: the system has no composition, or a node of the loop cannot be
        composed (the message names it).
    """
    nodes = [n for n in loop_nodes(system, controller) if n not in START_PARAMETER]
    for comp in COMPOSITIONS:
        if set(nodes) & set(comp.composable):
            outside = [n for n in nodes if n not in comp.composable]
            if outside:
                raise ValueError(f'{system} {controller}: {", ".join(outside)} cannot be '
                                 f'composed ({comp.name} holds {", ".join(comp.composable)})')
            return comp.name, tuple(nodes)
    raise ValueError(f'{system}: no composed mode (only '
                     f'{", ".join(c.name for c in COMPOSITIONS)})')


def uses_sim_time(node: str, lockstep: bool) -> bool:
    """Return whether ``node`` runs on /clock: in lockstep, every node but the simulator."""
    return lockstep and executable(node).lockstep_uses_sim_time


def node_settings(system: str, node: str, lockstep: bool,
                  controller: str | None = None) -> dict[str, Any]:
    """
    Return the parameters the mode sets on ``node``, over its params file.

    Its lockstep parameter, and for a node with ``~/start`` whether it starts at once
    (false for the nodes of :func:`started_nodes`). ``use_sim_time``:
    :func:`uses_sim_time`.
    """
    settings: dict[str, Any] = {executable(node).lockstep_parameter: lockstep}
    if node in START_PARAMETER:
        settings[START_PARAMETER[node]] = node not in started_nodes(system, lockstep,
                                                                    controller)
    return settings


def _loop_endpoints(system: str, controller: str, lockstep: bool) -> list[Any]:
    return [e for node in loop_nodes(system, controller)
            for e in endpoints(executable(node), lockstep=lockstep,
                               use_sim_time=uses_sim_time(node, lockstep))]


def graph_needs(system: str, controller: str, lockstep: bool, *,
                recorder: bool = False) -> dict[str, int]:
    """
    Return the subscribers each topic needs before the loop may start.

    The loop's own subscriptions, counted from the interface table: every node subscribes
    to something, so a complete count means every node is up (a lifecycle node
    configured). With ``recorder``, one more on every topic of :func:`recorded_topics`
    (so its publisher is awaited too, a topic no node subscribes to included), and on
    /clock one more for the recorder's time source.
    """
    need: dict[str, int] = {}
    for e in _loop_endpoints(system, controller, lockstep):
        if e.direction == SUB:
            need[e.topic] = need.get(e.topic, 0) + 1
    if recorder:
        for topic in recorded_topics(system, controller, lockstep):
            need[topic] = need.get(topic, 0) + 1 + (topic == '/clock')
    return need


def recorded_topics(system: str, controller: str, lockstep: bool) -> tuple[str, ...]:
    """Return the topics of ``system`` some node of the loop publishes in this mode."""
    published = {e.topic for e in _loop_endpoints(system, controller, lockstep)
                 if e.direction == PUB}
    return tuple(t.name for t in TOPICS[system] if t.name in published)

# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
The launch descriptions of the closed loops, for ``ros2 launch``.

``launch/sma_arm.launch.py`` and ``launch/plate.launch.py`` return
:func:`loop_launch_description` of their system. Which nodes run, what each mode sets on
them and how the loop is started come from :mod:`.interfaces.loops`, the table the runner
(``sma-levitation run --engine ros``) reads too: every node its own process (with
``compose:=true``, as ``--compose``, the SMA estimator and controllers in one
``sma_composed`` process), the simulator held until ``sma_start`` has seen the whole
loop in the graph.

Needs ``launch`` and ``launch_ros`` (a ROS 2 installation); nothing else in the package
imports this module.
"""

from __future__ import annotations

import os
from pathlib import Path
import time
from typing import Any

from launch import LaunchContext, LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction, SetEnvironmentVariable
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import LifecycleNode, Node

from .interfaces import executable, SYSTEMS
from .interfaces.loops import (composition, controllers, loop_nodes, node_settings,
                               recorded_topics, uses_sim_time)
from .resources import config_file, dds_profile_env, PACKAGE

__all__ = ['launch_arguments', 'loop_actions', 'loop_launch_description']

_BOOLEAN = ['true', 'false']
#: default seconds the loop may take to come up: the first launch after a build compiles
#: the kernels of sma_arm_sim and sma_ekf (about 20 s, more on a loaded machine)
TIMEOUT_S = 60.0

#: system -> what each controller runs
_CONTROLLER_HELP = {
    'sma': 'smc: EKF + sliding mode + stress PID; pid: EKF + position PID (the baseline); '
           'open-loop: EKF + sma_excitation (its programme, for identification)',
    'plate': 'modal-lqr: 15-state modal LQR; one-dof: each unit on its own sensor '
             '(the baseline)',
}


def composes(system: str) -> bool:
    """Return whether ``system`` has a composed mode (``compose:=true``)."""
    for controller in controllers(system):
        try:
            composition(system, controller)
        except ValueError:
            continue
        return True
    return False


def launch_arguments(system: str) -> list[DeclareLaunchArgument]:
    """Return the launch arguments of ``system``'s loop, with their defaults."""
    _, namespace, params = SYSTEMS[system]
    can_compose = composes(system)
    compose = DeclareLaunchArgument(
        'compose', default_value='false', choices=_BOOLEAN if can_compose else ['false'],
        description='true: the estimator and the controllers in one process (one executor, '
                    'the same nodes, parameters and topics)' if can_compose else
                    'false only: the loop has no composed mode (its controller is one node)')
    return [
        DeclareLaunchArgument(
            'namespace', default_value=namespace.lstrip('/'),
            description="namespace of every node; relative, so an including file's "
                        'PushRosNamespace goes in front of it'),
        DeclareLaunchArgument(
            'params_file', default_value=str(config_file(Path(params).name)),
            description='params file every node reads (sections keyed /**/NODE)'),
        DeclareLaunchArgument(
            'controller', default_value=controllers(system)[0],
            choices=list(controllers(system)), description=_CONTROLLER_HELP[system]),
        DeclareLaunchArgument(
            'lockstep', default_value='false', choices=_BOOLEAN,
            description='true: the simulator publishes /clock and advances one sample per '
                        'command, the other nodes use_sim_time (deterministic); false: '
                        'real time, wall-clock timers'),
        DeclareLaunchArgument(
            'record', default_value='false', choices=_BOOLEAN,
            description="true: also record the loop's topics with sma_record"),
        compose,
        DeclareLaunchArgument(
            'timeout', default_value=f'{TIMEOUT_S:g}',
            description='seconds the nodes may take to come up (the first launch after a '
                        'build compiles the kernels) before sma_start, and with '
                        'record:=true sma_record, give up (0: never)'),
        DeclareLaunchArgument(
            'bag', default_value='',
            description='bag directory of record:=true, must not exist (default: '
                        'NAMESPACE_YYYY_MM_DD-HH_MM_SS in the current directory)'),
    ]


def loop_actions(context: LaunchContext, system: str) -> list[Any]:
    """Return the actions that start ``system``'s loop, for the arguments in ``context``."""
    def arg(name: str) -> str:
        return LaunchConfiguration(name).perform(context)

    controller, namespace, params_file = arg('controller'), arg('namespace'), arg('params_file')
    lockstep, record = arg('lockstep') == 'true', arg('record') == 'true'
    timeout = arg('timeout')
    if not _seconds(timeout):
        raise ValueError(f"timeout: '{timeout}' is not a number of seconds >= 0")
    composed, members = (composition(system, controller) if arg('compose') == 'true'
                         else ('', ()))
    actions: list[Any] = []
    for name in loop_nodes(system, controller):
        if name in members:         # the composition takes the place of its first node
            if name == members[0]:
                actions.append(_composed_node(system, composed, members, namespace,
                                              params_file, lockstep))
            continue
        exe = executable(name)
        node = LifecycleNode if exe.lifecycle else Node
        actions.append(node(
            package=PACKAGE, executable=name, name=exe.node_name, namespace=namespace,
            parameters=[params_file, {**node_settings(system, name, lockstep),
                                      'use_sim_time': uses_sim_time(name, lockstep)}],
            output='screen'))
    actions.append(Node(
        package=PACKAGE, executable='sma_start', namespace=namespace,
        arguments=[system, controller, '--timeout', timeout,
                   *(['--lockstep'] if lockstep else []),
                   *(['--recorder'] if record else [])],
        output='screen'))
    if record:     # waits for the loop's publishers as long as sma_start waits for it
        bag = arg('bag') or (namespace.strip('/').replace('/', '_') or system) + '_' + (
            time.strftime('%Y_%m_%d-%H_%M_%S'))
        actions.append(Node(
            package=PACKAGE, executable='sma_record', namespace=namespace,
            arguments=['-o', bag, '--wait', timeout,
                       *(['--use-sim-time'] if lockstep else []),
                       '--topics', *recorded_topics(system, controller, lockstep)],
            output='screen'))
    return actions


def _composed_node(system: str, composed: str, members: tuple[str, ...], namespace: str,
                   params_file: str, lockstep: bool) -> Any:
    """
    Return the one process that runs ``members``.

    It gets no ``name`` (a ``__node`` remap would rename every node in it) and one
    dictionary of the mode's settings, which its nodes share.
    """
    settings: dict[str, Any] = {}
    for name in members:
        for key, value in {**node_settings(system, name, lockstep),
                           'use_sim_time': uses_sim_time(name, lockstep)}.items():
            if settings.setdefault(key, value) != value:
                raise ValueError(f'{composed}: {key} differs between its nodes')
    return Node(package=PACKAGE, executable=composed, namespace=namespace,
                arguments=['--nodes', ','.join(members)],
                parameters=[params_file, settings], output='screen')


def _seconds(text: str) -> bool:
    try:
        return 0 <= float(text) < float('inf')
    except ValueError:
        return False


def loop_launch_description(system: str) -> LaunchDescription:
    """
    Return the launch description of ``system``'s loop ('sma' or 'plate').

    Its processes get the package's Fast DDS profile, as the runner's do, unless the
    environment names one (:func:`~sma_levitation_ros.resources.dds_profile_env`).
    """
    profile = [SetEnvironmentVariable(k, v) for k, v in dds_profile_env(os.environ).items()]
    return LaunchDescription([*launch_arguments(system), *profile,
                              OpaqueFunction(function=loop_actions, args=[system])])

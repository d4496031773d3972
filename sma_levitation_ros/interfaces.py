# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
The package's ROS interfaces as data, and the generator of their documentation.

One table (:data:`EXECUTABLES`) names every node executable with its module, node class,
parameter class, node name, default namespace, the topics it publishes and subscribes
(with the QoS profile of each endpoint and when it exists) and its services; one
catalogue per system (:data:`TOPICS`) says what each topic carries, in which units;
:data:`TOOLS` lists the console scripts whose topics are chosen on the command line.
Parameters are not listed here: they come from the Params classes through
:func:`~sma_levitation_ros.params.specs`, the nodes' own source; a lifecycle executable
(``lifecycle=True``) adds the lifecycle services and the ``autostart`` parameter of
:mod:`sma_levitation_ros.nodes.lifecycle`.

``python -m sma_levitation_ros.interfaces`` prints ``docs/INTERFACES.md``; ``--write``
rewrites it and the generated blocks of ``README.md`` (between ``<!-- BEGIN GENERATED:
NAME ... -->`` and ``<!-- END GENERATED -->``); ``--check`` exits with status 1 when
either is out of date. ``test/test_interfaces.py`` checks the files against this
generator and this table against the running nodes.

No rclpy here: the table is plain data, so the documentation builds without ROS.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
import importlib
from pathlib import Path
import re
import sys
from typing import Any, Sequence

from .levitation.params import PlateModalLqrConfig, PlateOneDofConfig, PlateSimConfig
from .params import Params, ParamSpec, specs
from .sma.params import (PositionPidParams, SmaEkfConfig, SmaSetpointConfig, SmaSimConfig,
                         SmaSlidingModeConfig, StressPidParams)

__all__ = [
    'PUB', 'SUB', 'ALWAYS', 'LOCKSTEP', 'REALTIME', 'SIM_TIME', 'QosProfile', 'QOS',
    'QOS_POLICIES',
    'TopicInfo', 'TOPICS', 'NAMESPACES', 'Endpoint', 'Service', 'Executable', 'EXECUTABLES',
    'Tool', 'TOOLS',
    'BUILTIN_PARAMETERS', 'LIFECYCLE_PARAMETER', 'LIFECYCLE_SERVICES', 'InterfacesError',
    'resolve', 'endpoints', 'message_class', 'topic_classes', 'published_topics',
    'qos_override_keys', 'parameter_names',
    'lifecycle_parameter_names', 'node_level_parameters', 'qos_yaml_example', 'render_interfaces',
    'render_readme_block', 'update_readme', 'main',
]

PUB = 'publishes'
SUB = 'subscribes'

#: when an endpoint exists: always, with the node's lockstep parameter true or false, or
#: with use_sim_time true (rclpy's own /clock subscription)
ALWAYS = 'always'
LOCKSTEP = 'lockstep'
REALTIME = 'real time'
SIM_TIME = 'use_sim_time'

#: the QoS policies QoSOverridingOptions.with_default_policies() declares a parameter for
QOS_POLICIES = ('history', 'depth', 'reliability')

#: parameters rclpy declares on every node, besides the Params class's and the QoS ones
BUILTIN_PARAMETERS = ('use_sim_time', 'start_type_description_service')

#: the parameter every lifecycle node declares (nodes/lifecycle.py): name, default,
#: description (the node's read-only descriptor says the same)
LIFECYCLE_PARAMETER = ('autostart', True,
                       'configure and activate at start-up (false: wait unconfigured for a '
                       'lifecycle manager or `ros2 lifecycle set`)')

INTERFACES_MD = Path('docs') / 'INTERFACES.md'
README_MD = Path('README.md')
REGENERATE = 'python -m sma_levitation_ros.interfaces --write'


class InterfacesError(RuntimeError):
    """A documentation file cannot be generated or updated; the message says why."""


@dataclass(frozen=True)
class QosProfile:
    """QoS of one kind of endpoint, in the words of ``ros2 topic info -v``."""

    reliability: str
    durability: str
    history: str
    depth: int
    overridable: bool
    where: str
    why: str

    def summary(self) -> str:
        """Return e.g. ``reliable, transient_local, keep_last 100``."""
        return f'{self.reliability}, {self.durability}, {self.history} {self.depth}'


#: every QoS profile the nodes use (nodes/common.py and rclpy's time source)
QOS: dict[str, QosProfile] = {
    'sample': QosProfile(
        'reliable', 'transient_local', 'keep_last', 100, True,
        'nodes/common.py `qos_publisher()`',
        'every data publisher: a reader that is slow or matched late (a recorder) still '
        'gets every sample; volatile and best-effort readers match it too'),
    'control': QosProfile(
        'reliable', 'volatile', 'keep_last', 1, True,
        'nodes/common.py `qos_control(lockstep=True)`',
        'control inputs in lockstep: a node acts on the newest sample, none is lost'),
    'control_rt': QosProfile(
        'best_effort', 'volatile', 'keep_last', 1, True,
        'nodes/common.py `qos_control(lockstep=False)`',
        'control inputs in real time: a reliable reader would hold every later sample back '
        'until a lost one is repaired (measured: set-points 2 s late after a stall)'),
    'clock': QosProfile(
        'reliable', 'volatile', 'keep_last', 10, True,
        'nodes/common.py `qos_reliable(10)`',
        "sma_setpoint's own /clock input: one set-point per simulated sample"),
    'diagnostics': QosProfile(
        'reliable', 'volatile', 'keep_last', 10, False,
        'nodes/common.py `Diagnostics`',
        'one status per node and period'),
    'time_source': QosProfile(
        'best_effort', 'volatile', 'keep_last', 1, False,
        "rclpy's time source",
        'created by rclpy itself when use_sim_time is true; drives the node clock'),
}


@dataclass(frozen=True)
class TopicInfo:
    """What a topic carries."""

    name: str
    type: str  # noqa: A003 - ROS's word, e.g. 'sensor_msgs/msg/JointState'
    content: str
    source_note: str = ''
    sink_note: str = ''


@dataclass(frozen=True)
class Endpoint:
    """One publisher or subscription of a node."""

    topic: str
    direction: str
    qos: str
    when: str = ALWAYS


@dataclass(frozen=True)
class Service:
    """One service a node offers."""

    name: str
    type: str  # noqa: A003 - ROS's word, e.g. 'std_srvs/srv/Trigger'
    description: str


@dataclass(frozen=True)
class Executable:
    """One console script: a node and its interfaces."""

    name: str
    system: str
    module: str
    node_class: str
    config: type[Params]
    node_name: str
    role: str
    lockstep_parameter: str
    lockstep_uses_sim_time: bool
    live: tuple[str, ...]
    endpoints: tuple[Endpoint, ...]
    services: tuple[Service, ...] = ()
    #: what deactivate does, for a lifecycle node (nodes/lifecycle.py); '' for a plain node
    deactivate: str = ''

    @property
    def lifecycle(self) -> bool:
        """Say whether the node is a managed node (rclpy lifecycle)."""
        return bool(self.deactivate)

    @property
    def namespace(self) -> str:
        """Return the default namespace: the runner's."""
        return NAMESPACES[self.system]

    def is_live(self, name: str) -> bool:
        """Return whether parameter ``name`` may change while the node runs."""
        return any(name == k or (k.endswith('.') and name.startswith(k)) for k in self.live)


@dataclass(frozen=True)
class Tool:
    """A console script that is a command-line tool, not a node with a Params class."""

    name: str
    module: str
    node_name: str
    role: str
    interfaces: str


#: system -> (title, default namespace the runner uses, params file)
SYSTEMS = {
    'sma': ('SMA arm', '/sma_arm', 'config/sma_arm.yaml'),
    'plate': ('Levitated plate', '/plate', 'config/plate.yaml'),
}
NAMESPACES = {system: ns for system, (_, ns, _) in SYSTEMS.items()}

_JS = 'sensor_msgs/msg/JointState'
_FP = 'sensor_msgs/msg/FluidPressure'
_TEMP = 'sensor_msgs/msg/Temperature'
_F64 = 'std_msgs/msg/Float64'
_F64A = 'std_msgs/msg/Float64MultiArray'
_CLOCK = 'rosgraph_msgs/msg/Clock'
_DIAG = 'diagnostic_msgs/msg/DiagnosticArray'
_TRIGGER = 'std_srvs/srv/Trigger'
_LC = 'lifecycle_msgs/srv/'

#: system -> its topics, in the order the documentation lists them
TOPICS: dict[str, tuple[TopicInfo, ...]] = {
    'sma': (
        TopicInfo('joint_states', _JS,
                  'joint `arm`: position = measured θ (rad), **effort = the wire voltage the '
                  'amplifier applied over the sample interval ending at the stamp (V)**, the '
                  "EKF's prediction input (optional: without effort it predicts with the "
                  'commands); stamp = sample time',
                  source_note='or an encoder'),
        TopicInfo('wire_voltage', _F64, 'wire voltage (V), clamped to [0, max_voltage]',
                  sink_note='or an amplifier'),
        TopicInfo('angle_setpoint', _JS,
                  'position θ_d (rad), velocity θ̇_d (rad/s), **effort = θ̈_d (rad/s²)**'),
        TopicInfo('state_estimate', _JS, 'θ̂ (rad), ω̂ (rad/s)'),
        TopicInfo('stress_estimate', _FP, 'σ̂ (Pa), variance (Pa²)'),
        TopicInfo('temperature_estimate', _TEMP, 'T̂ (°C), variance (°C²)'),
        TopicInfo('stress_setpoint', _FP, 'σ_d (Pa)'),
        TopicInfo('true_state', _JS, 'true θ (rad), ω (rad/s)'),
        TopicInfo('true_stress', _FP, 'true σ (Pa)'),
        TopicInfo('true_temperature', _TEMP, 'true T (°C)'),
        TopicInfo('true_martensite_fraction', _F64, 'true ξ (0…1)'),
        TopicInfo('/clock', _CLOCK, 'simulated time (lockstep only)'),
        TopicInfo('/diagnostics', _DIAG,
                  'per node: counters, stale inputs (ERROR), rejected inputs (WARN), '
                  'deadline misses, filter health'),
    ),
    'plate': (
        TopicInfo('gap_sensors', _JS,
                  'names `gap_1`…`gap_5`: position = gap displacement from equilibrium (m), '
                  'effort = dynamic coil current (A); stamp = sample time',
                  source_note='or the rig'),
        TopicInfo('coil_voltage', _F64A,
                  'layout label `coil`, size 5: dynamic coil voltages (V), clamped to the '
                  'read-only amplifier limit; none while the gap input is stale (plate_sim '
                  'then applies its `fallback`)',
                  sink_note='or the amplifiers'),
        TopicInfo('modal_state', _JS,
                  "names `mode_1`…`mode_M`, the plant model's M coordinates (5 with "
                  '`model.kind: five-mode`): position W_i (m), velocity Ẇ_i (m/s); '
                  'effort = true dynamic coil current of unit i (A, five values); ground truth'),
        TopicInfo('/clock', _CLOCK, 'simulated time (lockstep only)'),
        TopicInfo('/diagnostics', _DIAG,
                  'per node: counters, stale inputs, rejected inputs, deadline misses; a '
                  'touchdown is an ERROR event (the simulator stops)'),
    ),
}

_START_SIM = Service('~/start', _TRIGGER,
                     'start stepping (success false if already running); used with '
                     '`node.autostart: false`')
_START_SETPOINT = Service('~/start', _TRIGGER,
                          'start the trajectory (t = 0 at the next publication); used '
                          'with `autostart: false`')


#: the services of every lifecycle node (rclpy's LifecycleNode)
LIFECYCLE_SERVICES: tuple[Service, ...] = (
    Service('~/change_state', _LC + 'ChangeState',
            'trigger a transition (`configure`, `activate`, `deactivate`, `cleanup`, '
            '`shutdown`); `ros2 lifecycle set`'),
    Service('~/get_state', _LC + 'GetState', 'the current state; `ros2 lifecycle get`'),
    Service('~/get_available_states', _LC + 'GetAvailableStates', 'every state'),
    Service('~/get_available_transitions', _LC + 'GetAvailableTransitions',
            'the transitions possible from the current state; `ros2 lifecycle list`'),
    Service('~/get_transition_graph', _LC + 'GetAvailableTransitions', 'every transition'),
)

_STOP_OUTPUT = ('stops publishing: the nodes downstream go stale and the stress PID '
                'commands 0 V')
_ZERO_VOLT = 'publishes 0 V on `wire_voltage` once, then nothing until activated again'
_NO_COMMAND = ("stops commanding (the amplifiers' command timeout takes over: plate_sim's "
               '`fallback`), as on stale input')


def _pubs(*topics: str, qos: str = 'sample') -> tuple[Endpoint, ...]:
    return tuple(Endpoint(t, PUB, qos) for t in topics)


def _subs(*topics: str) -> tuple[Endpoint, ...]:
    """Control subscriptions: reliable in lockstep, best effort in real time."""
    return tuple(Endpoint(t, SUB, qos, when) for t in topics
                 for qos, when in (('control', LOCKSTEP), ('control_rt', REALTIME)))


_DIAG_PUB = Endpoint('/diagnostics', PUB, 'diagnostics')
_CLOCK_PUB = Endpoint('/clock', PUB, 'sample', LOCKSTEP)
_TIME_SOURCE = Endpoint('/clock', SUB, 'time_source', SIM_TIME)


def _exe(name: str, system: str, module: str, node_class: str, config: type[Params],
         role: str, endpoints: Sequence[Endpoint], *, live: Sequence[str] = (),
         services: Sequence[Service] = (), sim: bool = False,
         deactivate: str = '') -> Executable:
    return Executable(
        name=name, system=system, module=f'sma_levitation_ros.nodes.{module}',
        node_class=node_class, config=config, node_name=name, role=role,
        lockstep_parameter='node.lockstep' if sim else 'loop.lockstep',
        lockstep_uses_sim_time=not sim, live=tuple(live),
        endpoints=tuple(endpoints) + (() if sim else (_TIME_SOURCE,)),
        services=tuple(services) + (LIFECYCLE_SERVICES if deactivate else ()),
        deactivate=deactivate)


#: every node executable (setup.py console_scripts), in the README's order
EXECUTABLES: tuple[Executable, ...] = (
    _exe('sma_arm_sim', 'sma', 'sma_arm_sim', 'SmaArmSim', SmaSimConfig,
         'plant: integrates the arm, wire and heat equations; measured angle with noise; '
         'ground truth',
         _pubs('joint_states', 'true_state', 'true_stress', 'true_temperature',
               'true_martensite_fraction') + (_CLOCK_PUB, _DIAG_PUB) + _subs('wire_voltage'),
         live=('sensor.angle_noise_std',), services=(_START_SIM,), sim=True),
    _exe('sma_ekf', 'sma', 'sma_ekf', 'SmaEkfNode', SmaEkfConfig,
         'EKF on θ, ω, σ, T, ξ from the angle and the applied voltage',
         _pubs('state_estimate', 'stress_estimate', 'temperature_estimate') + (_DIAG_PUB,)
         + _subs('joint_states', 'wire_voltage'), deactivate=_STOP_OUTPUT),
    _exe('sma_sliding_mode', 'sma', 'sma_sliding_mode', 'SmaSlidingModeNode',
         SmaSlidingModeConfig,
         'eq. 14: angle set-point + estimate → stress set-point',
         _pubs('stress_setpoint') + (_DIAG_PUB,) + _subs('state_estimate', 'angle_setpoint'),
         live=('smc.',), deactivate=_STOP_OUTPUT),
    _exe('sma_stress_pid', 'sma', 'sma_stress_pid', 'SmaStressPidNode', StressPidParams,
         'stress set-point + estimate → wire voltage, clamped to `[0, max_voltage]`',
         _pubs('wire_voltage') + (_DIAG_PUB,) + _subs('stress_setpoint', 'stress_estimate'),
         live=('pid.',), deactivate=_ZERO_VOLT),
    _exe('sma_setpoint', 'sma', 'sma_setpoint', 'SmaSetpointNode', SmaSetpointConfig,
         'step / repeating step / ramp / sine with analytic derivatives',
         _pubs('angle_setpoint') + (_DIAG_PUB, Endpoint('/clock', SUB, 'clock', LOCKSTEP)),
         live=('reference',), services=(_START_SETPOINT,)),
    _exe('sma_position_pid', 'sma', 'sma_position_pid', 'SmaPositionPidNode',
         PositionPidParams,
         'baseline: angle error → wire voltage',
         _pubs('wire_voltage') + (_DIAG_PUB,) + _subs('joint_states', 'angle_setpoint'),
         live=('pid.',), deactivate=_ZERO_VOLT),
    _exe('plate_sim', 'plate', 'plate_sim', 'PlateSimNode', PlateSimConfig,
         'plate plant: five gap sensors and coil currents, five coil voltages in; modal '
         'ground truth',
         _pubs('gap_sensors', 'modal_state') + (_CLOCK_PUB, _DIAG_PUB) + _subs('coil_voltage'),
         services=(_START_SIM,), sim=True),
    _exe('plate_modal_lqr', 'plate', 'plate_modal_lqr', 'PlateModalLqrNode',
         PlateModalLqrConfig,
         '15-state discrete LQR with a current estimator → five coil voltages',
         _pubs('coil_voltage') + (_DIAG_PUB,) + _subs('gap_sensors'),
         deactivate=_NO_COMMAND),
    _exe('plate_one_dof', 'plate', 'plate_one_dof', 'PlateOneDofNode', PlateOneDofConfig,
         'baseline: each unit on its own sensor → five coil voltages',
         _pubs('coil_voltage') + (_DIAG_PUB,) + _subs('gap_sensors'),
         deactivate=_NO_COMMAND),
)


#: console scripts that are tools: their topics are chosen on the command line
TOOLS: tuple[Tool, ...] = (
    Tool('sma_record', 'sma_levitation_ros.nodes.sma_record', 'sma_record',
         'records topics to a rosbag2 (MCAP), like `ros2 bag record`; `--reindex DIR` '
         'repairs a bag whose recorder was killed',
         'subscribes to the topics named on the command line (or every visible one with '
         '`--all`), each with its type and a QoS that matches every offer, taken from the '
         "graph; no parameters besides rclpy's (`--use-sim-time` sets `use_sim_time`), "
         'no services besides the parameter services; `sma_record --help` lists the '
         'options'),
)


# ------------------------------------------------------------------------ queries
def resolve(name: str, namespace: str, node_name: str = '') -> str:
    """Return the fully qualified name of a relative, absolute or private (``~/``) name."""
    if name.startswith('/'):
        return name
    if name.startswith('~/'):
        return f'{namespace.rstrip("/")}/{node_name}/{name[2:]}'
    return f'{namespace.rstrip("/")}/{name}'


def _applies(when: str, lockstep: bool, use_sim_time: bool) -> bool:
    return (when == ALWAYS or (when == LOCKSTEP and lockstep)
            or (when == REALTIME and not lockstep) or (when == SIM_TIME and use_sim_time))


def message_class(type_name: str) -> Any:
    """Return the message class of a type name, e.g. ``sensor_msgs/msg/JointState``."""
    package, kind, name = type_name.split('/')
    return getattr(importlib.import_module(f'{package}.{kind}'), name)


def topic_classes(system: str) -> tuple[tuple[str, Any], ...]:
    """Return (name, message class) of every topic of ``system``, in table order."""
    return tuple((t.name, message_class(t.type)) for t in TOPICS[system])


def published_topics(system: str) -> dict[str, tuple[str, ...]]:
    """Return node executable -> the topics it may publish, /diagnostics left out."""
    return {exe.name: tuple(dict.fromkeys(e.topic for e in exe.endpoints
                                          if e.direction == PUB and e.topic != '/diagnostics'))
            for exe in EXECUTABLES if exe.system == system}


def endpoints(exe: Executable, *, lockstep: bool, use_sim_time: bool) -> list[Endpoint]:
    """Return the endpoints the node has with these settings, in table order."""
    return [e for e in exe.endpoints if _applies(e.when, lockstep, use_sim_time)]


def qos_override_keys(exe: Executable, namespace: str, *, lockstep: bool,
                      use_sim_time: bool) -> list[str]:
    """Return the ``qos_overrides.*`` parameters the node declares with these settings."""
    keys = []
    for e in endpoints(exe, lockstep=lockstep, use_sim_time=use_sim_time):
        if QOS[e.qos].overridable:
            kind = 'publisher' if e.direction == PUB else 'subscription'
            keys += [f'qos_overrides.{resolve(e.topic, namespace)}.{kind}.{policy}'
                     for policy in QOS_POLICIES]
    return keys


def parameter_names(exe: Executable, namespace: str, *, lockstep: bool,
                    use_sim_time: bool) -> set[str]:
    """
    Return every parameter the node declares once configured.

    rclpy's, the lifecycle node's ``autostart``, the Params class's and the QoS ones.
    """
    return (set(BUILTIN_PARAMETERS) | lifecycle_parameter_names(exe)
            | {s.name for s in specs(exe.config)}
            | set(qos_override_keys(exe, namespace, lockstep=lockstep,
                                    use_sim_time=use_sim_time)))


def lifecycle_parameter_names(exe: Executable) -> set[str]:
    """Return the parameters a node has before it is configured, besides rclpy's."""
    return {LIFECYCLE_PARAMETER[0]} if exe.lifecycle else set()


def node_level_parameters(names: Sequence[str]) -> dict[str, tuple[str, ...]]:
    """
    Return per node the parameters it takes besides its Params: rclpy's and ``autostart``.

    ``names`` are executables' node names (the params-file sections of a loop).
    """
    by_name = {e.name: e for e in EXECUTABLES}
    return {n: BUILTIN_PARAMETERS + tuple(sorted(lifecycle_parameter_names(by_name[n])))
            for n in names}


def qos_yaml_example(namespace: str = NAMESPACES['sma']) -> str:
    """
    Return a params file that overrides QoS of two SMA endpoints in ``namespace``.

    sma_ekf takes the angle best-effort with a depth of 5; sma_stress_pid keeps 10
    voltage commands instead of 100 for late-joining readers.
    """
    return (
        '/**/sma_ekf:\n'
        '  ros__parameters:\n'
        '    qos_overrides:\n'
        f'      {resolve("joint_states", namespace)}:\n'
        '        subscription:\n'
        '          reliability: best_effort\n'
        '          depth: 5\n'
        '/**/sma_stress_pid:\n'
        '  ros__parameters:\n'
        '    qos_overrides:\n'
        f'      {resolve("wire_voltage", namespace)}:\n'
        '        publisher:\n'
        '          depth: 10\n')


def _topic(system: str, name: str) -> TopicInfo:
    for info in TOPICS[system]:
        if info.name == name:
            return info
    raise KeyError(f'{system}: topic {name!r} is not in TOPICS')


# ------------------------------------------------------------------------ markdown
def _cell(text: Any) -> str:
    return str(text).replace('\n', ' ').replace('|', '\\|')


def _row(*cells: Any) -> str:
    return '| ' + ' | '.join(_cell(c) for c in cells) + ' |'


def _table(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> list[str]:
    return [_row(*header), '|' + '---|' * len(header)] + [_row(*r) for r in rows]


def _code(text: str) -> str:
    return f'`{text}`'


def _value(v: Any) -> str:
    if isinstance(v, bool):
        return 'true' if v else 'false'
    if isinstance(v, float):
        if v == 0.0 or 1e-4 <= abs(v) < 1e5:
            return repr(v)
        for digits in range(1, 18):        # the shortest exponent form that reads back
            text = f'{v:.{digits}g}'
            if float(text) == v:
                return text
        return repr(v)
    if isinstance(v, str):
        return f'"{v}"'
    return str(v)


def _when(when: str) -> str:
    return {ALWAYS: 'always', LOCKSTEP: 'lockstep only', REALTIME: 'real time only',
            SIM_TIME: 'with `use_sim_time: true`'}[when]


def _names(exes: Sequence[Executable]) -> str:
    return ', '.join(_code(e.name) for e in exes)


def _from_to(system: str, info: TopicInfo) -> str:
    members = [e for e in EXECUTABLES if e.system == system]
    pubs = [e for e in members if any(p.topic == info.name and p.direction == PUB
                                      for p in e.endpoints)]
    subs = [e for e in members if any(s.topic == info.name and s.direction == SUB
                                      and s.qos != 'time_source' for s in e.endpoints)]
    clock_readers = [e for e in members if any(s.topic == info.name and s.qos == 'time_source'
                                               for s in e.endpoints)]
    src = 'every node' if pubs == members else _names(pubs)
    if info.source_note:
        src += f' ({info.source_note})'
    if clock_readers:
        dst = 'every other node (`use_sim_time`)'
    elif subs:
        dst = _names(subs)
    else:
        dst = 'recorders, monitors'
    if info.sink_note:
        dst += f' ({info.sink_note})'
    return f'{src} → {dst}'


def render_readme_block(name: str) -> str:
    """
    Return the text of README's generated block ``name`` (``topics sma``, ``topics plate``).

    :raises InterfacesError: an unknown block name.
    """
    kind, _, system = name.partition(' ')
    if kind != 'topics' or system not in TOPICS:
        raise InterfacesError(f'README.md: unknown generated block {name!r} (known: '
                              + ', '.join(f'topics {s}' for s in TOPICS) + ')')
    rows = [(_code(t.name), t.type, t.content, _from_to(system, t)) for t in TOPICS[system]]
    return '\n'.join(_table(('topic', 'type', 'content, units', 'from → to'), rows)) + '\n'


def _parameter_rows(exe: Executable) -> list[tuple[str, ...]]:
    rows: list[tuple[str, ...]] = []
    for s in specs(exe.config):
        rows.append((_code(s.name), s.type.__name__, _code(_value(s.default)), s.unit or '–',
                     _range(s), 'yes' if s.read_only else '', 'yes' if exe.is_live(s.name)
                     else '', s.description))
    return rows


def _range(s: ParamSpec) -> str:
    if s.choices:
        return 'one of ' + ', '.join(_code(c) for c in s.choices)
    return s.range_text()


def _endpoint_rows(exe: Executable, direction: str) -> list[tuple[str, ...]]:
    rows: list[tuple[str, ...]] = []
    kind = 'publisher' if direction == PUB else 'subscription'
    for e in exe.endpoints:
        if e.direction != direction:
            continue
        q = QOS[e.qos]
        override = (_code(f'qos_overrides.{resolve(e.topic, exe.namespace)}.{kind}.<policy>')
                    if q.overridable else 'none')
        rows.append((_code(e.topic), _topic(exe.system, e.topic).type, q.summary(),
                     _when(e.when), override))
    return rows


def _executable_section(exe: Executable) -> list[str]:
    _, ns, params_file = SYSTEMS[exe.system]
    out = [f'### `{exe.name}`', '',
           f'{exe.role}. Node `{exe.node_name}`, class `{exe.module}.{exe.node_class}`, '
           f'default namespace `{ns}`:', '',
           '```sh',
           f'ros2 run sma_levitation_ros {exe.name} --ros-args -r __ns:={ns} \\',
           f'    --params-file install/sma_levitation_ros/share/sma_levitation_ros/'
           f'{params_file}',
           '```', '',
           f'Lockstep: `{exe.lockstep_parameter}: true`'
           + (' and `use_sim_time: true`.' if exe.lockstep_uses_sim_time
              else ' (it keeps wall time and publishes `/clock`).'), '']
    for direction, label in ((PUB, 'Publishes'), (SUB, 'Subscribes')):
        rows = _endpoint_rows(exe, direction)
        out += [f'{label}:', ''] + _table(('topic', 'type', 'QoS', 'when', 'QoS override'),
                                          rows) + ['']
    if exe.services:
        out += ['Services:', '']
        out += _table(('service', 'full name', 'type', 'what it does'),
                      [(_code(s.name), _code(resolve(s.name, ns, exe.node_name)), s.type,
                        s.description) for s in exe.services]) + ['']
    else:
        out += ['Services: none besides the parameter services every node has.', '']
    if exe.lifecycle:
        name, default, description = LIFECYCLE_PARAMETER
        out += [f'Lifecycle: a managed node (see "Lifecycle" above), parameter `{name}` '
                f'(bool, default `{_value(default)}`, read-only: {description}). '
                f'Deactivate {exe.deactivate}.', '']
    n = len(specs(exe.config))
    out += [f'Parameters ({n}, class `{exe.config.__module__}.{exe.config.__name__}`, '
            f'section `/**/{exe.node_name}` of `{params_file}`, which holds these defaults):',
            '']
    out += _table(('name', 'type', 'default', 'unit', 'range', 'read-only', 'live',
                   'description'), _parameter_rows(exe)) + ['']
    return out


def _lifecycle_section() -> list[str]:
    managed = [e for e in EXECUTABLES if e.lifecycle]
    plain = [e for e in EXECUTABLES if not e.lifecycle]
    name, _, _ = LIFECYCLE_PARAMETER
    ns = NAMESPACES['sma']
    return [
        '### Lifecycle', '',
        f'{_names(managed)} are lifecycle (managed) nodes; {_names(plain)} are plain '
        f'nodes. With `{name}: true` (the default) a lifecycle node configures and '
        'activates itself at start-up, so `ros2 run` behaves as for a plain node and a bad '
        'params file stops it with one line (exit status 2). With '
        f'`{name}: false` it waits unconfigured, with no parameters but `{name}` and '
        "rclpy's, and no topics, for a lifecycle manager or `ros2 lifecycle set`:", '',
        '```sh',
        f'ros2 run sma_levitation_ros sma_stress_pid --ros-args -r __ns:={ns} '
        f'-p {name}:=false &',
        f'ros2 lifecycle set {ns}/sma_stress_pid configure   # parameters, topics',
        f'ros2 lifecycle set {ns}/sma_stress_pid activate    # output on',
        f'ros2 lifecycle set {ns}/sma_stress_pid deactivate  # 0 V once, then nothing',
        f'ros2 lifecycle set {ns}/sma_stress_pid cleanup     # topics, parameters gone',
        '```', '',
        '- **configure** declares the parameters (from the params file and `-p`, read '
        'anew each time), validates them, builds the controller or filter and creates '
        'the topics and timers. A bad value or unknown key fails the transition, with the '
        'reason in the log, and the node stays unconfigured.',
        '- **activate** starts fresh (PID, estimator and input pairing reset) and turns '
        'the output on.',
        "- **deactivate** commands the node's safe output (below, per node); inputs are "
        'then ignored and counted (`ignored_inputs` in the diagnostics) and nothing is '
        'published on the output topics. `/diagnostics` keeps reporting, with the '
        'lifecycle state (`lifecycle_state`).',
        '- **cleanup** destroys the topics and timers and undeclares the parameters; '
        '**shutdown** does the same, after a deactivate when active. A node process '
        'takes the shutdown transition when it gets SIGINT (Ctrl-C) or SIGTERM, so an '
        'active `sma_stress_pid` or `sma_position_pid` leaves 0 V behind before it '
        "exits (status 0); after SIGKILL only the amplifier's command timeout is left.",
        '',
        'Besides the services listed, rclpy publishes each transition on '
        '`~/transition_event` (`lifecycle_msgs/msg/TransitionEvent`).', '',
    ]


def render_interfaces() -> str:
    """Return the text of docs/INTERFACES.md."""
    out = [
        '<!-- Copyright 2026 sma_levitation_ros developers -->',
        '<!-- SPDX-License-Identifier: Apache-2.0 -->',
        f'<!-- Generated by `{REGENERATE}` from sma_levitation_ros/interfaces.py and the '
        'Params classes: edit those, not this file. test/test_interfaces.py fails when it '
        'is out of date, or when the table differs from what the nodes create. -->',
        '',
        '# Interfaces of sma_levitation_ros',
        '',
        'Every executable with its topics, services and parameters. Topic names are '
        "relative to the node's namespace unless they start with `/`; the runner "
        '(`sma-levitation run`) uses the default namespaces below, and '
        '`-r __ns:=/other` moves a node. SI units and radians everywhere (REP 103); '
        'temperatures in °C. Types are as `ros2 topic type` prints them.',
        '',
        'Two ways to run: **real time** (the default: wall-clock timers) and **lockstep** '
        '(the simulator advances one sample per command and publishes `/clock`; every '
        'other node sets `use_sim_time: true` and its lockstep parameter). Endpoints '
        'marked "lockstep only" or "with `use_sim_time: true`" exist only then.',
        '',
        '## Executables',
        '',
    ]
    out += _table(('executable', 'node', 'default namespace', 'parameters', 'role'),
                  [(_code(e.name), _code(e.node_name), _code(e.namespace),
                    _code(e.config.__name__), e.role) for e in EXECUTABLES])
    out += ['', 'Tools (console scripts whose topics are chosen on the command line):', '']
    out += _table(('executable', 'node', 'role', 'interfaces'),
                  [(_code(t.name), _code(t.node_name), t.role, t.interfaces) for t in TOOLS])
    out += ['', '## Topics', '']
    for system, (title, ns, _) in SYSTEMS.items():
        out += [f'### {title} (namespace `{ns}`)', '', render_readme_block(f'topics {system}')]
    out += ['## QoS profiles', '',
            'Every endpoint uses one of these. "Overridable" ones declare the standard '
            'rclpy QoS parameters (see "Overriding QoS" below).', '']
    out += _table(('profile', 'reliability', 'durability', 'history, depth', 'overridable',
                   'defined in', 'what for'),
                  [(_code(k), q.reliability, q.durability, f'{q.history} {q.depth}',
                    'yes' if q.overridable else 'no', q.where, q.why)
                   for k, q in QOS.items()])
    out += ['', '## Nodes', '',
            "Besides the parameters listed, every node has rclpy's "
            + ', '.join(_code(p) for p in BUILTIN_PARAMETERS)
            + ' and its parameter services (`~/describe_parameters`, `~/get_parameters`, '
            '`~/set_parameters`, …). "live" parameters may change while the node runs '
            '(`ros2 param set`); every other change is refused with a reason. A value '
            'outside its range is refused; an unknown key stops the node at start-up.', '']
    out += _lifecycle_section()
    for exe in EXECUTABLES:
        out += _executable_section(exe)
    ex_ns = NAMESPACES['sma']
    out += [
        '## Overriding QoS', '',
        'Each overridable endpoint declares three read-only parameters, '
        '`qos_overrides.<fully qualified topic>.<publisher|subscription>.<policy>` with '
        '`<policy>` one of ' + ', '.join(_code(p) for p in QOS_POLICIES) + ' '
        "(rclpy's `QoSOverridingOptions.with_default_policies()`); the topic is the "
        'resolved name, namespace included. Values: `reliability`: `reliable`, '
        '`best_effort` or `system_default`; `history`: `keep_last`, `keep_all` or '
        '`system_default`; `depth`: an integer. Durability is not overridable. They are '
        'read once, when the endpoint is created: set them in a params file or with `-p`, '
        'not with `ros2 param set`.', '',
        'A params file (here for namespace `' + ex_ns + '`):', '',
        '```yaml',
        qos_yaml_example(ex_ns).rstrip('\n'),
        '```', '',
        'or on the command line:', '',
        '```sh',
        f'ros2 run sma_levitation_ros sma_stress_pid --ros-args -r __ns:={ex_ns} \\',
        f'    -p qos_overrides.{ex_ns}/wire_voltage.publisher.reliability:=best_effort',
        '```', '',
        'A best-effort publisher does not match a reliable subscription: make the '
        "readers (the other nodes' control subscriptions are reliable) best-effort too. "
        'The runner (`sma-levitation run --engine ros`) sets '
        "`qos_overrides.<topic>.publisher.depth` itself to the run's length so that its "
        "recorder loses nothing. `/diagnostics` and rclpy's own `/clock` subscription "
        'have no override parameters.', '',
        'A `qos_overrides.*` key that names no endpoint or policy of the node (a '
        'misspelled topic) is refused at start-up by name, like any unknown parameter. '
        "The runner's `--params` file "
        'takes the parameters of the Params classes and refuses `qos_overrides` '
        'keys, with the reason (it sets QoS by mode); give them to `ros2 run` (or a '
        "launch file) instead. It accepts `use_sim_time` and a lifecycle node's "
        '`autostart`, which it sets itself, and prints a note for each.', '',
    ]
    return '\n'.join(out)


# ------------------------------------------------------------------------ README blocks
_BLOCK = re.compile(
    r'(?P<begin>^<!-- BEGIN GENERATED: (?P<name>[a-z]+ [a-z]+)\b[^\n]*-->\n)'
    r'(?P<body>.*?)'
    r'(?P<end>^<!-- END GENERATED -->$)', re.S | re.M)

#: the blocks README.md must hold
README_BLOCKS = tuple(f'topics {system}' for system in TOPICS)


def update_readme(text: str) -> str:
    """
    Return README text with every generated block rewritten.

    :raises InterfacesError: an unknown block, or a block of README_BLOCKS missing.
    """
    found = [m.group('name') for m in _BLOCK.finditer(text)]
    missing = [b for b in README_BLOCKS if b not in found]
    if missing:
        raise InterfacesError(f'README.md has no generated block {missing[0]!r}: add '
                              f'"<!-- BEGIN GENERATED: {missing[0]} -->" and '
                              '"<!-- END GENERATED -->" lines where it belongs')
    return _BLOCK.sub(lambda m: m.group('begin') + render_readme_block(m.group('name'))
                      + m.group('end'), text)


def _root() -> Path:
    return Path(__file__).resolve().parents[1]


def _outputs(root: Path) -> dict[Path, str]:
    readme = root / README_MD
    if not readme.is_file() or not (root / 'package.xml').is_file():
        raise InterfacesError(f'{root} is not the source tree (no README.md and '
                              'package.xml): pass --root')
    return {root / INTERFACES_MD: render_interfaces(),
            readme: update_readme(readme.read_text(encoding='utf-8'))}


def main(argv: Sequence[str] | None = None) -> int:
    """
    Print docs/INTERFACES.md, or write / check it and README's generated blocks.

    :param argv: command-line arguments (default: ``sys.argv[1:]``).
    :return: exit status: 0, 1 when ``--check`` finds a file out of date, 2 on an error.
    """
    parser = argparse.ArgumentParser(
        prog='python -m sma_levitation_ros.interfaces',
        description='Generate the interface documentation from the code.')
    mode = parser.add_mutually_exclusive_group()
    mode.add_argument('--write', action='store_true',
                      help='rewrite docs/INTERFACES.md and the generated README.md blocks')
    mode.add_argument('--check', action='store_true',
                      help='exit 1 if docs/INTERFACES.md or README.md is out of date')
    parser.add_argument('--root', type=Path, default=None,
                        help='source tree (default: the one this module is in)')
    args = parser.parse_args(argv)
    if not (args.write or args.check):
        sys.stdout.write(render_interfaces())
        return 0
    try:
        outputs = _outputs(args.root or _root())
    except InterfacesError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    stale = [p for p, text in outputs.items()
             if not p.is_file() or p.read_text(encoding='utf-8') != text]
    if args.check:
        for p in stale:
            print(f'{p} is out of date: run {REGENERATE}', file=sys.stderr)
        return 1 if stale else 0
    for p in stale:
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(outputs[p], encoding='utf-8')
        print(f'wrote {p}', file=sys.stderr)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())

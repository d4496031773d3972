# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
The package's ROS interfaces as data: the one source the nodes and the docs read.

One table (:data:`EXECUTABLES`) names every node executable with its module, node class,
parameter class, node name, default namespace, live parameters, the topics it publishes
and subscribes (with the QoS profile of each endpoint and when it exists) and its
services; one catalogue per system (:data:`TOPICS`) says what each topic carries, in
which units; :data:`QOS` holds the numbers of every QoS profile; :data:`TOOLS` lists the
console scripts whose topics are chosen on the command line. The nodes take their
names, live parameters and QoS from here (:mod:`sma_levitation_ros.nodes.qos`), so the
table cannot drift from them. Parameters themselves come from the Params classes
through :func:`~sma_levitation_ros.params.specs`; a lifecycle executable
(``lifecycle=True``) adds the lifecycle services and the :data:`LIFECYCLE_PARAMETER`.

:mod:`.docs` renders docs/INTERFACES.md and README.md's topic tables from this table
(``python -m sma_levitation_ros.interfaces --write``).

No rclpy here: the table is plain data, so the documentation builds without ROS.
"""

from __future__ import annotations

from dataclasses import dataclass
import importlib
from typing import Any, Sequence

from ..levitation.params import PlateModalLqrConfig, PlateOneDofConfig, PlateSimConfig
from ..params import Params, specs
from ..sma.params import (PositionPidParams, SmaEkfConfig, SmaExcitationConfig,
                          SmaSetpointConfig, SmaSimConfig, SmaSlidingModeConfig,
                          StressPidParams)

__all__ = [
    'PUB', 'SUB', 'DROPPED_SHARE_ERROR', 'ALWAYS', 'LOCKSTEP', 'REALTIME', 'SIM_TIME',
    'QosProfile', 'QOS',
    'QOS_POLICIES', 'SYSTEMS', 'TopicInfo', 'TOPICS', 'NAMESPACES', 'Endpoint', 'Service',
    'Executable', 'EXECUTABLES', 'Tool', 'TOOLS', 'Composition', 'COMPOSITIONS',
    'BUILTIN_PARAMETERS',
    'LIFECYCLE_PARAMETER', 'LIFECYCLE_SERVICES', 'executable', 'resolve', 'endpoints',
    'endpoint_qos', 'message_class', 'topic_classes', 'published_topics',
    'qos_override_key', 'qos_override_keys', 'parameter_names', 'lifecycle_parameter_names',
    'node_level_parameters', 'topic',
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

#: a node that dropped more than this share of the inputs it received within one
#: diagnostics period (late, refused, out of order) reports ERROR on /diagnostics
DROPPED_SHARE_ERROR = 0.05
_DROPPED = f'{DROPPED_SHARE_ERROR:.0%}'.replace('%', ' %')


@dataclass(frozen=True)
class LifecycleParameter:
    """The read-only parameter every lifecycle node declares before it is configured."""

    name: str
    default: bool
    description: str


#: configures and activates a lifecycle node at start-up (nodes/lifecycle.py)
LIFECYCLE_PARAMETER = LifecycleParameter(
    'autostart', True, 'configure and activate at start-up (false: wait unconfigured for a '
    'lifecycle manager or `ros2 lifecycle set`)')


@dataclass(frozen=True)
class QosProfile:
    """QoS of one kind of endpoint, in the words of ``ros2 topic info -v``."""

    reliability: str
    durability: str
    history: str
    depth: int
    overridable: bool
    why: str

    def history_depth(self) -> str:
        """Return e.g. ``keep_last 100``, or ``keep_all`` (its depth is not used)."""
        return self.history if self.history == 'keep_all' else f'{self.history} {self.depth}'

    def summary(self) -> str:
        """Return e.g. ``reliable, transient_local, keep_last 100``."""
        return f'{self.reliability}, {self.durability}, {self.history_depth()}'


#: every QoS profile of an endpoint: the nodes build theirs from these (nodes/qos.py)
QOS: dict[str, QosProfile] = {
    'sample': QosProfile(
        'reliable', 'transient_local', 'keep_last', 100, True,
        'every data publisher: a reader that is slow or matched late (a recorder) still '
        'gets every sample; volatile and best-effort readers match it too'),
    'control': QosProfile(
        'reliable', 'transient_local', 'keep_last', 1, True,
        'control inputs in lockstep: a node acts on the newest sample, none is lost, not '
        "even one published before this reader matched its writer (the package's writers "
        'keep it; a volatile writer does not match)'),
    'measurement': QosProfile(
        'reliable', 'transient_local', 'keep_all', 1, True,
        "the EKF's measurements in lockstep: it fuses every sample in order, also where no "
        'controller waits for its estimate (the position-PID baseline), so it may lag the '
        'loop but drops none'),
    'control_rt': QosProfile(
        'best_effort', 'volatile', 'keep_last', 1, True,
        'control inputs in real time: a reliable reader would hold every later sample back '
        'until a lost one is repaired (measured: set-points 2 s late after a stall)'),
    'diagnostics': QosProfile(
        'reliable', 'volatile', 'keep_last', 10, False,
        'one status per node and period'),
    'time_source': QosProfile(
        'best_effort', 'volatile', 'keep_last', 1, False,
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
        TopicInfo('heat_balance_estimate', _JS,
                  'names `loss_scale_error`, `ambient_offset`: position = β̂ (the convective '
                  "loss is the model's × (1 + β̂)), δ̂ (°C, the ambient temperature is the "
                  "model's + δ̂)"),
        TopicInfo('heating_limit', _JS,
                  "names `approach`, `hold`: effort = the heating governor's voltage limits "
                  "(V) for the next sample; stamp = the estimate's"),
        TopicInfo('voltage_limit', _JS,
                  'name `limit`: effort = the heating limit that applies to the next command '
                  '(V): the approach one, and the hold one too while the arm holds its '
                  "set-point; stamp = the stress set-point's"),
        TopicInfo('stress_setpoint', _FP, 'σ_d (Pa)'),
        TopicInfo('true_state', _JS, 'true θ (rad), ω (rad/s)'),
        TopicInfo('true_stress', _FP, 'true σ (Pa)'),
        TopicInfo('true_temperature', _TEMP, 'true T (°C)'),
        TopicInfo('true_martensite_fraction', _F64, 'true ξ (0…1)'),
        TopicInfo('/clock', _CLOCK, 'simulated time (lockstep only): with the first '
                  'sample, then every 10 ms of simulated time'),
        TopicInfo('/diagnostics', _DIAG,
                  'per node: counters; ERROR on stale inputs, on stamps more than '
                  '`loop.max_clock_offset` ahead of its clock (naming the offset) or on more '
                  f'than {_DROPPED} of its inputs dropped in a period, WARN on fewer; deadline '
                  'misses, filter health'),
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
        TopicInfo('/clock', _CLOCK, 'simulated time (lockstep only): with the first '
                  'sample, then every 10 ms of simulated time'),
        TopicInfo('/diagnostics', _DIAG,
                  'per node: counters; ERROR on stale inputs, on stamps more than '
                  f'`loop.max_clock_offset` ahead of its clock or on more than {_DROPPED} of its '
                  'inputs dropped in a period, WARN on fewer; deadline misses; a touchdown '
                  'is an ERROR event (the simulator stops)'),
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
         'EKF on θ, ω, σ, T, ξ and the heat balance (β, δ) from the angle and the applied '
         'voltage; heating governor',
         _pubs('state_estimate', 'stress_estimate', 'temperature_estimate',
               'heat_balance_estimate', 'heating_limit') + (_DIAG_PUB,)
         + (Endpoint('joint_states', SUB, 'measurement', LOCKSTEP),
            Endpoint('joint_states', SUB, 'control_rt', REALTIME))
         + _subs('wire_voltage'), deactivate=_STOP_OUTPUT),
    _exe('sma_sliding_mode', 'sma', 'sma_sliding_mode', 'SmaSlidingModeNode',
         SmaSlidingModeConfig,
         'eq. 14: angle set-point + estimate → stress set-point; the heating limit that '
         'applies (hold or not)',
         _pubs('stress_setpoint', 'voltage_limit') + (_DIAG_PUB,)
         + _subs('state_estimate', 'heating_limit', 'angle_setpoint'),
         live=('smc.',), deactivate=_STOP_OUTPUT),
    _exe('sma_stress_pid', 'sma', 'sma_stress_pid', 'SmaStressPidNode', StressPidParams,
         'stress set-point + estimate → wire voltage, capped by `voltage_limit`, clamped '
         'to `[0, max_voltage]`',
         _pubs('wire_voltage') + (_DIAG_PUB,)
         + _subs('stress_setpoint', 'stress_estimate', 'voltage_limit'),
         live=('pid.',), deactivate=_ZERO_VOLT),
    _exe('sma_setpoint', 'sma', 'sma_setpoint', 'SmaSetpointNode', SmaSetpointConfig,
         'step / repeating step / ramp / sine with analytic derivatives',
         _pubs('angle_setpoint') + (_DIAG_PUB, Endpoint('joint_states', SUB, 'control', LOCKSTEP)),
         live=('reference',), services=(_START_SETPOINT,)),
    _exe('sma_position_pid', 'sma', 'sma_position_pid', 'SmaPositionPidNode',
         PositionPidParams,
         'baseline: angle error → wire voltage',
         _pubs('wire_voltage') + (_DIAG_PUB,) + _subs('joint_states', 'angle_setpoint'),
         live=('pid.',), deactivate=_ZERO_VOLT),
    _exe('sma_excitation', 'sma', 'sma_excitation', 'SmaExcitationNode', SmaExcitationConfig,
         'identification: a voltage programme → wire voltage, 0 V while the angle is out '
         'of range or the temperature estimate too high',
         _pubs('wire_voltage') + (_DIAG_PUB,) + _subs('joint_states', 'temperature_estimate'),
         deactivate=_ZERO_VOLT),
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
    Tool('sma_start', 'sma_levitation_ros.nodes.sma_start', 'sma_start',
         'starts a launched loop as the runner does: waits until every node of the loop '
         "is up, then calls the simulator's `~/start` (in real time the set-point's "
         'too) and exits; the launch files run it',
         "counts the subscribers of the loop's topics in the graph (no subscriptions of "
         'its own), then calls `~/start` (std_srvs/srv/Trigger) of `sma_arm_sim` or '
         "`plate_sim` (and `sma_setpoint`); no parameters besides rclpy's; "
         '`sma_start --help` lists the options'),
)


@dataclass(frozen=True)
class Composition:
    """A console script that runs several node executables in one process."""

    name: str
    module: str
    #: the executables it may hold, and those it holds by default (``--nodes``)
    composable: tuple[str, ...]
    default: tuple[str, ...]
    role: str


#: console scripts that compose nodes: each node keeps its name, parameters and topics
COMPOSITIONS: tuple[Composition, ...] = (
    Composition('sma_composed', 'sma_levitation_ros.nodes.sma_composed',
                ('sma_setpoint', 'sma_ekf', 'sma_sliding_mode', 'sma_stress_pid',
                 'sma_position_pid'),
                ('sma_ekf', 'sma_sliding_mode', 'sma_stress_pid'),
                'the SMA estimator and controllers in one process (one context, one '
                'executor; `--nodes NAME,...` chooses them): the same Node objects, names, '
                'parameters (their params-file sections) and topics as their own '
                'executables; `sma-levitation run sma --engine ros --compose` uses it'),
)


# ------------------------------------------------------------------------ queries
def executable(name: str) -> Executable:
    """
    Return the table entry of node executable ``name``.

    :raises KeyError: no such node executable.
    """
    for exe in EXECUTABLES:
        if exe.name == name:
            return exe
    raise KeyError(f'{name!r} is not a node executable of the interface table')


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


def endpoint_qos(exe: Executable, topic_name: str, direction: str, *,
                 lockstep: bool) -> str:
    """
    Return the QoS profile key (of :data:`QOS`) of one endpoint of ``exe``.

    :param topic_name: as the node names it (relative or absolute).
    :param direction: :data:`PUB` or :data:`SUB`.
    :param lockstep: the node's lockstep setting (control inputs differ).
    :raises KeyError: the table lists no such endpoint for these settings.
    """
    found = [e.qos for e in endpoints(exe, lockstep=lockstep, use_sim_time=False)
             if e.topic == topic_name and e.direction == direction]
    if len(found) != 1:
        raise KeyError(f'{exe.name}: the interface table has no {direction} endpoint '
                       f'{topic_name!r} (lockstep {lockstep})')
    return found[0]


def qos_override_key(full_topic: str, direction: str, policy: str) -> str:
    """Return rclpy's QoS override parameter of one policy of an endpoint."""
    kind = 'publisher' if direction == PUB else 'subscription'
    return f'qos_overrides.{full_topic}.{kind}.{policy}'


def qos_override_keys(exe: Executable, namespace: str, *, lockstep: bool,
                      use_sim_time: bool) -> list[str]:
    """Return the ``qos_overrides.*`` parameters the node declares with these settings."""
    return [qos_override_key(resolve(e.topic, namespace), e.direction, policy)
            for e in endpoints(exe, lockstep=lockstep, use_sim_time=use_sim_time)
            if QOS[e.qos].overridable for policy in QOS_POLICIES]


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
    return {LIFECYCLE_PARAMETER.name} if exe.lifecycle else set()


def node_level_parameters(names: Sequence[str]) -> dict[str, tuple[str, ...]]:
    """
    Return per node the parameters it takes besides its Params: rclpy's and ``autostart``.

    ``names`` are executables' node names (the params-file sections of a loop).
    """
    return {n: BUILTIN_PARAMETERS + tuple(sorted(lifecycle_parameter_names(executable(n))))
            for n in names}


def topic(system: str, name: str) -> TopicInfo:
    """
    Return what topic ``name`` of ``system`` carries.

    :raises KeyError: the topic is not in :data:`TOPICS`.
    """
    for info in TOPICS[system]:
        if info.name == name:
            return info
    raise KeyError(f'{system}: topic {name!r} is not in TOPICS')

# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Fuzz every node with malformed messages: nothing escapes, nothing non-finite goes out.

Each node gets FUZZ_MESSAGES messages on its subscriptions, from a seeded generator
that mutates valid messages (NaN, +-Inf, +-1e308, wrong array lengths, unknown,
duplicate and missing names, stamps in the future, back in time, repeated, 100 s
ahead, nanosec >= 1e9, wrong layouts), about a third left valid so the node's state
moves. Messages go to the subscription callbacks rclpy would call; the node's timers
(watchdogs, diagnostics) run in between. Every message a node hands to a publisher is
checked at once: every float finite (diagnostic values too), outputs within their
limits. Afterwards the node still answers valid input.
"""

from __future__ import annotations

import math
from typing import Any, Callable

from diagnostic_msgs.msg import DiagnosticArray
import numpy as np
import pytest
from rostools import non_finite, RosHarness
from sensor_msgs.msg import FluidPressure, JointState, Temperature
from sma_levitation_ros.nodes.plate_modal_lqr import PlateModalLqrNode
from sma_levitation_ros.nodes.plate_one_dof import PlateOneDofNode
from sma_levitation_ros.nodes.plate_sim import GAP_NAMES, PlateSimNode
from sma_levitation_ros.nodes.sma_arm_sim import SmaArmSim
from sma_levitation_ros.nodes.sma_ekf import SmaEkfNode
from sma_levitation_ros.nodes.sma_position_pid import SmaPositionPidNode
from sma_levitation_ros.nodes.sma_setpoint import SmaSetpointNode
from sma_levitation_ros.nodes.sma_sliding_mode import SmaSlidingModeNode
from sma_levitation_ros.nodes.sma_stress_pid import SmaStressPidNode
from sma_levitation_ros.nodes.stamps import now_sec, sec_to_stamp
from sma_levitation_ros.sma.params import SensorParams, SlidingModeParams
from std_msgs.msg import Float64, Float64MultiArray, MultiArrayDimension

FUZZ_MESSAGES = 10_000
BAD_FLOATS = (math.nan, math.inf, -math.inf, 1e308, -1e308, 1e300, -1e300)


@pytest.fixture
def ros():
    h = RosHarness()
    yield h
    h.close()


# ------------------------------------------------------------------ checking outputs
class Outputs:
    """Wraps a node's publishers: each message is checked when the node publishes it."""

    def __init__(self, node: Any, limits: dict[str, Callable[[Any], bool]]) -> None:
        """Check finiteness of everything and ``limits[topic](msg)`` where given."""
        self.counts: dict[str, int] = {}
        self.violations: list[str] = []
        for pub in node.publishers:
            topic = pub.topic_name.rsplit('/', 1)[-1]
            self.counts[topic] = 0
            pub.publish = self._checker(topic, limits.get(topic))

    def _checker(self, topic: str, limit: Callable[[Any], bool] | None) -> Callable:
        def publish(msg: Any) -> None:
            self.counts[topic] += 1
            bad: list[str] = []
            non_finite(msg, topic, bad)
            if bad:
                self.violations.append(f'non-finite {bad[:3]}')
            elif limit is not None and not limit(msg):
                self.violations.append(f'{topic} outside its limits: {msg}')
        return publish


# ------------------------------------------------------------------ message generators
#: the fuzzer's stamps run up to a few seconds ahead of the node clock; with the lead
#: tolerance at 1 s those are refused, so the valid message sent after the fuzz (1 s on)
#: is newer than any stamp the node accepted
LEAD_1S = {'loop.max_clock_offset': 1.0}


class Fuzzer:
    """
    Valid messages of a node's inputs, mutated at random (seeded).

    Lockstep: valid stamps advance by ``dt`` per sample from far in the past (two
    inputs often share a stamp, so pairs form). Real time: a valid stamp is the node
    clock's now. Future stamps are relative to the node clock.
    """

    def __init__(self, seed: int, clock: Callable[[], float], realtime: bool,
                 dt: float = 1e-3) -> None:
        """Stamps from the node clock ``clock()`` (s)."""
        self.rng = np.random.default_rng(seed)
        self.clock = clock
        self.realtime = realtime
        self.t = clock() - 1e6                  # the last valid stamp
        self.dt = dt
        self.mutations: dict[str, int] = {}

    def _bad(self) -> float:
        return float(self.rng.choice(BAD_FLOATS))

    def _count(self, kind: str) -> None:
        self.mutations[kind] = self.mutations.get(kind, 0) + 1

    def stamp(self, header_stamp: Any) -> None:
        """Next stamp, or a malformed one."""
        r = self.rng.random()
        if r < 0.70:
            if self.realtime:
                self.t = self.clock()
            else:
                self.t += self.dt * (self.rng.random() < 0.5)     # inputs share a stamp
            t = self.t
        elif r < 0.76:
            t = self.clock() + float(self.rng.choice((2.0, 1e3, 1e6)))
            self._count('stamp in the future')
        elif r < 0.82:
            t = self.t - float(self.rng.choice((1e-3, 1.0, 1e3)))
            self._count('stamp back in time')
        elif r < 0.86:
            t = self.t
            self._count('stamp repeated')
        elif r < 0.90:
            if self.realtime:                   # an old sample, then now: dt = 100 s
                t = self.t = self.clock() - 100.0
            else:
                self.t += 100.0
                t = self.t
            self._count('stamp 100 s from the last (huge dt)')
        elif r < 0.94:
            t = 0.0
            self._count('stamp zero')
        else:
            t = self.t
        sec = math.floor(t)
        header_stamp.sec = int(max(min(sec, 2**31 - 1), -2**31))
        header_stamp.nanosec = int((t - sec) * 1e9)
        if r >= 0.97:
            header_stamp.nanosec = int(self.rng.integers(10**9, 2**32))
            self._count('nanosec >= 1e9')

    def values(self, n: int, scale: float) -> list[float]:
        """N plausible values, or with a bad one."""
        v = list(self.rng.normal(0.0, scale, n))
        if n and self.rng.random() < 0.3:
            v[int(self.rng.integers(n))] = self._bad()
            self._count('non-finite or huge value')
        return [float(x) for x in v]

    def joint(self, names: tuple[str, ...], scale: float, *, velocity: bool = True,
              effort: bool = False) -> JointState:
        """Return a JointState of ``names``, possibly malformed."""
        m = JointState()
        self.stamp(m.header.stamp)
        n = len(names)
        m.name = list(names)
        m.position = self.values(n, scale)
        m.velocity = self.values(n, scale) if velocity else []
        m.effort = self.values(n, scale) if effort else []
        r = self.rng.random()
        if r < 0.05:
            m.name = ['unknown'] + list(m.name)[1:]
            self._count('unknown joint name')
        elif r < 0.08:
            m.name = list(m.name) + ['extra']
            self._count('more names than values')
        elif r < 0.11:
            m.position = list(m.position)[:-1]
            self._count('array too short')
        elif r < 0.13:
            m.velocity = list(m.velocity) + [0.0, 0.0]
            self._count('array too long')
        elif r < 0.15:
            m.name, m.position = [], []
            self._count('empty message')
        elif r < 0.17 and n > 1:
            m.name = [names[0]] * n
            self._count('duplicate names')
        return m

    def scalar(self, cls: type, scale: float, offset: float = 0.0) -> Any:
        """Return a FluidPressure or Temperature, possibly malformed."""
        m = cls()
        self.stamp(m.header.stamp)
        value = offset + float(self.rng.normal(0.0, scale))
        if self.rng.random() < 0.3:
            value = self._bad()
            self._count('non-finite or huge value')
        if cls is FluidPressure:
            m.fluid_pressure = value
        else:
            m.temperature = value
        m.variance = self._bad() if self.rng.random() < 0.1 else 0.0
        return m

    def voltage(self) -> Float64:
        """Wire voltage in and far outside the amplifier range, or non-finite."""
        r = self.rng.random()
        if r < 0.5:
            return Float64(data=float(self.rng.uniform(0.0, 20.0)))
        self._count('voltage outside the limits or non-finite')
        return Float64(data=float(self.rng.choice(BAD_FLOATS + (-5.0, 1e6, 25.0))))

    def coils(self) -> Float64MultiArray:
        """Five coil voltages with a labelled layout, possibly malformed."""
        m = Float64MultiArray()
        m.layout.dim = [MultiArrayDimension(label='coil', size=5, stride=5)]
        m.data = self.values(5, 0.5)
        r = self.rng.random()
        if r < 0.08:
            m.data = list(m.data)[:int(self.rng.integers(0, 5))]
            self._count('too few voltages')
        elif r < 0.12:
            m.data = list(m.data) + [0.0]
            self._count('too many voltages')
        elif r < 0.16:
            m.layout.dim[0].label = 'x'
            self._count('wrong layout label')
        elif r < 0.19:
            m.layout.dim = m.layout.dim * 2
            self._count('two layout dimensions')
        elif r < 0.25:
            m.data = [float(self.rng.choice((1e3, -1e3, 1e9)))] * 5
            self._count('voltages far outside the limits')
        return m


# ------------------------------------------------------------------ the fuzz loop
def fuzz(ros: RosHarness, node: Any, inputs: dict[str, Callable[[], Any]],
         limits: dict[str, Callable[[Any], bool]], n: int = FUZZ_MESSAGES) -> Outputs:
    """Send ``n`` generated messages to ``node``'s subscriptions; return its checked outputs."""
    subs = {s.topic_name.rsplit('/', 1)[-1]: s for s in node.subscriptions}
    missing = set(inputs) - set(subs)
    assert not missing, f'{node.get_name()} has no subscription {missing}'
    out = Outputs(node, limits)
    topics = list(inputs)
    rng = np.random.default_rng(len(topics))
    for k in range(n):
        topic = topics[int(rng.integers(len(topics)))]
        subs[topic].callback(inputs[topic]())      # an exception here fails the test
        if k % 50 == 0:
            ros.executor.spin_once(timeout_sec=0.0)  # timers: watchdogs, diagnostics
    node.diag.publish()
    assert not out.violations, f'{len(out.violations)} bad outputs, e.g. {out.violations[:3]}'
    return out


def in_range(lo: float, hi: float, get: Callable[[Any], Any]) -> Callable[[Any], bool]:
    return lambda m: bool(np.all((np.asarray(get(m)) >= lo) & (np.asarray(get(m)) <= hi)))


V_MAX = SensorParams().max_voltage
WIRE = {'wire_voltage': in_range(0.0, V_MAX, lambda m: m.data)}


def valid_joint(t: float, value: float, velocity: float = 0.0) -> JointState:
    m = JointState()
    sec_to_stamp(t, m.header.stamp)
    m.name, m.position, m.velocity = ['arm'], [value], [velocity]
    return m


def valid_pressure(t: float, value: float) -> FluidPressure:
    m = FluidPressure(fluid_pressure=value)
    sec_to_stamp(t, m.header.stamp)
    return m


@pytest.mark.parametrize('lockstep', [False, True])
def test_arm_sim(ros, lockstep):
    sim = ros.start(SmaArmSim, **{'node.lockstep': lockstep})
    f = Fuzzer(1, lambda: now_sec(sim), not lockstep)
    t_max = SensorParams().max_temperature
    out = fuzz(ros, sim, {'wire_voltage': f.voltage},
               {'true_temperature': lambda m: m.temperature < t_max + 1.0})
    # every non-finite command refused, every other bad one clamped, valid ones untouched
    assert sim.rejected + sim.clamped == f.mutations['voltage outside the limits or non-finite']
    assert sim.rejected > 0 and sim.clamped > 0
    assert 0.0 <= sim.plant.voltage <= V_MAX and np.isfinite(sim.plant.x).all()
    if lockstep:                           # every valid command advanced the plant
        assert sim.k == sim.commands and out.counts['joint_states'] == sim.k  # + the first


@pytest.mark.parametrize('lockstep', [False, True])
def test_ekf(ros, lockstep):
    node = ros.start(SmaEkfNode, **{'loop.lockstep': lockstep, **LEAD_1S})
    f = Fuzzer(2, lambda: now_sec(node), not lockstep)
    out = fuzz(ros, node, {'joint_states': lambda: f.joint(('arm',), 0.3, velocity=False),
                           'wire_voltage': f.voltage}, {})
    assert node.rejected > 0 and np.isfinite(node.ekf.x).all()
    assert 0.0 <= node.voltage <= V_MAX
    # still estimating: a valid measurement a little later gives an estimate
    n = out.counts['state_estimate']
    t = f.t + 1e-3
    subs = {s.topic_name.rsplit('/', 1)[-1]: s for s in node.subscriptions}
    subs['joint_states'].callback(valid_joint(t, 0.1))
    subs['wire_voltage'].callback(Float64(data=1.0))
    subs['joint_states'].callback(valid_joint(t + 1e-3, 0.1))
    assert out.counts['state_estimate'] > n


@pytest.mark.parametrize('lockstep', [False, True])
def test_sliding_mode(ros, lockstep):
    node = ros.start(SmaSlidingModeNode, **{'loop.lockstep': lockstep,
                                            'use_heating_limit': False, **LEAD_1S})
    f = Fuzzer(3, lambda: now_sec(node), not lockstep)
    out = fuzz(ros, node, {'state_estimate': lambda: f.joint(('arm',), 0.5),
                           'angle_setpoint': lambda: f.joint(('arm',), 0.5, effort=True)},
               {'stress_setpoint': in_range(0.0, SlidingModeParams().max_stress,
                                            lambda m: m.fluid_pressure)})
    assert node.rejected > 0 and out.counts['stress_setpoint'] > 0
    n = out.counts['stress_setpoint']
    t = f.t + 1.0
    subs = {s.topic_name.rsplit('/', 1)[-1]: s for s in node.subscriptions}
    subs['angle_setpoint'].callback(valid_joint(t, 0.5))
    subs['state_estimate'].callback(valid_joint(t, 0.0))
    assert out.counts['stress_setpoint'] == n + 1


@pytest.mark.parametrize('cls, lockstep', [(SmaStressPidNode, False),
                                           (SmaStressPidNode, True),
                                           (SmaPositionPidNode, False)])
def test_voltage_command_nodes(ros, cls, lockstep):
    extra = {'use_heating_limit': False} if cls is SmaStressPidNode else {}
    node = ros.start(cls, **{'loop.lockstep': lockstep, **extra, **LEAD_1S})
    f = Fuzzer(4, lambda: now_sec(node), not lockstep)
    if cls is SmaStressPidNode:
        inputs = {'stress_setpoint': lambda: f.scalar(FluidPressure, 50e6, 150e6),
                  'stress_estimate': lambda: f.scalar(FluidPressure, 50e6, 150e6)}
    else:
        inputs = {'joint_states': lambda: f.joint(('arm',), 0.5, velocity=False),
                  'angle_setpoint': lambda: f.joint(('arm',), 0.5, effort=True)}
    out = fuzz(ros, node, inputs, WIRE)
    assert node.rejected > 0 and out.counts['wire_voltage'] > 0
    # fresh valid inputs: a voltage within the limits again
    n = out.counts['wire_voltage']
    t = now_sec(node)
    subs = {s.topic_name.rsplit('/', 1)[-1]: s for s in node.subscriptions}
    if cls is SmaStressPidNode:
        subs['stress_estimate'].callback(valid_pressure(t, 100e6))
        subs['stress_setpoint'].callback(valid_pressure(t, 150e6))
    else:
        subs['angle_setpoint'].callback(valid_joint(t, 0.5))
        subs['joint_states'].callback(valid_joint(t, 0.1))
    assert out.counts['wire_voltage'] == n + 1


def test_setpoint(ros):
    node = ros.start(SmaSetpointNode, **{'loop.lockstep': True})
    f = Fuzzer(5, lambda: now_sec(node), False)
    # lockstep: one set-point per sample (joint_states); only the stamp is read
    out = fuzz(ros, node, {'joint_states': lambda: f.joint(('arm',), 0.1, effort=True)}, {
        'angle_setpoint': in_range(-math.pi / 2, math.pi / 2, lambda m: m.position)})
    assert node.rejected > 0 and out.counts['angle_setpoint'] > 0
    n = out.counts['angle_setpoint']
    later = JointState()
    later.header.stamp.sec = 2**31 - 1         # past every fuzzed sample: published again
    list(node.subscriptions)[0].callback(later)
    assert out.counts['angle_setpoint'] == n + 1


@pytest.mark.parametrize('lockstep', [False, True])
def test_plate_sim(ros, lockstep):
    sim = ros.start(PlateSimNode, **{'node.lockstep': lockstep})
    f = Fuzzer(6, lambda: now_sec(sim), not lockstep)
    fuzz(ros, sim, {'coil_voltage': f.coils}, {})
    assert sim.rejected > 0 and sim.clamped > 0
    assert np.isfinite(sim.plant.x).all()


@pytest.mark.parametrize('cls, lockstep', [(PlateModalLqrNode, True),
                                           (PlateModalLqrNode, False),
                                           (PlateOneDofNode, True)])
def test_plate_controllers(ros, cls, lockstep):
    node = ros.start(cls, **{'loop.lockstep': lockstep, **LEAD_1S})
    f = Fuzzer(7, lambda: now_sec(node), not lockstep)
    lo, hi = node.ctrl.v_min.copy(), node.ctrl.v_max.copy()
    out = fuzz(ros, node,
               {'gap_sensors': lambda: f.joint(GAP_NAMES, 1e-4, velocity=False, effort=True)},
               {'coil_voltage': lambda m: bool(np.all((np.asarray(m.data) >= lo)
                                                      & (np.asarray(m.data) <= hi)))})
    assert node.rejected > 0
    if lockstep:
        assert out.counts['coil_voltage'] > 0
    n = out.counts['coil_voltage']
    m = JointState(name=list(GAP_NAMES), position=[0.0] * 5, effort=[0.0] * 5)
    sec_to_stamp(now_sec(node), m.header.stamp)
    list(node.subscriptions)[0].callback(m)
    assert out.counts['coil_voltage'] == n + 1


def test_generator_makes_every_kind_of_malformed_message():
    f = Fuzzer(0, lambda: 1e9, False)
    for _ in range(5000):
        f.joint(GAP_NAMES, 1.0, effort=True)
        f.coils()
        f.voltage()
        f.scalar(Temperature, 1.0)
    want = {'stamp in the future', 'stamp back in time', 'stamp repeated',
            'stamp 100 s from the last (huge dt)', 'stamp zero', 'nanosec >= 1e9',
            'non-finite or huge value', 'unknown joint name', 'more names than values',
            'array too short', 'array too long', 'empty message', 'duplicate names',
            'voltage outside the limits or non-finite', 'too few voltages',
            'too many voltages', 'wrong layout label', 'two layout dimensions',
            'voltages far outside the limits'}
    assert want <= set(f.mutations)
    assert all(f.mutations[k] >= 50 for k in want)


def test_checker_catches_a_nan_anywhere():
    bad: list[str] = []
    m = DiagnosticArray()
    non_finite(m, 'd', bad)
    assert not bad
    js = JointState(name=['a'], position=[0.0], velocity=[math.nan])
    non_finite(js, 'j', bad)
    assert bad == ['j.velocity[0]']

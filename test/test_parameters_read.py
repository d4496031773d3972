# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Every parameter a node declares is read by some code path: none is there for show.

Each node executable runs in-process, in lockstep and in real time: built (autostart),
fed a few valid samples on every input, its timers (watchdogs, diagnostics) spun, then
deactivated and shut down where it is a lifecycle node. Meanwhile every read of a leaf
field of a Params object is recorded (``Params.__getattribute__`` patched for the test);
reads by the parameter machinery itself (construction, validation, flatten and the
like, in params.py, dataclasses or a ``validate`` method) do not count. A leaf of the
node's config that nothing read is a parameter that does nothing, and fails the test.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace
import importlib
import math
import sys
from types import FrameType
from typing import Any, Callable, Iterator

import pytest
from rosgraph_msgs.msg import Clock
from rostools import pressure_msg, RosHarness, temperature_msg
from sensor_msgs.msg import JointState
from sma_levitation_ros import interfaces, params as params_module
from sma_levitation_ros.nodes.lifecycle import ManagedNode
from sma_levitation_ros.nodes.messages import HEATING_LIMIT_NAMES, VOLTAGE_LIMIT_NAMES
from sma_levitation_ros.nodes.plate_sim import coil_voltage_msg, GAP_NAMES
from sma_levitation_ros.nodes.stamps import now_sec, sec_to_stamp
from sma_levitation_ros.params import param, Params
from sma_levitation_ros.sma.params import StressPidParams
from std_msgs.msg import Float64

#: (executable, parameter) read by no code path yet, each with the reason
KNOWN_UNREAD: dict[tuple[str, str], str] = {}
#: per executable, overrides that take it down a rarer path (the wire's cut-off)
EXTRA = {'sma_arm_sim': {'sensor.max_temperature': 30.0}}
SAMPLES = 20
#: the parameters of each mode, as the runner sets them
MODES = ('lockstep', 'realtime')


@pytest.fixture
def ros():
    h = RosHarness()
    yield h
    h.close()


# ------------------------------------------------------------------ recording reads
_MACHINERY_FILES = {params_module.__file__, sys.modules['dataclasses'].__file__, '<string>'}
_MACHINERY_FUNCTIONS = {'validate', '__post_init__', '__repr__', '__eq__', '__hash__'}
_LEAVES: dict[type, frozenset[str]] = {}


def _leaves(cls: type) -> frozenset[str]:
    got = _LEAVES.get(cls)
    if got is None:
        got = _LEAVES[cls] = frozenset(f.name for f in fields(cls) if 'param' in f.metadata)
    return got


def _by_machinery(frame: FrameType | None) -> bool:
    for _ in range(40):
        if frame is None:
            return False
        code = frame.f_code
        if code.co_filename in _MACHINERY_FILES or code.co_name in _MACHINERY_FUNCTIONS:
            return True
        frame = frame.f_back
    return False


class ReadLog:
    """The (object id, field) of every leaf read outside the parameter machinery."""

    def __init__(self, monkeypatch: pytest.MonkeyPatch) -> None:
        self.reads: set[tuple[int, str]] = set()
        reads = self.reads
        get = object.__getattribute__

        def getattribute(obj: Any, name: str) -> Any:
            value = get(obj, name)
            if name in _leaves(type(obj)) and not _by_machinery(sys._getframe(1)):
                reads.add((id(obj), name))
            return value
        monkeypatch.setattr(Params, '__getattribute__', getattribute)


def _tree(cfg: Params, prefix: str = '') -> Iterator[tuple[Params, str]]:
    """(object, flattened prefix) of ``cfg`` and every group in it."""
    yield cfg, prefix
    for f in fields(cfg):
        if 'group' in f.metadata:
            yield from _tree(object.__getattribute__(cfg, f.name), f'{prefix}{f.name}.')


def unread(configs: list[Params], log: ReadLog) -> set[str]:
    """Return the flattened names of the leaves of ``configs`` that nobody read."""
    missing = None
    for cfg in configs:
        names = {prefix + leaf for obj, prefix in _tree(cfg) for leaf in _leaves(type(obj))
                 if (id(obj), leaf) not in log.reads}
        missing = names if missing is None else missing & names
    return missing or set()


# ------------------------------------------------------------------ driving a node
def _joint(t: float, name: str = 'arm', velocity: bool = True,
           effort: bool = False) -> JointState:
    m = JointState(name=[name], position=[0.1], velocity=[0.0] if velocity else [],
                   effort=[0.0] if effort else [])
    sec_to_stamp(t, m.header.stamp)
    return m


def _gaps(t: float) -> JointState:
    m = JointState(name=list(GAP_NAMES), position=[1e-5] * 5, effort=[0.0] * 5)
    sec_to_stamp(t, m.header.stamp)
    return m


def _named(t: float, names: tuple[str, ...], value: float) -> JointState:
    m = JointState(name=list(names), effort=[value] * len(names))
    sec_to_stamp(t, m.header.stamp)
    return m


def _clock(t: float) -> Clock:
    m = Clock()
    sec_to_stamp(t, m.clock)
    return m


#: topic -> a valid message stamped t
INPUTS: dict[str, Callable[[float], Any]] = {
    'wire_voltage': lambda t: Float64(data=20.0),
    'joint_states': lambda t: _joint(t, velocity=False),       # no effort: the commands
    'angle_setpoint': lambda t: _joint(t, effort=True),
    'state_estimate': _joint,
    'stress_setpoint': lambda t: pressure_msg(t, 200e6),
    'stress_estimate': lambda t: pressure_msg(t, 170e6),
    'heating_limit': lambda t: _named(t, HEATING_LIMIT_NAMES, 20.0),
    'voltage_limit': lambda t: _named(t, VOLTAGE_LIMIT_NAMES, 20.0),
    'temperature_estimate': lambda t: temperature_msg(t, 40.0),
    'gap_sensors': _gaps,
    'coil_voltage': lambda t: coil_voltage_msg([0.0] * 5),
    '/clock': _clock,
}


def _overrides(exe: interfaces.Executable, mode: str) -> dict[str, Any]:
    lockstep = mode == 'lockstep'
    out: dict[str, Any] = {exe.lockstep_parameter: lockstep, **EXTRA.get(exe.name, {})}
    if exe.lockstep_parameter == 'node.lockstep':      # a simulator: short deadlines
        out.update({'node.lockstep_timeout': 0.02, 'node.stop_time': 0.05})
    return out


def drive(ros: RosHarness, exe: interfaces.Executable, mode: str) -> Params:
    """Run ``exe`` a few samples in ``mode``; return the config it was built with."""
    cls = getattr(importlib.import_module(exe.module), exe.node_class)
    node = ros.start(cls, **_overrides(exe, mode))
    cfg = node.params.value
    subs = {}
    for sub in node.subscriptions:
        topic = sub.topic_name if sub.topic_name == '/clock' else sub.topic_name.rsplit('/')[-1]
        if topic in INPUTS:
            subs[topic] = sub
    t0 = now_sec(node) - 1.0
    for k in range(1, SAMPLES + 1):
        t = t0 + k * 1e-3 if mode == 'lockstep' else now_sec(node)
        for topic, sub in subs.items():
            sub.callback(INPUTS[topic](t))
        ros.spin_for(0.01)                        # timers: watchdogs, real-time ticks
    ros.spin_for(0.3)
    if isinstance(node, ManagedNode):
        node.trigger_deactivate()
        node.shut_down('test')
    return cfg


def _run(ros: RosHarness, monkeypatch: pytest.MonkeyPatch,
         exe: interfaces.Executable) -> set[str]:
    log = ReadLog(monkeypatch)
    configs = [drive(ros, exe, mode) for mode in MODES]
    return unread(configs, log)


@pytest.mark.parametrize('name', [e.name for e in interfaces.EXECUTABLES])
def test_every_parameter_is_read(ros, monkeypatch, name):
    exe = interfaces.executable(name)
    known = {p for (n, p) in KNOWN_UNREAD if n == name}
    missing = _run(ros, monkeypatch, exe)
    assert missing - known == set(), f'{name}: parameters nothing reads: {sorted(missing)}'
    assert known <= missing, f'{name}: {sorted(known - missing)} are read now: drop them ' \
                             'from KNOWN_UNREAD'


@dataclass(frozen=True)
class PlantedParams(StressPidParams):
    """The stress PID's parameters with one that nothing reads."""

    unused_knob: float = param(1.0, unit='', description='planted: read by nothing')


def test_a_planted_unread_parameter_fails(ros, monkeypatch):
    exe = replace(interfaces.executable('sma_stress_pid'), config=PlantedParams)
    lookup = interfaces.executable
    monkeypatch.setattr(interfaces, 'executable',
                        lambda n: exe if n == 'sma_stress_pid' else lookup(n))
    assert _run(ros, monkeypatch, exe) == {'unused_knob'}


def test_the_machinery_reads_do_not_count(monkeypatch):
    log = ReadLog(monkeypatch)
    cfg = StressPidParams()                        # built and validated: no read counted
    params_module.flatten(cfg)
    assert unread([cfg], log) == {s.name for s in params_module.specs(StressPidParams)}
    assert cfg.loop.input_timeout > 0.0 and math.isfinite(cfg.pid.kp)
    assert unread([cfg], log) == {s.name for s in params_module.specs(StressPidParams)} - {
        'loop.input_timeout', 'pid.kp'}

# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
The interface table (sma_levitation_ros/interfaces/) against the docs and the nodes.

- docs/INTERFACES.md and README.md's generated blocks are what the generator writes now;
- every executable's node, started in-process (real time and lockstep), has exactly the
  documented publishers, subscriptions (names, types, QoS), services and parameters, and
  refuses or accepts a parameter change as documented;
- the QoS override parameters work, the documented YAML example included.
"""

from __future__ import annotations

import importlib
from pathlib import Path
import re
import shutil

import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import ReliabilityPolicy
from rostools import NS, RosHarness
from sma_levitation_ros import interfaces as itf
from sma_levitation_ros.interfaces import docs
from sma_levitation_ros.params import load_params_file, specs

ROOT = Path(__file__).resolve().parents[1]
REGENERATE = 'python -m sma_levitation_ros.interfaces --write'
#: endpoints every rclpy node has, not part of the package's interface
BUILTIN_TOPICS = frozenset({'/parameter_events', '/rosout'})
BUILTIN_SERVICE_PACKAGES = frozenset({'rcl_interfaces', 'type_description_interfaces'})
VARIANTS = ('realtime', 'lockstep')
BY_NAME = {e.name: e for e in itf.EXECUTABLES}


@pytest.fixture
def ros():
    h = RosHarness()
    yield h
    h.close()


# ------------------------------------------------------------------ generated files
def test_interfaces_md_is_generated():
    text = (ROOT / 'docs' / 'INTERFACES.md').read_text(encoding='utf-8')
    assert text == docs.render_interfaces(), (
        f'docs/INTERFACES.md is out of date: run {REGENERATE}')


def test_readme_blocks_are_generated():
    text = (ROOT / 'README.md').read_text(encoding='utf-8')
    assert text == docs.update_readme(text), (
        f'a generated block of README.md is out of date: run {REGENERATE}')


def test_readme_check_catches_an_edit_and_a_missing_block():
    text = docs.update_readme((ROOT / 'README.md').read_text(encoding='utf-8'))
    edited = text.replace('| `stress_setpoint` |', '| `stress_set_point` |', 1)
    assert edited != text
    assert docs.update_readme(edited) == text
    no_block = re.sub(r'<!-- BEGIN GENERATED: topics plate.*?<!-- END GENERATED -->', '',
                      text, flags=re.S)
    with pytest.raises(docs.InterfacesError, match="no generated block 'topics plate'"):
        docs.update_readme(no_block)
    with pytest.raises(docs.InterfacesError, match='unknown generated block'):
        docs.update_readme(text + '\n<!-- BEGIN GENERATED: topics moon -->\n'
                           '<!-- END GENERATED -->\n')


def test_cli_check_and_write(tmp_path, capsys):
    for name in ('README.md', 'package.xml'):
        shutil.copy(ROOT / name, tmp_path / name)
    readme = tmp_path / 'README.md'
    readme.write_text(readme.read_text(encoding='utf-8').replace(
        '| `wire_voltage` |', '| `wire_volts` |', 1), encoding='utf-8')
    assert docs.main(['--check', '--root', str(tmp_path)]) == 1      # no docs, stale README
    assert REGENERATE in capsys.readouterr().err
    assert docs.main(['--write', '--root', str(tmp_path)]) == 0
    assert docs.main(['--check', '--root', str(tmp_path)]) == 0
    assert readme.read_text(encoding='utf-8') == docs.update_readme(
        (ROOT / 'README.md').read_text(encoding='utf-8'))
    assert (tmp_path / 'docs' / 'INTERFACES.md').read_text(encoding='utf-8') == (
        docs.render_interfaces())
    assert docs.main(['--check', '--root', str(tmp_path / 'docs')]) == 2  # not a source tree
    assert docs.main([]) == 0
    assert capsys.readouterr().out == docs.render_interfaces()


# ------------------------------------------------------------------ table vs. package
def test_executables_are_the_console_scripts():
    text = (ROOT / 'setup.py').read_text(encoding='utf-8')
    scripts = dict(re.findall(r"'(\w+) = (sma_levitation_ros\.nodes\.\w+):main'", text))
    documented = {e.name: e.module for e in itf.EXECUTABLES + itf.TOOLS + itf.COMPOSITIONS}
    assert scripts == documented, 'setup.py console_scripts differ from the interface table'
    for exe in itf.EXECUTABLES:
        module = importlib.import_module(exe.module)
        assert callable(module.main) and issubclass(getattr(module, exe.node_class), Node)
    for tool in itf.TOOLS:
        module = importlib.import_module(tool.module)
        assert callable(module.main)
        assert f"Node('{tool.node_name}'" in Path(module.__file__).read_text(), tool.name
    for comp in itf.COMPOSITIONS:
        module = importlib.import_module(comp.module)
        assert callable(module.main)
        assert set(comp.default) <= set(comp.composable) <= {e.name for e in itf.EXECUTABLES}
        assert [c.__name__ for c in module.factories(comp.composable)] == [
            itf.executable(n).node_class for n in comp.composable]


def test_every_topic_is_used_and_every_endpoint_documented():
    for system, topics in itf.TOPICS.items():
        members = [e for e in itf.EXECUTABLES if e.system == system]
        used = {p.topic for e in members for p in e.endpoints}
        published = {p.topic for e in members for p in e.endpoints if p.direction == itf.PUB}
        names = [t.name for t in topics]
        assert len(names) == len(set(names)), f'{system}: a topic is listed twice'
        assert used == set(names), f'{system}: documented {names}, used {sorted(used)}'
        assert published == set(names), f'{system}: a topic nobody publishes'


def test_runner_records_the_table_with_its_message_classes():
    # the runner's topics and publishers come from the table (interfaces.topic_classes,
    # published_topics): each type name must resolve to that very message class
    from sma_levitation_ros.engine import plate_ros, sma_ros
    for system, engine in (('sma', sma_ros), ('plate', plate_ros)):
        assert [name for name, _ in engine.TOPICS] == [t.name for t in itf.TOPICS[system]]
        for (name, cls), info in zip(engine.TOPICS, itf.TOPICS[system]):
            assert _type_name(cls) == info.type, name
            assert cls.__name__ == info.type.rsplit('/', 1)[1] and cls() is not None
        assert set(engine.PUBLISHES) == {e.name for e in itf.EXECUTABLES if e.system == system}
        assert all('/diagnostics' not in topics for topics in engine.PUBLISHES.values())
    with pytest.raises(ValueError):
        itf.message_class('sensor_msgs/JointState')     # not package/kind/name


def test_shipped_config_holds_the_documented_defaults():
    """INTERFACES.md says each node's section of config/*.yaml holds the defaults."""
    files = {'sma': 'config/sma_arm.yaml', 'plate': 'config/plate.yaml'}
    for exe in itf.EXECUTABLES:
        sections = load_params_file(ROOT / files[exe.system])
        shipped = sections[f'/**/{exe.node_name}']
        assert shipped == {s.name: s.default for s in specs(exe.config)}, exe.name


# ------------------------------------------------------------------ table vs. nodes
def _type_name(cls) -> str:
    """Return e.g. ``sensor_msgs/msg/JointState`` for a message or service class."""
    package, kind = cls.__module__.split('.')[:2]
    return f'{package}/{kind}/{cls.__name__}'


def _qos(profile) -> tuple:
    return (profile.reliability.name.lower(), profile.durability.name.lower(),
            profile.history.name.lower(), profile.depth)


def _documented_qos(key: str) -> tuple:
    q = itf.QOS[key]
    return (q.reliability, q.durability, q.history, q.depth)


def _variant(exe: itf.Executable, variant: str) -> tuple[dict, bool, bool]:
    """Return (parameter overrides, lockstep, use_sim_time) of a variant as the runner sets."""
    lockstep = variant == 'lockstep'
    use_sim_time = lockstep and exe.lockstep_uses_sim_time
    params = {exe.lockstep_parameter: lockstep, 'use_sim_time': use_sim_time}
    if exe.lockstep_parameter == 'node.lockstep':
        params['node.autostart'] = False
    return params, lockstep, use_sim_time


@pytest.mark.parametrize('variant', VARIANTS)
@pytest.mark.parametrize('name', sorted(BY_NAME))
def test_node_has_the_documented_interfaces(ros, name, variant):
    exe = BY_NAME[name]
    overrides, lockstep, use_sim_time = _variant(exe, variant)
    cls = getattr(importlib.import_module(exe.module), exe.node_class)
    node = ros.start(cls, **overrides)
    assert (node.get_name(), node.get_namespace()) == (exe.node_name, NS)

    types = {t.name: t.type for t in itf.TOPICS[exe.system]}
    expected = sorted(
        (e.direction, itf.resolve(e.topic, NS), types[e.topic], _documented_qos(e.qos))
        for e in itf.endpoints(exe, lockstep=lockstep, use_sim_time=use_sim_time))
    actual = sorted(
        [(itf.PUB, p.topic_name, _type_name(p.msg_type), _qos(p.qos_profile))
         for p in node.publishers if p.topic_name not in BUILTIN_TOPICS]
        + [(itf.SUB, s.topic_name, _type_name(s.msg_type), _qos(s.qos_profile))
           for s in node.subscriptions if s.topic_name not in BUILTIN_TOPICS])
    assert actual == expected, f'{name} ({variant}): endpoints differ from the interface table'

    services = sorted((node.resolve_service_name(s.srv_name), _type_name(s.srv_type))
                      for s in node.services
                      if s.srv_type.__module__.split('.')[0] not in BUILTIN_SERVICE_PACKAGES)
    assert services == sorted((itf.resolve(s.name, NS, exe.node_name), s.type)
                              for s in exe.services), f'{name}: services'

    declared = set(node.list_parameters([], 0).names)
    assert declared == itf.parameter_names(exe, NS, lockstep=lockstep,
                                           use_sim_time=use_sim_time), f'{name}: parameters'

    # the read-only and live columns, as a user meets them: set each to its own value
    for spec in specs(exe.config):
        assert node.describe_parameter(spec.name).read_only == spec.read_only, spec.name
        result = node.set_parameters([Parameter(spec.name,
                                                value=node.get_parameter(spec.name).value)])
        assert result[0].successful == (exe.is_live(spec.name) and not spec.read_only), (
            f'{name}: {spec.name}: {result[0].reason}')


# ------------------------------------------------------------------ QoS overrides
def test_qos_override_parameter_changes_the_publisher(ros):
    from sma_levitation_ros.nodes.sma_stress_pid import SmaStressPidNode
    key = f'qos_overrides.{NS}/wire_voltage.publisher.reliability'
    plain = ros.start(SmaStressPidNode)
    (pub,) = [p for p in plain.publishers if p.topic_name == f'{NS}/wire_voltage']
    assert pub.qos_profile.reliability == ReliabilityPolicy.RELIABLE
    assert plain.get_parameter(key).value == 'reliable'
    plain.destroy_node()
    ros.nodes.remove(plain)

    node = ros.start(SmaStressPidNode, **{key: 'best_effort'})
    (pub,) = [p for p in node.publishers if p.topic_name == f'{NS}/wire_voltage']
    assert pub.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT
    assert pub.qos_profile.depth == itf.QOS['sample'].depth      # the rest unchanged
    refused = node.set_parameters([Parameter(key, value='reliable')])[0]
    assert not refused.successful                       # read once, at creation


def test_setpoint_sample_subscription_is_overridable(ros):
    from sma_levitation_ros.nodes.sma_setpoint import SmaSetpointNode
    node = ros.start(SmaSetpointNode, **{
        'loop.lockstep': True, f'qos_overrides.{NS}/joint_states.subscription.depth': 3})
    depths = [s.qos_profile.depth for s in node.subscriptions
              if s.topic_name == f'{NS}/joint_states']
    assert depths == [3]


def test_documented_qos_yaml_example_works(ros, tmp_path):
    from sma_levitation_ros.nodes.sma_ekf import SmaEkfNode
    from sma_levitation_ros.nodes.sma_stress_pid import SmaStressPidNode
    params = tmp_path / 'qos.yaml'
    params.write_text(docs.qos_yaml_example(NS))
    assert docs.qos_yaml_example() in docs.render_interfaces()
    args = ['--ros-args', '--params-file', str(params)]
    ekf = ros.adopt(SmaEkfNode(context=ros.context, namespace=NS, cli_args=args))
    pid = ros.adopt(SmaStressPidNode(context=ros.context, namespace=NS, cli_args=args))
    (sub,) = [s for s in ekf.subscriptions if s.topic_name == f'{NS}/joint_states']
    assert (sub.qos_profile.reliability, sub.qos_profile.depth) == (
        ReliabilityPolicy.BEST_EFFORT, 5)
    (pub,) = [p for p in pid.publishers if p.topic_name == f'{NS}/wire_voltage']
    assert (pub.qos_profile.reliability, pub.qos_profile.depth) == (
        ReliabilityPolicy.RELIABLE, 10)


def test_documented_limits_of_qos_overrides(ros, tmp_path):
    """INTERFACES.md: a misspelled override is refused by name; the runner refuses them."""
    from sma_levitation_ros.nodes.parameters import check_qos_overrides, StartupError
    from sma_levitation_ros.nodes.sma_ekf import SmaEkfNode
    from sma_levitation_ros.params import ParamError
    from sma_levitation_ros.sma.config import load_sma_config
    from sma_levitation_ros.nodes.sma_setpoint import SmaSetpointNode
    key = f'qos_overrides.{NS}/joint_statez.subscription.depth'
    with pytest.raises(StartupError, match='unknown QoS override .*joint_statez'):
        ros.start(SmaEkfNode, **{key: 5})   # a lifecycle node checks when it configures
    good = ros.start(SmaEkfNode, **{f'qos_overrides.{NS}/joint_states.subscription.depth': 5})
    check_qos_overrides(good)
    plain_key = f'qos_overrides.{NS}/angle_setpoin.publisher.depth'
    plain = ros.start(SmaSetpointNode, **{plain_key: 5})
    assert not plain.has_parameter(plain_key)
    with pytest.raises(StartupError, match='unknown QoS override .*angle_setpoin'):
        check_qos_overrides(plain)          # what run_node does after building a plain node
    text = docs.render_interfaces()
    assert 'is refused at start-up by name' in text and 'refuses `qos_overrides`' in text
    params = tmp_path / 'qos.yaml'
    params.write_text(docs.qos_yaml_example())
    with pytest.raises(ParamError, match='sma_ekf: qos_overrides.* apply to ros2 run only'):
        load_sma_config(params)

# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
The launch files: the nodes and parameters they start (the runner's), including, live loops.

Needs ``launch`` and ``launch_ros``, which are not on PyPI: the file skips, saying why,
where they cannot be imported. The live loops also need the package built into an
ament prefix (``colcon build``, ``source install/setup.bash``), where launch finds the
node executables; they skip without it.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
import re
import signal
import subprocess
import sys
import tempfile
import time

from diagnostic_msgs.msg import DiagnosticArray
import pytest
import rclpy
from rclpy.node import Node as RclpyNode
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rostools import runner_spec
from sensor_msgs.msg import JointState
from sma_levitation_ros import interfaces as itf
from sma_levitation_ros.engine import loop as engine_loop
from sma_levitation_ros.engine.processes import ros_env
from sma_levitation_ros.interfaces import loops
from sma_levitation_ros.nodes import sma_start
from sma_levitation_ros.nodes.runtime import make_executor
import yaml

try:
    # launch_ros first: the repository's launch/ folder is importable as a namespace
    # package `launch`, whose error would not name what is missing
    import launch_ros  # noqa: F401
    from launch import LaunchContext, LaunchDescription
    from launch.actions import GroupAction, IncludeLaunchDescription
    from launch.launch_description_sources import PythonLaunchDescriptionSource
    from launch.utilities import perform_substitutions
    from launch_ros.actions import Node, PushRosNamespace, SetRemap
    from sma_levitation_ros.launching import TIMEOUT_S
except ImportError as exc:
    pytest.skip(f'launch_ros cannot be imported ({exc}): launch, launch_ros and '
                'composition_interfaces are not on PyPI; use a ROS 2 install or build them '
                'with colcon', allow_module_level=True)

ROOT = Path(__file__).resolve().parents[1]
LAUNCH_FILE = {'sma': ROOT / 'launch' / 'sma_arm.launch.py',
               'plate': ROOT / 'launch' / 'plate.launch.py'}
#: parameters only the runner sets: its run's length, the CLI's reference, and a
#: publisher history of the run's length for its recorder (qos_overrides.*)
RUNNER_ONLY = ('node.stop_time', 'reference')
TOOLS = ('sma_start', 'sma_record')


# ----------------------------------------------------------------- the description
def _include(system, arguments):
    return IncludeLaunchDescription(PythonLaunchDescriptionSource(str(LAUNCH_FILE[system])),
                                    launch_arguments=list(arguments.items()))


def _expand(entities, context=None):
    """Visit the entities as launch does, without executing processes: (Node, argv) each."""
    context = context or LaunchContext()
    found = []
    for entity in entities:
        if isinstance(entity, Node):
            found.append((entity, _argv(entity, context)))
        else:
            found += _expand(entity.visit(context) or [], context)
    return found


def _argv(node, context):
    """Return the node's command line after its executable, as Node.execute builds it."""
    node._perform_substitutions(context)       # what Node.execute does first
    name = node.node_name.rsplit('/', 1)[-1]
    context.extend_locals({'ros_specific_arguments': {
        'name': f'__node:={name}', 'ns': f'__ns:={node.expanded_node_namespace}'}})
    return [perform_substitutions(context, part) for part in node.cmd[1:]]


def _pattern(key):
    """Return a params-file section key (``/**``, ``/**/name``, ``/ns/name``) as a regex."""
    out = re.escape(key).replace(r'/\*\*', '(/[^/]+)*').replace(r'\*', '[^/]+')
    return re.compile(out)


def _flatten(tree, prefix=''):
    flat = {}
    for key, value in tree.items():
        if isinstance(value, dict):
            flat.update(_flatten(value, f'{prefix}{key}.'))
        else:
            flat[f'{prefix}{key}'] = value
    return flat


def _resolved(argv, default_name):
    """(fully qualified node name, its parameters) from ROS arguments, in their order."""
    ros = argv[argv.index('--ros-args'):]
    ns, name = '/', default_name
    for i, word in enumerate(ros):
        if word == '-r' and ros[i + 1].startswith('__ns:='):
            ns = ros[i + 1].split(':=', 1)[1]
        elif word == '-r' and ros[i + 1].startswith('__node:='):
            name = ros[i + 1].split(':=', 1)[1]
    fqn = f'{ns.rstrip("/")}/{name}'
    params = {}
    for i, word in enumerate(ros):
        if word == '--params-file':
            for key, body in yaml.safe_load(Path(ros[i + 1]).read_text()).items():
                if _pattern(key).fullmatch(fqn):
                    params.update(_flatten(body['ros__parameters']))
        elif word == '-p':
            key, value = ros[i + 1].split(':=', 1)
            params[key] = yaml.safe_load(value)
    params.setdefault('use_sim_time', False)
    return fqn, params


@pytest.fixture
def launch_tmp(tmp_path, monkeypatch):
    """launch_ros writes each parameter dictionary to a temporary file: keep them here."""
    monkeypatch.setattr(tempfile, 'tempdir', str(tmp_path))
    return tmp_path


LOOPS = [(s, c) for s in loops.LOOPS for c in loops.controllers(s)]


@pytest.mark.parametrize('system, controller', LOOPS)
@pytest.mark.parametrize('lockstep', [True, False])
def test_launch_starts_the_runners_nodes_with_its_parameters(system, controller, lockstep,
                                                             launch_tmp, monkeypatch):
    config = itf.SYSTEMS[system][2]
    nodes = _expand([_include(system, {
        'controller': controller, 'lockstep': str(lockstep).lower(), 'record': 'true',
        'params_file': str(ROOT / config), 'bag': str(launch_tmp / 'bag')})])
    launched = {n.node_executable: argv for n, argv in nodes}
    spec = runner_spec(system, controller, lockstep, 2.0, launch_tmp / 'run', monkeypatch)
    runner = engine_loop.node_commands(spec)
    assert [n.node_executable for n, _ in nodes] == [name for name, _, _ in runner] + list(TOOLS)
    _assert_same_nodes(runner, launched, system, spec)
    # the launch starts the loop as the runner does: the same graph, then the same starts
    argv = launched['sma_start']
    opts = sma_start._parser().parse_args(argv[:argv.index('--ros-args')])
    assert loops.started_nodes(opts.system, opts.lockstep, opts.controller) == tuple(spec.start)
    assert loops.graph_needs(opts.system, opts.controller, opts.lockstep,
                             recorder=opts.recorder) == dict(spec.need_sub)
    record = launched['sma_record']
    topics = record[record.index('--topics') + 1:record.index('--ros-args')]
    assert spec.sample_topic in topics and '/diagnostics' in topics
    assert set(topics) <= {name for name, _ in spec.topics}
    assert ('--use-sim-time' in record) is lockstep
    assert record[record.index('-o') + 1] == str(launch_tmp / 'bag')
    # the recorder waits for the loop's publishers as long as sma_start waits for the loop
    assert float(record[record.index('--wait') + 1]) == opts.timeout == TIMEOUT_S


def _assert_same_nodes(runner, launched, system, spec):
    """Each node the runner starts has the launch's name, arguments and parameters."""
    for name, ros_args, args in runner:
        argv = launched[name]
        assert argv[:argv.index('--ros-args')] == args, name        # sma_composed --nodes
        for member in (args[1].split(',') if args else [name]):
            default = itf.executable(member).node_name
            fqn, want = _resolved(['--ros-args', *ros_args], default)
            got_fqn, got = _resolved(argv, default)
            assert got_fqn == fqn == f'{itf.NAMESPACES[system]}/{default}'
            runner_only = {k for k in want
                           if k in RUNNER_ONLY or k.startswith('qos_overrides.')}
            assert runner_only >= set(want) ^ set(got), member
            differ = {k: (want[k], got[k]) for k in set(want) & set(got) - runner_only
                      if want[k] != got[k]}
            assert not differ, f'{member}: runner vs launch {differ}'
            assert got['use_sim_time'] is (spec.lockstep and member != spec.sim)


@pytest.mark.parametrize('controller', ['smc', 'pid'])
@pytest.mark.parametrize('lockstep', [True, False])
def test_compose_starts_the_runners_composition(controller, lockstep, launch_tmp,
                                                monkeypatch):
    """compose:=true is --compose: one sma_composed process, the same nodes and parameters."""
    nodes = _expand([_include('sma', {
        'controller': controller, 'lockstep': str(lockstep).lower(), 'compose': 'true',
        'params_file': str(ROOT / itf.SYSTEMS['sma'][2])})])
    launched = {n.node_executable: argv for n, argv in nodes}
    spec = runner_spec('sma', controller, lockstep, 2.0, launch_tmp / 'run', monkeypatch,
                       compose=True)
    runner = engine_loop.node_commands(spec)
    assert [n.node_executable for n, _ in nodes] == [name for name, _, _ in runner] + [
        'sma_start']
    assert 'sma_composed' in launched and 'sma_ekf' not in launched
    _assert_same_nodes(runner, launched, 'sma', spec)
    # no __node remap: it would rename every node of the process
    assert not any(a.startswith('__node:=') for a in launched['sma_composed'])


def test_defaults_and_refusals(launch_tmp):
    nodes = _expand([_include('plate', {})])
    assert [n.node_executable for n, _ in nodes] == ['plate_sim', 'plate_modal_lqr',
                                                     'sma_start']
    fqn, params = _resolved(nodes[0][1], 'plate_sim')
    assert fqn == '/plate/plate_sim'
    assert params['node.lockstep'] is False and params['node.autostart'] is False
    with pytest.raises(Exception, match='modal-lqr'):
        _expand([_include('plate', {'controller': 'lqr'})])
    with pytest.raises(Exception, match='true'):
        _expand([_include('sma', {'lockstep': 'yes'})])
    with pytest.raises(ValueError, match='sma_excitation cannot be composed'):
        _expand([_include('sma', {'controller': 'open-loop', 'compose': 'true'})])
    with pytest.raises(Exception, match='compose'):      # the plate has no composed mode
        _expand([_include('plate', {'compose': 'true'})])
    for bad in ('-1', 'soon', 'inf'):
        with pytest.raises(ValueError, match=f"timeout: '{bad}' is not a number of seconds"):
            _expand([_include('sma', {'timeout': bad})])
    nodes = _expand([_include('sma', {'timeout': '150', 'record': 'true'})])
    argv = {n.node_executable: a for n, a in nodes}
    assert argv['sma_start'][argv['sma_start'].index('--timeout') + 1] == '150'
    assert argv['sma_record'][argv['sma_record'].index('--wait') + 1] == '150'


def test_included_under_a_namespace_with_remapped_topics(launch_tmp):
    """A stack includes the loop in its own namespace and renames its topics."""
    outer = LaunchDescription([GroupAction([
        PushRosNamespace('lab'),
        SetRemap(src='wire_voltage', dst='/lab/amplifier/command'),
        _include('sma', {'controller': 'pid', 'namespace': 'arm1'}),
    ])])
    nodes = _expand([outer])
    assert [n.node_executable for n, _ in nodes] == [
        'sma_arm_sim', 'sma_setpoint', 'sma_ekf', 'sma_position_pid', 'sma_start']
    for node, argv in nodes:
        assert node.expanded_node_namespace == '/lab/arm1'
        assert 'wire_voltage:=/lab/amplifier/command' in argv, node.node_executable


# ------------------------------------------------------------------------- live loops
def _installed():
    """Say why launch cannot start the nodes here, or None when it can."""
    from ament_index_python.packages import get_package_prefix, PackageNotFoundError
    try:
        prefix = Path(get_package_prefix('sma_levitation_ros'))
    except PackageNotFoundError:
        return 'the package is in no ament prefix (colcon build, source install/setup.bash)'
    missing = [n for n in ('sma_arm_sim', 'plate_sim', 'sma_start')
               if not (prefix / 'lib' / 'sma_levitation_ros' / n).is_file()]
    return f'{prefix} has no {missing} (rebuild with colcon)' if missing else None


live = pytest.mark.skipif(_installed() is not None, reason=str(_installed()))

_LAUNCH = """
import sys
from launch import LaunchService
from launch.actions import IncludeLaunchDescription
from launch.launch_description_sources import PythonLaunchDescriptionSource
service = LaunchService()
service.include_launch_description(IncludeLaunchDescription(
    PythonLaunchDescriptionSource(sys.argv[1]),
    launch_arguments=[a.split(':=', 1) for a in sys.argv[2:]]))
sys.exit(service.run())
"""


class _Launched:
    """One launch in its own ROS domain, and a probe node watching it."""

    def __init__(self, system, tmp_path, **arguments):
        self.domain = engine_loop.free_domain_id()
        env = ros_env(self.domain, {'ROS_LOG_DIR': str(tmp_path / 'ros_log')})
        self.log = tmp_path / 'launch.log'
        args = [f'{k}:={v}' for k, v in arguments.items()]
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=self.domain)
        self.node = RclpyNode('probe', context=self.context)
        self.executor = make_executor(self.context)
        self.executor.add_node(self.node)
        self.status = {}
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diag, 50)
        with open(self.log, 'wb') as log:
            self.proc = subprocess.Popen([sys.executable, '-c', _LAUNCH,
                                          str(LAUNCH_FILE[system]), *args],
                                         env=env, stdout=log, stderr=subprocess.STDOUT,
                                         start_new_session=True, cwd=tmp_path)

    def _on_diag(self, msg):
        for st in msg.status:
            self.status[st.hardware_id] = {kv.key: kv.value for kv in st.values}

    def samples(self, topic):
        """Collect (stamp s, message) of every message on ``topic`` from now on."""
        got = []
        qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        self.node.create_subscription(
            JointState, topic, lambda m: got.append(
                (m.header.stamp.sec + m.header.stamp.nanosec * 1e-9, m)), qos)
        return got

    def spin_until(self, cond, timeout):
        deadline = time.monotonic() + timeout
        while not cond():
            self.executor.spin_once(timeout_sec=0.1)
            assert self.proc.poll() is None, self.log.read_text()[-3000:]
            assert time.monotonic() < deadline, self.log.read_text()[-3000:]

    def stop(self):
        """SIGINT, as Ctrl-C: launch forwards it and the nodes shut down; return the log."""
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGINT)
            try:
                self.proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
        return self.proc.returncode, self.log.read_text()


def _settled(samples, target, tol, t_from, t_to):
    """Say whether samples span t_to s and stay within tol of target from t_from s on."""
    if not samples or samples[-1][0] - samples[0][0] < t_to:
        return False
    t0 = samples[0][0]
    window = [m.position[0] for t, m in samples if t_from <= t - t0 <= t_to]
    return bool(window) and max(abs(x - target) for x in window) < tol


@live
@pytest.mark.parametrize('lockstep, compose', [(True, False), (False, False), (True, True)])
def test_launched_sma_loop_reaches_the_set_point(lockstep, compose, tmp_path):
    run = _Launched('sma', tmp_path, lockstep=str(lockstep).lower(), record='true',
                    compose=str(compose).lower(), bag=str(tmp_path / 'bag'))
    try:
        theta = run.samples('/sma_arm/true_state')
        # the shipped reference is a 40 deg step; the 2 % band is 0.8 deg
        run.spin_until(lambda: _settled(theta, math.radians(40), math.radians(0.8),
                                        2.5, 3.5), 120)
    finally:
        code, log = run.stop()
    print(log[-2000:])
    assert 'started sma_arm_sim' in log and code == 0
    sim = run.status['sma_arm_sim']
    if lockstep:        # sma_start saw the whole loop first: no sample went unanswered
        assert sim['missed_deadlines'] == '0', sim
    assert 'sma_record: closed' in log and (tmp_path / 'bag' / 'metadata.yaml').is_file()
    assert ('[sma_composed-' in log) is compose         # one process for the composed nodes


@live
@pytest.mark.parametrize('lockstep', [True, False])
def test_launched_plate_levitates(lockstep, tmp_path):
    run = _Launched('plate', tmp_path, lockstep=str(lockstep).lower())
    try:
        gaps = run.samples('/plate/gap_sensors')
        run.spin_until(lambda: len(gaps) > 1 and gaps[-1][0] - gaps[0][0] > 2.0, 120)
        # lockstep can run 2 s faster than plate_sim's 1 Hz diagnostics: wait for a
        # status from after the start
        run.spin_until(lambda: int(run.status.get('plate_sim', {}).get('samples', '0')) > 0,
                       30)
    finally:
        code, log = run.stop()
    worst = max(abs(z) for _, m in gaps for z in m.position)
    print(f'max |z| {worst * 1e6:.1f} um over {gaps[-1][0] - gaps[0][0]:.2f} s')
    sim = run.status['plate_sim']
    assert sim.get('touchdowns', '0') == '0' and worst < 0.5e-3, sim
    assert int(sim['samples_with_command']) > 0.5 * int(sim['samples']), sim
    if lockstep:
        assert sim['missed_deadlines'] == '0', sim
    assert code == 0, log[-2000:]

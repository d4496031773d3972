# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
The SMA loop split over two hosts: two network namespaces joined by a veth pair.

Host A runs the runner (its recorder) and ``sma_arm_sim``; host B runs the set-point,
the EKF, the sliding-mode law and the stress PID. Two ways to find each other:

- ``SUBNET`` discovery (multicast over the link, no static peers);
- ``LOCALHOST`` discovery plus ``ROS_STATIC_PEERS`` naming the other host, with every
  multicast packet dropped on the link (tc), so only the static peers can join them.

Each completes a 40 deg lockstep step and must meet the step targets and reproduce the
core engine. Creating namespaces needs root and ``ip netns``; elsewhere these tests skip
and only the placement hook's own tests run.

``python test/test_two_hosts.py run OUT ARGS_JSON`` is the runner's side of a test (it is
started inside namespace A).
"""

from __future__ import annotations

from dataclasses import dataclass
import json
import math
import os
from pathlib import Path
import random
import secrets
import shutil
import signal
import subprocess
import sys
import time
import types
from typing import Any, Iterator
import warnings

import numpy as np
import pytest
from sma_levitation_ros.control.metrics import step_metrics
from sma_levitation_ros.control.setpoints import parse_reference
from sma_levitation_ros.engine import loop
from sma_levitation_ros.engine.common import RosRunError, RosRunStats
from sma_levitation_ros.engine.loop import LoopSpec, run_loop
from sma_levitation_ros.engine.processes import NodeProcess, Placement
from sma_levitation_ros.sma.closed_loop import simulate
from sma_levitation_ros.sma.config import SmaConfig

STEP_DEG = 40.0
DURATION_S = 3.5                     # settling <= 3 s stays checkable (0.5 s tail)
N_SAMPLES = 3501
HOST_B_NODES = ('sma_setpoint', 'sma_ekf', 'sma_sliding_mode', 'sma_stress_pid')
RUN_TIMEOUT_S = 120.0


# ---------------------------------------------------------------- the hook, no root needed

def test_node_process_runs_behind_its_prefix_with_its_env(tmp_path):
    show = ('import json, os, sys; '
            'print(json.dumps([sys.argv[1:], os.environ.get("PLACEMENT_PROBE")]))')
    env = {**os.environ, 'PLACEMENT_PROBE': 'host-b'}
    proc = NodeProcess('sma_ekf', ['-p', 'x:=1'], env, tmp_path,
                       prefix=(sys.executable, '-c', show))
    assert proc.proc.wait(timeout=30) == 0
    assert proc.stop() == 0
    argv, probe = json.loads(proc.log_path.read_text())
    assert argv == [sys.executable, '-m', 'sma_levitation_ros.nodes.sma_ekf', '--ros-args',
                    '-p', 'x:=1']
    assert probe == 'host-b'


def test_run_loop_refuses_a_placement_for_a_node_it_does_not_run(tmp_path):
    with pytest.raises(RosRunError, match=r"\['sma_ekf'\]"):
        run_loop(LoopSpec(out=tmp_path, params_file=tmp_path / 'p.yaml', namespace='/x',
                          sim='sma_arm_sim', nodes=['sma_arm_sim'], publishes={}, topics=(),
                          need_sub={}, start=(), sample_topic='true_state', n_samples=1,
                          duration=0.0, lockstep=True, domain=1, start_timeout=1.0,
                          placement={'sma_ekf': Placement()}), RosRunStats())
    assert not (tmp_path / 'logs').exists()                 # nothing was started


class _Recorded(Exception):
    pass


def test_run_loop_starts_placed_nodes_behind_their_prefix(tmp_path, monkeypatch):
    made: list[tuple[str, tuple[str, ...], dict[str, str]]] = []

    class FakeProcess:
        def __init__(self, name, ros_args, env, log_dir, prefix=(), args=()):
            made.append((name, tuple(prefix), env))
            if len(made) == 2:
                raise _Recorded
            self.name = name
            self.proc = types.SimpleNamespace(wait=lambda timeout=None: 0)

        def alive(self):
            return False

        def stop(self, timeout=5.0):
            return 0

    monkeypatch.setattr(loop, 'NodeProcess', FakeProcess)
    monkeypatch.delenv('ROS_STATIC_PEERS', raising=False)
    with pytest.raises(_Recorded):
        run_loop(LoopSpec(out=tmp_path, params_file=tmp_path / 'p.yaml', namespace='/x',
                          sim='sma_arm_sim', nodes=['sma_arm_sim', 'sma_ekf'],
                          publishes={'sma_arm_sim': (), 'sma_ekf': ()}, topics=(),
                          need_sub={}, start=(), sample_topic='true_state', n_samples=1,
                          duration=0.0, lockstep=True, domain=7, start_timeout=1.0,
                          placement={'sma_ekf': Placement(('ip', 'netns', 'exec', 'b'),
                                                          {'ROS_STATIC_PEERS': '10.0.0.1'})}),
                 RosRunStats())
    (sim, sim_prefix, sim_env), (ekf, ekf_prefix, ekf_env) = made
    assert (sim, sim_prefix) == ('sma_arm_sim', ())
    assert 'ROS_STATIC_PEERS' not in sim_env
    assert (ekf, ekf_prefix) == ('sma_ekf', ('ip', 'netns', 'exec', 'b'))
    assert ekf_env['ROS_STATIC_PEERS'] == '10.0.0.1'
    assert ekf_env['ROS_DOMAIN_ID'] == sim_env['ROS_DOMAIN_ID'] == '7'


# ---------------------------------------------------------------- two network namespaces

@dataclass(frozen=True)
class Link:
    """Two namespaces (hosts A and B), one veth end and one address in each."""

    ns: tuple[str, str]
    dev: tuple[str, str]
    addr: tuple[str, str]


def _ip(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(['ip', *args], capture_output=True, text=True, timeout=30,
                          check=False)


def _netns_unavailable() -> str | None:
    if shutil.which('ip') is None:
        return 'two-host tests need `ip` (iproute2) to create network namespaces'
    if os.geteuid() != 0:
        return 'two-host tests need root: they create network namespaces (ip netns add)'
    return None


@pytest.fixture
def link() -> Iterator[Link]:
    """Create two fresh namespaces joined by a veth pair; always delete them."""
    reason = _netns_unavailable()
    if reason:
        pytest.skip(reason)
    tag = secrets.token_hex(3)
    net = f'10.{random.randint(1, 254)}.{random.randint(1, 254)}'
    lk = Link(ns=(f'sma2h{tag}a', f'sma2h{tag}b'), dev=(f'v{tag}a', f'v{tag}b'),
              addr=(f'{net}.1', f'{net}.2'))
    created: list[str] = []
    try:
        for ns in lk.ns:
            r = _ip('netns', 'add', ns)
            if r.returncode:
                pytest.skip(f'`ip netns add` is not available here: {r.stderr.strip()}')
            created.append(ns)
        (a, b), (da, db) = lk.ns, lk.dev
        for cmd in (('-n', a, 'link', 'add', da, 'type', 'veth', 'peer', 'name', db,
                     'netns', b),
                    ('-n', a, 'addr', 'add', f'{lk.addr[0]}/24', 'dev', da),
                    ('-n', b, 'addr', 'add', f'{lk.addr[1]}/24', 'dev', db),
                    ('-n', a, 'link', 'set', 'lo', 'up'), ('-n', b, 'link', 'set', 'lo', 'up'),
                    ('-n', a, 'link', 'set', da, 'up'), ('-n', b, 'link', 'set', db, 'up')):
            r = _ip(*cmd)
            if r.returncode:
                pytest.skip(f'cannot build the veth link (ip {" ".join(cmd)}): '
                            f'{r.stderr.strip()}')
        yield lk
    finally:
        for ns in created:
            pids = _ip('netns', 'pids', ns).stdout.split()
            if pids:                          # the test ends its processes; a safety net
                warnings.warn(f'processes left in {ns}: {pids}; killing them')
                for pid in pids:
                    try:
                        os.kill(int(pid), signal.SIGKILL)
                    except (ProcessLookupError, ValueError):
                        pass
            _ip('netns', 'del', ns)          # takes its veth end, and so the pair, along


def _in_ns(ns: str, *cmd: str) -> list[str]:
    return ['ip', 'netns', 'exec', ns, *cmd]


def _drop_multicast(lk: Link) -> None:
    """
    Drop every IPv4 multicast packet leaving either end of the link.

    Fast DDS sends multicast out of each interface itself (IP_MULTICAST_IF), so a
    missing multicast route blocks nothing: an htb class whose queue holds no packet
    does. Skips when this kernel lacks htb, u32 or pfifo.
    """
    for ns, dev in zip(lk.ns, lk.dev):
        for cmd in (('qdisc', 'add', 'dev', dev, 'root', 'handle', '1:', 'htb', 'default',
                     '10', 'r2q', '100000'),
                    ('class', 'add', 'dev', dev, 'parent', '1:', 'classid', '1:10', 'htb',
                     'rate', '10gbit'),
                    ('class', 'add', 'dev', dev, 'parent', '1:', 'classid', '1:20', 'htb',
                     'rate', '10gbit'),
                    ('qdisc', 'add', 'dev', dev, 'parent', '1:20', 'handle', '20:', 'pfifo',
                     'limit', '0'),
                    ('filter', 'add', 'dev', dev, 'parent', '1:', 'protocol', 'ip', 'prio',
                     '1', 'u32', 'match', 'ip', 'dst', '224.0.0.0/4', 'flowid', '1:20')):
            r = subprocess.run(_in_ns(ns, 'tc', *cmd), capture_output=True, text=True,
                               timeout=30, check=False)
            if r.returncode:
                pytest.skip(f'cannot drop multicast on the link (tc {" ".join(cmd)}): '
                            f'{r.stderr.strip()}')


_RECEIVE = """
import socket, sys
group, port, iface, window = sys.argv[1], int(sys.argv[2]), sys.argv[3], float(sys.argv[4])
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
s.bind(('', port))
s.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP,
             socket.inet_aton(group) + socket.inet_aton(iface))
print('ready', flush=True)
s.settimeout(window)
try:
    s.recv(64)
    print('got', flush=True)
except socket.timeout:
    print('none', flush=True)
"""
_SEND = """
import socket, sys, time
group, port, iface, window = sys.argv[1], int(sys.argv[2]), sys.argv[3], float(sys.argv[4])
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
s.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_IF, socket.inet_aton(iface))
end = time.monotonic() + window
while time.monotonic() < end:
    s.sendto(b'probe', (group, port))
    time.sleep(0.02)
"""


def _multicast_crosses(lk: Link, window: float = 1.0) -> bool:
    """
    Send UDP multicast (the DDS group) from A; whether B receives it within the window.

    The receiver ends by itself (its socket times out), so its lines are read blocking.
    """
    args = ('239.255.0.1', str(random.randint(20000, 60000)))
    recv = subprocess.Popen(_in_ns(lk.ns[1], sys.executable, '-c', _RECEIVE, *args,
                                   lk.addr[1], str(window)),
                            stdout=subprocess.PIPE, text=True)
    send = None
    try:
        assert recv.stdout.readline().strip() == 'ready', 'multicast probe did not start'
        send = subprocess.Popen(_in_ns(lk.ns[0], sys.executable, '-c', _SEND, *args,
                                       lk.addr[0], str(window + 5.0)))
        answer = recv.stdout.readline().strip()
        assert answer in ('got', 'none'), f'multicast probe receiver said {answer!r}'
        return answer == 'got'
    finally:
        for p in (send, recv):
            if p is not None:
                p.kill()
                p.wait()
        recv.stdout.close()


def _link_bytes(ns: str, dev: str) -> tuple[int, int]:
    """(received, sent) bytes of ``dev`` in ``ns``."""
    r = subprocess.run(['ip', '-n', ns, '-s', '-j', 'link', 'show', 'dev', dev],
                       capture_output=True, text=True, timeout=30, check=True)
    stats = json.loads(r.stdout)[0]['stats64']
    return stats['rx']['bytes'], stats['tx']['bytes']


def _run_split(lk: Link, out: Path, *, discovery: str, static_peers: bool
               ) -> tuple[dict[str, np.ndarray], dict[str, Any], float]:
    """
    Run the 40 deg step: the runner and the simulator in A, the controllers in B.

    :return: (table, run stats, wall time of the whole run in s).
    """
    env = {k: v for k, v in os.environ.items() if k != 'ROS_STATIC_PEERS'}
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = discovery
    b_env = {'ROS_AUTOMATIC_DISCOVERY_RANGE': discovery}
    if static_peers:                     # each host lists the other
        env['ROS_STATIC_PEERS'] = lk.addr[1]
        b_env['ROS_STATIC_PEERS'] = lk.addr[0]
    args = {'spec': f'step:{STEP_DEG:g}', 'duration': DURATION_S, 'nodes': HOST_B_NODES,
            'prefix': _in_ns(lk.ns[1]), 'env': b_env}
    log = out.parent / 'runner.log'
    t0 = time.monotonic()
    with open(log, 'wb') as sink:
        proc = subprocess.Popen(_in_ns(lk.ns[0], sys.executable, str(Path(__file__)), 'run',
                                       str(out), json.dumps(args)),
                                env=env, stdout=sink, stderr=subprocess.STDOUT,
                                stdin=subprocess.DEVNULL)
        try:
            code = proc.wait(timeout=RUN_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            proc.send_signal(signal.SIGINT)        # the runner stops its nodes
            try:
                proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                proc.kill()                        # its nodes get SIGTERM (PDEATHSIG)
                proc.wait()
            code = None
    wall = time.monotonic() - t0
    if code != 0:
        tails = [f'--- {p.name}\n' + '\n'.join(p.read_text(errors='replace').splitlines()[-8:])
                 for p in [log, *sorted((out / 'logs').glob('*.log'))] if p.exists()]
        pytest.fail(f'split run exited with {code} after {wall:.0f} s\n' + '\n'.join(tails))
    with np.load(out / 'table.npz') as data:
        table = {k: data[k] for k in data.files}
    return table, json.loads((out / 'stats.json').read_text()), wall


def _check_step(table: dict[str, np.ndarray], stats: dict[str, Any], label: str
                ) -> dict[str, float]:
    """Assert the step targets, a clean run and agreement with the core engine."""
    m = step_metrics(table['t'], table['theta'], math.radians(STEP_DEG), 0.0, tail=0.5)
    core = simulate(SmaConfig(), parse_reference(f'step:{STEP_DEG:g}'), 'smc', DURATION_S)
    rms = math.degrees(float(np.sqrt(np.mean((table['theta'] - core['theta']) ** 2))))
    print(f'{label}: settling {m["settling_time"]:.3f} s, overshoot {m["overshoot"]:.2f} %, '
          f'ess {math.degrees(m["steady_state_error"]):.4f} deg, vs core {rms:.3g} deg RMS, '
          f'{stats["real_time_factor"]:.2f}x real time, missed deadlines '
          f'{stats["missed_deadlines"]}, resent samples {stats["resent_samples"]}')
    assert len(table['t']) == len(core['t']) == N_SAMPLES
    assert m['settling_time'] <= 3.0
    assert m['overshoot'] <= 5.0
    assert abs(math.degrees(m['steady_state_error'])) <= 0.2
    assert rms <= 0.5
    assert np.abs(table['V_cmd'] - core['V_cmd']).max() < 1e-3   # the same commands
    assert stats['samples'] == N_SAMPLES
    assert stats['missed_deadlines'] == stats['resent_samples']
    assert set(stats['exit_codes'].values()) == {0}, stats['exit_codes']
    assert set(stats['exit_codes']) == {'sma_arm_sim', *HOST_B_NODES}
    return m


def _check_link_carried_the_loop(lk: Link, before: tuple[int, int]) -> int:
    """Assert host A received the controllers' traffic over the veth; return its bytes."""
    received = _link_bytes(lk.ns[0], lk.dev[0])[0] - before[0]
    # per sample host B sends at least the set-point, three estimates, the stress
    # set-point and the voltage: far more than discovery alone
    assert received > N_SAMPLES * 6 * 50, f'only {received} bytes crossed the link'
    return received


def _split_step(lk: Link, out: Path, discovery: str, static_peers: bool, label: str) -> None:
    """Run the split loop, assert the step and that the link carried it, print figures."""
    before = _link_bytes(lk.ns[0], lk.dev[0])
    table, stats, wall = _run_split(lk, out, discovery=discovery, static_peers=static_peers)
    _check_step(table, stats, label)
    got = _check_link_carried_the_loop(lk, before)
    print(f'{label}: {wall:.1f} s wall, {got / 1e6:.2f} MB from B to A')


def test_split_loop_with_subnet_multicast_discovery(link, tmp_path):
    _split_step(link, tmp_path / 'run', 'SUBNET', False, 'SUBNET')


def test_split_loop_with_localhost_discovery_and_static_peers(link, tmp_path):
    assert _multicast_crosses(link), 'multicast does not cross the bare link: no proof below'
    _drop_multicast(link)
    assert not _multicast_crosses(link), 'multicast still crosses the link'
    _split_step(link, tmp_path / 'run', 'LOCALHOST', True, 'LOCALHOST + ROS_STATIC_PEERS')


def _runner_main(argv: list[str]) -> int:
    """Host A's side: run the loop with the host-B nodes placed, save table and stats."""
    from sma_levitation_ros.engine.sma_ros import run_sma_ros

    out, args = Path(argv[0]), json.loads(argv[1])
    where = Placement(tuple(args['prefix']), args['env'])
    table, stats = run_sma_ros(SmaConfig(), args['spec'], 'smc', args['duration'], out,
                               placement={name: where for name in args['nodes']})
    np.savez(out / 'table.npz', **table)
    (out / 'stats.json').write_text(json.dumps(stats.as_dict()))
    return 0


if __name__ == '__main__':
    if sys.argv[1:2] != ['run'] or len(sys.argv) != 4:
        sys.exit('usage: test_two_hosts.py run OUT ARGS_JSON')
    sys.exit(_runner_main(sys.argv[2:]))

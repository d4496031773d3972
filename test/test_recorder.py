# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
sma_record and the recorder's crash safety: signals, SIGKILL, reindex.

The recorder runs as its own process on a domain of its own (1..101, discovery on
localhost); an in-process probe node publishes numbered messages. Every wait polls the
graph, the publisher's acknowledgements or the bag with a deadline; every process is
ended, also when a test fails.
"""

from __future__ import annotations

from pathlib import Path
import shutil
import signal
import subprocess
import sys
import time
from typing import Any, Callable, Iterator

import pytest
import rclpy
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosbags.highlevel import AnyReader
from rosbags.interfaces import QosDurability, QosReliability, QosTime
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import get_typestore, Stores
from sma_levitation_ros.engine.loop import free_domain_id
from sma_levitation_ros.engine.processes import ros_env
from sma_levitation_ros.engine.recorder import BagRecorder, RecorderError
from sma_levitation_ros.engine.reindex import reindex, ReindexError
from sma_levitation_ros.nodes.sma_record import message_class
from std_msgs.msg import Int32, String

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
N = 200                 # numbered messages per topic in the signal tests
RATE_HZ = 200.0         # publish rate of the SIGKILL test
FLUSH_S = 0.5           # the recorder's flush period in the SIGKILL test
START_S = 30.0          # deadline for a recorder to start and subscribe (loaded CI)


def _qos(durability: DurabilityPolicy, depth: int = 1000, **more: Any) -> QoSProfile:
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE, durability=durability, **more)


class Probe:
    """A node in its own context on ``domain``, and the recorder processes it started."""

    def __init__(self, domain: int, tmp: Path) -> None:
        """Init a context on ``domain``."""
        self.domain = domain
        self.tmp = tmp
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = Node('probe', context=self.context)
        self.executor = rclpy.executors.SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.procs: list[subprocess.Popen] = []
        self.logs: dict[int, Path] = {}

    def record(self, *args: str) -> subprocess.Popen:
        """Start ``sma_record ARGS`` (output in ``tmp/record-K.log``)."""
        env = ros_env(self.domain, {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'})
        path = self.tmp / f'record-{len(self.procs)}.log'
        with open(path, 'wb') as log:
            proc = subprocess.Popen(
                [sys.executable, '-m', 'sma_levitation_ros.nodes.sma_record', *args],
                env=env, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                start_new_session=True)
        self.procs.append(proc)
        self.logs[proc.pid] = path
        return proc

    def log(self, proc: subprocess.Popen) -> str:
        """Return what a recorder process wrote."""
        return self.logs[proc.pid].read_text(errors='replace')

    def spin_until(self, cond: Callable[[], bool], timeout: float,
                   proc: subprocess.Popen | None = None) -> bool:
        """Spin until ``cond()``, ``timeout`` s or the exit of ``proc``; returns ``cond()``."""
        deadline = time.monotonic() + timeout
        while not cond():
            if time.monotonic() > deadline or (proc is not None and proc.poll() is not None):
                return cond()
            self.executor.spin_once(timeout_sec=0.02)
        return True

    def close(self) -> None:
        """Kill what is still running, destroy the node and the context."""
        for proc in self.procs:
            if proc.poll() is None:
                proc.kill()
            proc.wait(timeout=10)
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


@pytest.fixture
def probe(tmp_path: Path) -> Iterator[Probe]:
    p = Probe(free_domain_id(), tmp_path)
    try:
        yield p
    finally:
        p.close()


def read(bag: Path) -> dict[str, tuple[str, list[Any], Any]]:
    """Return ``{topic: (type, [data of each message in bag order], connection)}``."""
    out: dict[str, tuple[str, list[Any], Any]] = {}
    with AnyReader([bag], default_typestore=TYPESTORE) as reader:
        for conn in reader.connections:
            out[conn.topic] = (conn.msgtype, [], conn)
        for conn, _, raw in reader.messages():
            out[conn.topic][1].append(reader.deserialize(raw, conn.msgtype).data)
    return out


def wait_subscribed(probe: Probe, proc: subprocess.Popen, *pubs: Any) -> None:
    ok = probe.spin_until(lambda: all(p.get_subscription_count() > 0 for p in pubs),
                          START_S, proc)
    assert ok, f'the recorder did not subscribe (exit {proc.poll()}):\n{probe.log(proc)}'


def stop(probe: Probe, proc: subprocess.Popen, sig: int, timeout: float = 20.0) -> int:
    proc.send_signal(sig)
    try:
        return proc.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait(timeout=10)
        raise AssertionError(f'the recorder ignored signal {sig}:\n'
                             + probe.log(proc)) from None


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM], ids=['SIGINT', 'SIGTERM'])
def test_signal_closes_the_bag_with_every_message(probe: Probe, sig: int) -> None:
    bag = probe.tmp / 'bag'
    # relative names in a namespace given by --ros-args, as a launch file would
    proc = probe.record('-o', str(bag), '--topics', 'count', 'text',
                        '--ros-args', '-r', '__ns:=/rec')
    life = Duration(seconds=3600)
    count = probe.node.create_publisher(
        Int32, '/rec/count', _qos(DurabilityPolicy.TRANSIENT_LOCAL, N, lifespan=life))
    text = probe.node.create_publisher(String, '/rec/text', _qos(DurabilityPolicy.VOLATILE, N))
    wait_subscribed(probe, proc, count, text)
    for i in range(N):
        count.publish(Int32(data=i))
        text.publish(String(data=f'#{i}'))
    # acknowledged: in the recorder's reader, whether or not its executor took them yet
    for pub in (count, text):
        assert pub.wait_for_all_acked(Duration(seconds=20)), 'the recorder did not ack'
    assert stop(probe, proc, sig) == 0, probe.log(proc)
    assert f'on {signal.Signals(sig).name}' in probe.log(proc)

    got = read(bag)
    assert sorted(got) == ['/rec/count', '/rec/text']
    assert got['/rec/count'][:2] == ('std_msgs/msg/Int32', list(range(N)))
    assert got['/rec/text'][:2] == ('std_msgs/msg/String', [f'#{i}' for i in range(N)])
    # the offered QoS, as the graph reports it (DDS does not carry history and depth)
    (offer,) = got['/rec/count'][2].ext.offered_qos_profiles
    assert offer.reliability == QosReliability.RELIABLE
    assert offer.durability == QosDurability.TRANSIENT_LOCAL
    assert offer.lifespan == QosTime(sec=3600, nsec=0)
    (offer,) = got['/rec/text'][2].ext.offered_qos_profiles
    assert offer.durability == QosDurability.VOLATILE


def _salvage(bag: Path, where: Path) -> dict[str, tuple[str, list[Any], Any]]:
    """Read a copy of a bag being written, as if its recorder had been killed now."""
    if where.exists():
        shutil.rmtree(where)
    where.mkdir()
    shutil.copyfile(bag / 'bag.mcap', where / 'bag.mcap')
    try:
        reindex(where)
    except ReindexError:           # not even the header flushed yet
        return {}
    return read(where)


def test_sigkill_loses_at_most_the_last_flush_period(probe: Probe) -> None:
    bag = probe.tmp / 'bag'
    proc = probe.record('-o', str(bag), '--topics', '/kill/count',
                        '--flush-period', str(FLUSH_S))
    pub = probe.node.create_publisher(Int32, '/kill/count', _qos(DurabilityPolicy.VOLATILE))
    wait_subscribed(probe, proc, pub)

    # 1. published and acknowledged: on disk within a flush period (polled, generously)
    first = 100
    for i in range(first):
        pub.publish(Int32(data=i))
    assert pub.wait_for_all_acked(Duration(seconds=20))
    copy = probe.tmp / 'copy'
    assert probe.spin_until(
        lambda: _salvage(bag, copy).get('/kill/count', ('', []))[1] == list(range(first)),
        20 * FLUSH_S, proc), 'acknowledged messages not flushed:\n' + probe.log(proc)

    # 2. killed while publishing at RATE_HZ, after several flush periods
    t0, i = time.monotonic(), first
    while i < first + int(6 * FLUSH_S * RATE_HZ):
        if time.monotonic() >= t0 + (i - first) / RATE_HZ:
            pub.publish(Int32(data=i))
            i += 1
        else:
            time.sleep(0.0005)
    proc.kill()
    proc.wait(timeout=10)
    published = i

    assert not (bag / 'metadata.yaml').exists()      # what a crash leaves
    with pytest.raises(Exception):
        read(bag)
    result = reindex(bag)
    assert not result.intact and result.wrote_metadata
    data = read(bag)['/kill/count'][1]
    assert data == list(range(len(data))), 'not a prefix in order'
    lost = published - len(data)
    # the flush timer runs every FLUSH_S; allow it one period late under load, and
    # what was still on its way to the recorder
    bound = int(RATE_HZ * (2 * FLUSH_S + 0.25))
    print(f'SIGKILL at {RATE_HZ:g} Hz, flush every {FLUSH_S:g} s: {lost} of {published} '
          f'lost (bound {bound}); reindex cut {result.dropped_bytes} bytes')
    assert len(data) >= first and 0 <= lost <= bound, (lost, bound)
    # a second reindex finds a complete file and leaves it alone
    again = reindex(bag)
    assert again.intact and not again.wrote_metadata and again.messages == len(data)


def test_errors_existing_output_and_unknown_type(probe: Probe) -> None:
    bag = probe.tmp / 'bag'
    bag.mkdir()
    exists = probe.record('-o', str(bag), '--topics', '/x')
    assert exists.wait(timeout=60) == 2
    assert 'exists' in probe.log(exists)

    # nav_msgs/msg/Goals is newer than rosbags' Jazzy typestore: no definition to store
    goals_cls = message_class('nav_msgs/msg/Goals')
    pub = probe.node.create_publisher(goals_cls, '/rec/goals', 10)
    unknown = probe.record('-o', str(probe.tmp / 'bag2'), '--topics', '/rec/goals')
    assert probe.spin_until(lambda: unknown.poll() is not None, START_S), probe.log(unknown)
    assert unknown.returncode == 2, probe.log(unknown)
    assert 'nav_msgs/msg/Goals' in probe.log(unknown) and 'unknown' in probe.log(unknown)
    assert pub is not None
    assert read(probe.tmp / 'bag2') == {}           # closed cleanly, empty

    with pytest.raises(LookupError, match='not installed'):
        message_class('no_such_msgs/msg/Thing')
    with pytest.raises(LookupError, match='not a message'):
        message_class('std_srvs/srv/Trigger')


def test_missing_topic_gives_up_after_the_wait(probe: Probe) -> None:
    proc = probe.record('-o', str(probe.tmp / 'bag'), '--topics', '/nobody', '--wait', '1')
    assert proc.wait(timeout=60) == 1
    assert 'no publisher of /nobody appeared within 1 s' in probe.log(proc)
    assert read(probe.tmp / 'bag') == {}


def test_usage_errors() -> None:
    cmd = [sys.executable, '-m', 'sma_levitation_ros.nodes.sma_record']
    for args in ([], ['-o', 'x'], ['--reindex', 'x', '--all']):
        proc = subprocess.run(cmd + args, capture_output=True, text=True, timeout=60,
                              check=False)
        assert proc.returncode == 2 and 'usage:' in proc.stderr, (args, proc.stderr)


# ------------------------------------------------------ reindex, without ROS processes

def _killed_bag(tmp: Path, chunks: int, per_chunk: int) -> tuple[Path, bytes, list[int]]:
    """
    Write a bag as the recorder does, flushing after each chunk, and abandon it unclosed.

    :return: the bag directory, the bytes on disk at the "kill", and the file size after
        each flush.
    """
    bag = tmp / 'bag'
    writer = Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    count = writer.add_connection('/n', 'std_msgs/msg/Int32', typestore=TYPESTORE)
    text = None
    sizes = []
    for c in range(chunks):
        if c == 1:          # a topic that appears later, as with sma_record
            text = writer.add_connection('/s', 'std_msgs/msg/String', typestore=TYPESTORE)
        for k in range(per_chunk):
            i = c * per_chunk + k
            t = 1_000_000_000 + i * 1_000_000
            writer.write(count, t, TYPESTORE.serialize_cdr(
                TYPESTORE.types['std_msgs/msg/Int32'](data=i), 'std_msgs/msg/Int32'))
            if text is not None:
                writer.write(text, t, TYPESTORE.serialize_cdr(
                    TYPESTORE.types['std_msgs/msg/String'](data=str(i)), 'std_msgs/msg/String'))
        writer.storage.close_chunk()
        writer.storage.bio.flush()
        sizes.append(writer.storage.bio.tell())
    data = (bag / 'bag.mcap').read_bytes()
    writer.abort()
    return bag, data, sizes


def test_reindex_recovers_every_flushed_chunk_wherever_the_file_ends(tmp_path: Path) -> None:
    bag, data, sizes = _killed_bag(tmp_path, chunks=4, per_chunk=25)
    header = 0
    while data[header:header + 1] != b'\x06':     # the first chunk record
        header += 1
    for cut in (0, 5, 12, header - 1):      # killed before the first flush
        (bag / 'bag.mcap').write_bytes(data[:cut])
        with pytest.raises(ReindexError, match='before its first flush'):
            reindex(bag)
    cuts = sorted({header, *sizes, len(data)} | set(range(header, len(data), 97))
                  | {s - 1 for s in sizes} | {s + 5 for s in sizes[:-1]})
    for cut in cuts:
        (bag / 'bag.mcap').write_bytes(data[:cut])
        (bag / 'metadata.yaml').unlink(missing_ok=True)
        result = reindex(bag)
        got = read(bag)
        whole = sum(1 for s in sizes if s <= cut)     # chunks flushed before the cut
        expect = 25 * whole
        n = got.get('/n', ('', []))[1]
        assert n == list(range(len(n))), cut
        # a chunk whose message index was cut short is still recovered
        assert expect <= len(n) <= expect + 25, (cut, len(n), expect)
        assert result.messages == len(n) + len(got.get('/s', ('', []))[1])
        if '/s' in got:
            assert got['/s'][1] == [str(i) for i in range(25, 25 + len(got['/s'][1]))]


def test_reindex_leaves_a_complete_bag_and_rebuilds_lost_metadata(tmp_path: Path) -> None:
    bag = tmp_path / 'bag'
    with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conn = writer.add_connection('/n', 'std_msgs/msg/Int32', typestore=TYPESTORE)
        for i in range(10):
            writer.write(conn, i + 1, TYPESTORE.serialize_cdr(
                TYPESTORE.types['std_msgs/msg/Int32'](data=i), 'std_msgs/msg/Int32'))
    before = (bag / 'bag.mcap').read_bytes()
    meta = (bag / 'metadata.yaml').read_text()
    result = reindex(bag)
    assert result.intact and not result.wrote_metadata and result.counts == {'/n': 10}
    assert (bag / 'metadata.yaml').read_text() == meta
    (bag / 'metadata.yaml').unlink()
    assert reindex(bag).wrote_metadata
    assert (bag / 'bag.mcap').read_bytes() == before
    assert read(bag)['/n'][1] == list(range(10))
    # killed inside close(), after the last chunk: the rebuilt metadata is a clean close's
    at = before.find(b'\x07\x00\x00\x00rosbag2') - 9      # the rosbag2 Metadata record
    assert before[at] == 0x0C
    (bag / 'bag.mcap').write_bytes(before[:at])
    (bag / 'metadata.yaml').unlink()
    assert not reindex(bag).intact
    assert (bag / 'metadata.yaml').read_text() == meta
    assert read(bag)['/n'][1] == list(range(10))

    with pytest.raises(ReindexError, match='not a bag directory'):
        reindex(tmp_path / 'nothing')
    (tmp_path / 'junk').mkdir()
    (tmp_path / 'junk' / 'junk.mcap').write_bytes(b'not an mcap file at all')
    with pytest.raises(ReindexError, match='bad magic'):
        reindex(tmp_path / 'junk')
    (tmp_path / 'junk' / 'junk.mcap').write_bytes(b'')
    with pytest.raises(ReindexError, match='before its first flush'):
        reindex(tmp_path / 'junk')


def test_bag_recorder_in_process_flushes_and_drains(tmp_path: Path) -> None:
    """The recorder as run_loop uses it: a steady flush timer, close() takes the rest."""
    from sma_levitation_ros.nodes.runtime import make_executor

    context = rclpy.Context()
    rclpy.init(context=context, domain_id=free_domain_id())
    node = Node('recorder', namespace='/ip', context=context)
    executor = make_executor(context)
    executor.add_node(node)
    try:
        bag = tmp_path / 'bag'
        with BagRecorder(node, bag, [('n', Int32)], depth=500, flush_period=0.2) as rec:
            with pytest.raises(RecorderError, match='recorded already'):
                rec.add_topic('/ip/n', Int32, qos=_qos(DurabilityPolicy.VOLATILE))
            with pytest.raises(RecorderError, match='unknown'):
                rec.add_topic('g', message_class('nav_msgs/msg/Goals'),
                              qos=_qos(DurabilityPolicy.VOLATILE))
            pub = node.create_publisher(Int32, 'n', _qos(DurabilityPolicy.TRANSIENT_LOCAL))
            deadline = time.monotonic() + START_S
            while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
                executor.spin_once(timeout_sec=0.02)
            for i in range(50):
                pub.publish(Int32(data=i))
            assert pub.wait_for_all_acked(Duration(seconds=20))
            deadline = time.monotonic() + 10
            while rec.flushed < 50 and time.monotonic() < deadline:
                executor.spin_once(timeout_sec=0.02)
            assert rec.flushed == 50
            assert _salvage(bag, tmp_path / 'copy')['/ip/n'][1] == list(range(50))
            for i in range(50, 80):          # never spun: close() must take them itself
                pub.publish(Int32(data=i))
            assert pub.wait_for_all_acked(Duration(seconds=20))
        assert rec.counts == {'/ip/n': 80}
        assert read(bag)['/ip/n'][1] == list(range(80))
        with pytest.raises(RecorderError, match='cannot open bag'):
            BagRecorder(node, bag, [])
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)


def test_bag_time_is_the_recorders_clock(tmp_path: Path) -> None:
    """Bag time: the system clock without sim time, the newest /clock with it."""
    from rclpy.parameter import Parameter
    from rosgraph_msgs.msg import Clock
    from sma_levitation_ros.nodes.runtime import make_executor

    context = rclpy.Context()
    rclpy.init(context=context, domain_id=free_domain_id())
    sim = Node('sim_recorder', namespace='/bt', context=context,
               parameter_overrides=[Parameter('use_sim_time', value=True)])
    wall = Node('wall_recorder', namespace='/bt', context=context)
    executor = make_executor(context)
    executor.add_node(sim)
    executor.add_node(wall)
    latched = _qos(DurabilityPolicy.TRANSIENT_LOCAL)
    try:
        rec_sim = BagRecorder(sim, tmp_path / 'sim', [('/clock', Clock), ('n', Int32)],
                              flush_period=None)
        rec_wall = BagRecorder(wall, tmp_path / 'wall', [('n', Int32)], flush_period=None)
        clock = sim.create_publisher(Clock, '/clock', latched)
        pub = sim.create_publisher(Int32, 'n', latched)
        deadline = time.monotonic() + START_S
        while (pub.get_subscription_count() < 2 or clock.get_subscription_count() < 2) \
                and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.02)
        times = []
        for k, (sec, nanosec) in enumerate(((5, 250), (5, 999_999_999), (7, 0))):
            msg = Clock()
            msg.clock.sec, msg.clock.nanosec = sec, nanosec
            clock.publish(msg)
            deadline = time.monotonic() + 10
            while rec_sim.counts['/clock'] < k + 1 and time.monotonic() < deadline:
                executor.spin_once(timeout_sec=0.02)
            before = time.time_ns()
            pub.publish(Int32(data=k))
            while (rec_sim.counts['/bt/n'] < k + 1 or rec_wall.counts['/bt/n'] < k + 1) \
                    and time.monotonic() < deadline:
                executor.spin_once(timeout_sec=0.02)
            times.append((sec * 1_000_000_000 + nanosec, before, time.time_ns()))
            # the node's own clock comes to what the recorder wrote
            while sim.get_clock().now().nanoseconds != times[-1][0] \
                    and time.monotonic() < deadline:
                executor.spin_once(timeout_sec=0.02)
            assert sim.get_clock().now().nanoseconds == times[-1][0]
        rec_sim.close()
        rec_wall.close()
        with AnyReader([tmp_path / 'sim']) as reader:
            got = {c.topic: [t for _, t, _ in reader.messages([c])] for c in reader.connections}
        assert got['/clock'] == got['/bt/n'] == [t for t, _, _ in times]
        with AnyReader([tmp_path / 'wall']) as reader:
            wall_t = [t for _, t, _ in reader.messages()]
        assert all(lo <= t <= hi for t, (_, lo, hi) in zip(wall_t, times)) and len(wall_t) == 3
    finally:
        executor.shutdown()
        sim.destroy_node()
        wall.destroy_node()
        rclpy.try_shutdown(context=context)

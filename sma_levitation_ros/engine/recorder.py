# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Record topics to a rosbag2 (MCAP storage, metadata version 9) with ``rosbags``.

Subscriptions are raw (serialized CDR), so messages go to the bag without being
deserialized. The bag timestamp is the recorder's clock at reception (simulated time
when the recorder uses sim time). Offered QoS profiles are stored per topic.

Per message the recorder does no more than it must (it writes every message of a loop,
a dozen per sample): the ROS time of a node without sim time is the system clock, read
as ``time.time_ns()``; with sim time and /clock among the recorded topics, the time is
the newest recorded /clock (what the node's clock would return, without building a Time
per message).

Crash safety. rosbags' MCAP writer keeps the open chunk (up to 1 MiB of messages, and
the schema and channel records of the topics) in memory and writes the summary, the
footer and ``metadata.yaml`` only when the bag is closed. :meth:`BagRecorder.flush`
(every ``flush_period`` seconds of wall time) closes the open chunk, so it is written
with its message index, and flushes and fsyncs the file: a killed recorder loses only
what it received since the last flush; :func:`.reindex.reindex` makes such a bag
readable again.
"""

from __future__ import annotations

import os
from pathlib import Path
import struct
import time
from typing import Any, Callable, Sequence

from rclpy.clock import Clock, ClockType
from rclpy.exceptions import InvalidHandle
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosbags.interfaces import (Qos, QosDurability, QosHistory, QosLiveliness,
                                QosReliability, QosTime)
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import get_typestore, Stores

from ..interfaces import QOS
from ..nodes.rclpy_compat import take

__all__ = ['BagRecorder', 'RecorderError', 'adapted_qos', 'qos_from_profile', 'ros_type_name']

_TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
_INF = QosTime(sec=9223372036, nsec=854775807)
#: rosgraph_msgs/Clock in CDR after its 4-byte header (int32 sec, uint32 nanosec), by the
#: header's byte order flag
_CLOCK_CDR = {True: struct.Struct('<iI'), False: struct.Struct('>iI')}
#: the MCAP writer members :meth:`BagRecorder.flush` uses (rosbags 0.11, pinned)
_WRITER_MEMBERS = ('chunk', 'close_chunk', 'bio')


class RecorderError(RuntimeError):
    """The bag cannot be opened, written or repaired; the message names it."""


def _qos(depth: int, latched: bool) -> Qos:
    durability = QosDurability.TRANSIENT_LOCAL if latched else QosDurability.VOLATILE
    return Qos(history=QosHistory.KEEP_LAST, depth=depth, reliability=QosReliability.RELIABLE,
               durability=durability, deadline=_INF, lifespan=_INF,
               liveliness=QosLiveliness.AUTOMATIC, liveliness_lease_duration=_INF,
               avoid_ros_namespace_conventions=False)


def _qos_time(nanoseconds: int) -> QosTime:
    sec, nsec = divmod(int(nanoseconds), 1_000_000_000)
    return QosTime(sec=sec, nsec=nsec)


def qos_from_profile(profile: QoSProfile) -> Qos:
    """
    Convert an rclpy QoS profile (e.g. a publisher's, from the graph) to a rosbags Qos.

    The graph reports what DDS discovery carries: history and depth of a remote writer are
    unknown (``UNKNOWN``, 0), as ``ros2 bag record`` stores them too.
    """
    return Qos(history=QosHistory[profile.history.name],
               depth=int(profile.depth),
               reliability=QosReliability[profile.reliability.name],
               durability=QosDurability[profile.durability.name],
               deadline=_qos_time(profile.deadline.nanoseconds),
               lifespan=_qos_time(profile.lifespan.nanoseconds),
               liveliness=QosLiveliness[profile.liveliness.name],
               liveliness_lease_duration=_qos_time(
                   profile.liveliness_lease_duration.nanoseconds),
               avoid_ros_namespace_conventions=bool(profile.avoid_ros_namespace_conventions))


def adapted_qos(offered: Sequence[QoSProfile], depth: int) -> QoSProfile:
    """
    Return the subscription QoS that matches every offer and loses the least.

    Reliable when every publisher is reliable, transient-local when every publisher is
    (rosbag2's rule), keep-last ``depth``; reliable and volatile when nothing is offered.
    """
    reliable = all(p.reliability == ReliabilityPolicy.RELIABLE for p in offered)
    latched = bool(offered) and all(p.durability == DurabilityPolicy.TRANSIENT_LOCAL
                                    for p in offered)
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=(ReliabilityPolicy.RELIABLE if reliable
                                   else ReliabilityPolicy.BEST_EFFORT),
                      durability=(DurabilityPolicy.TRANSIENT_LOCAL if latched
                                  else DurabilityPolicy.VOLATILE))


def ros_type_name(msg_class: Any) -> str:
    """'sensor_msgs/msg/JointState' of a generated message class."""
    module = msg_class.__module__.split('.')[0]
    return f'{module}/msg/{msg_class.__name__}'


class BagRecorder:
    """
    Subscribes to topics and writes every message it receives to a bag.

    Use as a context manager, or call :meth:`close`; closing takes what the
    subscriptions still hold, then writes the summary and the metadata.
    """

    def __init__(self, node: Node, path: Path, topics: Sequence[tuple[str, Any]],
                 depth: int = 1000, volatile: Sequence[str] = ('/diagnostics',), *,
                 flush_period: float | None = 1.0) -> None:
        """
        Open ``path`` (must not exist) and subscribe to ``topics`` [(name, class)].

        Subscriptions are transient-local (the node publishers keep their last samples
        for a recorder that matched late), except for the ``volatile`` topics; more
        topics can be added with :meth:`add_topic`.

        :param depth: history depth of every subscription.
        :param flush_period: wall-clock seconds between :meth:`flush` calls (a steady
            timer on ``node``); ``None`` or 0: only at :meth:`close`.
        :raises RecorderError: ``path`` exists or cannot be created, or a type is unknown.
        """
        self._node = node
        self.path = Path(path)
        self._depth = depth
        try:
            self._writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
            self._writer.open()
        except Exception as exc:  # noqa: BLE001 - rosbags raises WriterError and OSError
            raise RecorderError(f'cannot open bag {self.path}: {exc}') from None
        storage = self._writer.storage
        missing = [m for m in _WRITER_MEMBERS if not hasattr(storage, m)]
        if missing:   # a rosbags other than requirements.txt's: flushing would break
            self._writer.abort()
            raise RecorderError(f'rosbags {type(storage).__name__} has no {missing}: '
                                'cannot flush the bag (pin rosbags as requirements.txt)')
        self.counts: dict[str, int] = {}
        #: message type per recorded (fully qualified) topic
        self.types: dict[str, str] = {}
        #: messages on disk after the last flush (all of them after close)
        self.flushed = 0
        self._subs: list[Any] = []
        self._callbacks: list[Callable[[Any], None]] = []
        #: the newest recorded /clock (ns), for a recorder on sim time; None before one
        self._sim_now: list[int | None] = [None]
        self._dirty = True        # the MCAP header is still in the file's buffer
        self._open = True
        try:
            for name, cls in topics:
                latched = name not in volatile
                qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                                 reliability=ReliabilityPolicy.RELIABLE,
                                 durability=(DurabilityPolicy.TRANSIENT_LOCAL if latched
                                             else DurabilityPolicy.VOLATILE))
                offered = (_qos(QOS['sample'].depth, True) if latched
                           else _qos(QOS['diagnostics'].depth, False))
                self.add_topic(name, cls, qos=qos, offered=[offered])
        except BaseException:
            self.close()
            raise
        self._timer = None
        if flush_period:
            self._timer = node.create_timer(flush_period, self.flush,
                                            clock=Clock(clock_type=ClockType.STEADY_TIME))

    def add_topic(self, name: str, msg_class: Any, *, qos: QoSProfile,
                  offered: Sequence[Qos] = ()) -> str:
        """
        Subscribe to one more topic and add it to the bag.

        :param name: topic name, resolved with the node's namespace and remappings.
        :param msg_class: the generated message class.
        :param qos: the subscription's QoS.
        :param offered: the publishers' offered QoS, stored in the bag.
        :return: the fully qualified topic name.
        :raises RecorderError: the topic is recorded already, or rosbags does not know
            the type (no message definition to store).
        """
        full = self._node.resolve_topic_name(name)
        if full in self.types:
            raise RecorderError(f'{full} is recorded already')
        typename = ros_type_name(msg_class)
        if typename not in _TYPESTORE.fielddefs:
            raise RecorderError(f"{full}: type {typename} is unknown to rosbags' ROS 2 Jazzy "
                                'typestore (no message definition to store)')
        conn = self._writer.add_connection(full, typename, typestore=_TYPESTORE,
                                           offered_qos_profiles=list(offered))
        self.counts[full] = 0
        self.types[full] = typename
        self._dirty = True
        cb = self._callback(conn, full)
        self._callbacks.append(cb)
        self._subs.append(self._node.create_subscription(msg_class, name, cb, qos, raw=True))
        return full

    def _callback(self, conn: Any, topic: str) -> Callable[[Any], None]:
        clock = self._node.get_clock()
        write = self._writer.write
        counts = self.counts
        sim_time = bool(self._node.get_parameter('use_sim_time').value)
        sim_now = self._sim_now

        def now_ns() -> int:
            if not sim_time:
                return time.time_ns()          # ROS time without sim time: the system clock
            t = sim_now[0]
            return clock.now().nanoseconds if t is None else t

        if topic == '/clock' and sim_time:
            def cb(data: bytes) -> None:
                if self._open:
                    sec, nanosec = _CLOCK_CDR[bool(data[1] & 1)].unpack_from(data, 4)
                    sim_now[0] = sec * 1_000_000_000 + nanosec
                    write(conn, sim_now[0], data)
                    counts[topic] += 1
                    self._dirty = True
            return cb

        def cb(data: bytes) -> None:   # noqa: F811 - one of the two definitions is returned
            if self._open:
                write(conn, now_ns(), data)
                counts[topic] += 1
                self._dirty = True
        return cb

    def flush(self) -> None:
        """
        Put everything received so far on disk (a no-op when nothing changed).

        Closes the open chunk (written with its message index), flushes the file and
        fsyncs it. A bag whose recorder was killed holds what it had at the last flush;
        :func:`reindex` makes it readable.
        """
        if not self._open or not self._dirty:
            return
        storage: Any = self._writer.storage      # rosbags' McapWriter
        try:
            if storage.chunk.bio.tell():
                storage.close_chunk()
            storage.bio.flush()
            os.fsync(storage.bio.fileno())
        except OSError as exc:
            raise RecorderError(f'cannot write bag {self.path}: {exc}') from None
        self._dirty = False
        self.flushed = sum(self.counts.values())

    def drain(self) -> int:
        """
        Write every message the subscriptions hold and no callback has seen yet.

        What DDS has acknowledged to a reliable publisher waits in the reader's history
        until an executor takes it; a recorder that stops must take it first.

        :return: how many messages were taken.
        """
        taken = 0
        if not self._open:
            return taken
        for sub, cb in zip(self._subs, self._callbacks):
            for _ in range(2 * self._depth):     # bounded: a fast publisher keeps adding
                try:
                    got = take(sub)
                except InvalidHandle:            # destroyed, or its context shut down
                    break
                if got is None:
                    break
                cb(got)
                taken += 1
        return taken

    def close(self) -> None:
        """Take what the subscriptions hold, stop recording and finish the bag (idempotent)."""
        if not self._open:
            return
        try:
            self.drain()
        except Exception:  # noqa: BLE001 - rclpy's RCLError: the context is gone
            pass
        self._open = False
        timer = getattr(self, '_timer', None)
        if timer is not None:
            self._node.destroy_timer(timer)
            self._timer = None
        for sub in self._subs:
            self._node.destroy_subscription(sub)
        self._subs.clear()
        try:
            self._writer.close()
        except OSError as exc:
            raise RecorderError(f'cannot finish bag {self.path}: {exc}') from None
        self.flushed = sum(self.counts.values())

    def __enter__(self) -> BagRecorder:
        """Context manager: the recorder itself."""
        return self

    def __exit__(self, *exc: object) -> None:
        """Close the bag."""
        self.close()

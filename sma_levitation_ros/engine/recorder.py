# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Record topics to a rosbag2 (MCAP storage, metadata version 9) with ``rosbags``.

Subscriptions are raw (serialized CDR), so messages go to the bag without being
deserialized. The bag timestamp is the recorder's clock at reception (simulated time
when the recorder uses sim time). Offered QoS profiles are stored per topic.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Sequence

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosbags.interfaces import (Qos, QosDurability, QosHistory, QosLiveliness,
                                QosReliability, QosTime)
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import get_typestore, Stores

from ..nodes.common import PUBLISHER_DEPTH

__all__ = ['BagRecorder', 'RecorderError']

_TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
_ZERO = QosTime(sec=0, nsec=0)
_INF = QosTime(sec=9223372036, nsec=854775807)


class RecorderError(RuntimeError):
    """The bag cannot be opened or written; the message names it."""


def _qos(depth: int, latched: bool) -> Qos:
    durability = QosDurability.TRANSIENT_LOCAL if latched else QosDurability.VOLATILE
    return Qos(history=QosHistory.KEEP_LAST, depth=depth, reliability=QosReliability.RELIABLE,
               durability=durability, deadline=_INF, lifespan=_INF,
               liveliness=QosLiveliness.AUTOMATIC, liveliness_lease_duration=_INF,
               avoid_ros_namespace_conventions=False)


def ros_type_name(msg_class: Any) -> str:
    """'sensor_msgs/msg/JointState' of a generated message class."""
    module = msg_class.__module__.split('.')[0]
    return f'{module}/msg/{msg_class.__name__}'


class BagRecorder:
    """
    Subscribes to topics and writes every message it receives to a bag.

    Use as a context manager, or call :meth:`close`; closing writes the metadata.
    """

    def __init__(self, node: Node, path: Path, topics: Sequence[tuple[str, Any]],
                 depth: int = 1000, volatile: Sequence[str] = ('/diagnostics',)) -> None:
        """
        Open ``path`` (must not exist) and subscribe to ``topics`` [(name, class)].

        Subscriptions are transient-local (the node publishers keep their last samples
        for a recorder that matched late), except for the ``volatile`` topics.
        """
        self._node = node
        self.path = Path(path)
        try:
            self._writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
            self._writer.open()
        except Exception as exc:  # noqa: BLE001 - rosbags raises WriterError and OSError
            raise RecorderError(f'cannot open bag {self.path}: {exc}') from None
        self.counts: dict[str, int] = {}
        self._subs = []
        for name, cls in topics:
            latched = name not in volatile
            qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                             reliability=ReliabilityPolicy.RELIABLE,
                             durability=(DurabilityPolicy.TRANSIENT_LOCAL if latched
                                         else DurabilityPolicy.VOLATILE))
            full = node.resolve_topic_name(name)
            offered = _qos(PUBLISHER_DEPTH, True) if latched else _qos(10, False)
            conn = self._writer.add_connection(full, ros_type_name(cls), typestore=_TYPESTORE,
                                               offered_qos_profiles=[offered])
            self.counts[full] = 0
            self._subs.append(node.create_subscription(
                cls, name, self._callback(conn, full), qos, raw=True))
        self._open = True

    def _callback(self, conn: Any, topic: str) -> Any:
        clock = self._node.get_clock()
        write = self._writer.write
        counts = self.counts

        def cb(data: bytes) -> None:
            if self._open:
                write(conn, clock.now().nanoseconds, data)
                counts[topic] += 1
        return cb

    def close(self) -> None:
        """Stop recording and finish the bag (idempotent)."""
        if self._open:
            self._open = False
            for sub in self._subs:
                self._node.destroy_subscription(sub)
            self._writer.close()

    def __enter__(self) -> BagRecorder:
        """Context manager: the recorder itself."""
        return self

    def __exit__(self, *exc: object) -> None:
        """Close the bag."""
        self.close()

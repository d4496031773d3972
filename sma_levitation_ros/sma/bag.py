# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
The arm's rig topics in a rosbag2, with ``rosbags`` (no rclpy): write and read.

What a rig records and identification needs: ``joint_states`` (position = measured
angle, effort = the voltage the amplifier applied over the sample interval ending at
the stamp) and the ``wire_voltage`` commands. The writer serves the core engine's
open-loop run (the ros engine records with ``engine.recorder``); the reader takes
MCAP and sqlite3 bags of metadata version 8 or 9 and never looks at other topics.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math
from pathlib import Path
import struct
from typing import Any, Sequence

import numpy as np

__all__ = ['ArmRecording', 'BagError', 'read_arm_bag', 'write_arm_bag']

#: a sample interval longer than this many times the median one is a gap
GAP_FACTOR = 3.0
_JOINT_STATES = 'sensor_msgs/msg/JointState'
_FLOAT64 = 'std_msgs/msg/Float64'


class BagError(ValueError):
    """A bag cannot be read, or lacks or spoils what identification needs (named)."""


def _typestore() -> Any:
    from rosbags.typesys import get_typestore, Stores
    return get_typestore(Stores.ROS2_JAZZY)


def _qos() -> Any:
    """Return what the package's publishers offer: reliable, transient-local, depth 100."""
    from rosbags.interfaces import (Qos, QosDurability, QosHistory, QosLiveliness,
                                    QosReliability, QosTime)
    zero = QosTime(sec=0, nsec=0)
    return Qos(history=QosHistory.KEEP_LAST, depth=100, reliability=QosReliability.RELIABLE,
               durability=QosDurability.TRANSIENT_LOCAL, deadline=zero, lifespan=zero,
               liveliness=QosLiveliness.AUTOMATIC, liveliness_lease_duration=zero,
               avoid_ros_namespace_conventions=False)


def write_arm_bag(path: str | Path, t: Sequence[float], angle: Sequence[float],
                  applied: Sequence[float], commands: Sequence[float], *,
                  namespace: str = '/sma_arm', joint_name: str = 'arm',
                  storage: str = 'mcap', version: int = 9, effort: bool = True) -> None:
    """
    Write a recording as a rig's recorder would.

    ``joint_states`` at each sample time (stamp and bag time), ``wire_voltage`` with the
    command given after each sample (bag time = the sample's, as a lockstep recorder
    stores it).

    :param path: bag folder to create (must not exist).
    :param t: sample times (s).
    :param angle: measured angle at each sample (rad).
    :param applied: voltage applied over the interval ending at each sample (V).
    :param commands: voltage commanded after each sample (V); NaN: none published.
    :param storage: ``'mcap'`` or ``'sqlite3'``.
    :param version: rosbag2 metadata version, 8 or 9.
    :param effort: False: joint_states without effort, as an encoder alone records it.
    :raises BagError: the bag cannot be created.
    """
    from rosbags.rosbag2 import StoragePlugin, Writer
    ts = _typestore()
    plugin = {'mcap': StoragePlugin.MCAP, 'sqlite3': StoragePlugin.SQLITE3}[storage]
    joint_type = ts.types[_JOINT_STATES]
    header = ts.types['std_msgs/msg/Header']
    stamp = ts.types['builtin_interfaces/msg/Time'](sec=0, nanosec=0)
    msg = joint_type(header=header(stamp=stamp, frame_id=''), name=[joint_name],
                     position=np.zeros(1), velocity=np.zeros(0),
                     effort=np.zeros(1 if effort else 0))
    command = ts.types[_FLOAT64](data=0.0)
    ns = '/' + namespace.strip('/') if namespace.strip('/') else ''
    try:
        writer = Writer(Path(path), version=version,  # type: ignore[arg-type]
                        storage_plugin=plugin)
        writer.open()
    except Exception as exc:  # noqa: BLE001 - rosbags raises WriterError and OSError
        raise BagError(f'cannot create bag {path}: {exc}') from None
    try:
        qos = [_qos()]
        c_joint = writer.add_connection(f'{ns}/joint_states', _JOINT_STATES, typestore=ts,
                                        offered_qos_profiles=qos)
        c_cmd = writer.add_connection(f'{ns}/wire_voltage', _FLOAT64, typestore=ts,
                                      offered_qos_profiles=qos)
        # one message serialised by rosbags, then only its values rewritten in place
        template = bytes(ts.serialize_cdr(msg, _JOINT_STATES))
        lay = _layout(template)
        assert lay is not None      # what rosbags writes for one joint is plain CDR
        at_pos = lay.position[0]
        at_eff = lay.effort[0] if effort else 0
        cmd_template = bytes(ts.serialize_cdr(command, _FLOAT64))
        for tk, y, v, u in zip(t, angle, applied, commands):
            ns_time = int(round(tk * 1e9))
            buf = bytearray(template)
            struct.pack_into('<iI', buf, lay.stamp, *divmod(ns_time, 1_000_000_000))
            struct.pack_into('<d', buf, at_pos, y)
            if effort:
                struct.pack_into('<d', buf, at_eff, v)
            writer.write(c_joint, ns_time, bytes(buf))
            if not math.isnan(u):
                data = bytearray(cmd_template)
                struct.pack_into('<d', data, 4, u)
                writer.write(c_cmd, ns_time, bytes(data))
    finally:
        writer.close()


@dataclass
class _Layout:
    """Byte offsets in a little-endian CDR JointState (arrays: offset of each value)."""

    stamp: int
    names: list[str]
    position: list[int]
    velocity: list[int]
    effort: list[int]

    def value_bytes(self) -> list[int]:
        """Every byte that holds a value (stamp, position, velocity, effort)."""
        out = list(range(self.stamp, self.stamp + 8))
        for at in self.position + self.velocity + self.effort:
            out += range(at, at + 8)
        return out


def _layout(raw: bytes) -> _Layout | None:
    """Parse where the values of a JointState lie (None: not little-endian CDR, or odd)."""
    if raw[:2] != b'\x00\x01':
        return None

    def align(pos: int, n: int) -> int:      # CDR aligns relative to the payload (byte 4)
        return 4 + -(-(pos - 4) // n) * n

    try:
        pos = 12                                     # stamp: int32 sec, uint32 nanosec
        pos = align(pos + 4 + struct.unpack_from('<I', raw, pos)[0], 4)    # frame_id
        names = []
        count = struct.unpack_from('<I', raw, pos)[0]
        pos += 4
        for _ in range(count):
            pos = align(pos, 4)
            size = struct.unpack_from('<I', raw, pos)[0]
            names.append(raw[pos + 4:pos + 3 + size].decode())
            pos += 4 + size
        arrays = []
        for _ in range(3):
            pos = align(pos, 4)
            count = struct.unpack_from('<I', raw, pos)[0]
            pos = align(pos + 4, 8) if count else pos + 4
            arrays.append([pos + 8 * k for k in range(count)])
            pos += 8 * count
    except (struct.error, UnicodeDecodeError):
        return None
    if pos != len(raw):
        return None
    return _Layout(4, names, *arrays)


def _decode_joint_states(raws: list[bytes], joint: str, deserialize: Any
                         ) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[str]] | None:
    """
    Stamps (ns), positions and efforts of ``joint`` in every message, all at once.

    Only when every message has the first one's layout (same length, same bytes outside
    the values, which rosbags' reading of the first confirms); None otherwise.
    """
    lay = _layout(raws[0]) if raws else None
    size = len(raws[0]) if raws else 0
    if lay is None or joint not in lay.names or any(len(r) != size for r in raws):
        return None
    i = lay.names.index(joint)
    first = deserialize(raws[0], _JOINT_STATES)
    table = np.frombuffer(b''.join(raws), dtype=np.uint8).reshape(len(raws), size)
    fixed = np.ones(size, dtype=bool)
    fixed[lay.value_bytes()] = False
    if not np.array_equal(table[:, fixed], np.broadcast_to(table[0, fixed],
                                                           (len(raws), int(fixed.sum())))):
        return None

    def column(at: int, dtype: str) -> np.ndarray:
        return np.ascontiguousarray(table[:, at:at + np.dtype(dtype).itemsize]).view(dtype)[:, 0]

    stamps = (column(lay.stamp, '<i4').astype(np.int64) * 1_000_000_000
              + column(lay.stamp + 4, '<u4').astype(np.int64))
    position = column(lay.position[i], '<f8') if len(lay.position) > i \
        else np.full(len(raws), math.nan)
    effort = column(lay.effort[i], '<f8') if len(lay.effort) > i \
        else np.full(len(raws), math.nan)
    got = (first.header.stamp.sec * 1_000_000_000 + first.header.stamp.nanosec,
           first.position[i] if len(first.position) > i else math.nan,
           first.effort[i] if len(first.effort) > i else math.nan)
    if not (stamps[0] == got[0] and np.array_equal([position[0], effort[0]], got[1:],
                                                   equal_nan=True)):
        return None
    return stamps, position.astype(float), effort.astype(float), lay.names


def _decode_commands(sent: list[tuple[int, bytes]], deserialize: Any
                     ) -> list[tuple[int, float]]:
    """(bag time, value) of Float64 messages: at once when all are plain 12-byte CDR."""
    if sent and all(len(raw) == 12 and raw[:4] == b'\x00\x01\x00\x00' for _, raw in sent):
        values = np.frombuffer(b''.join(raw[4:] for _, raw in sent), dtype='<f8')
        if values[0] == deserialize(sent[0][1], _FLOAT64).data:
            return [(t, float(v)) for (t, _), v in zip(sent, values)]
    return [(t, float(deserialize(raw, _FLOAT64).data)) for t, raw in sent]


@dataclass
class ArmRecording:
    """
    What identification reads from one bag.

    :ivar path: the bag.
    :ivar t: sample times from the first sample (s).
    :ivar angle: measured angle (rad).
    :ivar voltage: voltage applied over the interval ending at each sample (V; 0 at
        the first sample).
    :ivar voltage_source: ``'effort'`` (joint_states effort) or ``'wire_voltage'``
        (the commands, clamped to the amplifier range as it applies them).
    :ivar topic: the joint_states topic read.
    :ivar notes: what was repaired or assumed while reading (duplicate samples of a
        lockstep resend, refused commands).
    """

    path: Path
    t: np.ndarray
    angle: np.ndarray
    voltage: np.ndarray
    voltage_source: str
    topic: str
    notes: list[str] = field(default_factory=list)

    @property
    def duration(self) -> float:
        """Time from the first to the last sample (s)."""
        return float(self.t[-1]) if len(self.t) else 0.0

    @property
    def sample_interval(self) -> float:
        """Median sample interval (s)."""
        return float(np.median(np.diff(self.t))) if len(self.t) > 1 else 0.0


def _topic(conns: Sequence[Any], base: str, msgtype: str, path: Path,
           namespace: str | None = None) -> Any:
    hits = [c for c in conns if c.topic.rsplit('/', 1)[-1] == base and c.msgtype == msgtype]
    if namespace is not None:
        hits = [c for c in hits if c.topic.rsplit('/', 1)[0] == namespace] or hits
    names = sorted({c.topic for c in hits})
    if len(names) > 1:
        raise BagError(f'{path}: several {base} topics ({", ".join(names)}): record one arm '
                       'per bag')
    return [c for c in hits if c.topic == names[0]] if names else []


def _first_bad(t: np.ndarray, bad: np.ndarray) -> str:
    return f'{int(np.count_nonzero(bad))} samples (first at t = {t[np.argmax(bad)]:.3f} s)'


def read_arm_bag(path: str | Path, *, joint_name: str = 'arm',
                 max_voltage: float = math.inf) -> ArmRecording:
    """
    Read the measured angle and the applied voltage of one arm from a bag.

    The voltage is joint_states' effort when every sample carries it, else the
    ``wire_voltage`` command in force over each interval: the last one received before
    the sample (0 V before the first command; a non-finite command is refused and the
    last one holds, as the amplifier does). Samples repeated with the same stamp (a
    lockstep resend) are read once.

    :param path: the bag folder (metadata.yaml and its storage file).
    :param joint_name: the arm's joint in joint_states.
    :param max_voltage: commands are clamped to ``[0, max_voltage]`` (V).
    :raises BagError: unreadable bag; no joint_states with the joint; no voltage
        (neither effort nor wire_voltage); non-finite angles or efforts; a gap longer
        than :data:`GAP_FACTOR` median intervals; fewer than 2 samples.
    """
    from rosbags.highlevel import AnyReader
    path = Path(path)
    if not path.is_dir():
        raise BagError(f'{path}: no such bag folder' if not path.exists() else
                       f'{path}: not a bag folder (give the folder holding metadata.yaml)')
    ts = _typestore()
    try:
        reader = AnyReader([path], default_typestore=ts)
        reader.open()
    except Exception as exc:  # noqa: BLE001 - rosbags raises several error types
        raise BagError(f'{path}: not a readable rosbag2 ({exc})') from None
    try:
        conns = list(reader.connections)
        joint = _topic(conns, 'joint_states', _JOINT_STATES, path)
        if not joint:
            topics = ', '.join(sorted({c.topic for c in conns})) or 'none'
            raise BagError(f'{path}: no joint_states topic (sensor_msgs/msg/JointState); '
                           f'topics: {topics}')
        topic = joint[0].topic
        cmd = _topic(conns, 'wire_voltage', _FLOAT64, path, topic.rsplit('/', 1)[0])
        deserialize: Any = ts.deserialize_cdr   # the standard types: the package's store
        raws: list[bytes] = []
        sent: list[tuple[int, bytes]] = []
        for conn, t_bag, raw in reader.messages(connections=joint + cmd):   # one pass
            if conn.topic == topic:
                raws.append(bytes(raw))
            else:
                sent.append((t_bag, bytes(raw)))
        fast = _decode_joint_states(raws, joint_name, deserialize)
        if fast is not None:
            keys, pos_all, eff_all, names = fast
        else:                                    # messages differ: one by one
            rows, names = [], []
            for raw in raws:
                m = deserialize(raw, _JOINT_STATES)
                names = list(m.name)
                if joint_name not in names:
                    continue
                i = names.index(joint_name)
                rows.append((m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec,
                             float(m.position[i]) if len(m.position) > i else math.nan,
                             float(m.effort[i]) if len(m.effort) > i else math.nan))
            keys = np.array([r[0] for r in rows], dtype=np.int64)
            pos_all = np.array([r[1] for r in rows])
            eff_all = np.array([r[2] for r in rows])
        # a lockstep resend repeats a sample with its stamp: the first one counts
        _, first_seen = np.unique(keys, return_index=True)
        resent = len(keys) - len(first_seen)
        keep = np.sort(first_seen)
        stamps, angle, effort = keys[keep], pos_all[keep], eff_all[keep]
        commands = _decode_commands(sent, deserialize)
    except BagError:
        raise
    except Exception as exc:  # noqa: BLE001 - a corrupt chunk or message
        raise BagError(f'{path}: cannot read messages ({exc})') from None
    finally:
        reader.close()
    if not len(stamps):
        raise BagError(f'{path}: {topic} has no sample of joint {joint_name!r}'
                       + (f' (names: {names})' if names else ''))
    order = np.argsort(stamps, kind='stable')
    st = stamps[order]
    t = (st - st[0]) * 1e-9
    y = angle[order]
    e = effort[order]
    notes = [f'{resent} repeated samples (same stamp) read once'] if resent else []
    if len(t) < 2:
        raise BagError(f'{path}: {topic} has only {len(t)} sample')
    bad = ~np.isfinite(y)
    if bad.any():
        raise BagError(f'{path}: {topic} position is missing or not finite in '
                       f'{_first_bad(t, bad)}')
    has_effort = ~np.isnan(e)
    if has_effort.all():
        bad = ~np.isfinite(e)
        if bad.any():
            raise BagError(f'{path}: {topic} effort is not finite in {_first_bad(t, bad)}')
        voltage, source = e, 'effort'
    elif commands:
        voltage, source = _applied_commands(st, commands, max_voltage, notes), 'wire_voltage'
        if has_effort.any():
            notes.append(f'effort missing in {int(np.count_nonzero(~has_effort))} samples: '
                         'the wire_voltage commands are used')
    else:
        raise BagError(f'{path}: no applied voltage: {topic} carries no effort and the bag '
                       'has no wire_voltage topic (std_msgs/msg/Float64)')
    steps = np.diff(t)
    median = float(np.median(steps))
    if not median > 0.0:
        raise BagError(f'{path}: {topic} stamps do not advance')
    gap = steps > GAP_FACTOR * median
    if gap.any():
        i = int(np.argmax(steps))
        raise BagError(f'{path}: {topic} has {int(np.count_nonzero(gap))} gaps; the longest '
                       f'is {steps[i]:.3f} s at t = {t[i]:.3f} s (median sample interval '
                       f'{median * 1e3:.3g} ms)')
    return ArmRecording(path, t, y, voltage, source, topic, notes)


def _applied_commands(stamps: np.ndarray, commands: list[tuple[int, float]],
                      max_voltage: float, notes: list[str]) -> np.ndarray:
    """Voltage over the interval ending at each sample: the last command before it."""
    t_cmd = np.array([c[0] for c in commands], dtype=np.int64)
    v_cmd = np.array([c[1] for c in commands])
    order = np.argsort(t_cmd, kind='stable')
    t_cmd, v_cmd = t_cmd[order], v_cmd[order]
    bad = ~np.isfinite(v_cmd)
    if bad.any():
        notes.append(f'{int(np.count_nonzero(bad))} non-finite wire_voltage commands refused '
                     '(the last one holds, as the amplifier does)')
        t_cmd, v_cmd = t_cmd[~bad], v_cmd[~bad]
    v_cmd = np.clip(v_cmd, 0.0, max_voltage)
    pick = np.searchsorted(t_cmd, stamps, side='left') - 1
    out = np.where(pick >= 0, v_cmd[np.maximum(pick, 0)], 0.0) if len(t_cmd) else \
        np.zeros(len(stamps))
    out[0] = 0.0
    return out

# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Repair a rosbag2 (MCAP) whose recorder died: :func:`reindex`.

A killed :class:`~.recorder.BagRecorder` leaves a file with every flushed chunk but no
summary, footer or ``metadata.yaml``. :func:`reindex` drops an unfinished record at the
end, appends the summary and footer a clean close writes, and rebuilds
``metadata.yaml`` from the messages in the file. No rclpy here.
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass, field
from io import BytesIO, StringIO
import os
from pathlib import Path
import struct
from typing import Any, BinaryIO

from rosbags.rosbag2.errors import ReaderError
from rosbags.rosbag2.metadata import dump_qos_v9
from rosbags.rosbag2.storage_mcap import (Channel, decompress, get_qos, McapWriter,
                                          PendingChunk, Schema, write_record)
from rosbags.typesys import get_types_from_msg, get_typestore, Stores
from ruamel.yaml import YAML

__all__ = ['ReindexError', 'ReindexResult', 'reindex']

_TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
_MAGIC = b'\x89MCAP0\r\n'


class ReindexError(RuntimeError):
    """The bag cannot be repaired; the message names it and why."""


@dataclass
class ReindexResult:
    """What :func:`reindex` found and did."""

    #: the MCAP file had its footer: it was left as it was
    intact: bool
    #: messages per topic in the readable bag
    counts: dict[str, int] = field(default_factory=dict)
    #: bytes of unfinished records cut from the end of the file
    dropped_bytes: int = 0
    #: metadata.yaml was (re)written
    wrote_metadata: bool = False

    @property
    def messages(self) -> int:
        """Messages in the readable bag."""
        return sum(self.counts.values())


@dataclass
class _Chunk:
    start: int            # file offset of the chunk record
    end: int              # file offset after it
    t_min: int
    t_max: int
    compression: str
    compressed_size: int
    uncompressed_size: int
    msgs: dict[int, list[tuple[int, int]]]      # channel -> [(log time, offset in chunk)]
    index: dict[int, int] = field(default_factory=dict)   # channel -> message index offset
    index_end: int = 0


@dataclass
class _Scan:
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, tuple[int, str, str, bytes]] = field(default_factory=dict)
    chunks: list[_Chunk] = field(default_factory=list)
    valid_end: int = 0        # the file is readable up to here
    data_end: int = 0         # where the data section stopped (DataEnd, truncation, junk)


_U16 = struct.Struct('<H')
_U32 = struct.Struct('<I')
_U64 = struct.Struct('<Q')


def _string(buf: bytes, pos: int) -> tuple[str, int]:
    (n,) = _U32.unpack_from(buf, pos)
    end = pos + 4 + n
    if end > len(buf):
        raise ValueError('string past the end of its record')
    return buf[pos + 4:end].decode(), end


def _parse_schema(body: bytes) -> Schema:
    (sid,) = _U16.unpack_from(body, 0)
    name, pos = _string(body, 2)
    encoding, pos = _string(body, pos)
    data, _ = _string(body, pos)
    return Schema(sid, name, encoding, data)


def _parse_channel(body: bytes) -> tuple[int, tuple[int, str, str, bytes]]:
    cid, sid = struct.unpack_from('<HH', body, 0)
    topic, pos = _string(body, 4)
    encoding, pos = _string(body, pos)
    (n,) = _U32.unpack_from(body, pos)
    return cid, (sid, topic, encoding, bytes(body[pos + 4:pos + 4 + n]))


def _parse_chunk(body: bytes, start: int, end: int, scan: _Scan) -> _Chunk:
    t_min, t_max, size, crc = struct.unpack_from('<QQQI', body, 0)
    compression, pos = _string(body, 28)
    (csize,) = _U64.unpack_from(body, pos)
    data = body[pos + 8:pos + 8 + csize]
    if len(data) != csize:
        raise ValueError('chunk data past the end of its record')
    raw = decompress(data, compression, size, crc)
    msgs: dict[int, list[tuple[int, int]]] = defaultdict(list)
    schemas, channels = {}, {}
    at = 0
    while at < len(raw):
        op = raw[at]
        (n,) = _U64.unpack_from(raw, at + 1)
        rec = raw[at + 9:at + 9 + n]
        if len(rec) != n:
            raise ValueError('record past the end of its chunk')
        if op == 0x03:
            schema = _parse_schema(rec)
            schemas[schema.id] = schema
        elif op == 0x04:
            cid, chan = _parse_channel(rec)
            channels[cid] = chan
        elif op == 0x05:
            (cid,) = _U16.unpack_from(rec, 0)
            (log_time,) = _U64.unpack_from(rec, 6)
            msgs[cid].append((log_time, at))
        at += 9 + n
    scan.schemas.update(schemas)        # only once the whole chunk has parsed
    scan.channels.update(channels)
    return _Chunk(start, end, t_min, t_max, compression, csize, size, dict(msgs))


def _scan(bio: BinaryIO, size: int) -> _Scan:
    """Walk the data section; stop at DataEnd, at a truncated record or at junk."""
    scan = _Scan()
    bio.seek(0)
    head = bio.read(17)
    if len(head) < 9 and _MAGIC.startswith(head[:8]):
        raise ReindexError('no MCAP header: the recorder died before its first flush, '
                           'nothing to recover')
    if head[:8] != _MAGIC or head[8:9] != b'\x01':
        raise ReindexError('not an MCAP file (bad magic)')
    pos = 17 + _U64.unpack(head[9:])[0] if len(head) == 17 else size + 1
    if pos > size:
        raise ReindexError('no complete MCAP header: the recorder died before its first '
                           'flush, nothing to recover')
    scan.valid_end = pos
    chunk: _Chunk | None = None
    while pos + 9 <= size:
        bio.seek(pos)
        op, n = struct.unpack('<BQ', bio.read(9))
        end = pos + 9 + n
        if end > size:
            break                                   # an unfinished record: the crash
        if op == 0x0F:                              # DataEnd: the summary follows
            break
        body = bio.read(n)
        try:
            if op == 0x06:
                chunk = _parse_chunk(body, pos, end, scan)
                scan.chunks.append(chunk)
                chunk.index_end = end
            elif op == 0x07 and chunk is not None and chunk.index_end == pos:
                cid, _ = struct.unpack_from('<HI', body, 0)
                chunk.index[cid] = pos
                chunk.index_end = end
            elif op == 0x03:
                schema = _parse_schema(body)
                scan.schemas[schema.id] = schema
            elif op == 0x04:
                cid, chan = _parse_channel(body)
                scan.channels[cid] = chan
            elif op == 0x05:
                raise ReindexError(f'a message outside any chunk at offset {pos}: not '
                                   "written by rosbags' MCAP writer, not reindexed")
            elif op in (0x0C, 0x0D):                # a clean close's metadata: rewritten
                pos = end
                continue
        except (ValueError, struct.error, ReaderError, UnicodeDecodeError):
            break                                   # junk (e.g. zeros after a power loss)
        pos = end
        scan.valid_end = pos
    scan.data_end = pos
    return scan


def _chunk_index(chunk: _Chunk) -> BytesIO:
    """Return the body of a chunk's ChunkIndex record (as rosbags writes it)."""
    rec = BytesIO()
    rec.write(_U64.pack(chunk.t_min))
    rec.write(_U64.pack(chunk.t_max))
    rec.write(_U64.pack(chunk.start))
    rec.write(_U64.pack(chunk.end - chunk.start))
    rec.write(_U32.pack(len(chunk.index) * 10))
    for cid, offset in chunk.index.items():
        rec.write(struct.pack('<HQ', cid, offset))
    rec.write(_U64.pack(chunk.index_end - chunk.end))
    encoded = chunk.compression.encode()
    rec.write(_U32.pack(len(encoded)) + encoded)
    rec.write(_U64.pack(chunk.compressed_size))
    rec.write(_U64.pack(chunk.uncompressed_size))
    return rec


def _write_message_index(bio: BinaryIO, chunk: _Chunk) -> None:
    """Append the MessageIndex records of ``chunk`` at the current position."""
    chunk.index = {}
    for cid, msgs in chunk.msgs.items():
        chunk.index[cid] = bio.tell()
        rec = BytesIO()
        rec.write(struct.pack('<HI', cid, len(msgs) * 16))
        for log_time, offset in msgs:
            rec.write(struct.pack('<QQ', log_time, offset))
        write_record(bio, 0x07, rec)
    chunk.index_end = bio.tell()


def _digest(typename: str, schema: Schema | None) -> str:
    """Return the RIHS01 hash of a type, from the Jazzy store or the bag's own definition."""
    if typename in _TYPESTORE.fielddefs:
        return _TYPESTORE.hash_rihs01(typename)
    if schema is None or schema.encoding != 'ros2msg':
        return ''
    try:
        store = get_typestore(Stores.EMPTY)
        store.register(get_types_from_msg(schema.data, typename))
        return store.hash_rihs01(typename)
    except Exception:  # noqa: BLE001 - a definition rosbags cannot parse: no hash
        return ''


def _metadata(mcap: Path, topics: list[dict[str, Any]], t_min: int, t_max: int
              ) -> dict[str, Any]:
    """Return the rosbag2 metadata (version 9) as rosbags' Writer.close writes it."""
    count = sum(t['message_count'] for t in topics)
    duration = max(0, t_max - t_min)
    return {
        'version': 9,
        'storage_identifier': 'mcap',
        'relative_file_paths': [mcap.name],
        'duration': {'nanoseconds': duration},
        'starting_time': {'nanoseconds_since_epoch': t_min},
        'message_count': count,
        'topics_with_message_count': topics,
        'compression_format': '',
        'compression_mode': '',
        'files': [{'path': mcap.name, 'starting_time': {'nanoseconds_since_epoch': t_min},
                   'duration': {'nanoseconds': duration}, 'message_count': count}],
        'custom_data': None,
        'ros_distro': 'rosbags',
    }


def _yaml(data: Any) -> str:
    yaml = YAML(typ='safe')
    yaml.default_flow_style = False
    out = StringIO()
    yaml.dump(data, out)
    return out.getvalue()


def _find_mcap(path: Path) -> Path:
    if not path.is_dir():
        raise ReindexError(f'{path} is not a bag directory')
    own = path / f'{path.name}.mcap'
    if own.is_file():
        return own
    found = sorted(path.glob('*.mcap'))
    if len(found) != 1:
        raise ReindexError(f'{path}: expected one .mcap file, found {len(found)}')
    return found[0]


def _intact(bio: BinaryIO, size: int) -> bool:
    if size < 17 + 37:
        return False
    bio.seek(size - 37)
    tail = bio.read(37)
    return tail[-8:] == _MAGIC and tail[:9] == b'\x02\x14' + bytes(7)


def reindex(path: Path | str, *, force: bool = False) -> ReindexResult:
    """
    Make the bag in directory ``path`` readable after its recorder died.

    A file without its footer is cut after the last complete chunk (and its message
    index, rebuilt when it was cut short); the summary and footer of a clean close are
    appended; ``metadata.yaml`` is rebuilt from the messages in the file. A complete
    file is left as it was, and ``metadata.yaml`` rewritten only when it is missing (or
    with ``force``).

    :raises ReindexError: not a bag directory, or not an MCAP file rosbags wrote.
    """
    path = Path(path)
    mcap = _find_mcap(path)
    size = mcap.stat().st_size
    with mcap.open('rb') as bio:
        intact = _intact(bio, size)
        scan = _scan(bio, size)
    last = scan.chunks[-1] if scan.chunks else None
    # the last chunk's message index may have been cut short: rebuild it
    regenerate = last is not None and set(last.index) != set(last.msgs)
    cut = last.end if regenerate and last is not None else scan.valid_end
    if intact and regenerate:
        raise ReindexError(f'{mcap}: a complete file whose last chunk has no index')

    channels = dict(sorted((cid, c) for cid, c in scan.channels.items()
                           if c[0] in scan.schemas))
    stats = dict.fromkeys(channels, 0)
    t_min, t_max = 2**63 - 1, 0
    for chunk in scan.chunks:
        for cid, msgs in chunk.msgs.items():
            if cid in stats:
                stats[cid] += len(msgs)
                t_min = min(t_min, min(t for t, _ in msgs))
                t_max = max(t_max, max(t for t, _ in msgs))
    topics: list[dict[str, Any]] = []
    for cid, (sid, topic, encoding, meta) in channels.items():
        schema = scan.schemas[sid]
        topics.append({
            'topic_metadata': {
                'name': topic, 'type': schema.name, 'serialization_format': encoding,
                'offered_qos_profiles': dump_qos_v9(get_qos(meta)),
                'type_description_hash': _digest(schema.name, schema)},
            'message_count': stats[cid]})
    info = _metadata(mcap, topics, t_min, t_max)
    result = ReindexResult(intact=intact, counts={t['topic_metadata']['name']:
                                                  t['message_count'] for t in topics})

    if not intact:
        result.dropped_bytes = size - cut
        writer: Any = McapWriter.__new__(McapWriter)    # its close() writes the summary
        writer.path = mcap
        writer.bio = mcap.open('r+b')
        try:
            writer.bio.seek(cut)
            writer.bio.truncate()
            if regenerate and last is not None:
                _write_message_index(writer.bio, last)
            writer.schemas = sorted(scan.schemas.values(), key=lambda s: s.id)
            writer.channels = [Channel(cid, scan.schemas[sid].name, topic, enc, meta)
                               for cid, (sid, topic, enc, meta) in channels.items()]
            writer.chunks = [_chunk_index(c) for c in scan.chunks]
            writer.chunk = PendingChunk(2**63 - 1, 0, BytesIO(), defaultdict(list))
            writer.compression = ''
            writer.message_start_time = t_min
            writer.message_end_time = t_max
            writer.channel_stats = stats
            writer.close(9, _yaml(info).strip())
        except BaseException:
            writer.bio.close()
            raise
        with mcap.open('rb') as bio:
            os.fsync(bio.fileno())
    meta_path = path / 'metadata.yaml'
    if not intact or force or not meta_path.exists():
        tmp = meta_path.with_suffix('.yaml.tmp')
        tmp.write_text(_yaml({'rosbag2_bagfile_information': info}), 'utf8')
        tmp.replace(meta_path)
        result.wrote_metadata = True
    return result

# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
sma_record: record topics to a rosbag2 (MCAP, metadata version 9), like ``ros2 bag record``.

::

    sma_record -o DIR (--topics T [T ...] | --all) [--use-sim-time] [--flush-period S]
               [--wait S] [--ros-args ...]
    sma_record --reindex DIR

The types of the topics are taken from the ROS graph: a topic is subscribed as soon as
it has a publisher (within ``--wait`` seconds for each of ``--topics``), with the QoS
that matches every offer; the offered profiles are stored in the bag. Messages are
written raw (CDR), stamped with the recorder's clock at reception (``--use-sim-time``:
/clock). Relative names resolve in the node's namespace (``--ros-args -r __ns:=/arm``),
remappings apply.

SIGINT or SIGTERM: the messages the subscriptions still hold are written, the bag is
closed (summary, ``metadata.yaml``) and the exit status is 0. Everything received is
flushed to disk every ``--flush-period`` seconds: after a SIGKILL (or a crash) the bag
holds what it had at the last flush, and ``sma_record --reindex DIR`` makes it readable.
Exit status 2: bad arguments (a ``--params-file`` that does not exist among them), an
existing output directory, a requested topic of a type
the recorder cannot store; 1: a requested topic did not appear in time, or the bag could
not be written.
"""

from __future__ import annotations

import argparse
import importlib
import math
from pathlib import Path
import sys
import time
from typing import Any, Sequence, TYPE_CHECKING

if TYPE_CHECKING:
    from .runtime import StopSignals

__all__ = ['main', 'message_class']

#: how often the graph is looked at for new topics (s)
GRAPH_POLL_S = 0.2


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog='sma_record',
        description='Record topics to a rosbag2 (MCAP storage), or repair a bag whose '
                    'recorder was killed (--reindex).')
    p.add_argument('-o', '--output', type=Path, metavar='DIR',
                   help='bag directory to create (must not exist)')
    what = p.add_mutually_exclusive_group()
    what.add_argument('--topics', nargs='+', metavar='TOPIC', help='topics to record')
    what.add_argument('-a', '--all', action='store_true',
                      help='record every topic that has a publisher (hidden ones excepted)')
    p.add_argument('--use-sim-time', action='store_true',
                   help='stamp messages with /clock instead of the system clock')
    p.add_argument('--flush-period', type=float, default=1.0, metavar='S',
                   help='seconds between flushes to disk; at most this much is lost when '
                        'the recorder is killed (0: only at the end; default 1)')
    p.add_argument('--wait', type=float, default=30.0, metavar='S',
                   help='seconds each of --topics may take to appear before the recorder '
                        'gives up (0: forever; default 30)')
    p.add_argument('--depth', type=int, default=1000,
                   help='history depth of each subscription (default 1000)')
    p.add_argument('--reindex', type=Path, metavar='DIR',
                   help='repair the bag in DIR after its recorder died, then exit')
    return p


def message_class(typename: str) -> Any:
    """
    Return the generated Python class of ``pkg/msg/Name``.

    :raises LookupError: the type is no message, or its package is not installed.
    """
    parts = typename.split('/')
    if len(parts) != 3 or parts[1] != 'msg':
        raise LookupError(f'{typename} is not a message type')
    try:
        return getattr(importlib.import_module(f'{parts[0]}.msg'), parts[2])
    except (ImportError, AttributeError):
        raise LookupError(f'no Python class of {typename} (package {parts[0]} is not '
                          'installed)') from None


def _hidden(topic: str) -> bool:
    return any(part.startswith('_') for part in topic.split('/'))


def _reindex(directory: Path) -> int:
    from ..engine.reindex import reindex, ReindexError
    try:
        result = reindex(directory)
    except (ReindexError, OSError) as exc:
        print(f'sma_record: error: {exc}', file=sys.stderr)
        return 1
    topics = ', '.join(f'{t} {n}' for t, n in result.counts.items()) or 'no topics'
    if result.intact:
        state = 'complete, left as it was' + (
            '; metadata.yaml rebuilt' if result.wrote_metadata else '')
    else:
        cut = (f'cut {result.dropped_bytes} bytes of an unfinished record, '
               if result.dropped_bytes else '')
        state = f'repaired: {cut}wrote the summary and metadata.yaml'
    print(f'sma_record: {directory}: {state}; {result.messages} messages ({topics})')
    return 0


class _Recording:
    """The recorder node's discovery: subscribe to each wanted topic once it appears."""

    def __init__(self, node: Any, recorder: Any, topics: Sequence[str] | None,
                 depth: int) -> None:
        self.node = node
        self.recorder = recorder
        self.depth = depth
        self.wanted = None if topics is None else [node.resolve_topic_name(t) for t in topics]
        self.skipped: set[str] = set()

    def pending(self) -> list[str]:
        """Return the requested topics not recorded yet."""
        return [t for t in self.wanted or () if t not in self.recorder.types]

    def poll(self) -> None:
        """
        Subscribe to every wanted topic that has a publisher now.

        :raises RecorderError: a requested topic's type cannot be recorded.
        """
        from ..engine.recorder import adapted_qos, qos_from_profile, RecorderError
        log = self.node.get_logger()
        wanted = None if self.wanted is None else set(self.pending())
        for topic, types in self.node.get_topic_names_and_types():
            if topic in self.recorder.types or topic in self.skipped:
                continue
            if (_hidden(topic) if wanted is None else topic not in wanted):
                continue
            offers = [i for i in self.node.get_publishers_info_by_topic(topic)
                      if i.topic_type == types[0]]
            if not offers:          # only subscribers so far: no type and QoS to go by
                continue
            if len(types) > 1:
                log.warning(f'{topic} has several types {types}: recording {types[0]}')
            try:
                cls = message_class(types[0])
                self.recorder.add_topic(
                    topic, cls, qos=adapted_qos([i.qos_profile for i in offers], self.depth),
                    offered=[qos_from_profile(i.qos_profile) for i in offers])
            except (LookupError, RecorderError) as exc:
                if wanted is not None:
                    raise (exc if isinstance(exc, RecorderError)
                           else RecorderError(f'{topic}: {exc}')) from None
                log.warning(f'not recording {topic}: {exc}')
                self.skipped.add(topic)
                continue
            log.info(f'recording {topic} ({types[0]}, {len(offers)} publisher'
                     + ('s)' if len(offers) != 1 else ')'))


def _record(opts: argparse.Namespace, ros_argv: list[str], stop: StopSignals) -> int:
    import rclpy
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from rclpy.signals import SignalHandlerOptions

    from .runtime import close, make_executor
    from ..engine.recorder import BagRecorder, RecorderError

    rclpy.init(args=ros_argv, signal_handler_options=SignalHandlerOptions.NO)
    node = recorder = executor = None
    code = 0
    try:
        overrides = [Parameter('use_sim_time', value=True)] if opts.use_sim_time else []
        node = Node('sma_record', parameter_overrides=overrides)
        log = node.get_logger()
        recorder = BagRecorder(node, opts.output, [], depth=opts.depth,
                               flush_period=opts.flush_period or None)
        recording = _Recording(node, recorder, opts.topics, opts.depth)
        executor = make_executor()
        executor.add_node(node)
        deadline = time.monotonic() + (opts.wait if opts.wait > 0 else math.inf)
        next_poll = 0.0
        flushing = (f'flush every {opts.flush_period:g} s' if opts.flush_period
                    else 'written at the end only')
        log.info(f'recording to {opts.output} ({flushing})')
        while stop.signal is None:
            executor.spin_once(timeout_sec=0.05)
            now = time.monotonic()
            if now < next_poll:
                continue
            next_poll = now + GRAPH_POLL_S
            try:
                recording.poll()
            except RecorderError as exc:        # a requested topic cannot be recorded
                print(f'sma_record: error: {exc}', file=sys.stderr)
                code = 2
                break
            missing = recording.pending()
            if missing and now > deadline:
                log.error(f'no publisher of {", ".join(missing)} appeared within '
                          f'{opts.wait:g} s')
                code = 1
                break
    except RecorderError as exc:                # the bag cannot be created or written
        print(f'sma_record: error: {exc}', file=sys.stderr)
        code = 1
    finally:
        if recorder is not None:
            try:
                recorder.close()
            except RecorderError as exc:
                print(f'sma_record: error: {exc}', file=sys.stderr)
                code = 1
            counts = ', '.join(f'{t} {n}' for t, n in recorder.counts.items()) or 'no topics'
            why = '' if stop.name is None else f' on {stop.name}'
            print(f'sma_record: closed {opts.output}{why}: {sum(recorder.counts.values())} '
                  f'messages ({counts})', file=sys.stderr)
        close(executor, node)
    return code


def main(args: Sequence[str] | None = None) -> int:
    """Console entry point; returns the exit status."""
    from rclpy.utilities import remove_ros_args

    from .ros_args import params_files, RosArgsError

    argv = ['sma_record', *(sys.argv[1:] if args is None else args)]
    try:
        params_files(argv[1:])
    except RosArgsError as exc:
        print(f'sma_record: error: {exc}', file=sys.stderr)
        return 2
    parser = _parser()
    opts = parser.parse_args(remove_ros_args(argv)[1:])
    if opts.reindex is not None:
        if opts.output or opts.topics or opts.all:
            parser.error('--reindex takes no other option')
        return _reindex(opts.reindex)
    if opts.output is None or not (opts.topics or opts.all):
        parser.error('give -o DIR and --topics or --all (or --reindex DIR)')
    if opts.flush_period < 0 or opts.wait < 0 or opts.depth < 1:
        parser.error('--flush-period and --wait must be >= 0, --depth >= 1')
    if opts.output.exists():
        print(f'sma_record: error: {opts.output} exists (a bag is never overwritten)',
              file=sys.stderr)
        return 2
    from .runtime import StopSignals
    with StopSignals() as stop:     # before rclpy: a signal in start-up still closes the bag
        return _record(opts, argv, stop)


if __name__ == '__main__':
    raise SystemExit(main())

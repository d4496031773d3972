# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
sma_start: start a closed loop once every node of it is up, as the runner does.

::

    sma_start {sma,plate} CONTROLLER [--lockstep] [--recorder] [--timeout S]
              [--settle S] [--ros-args ...]

The launch files start it beside the loop's nodes, whose simulator waits for its
``~/start`` (``node.autostart: false``). It waits until every topic of the loop has the
subscribers the loop's nodes create (counted from the interface table; ``--recorder``:
also a recorder's), lets DDS finish matching for ``--settle`` seconds, calls ``~/start``
of the held nodes (the simulator; in real time the set-point too) and exits 0. Names
resolve in the node's namespace (``--ros-args -r __ns:=/sma_arm``), remappings apply.

Exit status 1: the graph was incomplete after ``--timeout`` seconds, or a start failed
(one line saying which); 2: bad arguments.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from typing import NoReturn, Sequence

from ..interfaces.loops import controllers, graph_needs, LOOPS, started_nodes

__all__ = ['main']


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (exit status 2)."""

    def error(self, message: str) -> NoReturn:  # type: ignore[override]
        print(f'sma_start: error: {message}', file=sys.stderr)
        raise SystemExit(2)


def _parser() -> _Parser:
    p = _Parser(
        prog='sma_start',
        description="Wait until a closed loop's nodes are all up, then start its simulator.")
    p.add_argument('system', choices=tuple(LOOPS), help='which plant')
    p.add_argument('controller', help='the loop: ' + '; '.join(
        f'{s}: {", ".join(controllers(s))}' for s in LOOPS))
    p.add_argument('--lockstep', action='store_true',
                   help='the loop runs in lockstep (the nodes use /clock)')
    p.add_argument('--recorder', action='store_true',
                   help='also wait for a recorder of every topic (sma_record)')
    p.add_argument('--timeout', type=float, default=60.0, metavar='S',
                   help='seconds to wait for the graph and for each start (0: forever; '
                        'default 60)')
    p.add_argument('--settle', type=float, default=None, metavar='S',
                   help='seconds between a complete graph and the start (default: the '
                        "runner's, 3)")
    return p


def _start(opts: argparse.Namespace, ros_argv: list[str]) -> int:
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.node import Node

    from .runtime import close, make_executor
    from ..engine.common import RosRunError
    from ..engine.loop import call_start, GRAPH_SETTLE_S, wait_for_graph

    timeout = opts.timeout if opts.timeout > 0 else math.inf
    start_timeout = min(timeout, 60.0)      # the graph is complete: the services exist
    settle = GRAPH_SETTLE_S[opts.lockstep] if opts.settle is None else opts.settle
    need = graph_needs(opts.system, opts.controller, opts.lockstep, recorder=opts.recorder)
    rclpy.init(args=ros_argv)
    node = executor = None
    try:
        node = Node('sma_start')
        log = node.get_logger()
        executor = make_executor()
        executor.add_node(node)
        log.info(f'waiting for the {opts.system} loop ({opts.controller}, '
                 f'{"lockstep" if opts.lockstep else "real time"}) in '
                 f'{node.get_namespace()}')
        wait_for_graph(node, executor, (), need, timeout)
        settled = time.monotonic() + settle
        while time.monotonic() < settled:
            executor.spin_once(timeout_sec=0.05)
        for target in started_nodes(opts.system, opts.lockstep, opts.controller):
            call_start(node, executor, target, start_timeout)
            log.info(f'started {target}')
        return 0
    except RosRunError as exc:
        print(f'sma_start: error: {exc}', file=sys.stderr)
        return 1
    except (KeyboardInterrupt, ExternalShutdownException):
        return 0
    finally:
        close(executor, node)


def main(args: Sequence[str] | None = None) -> int:
    """Console entry point; returns the exit status."""
    from rclpy.utilities import remove_ros_args

    from .ros_args import params_files, RosArgsError

    argv = ['sma_start', *(sys.argv[1:] if args is None else args)]
    try:
        params_files(argv[1:])
    except RosArgsError as exc:
        print(f'sma_start: error: {exc}', file=sys.stderr)
        return 2
    parser = _parser()
    opts = parser.parse_args(remove_ros_args(argv)[1:])
    if opts.controller not in controllers(opts.system):
        parser.error(f'{opts.system}: controller {opts.controller!r} is not one of '
                     + ', '.join(controllers(opts.system)))
    if not opts.timeout >= 0 or (opts.settle is not None and not opts.settle >= 0):
        parser.error('--timeout and --settle must be >= 0')
    return _start(opts, argv)


if __name__ == '__main__':
    raise SystemExit(main())

# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
sma_composed: the SMA arm's estimator and controllers in one process (a composition).

::

    sma_composed [--nodes NAME,NAME,...] [--ros-args ...]

Default ``--nodes``: ``sma_ekf,sma_sliding_mode,sma_stress_pid`` (the cascade);
``sma_ekf,sma_position_pid`` is the baseline, and ``sma_setpoint`` may join either. Each
node is the same Node object its own executable runs, with its own name, parameters (its
section of the params file), endpoints and lifecycle, on the same topics; they share one
context and one executor, so a message between them never leaves the process's
middleware participant. ``--ros-args`` apply to every node (a namespace, params files,
``use_sim_time``). SIGINT or SIGTERM shut the nodes down in reverse order (the stress
PID commands 0 V once). Exit status 2: an unknown node name, or a node that refuses its
parameters.
"""

from __future__ import annotations

import importlib
import sys
from typing import Callable, Sequence

from rclpy.node import Node

from .runtime import run_nodes
from .. import interfaces

__all__ = ['main', 'COMPOSABLE', 'DEFAULT_NODES', 'factories']

_ENTRY = next(c for c in interfaces.COMPOSITIONS if c.name == 'sma_composed')
#: the executables a composition may hold (the plant keeps its own process and clock)
COMPOSABLE = _ENTRY.composable
DEFAULT_NODES = _ENTRY.default


class UsageError(ValueError):
    """A bad ``--nodes`` list; the message names the offending entry."""


def factories(names: Sequence[str]) -> list[Callable[[], Node]]:
    """
    Return the node classes of ``names`` (executables of the interface table), in order.

    :raises UsageError: an empty list, a repeated name, or one not in :data:`COMPOSABLE`.
    """
    if not names:
        raise UsageError('--nodes is empty')
    out = []
    for name in names:
        if name not in COMPOSABLE:
            raise UsageError(f'--nodes: {name!r} is not one of {", ".join(COMPOSABLE)}')
        if list(names).count(name) > 1:
            raise UsageError(f'--nodes: {name!r} named twice')
        exe = interfaces.executable(name)
        out.append(getattr(importlib.import_module(exe.module), exe.node_class))
    return out


def main(args: Sequence[str] | None = None) -> int:
    """Console entry point; returns the exit status."""
    from rclpy.utilities import remove_ros_args

    argv = list(sys.argv[1:] if args is None else args)
    own = remove_ros_args(['sma_composed', *argv])[1:]
    names = list(DEFAULT_NODES)
    try:
        while own:
            word = own.pop(0)
            if word in ('-h', '--help'):
                print(__doc__.strip())
                return 0
            if word == '--nodes' and own:
                names = [n.strip() for n in own.pop(0).split(',') if n.strip()]
            elif word.startswith('--nodes='):
                names = [n.strip() for n in word[8:].split(',') if n.strip()]
            else:
                raise UsageError(f'unexpected argument {word!r} (usage: sma_composed '
                                 '[--nodes NAME,...] [--ros-args ...])')
        classes = factories(names)
    except UsageError as exc:
        print(f'sma_composed: error: {exc}', file=sys.stderr)
        return 2
    return run_nodes(classes, ['sma_composed', *argv])


if __name__ == '__main__':
    raise SystemExit(main())

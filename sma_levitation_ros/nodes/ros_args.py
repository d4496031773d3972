# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
The ``--params-file`` arguments of a command line, checked before rclpy reads them.

rcl fails on a params file that does not exist with a traceback (exit status 1); every
executable checks the files first and refuses with one line (exit status 2). No rclpy
here, so a tool can check before it imports rclpy.
"""

from __future__ import annotations

import os
from typing import Sequence

__all__ = ['RosArgsError', 'params_files']

#: ROS arguments that take a value (so a value spelled like a flag is not read as one)
_WITH_VALUE = {'-p', '--param', '-r', '--remap', '-e', '--enclave', '--log-level',
               '--log-config-file', '--log-file-name'}


class RosArgsError(ValueError):
    """A ROS argument cannot be used; the message names it (one line)."""


def params_files(argv: Sequence[str]) -> list[str]:
    """
    Return the ``--params-file`` paths of the ``--ros-args`` sections of ``argv``, checked.

    :param argv: the command line without the program name.
    :raises RosArgsError: a ``--params-file`` without a path, or a path that is not a
        readable file.
    """
    files: list[str] = []
    in_ros = False
    args = list(argv)
    i = 0
    while i < len(args):
        arg = args[i]
        if arg == '--ros-args':
            in_ros = True
        elif arg == '--':
            in_ros = False
        elif in_ros and arg in _WITH_VALUE:
            i += 1
        elif in_ros and arg == '--params-file':
            if i + 1 >= len(args):
                raise RosArgsError('--params-file needs a path')
            i += 1
            path = args[i]
            if not os.path.isfile(path):
                raise RosArgsError(f'--params-file {path}: no such file')
            if not os.access(path, os.R_OK):
                raise RosArgsError(f'--params-file {path}: not readable')
            files.append(os.path.abspath(path))
        i += 1
    return files

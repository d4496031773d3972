# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Start node executables as processes and end them cleanly (no ros2 launch on PyPI)."""

from __future__ import annotations

from dataclasses import dataclass, field
import os
from pathlib import Path
import signal
import subprocess
import sys
import time
from typing import Callable, Mapping, Sequence

from ..resources import dds_profile_env

__all__ = ['NodeProcess', 'Placement', 'ros_env', 'stop_all']

_PR_SET_PDEATHSIG = 1


def _die_with_parent() -> None:
    """In the child: get SIGTERM when the runner dies, however it dies (Linux)."""
    try:
        import ctypes
        ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)
    except (OSError, AttributeError):  # pragma: no cover - not Linux
        pass


def ros_env(domain_id: int, extra: dict[str, str] | None = None) -> dict[str, str]:
    """
    Environment for nodes of one run: own domain, discovery on this host only.

    Also the package's Fast DDS profile (:func:`~sma_levitation_ros.resources.dds_profile_env`)
    unless the environment names one.
    """
    env = dict(os.environ)
    env.update(dds_profile_env(env))
    env['ROS_DOMAIN_ID'] = str(domain_id)
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    env.setdefault('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')
    env['PYTHONUNBUFFERED'] = '1'
    if extra:
        env.update(extra)
    return env


@dataclass(frozen=True)
class Placement:
    """
    Where one node process runs: a command prefix and additions to its environment.

    ``Placement(('ip', 'netns', 'exec', 'ns_b'), {'ROS_STATIC_PEERS': '10.0.0.1'})`` runs
    the node in network namespace ``ns_b`` with its own static peers. The prefix must
    exec the command (as ``ip netns exec`` does), so that the process started is the node
    and the runner's signals reach it.
    """

    prefix: tuple[str, ...] = ()
    env: Mapping[str, str] = field(default_factory=dict)


class NodeProcess:
    """One node executable (``python -m sma_levitation_ros.nodes.NAME``) and its log."""

    def __init__(self, name: str, ros_args: Sequence[str], env: dict[str, str],
                 log_dir: Path, prefix: Sequence[str] = (), args: Sequence[str] = ()
                 ) -> None:
        """
        Start the node; its stdout and stderr go to ``log_dir/NAME.log``.

        :param prefix: command words put before the interpreter (see :class:`Placement`).
        :param args: the executable's own arguments, before ``--ros-args``.
        """
        self.name = name
        self.log_path = Path(log_dir) / f'{name}.log'
        self._log = open(self.log_path, 'wb')
        cmd = [*prefix, sys.executable, '-m', f'sma_levitation_ros.nodes.{name}', *args,
               '--ros-args', *ros_args]
        self.proc = subprocess.Popen(cmd, env=env, stdout=self._log, stderr=subprocess.STDOUT,
                                     stdin=subprocess.DEVNULL, start_new_session=True,
                                     preexec_fn=_die_with_parent)

    def alive(self) -> bool:
        """Return True while the process runs."""
        return self.proc.poll() is None

    def stop(self, timeout: float = 5.0) -> int:
        """Send SIGINT, then SIGTERM, then SIGKILL; return the exit status."""
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
            if self.proc.poll() is not None:
                break
            try:
                self.proc.send_signal(sig)
            except ProcessLookupError:
                break
            try:
                self.proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                continue
        code = self.proc.wait()
        self._log.close()
        return code

    def log_tail(self, lines: int = 5) -> str:
        """Return the last lines of the node's log."""
        try:
            text = self.log_path.read_text(errors='replace').strip().splitlines()
        except OSError:
            return ''
        return '\n'.join(text[-lines:])


def stop_all(procs: Sequence[NodeProcess], timeout: float = 5.0,
             poll: Callable[[], None] | None = None) -> dict[str, int]:
    """
    Stop every process: SIGINT to all at once, then escalate per process.

    :param poll: called repeatedly while the processes take their SIGINT (e.g. a
        recorder's ``spin_once``), so that what they send on their way out is taken
        while its writers still exist; without it the wait blocks.
    """
    for p in procs:
        if p.alive():
            try:
                p.proc.send_signal(signal.SIGINT)
            except ProcessLookupError:
                pass
    deadline = time.monotonic() + timeout
    while any(p.alive() for p in procs) and time.monotonic() < deadline:
        if poll is None:
            time.sleep(0.02)
        else:
            poll()
    return {p.name: p.stop(timeout) for p in procs}

# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Running a node process: signals, the executor, the spin loop and ``main``."""

from __future__ import annotations

import signal
import sys
import threading
from typing import Any, Callable, Sequence

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from .lifecycle import ManagedNode
from .parameters import check_qos_overrides, StartupError
from .ros_args import params_files, RosArgsError

__all__ = ['StopSignals', 'make_executor', 'spin', 'close', 'announce', 'run_node',
           'run_nodes']


class StopSignals:
    """
    SIGINT and SIGTERM set a flag that the spin loop reads, instead of rclpy's handlers.

    rclpy's handlers shut the context down before anything else runs, so a node could not
    publish its safe output on the way out; a KeyboardInterrupt could land inside a
    callback. Use as a context manager around ``rclpy.init(...,
    signal_handler_options=SignalHandlerOptions.NO)``: the previous handlers come back on
    exit. Off the main thread (where Python cannot install handlers) it does nothing.
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self) -> None:
        """No signal received yet."""
        self.signal: int | None = None
        self._previous: dict[int, Any] = {}

    @property
    def name(self) -> str | None:
        """Return the name of the received signal (e.g. ``'SIGINT'``), None before one."""
        return None if self.signal is None else signal.Signals(self.signal).name

    def _handler(self, signum: int, _frame: Any) -> None:
        self.signal = signum

    def __enter__(self) -> StopSignals:
        """Install the handlers (main thread only)."""
        if threading.current_thread() is threading.main_thread():
            for sig in self.SIGNALS:
                self._previous[sig] = signal.signal(sig, self._handler)
        return self

    def __exit__(self, *exc: Any) -> None:
        """Put the previous handlers back."""
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)
        self._previous.clear()


def make_executor(context: Any = None) -> Any:
    """Return rclpy's EventsExecutor where available (holds 1 kHz on 2 cores), else single."""
    try:
        from rclpy.experimental import EventsExecutor
        return EventsExecutor(context=context)
    except ImportError:  # pragma: no cover - older rclpy
        from rclpy.executors import SingleThreadedExecutor
        return SingleThreadedExecutor(context=context)


def spin(executor: Any, context: Any = None, stop: StopSignals | None = None) -> None:
    """
    Spin until shutdown (or a signal to ``stop``) with ``spin_once`` in a loop.

    rclpy 7.1.x's ``EventsExecutor.spin()`` dispatches nothing (no timer, subscription
    or service callback runs, one core busy); ``spin_once`` works. A signal is seen
    within one ``spin_once`` timeout (0.1 s).
    """
    ok = rclpy.ok if context is None else context.ok
    while ok() and (stop is None or stop.signal is None):
        try:
            executor.spin_once(timeout_sec=0.1)
        except RuntimeError:
            # a signal inside the executor's wait surfaces as pybind11's "Unable to
            # convert call argument" once the context is shut down: that is a shutdown
            if ok():
                raise
            break


def close(executor: Any, *nodes: Node | None, context: Any = None) -> None:
    """Shut the executor down (if any), destroy the nodes (None skipped), then the context."""
    if executor is not None:
        executor.shutdown()
    for node in nodes:
        if node is not None:
            node.destroy_node()
    rclpy.try_shutdown(context=context)


def announce(node: Node, files: Sequence[str]) -> None:
    """
    Log the node's one start-up INFO line: name, namespace, timing, parameters file.

    The timing (lockstep or real time, and the rate) is the node's ``timing_summary()``.
    """
    summary = getattr(node, 'timing_summary', None)
    timing = summary() if callable(summary) else 'running'
    source = ', '.join(files) if files else 'the defaults (no --params-file)'
    node.get_logger().info(f'started {node.get_name()} in namespace {node.get_namespace()}: '
                           f'{timing}; parameters from {source}')


def run_node(factory: Callable[[], Node], args: Sequence[str] | None = None) -> int:
    """
    Init rclpy, build the node, spin until SIGINT, SIGTERM or shutdown; return exit status.

    A ``--params-file`` that is missing or unreadable is refused before rclpy reads it
    (one line, exit status 2). A lifecycle node then configures and activates itself if
    its ``autostart`` parameter says so (:meth:`.lifecycle.ManagedNode.autostart`); a
    plain node's ``qos_overrides.*`` keys are checked here (a lifecycle node checks them
    when it configures). A StartupError is printed as one line and gives exit status 2.
    Once running the node logs one INFO line (:func:`announce`). On the way out a
    lifecycle node takes the shutdown transition while the context still works, so an
    active controller commands its safe output once (:meth:`.lifecycle.ManagedNode.shut_down`).
    """
    return run_nodes([factory], args)


def run_nodes(factories: Sequence[Callable[[], Node]],
              args: Sequence[str] | None = None) -> int:
    """
    Run several nodes in one process: one context, one executor (a composition).

    Each node is built, started and shut down as :func:`run_node` does for one, in the
    order given (shut down in reverse); they keep their own names, parameters (their
    sections of the params file) and endpoints, on the same topics as separate
    processes would use.
    """
    argv = list(args) if args is not None else sys.argv[1:]
    try:
        files = params_files(argv)
    except RosArgsError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    code = 0
    with StopSignals() as stop:
        rclpy.init(args=list(args) if args is not None else None,
                   signal_handler_options=SignalHandlerOptions.NO)
        nodes: list[Node] = []
        executor = None
        try:
            for factory in factories:
                node = factory()
                nodes.append(node)
                if isinstance(node, ManagedNode):
                    node.autostart()
                else:
                    check_qos_overrides(node)
                announce(node, files)
            executor = make_executor()
            for node in nodes:
                executor.add_node(node)
            spin(executor, stop=stop)
        except StartupError as exc:
            print(f'error: {exc}', file=sys.stderr)
            code = 2
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        finally:
            for node in reversed(nodes):
                if code == 0 and isinstance(node, ManagedNode) and rclpy.ok():
                    try:
                        node.shut_down(stop.name or 'exit')
                    except Exception as exc:  # noqa: BLE001 - still destroy and shut down
                        print(f'error: shutdown transition failed: {exc!r}', file=sys.stderr)
            close(executor, *reversed(nodes))
    return code

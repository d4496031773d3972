# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
ROS plumbing every node repeats: parameters from dataclasses, QoS, diagnostics, main.

Parameters are declared from a :class:`~sma_levitation_ros.params.Params` class (names,
defaults, ranges, units and read_only from the one source), validated together on every
change, and a key in the params file that the node does not know is reported by name
at start-up (the node refuses to start).
"""

from __future__ import annotations

import math
import signal
import sys
import threading
import time
from typing import Any, Callable, Generic, Iterable, Sequence, TypeVar

from builtin_interfaces.msg import Time as TimeMsg
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                SetParametersResult)
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.qos_overriding_options import QoSOverridingOptions

from ..params import flatten, from_flat, ParamError, Params, specs

__all__ = [
    'ParamBinding', 'Diagnostics', 'ThrottledWarnings', 'StartupError', 'qos_reliable',
    'qos_publisher',
    'qos_override', 'qos_control', 'check_qos_overrides', 'PUBLISHER_DEPTH',
    'stamp_to_sec', 'sec_to_stamp', 'now_sec', 'run_node', 'make_executor', 'spin',
    'StopSignals', 'OK', 'WARN', 'ERROR',
]

P = TypeVar('P', bound=Params)

OK = DiagnosticStatus.OK
WARN = DiagnosticStatus.WARN
ERROR = DiagnosticStatus.ERROR

#: reserved parameters every rclpy node has, or that rclpy adds itself
_BUILTIN = ('use_sim_time', 'start_type_description_service')


class StartupError(RuntimeError):
    """A node cannot start (bad parameter file or value); the message says why."""


#: publisher history: a reliable, transient-local writer keeps this many samples for
#: slow or late-matched readers (a recorder under load or still matching), so nothing is
#: lost; control subscriptions stay volatile with depth 1 and act on the newest
PUBLISHER_DEPTH = 100


def qos_reliable(depth: int = 1) -> QoSProfile:
    """Reliable keep-last profile (sma_setpoint's lockstep /clock input)."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE)


def qos_control(lockstep: bool) -> QoSProfile:
    """
    Return the profile of control subscriptions: keep-last 1, the newest sample.

    Lockstep: reliable, no sample may be lost. Real time: best effort. A reliable reader
    holds every later sample back until a lost one is repaired, up to a heartbeat period
    (measured: 2 s without set-points after a 0.2 s stall of the machine); a controller
    is better served by the next sample.
    """
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                      reliability=(ReliabilityPolicy.RELIABLE if lockstep
                                   else ReliabilityPolicy.BEST_EFFORT))


def qos_publisher() -> QoSProfile:
    """
    Reliable, transient-local, keep-last PUBLISHER_DEPTH: what every node publishes with.

    Volatile and best-effort subscribers match it too.
    """
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=PUBLISHER_DEPTH,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


def qos_override() -> QoSOverridingOptions:
    """Let the integrator override history, depth and reliability by parameters."""
    return QoSOverridingOptions.with_default_policies()


def stamp_to_sec(stamp: TimeMsg) -> float:
    """builtin_interfaces/Time -> seconds."""
    return stamp.sec + stamp.nanosec * 1e-9


def now_sec(node: Node) -> float:
    """Return the node clock's time (s): ROS time, or simulated time with use_sim_time."""
    return node.get_clock().now().nanoseconds * 1e-9


def sec_to_stamp(t: float, msg: TimeMsg | None = None) -> TimeMsg:
    """Seconds -> builtin_interfaces/Time (fills ``msg`` if given, no allocation)."""
    msg = TimeMsg() if msg is None else msg
    sec = math.floor(t)
    nsec = int(round((t - sec) * 1e9))
    if nsec >= 1_000_000_000:
        sec += 1
        nsec -= 1_000_000_000
    msg.sec = int(sec)
    msg.nanosec = nsec
    return msg


def _descriptor(spec: Any) -> ParameterDescriptor:
    unit = f' [{spec.unit}]' if spec.unit else ''
    rng = '' if spec.range_text() == 'any' else f'; range {spec.range_text()}'
    d = ParameterDescriptor(description=f'{spec.description}{unit}{rng}',
                            read_only=spec.read_only)
    lo = -sys.float_info.max if spec.lo is None else spec.lo
    hi = sys.float_info.max if spec.hi is None else spec.hi
    if spec.type is float and (spec.lo is not None or spec.hi is not None):
        d.floating_point_range = [FloatingPointRange(from_value=float(lo), to_value=float(hi),
                                                     step=0.0)]
    elif spec.type is int and (spec.lo is not None or spec.hi is not None):
        lo_i = -2**63 if spec.lo is None else int(spec.lo)
        hi_i = 2**63 - 1 if spec.hi is None else int(spec.hi)
        d.integer_range = [IntegerRange(from_value=lo_i, to_value=hi_i, step=1)]
    if spec.choices:
        d.additional_constraints = 'one of ' + ', '.join(spec.choices)
    return d


class ParamBinding(Generic[P]):
    """
    ROS parameters of a node bound to one Params object.

    :param node: the node.
    :param cls: the Params class.
    :param live: flattened names that may change while running (prefix match with a
        trailing dot, e.g. ``'smc.'``); every other change is refused with a reason.
    :param on_change: called with the new validated object after an accepted change.
    :param extra: names of other parameters the node declares itself (not unknown); one
        it declared before the binding (a lifecycle node's ``autostart``) is known too.
    """

    def __init__(self, node: Node, cls: type[P], *, live: Sequence[str] = (),
                 on_change: Callable[[P], None] | None = None,
                 extra: Iterable[str] = ()) -> None:
        """Declare, read and validate; raise StartupError on a bad file or value."""
        self._node = node
        self._cls = cls
        self._live = tuple(live)
        self._on_change = on_change
        self._specs = {s.name: s for s in specs(cls)}
        overrides = dict(getattr(node, '_parameter_overrides', {}))
        known = set(self._specs) | set(extra) | set(_BUILTIN)
        unknown = sorted(k for k in overrides
                         if k not in known and not k.startswith('qos_overrides.')
                         and not node.has_parameter(k))
        if unknown:
            raise StartupError(f'{node.get_name()}: unknown parameter {unknown[0]!r}'
                               + (f' (and {len(unknown) - 1} more: '
                                  + ', '.join(unknown[1:]) + ')' if len(unknown) > 1 else ''))
        values = {}
        for name, spec in self._specs.items():
            default = spec.default
            try:
                p = node.declare_parameter(name, default, _descriptor(spec))
            except Exception as exc:  # noqa: BLE001 - rclpy raises several types here
                raise StartupError(f'{node.get_name()}: parameter {name}: {exc}') from None
            values[name] = p.value
        try:
            self.value: P = from_flat(cls, values)
        except ParamError as exc:
            raise StartupError(f'{node.get_name()}: {exc}') from None
        node.add_on_set_parameters_callback(self._on_set)

    def _is_live(self, name: str) -> bool:
        return any(name == k or (k.endswith('.') and name.startswith(k)) for k in self._live)

    def _on_set(self, params: list[Parameter]) -> SetParametersResult:
        changes = {p.name: p.value for p in params if p.name in self._specs}
        if not changes:
            return SetParametersResult(successful=True)
        for name in changes:
            if not self._is_live(name):
                return SetParametersResult(
                    successful=False, reason=f'{name} is set at start-up only')
        values = flatten(self.value)
        values.update(changes)
        try:
            new = from_flat(self._cls, values)
        except ParamError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        self.value = new
        if self._on_change is not None:
            self._on_change(new)
        return SetParametersResult(successful=True)


class Diagnostics:
    """
    One DiagnosticStatus of a node on /diagnostics, published once per period.

    Callers set ``level`` / ``message`` through :meth:`report` (cheap: no message is
    built until the timer fires) and keep their counters in ``values``. Of a lifecycle
    node (one with a ``lifecycle_state``) the status also carries ``lifecycle_state``,
    ``ignored_inputs`` and the rate of each input (``input_rate_hz.TOPIC``), WARN when
    one is below 90 % of the node's ``expected_input_rate``; while it is not active the
    level is OK and the message says so.
    """

    def __init__(self, node: Node, name: str, period: float = 1.0) -> None:
        """Publish on /diagnostics every ``period`` seconds (node clock)."""
        self._node = node
        self._pub = node.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self.name = f'{node.get_fully_qualified_name()}: {name}'
        self.level = OK
        self.message = 'starting'
        self.values: dict[str, Any] = {}
        self._timer = node.create_timer(period, self.publish)
        #: (wall time, input counts) of the previous status: the input-rate window
        self._rate_last: tuple[float, dict[str, int]] | None = None

    def update_counts(self, published: int, rejected_inputs: int, stale_inputs: int,
                      **more: Any) -> None:
        """
        Set counters and derive the level from what changed since the last call.

        ERROR while inputs are stale, WARN when inputs were rejected in the period or
        nothing was published yet, OK otherwise.
        """
        prev = self.values
        new_rejects = rejected_inputs - int(prev.get('rejected_inputs', 0))
        new_stale = stale_inputs - int(prev.get('stale_inputs', 0))
        prev.update(published=published, rejected_inputs=rejected_inputs,
                    stale_inputs=stale_inputs, **more)
        if new_stale > 0:
            self.report(ERROR, f'{new_stale} stale inputs in the last period: safe output')
        elif new_rejects > 0:
            self.report(WARN, f'{new_rejects} inputs rejected in the last period')
        elif published == 0:
            self.report(WARN, 'waiting for inputs')
        else:
            self.report(OK, 'running')

    def _input_rates(self, counts: dict[str, int]) -> dict[str, float]:
        """Messages per second of each input since the previous status (wall clock)."""
        now = time.monotonic()
        last = self._rate_last
        self._rate_last = (now, dict(counts))
        if last is None or now <= last[0]:
            return {}
        dt = now - last[0]
        return {t: (c - last[1].get(t, 0)) / dt for t, c in counts.items()}

    def report(self, level: int, message: str) -> None:
        """Set the current level and message."""
        self.level = level
        self.message = message

    def publish(self) -> None:
        """Send the status now."""
        node = self._node
        arr = DiagnosticArray()
        arr.header.stamp = node.get_clock().now().to_msg()
        level, message, values = self.level, self.message, self.values
        state = getattr(node, 'lifecycle_state', None)
        if state is not None:
            values = {**values, 'lifecycle_state': state,
                      'ignored_inputs': getattr(node, 'ignored_inputs', 0)}
            rates = self._input_rates(getattr(node, 'input_counts', {}))
            expected = getattr(node, 'expected_input_rate', None)
            for topic, rate in rates.items():
                values[f'input_rate_hz.{topic}'] = rate
            if expected:
                values['expected_input_rate_hz'] = expected
                checked = getattr(node, 'expected_rate_topics', None) or tuple(rates)
                slow = [t for t, r in rates.items() if t in checked and r < 0.9 * expected]
                if slow and state == 'active' and level == OK:
                    level, message = WARN, (f'{slow[0]} at {rates[slow[0]]:.4g} Hz, '
                                            f'expected {expected:g} Hz')
            if state != 'active':
                level, message = OK, f'{state}: no output (lifecycle)'
        st = DiagnosticStatus(level=level, name=self.name, message=message,
                              hardware_id=node.get_name())
        st.values = [KeyValue(key=k, value=_fmt(v)) for k, v in values.items()]
        arr.status = [st]
        self._pub.publish(arr)


class ThrottledWarnings:
    """
    At most one warning line per key and period, with the count of the ones held back.

    rclpy's ``throttle_duration_sec`` inspects the caller's frame on every call, even
    when it suppresses the line (measured: about 3 ms per call), so a flood of bad
    messages would eat a node's loop; this checks the clock first (about 1 us).
    """

    def __init__(self, node: Node, period: float = 1.0) -> None:
        """Warn through ``node``'s logger, once per ``period`` (s) per key."""
        self._logger = node.get_logger()
        self._period = period
        self._last: dict[str, float] = {}
        self._held: dict[str, int] = {}

    def __call__(self, key: str, text: str) -> None:
        """Log ``text`` unless a line of ``key`` went out less than a period ago."""
        now = time.monotonic()
        if now - self._last.get(key, -math.inf) < self._period:
            self._held[key] = self._held.get(key, 0) + 1
            return
        held = self._held.pop(key, 0)
        self._last[key] = now
        self._logger.warning(text + (f' ({held} more like it held back)' if held else ''))


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return f'{v:.6g}'
    return str(v)


def make_executor(context: Any = None) -> Any:
    """Return rclpy's EventsExecutor where available (holds 1 kHz on 2 cores), else single."""
    try:
        from rclpy.experimental import EventsExecutor
        return EventsExecutor(context=context)
    except ImportError:  # pragma: no cover - older rclpy
        from rclpy.executors import SingleThreadedExecutor
        return SingleThreadedExecutor(context=context)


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
        self.signal: int | None = None
        self._previous: dict[int, Any] = {}

    @property
    def name(self) -> str | None:
        """Return the name of the received signal (e.g. ``'SIGINT'``), None before one."""
        return None if self.signal is None else signal.Signals(self.signal).name

    def _handler(self, signum: int, _frame: Any) -> None:
        self.signal = signum

    def __enter__(self) -> 'StopSignals':
        if threading.current_thread() is threading.main_thread():
            for sig in self.SIGNALS:
                self._previous[sig] = signal.signal(sig, self._handler)
        return self

    def __exit__(self, *exc: Any) -> None:
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)
        self._previous.clear()


def spin(executor: Any, context: Any = None, stop: StopSignals | None = None) -> None:
    """
    Spin until shutdown (or a signal to ``stop``) with ``spin_once`` in a loop.

    rclpy 7.1.x's ``EventsExecutor.spin()`` dispatches nothing here (measured: no timer,
    subscription or service callback runs, one core busy); ``spin_once`` works. A signal
    is seen within one ``spin_once`` timeout (0.1 s).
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


def check_qos_overrides(node: Node) -> None:
    """
    Refuse ``qos_overrides.*`` keys of the params file that match no endpoint of the node.

    rclpy declares the override parameters of each publisher and subscription created
    with QoSOverridingOptions and silently ignores any other key; a misspelled topic or
    policy would leave the QoS unchanged without a word.

    :raises StartupError: naming the first unknown key.
    """
    overrides = getattr(node, '_parameter_overrides', {})
    unknown = sorted(k for k in overrides
                     if k.startswith('qos_overrides.') and not node.has_parameter(k))
    if unknown:
        raise StartupError(f'{node.get_name()}: unknown QoS override {unknown[0]!r} (no such '
                           'topic, endpoint kind or policy; the overridable ones are '
                           'declared as parameters: history, depth, reliability)')


def run_node(factory: Callable[[], Node], args: Sequence[str] | None = None) -> int:
    """
    Init rclpy, build the node, spin until SIGINT, SIGTERM or shutdown; return exit status.

    A StartupError is logged as one line and gives exit status 2. The ``qos_overrides.*``
    keys of a plain node are checked here; a lifecycle node checks them when it
    configures (in its constructor with autostart). On the way out a lifecycle node takes
    the shutdown transition while the context still works, so an active controller
    commands its safe output once (:meth:`.lifecycle.ManagedNode.shut_down`).
    """
    from rclpy.signals import SignalHandlerOptions

    from .lifecycle import ManagedNode     # here: lifecycle imports this module
    with StopSignals() as stop:
        rclpy.init(args=list(args) if args is not None else None,
                   signal_handler_options=SignalHandlerOptions.NO)
        node = None
        executor = None
        try:
            node = factory()
            if not isinstance(node, ManagedNode):
                check_qos_overrides(node)
            executor = make_executor()
            executor.add_node(node)
            spin(executor, stop=stop)
        except StartupError as exc:
            print(f'error: {exc}', file=sys.stderr)
            return 2
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        finally:
            if isinstance(node, ManagedNode) and rclpy.ok():
                try:
                    node.shut_down(stop.name or 'exit')
                except Exception as exc:  # noqa: BLE001 - still destroy and shut down
                    print(f'error: shutdown transition failed: {exc!r}', file=sys.stderr)
            if executor is not None:
                executor.shutdown()
            if node is not None:
                node.destroy_node()
            rclpy.try_shutdown()
    return 0

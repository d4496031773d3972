# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
ManagedNode: the lifecycle (managed node) behaviour of the controller and estimator nodes.

A node built on :class:`ManagedNode` names its executable (its entry of the interface
table gives node name, parameter class, live parameters and QoS) and implements
:meth:`~ManagedNode.configure_node`, which builds the core objects and creates the
endpoints through the :class:`~.endpoints.Endpoints` it is handed. Each transition
creates what it owns and its reverse destroys it:

- **configure** declares the parameters (:class:`~.parameters.ParamBinding`, the
  params file read anew), creates the configuration's :class:`~.endpoints.Endpoints`
  and Diagnostics, runs ``configure_node(cfg, endpoints)`` and checks the
  ``qos_overrides.*`` keys. A bad params file or value fails the transition with the
  reason (logged, kept in :attr:`ManagedNode.configure_error`) and leaves the node
  unconfigured with nothing created;
- **activate**: ``activate_node()`` starts fresh (controller state reset), then the
  gated inputs are acted on;
- **deactivate**: the inputs are ignored (counted) and ``deactivate_node()`` commands the
  node's safe output once;
- **cleanup** destroys the endpoints and undeclares the parameters; **shutdown** does
  the same after a deactivate when active, publishing the diagnostics once more (the
  final counts) and waiting up to :data:`SHUTDOWN_ACK_TIMEOUT_S` for reliable readers
  to acknowledge the last messages. :func:`~.runtime.run_node` takes this transition
  when the process ends (SIGINT, SIGTERM), so Ctrl-C leaves an active controller's safe
  output behind.

Output is gated in code, not with rclpy's lifecycle publishers (they log a line on each
publish while inactive, which costs milliseconds per call): the subscriptions made with
``endpoints.gated_subscription`` deliver messages only while active, and timers that
publish data (watchdogs) check :attr:`ManagedNode.active`. Diagnostics keep publishing
while inactive and report the lifecycle state.

The read-only ``autostart`` parameter (default true): :meth:`ManagedNode.autostart`,
which ``run_node`` calls once the node is built, configures and activates it, so
``ros2 run`` behaves as for a plain node; a failed configure then raises
:class:`~.parameters.StartupError` (one line, exit status 2). With ``autostart: false``
the node waits unconfigured for ``ros2 lifecycle set`` or a lifecycle manager.
"""

from __future__ import annotations

import time
from typing import Any, Callable, Generic, TypeVar

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn

from .diagnostics import Diagnostics, InputStats
from .endpoints import Endpoints
from .parameters import check_qos_overrides, ParamBinding, StartupError
from .. import interfaces
from ..params import flatten, Params

__all__ = ['ManagedNode', 'SHUTDOWN_ACK_TIMEOUT_S']

P = TypeVar('P', bound=Params)

#: shutdown waits at most this long (s) for reliable readers to acknowledge the last
#: messages (the safe output, the final diagnostics) before it destroys the publishers
SHUTDOWN_ACK_TIMEOUT_S = 1.0

SUCCESS = TransitionCallbackReturn.SUCCESS
FAILURE = TransitionCallbackReturn.FAILURE
ERROR = TransitionCallbackReturn.ERROR


class ManagedNode(LifecycleNode, Generic[P]):
    """
    Lifecycle node whose configure builds the node and whose cleanup takes it apart.

    Subclasses call ``super().__init__(executable, diagnostics_name)`` first, type
    their own attributes after it, and implement :meth:`configure_node` and, as needed,
    :meth:`activate_node`, :meth:`deactivate_node`, :meth:`on_parameters_changed` and
    :meth:`update_diagnostics`.

    :param executable: the node's name in the interface table.
    :param diagnostics_name: the name of its status on /diagnostics (after the node's).
    :param node_kwargs: passed to rclpy's Node (namespace, overrides, context, ...).
    :raises StartupError: the ``autostart`` parameter cannot be declared.
    """

    def __init__(self, executable: str, diagnostics_name: str, **node_kwargs: Any) -> None:
        """Create the lifecycle node, unconfigured, with its ``autostart`` parameter."""
        exe = interfaces.executable(executable)
        super().__init__(exe.node_name, **node_kwargs)
        #: the node's entry of the interface table
        self.exe: interfaces.Executable = exe
        #: the configuration's parameters; None while unconfigured
        self.params: ParamBinding[P] | None = None
        #: what the configuration created; None while unconfigured
        self.endpoints: Endpoints | None = None
        #: the node's /diagnostics status; None while unconfigured
        self.diag: Diagnostics | None = None
        #: true while the node is active: inputs are acted on, outputs published
        self.active = False
        #: what the gated inputs did (kept across configurations)
        self.input_stats = InputStats()
        #: the reason the last configure failed (None: it did not)
        self.configure_error: str | None = None
        #: the node's monotonic clock (s): input arrivals and ages are judged on it
        self.monotonic: Callable[[], float] = time.monotonic
        self._created = time.monotonic()
        self._inputs_logged = False
        self._diagnostics_name = diagnostics_name
        self._state = 'unconfigured'
        self._quiet_failure = False        # autostart: the StartupError says why
        self._bug: Exception | None = None  # what a configure that failed with ERROR raised
        lp = interfaces.LIFECYCLE_PARAMETER
        try:
            self._autostart: bool = self.declare_parameter(
                lp.name, lp.default,
                ParameterDescriptor(description=lp.description, read_only=True)).value
        except Exception as exc:  # noqa: BLE001 - rclpy raises several types here
            raise StartupError(f'{exe.node_name}: parameter {lp.name}: {exc}') from None

    # ------------------------------------------------------------ subclass hooks
    def configure_node(self, cfg: P, endpoints: Endpoints) -> None:
        """
        Build the core objects from ``cfg`` and create the endpoints through ``endpoints``.

        :raises StartupError: a bad parameter value; the message says why.
        """
        raise NotImplementedError

    def activate_node(self) -> None:
        """Start fresh before the inputs are acted on (reset controller state)."""

    def deactivate_node(self) -> None:
        """Command the safe output once; inputs are already ignored."""

    def on_parameters_changed(self, cfg: P) -> None:
        """Take a validated change of live parameters (the interface table's ``live``)."""

    def update_diagnostics(self) -> None:
        """Refresh ``self.diag`` from the node's counters (before each publication)."""

    # ------------------------------------------------------------ state
    @property
    def lifecycle_state(self) -> str:
        """Return the label of the current lifecycle state, e.g. ``'active'``."""
        return self._state

    def timing_summary(self) -> str:
        """Return how the node keeps time, for its start-up line: lockstep or real time."""
        if self.params is None:
            return f'{self.lifecycle_state} (autostart false: waiting for a lifecycle manager)'
        if flatten(self.params.value)[self.exe.lockstep_parameter]:
            return f'{self.lifecycle_state}, lockstep (inputs paired by stamp, sim time)'
        rate = self.input_stats.expected_rate
        return (f'{self.lifecycle_state}, real time'
                + (f', inputs expected at {rate:g} Hz' if rate else ''))

    def autostart(self) -> None:
        """
        Configure and activate the node if its ``autostart`` parameter is true.

        :raises StartupError: configure or activate failed; says why.
        """
        if not self._autostart:
            return
        self._quiet_failure = True
        try:
            if self.trigger_configure() != SUCCESS:
                if self._bug is not None:        # not a bad file: keep its traceback
                    raise self._bug
                raise StartupError(self.configure_error or f'{self.get_name()}: '
                                   'configure failed')
            if self.trigger_activate() != SUCCESS:
                raise StartupError(f'{self.get_name()}: activate failed')
        finally:
            self._quiet_failure = False

    def shut_down(self, reason: str) -> None:
        """
        Take the shutdown transition on the way out of the process (``run_node``).

        From active it deactivates first: the safe output goes out once while the
        publishers still exist. Logs the reason (e.g. the signal's name).
        """
        state = self.lifecycle_state
        if state in ('unconfigured', 'inactive', 'active'):
            self.get_logger().info(f'{reason}: shutting down from {state}')
            self.trigger_shutdown()

    # ------------------------------------------------------------ transitions
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Declare the parameters, create the endpoints, build the node; or say why not."""
        self._state = 'configuring'
        self.configure_error = None
        self._bug = None
        try:
            exe = self.exe
            self.params = ParamBinding(self, exe.config, is_live=exe.is_live,
                                       on_change=self.on_parameters_changed,
                                       extra=(interfaces.LIFECYCLE_PARAMETER.name,))
            cfg = self.params.value
            self.endpoints = Endpoints(self, exe, lockstep=flatten(cfg)[exe.lockstep_parameter],
                                       gate=self._gate)
            self.diag = self.endpoints.diagnostics(
                self._diagnostics_name, self.update_diagnostics,
                lifecycle_state=lambda: self.lifecycle_state, inputs=self.input_stats)
            self.configure_node(cfg, self.endpoints)
            check_qos_overrides(self)
        except Exception as exc:  # noqa: BLE001 - any failure leaves the node unconfigured
            self._release()
            self.configure_error = (str(exc) if isinstance(exc, StartupError)
                                    else f'{self.get_name()}: {type(exc).__name__}: {exc}')
            if not self._quiet_failure:
                self.get_logger().error(f'configure failed: {self.configure_error}')
            if isinstance(exc, StartupError):
                self._state = 'unconfigured'
                return FAILURE
            self._bug = exc
            return ERROR                       # on_error follows
        return self._after(super().on_configure(state), 'inactive')

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Start fresh, then act on inputs."""
        self._state = 'activating'
        self.activate_node()
        self.active = True
        return self._after(super().on_activate(state), 'active')

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Ignore inputs, command the safe output once."""
        self._state = 'deactivating'
        self.active = False
        self.deactivate_node()
        return self._after(super().on_deactivate(state), 'inactive')

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Destroy what configure created, undeclare its parameters."""
        self._state = 'cleaningup'
        self._release()
        return self._after(super().on_cleanup(state), 'unconfigured')

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Deactivate if active (safe output), report the final counts, release everything."""
        self._state = 'shuttingdown'
        if self.active:
            self.active = False
            self.deactivate_node()
        if self.diag is not None:
            self.update_diagnostics()      # the counts at the end, not a second old
            self.diag.publish()
        unacked = self._release(ack_timeout=SHUTDOWN_ACK_TIMEOUT_S)
        if unacked:
            self.get_logger().warning(
                f'shutdown: {", ".join(unacked)} not acknowledged by every reader within '
                f'{SHUTDOWN_ACK_TIMEOUT_S:g} s: a recorder may lack the last messages (the '
                "writers' heartbeat period: config/fastdds.xml sets 50 ms)")
        super().on_shutdown(state)
        self._state = 'finalized'
        return SUCCESS

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Stop output and release everything: back to unconfigured."""
        self._state = 'errorprocessing'
        self.active = False
        self._release()
        return self._after(super().on_error(state), 'unconfigured')

    # ------------------------------------------------------------ ownership
    def _after(self, result: TransitionCallbackReturn, state: str) -> TransitionCallbackReturn:
        """Record the state a successful transition reaches (rclpy has no public getter)."""
        if result == SUCCESS:
            self._state = state
        return result

    def _release(self, ack_timeout: float = 0.0) -> list[str]:
        """
        Destroy the configuration's endpoints and undeclare its parameters.

        :return: the topics not acknowledged within ``ack_timeout`` (s; see
            :meth:`.endpoints.Endpoints.destroy`).
        """
        endpoints, self.endpoints = self.endpoints, None
        params, self.params = self.params, None
        self.diag = None
        unacked = endpoints.destroy(ack_timeout) if endpoints is not None else []
        if params is not None:
            params.release()
        return unacked

    def _gate(self, topic: str, callback: Callable[[Any], None]) -> Callable[[Any], None]:
        """Wrap ``callback``: count every message, deliver only while active."""
        stats = self.input_stats
        counts = stats.counts
        counts.setdefault(topic, 0)

        def gated(msg: Any) -> None:
            counts[topic] += 1               # the input rate on /diagnostics
            if not self._inputs_logged and counts[topic] == 1:
                self._first_input()
            if self.active:
                callback(msg)
            else:
                stats.ignored += 1
        return gated

    def _first_input(self) -> None:
        """Log one INFO line once every input has delivered its first message."""
        if self.input_stats.missing():
            return
        self._inputs_logged = True
        after = time.monotonic() - self._created
        self.get_logger().info(f'inputs arriving: {", ".join(self.input_stats.counts)} '
                               f'(all of them {after:.3g} s after start)')

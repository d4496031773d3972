# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
ROS parameters of a node from its Params class, validated together, refused by name.

Parameters are declared from a :class:`~sma_levitation_ros.params.Params` class (names,
defaults, ranges, units and read_only from the one source) and validated together on
every change; a key in the params file that the node does not know is reported by name
at start-up (the node refuses to start).
"""

from __future__ import annotations

import sys
from typing import Any, Callable, Generic, Iterable, TypeVar

from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                SetParametersResult)
from rclpy.node import Node
from rclpy.parameter import Parameter

from .rclpy_compat import parameter_overrides, undeclare_parameter
from ..interfaces import BUILTIN_PARAMETERS, QOS_POLICIES
from ..params import flatten, from_flat, ParamError, Params, ParamSpec, specs

__all__ = ['StartupError', 'ParamBinding', 'check_qos_overrides', 'descriptor']

P = TypeVar('P', bound=Params)


class StartupError(RuntimeError):
    """A node cannot start (bad parameter file or value); the message says why."""


def descriptor(spec: ParamSpec) -> ParameterDescriptor:
    """Return the ROS descriptor of a parameter: description with unit and range, limits."""
    unit = f' [{spec.unit}]' if spec.unit else ''
    rng = '' if spec.range_text() == 'any' else f'; range {spec.range_text()}'
    d = ParameterDescriptor(description=f'{spec.description}{unit}{rng}',
                            read_only=spec.read_only)
    if spec.type is float and (spec.lo is not None or spec.hi is not None):
        lo = -sys.float_info.max if spec.lo is None else spec.lo
        hi = sys.float_info.max if spec.hi is None else spec.hi
        d.floating_point_range = [FloatingPointRange(from_value=float(lo), to_value=float(hi),
                                                     step=0.0)]
    elif spec.type is int and (spec.lo is not None or spec.hi is not None):
        lo_i = -2**63 if spec.lo is None else int(spec.lo)
        hi_i = 2**63 - 1 if spec.hi is None else int(spec.hi)
        d.integer_range = [IntegerRange(from_value=lo_i, to_value=hi_i, step=1)]
    if spec.choices:
        d.additional_constraints = 'one of ' + ', '.join(spec.choices)
    return d


def _never(name: str) -> bool:
    return False


class ParamBinding(Generic[P]):
    """
    ROS parameters of a node bound to one Params object (:attr:`value`).

    Creating it declares the parameters; :meth:`release` undeclares them again.

    :param node: the node.
    :param cls: the Params class.
    :param is_live: whether a flattened name may change while running (the interface
        table's ``Executable.is_live``); every other change is refused with a reason.
    :param on_change: called with the new validated object after an accepted change.
    :param extra: names of other parameters the node declares itself (not unknown); one
        it declared before the binding (a lifecycle node's ``autostart``) is known too.
    :raises StartupError: an unknown key, or a bad value (nothing stays declared).
    """

    def __init__(self, node: Node, cls: type[P], *,
                 is_live: Callable[[str], bool] = _never,
                 on_change: Callable[[P], None] | None = None,
                 extra: Iterable[str] = ()) -> None:
        """Declare, read and validate; raise StartupError on a bad file or value."""
        self._node = node
        self._cls = cls
        self._is_live = is_live
        self._on_change = on_change
        self._specs = {s.name: s for s in specs(cls)}
        self.names: list[str] = []
        known = set(self._specs) | set(extra) | set(BUILTIN_PARAMETERS)
        unknown = sorted(k for k in parameter_overrides(node)
                         if k not in known and not k.startswith('qos_overrides.')
                         and not node.has_parameter(k))
        if unknown:
            raise StartupError(f'{node.get_name()}: unknown parameter {unknown[0]!r}'
                               + (f' (and {len(unknown) - 1} more: '
                                  + ', '.join(unknown[1:]) + ')' if len(unknown) > 1 else ''))
        values: dict[str, Any] = {}
        try:
            for name, spec in self._specs.items():
                try:
                    values[name] = node.declare_parameter(name, spec.default,
                                                          descriptor(spec)).value
                except Exception as exc:  # noqa: BLE001 - rclpy raises several types here
                    raise StartupError(f'{node.get_name()}: parameter {name}: {exc}') from None
                self.names.append(name)
            try:
                self.value: P = from_flat(cls, values)
            except ParamError as exc:
                raise StartupError(f'{node.get_name()}: {exc}') from None
        except StartupError:
            self._undeclare()
            raise
        node.add_on_set_parameters_callback(self._on_set)

    def release(self) -> None:
        """Stop accepting changes and undeclare the parameters (idempotent)."""
        if self.names:
            self._node.remove_on_set_parameters_callback(self._on_set)
        self._undeclare()

    def _undeclare(self) -> None:
        while self.names:
            undeclare_parameter(self._node, self.names.pop())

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


def check_qos_overrides(node: Node) -> None:
    """
    Refuse ``qos_overrides.*`` keys of the params file that match no endpoint of the node.

    rclpy declares the override parameters of each publisher and subscription created
    with QoSOverridingOptions and silently ignores any other key; a misspelled topic or
    policy would leave the QoS unchanged without a word.

    :raises StartupError: naming the first unknown key.
    """
    unknown = sorted(k for k in parameter_overrides(node)
                     if k.startswith('qos_overrides.') and not node.has_parameter(k))
    if unknown:
        raise StartupError(f'{node.get_name()}: unknown QoS override {unknown[0]!r} (no such '
                           'topic, endpoint kind or policy; the overridable ones are '
                           'declared as parameters: ' + ', '.join(QOS_POLICIES) + ')')

# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
The places the package reaches past rclpy's public API, and only here.

rclpy 7.1 (Jazzy) has no public API for any of these:

- the parameter overrides a node was given (params files, ``-p``, the constructor's
  ``parameter_overrides``), needed to refuse a key that names no parameter;
- undeclaring a read-only parameter (``undeclare_parameter`` refuses), needed so that a
  lifecycle cleanup leaves no parameter behind and the next configure reads the
  overrides again;
- taking a message a subscription holds without an executor (its C handle's
  ``take_message``), needed by a recorder that stops to write what DDS acknowledged.

Each checks that the private members it uses exist and raises :class:`RclpyCompatError`
otherwise, so an rclpy that changes them fails loudly, here and in
``test/test_rclpy_compat.py``, instead of silently skipping a check.
"""

from __future__ import annotations

from typing import Any, Mapping

from rclpy.exceptions import ParameterImmutableException
from rclpy.node import Node
from rclpy.subscription import Subscription

__all__ = ['RclpyCompatError', 'parameter_overrides', 'undeclare_parameter', 'take']


class RclpyCompatError(RuntimeError):
    """rclpy no longer has a private member the package relies on; names it."""


def _member(node: Node, name: str) -> Any:
    try:
        return object.__getattribute__(node, name)
    except AttributeError:
        raise RclpyCompatError(f'rclpy.node.Node has no {name!r} any more: '
                               'update sma_levitation_ros/nodes/rclpy_compat.py') from None


def parameter_overrides(node: Node) -> Mapping[str, Any]:
    """Return the node's parameter overrides by name (values: rclpy Parameters)."""
    overrides = _member(node, '_parameter_overrides')
    if not isinstance(overrides, Mapping):
        raise RclpyCompatError(f'rclpy.node.Node._parameter_overrides is a '
                               f'{type(overrides).__name__}, not a mapping')
    return overrides


def undeclare_parameter(node: Node, name: str) -> None:
    """
    Undeclare parameter ``name``, read-only or not.

    :raises rclpy.exceptions.ParameterNotDeclaredException: ``name`` is not declared.
    """
    try:
        node.undeclare_parameter(name)
    except ParameterImmutableException:
        del _member(node, '_parameters')[name]
        del _member(node, '_descriptors')[name]


def take(sub: Subscription) -> Any:
    """
    Take one message ``sub`` holds that no callback has seen: raw bytes, or None.

    :raises rclpy.exceptions.InvalidHandle: the subscription or its context is gone.
    """
    handle = sub.handle
    take_message = getattr(handle, 'take_message', None)
    if take_message is None:
        raise RclpyCompatError(f'{type(handle).__name__} has no take_message any more: '
                               'update sma_levitation_ros/nodes/rclpy_compat.py')
    with handle:
        got = take_message(sub.msg_type, sub.raw)
    return None if got is None else got[0]

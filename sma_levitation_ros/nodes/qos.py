# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
QoS profiles of the nodes' endpoints, built from the interface table.

The numbers live in :data:`sma_levitation_ros.interfaces.QOS`, which docs/INTERFACES.md
is generated from; which profile an endpoint uses is the table's entry for that
endpoint (:func:`sma_levitation_ros.interfaces.endpoint_qos`).
"""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.qos_overriding_options import QoSOverridingOptions

from .. import interfaces

__all__ = ['profile', 'overriding_options', 'endpoint_profile']


def profile(key: str) -> QoSProfile:
    """
    Return the rclpy profile of :data:`~sma_levitation_ros.interfaces.QOS` entry ``key``.

    :raises KeyError: no such profile.
    """
    q = interfaces.QOS[key]
    return QoSProfile(history=HistoryPolicy[q.history.upper()], depth=q.depth,
                      reliability=ReliabilityPolicy[q.reliability.upper()],
                      durability=DurabilityPolicy[q.durability.upper()])


def overriding_options(key: str) -> QoSOverridingOptions | None:
    """Return the QoS override options of profile ``key``: None when it is not overridable."""
    if not interfaces.QOS[key].overridable:
        return None
    options = QoSOverridingOptions.with_default_policies()
    declared = tuple(p.name.lower() for p in options.policy_kinds)
    if declared != interfaces.QOS_POLICIES:     # the interface docs name these parameters
        raise RuntimeError(f'rclpy declares QoS override policies {declared}, the interface '
                           f'table documents {interfaces.QOS_POLICIES}')
    return options


def endpoint_profile(exe: interfaces.Executable, topic: str, direction: str, *,
                     lockstep: bool) -> tuple[QoSProfile, QoSOverridingOptions | None]:
    """
    Return the profile and override options the interface table gives one endpoint.

    :raises KeyError: the table lists no such endpoint of ``exe``.
    """
    key = interfaces.endpoint_qos(exe, topic, direction, lockstep=lockstep)
    return profile(key), overriding_options(key)

# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Control core (no rclpy): PID, reference trajectories and response metrics.

:mod:`.metrics` (post-processing, uses numpy) is not imported here; import it directly.
"""

from .pid import Pid, PidParams
from .setpoints import parse_reference, Reference, SpecError

__all__ = ['Pid', 'PidParams', 'Reference', 'SpecError', 'parse_reference']

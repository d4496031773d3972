# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
sma_position_pid: the baseline, angle set-point + measured angle -> wire voltage.

The amplifier edge of sma_stress_pid (:class:`.voltage_command.VoltageCommandNode`):
clamp to [0, max_voltage], 0 V on stale inputs, deactivate commands 0 V once.
"""

from __future__ import annotations

from typing import Any

from sensor_msgs.msg import JointState

from .endpoints import Endpoints
from .messages import InputError, read_joint
from .runtime import run_node
from .voltage_command import VoltageCommandNode
from ..sma.params import PositionPidParams

__all__ = ['SmaPositionPidNode', 'main']


class SmaPositionPidNode(VoltageCommandNode[PositionPidParams]):
    """Position PID baseline."""

    def __init__(self, **node_kwargs: Any) -> None:
        """Create the lifecycle node, unconfigured."""
        super().__init__('sma_position_pid', 'position PID', 'joint_states', **node_kwargs)
        self.joint_name = ''

    def configure_inputs(self, cfg: PositionPidParams, endpoints: Endpoints) -> None:
        """Subscribe to the measured angle and the angle set-point."""
        self.joint_name = cfg.loop.joint_name
        endpoints.gated_subscription(JointState, 'joint_states', self._on_measurement)
        endpoints.gated_subscription(JointState, 'angle_setpoint', self._on_setpoint)

    def _on_measurement(self, msg: JointState) -> None:
        try:
            t, theta, _, _ = read_joint(msg, self.joint_name)
        except InputError as exc:
            return self.reject(f'joint_states: {exc}')
        self.store(True, t, theta, 'joint_states')

    def _on_setpoint(self, msg: JointState) -> None:
        try:
            t, theta_d, _, _ = read_joint(msg, self.joint_name)
        except InputError as exc:
            return self.reject(f'angle_setpoint: {exc}')
        self.store(False, t, theta_d, 'angle_setpoint')

    def run_pair(self) -> None:
        """Measured angle (primary) against the angle set-point."""
        pair = self.inputs
        self.command(pair.secondary, pair.primary)


def main(args: list[str] | None = None) -> int:
    """Console entry point."""
    return run_node(SmaPositionPidNode, args)


if __name__ == '__main__':
    raise SystemExit(main())

# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
sma_position_pid: the baseline, angle set-point + measured angle -> wire voltage.

Same amplifier edge as sma_stress_pid: clamp to [0, max_voltage], 0 V on stale inputs,
and the same lifecycle: deactivate commands 0 V once, then nothing until activated again.
"""

from __future__ import annotations

from typing import Any

from sensor_msgs.msg import JointState

from .common import now_sec, qos_control, qos_override, run_node
from .messages import InputError, read_joint
from .sma_stress_pid import VoltageCommandNode
from ..sma.params import PositionPidParams

__all__ = ['SmaPositionPidNode', 'main']


class SmaPositionPidNode(VoltageCommandNode):
    """Position PID baseline."""

    SAMPLE_INPUT = 'joint_states'

    def __init__(self, **node_kwargs: Any) -> None:
        """Create the lifecycle node (configured and active with autostart)."""
        super().__init__('sma_position_pid', PositionPidParams, 'position PID', **node_kwargs)

    def configure_node(self) -> None:
        """Create the PID node's output with its measurement and set-point inputs."""
        super().configure_node()
        qos = qos_control(self.loop.lockstep)
        opts = qos_override()
        self.create_subscription(JointState, 'joint_states', self._on_measurement, qos,
                                 qos_overriding_options=opts)
        self.create_subscription(JointState, 'angle_setpoint', self._on_setpoint, qos,
                                 qos_overriding_options=opts)

    def _on_measurement(self, msg: JointState) -> None:
        try:
            t, theta, _, _ = read_joint(msg, self.loop.joint_name)
            ready = self.inputs.set_primary(t, theta, now_sec(self))
        except InputError as exc:
            return self._reject(f'joint_states: {exc}')
        if ready:
            self._run()

    def _on_setpoint(self, msg: JointState) -> None:
        try:
            t, theta_d, _, _ = read_joint(msg, self.loop.joint_name)
            ready = self.inputs.set_secondary(t, theta_d, now_sec(self))
        except InputError as exc:
            return self._reject(f'angle_setpoint: {exc}')
        if ready:
            self._run()

    def _run(self) -> None:
        pair = self.inputs
        if not pair.lockstep and pair.t_primary - pair.t_secondary > self.loop.input_timeout:
            return          # the watchdog commands 0 V
        self.command(pair.t_primary, pair.secondary, pair.primary)


def main(args: list[str] | None = None) -> int:
    """Console entry point."""
    return run_node(SmaPositionPidNode, args)


if __name__ == '__main__':
    raise SystemExit(main())

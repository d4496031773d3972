# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
sma_stress_pid: stress set-point + stress estimate -> wire voltage (the amplifier edge).

Clamp, stale-input watchdog, input checks, live gains and lifecycle (``autostart``,
deactivate commands 0 V once) are those of :class:`.voltage_command.VoltageCommandNode`.
"""

from __future__ import annotations

from typing import Any

from sensor_msgs.msg import FluidPressure

from .endpoints import Endpoints
from .messages import InputError, read_scalar
from .runtime import run_node
from .voltage_command import VoltageCommandNode
from ..sma.params import StressPidParams

__all__ = ['SmaStressPidNode', 'main']


class SmaStressPidNode(VoltageCommandNode[StressPidParams]):
    """Inner loop: stress PID."""

    def __init__(self, **node_kwargs: Any) -> None:
        """Create the lifecycle node, unconfigured."""
        super().__init__('sma_stress_pid', 'stress PID', 'stress_estimate', **node_kwargs)

    def configure_inputs(self, cfg: StressPidParams, endpoints: Endpoints) -> None:
        """Subscribe to the stress set-point and the stress estimate."""
        endpoints.gated_subscription(FluidPressure, 'stress_setpoint', self._on_setpoint)
        endpoints.gated_subscription(FluidPressure, 'stress_estimate', self._on_estimate)

    def _on_setpoint(self, msg: FluidPressure) -> None:
        try:
            t, sigma_d = read_scalar(msg)
        except InputError as exc:
            return self.reject(f'stress set-point: {exc}')
        self.store(True, t, sigma_d, 'stress set-point')

    def _on_estimate(self, msg: FluidPressure) -> None:
        try:
            t, sigma = read_scalar(msg)
        except InputError as exc:
            return self.reject(f'stress estimate: {exc}')
        self.store(False, t, sigma, 'stress estimate')

    def run_pair(self) -> None:
        """Stress set-point (primary) against the stress estimate."""
        pair = self.inputs
        self.command(pair.primary, pair.secondary)


def main(args: list[str] | None = None) -> int:
    """Console entry point."""
    return run_node(SmaStressPidNode, args)


if __name__ == '__main__':
    raise SystemExit(main())

# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
sma_stress_pid: stress set-point + stress estimate -> wire voltage (the amplifier edge).

With ``use_heating_limit`` (default) each stress set-point is joined with the
``voltage_limit`` sma_sliding_mode publishes beside it (the heating governor's limit,
:mod:`..sma.governor`), and the PID's output is capped by it; a set-point without its
limit is not acted on (in real time that makes the input stale).

Clamp, stale-input watchdog, input checks, live gains and lifecycle (``autostart``,
deactivate commands 0 V once) are those of :class:`.voltage_command.VoltageCommandNode`.
"""

from __future__ import annotations

from typing import Any

from sensor_msgs.msg import FluidPressure, JointState

from .endpoints import Endpoints
from .messages import InputError, read_named, read_scalar, VOLTAGE_LIMIT_NAMES
from .runtime import run_node
from .sync import Attached
from .voltage_command import VoltageCommandNode
from ..sma.params import StressPidParams

__all__ = ['SmaStressPidNode', 'main']


class SmaStressPidNode(VoltageCommandNode[StressPidParams]):
    """Inner loop: stress PID."""

    def __init__(self, **node_kwargs: Any) -> None:
        """Create the lifecycle node, unconfigured."""
        super().__init__('sma_stress_pid', 'stress PID', 'stress_estimate', **node_kwargs)
        self._setpoint = Attached(True)

    def configure_inputs(self, cfg: StressPidParams, endpoints: Endpoints) -> None:
        """Subscribe to the stress set-point (and its voltage limit), the stress estimate."""
        self._setpoint = Attached(cfg.use_heating_limit)
        endpoints.gated_subscription(FluidPressure, 'stress_setpoint', self._on_setpoint)
        endpoints.gated_subscription(FluidPressure, 'stress_estimate', self._on_estimate)
        if cfg.use_heating_limit:
            endpoints.gated_subscription(JointState, 'voltage_limit', self._on_limit)

    def _on_setpoint(self, msg: FluidPressure) -> None:
        try:
            t, sigma_d = read_scalar(msg)
        except InputError as exc:
            return self.reject(f'stress set-point: {exc}')
        self._primary(self._setpoint.value(t, sigma_d))

    def _on_limit(self, msg: JointState) -> None:
        try:
            t, (limit,) = read_named(msg, VOLTAGE_LIMIT_NAMES, 'effort')
        except InputError as exc:
            return self.reject(f'voltage limit: {exc}')
        self._primary(self._setpoint.attachment(t, limit))

    def _primary(self, joined: tuple[float, float, float | None] | None) -> None:
        if joined is not None:
            t, sigma_d, limit = joined
            self.store(True, t, (sigma_d, limit), 'stress set-point')

    def _on_estimate(self, msg: FluidPressure) -> None:
        try:
            t, sigma = read_scalar(msg)
        except InputError as exc:
            return self.reject(f'stress estimate: {exc}')
        self.store(False, t, sigma, 'stress estimate')

    def run_pair(self) -> None:
        """Stress set-point (primary) against the stress estimate."""
        sigma_d, limit = self.inputs.primary
        self.command(sigma_d, self.inputs.secondary, out_max=limit)


def main(args: list[str] | None = None) -> int:
    """Console entry point."""
    return run_node(SmaStressPidNode, args)


if __name__ == '__main__':
    raise SystemExit(main())

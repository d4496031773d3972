# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
sma_stress_pid: stress set-point + stress estimate -> wire voltage (the amplifier edge).

With ``use_heating_limit`` (default) each stress estimate is paired with sma_ekf's
``heating_limit`` of the same stamp, and the PID's output is capped by it: the approach
limit always, the hold limit too while the set-point is less than ``hold_stress`` above
the estimate (:func:`..sma.governor.voltage_limit`, as in the core engine). A stress
estimate without its limit is not acted on; in real time that makes the input stale.

Clamp, stale-input watchdog, input checks, live gains and lifecycle (``autostart``,
deactivate commands 0 V once) are those of :class:`.voltage_command.VoltageCommandNode`.
"""

from __future__ import annotations

from typing import Any

from sensor_msgs.msg import FluidPressure, JointState

from .endpoints import Endpoints
from .messages import InputError, read_named, read_scalar
from .runtime import run_node
from .stamps import now_sec
from .sma_ekf import HEATING_LIMIT_NAMES
from .voltage_command import VoltageCommandNode
from ..sma.governor import HeatingLimits, voltage_limit
from ..sma.params import StressPidParams

__all__ = ['SmaStressPidNode', 'main']


class SmaStressPidNode(VoltageCommandNode[StressPidParams]):
    """Inner loop: stress PID."""

    def __init__(self, **node_kwargs: Any) -> None:
        """Create the lifecycle node, unconfigured."""
        super().__init__('sma_stress_pid', 'stress PID', 'stress_estimate', **node_kwargs)
        self.use_limit = True
        self.hold_stress = 0.0
        self._estimate: tuple[float, float] | None = None
        self._limits: tuple[float, HeatingLimits] | None = None

    def configure_inputs(self, cfg: StressPidParams, endpoints: Endpoints) -> None:
        """Subscribe to the stress set-point, the stress estimate and the heating limit."""
        self.use_limit = cfg.use_heating_limit
        self.hold_stress = cfg.hold_stress
        self._estimate = self._limits = None
        endpoints.gated_subscription(FluidPressure, 'stress_setpoint', self._on_setpoint)
        endpoints.gated_subscription(FluidPressure, 'stress_estimate', self._on_estimate)
        if self.use_limit:
            endpoints.gated_subscription(JointState, 'heating_limit', self._on_limit)

    def on_parameters_changed(self, cfg: StressPidParams) -> None:
        """Retune the PID and the hold threshold."""
        super().on_parameters_changed(cfg)
        self.hold_stress = cfg.hold_stress

    def _on_setpoint(self, msg: FluidPressure) -> None:
        try:
            t, sigma_d = read_scalar(msg)
            ready = self.inputs.set_primary(t, sigma_d, now_sec(self))
        except InputError as exc:
            return self.reject(f'stress set-point: {exc}')
        if ready:
            self._run()

    def _on_estimate(self, msg: FluidPressure) -> None:
        try:
            self._estimate = read_scalar(msg)
        except InputError as exc:
            return self.reject(f'stress estimate: {exc}')
        self._pair()

    def _on_limit(self, msg: JointState) -> None:
        try:
            t, (approach, hold) = read_named(msg, HEATING_LIMIT_NAMES, 'effort')
        except InputError as exc:
            return self.reject(f'heating limit: {exc}')
        self._limits = (t, HeatingLimits(approach, hold))
        self._pair()

    def _pair(self) -> None:
        """Hand the estimate (with its limit of the same stamp) to the input pair."""
        if self._estimate is None:
            return
        t, sigma = self._estimate
        limits = None
        if self.use_limit:
            if self._limits is None or self._limits[0] != t:
                return
            limits = self._limits[1]
        self._estimate = None
        try:
            ready = self.inputs.set_secondary(t, (sigma, limits), now_sec(self))
        except InputError as exc:
            return self.reject(f'stress estimate: {exc}')
        if ready:
            self._run()

    def _run(self) -> None:
        pair = self.inputs
        sigma, limits = pair.secondary
        sigma_d = pair.primary
        limit = (None if limits is None
                 else voltage_limit(limits, sigma_d - sigma < self.hold_stress))
        self.command(pair.t_primary, sigma_d, sigma, out_max=limit)


def main(args: list[str] | None = None) -> int:
    """Console entry point."""
    return run_node(SmaStressPidNode, args)


if __name__ == '__main__':
    raise SystemExit(main())

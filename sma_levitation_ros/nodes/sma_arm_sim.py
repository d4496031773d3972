# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
sma_arm_sim: the simulated SMA arm, in real time or in lockstep.

Publishes the measured angle with the voltage its amplifier applied over the sample
interval (joint_states position and effort) and the ground truth; takes the wire
voltage (clamped to the read-only amplifier range, whoever publishes it; a non-finite
command is refused and the last one holds; both are counted and logged). Time keeping
(lockstep with resends, or real time; 0 V once the command is older than
command_timeout) is :class:`~.simulator.SimulatorNode`'s.
"""

from __future__ import annotations

import math
from typing import Any

from sensor_msgs.msg import FluidPressure, JointState, Temperature
from std_msgs.msg import Float64

from .diagnostics import ERROR, WARN
from .messages import JointWriter, ScalarWriter
from .runtime import run_node
from .simulator import SimulatorNode
from ..sma.params import SmaSimConfig
from ..sma.plant import SmaArmPlant

__all__ = ['SmaArmSim', 'main']


class SmaArmSim(SimulatorNode):
    """Simulated arm, wire and angle sensor."""

    def __init__(self, **node_kwargs: Any) -> None:
        """Declare parameters, build the plant, create topics."""
        super().__init__('sma_arm_sim', **node_kwargs)
        cfg: SmaSimConfig = self.params.value
        self.plant = SmaArmPlant(cfg.model, cfg.sensor)
        ep = self.endpoints
        self.pub_joint = ep.publisher(JointState, 'joint_states')
        self.pub_true = ep.publisher(JointState, 'true_state')
        self.pub_stress = ep.publisher(FluidPressure, 'true_stress')
        self.pub_temp = ep.publisher(Temperature, 'true_temperature')
        self.pub_xi = ep.publisher(Float64, 'true_martensite_fraction')
        ep.subscription(Float64, 'wire_voltage', self._on_command)
        self._w_meas = JointWriter(cfg.joint_name, velocity=False, effort=True)
        self._applied_sum = 0.0     # applied voltages of the steps since the last sample
        self._applied_steps = 0
        self._w_true = JointWriter(cfg.joint_name)
        self._w_stress = ScalarWriter(FluidPressure)
        self._w_temp = ScalarWriter(Temperature)
        self._xi_msg = Float64()
        self.command = 0.0
        self.clamped = 0
        self.keep_time(1.0 / cfg.sample_rate)

    def _on_command(self, msg: Float64) -> None:
        v = msg.data
        if not math.isfinite(v):
            self.rejected += 1
            self.diag.values['rejected_commands'] = self.rejected
            self.diag.report(WARN, 'non-finite wire_voltage refused')
            self.warn('wire_voltage', 'wire_voltage refused: non-finite; the last command holds')
            return
        clamped = self.plant.clamp_voltage(v)
        if clamped != v:
            self.clamped += 1
            self.warn('wire_voltage', f'wire_voltage {v:.6g} V clamped to {clamped:g} V')
        self.command = clamped
        self.command_received()

    # ------------------------------------------------------------ plant hooks
    def step_plant(self) -> bool:
        """One sample with the held voltage (the arm never ends a run)."""
        self.plant.step(self.command, self.dt)
        self._applied_sum += self.plant.voltage
        self._applied_steps += 1
        return False

    def hold_safe_command(self) -> None:
        """0 V."""
        self.command = 0.0
        self.get_logger().error('wire_voltage stale: 0 V')

    def resend_sample(self) -> None:
        """Publish the current sample's measurement again, unchanged."""
        self.pub_joint.publish(self._w_meas.msg)

    def publish_sample(self, t: float) -> None:
        """Measured angle, then the ground truth of the current sample."""
        th, om, sg, tp = self.plant.x
        # effort: the voltage the amplifier applied since the last sample (the mean over
        # a real-time catch-up), as a rig's DAQ samples its amplifier's output monitor
        n = self._applied_steps
        applied = self._applied_sum / n if n > 1 else self.plant.voltage
        self._applied_sum, self._applied_steps = 0.0, 0
        self.pub_joint.publish(self._w_meas.fill(t, self.plant.measure(), effort=applied))
        self.pub_true.publish(self._w_true.fill(t, th, om))
        self.pub_stress.publish(self._w_stress.fill(t, sg))
        self.pub_temp.publish(self._w_temp.fill(t, tp))
        self._xi_msg.data = self.plant.xi
        self.pub_xi.publish(self._xi_msg)
        if self.plant.cut_off:
            self.update_diag()

    def update_diag(self) -> None:
        """Time keeping, voltage and the temperature cut-off."""
        super().update_diag()
        v = self.diag.values
        v['voltage_V'] = self.command
        v['clamped_commands'] = self.clamped
        v['temperature_cutoffs'] = self.plant.cutoffs
        if self.plant.cut_off:
            self.diag.report(ERROR, 'wire temperature above max_temperature: 0 V')


def main(args: list[str] | None = None) -> int:
    """Console entry point."""
    return run_node(SmaArmSim, args)


if __name__ == '__main__':
    raise SystemExit(main())

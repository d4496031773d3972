# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""sma_arm_sim: the simulated SMA arm, in real time or in lockstep.

Publishes the measured angle (joint_states) and the ground truth; takes the wire
voltage. Real time: a wall-clock timer steps the plant at its sample rate with the
last command (0 V once it is older than command_timeout). Lockstep: publishes /clock
and advances one sample when the command for the last sample has arrived (or, after
lockstep_timeout of wall time, counts a missed deadline and holds the last command).
"""

from __future__ import annotations

from typing import Any

import math
import time

from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import FluidPressure, JointState, Temperature
from std_msgs.msg import Float64
from std_srvs.srv import Trigger

from ..sma.params import SmaSimConfig
from ..sma.plant import SmaArmPlant
from .common import (ERROR, OK, WARN, Diagnostics, ParamBinding, qos_override, qos_publisher,
                     qos_reliable,
                     run_node, sec_to_stamp)
from .messages import JointWriter, ScalarWriter

__all__ = ['SmaArmSim', 'main']


class SmaArmSim(Node):
    """Simulated arm, wire and angle sensor."""

    def __init__(self, **node_kwargs: Any) -> None:
        """Declare parameters, build the plant, create topics and the clock."""
        super().__init__('sma_arm_sim', **node_kwargs)
        self.params = ParamBinding(self, SmaSimConfig, live=('sensor.angle_noise_std',))
        cfg = self.params.value
        self.plant = SmaArmPlant(cfg.model, cfg.sensor)
        self.dt = 1.0 / cfg.sample_rate
        self.node_cfg = cfg.node
        qos = qos_reliable()
        pub_qos = qos_publisher()
        opts = qos_override()
        self.pub_joint = self.create_publisher(JointState, 'joint_states', pub_qos,
                                               qos_overriding_options=opts)
        self.pub_true = self.create_publisher(JointState, 'true_state', pub_qos,
                                              qos_overriding_options=opts)
        self.pub_stress = self.create_publisher(FluidPressure, 'true_stress', pub_qos,
                                                qos_overriding_options=opts)
        self.pub_temp = self.create_publisher(Temperature, 'true_temperature', pub_qos,
                                              qos_overriding_options=opts)
        self.pub_xi = self.create_publisher(Float64, 'true_martensite_fraction', pub_qos,
                                            qos_overriding_options=opts)
        self.pub_clock = (self.create_publisher(Clock, '/clock', pub_qos,
                                                qos_overriding_options=opts)
                          if cfg.node.lockstep else None)
        self.create_subscription(Float64, 'wire_voltage', self._on_command, qos,
                                 qos_overriding_options=opts)
        self.create_service(Trigger, '~/start', self._on_start)
        self._w_meas = JointWriter(cfg.joint_name, velocity=False)
        self._w_true = JointWriter(cfg.joint_name)
        self._w_stress = ScalarWriter(FluidPressure)
        self._w_temp = ScalarWriter(Temperature)
        self._xi_msg = Float64()
        self._clock_msg = Clock()
        self.k = 0
        self.command = 0.0
        self.command_wall = -math.inf
        self.commands = 0
        self.rejected = 0
        self.missed = 0
        self.resent = 0
        self._resends = 0
        self.on_time = 0
        self.samples = 0
        self._commands_since_tick = 0
        self.running = False
        self.finished = False
        self._waiting_since = 0.0
        self._t0_wall = 0.0
        self.diag = Diagnostics(self, 'simulator')
        self._timer = None
        if cfg.node.lockstep:
            self._timer = self.create_timer(min(0.05, cfg.node.lockstep_timeout / 4),
                                            self._lockstep_watchdog)
        if cfg.node.autostart:
            self.start()

    # ----------------------------------------------------------------- control
    def start(self) -> bool:
        """Begin stepping (idempotent)."""
        if self.running:
            return False
        self.running = True
        self._t0_wall = time.monotonic()
        if self.node_cfg.lockstep:
            self._publish_sample()
        else:
            self._timer = self.create_timer(self.dt, self._realtime_tick)
            self._publish_sample()
        self.diag.report(OK, 'running')
        return True

    def _on_start(self, request: Trigger.Request, response: Trigger.Response
                  ) -> Trigger.Response:
        response.success = self.start()
        response.message = 'started' if response.success else 'already running'
        return response

    @property
    def sim_time(self) -> float:
        """Simulated time of the current sample (s)."""
        return self.k * self.dt

    def _on_command(self, msg: Float64) -> None:
        v = msg.data
        if not math.isfinite(v):
            self.rejected += 1
            self.diag.values['rejected_commands'] = self.rejected
            return
        clamped = self.plant.clamp_voltage(v)
        if clamped != v:
            self.diag.values['clamped_commands'] = self.diag.values.get(
                'clamped_commands', 0) + 1
        self.command = clamped
        self.command_wall = time.monotonic()
        self.commands += 1
        self._commands_since_tick += 1
        if self.node_cfg.lockstep and self.running and not self.finished:
            self.on_time += 1
            self._advance()

    # ------------------------------------------------------------------- steps
    def _advance(self) -> None:
        self._resends = 0
        self.plant.step(self.command, self.dt)
        self.k += 1
        stop = self.node_cfg.stop_time
        if stop > 0.0 and self.sim_time >= stop - 0.5 * self.dt:
            self.finished = True
            self._publish_sample()
            self.diag.report(OK, f'finished at {self.sim_time:.3f} s')
            self._update_diag()
            return
        self._publish_sample()

    def _lockstep_watchdog(self) -> None:
        if not self.running or self.finished:
            return
        if time.monotonic() - self._waiting_since > self.node_cfg.lockstep_timeout:
            self.missed += 1
            self.diag.report(WARN, f'missed deadline at t={self.sim_time:.3f} s')
            if self._resends < self.node_cfg.lockstep_resends:
                self._resends += 1
                self.resent += 1
                self._resend_sample()
            else:
                self._advance()
        self._update_diag()

    def _realtime_tick(self) -> None:
        if self.finished:
            return
        if self._commands_since_tick:
            self.on_time += 1
        self._commands_since_tick = 0
        now = time.monotonic()
        if now - self.command_wall > self.node_cfg.command_timeout:
            if self.command != 0.0:
                self.diag.report(ERROR, 'command stale: 0 V')
            self.command = 0.0
        else:
            self.diag.report(OK, 'running')
        # integrate the wall time that passed (late ticks catch up, at most 10 samples)
        behind = int((now - self._t0_wall) / self.dt) - self.k
        for _ in range(max(1, min(behind, 10))):
            self.plant.step(self.command, self.dt)
            self.k += 1
        stop = self.node_cfg.stop_time
        if stop > 0.0 and self.sim_time >= stop - 0.5 * self.dt:
            self.finished = True
        self._publish_sample()
        if self.samples % 100 == 0 or self.plant.cut_off:
            self._update_diag()

    def _resend_sample(self) -> None:
        """Publish the current sample's clock and measurement again, unchanged."""
        if self.pub_clock is not None:
            self.pub_clock.publish(self._clock_msg)
        self.pub_joint.publish(self._w_meas.msg)
        self._waiting_since = time.monotonic()

    def _publish_sample(self) -> None:
        t = self.sim_time if self.node_cfg.lockstep else (
            self.get_clock().now().nanoseconds * 1e-9)
        if self.pub_clock is not None:
            sec_to_stamp(t, self._clock_msg.clock)
            self.pub_clock.publish(self._clock_msg)
        th, om, sg, tp = self.plant.x
        self.samples += 1
        self.pub_joint.publish(self._w_meas.fill(t, self.plant.measure()))
        self.pub_true.publish(self._w_true.fill(t, th, om))
        self.pub_stress.publish(self._w_stress.fill(t, sg))
        self.pub_temp.publish(self._w_temp.fill(t, tp))
        self._xi_msg.data = self.plant.model.xi(sg, tp, self.plant.mem)[0]
        self.pub_xi.publish(self._xi_msg)
        self._waiting_since = time.monotonic()

    def _update_diag(self) -> None:
        v = self.diag.values
        v['sim_time_s'] = self.sim_time
        v['samples'] = self.samples
        v['commands'] = self.commands
        v['samples_with_command'] = self.on_time
        v['missed_deadlines'] = self.missed
        v['resent_samples'] = self.resent
        v['rejected_commands'] = self.rejected
        v['voltage_V'] = self.command
        v['temperature_cutoffs'] = self.plant.cutoffs
        if self.plant.cut_off:
            self.diag.report(ERROR, 'wire temperature above max_temperature: 0 V')


def main(args: list[str] | None = None) -> int:
    """Console entry point."""
    return run_node(SmaArmSim, args)


if __name__ == '__main__':
    raise SystemExit(main())

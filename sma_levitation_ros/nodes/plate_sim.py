# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""plate_sim: the simulated levitated plate, in real time or in lockstep.

Publishes the measured gaps and dynamic coil currents (``gap_sensors``) and the ground
truth modal coordinates (``modal_state``); takes the five dynamic coil voltages
(``coil_voltage``, clamped to the amplifier limit here as on the rig). Real time: a
wall-clock timer steps the plant at its sample rate with the last command (zero dynamic
voltage, i.e. the bias currents only, once it is older than command_timeout). Lockstep:
publishes /clock and advances one sample per command (after lockstep_timeout of wall
time it resends the same sample up to lockstep_resends times, then advances with the
last command). A touchdown is an event: the plant stops advancing and an ERROR
diagnostic says where and when; nothing is ever NaN.

Per sample the order is the core engine's (:func:`..levitation.closed_loop.simulate`):
publish the sample's measurement, wait for the command, step with it.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

from ..levitation.model import N_UNITS, ModelError, PlateModel, PlateSim
from ..levitation.params import PlateSimConfig
from .common import (ERROR, OK, WARN, Diagnostics, ParamBinding, StartupError, qos_override,
                     qos_publisher, qos_reliable, run_node, sec_to_stamp)
from .messages import InputError

__all__ = ['GAP_NAMES', 'MODE_NAMES', 'COIL_LABEL', 'PlateSimNode', 'read_coil_voltage',
           'coil_voltage_msg', 'main']

GAP_NAMES = tuple(f'gap_{n}' for n in range(1, N_UNITS + 1))
MODE_NAMES = tuple(f'mode_{n}' for n in range(1, N_UNITS + 1))
#: label of the one dimension of a coil_voltage layout
COIL_LABEL = 'coil'


def coil_voltage_msg(values: Any = None) -> Float64MultiArray:
    """Build a coil_voltage message with its labelled layout (dim 'coil', size 5)."""
    from std_msgs.msg import MultiArrayDimension
    msg = Float64MultiArray()
    msg.layout.dim = [MultiArrayDimension(label=COIL_LABEL, size=N_UNITS, stride=N_UNITS)]
    msg.data = [0.0] * N_UNITS if values is None else [float(v) for v in values]
    return msg


def read_coil_voltage(msg: Float64MultiArray) -> np.ndarray:
    """Return the five dynamic voltages (V) of a coil_voltage message.

    Raises:
        InputError: wrong length, a layout that is not one 'coil' dimension of size 5,
            or a non-finite value.
    """
    data = np.asarray(msg.data, dtype=float)
    if data.shape != (N_UNITS,):
        raise InputError(f'{data.size} voltages, expected {N_UNITS}')
    dims = msg.layout.dim
    if dims and (len(dims) != 1 or dims[0].label != COIL_LABEL or dims[0].size != N_UNITS):
        raise InputError('layout is not one dimension '
                         f'{COIL_LABEL!r} of size {N_UNITS}')
    if not np.all(np.isfinite(data)):
        raise InputError('non-finite voltage')
    return data


class _JointArray:
    """One reusable JointState with fixed names (allocation-light writes)."""

    def __init__(self, names: tuple[str, ...], *, velocity: bool, effort: bool) -> None:
        self.msg = JointState()
        self.msg.name = list(names)
        n = len(names)
        self.msg.position = [0.0] * n
        self.msg.velocity = [0.0] * n if velocity else []
        self.msg.effort = [0.0] * n if effort else []

    def fill(self, t: float, position: np.ndarray, velocity: np.ndarray | None = None,
             effort: np.ndarray | None = None) -> JointState:
        m = self.msg
        sec_to_stamp(t, m.header.stamp)
        m.position = position.tolist()
        if velocity is not None:
            m.velocity = velocity.tolist()
        if effort is not None:
            m.effort = effort.tolist()
        return m


class PlateSimNode(Node):
    """Simulated plate, magnets, coils, amplifiers and sensors."""

    def __init__(self, **node_kwargs: Any) -> None:
        """Declare parameters, build the plant, create topics and the clock."""
        super().__init__('plate_sim', **node_kwargs)
        self.params = ParamBinding(self, PlateSimConfig)
        cfg = self.params.value
        try:
            model = PlateModel(cfg.plate, cfg.units, cfg.magnet, cfg.disturbance)
            self.plant = PlateSim(model, cfg.amplifier, cfg.limits, cfg.sensor,
                                  cfg.disturbance, 1.0 / cfg.sample_rate)
        except ModelError as exc:
            raise StartupError(f'{self.get_name()}: {exc}') from None
        self.dt = self.plant.sample_period
        self.node_cfg = cfg.node
        pub_qos = qos_publisher()
        opts = qos_override()
        self.pub_gaps = self.create_publisher(JointState, 'gap_sensors', pub_qos,
                                              qos_overriding_options=opts)
        self.pub_modal = self.create_publisher(JointState, 'modal_state', pub_qos,
                                               qos_overriding_options=opts)
        self.pub_clock = (self.create_publisher(Clock, '/clock', pub_qos,
                                                qos_overriding_options=opts)
                          if cfg.node.lockstep else None)
        self.create_subscription(Float64MultiArray, 'coil_voltage', self._on_command,
                                 qos_reliable(), qos_overriding_options=opts)
        self.create_service(Trigger, '~/start', self._on_start)
        self._w_gaps = _JointArray(GAP_NAMES, velocity=False, effort=True)
        self._w_modal = _JointArray(MODE_NAMES, velocity=True, effort=False)
        self._clock_msg = Clock()
        self.k = 0
        self.command = np.zeros(N_UNITS)
        self.command_wall = -math.inf
        self.commands = 0
        self.rejected = 0
        self.clamped = 0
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
        if not self.node_cfg.lockstep:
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

    def _on_command(self, msg: Float64MultiArray) -> None:
        try:
            v = read_coil_voltage(msg)
        except InputError as exc:
            self.rejected += 1
            self.diag.values['rejected_commands'] = self.rejected
            self.diag.report(WARN, f'command refused: {exc}')
            self.get_logger().warn(f'coil_voltage refused: {exc}', throttle_duration_sec=1.0)
            return
        applied = self.plant.clamp_voltage(v) - self.plant.model.op.bias_voltage
        if np.any(np.abs(applied - v) > 1e-9 * (1.0 + np.abs(v))):   # the step clamps
            self.clamped += 1
        self.command[:] = v
        self.command_wall = time.monotonic()
        self.commands += 1
        self._commands_since_tick += 1
        if self.node_cfg.lockstep and self.running and not self.finished:
            self.on_time += 1
            self._advance()

    # ------------------------------------------------------------------- steps
    def _advance(self) -> None:
        self._resends = 0
        if self._step():
            return
        stop = self.node_cfg.stop_time
        if stop > 0.0 and self.sim_time >= stop - 0.5 * self.dt:
            self.finished = True
            self._publish_sample()
            self.diag.report(OK, f'finished at {self.sim_time:.3f} s')
            self._update_diag()
            return
        self._publish_sample()

    def _step(self) -> bool:
        """One sample with the current command; True at a touchdown (run over)."""
        td = self.plant.step(self.command)
        if td is None:
            self.k += 1
            return False
        self.finished = True
        self._update_diag()
        self.get_logger().error(f'touchdown: {td.kind} at unit {td.unit}, '
                                f't = {td.time:.4f} s, gap {td.gap * 1e3:.3f} mm')
        self.diag.publish()
        return True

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
            if np.any(self.command != 0.0):
                self.diag.report(ERROR, 'command stale: bias currents only')
            self.command[:] = 0.0
        elif self.plant.touchdown is None:
            self.diag.report(OK, 'running')
        # integrate the wall time that passed (late ticks catch up, at most 10 samples)
        behind = int((now - self._t0_wall) / self.dt) - self.k
        for _ in range(max(1, min(behind, 10))):
            if self._step():
                return
        stop = self.node_cfg.stop_time
        if stop > 0.0 and self.sim_time >= stop - 0.5 * self.dt:
            self.finished = True
        self._publish_sample()
        if self.samples % 100 == 0:
            self._update_diag()

    def _resend_sample(self) -> None:
        """Publish the current sample's clock and measurement again, unchanged."""
        if self.pub_clock is not None:
            self.pub_clock.publish(self._clock_msg)
        self.pub_gaps.publish(self._w_gaps.msg)
        self._waiting_since = time.monotonic()

    def _publish_sample(self) -> None:
        t = self.sim_time if self.node_cfg.lockstep else (
            self.get_clock().now().nanoseconds * 1e-9)
        if self.pub_clock is not None:
            sec_to_stamp(t, self._clock_msg.clock)
            self.pub_clock.publish(self._clock_msg)
        p = self.plant
        y = p.measure()                 # once per sample: the core engine's noise sequence
        m = N_UNITS
        self.samples += 1
        self.pub_modal.publish(self._w_modal.fill(t, p.modal_displacement, p.x[m:2 * m]))
        self.pub_gaps.publish(self._w_gaps.fill(t, y[:m], effort=y[m:]))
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
        v['clamped_commands'] = self.clamped
        td = self.plant.touchdown
        v['touchdowns'] = 0 if td is None else 1
        if td is not None:
            v.update(touchdown_time_s=td.time, touchdown_unit=td.unit,
                     touchdown_kind=td.kind, touchdown_gap_m=td.gap)
            self.diag.report(ERROR, f'touchdown ({td.kind}) at unit {td.unit}, '
                                    f't = {td.time:.4f} s: stopped')


def main(args: list[str] | None = None) -> int:
    """Console entry point."""
    return run_node(PlateSimNode, args)


if __name__ == '__main__':
    raise SystemExit(main())

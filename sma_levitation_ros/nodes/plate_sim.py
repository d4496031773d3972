# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
plate_sim: the simulated levitated plate, in real time or in lockstep.

Publishes the measured gaps and dynamic coil currents (``gap_sensors``) and the ground
truth (``modal_state``: the plant model's modal coordinates ``mode_1..mode_M`` and
rates, and in ``effort`` the true dynamic coil current of unit n, so a recording holds
what the core engine tabulates);
takes the five dynamic coil voltages
(``coil_voltage``, clamped to the amplifier limit here as on the rig, whoever publishes
it; a malformed command is refused, counted and logged, and the last one holds). Real
time: a timer on the monotonic clock steps the plant at its sample rate with the last
command, each sample stamped with the ROS time of its instant (nodes/simulator.py). A
command older than command_timeout (default 20 ms: without control the plate touches
down about 0.1 s after its controller died) hands the plate to the amplifiers'
``fallback``: by default a local 1-DOF loop per unit on its own gap and current (the
baseline design with default weights) that holds the plate until fresh commands return,
with an ERROR diagnostic published at once; ``fallback: bias`` applies the bias currents
only. Lockstep: publishes /clock (every 10 ms of simulated time) and advances one
sample per command (after lockstep_timeout of wall time it resends the same sample up to
lockstep_resends times, then advances with the last command). A touchdown is an event:
the plant stops advancing and an ERROR diagnostic says where and when; nothing is ever
NaN.

Per sample the order is the core engine's (:func:`..levitation.closed_loop.simulate`):
publish the sample's measurement, wait for the command, step with it.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from .diagnostics import ERROR, WARN
from .messages import InputError
from .parameters import StartupError
from .runtime import run_node
from .simulator import SimulatorNode
from .stamps import sec_to_stamp
from ..levitation.controllers import DiscreteLqg, one_dof
from ..levitation.model import ModelError, N_UNITS, plant_model, PlateSim
from ..levitation.params import PlateOneDofConfig, PlateSimConfig

__all__ = ['GAP_NAMES', 'COIL_LABEL', 'PlateSimNode', 'read_coil_voltage',
           'coil_voltage_msg', 'mode_names', 'main']

GAP_NAMES = tuple(f'gap_{n}' for n in range(1, N_UNITS + 1))


def mode_names(count: int) -> tuple[str, ...]:
    """Names ``mode_1``..``mode_<count>`` of modal_state (one per plant coordinate)."""
    return tuple(f'mode_{n}' for n in range(1, count + 1))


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
    """
    Return the five dynamic voltages (V) of a coil_voltage message.

    :raises InputError: wrong length, a layout that is not one 'coil' dimension of size 5,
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


class PlateSimNode(SimulatorNode):
    """Simulated plate, magnets, coils, amplifiers and sensors."""

    def __init__(self, **node_kwargs: Any) -> None:
        """Declare parameters, build the plant, create topics."""
        super().__init__('plate_sim', **node_kwargs)
        cfg: PlateSimConfig = self.params.value
        try:
            model = plant_model(cfg)
            self.plant = PlateSim(model, cfg.amplifier, cfg.limits, cfg.sensor,
                                  cfg.disturbance, 1.0 / cfg.sample_rate)
        except ModelError as exc:
            raise StartupError(f'{self.get_name()}: {exc}') from None
        ep = self.endpoints
        self.pub_gaps = ep.publisher(JointState, 'gap_sensors')
        self.pub_modal = ep.publisher(JointState, 'modal_state')
        ep.subscription(Float64MultiArray, 'coil_voltage', self._on_command)
        self._w_gaps = _JointArray(GAP_NAMES, velocity=False, effort=True)
        # effort: the true dynamic coil currents of units 1..5 (not modal forces)
        self._w_modal = _JointArray(mode_names(model.count), velocity=True, effort=True)
        self.command = np.zeros(N_UNITS)
        self.clamped = 0
        self.fallback: DiscreteLqg | None = None
        if cfg.fallback == 'one-dof':
            self.fallback = one_dof(PlateOneDofConfig(
                plate=cfg.plate, units=cfg.units, magnet=cfg.magnet,
                sample_rate=cfg.sample_rate, max_voltage=cfg.amplifier.max_voltage))
        self.in_fallback = False
        self.fallback_samples = 0
        self.max_abs_gap = 0.0              # largest true |z| published (m)
        self._y = np.zeros(2 * N_UNITS)     # the current sample's measurement
        self._y_k = -1                      # ... and its sample index
        self.keep_time(self.plant.sample_period)

    def _on_command(self, msg: Float64MultiArray) -> None:
        try:
            v = read_coil_voltage(msg)
        except InputError as exc:
            self.rejected += 1
            self.diag.values['rejected_commands'] = self.rejected
            self.diag.report(WARN, f'command refused: {exc}')
            self.warn('coil_voltage', f'coil_voltage refused: {exc}')
            return
        applied = self.plant.clamp_voltage(v) - self.plant.model.op.bias_voltage
        if np.any(np.abs(applied - v) > 1e-9 * (1.0 + np.abs(v))):   # the step clamps
            self.clamped += 1
            self.warn('coil_voltage', 'coil_voltage [' + ', '.join(f'{x:.4g}' for x in v)
                      + '] V clamped to the amplifier limit')
        if self.in_fallback:
            self.in_fallback = False
            self.get_logger().info('coil_voltage commands back: fallback off')
        self.command[:] = v
        self.command_received()

    # ------------------------------------------------------------ plant hooks
    def step_plant(self) -> bool:
        """
        One sample with the held dynamic voltages; True at a touchdown (run over).

        In fallback, the local loops compute the voltages from this sample's measurement
        (they start from the equilibrium: measured, a 1-DOF estimate kept warm under the
        modal LQR's voltages took over no better, 0.8 vs 0.7 mm after a 50 ms hold).
        """
        if self.in_fallback and self.fallback is not None:
            if self._y_k != self.k:     # a caught-up sample nobody saw: measure it now
                self._y[:] = self.plant.measure()
                self._y_k = self.k
            self.command[:] = self.fallback.update(self._y)
            self.fallback_samples += 1
        td = self.plant.step(self.command)
        if td is None:
            return False
        self.get_logger().error(f'touchdown: {td.kind} at unit {td.unit}, '
                                f't = {td.time:.4f} s, gap {td.gap * 1e3:.3f} mm')
        return True

    def hold_safe_command(self) -> None:
        """Hand the plate to the fallback (or the bias currents)."""
        self.in_fallback = True
        self.command[:] = 0.0
        if self.fallback is not None:
            self.fallback.reset()
        self.get_logger().error(
            'coil_voltage stale: ' + ('local 1-DOF fallback holds the plate'
                                      if self.fallback is not None else 'bias currents only'))

    def resend_sample(self) -> None:
        """Publish the current sample's measurement again, unchanged."""
        self.pub_gaps.publish(self._w_gaps.msg)

    def publish_sample(self, t: float) -> None:
        """Gap sensors (with currents), then the ground truth (modes, true currents)."""
        p = self.plant
        y = p.measure()                 # once per sample: the core engine's noise sequence
        self._y[:] = y
        self._y_k = self.k
        m = N_UNITS
        truth = p.truth()               # [z, i, seed-shape coordinates]
        z = truth[:m]                   # (no temporary array per sample)
        self.max_abs_gap = max(self.max_abs_gap, float(z.max()), -float(z.min()))
        # the controller's input first: the ground truth goes out while it computes
        self.pub_gaps.publish(self._w_gaps.fill(t, y[:m], effort=y[m:]))
        self.pub_modal.publish(self._w_modal.fill(t, p.modal_displacement, p.modal_velocity,
                                                  truth[m:2 * m]))

    def update_diag(self) -> None:
        """Time keeping, clamped commands and the touchdown."""
        super().update_diag()
        v = self.diag.values
        v['clamped_commands'] = self.clamped
        v['fallback_active'] = self.in_fallback
        v['fallback_samples'] = self.fallback_samples
        v['max_abs_gap_deviation_m'] = self.max_abs_gap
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

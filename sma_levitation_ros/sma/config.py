# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The SMA loop's parameters: one section of config/sma_arm.yaml per node."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import cast, Sequence

from .params import (PositionPidParams, SmaEkfConfig, SmaExcitationConfig, SmaSetpointConfig,
                     SmaSimConfig, SmaSlidingModeConfig, StressPidParams)
from ..params import format_params_yaml, load_sections, Params
from ..resources import config_file

__all__ = ['SECTIONS', 'SmaConfig', 'load_sma_config', 'default_config_file', 'config_yaml',
           'config_sections']

#: node (section) name -> parameter group
SECTIONS: dict[str, type[Params]] = {
    'sma_arm_sim': SmaSimConfig,
    'sma_ekf': SmaEkfConfig,
    'sma_sliding_mode': SmaSlidingModeConfig,
    'sma_stress_pid': StressPidParams,
    'sma_position_pid': PositionPidParams,
    'sma_setpoint': SmaSetpointConfig,
    'sma_excitation': SmaExcitationConfig,
}


@dataclass(frozen=True)
class SmaConfig:
    """Every node's parameters of the SMA loop."""

    sim: SmaSimConfig = field(default_factory=SmaSimConfig)
    ekf: SmaEkfConfig = field(default_factory=SmaEkfConfig)
    sliding_mode: SmaSlidingModeConfig = field(default_factory=SmaSlidingModeConfig)
    stress_pid: StressPidParams = field(default_factory=StressPidParams)
    position_pid: PositionPidParams = field(default_factory=PositionPidParams)
    setpoint: SmaSetpointConfig = field(default_factory=SmaSetpointConfig)
    excitation: SmaExcitationConfig = field(default_factory=SmaExcitationConfig)


def default_config_file() -> Path:
    """Return the path of the shipped config/sma_arm.yaml."""
    return config_file('sma_arm.yaml')


def load_sma_config(path: str | Path | None = None,
                    overrides: Sequence[str] = (),
                    notes: list[str] | None = None) -> SmaConfig:
    """
    Load a params file (default: the shipped one) and apply ``KEY=VALUE`` overrides.

    A node-level key of a file meant for ``ros2 run`` (``use_sim_time``, a lifecycle
    node's ``autostart``) is checked and left out, with a line in ``notes`` (if given).

    :raises ParamError: unknown section or key, or a value out of range (named).
    """
    p = default_config_file() if path is None else Path(path)
    from ..interfaces import node_level_parameters
    s = load_sections(p, SECTIONS, overrides, node_level=node_level_parameters(list(SECTIONS)),
                      notes=notes)
    # load_sections builds each section with its SECTIONS class: the casts say which.
    return SmaConfig(sim=cast(SmaSimConfig, s['sma_arm_sim']),
                     ekf=cast(SmaEkfConfig, s['sma_ekf']),
                     sliding_mode=cast(SmaSlidingModeConfig, s['sma_sliding_mode']),
                     stress_pid=cast(StressPidParams, s['sma_stress_pid']),
                     position_pid=cast(PositionPidParams, s['sma_position_pid']),
                     setpoint=cast(SmaSetpointConfig, s['sma_setpoint']),
                     excitation=cast(SmaExcitationConfig, s['sma_excitation']))


def header(cfg: SmaConfig) -> str:
    """
    Top of config/sma_arm.yaml: how to use it, and the calibration figures of ``cfg``.

    Every figure is computed from the plant's parameters (``sma_arm_sim``); the
    derivations are in docs/sma_model.md.
    """
    import math

    from .model import SmaModel
    p = cfg.sim.model
    model = SmaModel(p)
    tr, w, arm = p.transmission, p.wire, p.arm
    sigma0 = model.static_stress(0.0)
    a_s, a_f = model.transformation_band(sigma0)
    # interior maximum of sigma_s where d/dtheta (M g L_c cos theta + k_t theta) = 0
    if 0.0 < arm.spring_stiffness < arm.gravity_torque:
        peak = math.asin(arm.spring_stiffness / arm.gravity_torque)
        statics = (f'maximum {model.static_stress(peak) * 1e-6:.1f} MPa at '
                   f'{math.degrees(peak):.1f} deg (Fig. 2)')
    else:
        statics = 'no interior maximum'
    strain_60 = model.strain_per_rad * math.radians(60.0)
    seed_60 = 2.0 * 0.025 / w.length * math.radians(60.0)
    return f"""\
# Parameters of the SMA-actuated arm (docs/sma_model.md), one section per node.
#
# The same file feeds the core runner (`sma-levitation run sma --engine core`) and the
# nodes (`ros2 run sma_levitation_ros <node> --ros-args --params-file config/sma_arm.yaml`).
# Sections are keyed /**/NODE so they apply in any namespace (default: sma_arm).
# SI units and radians; temperatures in degC. Each entry states unit and range; values
# outside the range are refused with a reason, unknown keys are reported by name.
#
# The estimator (sma_ekf) and the sliding-mode controller (sma_sliding_mode) carry their
# own copy of the model: by default equal to the plant's (sma_arm_sim). Change one copy
# to study robustness, e.g. `--set sma_sliding_mode.arm.inertia=1.706e-3` (2 I_e), or a
# bare key (`--set arm.inertia=...`) to change the plant and every copy together.
#
# Calibration of the assumed values (the papers' tables were lost); the figures below
# are computed from the sma_arm_sim section (docs/sma_model.md derives them):
# - Wire: {tr.wire_diameter * 1e6:.0f} um NiTi, {w.resistance_per_length:g} ohm/m, \
l0 = {w.length:g} m: R = {model.resistance:.1f} ohm, cooling time
#   constant m c_p/(h A_c) = {model.cooling_time_constant():.2f} s at ambient. \
Steady temperature {model.steady_temperature(7.0):.1f} degC at 7.0 V,
#   {model.steady_temperature(7.2):.1f} degC at 7.2 V; \
the stress-shifted A_s..A_f band at the resting stress
#   ({sigma0 * 1e-6:.1f} MPa) is {a_s:.1f}..{a_f:.1f} degC. \
What 7.0 and 7.2 V do (Fig. 4): README,
#   `sma-levitation figures sma`.
# - Transmission: n = {tr.wire_count:g}, r_p = {tr.pulley_radius * 1e3:g} mm: \
60 deg needs {strain_60 * 100:.1f} % strain
#   ({strain_60 / w.max_recoverable_strain * 100:.0f} % of eps_L = \
{w.max_recoverable_strain * 100:.1f} %; the seed's n = 2, r_p = 25 mm would need \
{seed_60 * 100:.1f} %).
#   Static stress sigma_s = {sigma0 * 1e-6:.1f} MPa at 0 deg, {statics}.
# - Arm: I_e, c, M g L_c, k_t, tau_s0 as in docs/sma_model.md.
"""


def config_yaml(cfg: SmaConfig | None = None) -> str:
    """
    Text of config/sma_arm.yaml for ``cfg`` (default: the shipped defaults).

    ``python -m sma_levitation_ros.sma.config > config/sma_arm.yaml`` regenerates the
    shipped file; a test keeps the two equal.
    """
    cfg = SmaConfig() if cfg is None else cfg
    return header(cfg) + '\n' + format_params_yaml(config_sections(cfg))


def config_sections(cfg: SmaConfig) -> dict[str, Params]:
    """Return ``{node name: its parameters}`` of ``cfg``, in the order of :data:`SECTIONS`."""
    return dict(zip(SECTIONS, (cfg.sim, cfg.ekf, cfg.sliding_mode, cfg.stress_pid,
                               cfg.position_pid, cfg.setpoint, cfg.excitation)))


if __name__ == '__main__':
    print(config_yaml(), end='')

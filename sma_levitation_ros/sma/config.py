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


#: top of config/sma_arm.yaml: how to use it and why the assumed values are what they are
HEADER = """\
# Parameters of the SMA-actuated arm (REFERENCE.md §1), one section per node.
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
# Calibration of the assumed values (the papers' tables were lost), measured with
#   sma-levitation figures sma --out out/figures
# - Wire: 150 um Flexinol (50.8 ohm/m), l0 = 0.5 m, so R = 25.4 ohm and the cooling time
#   constant m c_p/(h A_c) = 1.69 s. Steady temperature 87.8 degC at 7.0 V, 91.7 degC at
#   7.2 V: inside the stress-shifted A_s..A_f band (84.7..94.7 degC at 170 MPa). Fig. 4:
#   7.0 V lifts the arm to 12 deg; 7.2 V passes the stress maximum and runs away to the
#   strain limit (99 deg) - the instability that makes the paper control stress.
# - Transmission: n = 1, r_p = 20 mm (the reference's n = 2, r_p = 25 mm would need 10 %
#   strain at 60 deg, more than eps_L = 6.7 %). 60 deg needs 4.2 % strain (63 % of eps_L).
#   Static stress sigma_s = 170 MPa at 0 deg, maximum 186 MPa at 27 deg (Fig. 2).
# - Arm: I_e, c, M g L_c, k_t, tau_s0 as proposed in REFERENCE.md.
"""


def config_yaml(cfg: SmaConfig | None = None) -> str:
    """
    Text of config/sma_arm.yaml for ``cfg`` (default: the shipped defaults).

    ``python -m sma_levitation_ros.sma.config > config/sma_arm.yaml`` regenerates the
    shipped file; a test keeps the two equal.
    """
    cfg = SmaConfig() if cfg is None else cfg
    return HEADER + '\n' + format_params_yaml(config_sections(cfg))


def config_sections(cfg: SmaConfig) -> dict[str, Params]:
    """Return ``{node name: its parameters}`` of ``cfg``, in the order of :data:`SECTIONS`."""
    return dict(zip(SECTIONS, (cfg.sim, cfg.ekf, cfg.sliding_mode, cfg.stress_pid,
                               cfg.position_pid, cfg.setpoint, cfg.excitation)))


if __name__ == '__main__':
    print(config_yaml(), end='')

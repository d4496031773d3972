# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The SMA loop's parameters: one section of config/sma_arm.yaml per node."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

from ..params import Params, load_sections
from ..resources import config_file
from .params import (PositionPidParams, SmaEkfConfig, SmaSimConfig, SmaSlidingModeConfig,
                     StressPidParams)

__all__ = ['SECTIONS', 'SmaConfig', 'load_sma_config', 'default_config_file']

#: node (section) name -> parameter group
SECTIONS: dict[str, type[Params]] = {
    'sma_arm_sim': SmaSimConfig,
    'sma_ekf': SmaEkfConfig,
    'sma_sliding_mode': SmaSlidingModeConfig,
    'sma_stress_pid': StressPidParams,
    'sma_position_pid': PositionPidParams,
}


@dataclass(frozen=True)
class SmaConfig:
    """Every node's parameters of the SMA loop."""

    sim: SmaSimConfig = field(default_factory=SmaSimConfig)
    ekf: SmaEkfConfig = field(default_factory=SmaEkfConfig)
    sliding_mode: SmaSlidingModeConfig = field(default_factory=SmaSlidingModeConfig)
    stress_pid: StressPidParams = field(default_factory=StressPidParams)
    position_pid: PositionPidParams = field(default_factory=PositionPidParams)


def default_config_file() -> Path:
    """The shipped config/sma_arm.yaml."""
    return config_file('sma_arm.yaml')


def load_sma_config(path: str | Path | None = None,
                    overrides: Sequence[str] = ()) -> SmaConfig:
    """Load a params file (default: the shipped one) and apply ``KEY=VALUE`` overrides.

    Raises:
        ParamError: unknown section or key, or a value out of range (named).
    """
    p = default_config_file() if path is None else Path(path)
    s = load_sections(p, SECTIONS, overrides)
    return SmaConfig(sim=s['sma_arm_sim'], ekf=s['sma_ekf'],
                     sliding_mode=s['sma_sliding_mode'], stress_pid=s['sma_stress_pid'],
                     position_pid=s['sma_position_pid'])

# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The plate loop's parameters: one section of config/plate.yaml per node."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

from .params import PlateModalLqrConfig, PlateOneDofConfig, PlateSimConfig
from ..params import ParamError, Params, format_params_yaml, load_sections
from ..resources import config_file

__all__ = ['SECTIONS', 'PlateConfig', 'load_plate_config', 'default_config_file',
           'config_yaml']

#: node (section) name -> parameter group
SECTIONS: dict[str, type[Params]] = {
    'plate_sim': PlateSimConfig,
    'plate_modal_lqr': PlateModalLqrConfig,
    'plate_one_dof': PlateOneDofConfig,
}


@dataclass(frozen=True)
class PlateConfig:
    """Every node's parameters of the plate loop.

    Raises:
        ParamError: a controller's design rate differs from the plant's sample rate.
    """

    sim: PlateSimConfig = field(default_factory=PlateSimConfig)
    modal_lqr: PlateModalLqrConfig = field(default_factory=PlateModalLqrConfig)
    one_dof: PlateOneDofConfig = field(default_factory=PlateOneDofConfig)

    def __post_init__(self) -> None:
        """Every controller is designed for the plant's sample period."""
        for name, ctrl in (('plate_modal_lqr', self.modal_lqr),
                           ('plate_one_dof', self.one_dof)):
            if ctrl.sample_rate != self.sim.sample_rate:
                raise ParamError(f'{name}.sample_rate={ctrl.sample_rate:g} Hz differs from '
                                 f'plate_sim.sample_rate={self.sim.sample_rate:g} Hz')


def default_config_file() -> Path:
    """Return the path of the shipped config/plate.yaml."""
    return config_file('plate.yaml')


def load_plate_config(path: str | Path | None = None,
                      overrides: Sequence[str] = ()) -> PlateConfig:
    """Load a params file (default: the shipped one) and apply ``KEY=VALUE`` overrides.

    Raises:
        ParamError: unknown section or key, a value out of range, or sample rates
            that differ between plant and controllers (named).
    """
    p = default_config_file() if path is None else Path(path)
    s = load_sections(p, SECTIONS, overrides)
    return PlateConfig(sim=s['plate_sim'], modal_lqr=s['plate_modal_lqr'],
                       one_dof=s['plate_one_dof'])


#: top of config/plate.yaml: how to use it and why the assumed values are what they are
HEADER = """\
# Parameters of the levitated flexible steel plate (REFERENCE.md §2), one section per node.
#
# Sections are keyed /**/NODE so they apply in any namespace. SI units and radians.
# Each entry states unit and range; values outside the range are refused with a reason,
# unknown keys are reported by name. The controllers (plate_modal_lqr, plate_one_dof)
# carry their own copy of the plant model (plate, units, magnet): by default equal to
# plate_sim's. A bare key (`--set magnet.tilt=0.1222`) changes the plant and every copy.
"""


def config_yaml(cfg: PlateConfig | None = None) -> str:
    """Text of config/plate.yaml for ``cfg`` (default: the shipped defaults).

    ``python -m sma_levitation_ros.levitation.config > config/plate.yaml`` regenerates
    the shipped file; a test keeps the two equal.
    """
    cfg = PlateConfig() if cfg is None else cfg
    sections = dict(zip(SECTIONS, (cfg.sim, cfg.modal_lqr, cfg.one_dof)))
    return HEADER + '\n' + format_params_yaml(sections)


if __name__ == '__main__':
    print(config_yaml(), end='')

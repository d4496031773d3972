# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The plate loop's parameters: one section of config/plate.yaml per node."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import cast, Sequence

from .params import PlateModalLqrConfig, PlateOneDofConfig, PlateSimConfig
from ..params import format_params_yaml, load_sections, ParamError, Params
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
    """
    Every node's parameters of the plate loop.

    :raises ParamError: a controller's design rate differs from the plant's sample rate.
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
                      overrides: Sequence[str] = (),
                      notes: list[str] | None = None) -> PlateConfig:
    """
    Load a params file (default: the shipped one) and apply ``KEY=VALUE`` overrides.

    A node-level key of a file meant for ``ros2 run`` (``use_sim_time``, a lifecycle
    node's ``autostart``) is checked and left out, with a line in ``notes`` (if given).

    :raises ParamError: unknown section or key, a value out of range, or sample rates
        that differ between plant and controllers (named).
    """
    p = default_config_file() if path is None else Path(path)
    from ..interfaces import node_level_parameters
    s = load_sections(p, SECTIONS, overrides, node_level=node_level_parameters(list(SECTIONS)),
                      notes=notes)
    # load_sections builds each section with its SECTIONS class: the casts say which.
    return PlateConfig(sim=cast(PlateSimConfig, s['plate_sim']),
                       modal_lqr=cast(PlateModalLqrConfig, s['plate_modal_lqr']),
                       one_dof=cast(PlateOneDofConfig, s['plate_one_dof']))


#: top of config/plate.yaml: how to use it and why the assumed values are what they are
HEADER = """\
# Parameters of the levitated flexible steel plate (REFERENCE.md §2), one section per node.
#
# Regenerate with `python -m sma_levitation_ros.levitation.config > config/plate.yaml`.
# Sections are keyed /**/NODE so they apply in any namespace. SI units and radians.
# Each entry states unit and range; values outside the range are refused with a reason,
# unknown keys are reported by name. The controllers (plate_modal_lqr, plate_one_dof)
# carry their own copy of the plant model (plate, units, magnet): by default equal to
# plate_sim's. A bare key (`--set magnet.tilt=0.1222`) changes the plant and every copy.
#
# Derived from these values (levitation.modal / levitation.model), not stored:
# - plate mass 1.017 kg, D = E h^3 / 12(1 - nu^2) = 0.371 N m; free modes 0, 0, 0,
#   1.97 Hz (twist X2 Y2), 4.14 Hz (first bending X1 Y3).
# - flat plate: corner F0 = 1.585 N, centre 3.640 N (I0 = 0.758 A); k = 1.59e-4 N m^2/A^2,
#   L0 = 63 mH, L_eff = 93 mH; open-loop unstable poles 44.5 .. 56.2 1/s.
# - magnet.tilt bends the plate so its slope at the outer units matches the faces; the
#   centre unit's share falls (1.52 N at 5 deg, 0.66 N at 7 deg) and reaches zero at the
#   natural deflection angle 8.53 deg (seed: 8.5 deg); past it there is no equilibrium.
#
# Choices for the assumed values:
# - sample_rate 1 kHz (Ts = 1 ms, inside the seed's 0.1..1 ms): the fastest closed-loop
#   modes (< 30 Hz) get > 30 samples per period, L_eff/R = 9 ms gets 9; lqrd accounts for
#   the hold exactly. The core engine runs a 20 s loop in about 0.06 s (10 kHz: 0.4 s;
#   compiled kernels, levitation/kernels.py), so the rate is not chosen for speed.
# - lqr.q = 5e6, q_s = 1e3 (REFERENCE: 1e5..1e7 keeps the first elastic mode inside the
#   bandwidth), the same for both controllers. `sma-levitation figures plate` sweeps
#   q = 1e5..1e7, q_s = 1e2..1e4 (elastic_mode in figures.json). Linear loops with this
#   disturbance and noise, largest sensor-1 amplitude in 2.9..5.4 Hz, 1-DOF above modal
#   LQR (flat / 7 deg, q_s = 1e3): q = 1e5: 6.2 / 2.3 dB; 1e6: 6.3 / 4.2; 5e6: 5.5 / 8.4;
#   1e7: 3.6 / 11.2. No weight of the grid gives >= 6 dB at both tilts, and none gives
#   the 1-DOF loop a resonance on the flat plate (its elastic mode stays at 9.7..24.6 Hz,
#   zeta >= 0.58): flat, each unit's static share of the weight (0.162 / 0.371 kg) is
#   within 10 % of the mass it drives (0.173 / 0.411 kg), so the lumped models are nearly
#   right; bent 7 deg, the centre unit is designed for 0.067 kg and drives 0.411 kg, and
#   the 1-DOF elastic mode falls to 5.7 Hz, zeta 0.25. 5e6 keeps that effect >= 8 dB.
# - disturbance: 0.2 N white force at the plate centre, held per sample (1.6 % of the
#   weight per sample; gap std about 1-2 um at the corners, 30 um at the centre). A
#   coloured force would not make a flat-plate resonance: the pole is the loop's, and
#   for one force input the 1-DOF / modal LQR ratio at each frequency is the same.
"""


def config_yaml(cfg: PlateConfig | None = None) -> str:
    """
    Text of config/plate.yaml for ``cfg`` (default: the shipped defaults).

    ``python -m sma_levitation_ros.levitation.config > config/plate.yaml`` regenerates
    the shipped file; a test keeps the two equal.
    """
    cfg = PlateConfig() if cfg is None else cfg
    sections = dict(zip(SECTIONS, (cfg.sim, cfg.modal_lqr, cfg.one_dof)))
    return HEADER + '\n' + format_params_yaml(sections)


if __name__ == '__main__':
    print(config_yaml(), end='')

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


def header(cfg: PlateConfig) -> str:
    """
    Top of config/plate.yaml: how to use it, and the figures derived from ``cfg``.

    The derived figures are computed from the plate_sim section (levitation.modal,
    levitation.model); docs/plate_model.md derives them.
    """
    import math

    import numpy as np

    from .model import ModelError, PlateModel
    sim = cfg.sim
    model = PlateModel(sim.plate, sim.units, sim.magnet)
    modes = model.modes
    flat = model.operating_point(0.0)
    poles = np.linalg.eigvals(model.linear().a).real
    poles = poles[poles > 0.0]
    free = ', '.join(f'{f:.2f} Hz' if f > 1e-9 else '0' for f in modes.frequencies)
    centre = []
    for deg in (5.0, 7.0):
        try:
            force = model.operating_point(math.radians(deg)).force[-1]
            centre.append(f'{force:.2f} N at {deg:g} deg')
        except ModelError:
            centre.append(f'no equilibrium at {deg:g} deg')
    l_eff = flat.effective_inductance

    def sci(x: float) -> str:
        return f'{x:.3g}'.replace('e+0', 'e').replace('e+', 'e')
    return f"""\
# Parameters of the levitated flexible steel plate (docs/plate_model.md), one section per
# node.
#
# Regenerate with `python -m sma_levitation_ros.levitation.config > config/plate.yaml`.
# Sections are keyed /**/NODE so they apply in any namespace. SI units and radians.
# Each entry states unit and range; values outside the range are refused with a reason,
# unknown keys are reported by name. The controllers (plate_modal_lqr, plate_one_dof)
# carry their own copy of the plant model (plate, units, magnet): by default equal to
# plate_sim's. A bare key (`--set magnet.tilt=0.1222`) changes the plant and every copy.
#
# Derived from the plate_sim values (levitation.modal / levitation.model), not stored:
# - plate mass {modes.plate_mass:.3f} kg, D = E h^3 / 12(1 - nu^2) = \
{modes.flexural_rigidity:.3f} N m;
#   free modes {free}.
# - flat plate: corner F0 = {flat.force[0]:.3f} N, centre {flat.force[-1]:.3f} N \
(I0 = {flat.current[-1]:.3f} A);
#   k = {flat.magnet_constant:.3e} N m^2/A^2, L0 = {flat.inductance * 1e3:.0f} mH, \
L_eff = {l_eff * 1e3:.0f} mH (L_eff/R = {l_eff / sim.magnet.resistance * 1e3:.1f} ms);
#   open-loop unstable poles {poles.min():.1f} .. {poles.max():.1f} 1/s.
# - magnet.tilt bends the plate so its slope at the outer units matches the faces; the
#   centre unit's share falls ({centre[0]}, {centre[1]}) and reaches zero at the
#   natural deflection angle {math.degrees(model.natural_deflection_angle()):.2f} deg \
(seed: 8.5 deg); past it there is no equilibrium.
#
# Choices for the assumed values:
# - sample_rate {sim.sample_rate:g} Hz: Ts = {1e3 / sim.sample_rate:g} ms \
(the seed lost its DSP period; 0.1..1 ms assumed);
#   lqrd accounts for the hold exactly.
# - lqr: q = {sci(cfg.modal_lqr.lqr.q)}, q_s = {sci(cfg.modal_lqr.lqr.q_s)} \
(1-DOF: {sci(cfg.one_dof.lqr.q)}, {sci(cfg.one_dof.lqr.q_s)}); q in 1e5..1e7 keeps
#   the first elastic mode inside the control bandwidth. `sma-levitation figures plate`
#   sweeps q = 1e5..1e7, q_s = 1e2..1e4 and reports both loops' elastic mode and band
#   peak (figures.json; README, "Plate (measured)").
# - disturbance: a white force of {sim.disturbance.force_std:g} N std at \
({sim.disturbance.x:g}, {sim.disturbance.y:g}) m, held per sample. A
#   coloured force would not make a flat-plate resonance: the pole is the loop's, and for
#   one force input the 1-DOF / modal LQR ratio at each frequency is the same.
"""


def config_yaml(cfg: PlateConfig | None = None) -> str:
    """
    Text of config/plate.yaml for ``cfg`` (default: the shipped defaults).

    ``python -m sma_levitation_ros.levitation.config > config/plate.yaml`` regenerates
    the shipped file; a test keeps the two equal.
    """
    cfg = PlateConfig() if cfg is None else cfg
    sections = dict(zip(SECTIONS, (cfg.sim, cfg.modal_lqr, cfg.one_dof)))
    return header(cfg) + '\n' + format_params_yaml(sections)


if __name__ == '__main__':
    print(config_yaml(), end='')

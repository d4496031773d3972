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
           'config_yaml', 'header']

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


#: top of config/plate.yaml: how to use it and why the assumed values are what they are;
#: the figures in braces are computed from the defaults by :func:`header`
HEADER = """\
# Parameters of the levitated flexible steel plate, one section per node.
#
# Regenerate with `python -m sma_levitation_ros.levitation.config > config/plate.yaml`.
# Sections are keyed /**/NODE so they apply in any namespace. SI units and radians.
# Each entry states unit and range; values outside the range are refused with a reason,
# unknown keys are reported by name. The controllers (plate_modal_lqr, plate_one_dof)
# carry their own copy of the five-mode design model (plate, units, magnet): by default
# equal to plate_sim's. A bare key (`--set magnet.tilt=0.1222`) changes the plant and
# every copy. plate_sim.model selects the simulated plate: 'shell' (default; a von
# Karman plate whose bend stiffens it, docs/plate_shell.md), 'kirchhoff' (the same modes,
# a linear plate) or 'five-mode' (the controllers' model).
#
# Derived from these values (levitation.modal, .model, .shell), not stored:
# - plate mass {mass:.3f} kg, D = E h^3 / 12(1 - nu^2) = {rigidity:.3f} N m; five-mode free
#   modes 0, 0, 0, {f_twist:.2f} Hz (twist X2 Y2), {f_bend:.2f} Hz (first bending X1 Y3).
# - five-mode, flat: corner F0 = {corner:.3f} N, centre {centre:.3f} N (I0 = {i_centre:.3f} A);
#   k = {k:.2e} N m^2/A^2, L0 = {l0:.0f} mH, L_eff = {leff:.0f} mH; open-loop unstable
#   poles {pole_lo:.1f} .. {pole_hi:.1f} 1/s.
# - magnet.tilt bends the five-mode plate so its slope at the outer units matches the
#   faces; the centre unit's share falls ({centre5:.2f} N at 5 deg, {centre7:.2f} N at 7 deg) and
#   reaches zero at the natural deflection angle {natural:.2f} deg; past it there is no
#   equilibrium.
# - shell plate ({modes_x} x {modes_y} functions), held at the five-mode plate's unit
#   heights: flat corner F0 = {s_corner0:.3f} N, centre {s_centre0:.3f} N; at 7 deg
#   {s_corner7:.3f} / {s_centre7:.3f} N, {count7} modes up to {fmax:g} Hz; the first x-bending
#   mode (X3 Y1) {x_flat:.2f} Hz in the flat linear plate, {x7:.2f} Hz in the shell plate
#   bent 7 deg.
#
# Choices for the assumed values:
# - sample_rate 1 kHz (Ts = 1 ms, inside the seed's 0.1..1 ms): the closed-loop modes
#   (< 75 Hz, besides the modal LQR observer's near 500 Hz) get > 13 samples per period,
#   L_eff/R = {tau:.1f} ms gets
#   {tau_samples:.0f}; lqrd accounts for the hold exactly. The core engine is compiled
#   (levitation/kernels.py); the rate is not chosen for speed (./dev bench --only core).
# - model.max_frequency {fmax:g} Hz: the loops' band. The bent plate's modes above it are
#   not simulated; with them, at {damping:g} modal damping, the controllers (designed on
#   five modes) destabilise a mode between 56 and 174 Hz: the 1-DOF loop with modes up to
#   40 Hz at 7 deg, the modal LQR with modes up to 60 Hz at 5 deg (README "Plate
#   (measured)").
# - plate_one_dof: lqr.q = 5e6, q_s = 1e3 (1e5..1e7 keeps the first elastic mode inside
#   the bandwidth; with q_s = 1e4 the 1-DOF loop is unstable at 8.5 deg on the shell plant).
# - plate_modal_lqr: lqr.q = {q_modal}, q_s = {q_s_modal}; observer.force_std = {fs_modal:g} N,
#   gap_std = {gs_modal:g} m, voltage_std = {vs_modal:g} V.
#   The design model knows five of the shell plate's modes; the large force noise stands
#   for the others' forces, so the observer trusts the gaps more than its model, and the
#   heavy velocity weight damps what it cannot model. The gap and voltage noise, above the
#   sensors' and the amplifiers', slow the observer so that it follows a command the
#   amplifiers held because it came late (real time): with {held_percent:g} % of the
#   commands held, the flat shell plate's std at sensor 1 is {held_modal:.1f} um against
#   {unheld_modal:.1f} um (closed_loop.linear_held_gap_std; {held_fast:.0f} um with the
#   sensors' noise levels).
#   With the 1-DOF's weights and noise levels the modal LQR's linear loop on the shell
#   plant is unstable near 0.25 and 4.7..5 deg; with these it is stable at every tilt
#   0..8.5 deg (modes up to 30 and 40 Hz) and below the 1-DOF's at every tilt
#   (`modal_lqr_design` in figures.json sweeps q, q_s and the force noise).
# - both: `sma-levitation figures plate` sweeps q = 1e5..1e7,
#   q_s = 1e2..1e4 on the five-mode model (elastic_mode in figures.json): no weight of the
#   grid gives the 1-DOF loop a resonance on the flat plate. Flat, each unit's static
#   share of the weight ({m_corner:.3f} / {m_centre:.3f} kg, corner / centre) is close to the
#   mass it drives ({d_corner:.3f} / {d_centre:.3f} kg), so the lumped models are nearly right;
#   bent 7 deg, the centre unit is designed for {m_centre7:.3f} kg and drives
#   {d_centre7:.3f} kg, and the 1-DOF loop resonates.
# - disturbance: {force:g} N white force at the plate centre, held per sample
#   ({share:.1f} % of the weight per sample). A coloured force would not make a
#   flat-plate resonance: the pole is the loop's, and for one force input the 1-DOF /
#   modal LQR ratio at each frequency is the same.
"""


def _short(value: float) -> str:
    """Format a weight as '7e7'."""
    return f'{value:.0e}'.replace('e+0', 'e').replace('e+', 'e')


def _held(cfg: PlateConfig) -> dict[str, float]:
    """Return the modal LQR's std at sensor 1 (um), flat, with late commands held or none."""
    from . import closed_loop as cl
    from ..params import replace_flat

    flat = cl.with_tilt(cfg, 0.0)
    fast = PlateConfig(sim=flat.sim,
                       modal_lqr=replace_flat(flat.modal_lqr, cl.sensor_noise_observer(flat)),
                       one_dof=flat.one_dof)
    p = cl.HELD_PROBABILITY
    return {'held_modal': cl.linear_held_gap_std(flat, 'modal-lqr', p)[0] * 1e6,
            'unheld_modal': cl.linear_gap_std(flat, 'modal-lqr')[0] * 1e6,
            'held_fast': cl.linear_held_gap_std(fast, 'modal-lqr', p)[0] * 1e6,
            'held_percent': 100.0 * p}


def header(cfg: PlateConfig | None = None) -> str:
    """Return :data:`HEADER` with its figures computed from ``cfg`` (default: defaults)."""
    import math

    import numpy as np

    from .controllers import unit_masses
    from .model import PlateModel, plant_model
    from .params import PlantModelParams
    from .shell import ShellPlateModel
    from ..params import replace_flat

    cfg = PlateConfig() if cfg is None else cfg
    s = cfg.sim

    def tilted(deg: float) -> PlateModel:
        return PlateModel(s.plate, s.units, replace_flat(s.magnet,
                                                         {'tilt': math.radians(deg)}))

    flat, bent5, bent7 = tilted(0.0), tilted(5.0), tilted(7.0)
    ev = np.linalg.eigvals(flat.linear().a)
    unstable = np.sort(ev.real[ev.real > 1e-9])
    shell = {deg: plant_model(replace_flat(s, {'model.kind': 'shell', 'magnet.tilt':
                                               math.radians(deg)})) for deg in (0.0, 7.0)}
    linear = ShellPlateModel(s.plate, s.units, s.magnet, s.disturbance, PlantModelParams(
        kind='kirchhoff', modes_x=s.model.modes_x, modes_y=s.model.modes_y))

    def x_bending(model: ShellPlateModel) -> float:
        pos = [(i + 1, j + 1) for i, j in model.shell.index].index((3, 1))
        return float(model.frequencies[int(np.argmax(np.abs(model.basis[pos, 3:]))) + 3])

    s0, s7 = shell[0.0], shell[7.0]
    assert isinstance(s7, ShellPlateModel)
    design0, dynamic0 = unit_masses(flat)
    design7, dynamic7 = unit_masses(bent7)
    op = flat.op
    return HEADER.format(
        mass=flat.modes.plate_mass, rigidity=flat.modes.flexural_rigidity,
        f_twist=flat.modes.modal_frequencies[3], f_bend=flat.modes.modal_frequencies[4],
        corner=op.force[0], centre=op.force[4], i_centre=op.current[4],
        k=op.magnet_constant, l0=op.inductance * 1e3, leff=op.effective_inductance * 1e3,
        pole_lo=unstable[0], pole_hi=unstable[-1], centre5=bent5.op.force[4],
        centre7=bent7.op.force[4], natural=math.degrees(flat.natural_deflection_angle()),
        modes_x=s.model.modes_x, modes_y=s.model.modes_y, s_corner0=s0.op.force[0],
        s_centre0=s0.op.force[4], s_corner7=s7.op.force[0], s_centre7=s7.op.force[4],
        count7=s7.count, fmax=s.model.max_frequency, x_flat=x_bending(linear),
        x7=x_bending(s7), tau=op.effective_inductance / s.magnet.resistance * 1e3,
        tau_samples=op.effective_inductance / s.magnet.resistance * s.sample_rate,
        damping=s.plate.modal_damping, m_corner=design0[0], m_centre=design0[4],
        d_corner=dynamic0[0], d_centre=dynamic0[4], m_centre7=design7[4],
        d_centre7=dynamic7[4], force=s.disturbance.force_std,
        share=100.0 * s.disturbance.force_std / (flat.modes.plate_mass * s.plate.gravity),
        q_modal=_short(cfg.modal_lqr.lqr.q), q_s_modal=_short(cfg.modal_lqr.lqr.q_s),
        fs_modal=cfg.modal_lqr.observer.force_std, gs_modal=cfg.modal_lqr.observer.gap_std,
        vs_modal=cfg.modal_lqr.observer.voltage_std, **_held(cfg))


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

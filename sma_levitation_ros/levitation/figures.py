# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
The plate paper's Figs. 5-9 regenerated in simulation (core engine), with the evidence.

:func:`make_plate_figures` runs the closed loop of both controllers (1-DOF baseline and
modal LQR, same disturbance and noise seeds) at the tilts of the seed's Fig. 9 on the
configured plant (``plate_sim.model``, the shell plate by default) and on the seed's
five-mode plant, writes each run's ``timeseries.csv``, ``report.json`` and ``run.png``
(:func:`..report.write_run`) under ``runs/<plant>/``, and draws:

- ``fig05_time_tilt0``, ``fig07_time_tilt7``: gap displacement at sensor 1 over time
  (configured plant);
- ``fig06_spectrum_tilt0``, ``fig08_spectrum_tilt7``: its amplitude spectrum (measured,
  and the linear loop's expected spectrum, :func:`..closed_loop.linear_amplitude_spectrum`),
  with the band around the first elastic mode and the resonance of each loop;
- ``fig09_std_vs_tilt``: std at sensor 1 against tilt, one panel per plant; a tilt with
  no equilibrium or with a touchdown is marked as such, never plotted as a number;
- ``modal_frequencies``: the bent free plate's modal frequencies against tilt (shell,
  the same basis as a linear plate, and the five-mode model), the first x-bending mode
  marked;
- ``tilt_effects``: which effect of the tilt wins: the static forces (the bend unloads
  the centre unit), the stiffening of the x-bending mode and the plate's stiffness when
  held (near flat it buckles), and the linear loops' std at sensor 1 on the three
  plants (and in figures.json the shell plant's loops against ``model.max_frequency``);
- ``elastic_mode``: on the five-mode model, the linear closed loops' first elastic mode
  (damping and frequency) against tilt and against the LQR weights, and the mass each
  1-DOF loop is designed for against the mass its unit drives.

``figures.json`` holds every plotted number, and ``summary`` the README's rows. Matplotlib
through its object-oriented API with the Agg canvas only. Core module: no rclpy.
"""

from __future__ import annotations

import itertools
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from . import closed_loop as cl
from .config import PlateConfig
from .controllers import unit_masses
from .model import ModalPlant, ModelError, plant_model, PlateModel
from .params import ScoreParams
from .report import write_run
from .shell import ShellPlateModel
from ..control.metrics import json_safe
from ..params import replace_flat
from ..plotting import figure, save as _save

__all__ = ['FIGURES', 'COMPARE_TILTS_DEG', 'STD_TILTS_DEG', 'GRID_TILTS_DEG', 'with_plant',
           'make_plate_figures']

#: tilts of the time-history and spectrum figures (seed Figs. 5-8)
COMPARE_TILTS_DEG = (0.0, 7.0)
#: tilts of the std figure (seed Fig. 9: 0, 5, 7, 10 deg, here finer)
STD_TILTS_DEG = (0.0, 2.0, 4.0, 5.0, 6.0, 7.0, 8.0, 10.0)
#: tilts of the modal-frequency and tilt-effect figures (below the natural angle)
GRID_TILTS_DEG = tuple(float(d) for d in np.arange(0.0, 8.51, 0.5))
#: displacement and velocity weights of the weight sweep (q_i and r stay as shipped)
SWEEP_Q = (1e5, 1e6, 5e6, 1e7)
SWEEP_Q_S = (1e2, 1e3, 1e4)
#: elastic frequencies drawn per tilt in the modal-frequency figure
FREQUENCIES_DRAWN = 12
#: simulated-mode limits (Hz) and tilts of the shell plant's sensitivity table
CUTOFFS_HZ = (20.0, 25.0, 30.0, 40.0, 60.0, 100.0)
CUTOFF_TILTS_DEG = (0.0, 5.0, 7.0)
#: the modal LQR's design sweep on the shell plant (linear loops): weights, the observer's
#: design force noise, the tilts and the simulated-mode limits it is checked at
DESIGN_Q = (5e6, 2e7, 5e7, 7e7, 1e8)
DESIGN_Q_S = (1e3, 1e4, 3e4, 1e5, 2e5)
DESIGN_FORCE_STD = (0.2, 5.0)
DESIGN_TILTS_DEG = (0.0, 0.25, 0.5, 2.0, 4.0, 4.75, 5.0, 6.0, 7.0, 8.0, 8.5)
DESIGN_CUTOFFS_HZ = (30.0, 40.0)
#: the tilts of the held-command check (share of held commands: cl.HELD_PROBABILITY)
HELD_TILTS_DEG = (0.0, 5.0, 7.0, 8.5)
#: single changes of the observer and LQR from the 1-DOF's weights and noise levels
DESIGN_LEVERS = ({'observer.gap_std': 1e-7}, {'observer.gap_std': 1e-5},
                 {'observer.current_std': 1e-4}, {'observer.voltage_std': 1.0},
                 {'lqr.r': 0.1}, {'lqr.q_i': 100.0})
SPECTRUM_MAX_HZ = 20.0
LINEAR_STEP_HZ = 0.05
FIGURES = ('fig05_time_tilt0', 'fig06_spectrum_tilt0', 'fig07_time_tilt7',
           'fig08_spectrum_tilt7', 'fig09_std_vs_tilt', 'modal_frequencies', 'tilt_effects',
           'elastic_mode')
LABELS = {'one-dof': '1-DOF model', 'modal-lqr': 'modal LQR (continuous model)'}
PLANT_LABELS = {'shell': 'shell plate (bend stiffens it)',
                'kirchhoff': 'linear plate, same modes',
                'five-mode': "seed's five modes"}


def _figure(nrows: int, ncols: int = 1, **kw: Any) -> tuple[Any, np.ndarray]:
    """Make a figure of :func:`..plotting.figure` with this module's row height."""
    return figure(nrows, ncols, **{'height': 2.6, **kw})


def _db(a: float, b: float) -> float:
    """20 log10(a / b), NaN when either is not a positive number."""
    if not (a > 0.0 and b > 0.0):
        return math.nan
    return 20.0 * math.log10(a / b)


def _tilt_key(deg: float) -> str:
    return f'tilt{deg:g}'


def with_plant(cfg: PlateConfig, kind: str) -> PlateConfig:
    """Copy of ``cfg`` whose plant is ``kind`` ('shell', 'kirchhoff', 'five-mode')."""
    return PlateConfig(sim=replace_flat(cfg.sim, {'model.kind': kind}),
                       modal_lqr=cfg.modal_lqr, one_dof=cfg.one_dof)


def _band_peak(f: np.ndarray, amp: np.ndarray, band: tuple[float, float]
               ) -> tuple[float, float, bool]:
    """Largest amplitude in ``band``: (value, frequency, is it an interior local maximum)."""
    sel = np.flatnonzero((f >= band[0]) & (f <= band[1]))
    if sel.size == 0:
        return math.nan, math.nan, False
    j = int(sel[np.argmax(amp[sel])])
    local = bool(sel[0] < j < sel[-1] and amp[j] > amp[j - 1] and amp[j] > amp[j + 1])
    return float(amp[j]), float(f[j]), local


class _Runs:
    """Closed-loop runs by (plant, controller, tilt in deg), each scored and written once."""

    def __init__(self, cfg: PlateConfig, duration: float, out: Path,
                 score_params: ScoreParams) -> None:
        self.cfg, self.duration, self.out = cfg, duration, out
        self.score_params = score_params
        self._cache: dict[tuple[str, str, float], dict[str, Any]] = {}

    def get(self, plant: str, controller: str, deg: float) -> dict[str, Any]:
        """
        Return ``{'status', 'result', 'scores', 'dir'}`` or ``{'status', 'reason'}``.

        status: 'ok', 'touchdown' (the run ended early; its scores are not used) or
        'no equilibrium' (past the natural deflection angle, or a plate that buckles).
        """
        key = (plant, controller, float(deg))
        if key not in self._cache:
            self._cache[key] = self._run(*key)
        return self._cache[key]

    def _run(self, plant: str, controller: str, deg: float) -> dict[str, Any]:
        cfg = with_plant(self.cfg, plant)
        res = cl.try_simulate(cfg, controller, math.radians(deg), self.duration)
        if isinstance(res, str):
            return {'status': 'no equilibrium', 'reason': res}
        scores = cl.score(res, cfg, self.score_params)
        run_dir = self.out / 'runs' / plant / f'{controller}_{_tilt_key(deg)}'
        write_run(run_dir, res, scores, {'engine': 'core', 'controller': controller,
                                         'plant': plant})
        status = 'ok' if res['touchdown'] is None else 'touchdown'
        return {'status': status, 'result': res, 'scores': scores, 'dir': str(run_dir)}


def _time_figure(runs: _Runs, plant: str, deg: float, path: Path, number: int
                 ) -> dict[str, Any]:
    """Gap displacement at sensor 1 over time, one panel per controller, shared axes."""
    fig, axes = _figure(2, sharex='all')
    axes[0, 0].sharey(axes[1, 0])
    curves: dict[str, Any] = {}
    for ax, ctrl in zip(axes[:, 0], ('one-dof', 'modal-lqr')):
        run = runs.get(plant, ctrl, deg)
        if run['status'] == 'no equilibrium':
            ax.text(0.5, 0.5, f'no equilibrium: {run["reason"]}', transform=ax.transAxes,
                    ha='center', wrap=True)
            curves[ctrl] = {'status': run['status'], 'reason': run['reason']}
            continue
        res, sc = run['result'], run['scores']
        z1 = res['z1'] * 1e6
        row: dict[str, Any] = {'status': run['status'], 'run': run['dir'],
                               'max_abs_um': float(np.max(np.abs(z1))),
                               'touchdown': res['touchdown']}
        if run['status'] == 'ok':
            row.update(std_um=float(sc['std'][0] * 1e6),
                       score_from_s=runs.score_params.settle_time)
            label = f'{LABELS[ctrl]}: std {row["std_um"]:.2f} µm'
        else:       # a touchdown: the run ended early; no std is given for it
            td = res['touchdown']
            label = f'{LABELS[ctrl]}: touchdown ({td["kind"]}, unit {td["unit"]})'
            ax.axvline(td['time'], color='r', ls='--')
        ax.plot(res['t'], z1, lw=0.6, color='C1' if ctrl == 'one-dof' else 'C0',
                label=label)
        ax.set_ylabel('z1 (µm)')
        ax.legend(loc='upper right', fontsize='small')
        curves[ctrl] = row
    axes[-1, 0].set_xlabel('time t (s)')
    _save(fig, path, f'Fig. {number}: gap displacement at sensor 1, tilt {deg:g}° '
          f'({PLANT_LABELS[plant]})')
    return {'tilt_deg': deg, 'plant': plant, 'curves': curves}


def _compare(runs: _Runs, plant: str, deg: float) -> dict[str, Any]:
    """Compare the loops' spectra at sensor 1 at ``deg``: resonances, dB, linear values."""
    cfg = cl.with_tilt(with_plant(runs.cfg, plant), math.radians(deg))
    sp = runs.score_params
    f_lin = np.arange(0.0, SPECTRUM_MAX_HZ + 1e-9, LINEAR_STEP_HZ)
    out: dict[str, Any] = {'tilt_deg': deg, 'plant': plant,
                           'linear_frequency_Hz': f_lin.tolist(), 'curves': {}}
    spectra = {}
    for ctrl in ('one-dof', 'modal-lqr'):
        run = runs.get(plant, ctrl, deg)
        if run['status'] != 'ok':       # no equilibrium, or a run cut short: no spectrum
            out['curves'][ctrl] = {'status': run['status'],
                                   'reason': run.get('reason', 'touchdown'),
                                   'run': run.get('dir')}
            continue
        res, sc = run['result'], run['scores']
        out['band_Hz'] = list(sc['band'])
        t = res['t']
        f, amp = cl.amplitude_spectrum(res['z1'][t >= sp.settle_time], res['sample_period'],
                                       sp.segment)
        spectra[ctrl] = (f, amp)
        keep = f <= SPECTRUM_MAX_HZ
        try:
            lin = cl.linear_amplitude_spectrum(cfg, ctrl, f_lin, sp.segment)
        except ValueError:          # an unstable linear loop: no stationary spectrum
            lin = np.full(f_lin.size, math.nan)
        lin_peak, lin_f, lin_local = _band_peak(f_lin, lin, sc['band'])
        out['curves'][ctrl] = {
            'status': run['status'], 'run': run['dir'],
            'frequency_Hz': f[keep].tolist(), 'amplitude_um': (amp[keep] * 1e6).tolist(),
            'linear_amplitude_um': (lin * 1e6).tolist(),
            'band_max_um': sc['peak'] * 1e6, 'band_max_frequency_Hz': sc['peak_frequency'],
            'resonance_um': sc['resonance'] * 1e6,
            'resonance_frequency_Hz': sc['resonance_frequency'],
            'resonance_kind': sc['resonance_kind'],
            'elastic_amplitude_um': sc['elastic_amplitude'] * 1e6,
            'linear_peak_um': lin_peak * 1e6, 'linear_peak_frequency_Hz': lin_f,
            'linear_peak_is_resonance': lin_local,
            'linear_model_elastic_frequency_Hz': sc['elastic_frequency'],
            'linear_model_elastic_damping': sc['elastic_damping'],
            'std_um': float(sc['std'][0] * 1e6), 'std_all_um': (sc['std'] * 1e6).tolist(),
        }
    c = out['curves']
    if len(spectra) == 2:
        b, m = c['one-dof'], c['modal-lqr']
        f_r = b['resonance_frequency_Hz']
        at = cl.spectrum_at(*spectra['modal-lqr'], f_r, sp.segment) * 1e6
        out['modal_lqr_at_resonance_um'] = at
        out['resonance_reduction_dB'] = _db(b['resonance_um'], at)
        out['band_max_reduction_dB'] = _db(b['band_max_um'], m['band_max_um'])
        out['elastic_amplitude_reduction_dB'] = _db(b['elastic_amplitude_um'],
                                                    m['elastic_amplitude_um'])
        out['linear_peak_reduction_dB'] = _db(b['linear_peak_um'], m['linear_peak_um'])
        out['std_ratio'] = m['std_um'] / b['std_um']
    return out


def _spectrum_figure(runs: _Runs, plant: str, deg: float, path: Path, number: int
                     ) -> dict[str, Any]:
    """Amplitude spectra at sensor 1: measured (Welch) and the linear loop's expectation."""
    out = _compare(runs, plant, deg)
    sp = runs.score_params
    fig, axes = _figure(1, height=4.2)
    ax = axes[0, 0]
    f_lin = np.array(out['linear_frequency_Hz'])
    for ctrl, color in (('one-dof', 'C1'), ('modal-lqr', 'C0')):
        row = out['curves'][ctrl]
        if row['status'] != 'ok':
            continue
        ax.plot(row['frequency_Hz'], row['amplitude_um'], color=color, lw=1.2,
                label=f'{LABELS[ctrl]}, measured')
        ax.plot(f_lin, row['linear_amplitude_um'], color=color, ls='--', lw=0.9,
                label=f'{LABELS[ctrl]}, linear loop (expected)')
        ax.plot(row['resonance_frequency_Hz'], row['resonance_um'], 'o', color=color)
    if 'band_Hz' in out:
        ax.axvspan(*out['band_Hz'], alpha=0.12, color='0.5', label='first elastic mode ±30 %')
    if 'resonance_reduction_dB' in out:
        b = out['curves']['one-dof']
        ax.text(0.98, 0.60, f'1-DOF resonance ({b["resonance_kind"]}) '
                f'{b["resonance_um"]:.2f} µm at {b["resonance_frequency_Hz"]:.1f} Hz: '
                f'{out["resonance_reduction_dB"]:.1f} dB above the modal LQR there',
                transform=ax.transAxes, ha='right', va='top', fontsize='small',
                bbox={'facecolor': 'white', 'alpha': 0.8, 'edgecolor': '0.8'})
    ax.set_xlim(0.0, SPECTRUM_MAX_HZ)
    ax.set_xlabel('frequency (Hz)')
    ax.set_ylabel('amplitude at sensor 1 (µm)')
    ax.legend(fontsize='small', loc='upper right')
    _save(fig, path, f'Fig. {number}: amplitude spectrum at sensor 1, tilt {deg:g}°\n'
          f'({PLANT_LABELS[plant]}; Welch, {sp.segment:g} s Hann segments)')
    return out


def _natural_angle(cfg: PlateConfig) -> float:
    s = cfg.sim
    return math.degrees(PlateModel(s.plate, s.units, s.magnet).natural_deflection_angle())


def _std_rows(runs: _Runs, plant: str, ctrl: str, tilts: tuple[float, ...]
              ) -> list[dict[str, Any]]:
    rows = []
    for deg in tilts:
        run = runs.get(plant, ctrl, deg)
        row: dict[str, Any] = {'tilt_deg': deg, 'status': run['status']}
        if run['status'] == 'ok':
            row['std_um'] = float(run['scores']['std'][0] * 1e6)
            row['run'] = run['dir']
        elif run['status'] == 'touchdown':
            row['touchdown'] = run['result']['touchdown']
            row['run'] = run['dir']
        else:
            row['reason'] = run['reason']
        rows.append(row)
    return rows


def _std_figure(runs: _Runs, plants: tuple[str, ...], tilts: tuple[float, ...], path: Path
                ) -> dict[str, Any]:
    """Std at sensor 1 against tilt, a panel per plant; no equilibrium and touchdowns marked."""
    natural = _natural_angle(runs.cfg)
    fig, axes = _figure(1, len(plants), width=6.5 * len(plants), height=4.0, sharex=True)
    by_plant: dict[str, dict[str, list[dict[str, Any]]]] = {}
    for ax, plant in zip(axes[0], plants):
        curves = {ctrl: _std_rows(runs, plant, ctrl, tilts) for ctrl in ('one-dof', 'modal-lqr')}
        for (ctrl, rows), color, marker in zip(curves.items(), ('C1', 'C0'), ('s', 'o')):
            ok = [r for r in rows if r['status'] == 'ok']
            ax.plot([r['tilt_deg'] for r in ok], [r['std_um'] for r in ok], marker=marker,
                    color=color, label=LABELS[ctrl])
            for r in rows:
                if r['status'] == 'touchdown':
                    ax.plot(r['tilt_deg'], 0.0, 'x', color=color, ms=10, mew=2,
                            label=f'{LABELS[ctrl]}: touchdown at {r["tilt_deg"]:g}°')
        none = sorted({r['tilt_deg'] for rows in curves.values() for r in rows
                       if r['status'] == 'no equilibrium'})
        for i, deg in enumerate(none):
            ax.axvspan(deg - 0.25, deg + 0.25, color='0.8', hatch='//',
                       label='no equilibrium' if i == 0 else None)
            ax.text(deg, 0.5, 'no\nequilibrium', transform=ax.get_xaxis_transform(),
                    ha='center', fontsize='small')
        ax.axvline(natural, color='k', ls=':', lw=1.0,
                   label=f'natural deflection angle {natural:.2f}°')
        ax.set_ylim(bottom=0.0)
        ax.set_xlabel('magnet tilt θ (deg)')
        ax.set_ylabel('std of z1 (µm)')
        ax.set_title(PLANT_LABELS[plant], fontsize='medium')
        ax.legend(fontsize='small', loc='upper left')
        by_plant[plant] = curves
    _save(fig, path, 'Fig. 9: displacement std at sensor 1 against tilt')
    return {'tilts_deg': list(tilts), 'natural_deflection_angle_deg': natural,
            'score_from_s': runs.score_params.settle_time, 'plant': plants[0],
            'curves': by_plant[plants[0]], 'plants': by_plant}


def _x_bending(model: ModalPlant) -> float:
    """Frequency (Hz) of the simulated mode most like X3 Y1 (NaN if none is simulated)."""
    if not isinstance(model, ShellPlateModel):
        return math.nan
    pos = [(i + 1, j + 1) for i, j in model.shell.index].index((3, 1))
    col = int(np.argmax(np.abs(model.basis[pos, 3:]))) + 3
    return float(model.frequencies[col])


def _plant_at(cfg: PlateConfig, kind: str, deg: float) -> ModalPlant | str:
    try:
        return plant_model(cl.with_tilt(with_plant(cfg, kind), math.radians(deg)).sim)
    except ModelError as exc:
        return str(exc)


def _modal_figure(cfg: PlateConfig, tilts: tuple[float, ...], path: Path) -> dict[str, Any]:
    """Free bent-plate frequencies against tilt: shell, linear plate, five-mode model."""
    fig, axes = _figure(1, height=4.6, width=9.0)
    ax = axes[0, 0]
    out: dict[str, Any] = {'tilts_deg': list(tilts)}
    for kind, color in (('shell', 'C0'), ('kirchhoff', '0.6')):
        rows = []
        for deg in tilts:
            m = _plant_at(cfg, kind, deg)
            if isinstance(m, str):
                rows.append({'tilt_deg': deg, 'status': 'no equilibrium', 'reason': m})
                continue
            assert isinstance(m, ShellPlateModel)
            f = m.all_frequencies[:FREQUENCIES_DRAWN]
            rows.append({'tilt_deg': deg, 'status': 'ok', 'frequencies_Hz': f.tolist(),
                         'x_bending_Hz': _x_bending(m), 'buckled': m.held.buckled})
        ok = [r for r in rows if r['status'] == 'ok']
        freq = np.array([r['frequencies_Hz'] for r in ok])
        x = [r['tilt_deg'] for r in ok]
        for k in range(freq.shape[1]):
            ax.plot(x, freq[:, k], color=color, lw=1.0 if kind == 'shell' else 0.8,
                    ls='-' if kind == 'shell' else '--',
                    label=PLANT_LABELS[kind] if k == 0 else None)
        ax.plot(x, [r['x_bending_Hz'] for r in ok], color=color, marker='o', ms=4, lw=2.0,
                label=f'{PLANT_LABELS[kind]}: first x-bending mode (X3 Y1)')
        for r in rows:
            if r['status'] != 'ok' or r['buckled']:
                ax.axvline(r['tilt_deg'], color='r', lw=0.8, alpha=0.5)
        out[kind] = rows
    seed = PlateModel(cfg.sim.plate, cfg.sim.units, cfg.sim.magnet).modes.frequencies[3:]
    for k, f in enumerate(seed):
        ax.axhline(f, color='C3', ls=':', label=PLANT_LABELS['five-mode'] if k == 0 else None)
    out['five-mode'] = seed.tolist()
    ax.axhline(0.0, color='k', lw=0.6)
    ax.set_xlabel('magnet tilt θ (deg)')
    ax.set_ylabel('free bent-plate frequency (Hz; negative: unstable alone)')
    ax.set_ylim(-10.0, 30.0)
    ax.legend(fontsize='x-small', loc='upper left', ncol=2)
    _save(fig, path, 'Modal frequencies of the bent free plate against tilt\n'
          '(red: the symmetric shape buckles when held; the plate takes another)')
    return out


def _tilt_effects(runs: _Runs, tilts: tuple[float, ...], sim_tilts: tuple[float, ...],
                  path: Path) -> dict[str, Any]:
    """Which effect of the tilt wins: forces, stiffening, held stiffness, linear std."""
    cfg0 = runs.cfg
    natural = _natural_angle(cfg0)
    kinds = ('five-mode', 'kirchhoff', 'shell')
    rows: list[dict[str, Any]] = []
    for deg in tilts:
        row: dict[str, Any] = {'tilt_deg': deg, 'force_N': {}, 'linear_std_um': {},
                               'x_bending_Hz': {}}
        for kind in kinds:
            m = _plant_at(cfg0, kind, deg)
            if isinstance(m, str):
                row['force_N'][kind] = None
                row['linear_std_um'][kind] = dict.fromkeys(cl.CONTROLLERS)
                row.setdefault('reason', {})[kind] = m
                continue
            row['force_N'][kind] = m.op.force.tolist()
            row['x_bending_Hz'][kind] = _x_bending(m)
            if isinstance(m, ShellPlateModel) and kind == 'shell':
                row['held_stiffness_N_per_m'] = m.held.held_stiffness
                row['lowest_frequency_Hz'] = float(m.all_frequencies[0])
            cfg = cl.with_tilt(with_plant(cfg0, kind), math.radians(deg))
            std: dict[str, float | None] = {}
            for ctrl in cl.CONTROLLERS:
                try:
                    std[ctrl] = float(cl.linear_gap_std(cfg, ctrl)[0] * 1e6)
                except ValueError:          # unstable linear loop: no stationary std
                    std[ctrl] = None
            row['linear_std_um'][kind] = std
        rows.append(row)
    fig, axes = _figure(1, 3, width=15.0, height=4.4, sharex=True)
    ax_f, ax_k, ax_s = axes[0]
    x = [r['tilt_deg'] for r in rows]

    def series(get: Any) -> list[float]:
        out = []
        for r in rows:
            try:
                v = get(r)
            except (KeyError, TypeError):
                v = None
            out.append(math.nan if v is None else float(v))
        return out

    for kind, ls in (('five-mode', ':'), ('shell', '-')):
        ax_f.plot(x, series(lambda r: r['force_N'][kind][4]), color='C3', ls=ls,
                  label=f'centre unit 5, {PLANT_LABELS[kind]}')
        ax_f.plot(x, series(lambda r: r['force_N'][kind][0]), color='C2', ls=ls,
                  label=f'corner unit 1, {PLANT_LABELS[kind]}')
    ax_f.set_ylabel('static force along the unit axis (N)')
    ax_f.set_title('the bend unloads the centre unit', fontsize='medium')
    ax_k.plot(x, series(lambda r: r['x_bending_Hz']['shell']), color='C0', marker='o',
              ms=3, label='first x-bending mode, shell')
    ax_k.plot(x, series(lambda r: r['x_bending_Hz']['kirchhoff']), color='0.5', ls='--',
              label='first x-bending mode, linear plate')
    ax_k.plot(x, series(lambda r: r['lowest_frequency_Hz']), color='C4',
              label='lowest bent free-plate mode, shell (< 0: unstable alone)')
    ax_k.set_ylabel('frequency (Hz)')
    twin = ax_k.twinx()
    twin.plot(x, series(lambda r: r['held_stiffness_N_per_m']), color='k', lw=0.8, ls='-.',
              label='held stiffness, shell (N/m; < 0: buckles)')
    twin.set_ylabel('smallest stiffness with the units held (N/m)')
    twin.axhline(0.0, color='k', lw=0.5)
    twin.legend(fontsize='x-small', loc='lower right')
    ax_k.set_title('the bend stiffens x-bending and stabilises the held plate',
                   fontsize='medium')
    simulated = {kind: {ctrl: [{'tilt_deg': d, 'std_um': float(run['scores']['std'][0] * 1e6)}
                               for d in sim_tilts
                               for run in (runs.get(kind, ctrl, d),) if run['status'] == 'ok']
                        for ctrl in cl.CONTROLLERS} for kind in ('shell', 'five-mode')}
    for kind, ls in (('five-mode', ':'), ('kirchhoff', '--'), ('shell', '-')):
        for ctrl, color, marker in (('one-dof', 'C1', 's'), ('modal-lqr', 'C0', 'o')):
            ax_s.plot(x, series(lambda r: r['linear_std_um'][kind][ctrl]), color=color,
                      ls=ls, label=f'{LABELS[ctrl]}, {PLANT_LABELS[kind]}')
            for p in simulated.get(kind, {}).get(ctrl, []):
                ax_s.plot(p['tilt_deg'], p['std_um'], marker, color=color, ms=5,
                          mfc='none' if kind == 'five-mode' else color)
    ax_s.set_yscale('log')
    ax_s.set_ylabel('std of z1 (µm): linear loop (lines), simulated (markers)')
    ax_s.set_title('std at sensor 1 on each plant', fontsize='medium')
    for ax in (ax_f, ax_k, ax_s):
        ax.axvline(natural, color='k', ls=':', lw=1.0)
        ax.set_xlabel('magnet tilt θ (deg)')
        ax.legend(fontsize='x-small', loc='upper left')
    _save(fig, path, 'What the tilt does: unloading, stiffening, stability '
          f'(natural deflection angle {natural:.2f}°, dotted)')
    return {'natural_deflection_angle_deg': natural, 'by_tilt': rows,
            'simulated_std_um': simulated,
            'max_frequency_sweep': _cutoffs(cfg0, CUTOFFS_HZ, CUTOFF_TILTS_DEG)}


def _cutoffs(cfg: PlateConfig, cutoffs: tuple[float, ...], tilts: tuple[float, ...]
             ) -> list[dict[str, Any]]:
    """
    Sweep the shell plant's simulated-mode limit: each loop's std, or its instability.

    Per limit and tilt, both loops' stationary std at sensor 1 (µm) or, for an unstable
    loop, its fastest-growing pole (growth rate 1/s, frequency Hz).
    """
    rows = []
    for fmax, deg in itertools.product(cutoffs, tilts):
        c = cl.with_tilt(with_plant(cfg, 'shell'), math.radians(deg))
        c = PlateConfig(sim=replace_flat(c.sim, {'model.max_frequency': fmax}),
                        modal_lqr=c.modal_lqr, one_dof=c.one_dof)
        row: dict[str, Any] = {'max_frequency_Hz': fmax, 'tilt_deg': deg}
        try:
            row['modes'] = plant_model(c.sim).count
        except ModelError as exc:
            rows.append({**row, 'reason': str(exc)})
            continue
        for ctrl in cl.CONTROLLERS:
            loop = cl.linear_closed_loop(c, ctrl)
            modes = cl.closed_loop_modes(c, ctrl, loop)
            if modes['stable']:
                row[ctrl] = {'std_um': float(cl.linear_gap_std(c, ctrl, loop)[0] * 1e6)}
            else:
                p = modes['poles'][int(np.argmax(modes['poles'].real))]
                row[ctrl] = {'unstable_growth_per_s': float(p.real),
                             'unstable_frequency_Hz': float(abs(p.imag) / (2 * math.pi))}
        rows.append(row)
    return rows


def _design_case(cfg: PlateConfig, changes: dict[str, float], tilts: tuple[float, ...],
                 one_dof_std: dict[float, float | None]) -> dict[str, Any]:
    """Evaluate one modal LQR design (``changes`` to ``cfg.modal_lqr``) on linear loops."""
    ctrl_cfg = replace_flat(cfg.modal_lqr, changes)
    std: dict[str, float | None] = {}
    unstable = []
    for deg in tilts:
        c = cl.with_tilt(PlateConfig(sim=cfg.sim, modal_lqr=ctrl_cfg, one_dof=cfg.one_dof),
                         math.radians(deg))
        loop = cl.linear_closed_loop(c, 'modal-lqr')
        modes = cl.closed_loop_modes(c, 'modal-lqr', loop)
        if modes['stable']:
            std[f'{deg:g}'] = float(cl.linear_gap_std(c, 'modal-lqr', loop)[0] * 1e6)
            continue
        std[f'{deg:g}'] = None
        p = modes['poles'][int(np.argmax(modes['poles'].real))]
        unstable.append({'tilt_deg': deg, 'growth_per_s': float(p.real),
                         'frequency_Hz': float(abs(p.imag) / (2 * math.pi))})
    row: dict[str, Any] = {'changes': changes, 'std_um': std, 'unstable': unstable,
                           'stable_at_every_tilt': not unstable}
    if not unstable:
        val = {k: float(v) for k, v in std.items() if v is not None}
        row['below_one_dof_at_every_tilt'] = all(
            (base := one_dof_std[d]) is not None and val[f'{d:g}'] < base for d in tilts)
        fig9 = [d for d in tilts if d in STD_TILTS_DEG]
        row['min_std_tilt_deg'] = min(fig9, key=lambda d: val[f'{d:g}'])
        if 0.0 in tilts and 7.0 in tilts:
            row['std7_over_std0'] = val['7'] / val['0']
    return row


def _held_std(cfg: PlateConfig, changes: dict[str, float]) -> dict[str, float | None]:
    """Return the std at sensor 1 (um) with cl.HELD_PROBABILITY of commands held, by tilt."""
    c = PlateConfig(sim=cfg.sim, modal_lqr=replace_flat(cfg.modal_lqr, changes),
                    one_dof=cfg.one_dof)
    out: dict[str, float | None] = {}
    for deg in HELD_TILTS_DEG:
        try:
            out[f'{deg:g}'] = float(cl.linear_held_gap_std(
                cl.with_tilt(c, math.radians(deg)), 'modal-lqr', cl.HELD_PROBABILITY)[0] * 1e6)
        except ValueError:          # not mean-square stable
            out[f'{deg:g}'] = None
    return out


def _modal_lqr_design(cfg: PlateConfig) -> dict[str, Any]:
    """
    Sweep the modal LQR's design levers on the shell plant's linear loops.

    The shipped 1-DOF loop for reference; the grid of q, q_s and the observer's design
    force noise (the shipped gap and voltage noise); single changes from the 1-DOF's
    weights and noise levels; the shipped design at each of :data:`DESIGN_CUTOFFS_HZ`;
    its std with cl.HELD_PROBABILITY of the commands held, and the same with the sensors'
    noise levels in its observer (:func:`.closed_loop.sensor_noise_observer`).
    """
    shell = with_plant(cfg, 'shell')
    tilts = DESIGN_TILTS_DEG
    one: dict[float, float | None] = {}
    for deg in tilts:
        try:
            one[deg] = float(cl.linear_gap_std(cl.with_tilt(shell, math.radians(deg)),
                                               'one-dof')[0] * 1e6)
        except ValueError:          # unstable linear loop
            one[deg] = None
    obs = shell.one_dof.observer
    one_dof_design = {'lqr.q': shell.one_dof.lqr.q, 'lqr.q_s': shell.one_dof.lqr.q_s,
                      'observer.force_std': obs.force_std, 'observer.gap_std': obs.gap_std,
                      'observer.voltage_std': obs.voltage_std,
                      'observer.current_std': obs.current_std}
    sensor_noise = cl.sensor_noise_observer(shell)
    grid = [_design_case(shell, {'lqr.q': q, 'lqr.q_s': q_s, 'observer.force_std': f},
                         tilts, one)
            for q, q_s, f in itertools.product(DESIGN_Q, DESIGN_Q_S, DESIGN_FORCE_STD)]
    levers = [_design_case(shell, {**one_dof_design, **lever}, tilts, one)
              for lever in DESIGN_LEVERS]
    shipped = []
    for fmax in DESIGN_CUTOFFS_HZ:
        c = PlateConfig(sim=replace_flat(shell.sim, {'model.max_frequency': fmax}),
                        modal_lqr=shell.modal_lqr, one_dof=shell.one_dof)
        shipped.append({'max_frequency_Hz': fmax, **_design_case(c, {}, tilts, one)})
    return {'tilts_deg': list(tilts), 'one_dof_std_um': {f'{d:g}': v for d, v in one.items()},
            'one_dof_design': one_dof_design,
            'shipped': {'lqr.q': shell.modal_lqr.lqr.q, 'lqr.q_s': shell.modal_lqr.lqr.q_s,
                        'observer.force_std': shell.modal_lqr.observer.force_std,
                        'observer.gap_std': shell.modal_lqr.observer.gap_std,
                        'observer.voltage_std': shell.modal_lqr.observer.voltage_std,
                        'by_max_frequency': shipped,
                        'held_probability': cl.HELD_PROBABILITY,
                        'held_std_um': _held_std(shell, {}),
                        'sensor_noise_observer': {
                            'changes': sensor_noise,
                            'held_std_um': _held_std(shell, sensor_noise)}},
            'grid': grid, 'levers': levers}


def _with_weights(cfg: PlateConfig, q: float, q_s: float) -> PlateConfig:
    change = {'lqr.q': q, 'lqr.q_s': q_s}
    return PlateConfig(sim=cfg.sim, modal_lqr=replace_flat(cfg.modal_lqr, change),
                       one_dof=replace_flat(cfg.one_dof, change))


def _linear_case(cfg: PlateConfig, band: tuple[float, float], segment: float
                 ) -> dict[str, Any]:
    """Both loops' elastic mode and linear spectrum peak in ``band`` at ``cfg``'s tilt."""
    f = np.arange(band[0], band[1] + 1e-9, LINEAR_STEP_HZ)
    out: dict[str, Any] = {}
    for ctrl in cl.CONTROLLERS:
        loop = cl.linear_closed_loop(cfg, ctrl)
        modes = cl.closed_loop_modes(cfg, ctrl, loop)
        row = {'elastic_frequency_Hz': modes['elastic_frequency'],
               'elastic_damping': modes['elastic_damping'], 'stable': modes['stable']}
        if modes['stable']:
            amp = cl.linear_amplitude_spectrum(cfg, ctrl, f, segment, loop=loop)
            peak, fp, local = _band_peak(f, amp, band)
            row.update(linear_peak_um=peak * 1e6, linear_peak_frequency_Hz=fp,
                       linear_peak_is_resonance=local)
        out[ctrl] = row
    if all(out[c]['stable'] for c in cl.CONTROLLERS):
        out['linear_peak_reduction_dB'] = _db(out['one-dof']['linear_peak_um'],
                                              out['modal-lqr']['linear_peak_um'])
    return out


def _bending_stiffness(model: PlateModel) -> tuple[float, float]:
    """Return the bending coordinate's own stiffness and the magnets' negative one (N/m)."""
    op = model.op
    phic = op.cos_tilt[:, None] * model.phi
    j = cl.elastic_mode_index(model)
    return (float(model.modes.stiffness[j, j]),
            float((phic.T @ (op.k_z[:, None] * phic))[j, j]))


def _elastic_figure(runs: _Runs, tilts: tuple[float, ...], path: Path,
                    sweep_q: tuple[float, ...], sweep_q_s: tuple[float, ...]
                    ) -> dict[str, Any]:
    """
    Closed-loop elastic mode against tilt and weights; design against dynamic masses.

    All on the five-mode model, the controllers' own: why the 1-DOF baseline resonates
    only on the bent plate (what each 1-DOF loop is designed for against the mass its
    unit drives).
    """
    cfg0 = with_plant(runs.cfg, 'five-mode')
    s = cfg0.sim
    model0 = PlateModel(s.plate, s.units, s.magnet)
    f_el = float(model0.modes.modal_frequencies[cl.elastic_mode_index(model0)])
    sp = runs.score_params
    band = (f_el * (1.0 - sp.band), f_el * (1.0 + sp.band))
    fig, axes = _figure(1, 3, width=14.0, height=4.2, sharex=False)
    ax_t, ax_w, ax_m = axes[0]
    by_tilt: list[dict[str, Any]] = []
    for deg in tilts:
        cfg = cl.with_tilt(cfg0, math.radians(deg))
        try:
            model = PlateModel(cfg.sim.plate, cfg.sim.units, cfg.sim.magnet)
        except ModelError as exc:
            by_tilt.append({'tilt_deg': deg, 'status': 'no equilibrium', 'reason': str(exc)})
            continue
        design, dynamic = unit_masses(model)
        plate_k, magnet_k = _bending_stiffness(model)
        row = {'tilt_deg': deg, 'status': 'ok', **_linear_case(cfg, band, sp.segment),
               'design_mass_kg': design.tolist(), 'dynamic_mass_kg': dynamic.tolist(),
               'static_force_N': model.op.force.tolist(),
               'bending_plate_stiffness_N_per_m': plate_k,
               'bending_magnet_stiffness_N_per_m': magnet_k}
        by_tilt.append(row)
    ok = [r for r in by_tilt if r['status'] == 'ok']
    for ctrl, color, marker in (('one-dof', 'C1', 's'), ('modal-lqr', 'C0', 'o')):
        x: list[float] | np.ndarray = [r['tilt_deg'] for r in ok]
        zeta = [r[ctrl]['elastic_damping'] for r in ok]
        ax_t.plot(x, zeta, marker=marker, color=color, label=LABELS[ctrl])
        for r in ok:
            ax_t.annotate(f'{r[ctrl]["elastic_frequency_Hz"]:.1f} Hz',
                          (r['tilt_deg'], r[ctrl]['elastic_damping']), fontsize='x-small',
                          textcoords='offset points', xytext=(4, 4), color=color)
    for r in by_tilt:
        if r['status'] != 'ok':
            ax_t.axvspan(r['tilt_deg'] - 0.25, r['tilt_deg'] + 0.25, color='0.8',
                         hatch='//', label='no equilibrium')
    ax_t.set_xlabel('magnet tilt θ (deg)')
    ax_t.set_ylabel('damping ratio of the first elastic mode')
    ax_t.set_ylim(0.0, 1.0)
    ax_t.set_title('closed-loop elastic mode (shipped weights)', fontsize='medium')
    ax_t.legend(fontsize='small')
    # weight sweep at the compare tilts: 1-DOF elastic damping against q
    sweep = []
    sweep_tilts = [d for d in COMPARE_TILTS_DEG
                   if any(r['tilt_deg'] == d and r['status'] == 'ok' for r in by_tilt)]
    for deg, q_s, q in itertools.product(sweep_tilts, sweep_q_s, sweep_q):
        cfg = _with_weights(cl.with_tilt(cfg0, math.radians(deg)), q, q_s)
        sweep.append({'tilt_deg': deg, 'q': q, 'q_s': q_s,
                      **_linear_case(cfg, band, sp.segment)})
    for (deg, q_s), ls in zip(itertools.product(sweep_tilts, sweep_q_s),
                              itertools.cycle(('-', '--', ':'))):
        rows = [r for r in sweep if r['tilt_deg'] == deg and r['q_s'] == q_s]
        ax_w.semilogx([r['q'] for r in rows], [r['one-dof']['elastic_damping'] for r in rows],
                      ls=ls, marker='s', color='C1' if deg == 0.0 else 'C3',
                      label=f'1-DOF, tilt {deg:g}°, q_s = {q_s:g}')
    ax_w.axvline(cfg0.one_dof.lqr.q, color='k', ls=':', lw=1.0, label='shipped q')
    ax_w.set_xlabel('displacement weight q (1/m²)')
    ax_w.set_ylabel('1-DOF damping ratio of the first elastic mode')
    ax_w.set_ylim(0.0, 1.35)
    ax_w.set_title('weights (same for both loops)', fontsize='medium')
    ax_w.legend(fontsize='x-small', ncol=2, loc='upper center')
    # design against dynamic mass per unit
    width = 0.8 / max(len(ok), 1)
    units = np.arange(1, 6)
    for i, r in enumerate(ok):
        x = units - 0.4 + width * (i + 0.5)
        ax_m.bar(x, r['design_mass_kg'], width * 0.9, color=f'C{i + 4}', alpha=0.8,
                 label=f'1-DOF design mass, tilt {r["tilt_deg"]:g}°')
        ax_m.plot(x, r['dynamic_mass_kg'], 'k_', ms=12, mew=2,
                  label='driving-point mass of the plate' if i == 0 else None)
    ax_m.set_xticks(units)
    ax_m.set_xlabel('unit (5 = centre)')
    ax_m.set_ylabel('mass (kg)')
    ax_m.set_title('what each 1-DOF loop assumes vs drives', fontsize='medium')
    ax_m.legend(fontsize='x-small')
    _save(fig, path, "First elastic mode of the linear closed loops (seed's five modes)")
    return {'band_Hz': list(band), 'free_elastic_frequency_Hz': f_el, 'by_tilt': by_tilt,
            'weights': {'q': list(sweep_q), 'q_s': list(sweep_q_s),
                        'q_i': cfg0.one_dof.lqr.q_i, 'r': cfg0.one_dof.lqr.r,
                        'cases': sweep}}


def _summary(runs: _Runs, plants: tuple[str, ...]) -> dict[str, Any]:
    """Collect the README's rows: per plant and compare tilt, std, resonance and its dB."""
    out: dict[str, Any] = {}
    for plant in plants:
        out[plant] = {}
        for deg in COMPARE_TILTS_DEG:
            c = _compare(runs, plant, deg)
            row: dict[str, Any] = {k: c.get(k) for k in (
                'resonance_reduction_dB', 'band_max_reduction_dB',
                'linear_peak_reduction_dB', 'modal_lqr_at_resonance_um', 'std_ratio')}
            for ctrl, r in c['curves'].items():
                row[ctrl] = {k: r.get(k) for k in (
                    'status', 'std_um', 'std_all_um', 'resonance_um', 'resonance_frequency_Hz',
                    'resonance_kind', 'band_max_um', 'band_max_frequency_Hz',
                    'linear_model_elastic_frequency_Hz', 'linear_model_elastic_damping')}
            out[plant][_tilt_key(deg)] = row
    return out


def make_plate_figures(cfg: PlateConfig, out_dir: Path, *, duration: float = 20.0,
                       score_params: ScoreParams | None = None,
                       sweep_q: tuple[float, ...] | None = None,
                       sweep_q_s: tuple[float, ...] | None = None) -> dict[str, dict]:
    """
    Regenerate the plate paper's Figs. 5-9 (core engine) and the evidence.

    Writes ``out_dir/<name>.png`` for every name in :data:`FIGURES`,
    ``out_dir/runs/<plant>/<controller>_tilt<deg>/`` (timeseries.csv, report.json,
    run.png) for every run, and ``out_dir/figures.json`` (the returned dict, strict JSON).

    :param cfg: parameters of every node (plants, tilts and weights change on copies);
        ``cfg.sim.model`` is the plant of Figs. 5-8, Fig. 9 adds the five-mode plant.
    :param out_dir: output folder (created).
    :param duration: simulated seconds of each run; the scores skip the first
        ``score_params.settle_time`` seconds.
    :param score_params: how runs are scored (default :class:`ScoreParams`).
    :param sweep_q: the q weights of the elastic-mode figure's weight grid (default
        :data:`SWEEP_Q`; both loops get the same weights, q_i and r stay those of
        ``cfg``).
    :param sweep_q_s: the q_s weights of that grid (default :data:`SWEEP_Q_S`).

    :return: ``{'settings': {...}, 'summary': {...}, name: {'path': str, ...}}``:
        displacements and amplitudes in µm, frequencies in Hz, tilts in deg; a run is
        ``status`` 'ok', 'touchdown' or 'no equilibrium' (with ``reason``), and only
        'ok' runs carry a std.

    :raises ValueError: ``duration`` is not finite, or leaves less than one spectrum
        segment after the settle time.
    """
    sp = score_params if score_params is not None else ScoreParams()
    if not (math.isfinite(duration) and duration >= sp.settle_time + sp.segment
            and duration <= 3600.0):
        raise ValueError(f'duration={duration!r} s must be finite, at most 3600 s and at '
                         f'least settle_time + segment = {sp.settle_time + sp.segment:g} s')
    sweep_q = SWEEP_Q if sweep_q is None else tuple(sweep_q)
    sweep_q_s = SWEEP_Q_S if sweep_q_s is None else tuple(sweep_q_s)
    for name, grid in (('sweep_q', sweep_q), ('sweep_q_s', sweep_q_s)):
        if not grid or not all(math.isfinite(v) and v > 0.0 for v in grid):
            raise ValueError(f'{name}={grid!r} must be a non-empty list of positive weights')
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    runs = _Runs(cfg, duration, out_dir, sp)
    plant = cfg.sim.model.kind
    plants = tuple(dict.fromkeys((plant, 'five-mode')))
    tilts = tuple(sorted(set(STD_TILTS_DEG) | set(COMPARE_TILTS_DEG)))
    result: dict[str, dict] = {}
    numbers = iter((5, 6, 7, 8))
    for deg in COMPARE_TILTS_DEG:
        t_num, s_num = next(numbers), next(numbers)
        key = f'{deg:g}'
        name = f'fig{t_num:02d}_time_tilt{key}'
        result[name] = {'path': str(out_dir / f'{name}.png'),
                        **_time_figure(runs, plant, deg, out_dir / f'{name}.png', t_num)}
        name = f'fig{s_num:02d}_spectrum_tilt{key}'
        result[name] = {'path': str(out_dir / f'{name}.png'),
                        **_spectrum_figure(runs, plant, deg, out_dir / f'{name}.png', s_num)}
    name = 'fig09_std_vs_tilt'
    result[name] = {'path': str(out_dir / f'{name}.png'),
                    **_std_figure(runs, plants, STD_TILTS_DEG, out_dir / f'{name}.png')}
    name = 'modal_frequencies'
    result[name] = {'path': str(out_dir / f'{name}.png'),
                    **_modal_figure(cfg, GRID_TILTS_DEG, out_dir / f'{name}.png')}
    name = 'tilt_effects'
    result[name] = {'path': str(out_dir / f'{name}.png'),
                    **_tilt_effects(runs, GRID_TILTS_DEG, STD_TILTS_DEG,
                                    out_dir / f'{name}.png')}
    name = 'elastic_mode'
    result[name] = {'path': str(out_dir / f'{name}.png'),
                    **_elastic_figure(runs, tilts, out_dir / f'{name}.png', tuple(sweep_q),
                                      tuple(sweep_q_s))}
    result['modal_lqr_design'] = _modal_lqr_design(cfg)
    s = cfg.sim
    result = {'settings': {
        'engine': 'core', 'plant': plant, 'plants': list(plants),
        'plant_model': {'kind': s.model.kind, 'modes_x': s.model.modes_x,
                        'modes_y': s.model.modes_y, 'max_frequency_Hz': s.model.max_frequency},
        'duration_s': duration, 'settle_time_s': sp.settle_time,
        'segment_s': sp.segment, 'band_fraction': sp.band,
        'disturbance_force_std_N': s.disturbance.force_std,
        'disturbance_point_m': [s.disturbance.x, s.disturbance.y],
        'disturbance_seed': s.disturbance.seed, 'sensor_seed': s.sensor.seed,
        'lqr': {ctrl: {'q': c.lqr.q, 'q_s': c.lqr.q_s, 'q_i': c.lqr.q_i, 'r': c.lqr.r}
                for ctrl, c in (('modal-lqr', cfg.modal_lqr), ('one-dof', cfg.one_dof))},
        'observer': {ctrl: {'force_std_N': c.observer.force_std,
                            'voltage_std_V': c.observer.voltage_std,
                            'gap_std_m': c.observer.gap_std,
                            'current_std_A': c.observer.current_std}
                     for ctrl, c in (('modal-lqr', cfg.modal_lqr), ('one-dof', cfg.one_dof))}},
              'summary': _summary(runs, plants), **result}
    result = json_safe(result)
    (out_dir / 'figures.json').write_text(json.dumps(result, indent=2, allow_nan=False)
                                          + '\n')
    return result

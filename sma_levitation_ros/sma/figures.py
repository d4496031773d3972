# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Plots of SMA arm runs and the paper's figures regenerated in simulation.

:func:`plot_timeseries` draws one closed-loop log (angle, stress, temperature, voltage).
:func:`make_paper_figures` re-runs the experiments behind Figs. 2 and 4-16 of the seed
paper (docs/sma_model.md, "What the paper shows") and writes one PNG per figure plus
``figures.json`` with each figure's key numbers (step metrics, RMS tracking errors,
peak wire temperatures).

Matplotlib is imported lazily and only through its object-oriented API with the Agg
canvas: importing this module neither needs a display nor changes the global backend.
Core module: no rclpy.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
from pathlib import Path
from typing import Any, Callable, NamedTuple, Sequence

import numpy as np

from .closed_loop import simulate
from .config import SmaConfig
from .plant import SmaArmPlant
from .report import step_segments, tracking_errors, tracking_from
from ..control import setpoints
from ..control.metrics import json_safe, rms_error
from ..params import replace_flat
from ..plotting import figure as _figure, save as _save

__all__ = ['FIGURES', 'plot_timeseries', 'make_paper_figures']

# Experiment definitions (the paper's, or chosen where the seed lost them). Durations
# are those at duration_scale = 1.
STEP_DURATION = 10.0            # s, regulation runs and parameter sweeps
TRACK_DURATION = 20.0           # s, step sequences and sinusoids
RAMP_DURATION = 10.0            # s
OPEN_LOOP_DURATION = 12.0       # s, never scaled: the transformation needs ~5 s to start
OPEN_LOOP_VOLTAGES = (7.0, 7.2)  # V (Fig. 4)
COMPARE_DEG = 45.0              # set-point of Figs. 5, 7, 13-16
REGULATION_DEG = (20.0, 30.0, 40.0, 50.0, 60.0)   # Fig. 6
LAMBDAS = (1.0, 2.0, 3.0)       # 1/s (Fig. 13)
GAINS_MNM = (0.4, 1.0, 5.0, 10.0)   # mN m (Fig. 14)
SWEEP_LAMBDA = 3.0              # 1/s: lambda of Figs. 14-16
SWEEP_GAIN = 10e-3              # N m: K of Figs. 13, 15, 16
# Fig. 14 uses a thin boundary layer: the K trend shows only where K sat(s/Phi) is not
# already linear (K lambda / Phi must also exceed the load-torque slope past the stress
# maximum, about 0.014 N m/rad at 45 deg, or the arm runs away).
SWEEP_GAIN_PHI = 0.05           # rad/s: Phi of Fig. 14
INERTIA_FACTORS = (1.0, 2.0, 0.5)   # controller I_e / true I_e (Fig. 15)
DAMPING_FACTORS = (1.0, 0.5, 1.2)   # controller c / true c (Fig. 16)
DOWN_RAMP_DELAY = 3.0           # s: hold 50 deg before the down ramp starts

Data = dict[str, np.ndarray]


# ------------------------------------------------------------------ plotting basics


def _has(data: Data, key: str) -> bool:
    return key in data and bool(np.any(np.isfinite(np.asarray(data[key], dtype=float))))


def _deg(x: np.ndarray) -> np.ndarray:
    return np.degrees(np.asarray(x, dtype=float))


def _mpa(x: np.ndarray | float) -> np.ndarray:
    return np.asarray(x, dtype=float) * 1e-6


def _legend(ax: Any, **kw: Any) -> None:
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize='small', **kw)


def plot_timeseries(data: dict[str, np.ndarray], path: str | os.PathLike[str],
                    title: str = '') -> None:
    """
    Write a 4-panel PNG of one run: angle, stress, temperature, voltage.

    :param data: ``{column: array}`` as returned by :func:`..closed_loop.simulate` (SI
        units, degC); a missing or all-NaN column is left out (e.g. ``sigma_ref`` of
        the position PID).
    :param path: PNG file to write (its folder is created).
    :param title: figure title.
    """
    t = np.asarray(data['t'], dtype=float)
    fig, axes = _figure(4, height=2.0)
    # (y label, unit conversion, curves (column, label, line style))
    panels: tuple[tuple[str, Callable[[np.ndarray], np.ndarray],
                        tuple[tuple[str, str, str], ...]], ...] = (
        ('angle θ (deg)', _deg, (('theta', 'θ', '-'), ('theta_ref', 'θ_ref', '--'),
                                 ('theta_hat', 'θ̂ (EKF)', ':'))),
        ('stress σ (MPa)', _mpa, (('sigma', 'σ', '-'), ('sigma_hat', 'σ̂ (EKF)', ':'),
                                  ('sigma_ref', 'σ_ref', '--'))),
        ('temperature T (°C)', np.asarray, (('T', 'T', '-'), ('T_hat', 'T̂ (EKF)', ':'))),
        ('voltage V (V)', np.asarray, (('V', 'V applied', '-'),
                                       ('V_cmd', 'V commanded', ':'))),
    )
    for ax, (ylabel, conv, curves) in zip(axes[:, 0], panels):
        for key, label, style in curves:
            if _has(data, key):
                ax.plot(t, conv(data[key]), style, label=label, lw=1.0)
        ax.set_ylabel(ylabel)
        _legend(ax, loc='best')
    axes[-1, 0].set_xlabel('time t (s)')
    _save(fig, path, title)


# ------------------------------------------------------------------ run and score
class _Delayed(setpoints.Reference):
    """A reference held at its initial value for ``delay`` seconds, then played."""

    def __init__(self, base: setpoints.Reference, delay: float) -> None:
        self.base = base
        self.delay = float(delay)
        self.kind = base.kind
        self.spec = f'{base.spec}+{self.delay:g}s'

    def sample(self, t: float) -> tuple[float, float, float]:
        return self.base.sample(t - self.delay)

    def targets(self) -> list[float]:
        return self.base.targets()

    def segments(self, duration: float) -> list[tuple[float, float, float]]:
        d = self.delay
        return [(a + d, b + d, y) for a, b, y in self.base.segments(max(duration - d, 0.0))]

    def degrees(self) -> tuple[float, ...]:
        return self.base.degrees()


class _Case(NamedTuple):
    """One closed-loop curve of a figure."""

    key: str                   # ASCII name in figures.json
    label: str                 # legend text
    cfg: SmaConfig
    controller: str
    reference: setpoints.Reference
    duration: float            # s at duration_scale = 1


class _Runner:
    """Runs closed loops (memoised: figures share runs) and scores them."""

    def __init__(self, cfg: SmaConfig, duration_scale: float) -> None:
        if not (math.isfinite(duration_scale) and duration_scale > 0.0):
            raise ValueError(f'duration_scale={duration_scale!r} must be finite and > 0')
        self.cfg = cfg
        self.scale = duration_scale
        self.runs = 0
        self._cache: dict[tuple[Any, ...], Data] = {}

    def data(self, case: _Case) -> Data:
        duration = case.duration * self.scale
        key = (case.cfg, case.controller, case.reference.spec, duration)
        if key not in self._cache:
            self._cache[key] = simulate(case.cfg, case.reference, case.controller, duration)
            self.runs += 1
        return self._cache[key]

    def score(self, case: _Case) -> tuple[Data, dict[str, Any]]:
        """
        Run ``case`` and score it as :func:`..report.score_run` does.

        A step: its step metrics (:func:`..report.step_segments`); any other reference:
        its tracking errors (:func:`..report.tracking_errors`), the peak temperature and,
        for repeating steps, every step's metrics keyed ``'<t>s:<from>-><to>'`` (deg).
        """
        data = self.data(case)
        ref = case.reference
        duration = float(data['t'][-1])
        steps = step_segments(data, ref, duration)
        if ref.kind == 'step':
            return data, _step_numbers(steps[0])
        out: dict[str, Any] = {**tracking_errors(data, ref),
                               'peak_temperature_degC': float(np.max(data['T']))}
        if ref.kind == 'steps':
            out['steps'] = {f'{s["t_start"]:g}s:{s["from_deg"]:g}->{s["target_deg"]:g}':
                            _step_numbers(s) for s in steps}
        return data, out


def _step_numbers(segment: dict[str, float]) -> dict[str, float]:
    """Return a step's metrics without its segment bounds."""
    return {k: v for k, v in segment.items()
            if k not in ('t_start', 't_end', 'from_deg', 'target_deg')}


def _with(cfg: SmaConfig, changes: dict[str, float]) -> SmaConfig:
    """Copy of ``cfg`` with flattened changes to the sliding-mode controller's section."""
    return dataclasses.replace(cfg, sliding_mode=replace_flat(cfg.sliding_mode, changes))


def _step_case(key: str, label: str, cfg: SmaConfig, controller: str = 'smc',
               deg: float = COMPARE_DEG) -> _Case:
    return _Case(key, label, cfg, controller, setpoints.parse_reference(f'step:{deg:g}'),
                 STEP_DURATION)


# ------------------------------------------------------------------ figure builders
# Each builder draws one figure into ``path`` and returns its key numbers.

def _fig02_static_stress(run: _Runner, path: Path) -> dict[str, Any]:
    """Plot the static stress sigma_s(theta) holding the arm still, with its maximum."""
    model = SmaArmPlant(run.cfg.sim.model, run.cfg.sim.sensor).model
    theta = np.linspace(0.0, run.cfg.setpoint.max_angle, 901)
    sigma = _mpa(np.array([model.static_stress(float(x)) for x in theta]))
    k = int(np.argmax(sigma))
    fig, axes = _figure(1, height=3.6)
    ax = axes[0, 0]
    ax.plot(_deg(theta), sigma, label='σ_s(θ) = (τ_g + τ_s) / (n r_p A)')
    ax.plot(_deg(theta[k]), sigma[k], 'o', label=f'maximum {sigma[k]:.0f} MPa at '
            f'{_deg(theta[k]):.1f}°')
    ax.axvspan(min(REGULATION_DEG), max(REGULATION_DEG), color='0.85',
               label='set-points of Fig. 6')
    ax.set_xlabel('arm angle θ (deg)')
    ax.set_ylabel('static wire stress σ_s (MPa)')
    _legend(ax)
    _save(fig, path, 'Fig. 2: static stress vs angle')
    return {
        'max_angle_deg': float(_deg(theta[k])),
        'max_stress_MPa': float(sigma[k]),
        'stress_at_0deg_MPa': float(sigma[0]),
        'stress_at_60deg_MPa': float(_mpa(model.static_stress(math.radians(60.0)))),
    }


def _fig04_open_loop(run: _Runner, path: Path) -> dict[str, Any]:
    """Open-loop response to constant voltages (not scaled: a cheap, slow transient)."""
    cfg = run.cfg
    dt = 1.0 / cfg.sim.sample_rate
    n = int(round(OPEN_LOOP_DURATION / dt)) + 1
    t = np.arange(n) * dt
    fig, axes = _figure(2)
    curves: dict[str, Any] = {}
    for volts in OPEN_LOOP_VOLTAGES:
        plant = SmaArmPlant(cfg.sim.model, cfg.sim.sensor)
        theta = np.empty(n)
        temp = np.empty(n)
        for k in range(n):
            s = plant.state
            theta[k], temp[k] = s.theta, s.temperature
            plant.step(volts, dt)
        label = f'{volts:.1f} V'
        axes[0, 0].plot(t, _deg(theta), label=label)
        axes[1, 0].plot(t, temp, label=label)
        band = plant.model.transformation_band(plant.state.sigma)
        curves[label] = {
            'final_angle_deg': float(_deg(theta[-1])),
            'final_temperature_degC': float(temp[-1]),
            'steady_temperature_degC': plant.model.steady_temperature(volts),
            'final_austenite_band_degC': list(band),
        }
    start = SmaArmPlant(cfg.sim.model, cfg.sim.sensor)
    s0 = start.state.sigma
    a_s, a_f = start.model.transformation_band(s0)
    axes[1, 0].axhspan(a_s, a_f, color='0.85', label=f'A_s..A_f at {_mpa(s0):.0f} MPa')
    axes[0, 0].set_ylabel('angle θ (deg)')
    axes[1, 0].set_ylabel('temperature T (°C)')
    axes[1, 0].set_xlabel('time t (s)')
    for ax in axes[:, 0]:
        _legend(ax)
    _save(fig, path, 'Fig. 4: open loop, constant voltage')
    return {'curves': curves}


def _step_figure(run: _Runner, path: Path, title: str, cases: Sequence[_Case]
                 ) -> dict[str, Any]:
    """Angle, temperature and voltage of several step responses on shared axes."""
    fig, axes = _figure(3)
    curves = {}
    for case in cases:
        data, curves[case.key] = run.score(case)
        line, = axes[0, 0].plot(data['t'], _deg(data['theta']), label=case.label, lw=1.2)
        axes[1, 0].plot(data['t'], data['T'], color=line.get_color(), label=case.label)
        axes[2, 0].plot(data['t'], data['V'], color=line.get_color(), label=case.label,
                        lw=0.6)
    targets = sorted({math.degrees(c.reference.targets()[0]) for c in cases})
    for i, deg in enumerate(targets):
        axes[0, 0].axhline(deg, color='k', ls='--', lw=0.8,
                           label='set-point' if i == 0 else None)
    axes[0, 0].set_ylabel('angle θ (deg)')
    axes[1, 0].set_ylabel('temperature T (°C)')
    axes[2, 0].set_ylabel('voltage V (V)')
    axes[2, 0].set_xlabel('time t (s)')
    for ax in axes[:, 0]:
        _legend(ax, loc='best')
    _save(fig, path, title)
    return {'curves': curves}


def _fig05_smc_vs_pid(run: _Runner, path: Path) -> dict[str, Any]:
    cfg = run.cfg
    return _step_figure(run, path, f'Fig. 5: sliding mode vs position PID, {COMPARE_DEG:g}°',
                        [_step_case('smc', 'sliding mode + stress PID', cfg, 'smc'),
                         _step_case('pid', 'position PID', cfg, 'pid')])


def _fig06_regulation(run: _Runner, path: Path) -> dict[str, Any]:
    """Both controllers at every set-point: angle (top) and temperature (bottom)."""
    fig, axes = _figure(2, 2, width=11.0, height=3.0, sharex='all')
    out: dict[str, Any] = {}
    names = {'smc': 'sliding mode + stress PID', 'pid': 'position PID'}
    for col, controller in enumerate(('smc', 'pid')):
        curves = {}
        for deg in REGULATION_DEG:
            case = _step_case(f'{deg:g}deg', f'{deg:g}°', run.cfg, controller, deg)
            data, curves[case.key] = run.score(case)
            line, = axes[0, col].plot(data['t'], _deg(data['theta']), label=case.label)
            axes[0, col].axhline(deg, color=line.get_color(), ls='--', lw=0.7)
            axes[1, col].plot(data['t'], data['T'], color=line.get_color(), label=case.label)
        out[controller] = curves
        axes[0, col].plot([], [], 'k--', lw=0.7, label='set-points')
        axes[0, col].set_title(names[controller])
        axes[0, col].set_ylabel('angle θ (deg)')
        axes[1, col].set_ylabel('temperature T (°C)')
        axes[1, col].set_xlabel('time t (s)')
        for ax in axes[:, col]:
            _legend(ax, loc='lower right', ncol=2)
    _save(fig, path, 'Fig. 6: regulation to 20°…60°')
    return out


def _fig07_stress_tracking(run: _Runner, path: Path) -> dict[str, Any]:
    """Inner loop: wire stress sigma against the sliding-mode set-point sigma_d."""
    case = _step_case('smc', 'sliding mode', run.cfg)
    data, scores = run.score(case)
    t = data['t']
    t_from = tracking_from(t[-1])
    fig, axes = _figure(2, height=3.0)
    ax = axes[0, 0]
    ax.plot(t, _mpa(data['sigma_ref']), 'k--', lw=1.0, label='σ_d (sliding mode)')
    ax.plot(t, _mpa(data['sigma']), lw=1.0, label='σ (true)')
    ax.plot(t, _mpa(data['sigma_hat']), ':', lw=1.0, label='σ̂ (EKF)')
    ax.set_ylabel('stress σ (MPa)')
    axes[1, 0].plot(t, _deg(data['theta']), label='θ')
    axes[1, 0].plot(t, _deg(data['theta_ref']), 'k--', lw=0.8, label='θ_d')
    axes[1, 0].set_ylabel('angle θ (deg)')
    axes[1, 0].set_xlabel('time t (s)')
    for a in axes[:, 0]:
        _legend(a, loc='best')
    _save(fig, path, f'Fig. 7: stress tracking at {COMPARE_DEG:g}°')
    return {
        'rms_stress_error_MPa': rms_error(t, _mpa(data['sigma']), _mpa(data['sigma_ref']),
                                          t_from=t_from),
        'rms_stress_estimate_error_MPa': rms_error(t, _mpa(data['sigma_hat']),
                                                   _mpa(data['sigma']), t_from=t_from),
        'rms_from_s': t_from,
        'peak_stress_setpoint_MPa': float(np.max(_mpa(data['sigma_ref']))),
        'angle': scores,
    }


def _tracking_figure(run: _Runner, path: Path, title: str, cases: Sequence[_Case]
                     ) -> dict[str, Any]:
    """One angle panel per case (with its reference), then a shared temperature panel."""
    fig, axes = _figure(len(cases) + 1)
    curves = {}
    for i, (ax, case) in enumerate(zip(axes[:-1, 0], cases)):
        data, curves[case.key] = run.score(case)
        ax.plot(data['t'], _deg(data['theta_ref']), 'k--', lw=0.9, label='θ_d')
        ax.plot(data['t'], _deg(data['theta']), color=f'C{i}', lw=1.2,
                label=f'θ, {case.label}')
        ax.set_ylabel('angle θ (deg)')
        _legend(ax, loc='best')
        axes[-1, 0].plot(data['t'], data['T'], color=f'C{i}', label=case.label)
    axes[-1, 0].set_ylabel('temperature T (°C)')
    axes[-1, 0].set_xlabel('time t (s)')
    _legend(axes[-1, 0], loc='best')
    _save(fig, path, title)
    return {'curves': curves}


def _track_case(spec: str, cfg: SmaConfig, duration: float = TRACK_DURATION,
                ref: setpoints.Reference | None = None) -> _Case:
    """Sliding-mode run on the reference ``spec`` (or ``ref``, a ready reference)."""
    ref = setpoints.parse_reference(spec) if ref is None else ref
    return _Case(ref.spec, ref.spec, cfg, 'smc', ref, duration)


def _fig08_changing_steps(run: _Runner, path: Path) -> dict[str, Any]:
    return _tracking_figure(run, path, 'Fig. 8: changing set-points',
                            [_track_case('steps:30,50@5', run.cfg)])


def _fig09_repeating_steps(run: _Runner, path: Path) -> dict[str, Any]:
    return _tracking_figure(run, path, 'Fig. 9: repeating steps',
                            [_track_case('steps:0,45@5', run.cfg),
                             _track_case('steps:45,60@5', run.cfg)])


def _fig10_ramp(run: _Runner, path: Path) -> dict[str, Any]:
    down = _Delayed(setpoints.parse_reference('ramp:50,10@10'), DOWN_RAMP_DELAY)
    return _tracking_figure(run, path, 'Fig. 10: ramps (10°/s)',
                            [_track_case('ramp:0,50@10', run.cfg, RAMP_DURATION),
                             _track_case(down.spec, run.cfg, RAMP_DURATION, down)])


def _fig11_sine_slow(run: _Runner, path: Path) -> dict[str, Any]:
    return _tracking_figure(run, path, 'Fig. 11: sinusoid, ω = 0.6 rad/s',
                            [_track_case('sine:30,15,0.6', run.cfg)])


def _fig12_sine_fast(run: _Runner, path: Path) -> dict[str, Any]:
    return _tracking_figure(run, path, 'Fig. 12: sinusoid, ω = 2.0 rad/s',
                            [_track_case('sine:30,15,2.0', run.cfg)])


def _fig13_lambda(run: _Runner, path: Path) -> dict[str, Any]:
    cases = [_step_case(f'lambda={lam:g}', f'λ = {lam:g} 1/s',
                        _with(run.cfg, {'smc.surface_slope': lam, 'smc.gain': SWEEP_GAIN}))
             for lam in LAMBDAS]
    return _step_figure(run, path, f'Fig. 13: surface slope λ (K = {SWEEP_GAIN * 1e3:g} mN m)',
                        cases)


def _fig14_gain(run: _Runner, path: Path) -> dict[str, Any]:
    cases = [_step_case(f'K={k:g}mNm', f'K = {k:g} mN m',
                        _with(run.cfg, {'smc.surface_slope': SWEEP_LAMBDA,
                                        'smc.gain': k * 1e-3,
                                        'smc.boundary_layer': SWEEP_GAIN_PHI}))
             for k in GAINS_MNM]
    return _step_figure(run, path, f'Fig. 14: gain K (λ = {SWEEP_LAMBDA:g} 1/s, '
                        f'Φ = {SWEEP_GAIN_PHI:g} rad/s)', cases)


def _robustness(run: _Runner, path: Path, title: str, key: str, symbol: str,
                true_value: float, factors: Sequence[float]) -> dict[str, Any]:
    """Step responses with the controller's model value = factor x the plant's."""
    base = {'smc.surface_slope': SWEEP_LAMBDA, 'smc.gain': SWEEP_GAIN}
    cases = [_step_case(f'{symbol}={f:g}*true', f'controller {symbol} = {f:g} × true',
                        _with(run.cfg, {**base, key: f * true_value}))
             for f in factors]
    return _step_figure(run, path, title, cases)


def _fig15_inertia(run: _Runner, path: Path) -> dict[str, Any]:
    return _robustness(run, path, 'Fig. 15: controller inertia Ĩ_e ≠ I_e', 'arm.inertia',
                       'I_e', run.cfg.sim.arm.inertia, INERTIA_FACTORS)


def _fig16_damping(run: _Runner, path: Path) -> dict[str, Any]:
    return _robustness(run, path, 'Fig. 16: controller damping c̃ ≠ c', 'arm.damping', 'c',
                       run.cfg.sim.arm.damping, DAMPING_FACTORS)


#: figure name (PNG file stem, key of the result) -> builder, in paper order
_BUILDERS: dict[str, Callable[[_Runner, Path], dict[str, Any]]] = {
    'fig02_static_stress': _fig02_static_stress,
    'fig04_open_loop': _fig04_open_loop,
    'fig05_smc_vs_pid': _fig05_smc_vs_pid,
    'fig06_regulation': _fig06_regulation,
    'fig07_stress_tracking': _fig07_stress_tracking,
    'fig08_changing_steps': _fig08_changing_steps,
    'fig09_repeating_steps': _fig09_repeating_steps,
    'fig10_ramp': _fig10_ramp,
    'fig11_sine_slow': _fig11_sine_slow,
    'fig12_sine_fast': _fig12_sine_fast,
    'fig13_lambda': _fig13_lambda,
    'fig14_gain': _fig14_gain,
    'fig15_inertia': _fig15_inertia,
    'fig16_damping': _fig16_damping,
}
FIGURES = tuple(_BUILDERS)


def make_paper_figures(cfg: SmaConfig, out_dir: Path, *, duration_scale: float = 1.0,
                       only: Sequence[str] | None = None, jobs: int = 1) -> dict[str, dict]:
    """
    Regenerate the paper's Figs. 2 and 4-16 in simulation.

    Writes ``out_dir/<name>.png`` for every name in :data:`FIGURES` and
    ``out_dir/figures.json`` (the returned dict, strict JSON: a metric that was never
    reached, e.g. an infinite settling time, is ``null``).

    :param cfg: parameters of every node (not modified; sweeps use changed copies of the
        ``sma_sliding_mode`` section, so plant, EKF and noise seed stay those of cfg).
    :param out_dir: output folder (created).
    :param duration_scale: factor on every closed-loop run's duration (> 0; e.g. 0.3 for
        a quick test). The open-loop runs of Fig. 4 always last 12 s.
    :param only: names of :data:`FIGURES` to make (default: all).
    :param jobs: processes that build figures side by side (each run is deterministic,
        so the numbers do not depend on it).

    :return: ``{name: {'path': str, ...key numbers}}``. Angles in deg, stresses in MPa,
        temperatures in degC, times in s; step metrics (2 % band) are
        ``settling_time_s``, ``overshoot_percent``, ``steady_state_error_deg``,
        ``rise_time_s`` and ``peak_temperature_degC``; tracking figures give those of
        :func:`..report.tracking_errors` and ``peak_temperature_degC``. Both are the
        definitions of the run's report.json. Multi-curve figures nest them under
        ``curves`` (Fig. 6 under ``smc`` and ``pid``).

    :raises ValueError: ``duration_scale`` is not finite and positive, or an unknown
        name in ``only``.
    """
    names = FIGURES if only is None else tuple(only)
    unknown = sorted(set(names) - set(FIGURES))
    if unknown:
        raise ValueError(f'unknown figure {unknown[0]!r}; known: {", ".join(FIGURES)}')
    run = _Runner(cfg, duration_scale)          # refuses a bad duration_scale first
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    todo = [(cfg, duration_scale, name, out_dir) for name in FIGURES if name in names]
    if jobs <= 1 or len(todo) <= 1:
        built = [_build(name, path, run) for _, _, name, path in todo]
    else:
        import multiprocessing as mp
        # spawned, not forked: see robustness.run_cases
        with mp.get_context('spawn').Pool(min(jobs, len(todo))) as pool:
            built = pool.starmap(_build_alone, todo, chunksize=1)
    result = json_safe(dict(built))
    (out_dir / 'figures.json').write_text(json.dumps(result, indent=2, allow_nan=False)
                                          + '\n')
    return result


def _build(name: str, out_dir: Path, run: _Runner) -> tuple[str, dict[str, Any]]:
    """Build figure ``name`` into ``out_dir``; return its name and numbers."""
    path = out_dir / f'{name}.png'
    return name, {'path': str(path), **_BUILDERS[name](run, path)}


def _build_alone(cfg: SmaConfig, duration_scale: float, name: str, out_dir: Path
                 ) -> tuple[str, dict[str, Any]]:
    """:func:`_build` with a runner of its own (in a worker process)."""
    return _build(name, out_dir, _Runner(cfg, duration_scale))

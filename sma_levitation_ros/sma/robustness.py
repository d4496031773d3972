# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Monte Carlo robustness of the SMA loop: plants that differ from the controllers' model.

The uncertainty set :data:`UNCERTAINTY_SET` perturbs the simulator's copy of the model
(and, as in the paper's Figs. 15-16, the sliding-mode law's copy of the arm); the
estimator and the controllers keep their nominal parameters. :func:`corner_cases` puts
each parameter alone at its two ends, :func:`random_cases` draws all of them at once.
Each case is a step from rest, run in the core engine and scored with
:func:`~.report.score_run` plus two failures of its own: the temperature cut-off and a
run-away (the wire fully transformed, the arm at its strain limit).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
import math
import random
from typing import Any, Callable, Iterable, Mapping, Sequence

import numpy as np

from .config import SmaConfig
from ..params import flatten, replace_flat

__all__ = ['Uncertainty', 'UNCERTAINTY_SET', 'Case', 'corner_cases', 'random_cases',
           'apply', 'run_case', 'run_cases', 'summarize', 'CASE_COLUMNS']


@dataclass(frozen=True)
class Uncertainty:
    """
    One parameter of the uncertainty set.

    :ivar name: column name in ``cases.csv``.
    :ivar section: the configuration section changed (``sim`` or ``sliding_mode``).
    :ivar keys: flattened parameter names the value acts on (all by the same amount).
    :ivar mode: ``scale`` (nominal times the value), ``shift`` (nominal plus it) or
        ``value`` (the value itself).
    :ivar lo: lower end of the range.
    :ivar hi: upper end of the range.
    :ivar log: draw uniformly in log(value) (scales spanning a factor of 4).
    :ivar integer: the value is a whole number (drawn uniformly among lo..hi).
    :ivar to_si: factor from the range's unit to the parameter's SI unit.
    :ivar description: what it stands for, with its unit.
    """

    name: str
    section: str
    keys: tuple[str, ...]
    mode: str
    lo: float
    hi: float
    description: str
    log: bool = False
    integer: bool = False
    to_si: float = 1.0

    def nominal(self, cfg: SmaConfig) -> float:
        """Return the value that leaves ``cfg`` unchanged (in the range's unit)."""
        if self.mode == 'scale':
            return 1.0
        if self.mode == 'shift':
            return 0.0
        return float(flatten(getattr(cfg, self.section))[self.keys[0]]) / self.to_si

    def draw(self, rng: random.Random) -> float:
        """Draw a value inside the range (uniform; in log for ``log``; whole for ``integer``)."""
        if self.integer:
            return float(rng.randint(int(self.lo), int(self.hi)))
        if self.log:
            return math.exp(rng.uniform(math.log(self.lo), math.log(self.hi)))
        return rng.uniform(self.lo, self.hi)


_SHIFT_KEYS = ('wire.austenite_start', 'wire.austenite_finish', 'wire.martensite_start',
               'wire.martensite_finish')

#: the uncertainty set U (plant copy unless the section says otherwise)
UNCERTAINTY_SET: tuple[Uncertainty, ...] = (
    Uncertainty('h0_scale', 'sim', ('wire.h0',), 'scale', 0.7, 1.3,
                'convection coefficient h0, times the model value'),
    Uncertainty('h2_scale', 'sim', ('wire.h2',), 'scale', 0.5, 2.0,
                'convection coefficient h2, times the model value', log=True),
    Uncertainty('ambient_degC', 'sim', ('wire.ambient_temperature',), 'value', 10.0, 35.0,
                'ambient temperature (degC; the model assumes 20)'),
    Uncertainty('resistance_scale', 'sim', ('wire.resistance_per_length',), 'scale', 0.9,
                1.1, 'electrical resistance per metre, times the model value'),
    Uncertainty('length_scale', 'sim', ('wire.length',), 'scale', 0.95, 1.05,
                'wire length, times the model value'),
    Uncertainty('transformation_shift_degC', 'sim', _SHIFT_KEYS, 'shift', -5.0, 5.0,
                'A_s, A_f, M_s, M_f shifted together (degC)'),
    Uncertainty('C_A_scale', 'sim', ('wire.stress_influence_austenite',), 'scale', 0.8, 1.2,
                'stress influence C_A, times the model value'),
    Uncertainty('C_M_scale', 'sim', ('wire.stress_influence_martensite',), 'scale', 0.8,
                1.2, 'stress influence C_M, times the model value'),
    Uncertainty('gravity_scale', 'sim', ('arm.gravity_torque',), 'scale', 0.8, 1.2,
                'gravity torque (payload), times the model value'),
    Uncertainty('controller_inertia_scale', 'sliding_mode', ('arm.inertia',), 'scale', 0.5,
                2.0, "the sliding-mode law's inertia, times the plant's", log=True),
    Uncertainty('controller_damping_scale', 'sliding_mode', ('arm.damping',), 'scale', 0.5,
                1.2, "the sliding-mode law's damping, times the plant's"),
    Uncertainty('angle_noise_deg', 'sim', ('sensor.angle_noise_std',), 'value', 0.05, 0.2,
                'angle noise standard deviation (deg; the estimator assumes 0.1)',
                to_si=math.pi / 180.0),
    Uncertainty('encoder_counts', 'sim', ('sensor.encoder_counts_per_turn',), 'value', 0.0,
                4096.0, 'encoder counts per turn (0: no quantisation); drawn as 0 or 4096',
                integer=True),
    Uncertainty('dac_resolution_V', 'sim', ('sensor.dac_resolution',), 'value', 0.0,
                20.0 / 256.0, 'amplifier DAC step (V; 0: ideal, 8 bits over 20 V at most)'),
    Uncertainty('transport_delay_samples', 'sim', ('sensor.transport_delay',), 'value', 0.0,
                2.0, 'samples the amplifier applies each command late', integer=True),
)


@dataclass(frozen=True)
class Case:
    """One plant and one step: the values of the perturbed parameters, the set-point."""

    kind: str                       # 'nominal', 'corner' or 'draw'
    label: str
    values: Mapping[str, float]     # Uncertainty.name -> value (range units); others nominal
    setpoint_deg: float
    seed: int = 1                   # angle noise seed


def apply(cfg: SmaConfig, values: Mapping[str, float],
          uncertainties: Sequence[Uncertainty] = UNCERTAINTY_SET) -> SmaConfig:
    """
    Return ``cfg`` with the named uncertainties set to their values.

    :raises KeyError: a name that is not in ``uncertainties``.
    :raises ParamError: a resulting parameter outside its range.
    """
    by_name = {u.name: u for u in uncertainties}
    sections: dict[str, dict[str, Any]] = {}
    for name, value in values.items():
        u = by_name[name]
        base = flatten(getattr(cfg, u.section))
        changes = sections.setdefault(u.section, {})
        for key in u.keys:
            if u.mode == 'scale':
                new: Any = base[key] * value
            elif u.mode == 'shift':
                new = base[key] + value
            else:
                new = value * u.to_si
            changes[key] = int(round(new)) if u.integer else new
    out = cfg
    for section, changes in sections.items():
        out = replace(out, **{section: replace_flat(getattr(out, section), changes)})
    return out


def corner_cases(setpoints_deg: Iterable[float] = (20.0, 40.0, 60.0),
                 uncertainties: Sequence[Uncertainty] = UNCERTAINTY_SET) -> list[Case]:
    """Return the nominal plant and each parameter alone at each end, per set-point."""
    out = []
    for deg in setpoints_deg:
        out.append(Case('nominal', 'nominal', {}, float(deg)))
        for u in uncertainties:
            for end in (u.lo, u.hi):
                out.append(Case('corner', f'{u.name}={end:g}', {u.name: end}, float(deg)))
    return out


def random_cases(n: int, seed: int, setpoint_range_deg: tuple[float, float] = (20.0, 60.0),
                 uncertainties: Sequence[Uncertainty] = UNCERTAINTY_SET) -> list[Case]:
    """``n`` plants with every parameter drawn at once, each with its set-point and seed."""
    rng = random.Random(seed)
    out = []
    for i in range(n):
        values = {u.name: u.draw(rng) for u in uncertainties}
        if 'encoder_counts' in values:        # an encoder has it or not
            values['encoder_counts'] = rng.choice((0.0, 4096.0))
        deg = rng.uniform(*setpoint_range_deg)
        out.append(Case('draw', f'draw {i}', values, deg, seed=rng.randint(1, 2**31 - 2)))
    return out


#: cases.csv columns after the perturbed parameters
CASE_COLUMNS = ('kind', 'label', 'setpoint_deg', 'seed', 'settling_time_s',
                'overshoot_percent', 'steady_state_error_deg', 'peak_temperature_degC',
                'peak_temperature_above_af_degC', 'cutoffs', 'ran_away', 'mean_nis',
                'mean_nees', 'passed')


def run_case(cfg: SmaConfig, case: Case, controller: str = 'smc',
             duration: float = 8.0) -> dict[str, Any]:
    """
    Run one case in the core engine and score it.

    :return: the case's row: the perturbed values, the step metrics of
        :func:`~.report.score_run`, ``cutoffs`` (samples at or above the cut-off
        temperature), ``ran_away`` (the wire fully transformed: the strain limit),
        the estimator's mean NIS and NEES (smc only; NaN otherwise) and ``passed``.
    """
    from .closed_loop import simulate
    from .report import score_run
    from ..control.setpoints import parse_reference

    plant_cfg = apply(cfg, case.values)
    plant_cfg = replace(plant_cfg, sim=replace_flat(plant_cfg.sim, {'sensor.seed': case.seed}))
    reference = parse_reference(f'step:{case.setpoint_deg:.6g}')
    data = simulate(plant_cfg, reference, controller, duration,
                    consistency=controller == 'smc')
    report = score_run(data, reference, plant_cfg.sim.wire)
    limit = plant_cfg.sim.sensor.max_temperature
    cutoffs = int(np.count_nonzero(data['T'] >= limit))
    ran_away = bool(np.min(data['xi']) <= 1e-3)
    passed = bool(report['all_targets_met'] and not cutoffs and not ran_away)
    row: dict[str, Any] = {u.name: case.values.get(u.name, u.nominal(cfg))
                           for u in UNCERTAINTY_SET}
    row.update(kind=case.kind, label=case.label, setpoint_deg=case.setpoint_deg,
               seed=case.seed, settling_time_s=report.get('settling_time_s', math.nan),
               overshoot_percent=report.get('overshoot_percent', math.nan),
               steady_state_error_deg=report.get('steady_state_error_deg', math.nan),
               peak_temperature_degC=report['peak_temperature_degC'],
               peak_temperature_above_af_degC=report['peak_temperature_above_af_degC'],
               cutoffs=cutoffs, ran_away=ran_away,
               mean_nis=float(np.mean(data['nis'])) if 'nis' in data else math.nan,
               mean_nees=float(np.mean(data['nees'])) if 'nees' in data else math.nan,
               passed=passed)
    return row


def _run(args: tuple[SmaConfig, Case, str, float]) -> dict[str, Any]:
    return run_case(*args)


def run_cases(cfg: SmaConfig, cases: Sequence[Case], controller: str = 'smc',
              duration: float = 8.0, jobs: int = 1,
              progress: Callable[[int, int], None] | None = None) -> list[dict[str, Any]]:
    """
    Run every case (in ``jobs`` processes) and return their rows in the cases' order.

    :param progress: called with (done, total) after each case.
    """
    args = [(cfg, c, controller, duration) for c in cases]
    rows: list[dict[str, Any] | None] = [None] * len(args)
    done = 0
    if jobs <= 1:
        for i, a in enumerate(args):
            rows[i] = _run(a)
            done += 1
            if progress:
                progress(done, len(args))
    else:
        import multiprocessing as mp
        # spawned, not forked: a fork copies the caller's lock states but not its threads
        # (a DDS participant's, in a ROS process), and its workers can hang
        with mp.get_context('spawn').Pool(jobs) as pool:
            for i, row in pool.imap_unordered(_indexed, enumerate(args), chunksize=2):
                rows[i] = row
                done += 1
                if progress:
                    progress(done, len(args))
    return [r for r in rows if r is not None]


def _indexed(item: tuple[int, tuple[SmaConfig, Case, str, float]]
             ) -> tuple[int, dict[str, Any]]:
    return item[0], _run(item[1])


def summarize(rows: Sequence[Mapping[str, Any]],
              uncertainties: Sequence[Uncertainty] = UNCERTAINTY_SET,
              bins: int = 4) -> dict[str, Any]:
    """
    Pass rates, the worst cases and each parameter's sensitivity.

    Sensitivity of a parameter: the draws' pass rate in ``bins`` equal parts of its
    range, and the correlation of the parameter with failing (point-biserial).
    """
    def rate(sel: Sequence[Mapping[str, Any]]) -> float | None:
        return sum(bool(r['passed']) for r in sel) / len(sel) if sel else None

    draws = [r for r in rows if r['kind'] == 'draw']
    corners = [r for r in rows if r['kind'] in ('corner', 'nominal')]
    nominal = [r for r in rows if r['kind'] == 'nominal']

    def badness(r: Mapping[str, Any]) -> float:
        s = r['settling_time_s']
        return (0.0 if r['passed'] else 1e3) + (1e3 if r['ran_away'] else 0.0) + (
            r['overshoot_percent'] if math.isfinite(r['overshoot_percent']) else 1e3) + (
            min(s, 100.0) if math.isfinite(s) else 100.0)
    keys = ('kind', 'label', 'setpoint_deg', 'settling_time_s', 'overshoot_percent',
            'steady_state_error_deg', 'peak_temperature_degC', 'ran_away', 'cutoffs')
    worst = sorted(rows, key=badness, reverse=True)[:10]
    sensitivity: dict[str, Any] = {}
    failed = np.array([0.0 if r['passed'] else 1.0 for r in draws])
    for u in uncertainties:
        if not draws:
            break
        x = np.array([float(r[u.name]) for r in draws])
        edges = np.linspace(u.lo, u.hi, bins + 1)
        per_bin = []
        for k in range(bins):
            upper = (x < edges[k + 1]) if k < bins - 1 else (x <= edges[k + 1])
            inside = (x >= edges[k]) & upper
            sel = [r for r, m in zip(draws, inside) if m]
            per_bin.append({'from': float(edges[k]), 'to': float(edges[k + 1]),
                            'draws': len(sel), 'pass_rate': rate(sel)})
        corr = (float(np.corrcoef(x, failed)[0, 1])
                if np.std(x) > 0 and np.std(failed) > 0 else 0.0)
        sensitivity[u.name] = {'pass_rate_by_range': per_bin, 'correlation_with_failing': corr}
    return {
        'draws': len(draws), 'draw_pass_rate': rate(draws),
        'corners': len(corners), 'corner_pass_rate': rate(corners),
        'corners_failed': [r['label'] + f' @ {r["setpoint_deg"]:g} deg'
                           for r in corners if not r['passed']],
        'draws_ran_away': sum(bool(r['ran_away']) for r in draws),
        'draws_cut_off': sum(bool(r['cutoffs']) for r in draws),
        'nominal': [{k: r[k] for k in keys + ('mean_nis', 'mean_nees')} for r in nominal],
        'worst': [{k: r[k] for k in keys} for r in worst],
        'sensitivity': sensitivity,
    }


def write_outputs(out: Any, rows: Sequence[Mapping[str, Any]], summary: Mapping[str, Any],
                  uncertainties: Sequence[Uncertainty] = UNCERTAINTY_SET) -> None:
    """Write ``cases.csv``, ``summary.json``, ``scatter.png`` and ``pass_rate.png`` in ``out``."""
    import csv
    import json
    from pathlib import Path

    from ..control.metrics import json_safe
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    columns = [u.name for u in uncertainties] + list(CASE_COLUMNS)
    with open(out / 'cases.csv', 'w', newline='') as f:
        w = csv.writer(f)
        w.writerow(columns)
        for r in rows:
            w.writerow([_cell(r.get(c, math.nan if c in {u.name for u in uncertainties}
                                    else '')) for c in columns])
    (out / 'summary.json').write_text(json.dumps(json_safe(dict(summary)), indent=2) + '\n')
    plot_scatter(rows, out / 'scatter.png')
    plot_pass_rates(summary, out / 'pass_rate.png', uncertainties)


def _cell(v: Any) -> Any:
    if isinstance(v, bool):
        return int(v)
    if isinstance(v, float):
        return f'{v:.6g}'
    return v


def plot_scatter(rows: Sequence[Mapping[str, Any]], path: Any) -> None:
    """Settling time against overshoot, every case, coloured by pass."""
    from ..plotting import figure, save
    fig, axes = figure(1, 1, width=6.5, height=4.5)
    ax = axes[0, 0]
    for passed, colour, label in ((True, 'tab:green', 'passed'), (False, 'tab:red', 'failed')):
        sel = [r for r in rows if bool(r['passed']) == passed]
        s = [min(r['settling_time_s'], 9.0) if math.isfinite(r['settling_time_s']) else 9.0
             for r in sel]
        o = [max(r['overshoot_percent'], 0.01) if math.isfinite(r['overshoot_percent'])
             else 1e3 for r in sel]
        ax.scatter(s, o, s=12, c=colour, alpha=0.7, label=f'{label} ({len(sel)})')
    ax.axvline(4.0, color='k', lw=0.8, ls='--')
    ax.axhline(5.0, color='k', lw=0.8, ls='--')
    ax.set_yscale('log')
    ax.set_xlabel('2 % settling time (s; never settled at 9)')
    ax.set_ylabel('overshoot (%)')
    ax.legend(loc='upper left')
    save(fig, path, 'settling against overshoot')


def plot_pass_rates(summary: Mapping[str, Any], path: Any,
                    uncertainties: Sequence[Uncertainty] = UNCERTAINTY_SET) -> None:
    """Pass rate of the draws against each parameter (parts of its range)."""
    from ..plotting import figure, save
    sens = summary.get('sensitivity', {})
    names = [u for u in uncertainties if u.name in sens]
    ncols = 3
    nrows = max(1, math.ceil(len(names) / ncols))
    fig, axes = figure(nrows, ncols, width=10.0, height=2.0, sharex=False)
    for ax, u in zip(axes.flat, names):
        bins = sens[u.name]['pass_rate_by_range']
        mid = [0.5 * (b['from'] + b['to']) for b in bins]
        width = (u.hi - u.lo) / len(bins) * 0.9
        ax.bar(mid, [b['pass_rate'] if b['pass_rate'] is not None else 0.0 for b in bins],
               width=width, color='tab:blue')
        ax.set_ylim(0.0, 1.05)
        ax.set_title(u.name, fontsize=8)
        ax.tick_params(labelsize=7)
    for ax in list(axes.flat)[len(names):]:
        ax.set_visible(False)
    save(fig, path, 'pass rate of the draws against each parameter')

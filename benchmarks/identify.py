# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Calibration on simulated rigs: record the shipped programme, identify, close the loop.

``./dev shell python benchmarks/identify.py [--draws N] [--seed S] [--case CASE] [--out DIR]``

Each draw perturbs the simulator's copy only (``--set sma_arm_sim.…``), inside the
uncertainty set of issue #14, and goes through the user's commands:
``sma-levitation run sma --controller open-loop --reference voltage`` (the shipped
programme, core engine) records DIR/bag; ``sma-levitation identify`` sees that bag only;
the fitted params file then runs the sliding-mode loop (core engine) on the same
perturbed plant at 20, 40 and 60 deg, beside the shipped model and the plant's own parameters
as the model (what a perfect fit gives) on that plant. Cases:

- ``fitted``: the fitted parameters are perturbed (h0, resistance per length, the four
  transformation temperatures together, C_A, C_M, gravity torque);
- ``rig``: all of the plant's part of the set at once (also h2, ambient 10..35 degC,
  length, angle noise 0.05..0.2 deg); ``--fixed`` gives the ambient temperature and the
  length, as a user measures them with a thermometer and a ruler;
- ``rig-unmeasured``: the same plants, ``--fixed`` left at the shipped values.

Prints one block per draw and a summary; writes DIR/identify.json. Not part of the test
suite (about 40 s per draw on 2 cores).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import math
from pathlib import Path
import random
import sys
import time
from typing import Any


from sma_levitation_ros.cli import main as cli
from sma_levitation_ros.control.setpoints import parse_reference
from sma_levitation_ros.params import flatten, format_params_yaml
from sma_levitation_ros.sma.closed_loop import simulate
from sma_levitation_ros.sma.config import config_sections, load_sma_config
from sma_levitation_ros.sma.report import score_run

TEMPS = ('wire.austenite_start', 'wire.austenite_finish', 'wire.martensite_start',
         'wire.martensite_finish')
STEPS_DEG = (20, 40, 60)


def draw(rng: random.Random, case: str) -> dict[str, float]:
    """Return one random plant perturbation: flattened names, the shift as 'shift'."""
    d = {'wire.h0': rng.uniform(0.7, 1.3), 'wire.resistance_per_length': rng.uniform(0.9, 1.1),
         'shift': rng.uniform(-5.0, 5.0),
         'wire.stress_influence_austenite': rng.uniform(0.8, 1.2),
         'wire.stress_influence_martensite': rng.uniform(0.8, 1.2),
         'arm.gravity_torque': rng.uniform(0.8, 1.2)}
    if case != 'fitted':
        d.update({'wire.h2': math.exp(rng.uniform(math.log(0.5), math.log(2.0))),
                  'ambient': rng.uniform(10.0, 35.0), 'wire.length': rng.uniform(0.95, 1.05),
                  'noise_deg': rng.uniform(0.05, 0.2)})
    return d


def plant_overrides(d: dict[str, float], seed: int) -> tuple[list[str], dict[str, float]]:
    """``--set`` items for the simulator's copy, and the true flattened model."""
    base = flatten(load_sma_config().sim.model)
    true = dict(base)
    for k, v in d.items():
        if k == 'shift':
            true.update({t: base[t] + v for t in TEMPS})
        elif k == 'ambient':
            true['wire.ambient_temperature'] = v
        elif k != 'noise_deg':
            true[k] = base[k] * v
    sets = [f'sma_arm_sim.{k}={v!r}' for k, v in true.items() if v != base[k]]
    sets.append(f'sma_arm_sim.sensor.seed={seed}')
    if 'noise_deg' in d:
        sets.append(f'sma_arm_sim.sensor.angle_noise_std={math.radians(d["noise_deg"])!r}')
    return sets, true


def quiet(*argv: str) -> tuple[int, str]:
    """Run the CLI with its output captured."""
    out = io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(out):
        status = cli(list(argv))
    return status, out.getvalue()


def closed_loops(params: Path | None, sets: list[str]) -> list[dict[str, Any]]:
    """Sliding-mode steps on the perturbed plant with a params file's model copies."""
    cfg = load_sma_config(params, sets)
    rows = []
    for deg in STEPS_DEG:
        ref = parse_reference(f'step:{deg}')
        r = score_run(simulate(cfg, ref, 'smc', 8.0), ref, cfg.sim.wire)
        rows.append({'deg': deg, 'settling_time_s': r.get('settling_time_s'),
                     'overshoot_percent': r.get('overshoot_percent'),
                     'steady_state_error_deg': r.get('steady_state_error_deg'),
                     'nominal_targets': bool(r.get('settling_time_s', math.inf) <= 2.0
                                             and r.get('overshoot_percent', math.inf) <= 2.0),
                     'all_targets_met': bool(r['all_targets_met'])})
    return rows


def one(case: str, k: int, seed: int, out: Path) -> dict[str, Any]:
    """Record, identify and close the loop for draw ``k``."""
    rng = random.Random(seed * 1000 + k)
    d = draw(rng, case)
    sets, true = plant_overrides(d, seed * 1000 + k)
    folder = out / f'{case}_{k}'
    set_args = sum((['--set', s] for s in sets), [])
    status, text = quiet('run', 'sma', '--controller', 'open-loop', '--reference', 'voltage',
                         '--out', str(folder / 'run'), *set_args)
    if status:
        raise SystemExit(f'open-loop run failed: {text}')
    fixed_args: list[str] = []
    if case == 'rig':
        measured = [f'sma_ekf.wire.ambient_temperature={true["wire.ambient_temperature"]!r}',
                    f'sma_ekf.wire.length={true["wire.length"]!r}']
        fixed = folder / 'fixed.yaml'
        fixed.write_text(format_params_yaml(config_sections(load_sma_config(None, measured))))
        fixed_args = ['--fixed', str(fixed)]
    t0 = time.perf_counter()
    status, text = quiet('identify', str(folder / 'run' / 'bag'), '--out',
                         str(folder / 'fit' / 'arm.yaml'), *fixed_args)
    wall = time.perf_counter() - t0
    if status not in (0, 4):
        raise SystemExit(f'identify failed ({status}): {text}')
    fit = json.loads((folder / 'fit' / 'fit.json').read_text())
    prior = flatten(load_sma_config(fixed_args[1] if fixed_args else None).ekf.model)
    errors = {}
    for name, e in fit['fit'].items():
        if name == 'transformation_shift':
            truth = true[TEMPS[0]] - prior[TEMPS[0]]
            errors[name] = {'error': e['value'] - truth, 'ci': e['ci95_halfwidth'],
                            'ci_data': e['ci95_halfwidth_data_only'], 'unit': 'degC'}
        else:
            errors[name] = {'error': 100.0 * (e['value'] / true[name] - 1.0),
                            'ci': 100.0 * e['ci95_halfwidth'] / true[name],
                            'ci_data': 100.0 * e['ci95_halfwidth_data_only'] / true[name],
                            'unit': '%'}
    fitted_model = flatten(load_sma_config(folder / 'fit' / 'arm.yaml').ekf.model)
    temps = {t: fitted_model[t] - true[t] for t in TEMPS + ('wire.ambient_temperature',)}
    return {'case': case, 'draw': k, 'plant': d, 'status': status, 'identify_wall_s': wall,
            'identify_s': fit['elapsed_s'], 'replays': fit['simulations'],
            'residual_rms_deg': fit['residual_rms_deg'], 'noise_deg': fit['sensor_noise_deg'],
            'warnings': fit['warnings'], 'errors': errors, 'temperature_errors_degC': temps,
            'fitted': closed_loops(folder / 'fit' / 'arm.yaml', sets),
            'shipped': closed_loops(None, sets),
            # every model copy set to the plant's parameters: what a perfect fit gives
            'true': closed_loops(None, [s if s.startswith('sma_arm_sim.sensor.')
                                        else s.split('.', 1)[1] for s in sets])}


def report(row: dict[str, Any]) -> str:
    """One block of text per draw."""
    lines = [f'{row["case"]} draw {row["draw"]}: residual {row["residual_rms_deg"]:.3f} deg '
             f'(noise {row["noise_deg"]:.3f}), identify {row["identify_wall_s"]:.0f} s, '
             f'{row["replays"]} replays, exit {row["status"]}']
    for name, e in row['errors'].items():
        inside = 'in' if abs(e['error']) <= e['ci'] else 'OUT'
        lines.append(f'  {name:34s} error {e["error"]:+8.3f} {e["unit"]:4s} '
                     f'ci {e["ci"]:7.3f} {inside} (data alone {e["ci_data"]:.3f})')
    worst_t = max(abs(v) for v in row['temperature_errors_degC'].values())
    lines.append(f'  temperatures (A_s..M_f, ambient) worst error {worst_t:.2f} degC')
    for label in ('fitted', 'shipped', 'true'):
        cells = [f'{r["deg"]}: {r["settling_time_s"] or math.inf:5.2f} s '
                 f'{r["overshoot_percent"] or 0.0:5.1f} %' for r in row[label]]
        lines.append(f'  {label:7s} model: ' + '  '.join(cells))
    for w in row['warnings']:
        lines.append(f'  warning: {w}')
    return '\n'.join(lines)


def summary(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Worst errors, interval coverage, closed-loop pass counts, identify time."""
    names = sorted({n for r in rows for n in r['errors']})
    out: dict[str, Any] = {'draws': len(rows), 'worst_error': {}, 'inside_ci': {},
                           'inside_ci_data_alone': {}}
    for n in names:
        errs = [r['errors'][n] for r in rows if n in r['errors']]
        out['worst_error'][n] = max(abs(e['error']) for e in errs)
        out['inside_ci'][n] = sum(abs(e['error']) <= e['ci'] for e in errs) / len(errs)
        out['inside_ci_data_alone'][n] = sum(abs(e['error']) <= e['ci_data']
                                             for e in errs) / len(errs)
    out['worst_temperature_error_degC'] = max(
        abs(v) for r in rows for v in r['temperature_errors_degC'].values())
    for label in ('fitted', 'shipped', 'true'):
        steps = [s for r in rows for s in r[label]]
        out[f'{label}_steps_meeting_nominal_targets'] = (
            f'{sum(s["nominal_targets"] for s in steps)}/{len(steps)}')
    out['identify_wall_s'] = [min(r['identify_wall_s'] for r in rows),
                              max(r['identify_wall_s'] for r in rows)]
    out['exit_status'] = {str(s): sum(r['status'] == s for r in rows) for s in (0, 4)}
    return out


def main(argv: list[str] | None = None) -> int:
    """Entry point."""
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    p.add_argument('--draws', type=int, default=10)
    p.add_argument('--seed', type=int, default=1)
    p.add_argument('--case', choices=('fitted', 'rig', 'rig-unmeasured'), default='fitted')
    p.add_argument('--out', type=Path, default=Path('out/identify'))
    args = p.parse_args(argv)
    rows = []
    for k in range(args.draws):
        rows.append(one(args.case, k, args.seed, args.out))
        print(report(rows[-1]), flush=True)
    s = summary(rows)
    print(json.dumps(s, indent=1))
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / f'identify_{args.case}_seed{args.seed}.json'
    path.write_text(json.dumps({'summary': s, 'draws': rows}, indent=1, default=float) + '\n')
    print(f'-> {path}')
    return 0


if __name__ == '__main__':
    sys.exit(main())

# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
``sma-levitation``: run a closed loop, regenerate the paper figures, run the demo.

Usage errors (bad reference, unknown ``--set`` key, value out of range) print one line
naming the problem and exit with status 2 before anything is written.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
import sys
from typing import Any, Callable, Sequence

from .control.metrics import json_safe
from .control.setpoints import parse_reference, SpecError
from .params import ParamError

__all__ = ['main']

EXIT_USAGE = 2
DEMO_STEPS_DEG = (20, 30, 40, 50, 60)
DEMO_DURATION_S = 8.0


class UsageError(Exception):
    """A bad command line: one line, exit status 2."""


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors."""

    def error(self, message: str) -> None:  # type: ignore[override]
        raise UsageError(message)


def _duration(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'{text!r} is not a number') from None
    if not (math.isfinite(value) and 0.0 < value <= 3600.0):
        raise argparse.ArgumentTypeError(f'{text} s is outside (0, 3600] s')
    return value


def _parser() -> _Parser:
    summary = ' '.join(__doc__.strip().split('\n\n')[0].split())
    p = _Parser(prog='sma-levitation', description=summary)
    sub = p.add_subparsers(dest='command', required=True, parser_class=_Parser)

    run = sub.add_parser('run', help='run one closed-loop scenario')
    systems = run.add_subparsers(dest='system', required=True, parser_class=_Parser)
    sma = systems.add_parser('sma', help='SMA-actuated arm')
    sma.add_argument('--engine', choices=('core', 'ros'), default='core',
                     help='core: all in one process, sample by sample; ros: every node '
                          'its own process over DDS, recorded to DIR/bag')
    sma.add_argument('--realtime', action='store_true',
                     help='ros engine: wall-clock timers instead of lockstep')
    sma.add_argument('--compose', action='store_true',
                     help='ros engine: the EKF and the controllers in one process '
                          '(sma_composed: one executor, the same nodes and topics)')
    sma.add_argument('--reference', required=True, metavar='SPEC',
                     help='step:DEG | steps:DEG1,DEG2@PERIOD_S | '
                          'ramp:DEG0,DEG1@SLOPE_DEG_PER_S | sine:MEAN_DEG,AMP_DEG,OMEGA_RAD_PER_S')
    sma.add_argument('--controller', choices=('smc', 'pid'), default='smc',
                     help='smc: sliding mode + stress PID with EKF; pid: position PID')
    sma.add_argument('--duration', type=_duration, default=8.0, metavar='S',
                     help='simulated seconds (default 8)')
    sma.add_argument('--out', required=True, type=Path, metavar='DIR', help='output folder')
    _common(sma)

    plate = systems.add_parser('plate', help='levitated flexible plate')
    plate.add_argument('--engine', choices=('core', 'ros'), default='core',
                       help='core: all in one process; ros: plate_sim and the controller '
                            'as processes over DDS, recorded to DIR/bag')
    plate.add_argument('--realtime', action='store_true',
                       help='ros engine: wall-clock timers instead of lockstep')
    plate.add_argument('--controller', choices=('modal-lqr', 'one-dof'), default='modal-lqr',
                       help='modal-lqr: 15-state modal LQR; one-dof: each unit on its own '
                            'sensor')
    plate.add_argument('--tilt-deg', type=_tilt, default=None, metavar='X',
                       help='outer-magnet tilt in degrees, 0..10 (default: the YAML value)')
    plate.add_argument('--duration', type=_duration, default=20.0, metavar='S',
                       help='simulated seconds (default 20)')
    plate.add_argument('--out', required=True, type=Path, metavar='DIR', help='output folder')
    _common(plate, 'plate.yaml')

    fig = sub.add_parser('figures', help="regenerate the paper's figures")
    fig_sys = fig.add_subparsers(dest='system', required=True, parser_class=_Parser)
    fsma = fig_sys.add_parser('sma', help='Figs. 2, 4-16 of the SMA paper')
    fsma.add_argument('--out', required=True, type=Path, metavar='DIR')
    fsma.add_argument('--duration-scale', type=float, default=1.0,
                      help='shorten every run by this factor (default 1)')
    _common(fsma)
    fplate = fig_sys.add_parser('plate', help='Figs. 5-9 of the plate paper, the '
                                "closed loops' elastic mode and what the tilt changes "
                                '(core engine)')
    fplate.add_argument('--out', required=True, type=Path, metavar='DIR')
    fplate.add_argument('--duration', type=_duration, default=20.0, metavar='S',
                        help='simulated seconds of every run (default 20; at least 4)')
    _common(fplate, 'plate.yaml')

    demo = sub.add_parser('demo', help='the main job: closed loops, figures and a score')
    demo.add_argument('--out', type=Path, default=Path('out/demo'), metavar='DIR',
                      help='output folder (default out/demo)')
    _common(demo)
    return p


def _tilt(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'{text!r} is not a number') from None
    if not (math.isfinite(value) and 0.0 <= value <= 10.0):
        raise argparse.ArgumentTypeError(f'{text} deg is outside [0, 10] deg')
    return value


def _common(p: argparse.ArgumentParser, config: str = 'sma_arm.yaml') -> None:
    p.add_argument('--params', type=Path, default=None, metavar='FILE',
                   help=f'ROS 2 params file (default: the shipped config/{config})')
    p.add_argument('--set', action='append', default=[], metavar='KEY=VALUE',
                   help='override a parameter: SECTION.NAME=V (one node) or NAME=V '
                        '(every node that has it); repeatable')


def _run_sma(cfg: Any, spec: str, controller: str, duration: float, out: Path,
             meta: dict[str, Any], engine: str = 'core', realtime: bool = False,
             compose: bool = False) -> dict[str, Any]:
    """
    Run, then write timeseries.csv, report.json and run.png into ``out``.

    The ros engine also leaves ``out/bag``, ``out/params.yaml`` and ``out/logs``.
    """
    from .sma.figures import plot_timeseries
    from .sma.report import score_run, write_csv

    reference = parse_reference(spec, min_deg=0.0,
                                max_deg=math.degrees(cfg.setpoint.max_angle))
    if engine == 'ros':
        from .engine.sma_ros import run_sma_ros
        if (out / 'bag').exists():
            raise UsageError(f'{out / "bag"} exists: choose another --out')
        data, stats = run_sma_ros(cfg, reference.spec, controller, duration, out,
                                  realtime=realtime, compose=compose)
        meta = dict(meta, ros=stats.as_dict(), mode='realtime' if realtime else 'lockstep',
                    composed=compose)
    else:
        from .sma.closed_loop import simulate
        data = simulate(cfg, reference, controller, duration)
    report = score_run(data, reference, cfg.sim.wire)
    report.update(meta, reference=reference.spec, controller=controller, duration_s=duration)
    out.mkdir(parents=True, exist_ok=True)
    write_csv(data, out / 'timeseries.csv')
    (out / 'report.json').write_text(json.dumps(json_safe(report), indent=2) + '\n')
    plot_timeseries(data, out / 'run.png', title=f'{controller}  {reference.spec}')
    return report


def _cmd_run(args: argparse.Namespace, cfg: Any) -> int:
    spec = args.reference
    max_deg = math.degrees(cfg.setpoint.max_angle)
    parse_reference(spec, min_deg=0.0, max_deg=max_deg)  # refuse before writing anything
    meta = {'engine': args.engine, 'overrides': args.set,
            'params_file': str(args.params) if args.params else 'config/sma_arm.yaml'}
    for flag in ('realtime', 'compose'):
        if getattr(args, flag) and args.engine != 'ros':
            raise UsageError(f'--{flag} needs --engine ros')
    report = _run_sma(cfg, spec, args.controller, args.duration, args.out, meta,
                      engine=args.engine, realtime=args.realtime, compose=args.compose)
    _print_summary(spec, args.controller, report)
    return 0


def _print_summary(spec: str, controller: str, r: dict[str, Any]) -> None:
    def f(key: str, fmt: str) -> str:
        v = r.get(key)
        return '-' if v is None else (fmt % v)
    print(f'{controller:4s} {spec:24s} settle {f("settling_time_s", "%6.2f")} s  '
          f'overshoot {f("overshoot_percent", "%5.2f")} %  '
          f'ess {f("steady_state_error_deg", "%+6.3f")} deg  '
          f'rms {r["rms_tracking_error_deg"]:6.2f} deg  T_max {r["peak_temperature_degC"]:5.1f} C'
          f'  {"ok" if r["all_targets_met"] else "MISSED"}')


def _load_config(loader: Callable[..., Any], args: argparse.Namespace) -> Any:
    """Load ``--params`` and ``--set`` with ``loader``; print its notes to stderr."""
    notes: list[str] = []
    cfg = loader(args.params, args.set, notes)
    for note in notes:
        print(f'note: {note}', file=sys.stderr)
    return cfg


def _cmd_run_plate(args: argparse.Namespace) -> int:
    """One plate run on the core engine: timeseries.csv, report.json, run.png."""
    from .levitation.closed_loop import score, simulate
    from .levitation.config import load_plate_config
    from .levitation.model import ModelError, PlateModel
    from .levitation.report import write_run

    cfg = _load_config(load_plate_config, args)
    tilt = None if args.tilt_deg is None else math.radians(args.tilt_deg)
    if args.realtime and args.engine != 'ros':
        raise UsageError('--realtime needs --engine ros')
    meta = {'engine': args.engine, 'controller': args.controller, 'overrides': args.set,
            'params_file': str(args.params) if args.params else 'config/plate.yaml'}
    try:
        if args.engine == 'ros':
            from .engine.plate_ros import run_plate_ros
            if (args.out / 'bag').exists():
                raise UsageError(f'{args.out / "bag"} exists: choose another --out')
            PlateModel(cfg.sim.plate, cfg.sim.units, cfg.sim.magnet).operating_point(
                cfg.sim.magnet.tilt if tilt is None else tilt)    # refuse before starting
            result, stats = run_plate_ros(cfg, args.controller, tilt, args.duration, args.out,
                                          realtime=args.realtime)
            meta.update(ros=stats.as_dict(), mode='realtime' if args.realtime else 'lockstep')
            result.update(tilt=cfg.sim.magnet.tilt if tilt is None else tilt,
                          controller=args.controller, touchdown=stats.touchdown,
                          sample_period=1.0 / cfg.sim.sample_rate,
                          saturated_samples=stats.saturated_commands)
        else:
            result = simulate(cfg, args.controller, tilt, args.duration)
    except ModelError as exc:       # past the natural deflection angle: nothing levitates
        raise UsageError(str(exc)) from None
    scores = score(result, cfg)
    report = write_run(args.out, result, scores, meta)
    print(f'{args.controller:9s} tilt {report["tilt_deg"]:4.1f} deg  std z1 '
          f'{report["std_m"][0] * 1e6:6.2f} um  peak {report["spectrum_peak_m"] * 1e6:6.3f} um '
          f'at {report["spectrum_peak_frequency_Hz"]:4.2f} Hz  touchdowns {report["touchdowns"]}')
    return 0


def _cmd_figures(args: argparse.Namespace, cfg: Any) -> int:
    from .sma.figures import make_paper_figures
    if not (math.isfinite(args.duration_scale) and 0.05 <= args.duration_scale <= 10.0):
        raise UsageError(f'--duration-scale {args.duration_scale} is outside [0.05, 10]')
    result = make_paper_figures(cfg, args.out, duration_scale=args.duration_scale)
    print(f'{len(result)} figures in {args.out}')
    return 0


def _cmd_figures_plate(args: argparse.Namespace) -> int:
    """Plate figures (core engine): PNGs, runs/ and figures.json in ``args.out``."""
    from .levitation.config import load_plate_config
    from .levitation.figures import FIGURES, make_plate_figures
    from .levitation.params import ScoreParams

    cfg = _load_config(load_plate_config, args)
    sp = ScoreParams()
    if args.duration < sp.settle_time + sp.segment:
        raise UsageError(f'--duration {args.duration:g} s is shorter than the settle time '
                         f'plus one spectrum segment ({sp.settle_time + sp.segment:g} s)')
    result = make_plate_figures(cfg, args.out, duration=args.duration)
    curves = result['fig09_std_vs_tilt']['curves']
    for row in zip(*(curves[c] for c in ('one-dof', 'modal-lqr'))):
        cells = [f'{r["std_um"]:6.2f} um' if r['status'] == 'ok' else f'{r["status"]:>9s}'
                 for r in row]
        print(f'tilt {row[0]["tilt_deg"]:4.1f} deg  std z1  1-DOF {cells[0]}  '
              f'modal LQR {cells[1]}')
    for deg in ('0', '7'):
        key = next(k for k in result if k.endswith(f'spectrum_tilt{deg}'))
        r = result[key]
        if r.get('peak_reduction_dB') is not None:
            print(f'tilt {deg} deg  band peak {r["peak_reduction_dB"]:5.1f} dB lower with the '
                  f'modal LQR (linear loop {r["linear_peak_reduction_dB"]:5.1f} dB)')
    print(f'{len(FIGURES)} figures and figures.json in {args.out}')
    return 0


def _cmd_demo(args: argparse.Namespace, cfg: Any) -> int:
    """
    Run the main job: the loop over DDS with a bag, the step table, and one score.

    1. ros engine, lockstep: sma_arm_sim, sma_setpoint, sma_ekf, sma_sliding_mode and
       sma_stress_pid as processes, step to 40 deg, recorded to ros_smc_step40/bag;
    2. core engine: steps to 20..60 deg with the two-part controller and the position-PID
       baseline (the paper's Figs. 5-6), and the same 40 deg step to compare engines.
    """
    import numpy as np
    if (args.out / 'ros_smc_step40' / 'bag').exists():
        raise UsageError(f'{args.out} holds a previous demo: remove it or choose --out')
    rows = []
    ros = _run_sma(cfg, 'step:40', 'smc', DEMO_DURATION_S, args.out / 'ros_smc_step40',
                   {'engine': 'ros', 'overrides': args.set}, engine='ros')
    _print_summary('step:40 (ros engine)', 'smc', ros)
    for controller in ('smc', 'pid'):
        for deg in DEMO_STEPS_DEG:
            spec = f'step:{deg}'
            out = args.out / f'core_{controller}_step{deg}'
            r = _run_sma(cfg, spec, controller, DEMO_DURATION_S, out,
                         {'engine': 'core', 'overrides': args.set})
            _print_summary(spec, controller, r)
            rows.append({'controller': controller, 'reference': spec, 'dir': str(out),
                         **{k: r.get(k) for k in ('settling_time_s', 'overshoot_percent',
                                                  'steady_state_error_deg',
                                                  'peak_temperature_degC',
                                                  'all_targets_met')}})
    from .sma.report import read_csv
    a = read_csv(args.out / 'ros_smc_step40' / 'timeseries.csv')
    b = read_csv(args.out / 'core_smc_step40' / 'timeseries.csv')
    n = min(len(a['t']), len(b['t']))
    engines_rms = math.degrees(float(np.sqrt(np.mean((a['theta'][:n] - b['theta'][:n]) ** 2))))
    smc = [r for r in rows if r['controller'] == 'smc']
    passed = sum(bool(r['all_targets_met']) for r in smc) + bool(ros['all_targets_met'])
    score = {'score': f'{passed}/{len(smc) + 1}',
             'description': 'sliding-mode steps (5 core, 1 over ROS) meeting settling <= 4 s, '
                            'overshoot <= 5 %, |ess| <= 0.2 deg, T <= A_f(sigma) + 10 C',
             'mean_settling_time_smc_s': sum(r['settling_time_s'] for r in smc) / len(smc),
             'ros_vs_core_theta_rms_deg': engines_rms,
             'ros_run': {k: ros.get(k) for k in ('settling_time_s', 'overshoot_percent',
                                                 'steady_state_error_deg', 'ros')},
             'runs': rows}
    (args.out / 'score.json').write_text(json.dumps(json_safe(score), indent=2) + '\n')
    print(f'score {score["score"]}  mean smc settling {score["mean_settling_time_smc_s"]:.2f} s'
          f'  ros vs core {engines_rms:.2e} deg RMS  -> {args.out}/score.json')
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``sma-levitation``; returns the exit status."""
    try:
        args = _parser().parse_args(argv)
        if args.command == 'run' and args.system == 'plate':
            return _cmd_run_plate(args)
        if args.command == 'figures' and args.system == 'plate':
            return _cmd_figures_plate(args)
        from .sma.config import load_sma_config
        cfg = _load_config(load_sma_config, args)
        handler = {'run': _cmd_run, 'figures': _cmd_figures, 'demo': _cmd_demo}
        return handler[args.command](args, cfg)
    except (UsageError, SpecError, ParamError, FileNotFoundError) as exc:
        print(f'sma-levitation: error: {exc}', file=sys.stderr)
        return EXIT_USAGE
    except RuntimeError as exc:       # a ROS run that could not start or finish
        print(f'sma-levitation: failed: {exc}', file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 130


if __name__ == '__main__':
    sys.exit(main())

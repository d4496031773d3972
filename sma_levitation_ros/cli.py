# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
``sma-levitation``: run a closed loop, regenerate the paper figures, run the demo.

Usage errors (bad reference, unknown ``--set`` key, value out of range) print one line
naming the problem and exit with status 2 before anything is written. ``demo`` exits
with status 1 when its score is not full. ``identify`` exits with 3 when it refuses the
bags (nothing written) and with 4 when it wrote a fit that carries warnings.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
from pathlib import Path
import sys
from typing import Any, Callable, Sequence

from .control.metrics import json_safe
from .control.setpoints import parse_reference, SpecError
from .params import ParamError, replace_flat
from .plotting import preload
from .sma.excitation import DEFAULT_PROGRAMME
from .sma.identify import DEFAULT_FIT

VOLTAGE = 'voltage'

__all__ = ['main']

EXIT_USAGE = 2
EXIT_MISSED = 1
EXIT_REFUSED = 3
EXIT_WARNINGS = 4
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
                          'ramp:DEG0,DEG1@SLOPE_DEG_PER_S | sine:MEAN_DEG,AMP_DEG,OMEGA_RAD_PER_S;'
                          ' open-loop: voltage[:PROGRAMME] (steps:V1,V2,...@PERIOD_S | '
                          'ramp:V0,V1,...@SLOPE_V_PER_S | pulses:V_FIRST,V_LAST,V_STEP@ON_S,'
                          'OFF_S | prbs:MEAN_V,AMP_V@BIT_S,DURATION_S[,SEED] | A+B; bare '
                          'voltage: sma_excitation.programme of the params file, shipped '
                          f'{DEFAULT_PROGRAMME})')
    sma.add_argument('--controller', choices=('smc', 'pid', 'open-loop'), default='smc',
                     help='smc: sliding mode + stress PID with EKF; pid: position PID; '
                          'open-loop: a voltage programme with safety stops, recorded to '
                          'DIR/bag (system identification)')
    sma.add_argument('--duration', type=_duration, default=None, metavar='S',
                     help="simulated seconds (default 8; open-loop: the programme's)")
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
    fsma.add_argument('--jobs', type=_count, default=0, metavar='J',
                      help='processes (default: one per core)')
    _common(fsma)
    fplate = fig_sys.add_parser('plate', help='Figs. 5-9 of the plate paper, the '
                                "closed loops' elastic mode and what the tilt changes "
                                '(core engine)')
    fplate.add_argument('--out', required=True, type=Path, metavar='DIR')
    fplate.add_argument('--duration', type=_duration, default=20.0, metavar='S',
                        help='simulated seconds of every run (default 20; at least 4)')
    _common(fplate, 'plate.yaml')

    rob = sub.add_parser('robustness', help='Monte Carlo of the SMA loop on plants that differ '
                         'from its model (core engine)')
    rob.add_argument('--samples', type=_count, default=200, metavar='N',
                     help='random plants, every parameter of the uncertainty set drawn at once '
                          '(default 200)')
    rob.add_argument('--seed', type=_count, default=1, metavar='S', help='draw seed (default 1)')
    rob.add_argument('--controller', choices=('smc', 'pid'), default='smc',
                     help='smc: sliding mode + stress PID with EKF; pid: position PID')
    rob.add_argument('--jobs', type=_count, default=0, metavar='J',
                     help='processes (default: one per core)')
    rob.add_argument('--duration', type=_duration, default=8.0, metavar='S',
                     help='simulated seconds per case (default 8)')
    rob.add_argument('--no-corners', action='store_true',
                     help='leave out the corners (each parameter alone at each end, at 20, '
                          '40 and 60 deg)')
    rob.add_argument('--out', required=True, type=Path, metavar='DIR', help='output folder')
    _common(rob)
    ident = sub.add_parser('identify', help="fit the arm model to a rig's bags",
                           description='Fit the SMA arm model to recorded bags (joint_states '
                           'position and effort, or the wire_voltage commands) and write a '
                           'params file with every model copy set to the fit, plus fit.json '
                           'and fit.png beside it. Exit status: 0 fit written; 2 usage error; '
                           '3 bags refused (nothing written); 4 fit written with warnings.')
    ident.add_argument('bags', nargs='+', type=Path, metavar='BAG', help='rosbag2 folders')
    ident.add_argument('--out', required=True, type=Path, metavar='FILE.yaml',
                       help='params file to write (fit.json and fit.png go beside it)')
    ident.add_argument('--fit', default=None, metavar='NAME,...',
                       help='parameters to fit, by name as in the params file (h0 or '
                            'wire.h0; transformation_shift moves A_s, A_f, M_s, M_f together; '
                            'default: ' + ','.join(n.rsplit('.', 1)[-1] for n in DEFAULT_FIT)
                            + ')')
    ident.add_argument('--fixed', type=Path, default=None, metavar='FILE.yaml',
                       help='params file with the priors and the held values (its sma_ekf '
                            'model; default: the shipped config/sma_arm.yaml); measure the '
                            'ambient temperature and set it here')
    ident.add_argument('--spread', default=None, metavar='NAME=VALUE,...',
                       help='95 %% spreads of held priors, which the intervals include: '
                            'degC for a temperature, else a factor or a percentage '
                            '(default: ambient_temperature=1, h2=x2 when held; e.g. '
                            'length=1%%)')

    demo = sub.add_parser('demo', help='the main job: closed loops, figures and a score')
    demo.add_argument('--out', type=Path, default=Path('out/demo'), metavar='DIR',
                      help='output folder (default out/demo)')
    _common(demo)
    return p


def _count(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'{text!r} is not a whole number') from None
    if not 0 <= value <= 1_000_000:
        raise argparse.ArgumentTypeError(f'{text} is outside [0, 1000000]')
    return value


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
        preload()                   # not after the last sample (plotting.preload)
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


def _programme_spec(reference: str, controller: str) -> str | None:
    """Return the programme of ``--reference voltage[:SPEC]`` (None: an angle reference)."""
    kind, sep, rest = reference.strip().partition(':')
    if kind.strip() != VOLTAGE:
        if controller == 'open-loop':
            raise UsageError(f'--controller open-loop needs --reference {VOLTAGE}[:PROGRAMME], '
                             f'not {reference!r}')
        return None
    if controller != 'open-loop':
        raise UsageError(f'--reference {reference!r} is a voltage programme: it needs '
                         '--controller open-loop')
    return rest if sep else None


def _cmd_open_loop(args: argparse.Namespace, cfg: Any, programme: str | None) -> int:
    """
    Play a voltage programme with its safety stops; record DIR/bag as a rig would.

    Core engine: the rig's topics only (joint_states with effort, wire_voltage). Ros
    engine: sma_arm_sim, sma_ekf and sma_excitation as processes, every topic recorded.
    """
    from .sma.figures import plot_timeseries
    from .sma.report import write_csv

    if args.realtime and args.engine != 'ros':
        raise UsageError('--realtime needs --engine ros')
    if args.compose:
        raise UsageError('--compose: the open loop has no controllers to compose '
                         '(sma_excitation keeps its own process)')
    # the params file's sma_excitation section, with the programme of --reference if given
    excitation = replace_flat(cfg.excitation, {} if programme is None
                              else {'programme': programme})   # ParamError: bad programme
    cfg = dataclasses.replace(cfg, excitation=excitation)
    spec = excitation.programme_object().spec
    duration = args.duration or excitation.programme_object().duration
    out: Path = args.out
    if (out / 'bag').exists():
        raise UsageError(f'{out / "bag"} exists: choose another --out')
    meta: dict[str, Any] = {}
    if args.engine == 'ros':
        from .engine.sma_ros import OPEN_LOOP, run_sma_ros
        preload()
        data, stats = run_sma_ros(cfg, spec, OPEN_LOOP, duration, out, realtime=args.realtime)
        diag = stats.diagnostics.get('sma_excitation', {})
        stops: list[dict[str, Any]] = []
        n_stops = int(diag.get('safety_stops', 0))
        cutoffs = int(stats.diagnostics.get('sma_arm_sim', {}).get('temperature_cutoffs', 0))
        meta = {'ros': stats.as_dict(), 'mode': 'realtime' if args.realtime else 'lockstep'}
    else:
        from .sma.bag import write_arm_bag
        from .sma.open_loop import simulate_open_loop
        run = simulate_open_loop(cfg, excitation, duration)
        out.mkdir(parents=True, exist_ok=True)
        data = run.table
        write_arm_bag(out / 'bag', data['t'], data['theta_measured'], run.applied, data['V'],
                      joint_name=cfg.sim.joint_name)
        stops = [{'t_s': t, 'reason': r} for t, r in run.stops]
        n_stops, cutoffs = len(stops), run.cutoffs
    write_csv(data, out / 'timeseries.csv')
    wire = cfg.sim.wire
    af = wire.austenite_finish + data['sigma'] / wire.stress_influence_austenite
    report = {'engine': args.engine, 'controller': 'open-loop', 'programme': spec,
              'duration_s': duration, 'overrides': args.set,
              'params_file': str(args.params) if args.params else 'config/sma_arm.yaml',
              'bag': str(out / 'bag'), **meta,
              'safety_stop_count': n_stops, 'safety_stops': stops,
              'temperature_cutoffs': cutoffs,
              'angle_range_deg': [math.degrees(float(data['theta'].min())),
                                  math.degrees(float(data['theta'].max()))],
              'peak_temperature_degC': float(data['T'].max()),
              'peak_temperature_above_af_degC': float((data['T'] - af).max()),
              'peak_voltage_V': float(data['V'].max())}
    (out / 'report.json').write_text(json.dumps(json_safe(report), indent=2) + '\n')
    plot_timeseries(data, out / 'run.png', title=f'open-loop  {spec}')
    lo, hi = report['angle_range_deg']
    print(f'open-loop {spec}  {duration:g} s  angle {lo:.1f}..{hi:.1f} deg  '
          f'T_max {report["peak_temperature_degC"]:.1f} C  {n_stops} safety stops  '
          f'-> {out / "bag"}')
    return 0


def _cmd_run(args: argparse.Namespace, cfg: Any) -> int:
    if args.controller == 'open-loop':
        return _cmd_open_loop(args, cfg, _programme_spec(args.reference, args.controller))
    _programme_spec(args.reference, args.controller)
    args.duration = args.duration or 8.0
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
    meta = {'engine': args.engine, 'controller': args.controller, 'plant': cfg.sim.model.kind,
            'overrides': args.set,
            'params_file': str(args.params) if args.params else 'config/plate.yaml'}
    try:
        if args.engine == 'ros':
            from .engine.plate_ros import run_plate_ros
            if (args.out / 'bag').exists():
                raise UsageError(f'{args.out / "bag"} exists: choose another --out')
            PlateModel(cfg.sim.plate, cfg.sim.units, cfg.sim.magnet).operating_point(
                cfg.sim.magnet.tilt if tilt is None else tilt)    # refuse before starting
            preload()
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
          f'{report["std_m"][0] * 1e6:6.2f} um  resonance {report["resonance_peak_m"] * 1e6:6.3f} '
          f'um at {report["resonance_peak_frequency_Hz"]:4.2f} Hz  '
          f'touchdowns {report["touchdowns"]}')
    return 0


def _cmd_figures(args: argparse.Namespace, cfg: Any) -> int:
    import os
    from .sma.figures import make_paper_figures
    if not (math.isfinite(args.duration_scale) and 0.05 <= args.duration_scale <= 10.0):
        raise UsageError(f'--duration-scale {args.duration_scale} is outside [0.05, 10]')
    result = make_paper_figures(cfg, args.out, duration_scale=args.duration_scale,
                                jobs=args.jobs or os.cpu_count() or 1)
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
        if r.get('resonance_reduction_dB') is not None:
            b = r['curves']['one-dof']
            print(f'tilt {deg} deg  1-DOF resonance at {b["resonance_frequency_Hz"]:4.1f} Hz '
                  f'{r["resonance_reduction_dB"]:5.1f} dB above the modal LQR there')
    print(f'{len(FIGURES)} figures and figures.json in {args.out}')
    return 0


def _cmd_robustness(args: argparse.Namespace, cfg: Any) -> int:
    """Corners and random draws of the uncertainty set: cases.csv, summary.json, figures."""
    import os
    import time
    from .sma.robustness import corner_cases, random_cases, run_cases, summarize, write_outputs

    cases = [] if args.no_corners else corner_cases()
    cases += random_cases(args.samples, args.seed)
    if not cases:
        raise UsageError('nothing to run: --samples 0 with --no-corners')
    jobs = args.jobs or os.cpu_count() or 1
    t0 = time.monotonic()

    tty = sys.stderr.isatty()
    shown = [-1]

    def progress(done: int, total: int) -> None:
        step = 10 * done // total           # a line per tenth, or a bar on a terminal
        if not tty and step == shown[0] and done < total:
            return
        shown[0] = step
        bar = '#' * (30 * done // total)
        start = '\r' if tty else ''
        end = '' if tty and done < total else '\n'
        print(f'{start}[{bar:30s}] {done}/{total} cases, {time.monotonic() - t0:5.1f} s',
              end=end, file=sys.stderr, flush=True)
    rows = run_cases(cfg, cases, args.controller, args.duration, jobs=jobs, progress=progress)
    summary = summarize(rows)
    summary.update(controller=args.controller, seed=args.seed, duration_s=args.duration,
                   wall_time_s=time.monotonic() - t0)
    write_outputs(args.out, rows, summary)
    rate = summary['draw_pass_rate']
    corner = summary['corner_pass_rate']
    print(f'{args.controller}: draws {"-" if rate is None else f"{100 * rate:.1f} %"} passed '
          f'({summary["draws"]}), corners {"-" if corner is None else f"{100 * corner:.1f} %"} '
          f'({summary["corners"]}); ran away {summary["draws_ran_away"]}, cut off '
          f'{summary["draws_cut_off"]}  -> {args.out}')
    return 0


def _cmd_demo(args: argparse.Namespace, cfg: Any) -> int:
    """
    Run the main job: the loop over DDS with a bag, the step table, and one score.

    1. ros engine, lockstep: sma_arm_sim, sma_setpoint, sma_ekf, sma_sliding_mode and
       sma_stress_pid as processes, step to 40 deg, recorded to ros_smc_step40/bag;
    2. core engine: steps to 20..60 deg with the two-part controller and the position-PID
       baseline (the paper's Figs. 5-6), and the same 40 deg step to compare engines.

    The score counts the sliding-mode runs that meet every target; the return value is
    :data:`EXIT_MISSED` unless all of them do.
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
    missed = [r['reference'] for r in smc if not r['all_targets_met']]
    missed += [] if ros['all_targets_met'] else ['step:40 (ros engine)']
    score['all_targets_met'] = not missed
    (args.out / 'score.json').write_text(json.dumps(json_safe(score), indent=2) + '\n')
    print(f'score {score["score"]}  mean smc settling {score["mean_settling_time_smc_s"]:.2f} s'
          f'  ros vs core {engines_rms:.2e} deg RMS  -> {args.out}/score.json')
    if missed:
        print(f'sma-levitation: score {score["score"]}: missed the targets: '
              f'{", ".join(missed)}', file=sys.stderr)
        return EXIT_MISSED
    return 0


def _cmd_identify(args: argparse.Namespace) -> int:
    """Fit the model to the bags; write the params file, fit.json and fit.png."""
    from .sma.bag import BagError, read_arm_bag
    from .sma.config import load_sma_config
    from .sma.identify import DEFAULT_FIT, identify, IdentifyError, resolve_fit_names, \
        resolve_spreads, write_fit

    notes: list[str] = []
    cfg = load_sma_config(args.fixed, (), notes)
    for note in notes:
        print(f'note: {note}', file=sys.stderr)
    names = resolve_fit_names(args.fit.split(',')) if args.fit is not None else DEFAULT_FIT
    spreads = resolve_spreads(args.spread.split(',')) if args.spread is not None else {}
    clash = [n for n in spreads if n in names]
    if clash:
        raise UsageError(f'--spread {clash[0]}: it is fitted; a spread is for a held prior')
    if args.out.exists() and args.out.is_dir():
        raise UsageError(f'--out {args.out} is a folder: name the params file to write')
    progress = _Progress()
    try:
        recs = []
        for bag in args.bags:
            progress(f'reading {bag}')
            recs.append(read_arm_bag(bag, joint_name=cfg.ekf.loop.joint_name,
                                     max_voltage=cfg.ekf.max_voltage))
        result = identify(recs, cfg.ekf.model, names, substeps=cfg.sim.sensor.substeps,
                          progress=progress, spreads=spreads)
    except (BagError, IdentifyError) as exc:
        progress.done()
        print(f'sma-levitation: refused: {exc}', file=sys.stderr)
        return EXIT_REFUSED
    progress.done()
    folder = write_fit(result, cfg, recs, args.out)
    units = {n: result.as_dict()['fit'][n]['unit'] for n in result.names}
    for n, v, p, c, d in zip(result.names, result.values, result.prior, result.ci95,
                             result.ci95_data):
        print(f'{n:34s} {v:12.6g} +- {c:8.2g} {units[n]:15s} (data alone +- {d:.2g}; '
              f'prior {p:.6g})')
    print(f'residual {result.rms_deg:.3f} deg RMS, sensor noise {result.noise_deg:.3f} deg, '
          f'{result.simulations} replays in {result.elapsed_s:.0f} s -> {args.out}, '
          f'{folder / "fit.json"}, {folder / "fit.png"}')
    for note in result.notes:
        print(f'note: {note}')
    for warning in result.warnings:
        print(f'sma-levitation: warning: {warning}', file=sys.stderr)
    return EXIT_WARNINGS if result.warnings else 0


class _Progress:
    """One progress line on stderr: rewritten in place on a terminal, else one per step."""

    def __init__(self) -> None:
        self.tty = sys.stderr.isatty()
        self.width = 0

    def __call__(self, text: str) -> None:
        line = f'identify: {text}'
        if self.tty:
            print('\r' + line.ljust(self.width), end='', file=sys.stderr, flush=True)
            self.width = len(line)
        else:
            print(line, file=sys.stderr, flush=True)

    def done(self) -> None:
        if self.tty and self.width:
            print(file=sys.stderr)
            self.width = 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``sma-levitation``; returns the exit status."""
    try:
        args = _parser().parse_args(argv)
        if args.command == 'identify':
            return _cmd_identify(args)
        if args.command == 'run' and args.system == 'plate':
            return _cmd_run_plate(args)
        if args.command == 'figures' and args.system == 'plate':
            return _cmd_figures_plate(args)
        from .sma.config import load_sma_config
        cfg = _load_config(load_sma_config, args)
        handler = {'run': _cmd_run, 'figures': _cmd_figures, 'demo': _cmd_demo,
                   'robustness': _cmd_robustness}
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

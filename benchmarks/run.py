# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Benchmarks of sma_levitation_ros against their floors, measured in one run.

``./dev bench [--duration S] [--out DIR] [--only SECTION,...]`` prints a table and writes
DIR/benchmarks.json (default out/benchmarks). Sections:

- ``floor``: bare rclpy nodes (benchmarks/floor.py) in each loop's process layout:
  a 4-process ring at 1 kHz (the SMA cascade's depth) and a 2-process ring at 1 and
  2 kHz (the plate's), real time and lockstep.
- ``sma``: sma_arm_sim, sma_ekf, sma_sliding_mode, sma_stress_pid (and sma_setpoint at
  100 Hz) at 1 kHz real time; ``plate``: plate_sim and plate_modal_lqr at 1 and 2 kHz.
- ``lockstep``: both loops in lockstep over DDS (simulated seconds per wall second),
  without a recorder (as the floor) and through the runner with its recorder
  (``*_recorded``, what ``sma-levitation run --engine ros`` does).
- ``compose``: the SMA cascade with the EKF and both controllers in one ``sma_composed``
  process, at 1 kHz real time and in lockstep through the runner.
- ``startup``: ``sma-levitation run sma --engine ros`` as a command: seconds from the
  command to the first sample and from the last sample to its exit (table, CSV and
  figure written), separate processes and composed.
- ``core``: the core engines (SMA with EKF at 1 kHz, plate at 10 kHz) and the same SMA
  loop written as python-control NonlinearIOSystems (``input_output_response``).

Real-time figures come from the simulators' own counters (their last /diagnostics):
commands per published sample, the share of samples answered within one period, the
latency from publishing a sample to the first command after it (p50/p99), and CPU per
process from /proc over the run. Every package figure is also given as a ratio to its
floor from the same invocation. Not part of the test suite: timings depend on the machine.
"""

from __future__ import annotations

import argparse
import json
import math
import os
from pathlib import Path
import random
import statistics
import subprocess
import sys
import tempfile
import time
from typing import Any, Sequence

import numpy as np

HERE = Path(__file__).resolve().parent
CLK_TCK = os.sysconf('SC_CLK_TCK')


# ----------------------------------------------------------------------------- helpers
def cpu_seconds(pid: int) -> float:
    """User + system CPU time of a process (s), 0 if it is gone."""
    try:
        fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    except OSError:
        return 0.0
    return (int(fields[11]) + int(fields[12])) / CLK_TCK


def domain_env() -> dict[str, str]:
    """
    Environment of one measurement: its own domain, discovery on this host only.

    The package's node environment (``ros_env``: its Fast DDS profile too), for the
    floors as for the package's loops.
    """
    from sma_levitation_ros.engine.processes import ros_env
    env = ros_env(random.Random(time.monotonic_ns()).randint(140, 230))
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    return env


def latency_summary(lat: Sequence[float], samples: int, commands: int, answered: int,
                    within: int, period: float) -> dict[str, float]:
    """Return the real-time figures of one loop."""
    lat = np.asarray(lat, dtype=float)
    return {
        'rate_Hz': 1.0 / period,
        'samples': samples,
        'commands_per_tick': commands / max(samples, 1),
        'within_period': within / max(samples, 1),
        'answered': answered / max(samples, 1),
        'latency_p50_ms': float(np.percentile(lat, 50)) * 1e3 if lat.size else math.nan,
        'latency_p99_ms': float(np.percentile(lat, 99)) * 1e3 if lat.size else math.nan,
    }


# ------------------------------------------------------------------------------- floor
def floor_ring(depth: int, rate: float, duration: float, mode: str) -> dict[str, Any]:
    """Bare rclpy ring of ``depth`` processes (source plus depth-1 relays)."""
    env = domain_env()
    # message type of each hop, as in the SMA chain: JointState ... FluidPressure, Float64
    hops = (['joint'] * (depth - 2) + ['pressure', 'float64'])[-depth:] if depth >= 3 \
        else ['joint', 'float64']
    procs = []
    with tempfile.TemporaryDirectory() as tmp:
        result = Path(tmp) / 'source.json'
        floor = [sys.executable, str(HERE / 'floor.py')]
        topics = [f's{i}' for i in range(depth - 1)] + ['cmd']
        try:
            for i in range(depth - 1):
                procs.append(subprocess.Popen(
                    floor + ['relay', '--input', topics[i], '--in-type', hops[i],
                             '--out', topics[i + 1], '--out-type', hops[i + 1]], env=env))
            src = subprocess.Popen(floor + ['source', '--input', 'cmd', '--in-type', hops[-1],
                                            '--out', 's0', '--rate', str(rate), '--duration',
                                            str(duration), '--mode', mode,
                                            '--result', str(result)], env=env)
            procs.append(src)
            started = Path(str(result) + '.started')
            deadline = time.monotonic() + 60.0
            while not started.exists():
                if time.monotonic() > deadline or src.poll() is not None:
                    raise RuntimeError('floor ring did not start')
                time.sleep(0.05)
            cpu0 = [cpu_seconds(p.pid) for p in procs]
            t0 = time.monotonic()
            src.wait(timeout=duration + 60.0)
            wall = time.monotonic() - t0
            cpu = [cpu_seconds(p.pid) - c for p, c in zip(procs, cpu0)]
            r = json.loads(result.read_text())
            cpu[-1] = r['cpu_s']                      # the source has exited: its own count
        finally:
            for p in procs:
                if p.poll() is None:
                    p.send_signal(2)
            for p in procs:
                try:
                    p.wait(timeout=5)
                except subprocess.TimeoutExpired:
                    p.kill()
    out = latency_summary(r['latencies_s'], r['samples'], r['commands'], r['answered'],
                          r['within_period'], r['period_s'])
    out['sim_s_per_wall_s'] = r['samples'] * r['period_s'] / r['wall_s']
    names = [f'relay{i + 1}' for i in range(depth - 1)] + ['source']
    out['cpu_percent'] = {n: 100.0 * c / wall for n, c in zip(names, cpu)}
    return out


# ----------------------------------------------------------------------------- package
class LoopRun:
    """Package nodes as processes, started by their ~/start services, watched by a node."""

    def __init__(self, sections: dict[str, Any], namespace: str, start: Sequence[str],
                 lockstep: bool, sim: str, compose: Sequence[str] = ()) -> None:
        from sma_levitation_ros.engine.loop import COMPOSED
        from sma_levitation_ros.engine.processes import NodeProcess
        from sma_levitation_ros.params import format_params_yaml

        self.tmp = tempfile.TemporaryDirectory()
        tmp = Path(self.tmp.name)
        params = tmp / 'params.yaml'
        params.write_text(format_params_yaml(sections, comments=False))
        self.env = domain_env()
        self.namespace, self.start_names, self.lockstep, self.sim = (
            namespace, start, lockstep, sim)
        args = ['-r', f'__ns:={namespace}', '--params-file', str(params)]
        sim_time = ['-p', 'use_sim_time:=true'] if lockstep else []
        self.procs = [NodeProcess(name, args + (sim_time if name != sim else []), self.env,
                                  tmp) for name in sections if name not in compose]
        if compose:
            self.procs.append(NodeProcess(COMPOSED, args + sim_time, self.env, tmp,
                                          args=['--nodes', ','.join(compose)]))

    def run(self, duration: float, need_sub: dict[str, int]) -> dict[str, Any]:
        """Start, wait until the simulator reports the stop time, return its figures."""
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.node import Node
        from rosgraph_msgs.msg import Clock
        from rclpy.qos import qos_profile_sensor_data
        from sma_levitation_ros.engine.loop import call_start, wait_for_graph
        from sma_levitation_ros.engine.processes import stop_all
        from sma_levitation_ros.nodes.runtime import make_executor

        os.environ['ROS_DOMAIN_ID'] = self.env['ROS_DOMAIN_ID']
        context = rclpy.Context()
        rclpy.init(context=context, domain_id=int(self.env['ROS_DOMAIN_ID']))
        node = Node('bench_watch', namespace=self.namespace, context=context)
        diag: dict[str, str] = {}
        self.all_diag: dict[str, dict[str, str]] = {}
        clock = {'t': 0.0, 'wall': 0.0}

        def on_diag(msg: DiagnosticArray) -> None:
            for st in msg.status:
                self.all_diag[st.name] = {kv.key: kv.value for kv in st.values}
                if self.sim in st.name:
                    diag.clear()
                    diag.update({kv.key: kv.value for kv in st.values})
                    diag['_message'] = st.message

        def on_clock(msg: Clock) -> None:
            clock['t'] = msg.clock.sec + msg.clock.nanosec * 1e-9
            clock['wall'] = time.monotonic()
        node.create_subscription(DiagnosticArray, '/diagnostics', on_diag, 50)
        if self.lockstep:
            node.create_subscription(Clock, '/clock', on_clock, qos_profile_sensor_data)
        executor = make_executor(context)
        executor.add_node(node)
        try:
            wait_for_graph(node, executor, self.procs, need_sub, 60.0)
            for target in self.start_names:
                call_start(node, executor, target, 30.0)
            cpu0 = {p.name: cpu_seconds(p.proc.pid) for p in self.procs}
            t0 = time.monotonic()
            limit = t0 + (duration + 5.0 if not self.lockstep else 600.0)
            while time.monotonic() < limit:
                executor.spin_once(timeout_sec=0.05)
                if diag.get('_message', '').startswith('finished'):
                    break
            wall = time.monotonic() - t0
            if self.lockstep and clock['wall']:
                wall = clock['wall'] - t0
            cpu = {p.name: 100.0 * (cpu_seconds(p.proc.pid) - cpu0[p.name]) / wall
                   for p in self.procs}
            if not diag.get('_message', '').startswith('finished'):
                raise RuntimeError(f'{self.sim} did not finish: {diag}')
        finally:
            stop_all(self.procs)
            node.destroy_node()
            rclpy.try_shutdown(context=context)
            self.tmp.cleanup()
        return {'diag': diag, 'wall_s': wall, 'cpu_percent': cpu, 'nodes': self.all_diag}


def _sim_figures(res: dict[str, Any], period: float, duration: float) -> dict[str, Any]:
    d = res['diag']
    samples = int(d['samples'])
    out = {
        'rate_Hz': 1.0 / period, 'samples': samples,
        'commands_per_tick': int(d['commands']) / max(samples, 1),
        'within_period': int(d['samples_answered_within_period']) / max(samples, 1),
        'answered': int(d['samples_answered']) / max(samples, 1),
        'latency_p50_ms': float(d.get('command_latency_p50_ms', 'nan')),
        'latency_p99_ms': float(d.get('command_latency_p99_ms', 'nan')),
        'missed_deadlines': int(d['missed_deadlines']),
        'sim_s_per_wall_s': duration / res['wall_s'],
        'cpu_percent': res['cpu_percent'],
        'node_diagnostics': res['nodes'],
    }
    return out


#: the nodes ``sma_composed`` runs in the composed rows
COMPOSED_NODES = ('sma_ekf', 'sma_sliding_mode', 'sma_stress_pid')


def sma_loop(duration: float, lockstep: bool, compose: bool = False) -> dict[str, Any]:
    """Run the SMA cascade (smc) on a 40 deg step (``compose``: in one sma_composed)."""
    from sma_levitation_ros.engine.sma_ros import NAMESPACE, _node_sections
    from sma_levitation_ros.interfaces.loops import graph_needs, loop_nodes, started_nodes
    from sma_levitation_ros.sma.config import load_sma_config

    cfg = load_sma_config()
    sec = _node_sections(cfg, 'step:40', 'smc', duration, lockstep)
    sections = {n: sec[n] for n in loop_nodes('sma', 'smc')}
    need = graph_needs('sma', 'smc', lockstep)          # no recorder here
    run = LoopRun(sections, NAMESPACE, started_nodes('sma', lockstep, 'smc'), lockstep,
                  'sma_arm_sim', compose=COMPOSED_NODES if compose else ())
    return _sim_figures(run.run(duration, need), 1.0 / cfg.sim.sample_rate, duration)


def recorded_lockstep(system: str, duration: float, compose: bool = False) -> dict[str, Any]:
    """Lockstep through the runner, recorded to a bag: simulated s per wall s of the run."""
    with tempfile.TemporaryDirectory() as tmp:
        if system == 'sma':
            from sma_levitation_ros.engine.sma_ros import run_sma_ros
            from sma_levitation_ros.sma.config import load_sma_config
            _, stats = run_sma_ros(load_sma_config(), 'step:40', 'smc', duration,
                                   Path(tmp) / 'run', compose=compose)
        else:
            from sma_levitation_ros.engine.plate_ros import run_plate_ros
            from sma_levitation_ros.levitation.config import load_plate_config
            _, stats = run_plate_ros(load_plate_config(), 'modal-lqr', None, duration,
                                     Path(tmp) / 'run')
    d = stats.as_dict()
    return {'sim_s_per_wall_s': d['real_time_factor'], 'samples': d['samples'],
            'missed_deadlines': d['missed_deadlines'], 'run_wall_s': d['run_wall_s'],
            'wall_time_s': d['wall_time_s']}


def startup(duration: float, compose: bool = False) -> dict[str, Any]:
    """``sma-levitation run sma --engine ros`` as a command: where its wall time goes."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / 'run'
        cmd = [sys.executable, '-m', 'sma_levitation_ros.cli', 'run', 'sma', '--engine',
               'ros', '--reference', 'step:40', '--duration', f'{duration:g}', '--out',
               str(out)] + (['--compose'] if compose else [])
        t0 = time.monotonic()
        done = subprocess.run(cmd, env=domain_env(), capture_output=True, text=True,
                              timeout=300, check=False)
        t1 = time.monotonic()
        if done.returncode != 0:
            raise RuntimeError(f'exit {done.returncode}: {done.stderr.strip()[-300:]}')
        ros = json.loads((out / 'report.json').read_text())['ros']
    return {'command_to_first_sample_s': ros['started_monotonic_s'] - t0,
            'last_sample_to_exit_s': t1 - ros['last_sample_monotonic_s'],
            'run_wall_s': ros['run_wall_s'], 'total_s': t1 - t0,
            'sim_s_per_wall_s': ros['real_time_factor']}


def plate_loop(duration: float, rate: float, lockstep: bool) -> dict[str, Any]:
    """plate_sim and plate_modal_lqr at ``rate`` (Hz) on the shipped disturbance."""
    from sma_levitation_ros.engine.plate_ros import NAMESPACE
    from sma_levitation_ros.levitation.config import load_plate_config
    from sma_levitation_ros.params import replace_flat

    cfg = load_plate_config(None, [f'sample_rate={rate:g}'])
    sections = {
        'plate_sim': replace_flat(cfg.sim, {'node.lockstep': lockstep, 'node.autostart': False,
                                            'node.stop_time': duration}),
        'plate_modal_lqr': replace_flat(cfg.modal_lqr, {'loop.lockstep': lockstep}),
    }
    need = {'gap_sensors': 1, 'coil_voltage': 1}
    if lockstep:
        need['/clock'] = 2
    run = LoopRun(sections, NAMESPACE, ('plate_sim',), lockstep, 'plate_sim')
    return _sim_figures(run.run(duration, need), 1.0 / rate, duration)


# -------------------------------------------------------------------------------- core
def core_sma(duration: float, repeats: int = 5) -> dict[str, Any]:
    """
    Core engine: SMA arm, EKF, sliding mode and stress PID at 1 kHz.

    The median of ``repeats`` runs of ``duration`` s (one run is a few ms since the loop
    is compiled: one preemption on a shared machine would decide a single one).
    """
    from sma_levitation_ros.control.setpoints import parse_reference
    from sma_levitation_ros.sma.closed_loop import simulate
    from sma_levitation_ros.sma.config import load_sma_config

    cfg = load_sma_config()
    simulate(cfg, parse_reference('step:40'), 'smc', 0.01)      # kernels loaded
    walls = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = simulate(cfg, parse_reference('step:40'), 'smc', duration)
        walls.append(time.perf_counter() - t0)
    wall = statistics.median(walls)
    return {'sim_s_per_wall_s': duration / wall, 'us_per_sample': wall / len(out['t']) * 1e6,
            'runs_sim_s_per_wall_s': [duration / w for w in walls],
            'final_deg': math.degrees(out['theta'][-1])}


def core_plate(duration: float, rate: float = 10000.0, plant: str = 'shell'
               ) -> dict[str, Any]:
    """Core engine: plate simulator (``plant``: plate_sim's model.kind) and modal LQR."""
    from sma_levitation_ros.levitation.closed_loop import build, simulate
    from sma_levitation_ros.levitation.config import load_plate_config

    cfg = load_plate_config(None, [f'sample_rate={rate:g}', f'model.kind={plant}'])
    simulate(cfg, 'modal-lqr', duration=0.01)                     # model and kernels loaded
    t0 = time.perf_counter()
    out = simulate(cfg, 'modal-lqr', duration=duration)
    wall = time.perf_counter() - t0
    return {'sim_s_per_wall_s': duration / wall, 'us_per_sample': wall / len(out['t']) * 1e6,
            'rate_Hz': rate, 'plant': plant, 'modal_coordinates': build(cfg, 'modal-lqr')[0]
            .model.count}


def python_control_sma(duration: float) -> dict[str, Any]:
    """Run the SMA loop as a python-control user would write it; see pycontrol_sma.py."""
    sys.path.insert(0, str(HERE))
    from pycontrol_sma import compare
    return compare(duration)


# --------------------------------------------------------------------------------- main
SECTIONS = ('floor', 'sma', 'plate', 'lockstep', 'compose', 'startup', 'core')


def run(duration: float, only: Sequence[str]) -> dict[str, Any]:
    """Every selected measurement; ratios where a floor was measured too."""
    res: dict[str, Any] = {'duration_s': duration, 'cores': os.cpu_count(),
                           'python': sys.version.split()[0]}

    def step(key: str, fn: Any, *args: Any) -> None:
        print(f'bench: {key} ...', file=sys.stderr, flush=True)
        try:
            res[key] = fn(*args)
        except Exception as exc:  # noqa: BLE001 - one failed measurement is reported
            res[key] = {'error': f'{type(exc).__name__}: {exc}'}

    if 'floor' in only:
        step('floor_ring4_1kHz', floor_ring, 4, 1000.0, duration, 'realtime')
        step('floor_ring2_1kHz', floor_ring, 2, 1000.0, duration, 'realtime')
        step('floor_ring2_2kHz', floor_ring, 2, 2000.0, duration, 'realtime')
        step('floor_ring4_lockstep', floor_ring, 4, 1000.0, min(duration, 5.0), 'lockstep')
        step('floor_ring2_lockstep', floor_ring, 2, 1000.0, min(duration, 5.0), 'lockstep')
    if 'sma' in only:
        step('sma_1kHz', sma_loop, duration, False)
    if 'plate' in only:
        step('plate_1kHz', plate_loop, duration, 1000.0, False)
        step('plate_2kHz', plate_loop, duration, 2000.0, False)
    if 'lockstep' in only:
        step('sma_lockstep', sma_loop, min(duration, 2.0), True)
        step('plate_lockstep', plate_loop, min(duration, 2.0), 1000.0, True)
        step('sma_lockstep_recorded', recorded_lockstep, 'sma', min(duration, 4.0))
        step('plate_lockstep_recorded', recorded_lockstep, 'plate', min(duration, 4.0))
    if 'compose' in only:
        step('sma_1kHz_composed', sma_loop, duration, False, True)
        step('sma_lockstep_composed', sma_loop, min(duration, 2.0), True, True)
        step('sma_lockstep_composed_recorded', recorded_lockstep, 'sma', min(duration, 4.0),
             True)
    if 'startup' in only:
        step('startup_sma_2s', startup, 2.0)
        step('startup_sma_2s_composed', startup, 2.0, True)
    if 'core' in only:
        step('core_sma_1kHz', core_sma, 5.0)
        step('core_plate_10kHz', core_plate, 2.0)
        step('core_plate_1kHz', core_plate, 20.0, 1000.0)
        step('core_plate_10kHz_five_mode', core_plate, 2.0, 10000.0, 'five-mode')
        step('python_control_sma', python_control_sma, 2.0)
    return res


#: package measurement -> its floor
RATIO_PAIRS = {'sma_1kHz': 'floor_ring4_1kHz', 'plate_1kHz': 'floor_ring2_1kHz',
               'plate_2kHz': 'floor_ring2_2kHz', 'sma_lockstep': 'floor_ring4_lockstep',
               'plate_lockstep': 'floor_ring2_lockstep',
               'sma_1kHz_composed': 'floor_ring4_1kHz',
               'sma_lockstep_composed': 'floor_ring4_lockstep',
               'sma_lockstep_recorded': 'floor_ring4_lockstep',
               'plate_lockstep_recorded': 'floor_ring2_lockstep',
               'sma_lockstep_composed_recorded': 'floor_ring4_lockstep'}


def ratios(res: dict[str, Any]) -> dict[str, float]:
    """Package figures over their floors (same invocation)."""
    out = {}
    for pkg, floor in RATIO_PAIRS.items():
        a, b = res.get(pkg, {}), res.get(floor, {})
        for key in ('commands_per_tick', 'within_period', 'latency_p50_ms', 'latency_p99_ms',
                    'sim_s_per_wall_s'):
            if key in a and key in b and b[key]:
                out[f'{pkg}.{key}'] = a[key] / b[key]
    return out


#: (key, figure, target, higher is better): issue #19's
TARGETS = (
    ('ratio:sma_1kHz.commands_per_tick', '', 0.98, True),
    ('ratio:sma_1kHz.within_period', '', 0.95, True),
    ('sma_1kHz_composed', 'commands_per_tick', 0.99, True),
    ('sma_1kHz_composed', 'within_period', 0.97, True),
    ('sma_lockstep_recorded', 'sim_s_per_wall_s', 1.0, True),
    ('plate_lockstep_recorded', 'sim_s_per_wall_s', 2.0, True),
    ('sma_lockstep_composed_recorded', 'sim_s_per_wall_s', 3.0, True),
    ('startup_sma_2s', 'command_to_first_sample_s', 5.0, False),
    ('startup_sma_2s', 'last_sample_to_exit_s', 3.0, False),
    ('startup_sma_2s_composed', 'command_to_first_sample_s', 5.0, False),
    ('startup_sma_2s_composed', 'last_sample_to_exit_s', 3.0, False),
    ('plate_2kHz', 'commands_per_tick', 0.97, True),
    ('core_sma_1kHz', 'sim_s_per_wall_s', 300.0, True),
    ('core_plate_10kHz', 'sim_s_per_wall_s', 20.0, True),
    ('python_control_sma', 'speedup', 10.0, True),
)


def table(res: dict[str, Any]) -> str:
    """Plain-text summary."""
    rows = ['measurement                      cmd/tick  within  p50 ms  p99 ms  sim s/wall s  '
            'CPU % per process']
    for key, r in res.items():
        if not isinstance(r, dict) or key in ('ratios', 'targets'):
            continue
        if 'error' in r:
            rows.append(f'{key:<32} error: {r["error"]}')
            continue

        def f(name: str, fmt: str) -> str:
            v = r.get(name)
            return format(v, fmt) if isinstance(v, (int, float)) else '-'
        if 'command_to_first_sample_s' in r:
            rows.append(f'{key:<32} command to first sample {r["command_to_first_sample_s"]:.2f}'
                        f' s, last sample to exit {r["last_sample_to_exit_s"]:.2f} s, '
                        f'total {r["total_s"]:.2f} s')
            continue
        cpu = r.get('cpu_percent', {})
        cpu_text = ' '.join(f'{k.replace("sma_", "").replace("plate_", "")}:{v:.0f}'
                            for k, v in cpu.items())
        rows.append(f'{key:<32} {f("commands_per_tick", "8.3f")}  {f("within_period", "6.3f")}'
                    f'  {f("latency_p50_ms", "6.3f")}  {f("latency_p99_ms", "6.2f")}'
                    f'  {f("sim_s_per_wall_s", "12.2f")}  {cpu_text}')
    rows.append('')
    rows.append('ratios to the floor (same run):')
    for k, v in res.get('ratios', {}).items():
        rows.append(f'  {k:<48} {v:8.3f}')
    rows.append('')
    rows.append('targets:')
    for t in res.get('targets', []):
        value = '-' if t['value'] is None else format(t['value'], '10.3f')
        rows.append(f"  {t['figure']:<48} {value:>10}  target {t['op']} {t['target']:g}"
                    f"  {'met' if t['met'] else 'NOT met'}"
                    + (f" ({t['why']})" if 'why' in t else ''))
    return '\n'.join(rows)


def check_targets(res: dict[str, Any]) -> list[dict[str, Any]]:
    """
    Each target of a measurement that was run, with the measured value.

    A target whose measurement crashed, gave no finite value, or (a ratio) lacks its
    floor is not met; ``why`` says what happened. Targets of measurements left out with
    ``--only`` are not listed.
    """
    out = []
    for key, fig, target, higher in TARGETS:
        if key.startswith('ratio:'):
            name = key[6:]
            sources = name.split('.', 1)[0], RATIO_PAIRS[name.split('.', 1)[0]]
            value = res.get('ratios', {}).get(name)
        else:
            name = f'{key}.{fig}'
            sources = (key,)
            value = res.get(key, {}).get(fig)
        if not any(src in res for src in sources):
            continue                                  # not selected
        row = {'figure': name, 'value': value, 'target': target,
               'op': '>=' if higher else '<='}
        crashed = [f'{src}: {res[src]["error"]}' for src in sources
                   if 'error' in res.get(src, {})]
        missing = [src for src in sources if src not in res]
        if crashed or missing:
            row.update(met=False, value=None, why='; '.join(
                crashed + [f'{src}: not measured' for src in missing]))
        elif not (isinstance(value, (int, float)) and math.isfinite(value)):
            row.update(met=False, value=None, why=f'no finite value ({value!r})')
        else:
            row['met'] = value >= target if higher else value <= target
        out.append(row)
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """Command line."""
    p = argparse.ArgumentParser(description=__doc__.strip().split('\n\n')[0])
    p.add_argument('--duration', type=float, default=10.0,
                   help='seconds of each real-time measurement (default 10)')
    p.add_argument('--out', type=Path, default=Path('out/benchmarks'))
    p.add_argument('--only', default=','.join(SECTIONS),
                   help=f'comma-separated sections of {",".join(SECTIONS)}')
    a = p.parse_args(argv)
    only = [s.strip() for s in a.only.split(',') if s.strip()]
    bad = [s for s in only if s not in SECTIONS]
    if bad:
        p.error(f'unknown section {bad[0]!r}; choose from {", ".join(SECTIONS)}')
    if a.duration <= 0 or not math.isfinite(a.duration):
        p.error('--duration must be a positive number of seconds')
    res = run(a.duration, only)
    res['ratios'] = ratios(res)
    res['targets'] = check_targets(res)
    a.out.mkdir(parents=True, exist_ok=True)
    (a.out / 'benchmarks.json').write_text(json.dumps(res, indent=2) + '\n')
    print(table(res))
    print(f'\nwritten: {a.out / "benchmarks.json"}')
    crashed = [k for k, v in res.items() if isinstance(v, dict) and 'error' in v]
    if crashed:
        print(f'bench: failed: {", ".join(crashed)}', file=sys.stderr)
        return 1
    return 0


if __name__ == '__main__':
    raise SystemExit(main())

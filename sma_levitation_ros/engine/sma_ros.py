# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The SMA closed loop over DDS: every node its own process, recorded to a rosbag.

Lockstep (default): the simulator publishes /clock and waits for each command; every
node uses sim time and pairs inputs by stamp, so a run is deterministic. Real time
(``realtime=True``): wall-clock timers, as on hardware.
"""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Any

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import FluidPressure, JointState, Temperature
from std_msgs.msg import Float64

from ..params import format_params_yaml, replace_flat
from ..sma.closed_loop import COLUMNS
from ..sma.config import SmaConfig
from ..nodes.common import make_executor
from .common import (RosRunError, RosRunStats, call_start, check_alive, free_domain_id,
                     history_args, wait_for_graph)
from .processes import NodeProcess, ros_env, stop_all
from .recorder import BagRecorder

__all__ = ['NAMESPACE', 'TOPICS', 'RosRunError', 'RosRunStats', 'run_sma_ros', 'bag_to_table']

NAMESPACE = '/sma_arm'

#: every topic of the SMA loop (relative to the namespace unless absolute) and its type
TOPICS: tuple[tuple[str, Any], ...] = (
    ('joint_states', JointState), ('wire_voltage', Float64), ('angle_setpoint', JointState),
    ('state_estimate', JointState), ('stress_estimate', FluidPressure),
    ('temperature_estimate', Temperature), ('stress_setpoint', FluidPressure),
    ('true_state', JointState), ('true_stress', FluidPressure),
    ('true_temperature', Temperature), ('true_martensite_fraction', Float64),
    ('/clock', Clock), ('/diagnostics', DiagnosticArray),
)


#: topics each node publishes (relative to the namespace unless absolute)
PUBLISHES = {
    'sma_arm_sim': ('joint_states', 'true_state', 'true_stress', 'true_temperature',
                    'true_martensite_fraction', '/clock'),
    'sma_ekf': ('state_estimate', 'stress_estimate', 'temperature_estimate'),
    'sma_sliding_mode': ('stress_setpoint',),
    'sma_stress_pid': ('wire_voltage',),
    'sma_position_pid': ('wire_voltage',),
    'sma_setpoint': ('angle_setpoint',),
}


def _node_sections(cfg: SmaConfig, spec: str, duration: float, lockstep: bool
                   ) -> dict[str, Any]:
    loop = {'loop.lockstep': lockstep}
    return {
        'sma_arm_sim': replace_flat(cfg.sim, {'node.lockstep': lockstep,
                                              'node.autostart': False,
                                              'node.stop_time': duration}),
        'sma_ekf': replace_flat(cfg.ekf, loop),
        'sma_sliding_mode': replace_flat(cfg.sliding_mode, loop),
        'sma_stress_pid': replace_flat(cfg.stress_pid, loop),
        'sma_position_pid': replace_flat(cfg.position_pid, loop),
        'sma_setpoint': replace_flat(cfg.setpoint, {'reference': spec,
                                                    'autostart': lockstep, **loop}),
    }


def run_sma_ros(cfg: SmaConfig, spec: str, controller: str, duration: float, out: Path, *,
                realtime: bool = False, domain_id: int | None = None,
                start_timeout: float = 30.0) -> tuple[dict[str, np.ndarray], RosRunStats]:
    """Run the loop as ROS processes, record ``out/bag``, return the table and stats.

    Args:
        cfg: all node parameters (the runner adds lockstep, stop time and reference).
        spec: reference SPEC for sma_setpoint.
        controller: 'smc' (EKF + sliding mode + stress PID) or 'pid' (position PID).
        duration: simulated seconds.
        out: output folder; the bag goes to ``out/bag``, node logs to ``out/logs``.
        realtime: wall-clock timers instead of lockstep.
        domain_id: ROS_DOMAIN_ID for the run (default: a random one in 1..101).
        start_timeout: seconds to wait for every node to appear in the graph.

    Raises:
        RosRunError: a node died, the graph did not form, or the run did not finish.
    """
    lockstep = not realtime
    out = Path(out)
    logs = out / 'logs'
    logs.mkdir(parents=True, exist_ok=True)
    params_file = out / 'params.yaml'
    sections = _node_sections(cfg, spec, duration, lockstep)
    params_file.write_text(format_params_yaml(sections, comments=False))
    domain = free_domain_id() if domain_id is None else domain_id
    env = ros_env(domain)
    names = ['sma_arm_sim', 'sma_setpoint']
    names += ['sma_ekf', 'sma_sliding_mode', 'sma_stress_pid'] if controller == 'smc' \
        else ['sma_ekf', 'sma_position_pid']
    common = ['-r', f'__ns:={NAMESPACE}', '--params-file', str(params_file)]
    procs: list[NodeProcess] = []
    stats = RosRunStats()
    prev = os.environ.get('ROS_DOMAIN_ID')
    os.environ['ROS_DOMAIN_ID'] = str(domain)
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain)
    node = None
    recorder = None
    t_wall = time.monotonic()
    try:
        n_samples = int(round(duration * cfg.sim.sample_rate)) + 1
        for name in names:
            extra = ['-p', 'use_sim_time:=true'] if lockstep and name != 'sma_arm_sim' else []
            extra += history_args(PUBLISHES[name], NAMESPACE, n_samples + 100)
            procs.append(NodeProcess(name, common + extra, env, logs))
        node = Node('sma_recorder', namespace=NAMESPACE, context=context,
                    parameter_overrides=[Parameter('use_sim_time', value=lockstep)])
        recorder = BagRecorder(node, out / 'bag', TOPICS)
        executor = make_executor(context)
        executor.add_node(node)
        wait_for_graph(node, executor, procs, _graph_needs(controller, lockstep, len(procs)),
                       start_timeout)
        # real time: the trajectory's t = 0 is the simulator's start
        for target in ('sma_arm_sim',) + (() if lockstep else ('sma_setpoint',)):
            call_start(node, executor, target, start_timeout)
        # true_state is published once per sample (joint_states again on a resend)
        joint_topic = node.resolve_topic_name('true_state')
        t_started = time.monotonic()

        def finished() -> bool:
            if lockstep:       # one sample per period, counted
                return recorder.counts[joint_topic] >= n_samples
            return time.monotonic() - t_started > duration + 0.3   # the sim stops itself
        stall_limit = 15.0 + (duration if realtime else 0.0)
        last_count, last_progress = -1, time.monotonic()
        next_check = 0.0
        while not finished():
            executor.spin_once(timeout_sec=0.1)
            now = time.monotonic()
            if now < next_check:          # keep the recorder's loop light
                continue
            next_check = now + 0.25
            check_alive(procs)
            count = recorder.counts[joint_topic]
            if count != last_count:
                last_count, last_progress = count, now
            elif now - last_progress > stall_limit:
                raise RosRunError(f'run stalled: no sample for {stall_limit:g} s at '
                                  f'{count} of {n_samples} samples')
        # let the last answers and one diagnostics period arrive
        end = time.monotonic() + (1.2 if lockstep else 0.2)
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
        stats.wall_time_s = time.monotonic() - t_wall
    finally:
        stats.exit_codes = stop_all(procs)
        if recorder is not None:
            stats.recorded = dict(recorder.counts)
            recorder.close()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown(context=context)
        if prev is None:
            os.environ.pop('ROS_DOMAIN_ID', None)
        else:
            os.environ['ROS_DOMAIN_ID'] = prev
    table, sim_diag = bag_to_table(out / 'bag', lockstep=lockstep,
                                   n_samples=n_samples if lockstep else None)
    stats.samples = int(sim_diag.get('samples', len(table['t'])))
    stats.commands = int(sim_diag.get('commands', 0))
    stats.missed_deadlines = int(sim_diag.get('missed_deadlines', 0))
    stats.resent_samples = int(sim_diag.get('resent_samples', 0))
    stats.samples_with_command = int(sim_diag.get('samples_with_command', 0))
    return table, stats


def _graph_needs(controller: str, lockstep: bool, n_procs: int) -> dict[str, int]:
    """Subscribers each topic needs before the run starts (the recorder's included)."""
    smc = controller == 'smc'
    need = {'joint_states': 2 if smc else 3, 'wire_voltage': 3, 'angle_setpoint': 2,
            'state_estimate': 2 if smc else 1}
    if smc:
        need.update({'stress_setpoint': 2, 'stress_estimate': 2})
    if lockstep:   # every sim-time node's clock, sma_setpoint's own, and the recorder's two
        need['/clock'] = n_procs + 2
    return need


def bag_to_table(bag: Path, *, lockstep: bool, n_samples: int | None = None
                 ) -> tuple[dict[str, np.ndarray], dict[str, str]]:
    """Rebuild the core engine's columns from a recorded SMA bag.

    Samples are the simulator's joint_states stamps; stamped topics join by stamp, the
    unstamped voltage and martensite fraction by order (lockstep) or by reception time
    (real time). Time is relative to the first sample. Missing values are NaN.

    Returns:
        (table, the simulator's last diagnostics values).
    """
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    series: dict[str, list[tuple[int, Any]]] = {}
    sim_diag: dict[str, str] = {}
    with AnyReader([Path(bag)], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as r:
        for conn, t_bag, raw in r.messages():
            name = conn.topic.rsplit('/', 1)[-1]
            if name == 'clock':
                continue
            msg = r.deserialize(raw, conn.msgtype)
            if name == 'diagnostics':
                for st in msg.status:
                    if 'sma_arm_sim' in st.name:
                        sim_diag = {kv.key: kv.value for kv in st.values}
                continue
            series.setdefault(name, []).append((t_bag, msg))

    def stamp(m: Any) -> int:
        return m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec

    samples, seen = [], set()
    for item in series.get('joint_states', []):     # a resent sample appears twice
        if stamp(item[1]) not in seen:
            seen.add(stamp(item[1]))
            samples.append(item)
    if n_samples is not None:
        samples = samples[:n_samples]
    stamps = np.array([stamp(m) for _, m in samples], dtype=np.int64)
    n = len(stamps)
    index = {int(s): i for i, s in enumerate(stamps)}
    table = {c: np.full(n, np.nan) for c in COLUMNS}
    table['t'] = (stamps - stamps[0]) * 1e-9 if n else np.zeros(0)
    table['theta_measured'] = np.array([m.position[0] for _, m in samples])

    def join(topic: str, fields: dict[str, Any]) -> None:
        msgs = series.get(topic, [])
        if lockstep:                       # every topic carries the sample stamps
            for _, m in msgs:
                i = index.get(stamp(m))
                if i is not None:
                    for col, get in fields.items():
                        table[col][i] = get(m)
            return
        # real time: the latest message stamped at or before each sample
        own = np.array([stamp(m) for _, m in msgs], dtype=np.int64)
        order = np.argsort(own, kind='stable')
        own = own[order]
        pick = np.searchsorted(own, stamps, side='right') - 1
        for col, get in fields.items():
            values = np.array([get(msgs[j][1]) for j in order]) if len(msgs) else np.zeros(0)
            ok = pick >= 0
            table[col][ok] = values[pick[ok]]

    join('true_state', {'theta': lambda m: m.position[0], 'omega': lambda m: m.velocity[0]})
    join('true_stress', {'sigma': lambda m: m.fluid_pressure})
    join('true_temperature', {'T': lambda m: m.temperature})
    join('state_estimate', {'theta_hat': lambda m: m.position[0],
                            'omega_hat': lambda m: m.velocity[0]})
    join('stress_estimate', {'sigma_hat': lambda m: m.fluid_pressure})
    join('temperature_estimate', {'T_hat': lambda m: m.temperature})
    join('stress_setpoint', {'sigma_ref': lambda m: m.fluid_pressure})
    join('angle_setpoint', {'theta_ref': lambda m: m.position[0]})
    for topic, col in (('wire_voltage', 'V'), ('true_martensite_fraction', 'xi')):
        msgs = series.get(topic, [])
        if lockstep:
            values = [m.data for _, m in msgs][:n]
            table[col][:len(values)] = values
        else:
            # the value in force at each sample: the last one received before it
            t_bag = np.array([t for t, _ in msgs], dtype=np.int64)
            values = np.array([m.data for _, m in msgs])
            pick = np.searchsorted(t_bag, stamps, side='right') - 1
            ok = pick >= 0
            table[col][ok] = values[pick[ok]]
    return table, sim_diag

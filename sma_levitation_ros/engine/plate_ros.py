# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The plate closed loop over DDS: plate_sim and one controller, each its own process.

Lockstep (default): plate_sim publishes /clock and advances one sample per coil_voltage
message; the controller uses sim time and runs once per sample stamp, so a run repeats
the core engine (:func:`..levitation.closed_loop.simulate`) sample for sample. Real time
(``realtime=True``): wall-clock timers, as on the rig. Everything is recorded to
``out/bag``; :func:`bag_to_table` rebuilds the core engine's columns from it.

The process, recorder, start-service and stats plumbing is the SMA runner's
(:mod:`.sma_ros`, :mod:`.processes`, :mod:`.recorder`).
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from ..levitation.closed_loop import COLUMNS, CONTROLLERS, with_tilt
from ..levitation.config import PlateConfig
from ..levitation.model import N_UNITS, PlateModel
from ..nodes.common import make_executor
from ..params import format_params_yaml, replace_flat
from .processes import NodeProcess, ros_env, stop_all
from .recorder import BagRecorder
from .common import (RosRunError, RosRunStats, call_start, check_alive, free_domain_id,
                     history_args, wait_for_graph)

__all__ = ['NAMESPACE', 'TOPICS', 'NODE_OF', 'PlateRosRunStats', 'run_plate_ros',
           'bag_to_table']

NAMESPACE = '/plate'

#: every topic of the plate loop (relative to the namespace unless absolute) and its type
TOPICS: tuple[tuple[str, Any], ...] = (
    ('gap_sensors', JointState), ('coil_voltage', Float64MultiArray),
    ('modal_state', JointState), ('/clock', Clock), ('/diagnostics', DiagnosticArray),
)

#: controller name (closed_loop.CONTROLLERS) -> node (module and params section)
NODE_OF = {'modal-lqr': 'plate_modal_lqr', 'one-dof': 'plate_one_dof'}

#: topics each node publishes
PUBLISHES = {
    'plate_sim': ('gap_sensors', 'modal_state', '/clock'),
    'plate_modal_lqr': ('coil_voltage',),
    'plate_one_dof': ('coil_voltage',),
}


@dataclass
class PlateRosRunStats(RosRunStats):
    """The SMA runner's stats plus the touchdown (None, or time/unit/kind/gap)."""

    touchdown: dict[str, Any] | None = None

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        out = super().as_dict()
        out['touchdown'] = self.touchdown
        return out


def _graph_needs(lockstep: bool, n_procs: int) -> dict[str, int]:
    """Subscribers each topic needs before the run starts (the recorder's included)."""
    need = {'gap_sensors': 2, 'coil_voltage': 2, 'modal_state': 1}
    if lockstep:           # the controller's clock and the recorder's two
        need['/clock'] = n_procs - 1 + 2
    return need


def run_plate_ros(cfg: PlateConfig, controller: str, tilt_rad: float | None,
                  duration: float, out: Path, *, realtime: bool = False,
                  domain_id: int | None = None, start_timeout: float = 30.0
                  ) -> tuple[dict[str, np.ndarray], PlateRosRunStats]:
    """Run the plate loop as ROS processes, record ``out/bag``, return table and stats.

    Args:
        cfg: all node parameters (the runner adds lockstep, stop time and tilt).
        controller: one of :data:`..levitation.closed_loop.CONTROLLERS`.
        tilt_rad: outer-unit tilt (rad) of plant and controller model; None keeps cfg's.
        duration: simulated seconds (shorter at a touchdown).
        out: output folder; the bag goes to ``out/bag``, node logs to ``out/logs``.
        realtime: wall-clock timers instead of lockstep.
        domain_id: ROS_DOMAIN_ID for the run (default: a random one in 1..101).
        start_timeout: seconds to wait for every node to appear in the graph.

    Returns:
        ``{column: array}`` for :data:`..levitation.closed_loop.COLUMNS` (z and q are
        the true gaps and modal coordinates, i the *measured* dynamic currents: no
        contract topic carries the true ones) and the run's stats.

    Raises:
        ValueError: unknown controller.
        RosRunError: a node died, the graph did not form, or the run did not finish.
    """
    if controller not in CONTROLLERS:
        raise ValueError(f'controller {controller!r} is not one of {", ".join(CONTROLLERS)}')
    if tilt_rad is not None:
        cfg = with_tilt(cfg, tilt_rad)
    ctrl_node = NODE_OF[controller]
    lockstep = not realtime
    out = Path(out)
    logs = out / 'logs'
    logs.mkdir(parents=True, exist_ok=True)
    params_file = out / 'params.yaml'
    loop = {'loop.lockstep': lockstep}
    sections = {
        'plate_sim': replace_flat(cfg.sim, {'node.lockstep': lockstep,
                                            'node.autostart': False,
                                            'node.stop_time': duration}),
        ctrl_node: replace_flat(cfg.modal_lqr if controller == 'modal-lqr' else cfg.one_dof,
                                loop),
    }
    params_file.write_text(format_params_yaml(sections, comments=False))
    domain = free_domain_id() if domain_id is None else domain_id
    env = ros_env(domain)
    common = ['-r', f'__ns:={NAMESPACE}', '--params-file', str(params_file)]
    procs: list[NodeProcess] = []
    stats = PlateRosRunStats()
    prev = os.environ.get('ROS_DOMAIN_ID')
    os.environ['ROS_DOMAIN_ID'] = str(domain)
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain)
    node = None
    recorder = None
    n_samples = int(round(duration * cfg.sim.sample_rate)) + 1
    t_wall = time.monotonic()
    try:
        for name in ('plate_sim', ctrl_node):
            extra = ['-p', 'use_sim_time:=true'] if lockstep and name != 'plate_sim' else []
            extra += history_args(PUBLISHES[name], NAMESPACE, n_samples + 100)
            procs.append(NodeProcess(name, common + extra, env, logs))
        node = Node('plate_recorder', namespace=NAMESPACE, context=context,
                    parameter_overrides=[Parameter('use_sim_time', value=lockstep)])
        recorder = BagRecorder(node, out / 'bag', TOPICS)
        touchdown: list[bool] = []

        def on_diag(msg: DiagnosticArray) -> None:
            for st in msg.status:
                if 'plate_sim' in st.name and any(
                        kv.key == 'touchdowns' and kv.value == '1' for kv in st.values):
                    touchdown.append(True)
        node.create_subscription(DiagnosticArray, '/diagnostics', on_diag, 100)
        executor = make_executor(context)
        executor.add_node(node)
        wait_for_graph(node, executor, procs, _graph_needs(lockstep, len(procs)), start_timeout)
        call_start(node, executor, 'plate_sim', start_timeout)
        # modal_state is published once per sample (gap_sensors again on a resend)
        sample_topic = node.resolve_topic_name('modal_state')
        t_started = time.monotonic()

        def finished() -> bool:
            if touchdown:
                return True
            if lockstep:       # one sample per period, counted
                return recorder.counts[sample_topic] >= n_samples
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
            count = recorder.counts[sample_topic]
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
    table, sim_diag = bag_to_table(out / 'bag', cfg, lockstep=lockstep,
                                   n_samples=n_samples if lockstep else None)
    stats.samples = int(sim_diag.get('samples', len(table['t'])))
    stats.commands = int(sim_diag.get('commands', 0))
    stats.missed_deadlines = int(sim_diag.get('missed_deadlines', 0))
    stats.resent_samples = int(sim_diag.get('resent_samples', 0))
    stats.samples_with_command = int(sim_diag.get('samples_with_command', 0))
    if sim_diag.get('touchdowns') == '1':
        stats.touchdown = {'time': float(sim_diag['touchdown_time_s']),
                           'unit': int(sim_diag['touchdown_unit']),
                           'kind': sim_diag['touchdown_kind'],
                           'gap': float(sim_diag['touchdown_gap_m'])}
    return table, stats


def bag_to_table(bag: Path, cfg: PlateConfig, *, lockstep: bool,
                 n_samples: int | None = None) -> tuple[dict[str, np.ndarray], dict[str, str]]:
    """Rebuild the core engine's columns from a recorded plate bag.

    Samples are the simulator's modal_state stamps. z (true gap displacements) follow
    from the modal coordinates through the plant model of ``cfg.sim`` (at its tilt);
    i are the measured currents of gap_sensors, joined by stamp; v are the coil_voltage
    commands, by order (lockstep) or the one in force at each sample (real time).
    Time is relative to the first sample. Missing values are NaN.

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
                    if 'plate_sim' in st.name:
                        sim_diag = {kv.key: kv.value for kv in st.values}
                continue
            series.setdefault(name, []).append((t_bag, msg))

    def stamp(m: Any) -> int:
        return m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec

    samples, seen = [], set()
    for item in series.get('modal_state', []):
        if stamp(item[1]) not in seen:
            seen.add(stamp(item[1]))
            samples.append(item)
    if n_samples is not None:
        samples = samples[:n_samples]
    stamps = np.array([stamp(m) for _, m in samples], dtype=np.int64)
    n = len(stamps)
    m = N_UNITS
    table = {c: np.full(n, np.nan) for c in COLUMNS}
    table['t'] = (stamps - stamps[0]) * 1e-9 if n else np.zeros(0)
    q = np.array([list(msg.position) for _, msg in samples]).reshape(n, m)
    s = cfg.sim
    model = PlateModel(s.plate, s.units, s.magnet, s.disturbance)
    phic = model.op.cos_tilt[:, None] * model.phi
    z = q @ phic.T
    for j in range(m):
        table[f'q{j + 1}'] = q[:, j].copy()
        table[f'z{j + 1}'] = z[:, j].copy()
    index = {int(st): i for i, st in enumerate(stamps)}
    for _, msg in series.get('gap_sensors', []):
        i = index.get(stamp(msg))
        if i is not None:
            for j in range(m):
                table[f'i{j + 1}'][i] = msg.effort[j]
    msgs = series.get('coil_voltage', [])
    values = np.array([list(msg.data) for _, msg in msgs]).reshape(len(msgs), m)
    if lockstep:
        k = min(n, len(values))
        for j in range(m):
            table[f'v{j + 1}'][:k] = values[:k, j]
    elif len(msgs):
        # the value in force at each sample: the last one received before it
        t_bag = np.array([t for t, _ in msgs], dtype=np.int64)
        pick = np.searchsorted(t_bag, stamps, side='right') - 1
        ok = pick >= 0
        for j in range(m):
            table[f'v{j + 1}'][ok] = values[pick[ok], j]
    return table, sim_diag

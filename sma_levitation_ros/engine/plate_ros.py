# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
The plate closed loop over DDS: plate_sim and one controller, each its own process.

Lockstep (default): plate_sim publishes /clock and advances one sample per coil_voltage
message; the controller uses sim time and runs once per sample stamp, so a run repeats
the core engine (:func:`..levitation.closed_loop.simulate`) sample for sample. Real time
(``realtime=True``): wall-clock timers, as on the rig. Everything is recorded to
``out/bag``; :func:`bag_to_table` rebuilds the core engine's columns from it.

The process, recorder, start-service and stats plumbing is shared with the SMA runner
(:mod:`.loop`, :mod:`.processes`, :mod:`.recorder`, :mod:`.common`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
import numpy as np
from rclpy.node import Node

from .common import fill_stats, read_bag, RosRunStats, stamp_ns, unique_samples
from .loop import free_domain_id, LoopSpec, run_loop
from ..interfaces import NAMESPACES, published_topics, topic_classes
from ..levitation.closed_loop import COLUMNS, CONTROLLERS, with_tilt
from ..levitation.config import PlateConfig
from ..levitation.model import N_UNITS, PlateModel
from ..params import format_params_yaml, replace_flat

__all__ = ['NAMESPACE', 'TOPICS', 'NODE_OF', 'PlateRosRunStats', 'run_plate_ros',
           'bag_to_table']

NAMESPACE = NAMESPACES['plate']

#: every topic of the loop (relative to the namespace unless absolute) and its type
TOPICS = topic_classes('plate')

#: controller name (closed_loop.CONTROLLERS) -> node (module and params section)
NODE_OF = {'modal-lqr': 'plate_modal_lqr', 'one-dof': 'plate_one_dof'}

#: topics each node publishes (relative to the namespace unless absolute)
PUBLISHES = published_topics('plate')


@dataclass
class PlateRosRunStats(RosRunStats):
    """
    The SMA runner's stats, the touchdown and the controller's saturated commands.

    ``touchdown``: None, or time/unit/kind/gap. ``saturated_commands``: commands the
    controller clamped to its voltage limits (its last diagnostics; None if it gave none).
    """

    touchdown: dict[str, Any] | None = None
    saturated_commands: int | None = None

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        out = super().as_dict()
        out['touchdown'] = self.touchdown
        out['saturated_commands'] = self.saturated_commands
        return out


def _graph_needs(lockstep: bool, n_procs: int) -> dict[str, int]:
    """Count the subscribers each topic needs before the run starts (the recorder's too)."""
    need = {'gap_sensors': 2, 'coil_voltage': 2, 'modal_state': 1}
    if lockstep:           # the controller's clock and the recorder's two
        need['/clock'] = n_procs - 1 + 2
    return need


def run_plate_ros(cfg: PlateConfig, controller: str, tilt_rad: float | None,
                  duration: float, out: Path, *, realtime: bool = False,
                  domain_id: int | None = None, start_timeout: float = 30.0
                  ) -> tuple[dict[str, np.ndarray], PlateRosRunStats]:
    """
    Run the plate loop as ROS processes, record ``out/bag``, return table and stats.

    :param cfg: all node parameters (the runner adds lockstep, stop time and tilt).
    :param controller: one of :data:`..levitation.closed_loop.CONTROLLERS`.
    :param tilt_rad: outer-unit tilt (rad) of plant and controller model; None keeps cfg's.
    :param duration: simulated seconds (shorter at a touchdown).
    :param out: output folder; the bag goes to ``out/bag``, node logs to ``out/logs``.
    :param realtime: wall-clock timers instead of lockstep.
    :param domain_id: ROS_DOMAIN_ID for the run (default: a random one in 1..101).
    :param start_timeout: seconds to wait for every node to appear in the graph.

    :return: ``{column: array}`` for :data:`..levitation.closed_loop.COLUMNS` (z, i and q
        are the true gaps, dynamic coil currents and modal coordinates, as in the core
        engine's table) and the run's stats.

    :raises ValueError: unknown controller.
    :raises RosRunError: a node died, the graph did not form, or the run did not finish.
    """
    if controller not in CONTROLLERS:
        raise ValueError(f'controller {controller!r} is not one of {", ".join(CONTROLLERS)}')
    if tilt_rad is not None:
        cfg = with_tilt(cfg, tilt_rad)
    ctrl_node = NODE_OF[controller]
    lockstep = not realtime
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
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
    n_samples = int(round(duration * cfg.sim.sample_rate)) + 1
    stats = PlateRosRunStats()
    names = ('plate_sim', ctrl_node)

    def watch_touchdown(node: Node) -> Any:
        touchdown: list[bool] = []

        def on_diag(msg: DiagnosticArray) -> None:
            for st in msg.status:
                if 'plate_sim' in st.name and any(
                        kv.key == 'touchdowns' and kv.value == '1' for kv in st.values):
                    touchdown.append(True)
        node.create_subscription(DiagnosticArray, '/diagnostics', on_diag, 100)
        return lambda: bool(touchdown)
    # modal_state is published once per sample (gap_sensors again on a resend)
    run_loop(LoopSpec(out=out, params_file=params_file, namespace=NAMESPACE, sim='plate_sim',
                      nodes=names, publishes=PUBLISHES, topics=TOPICS,
                      need_sub=_graph_needs(lockstep, len(names)), start=('plate_sim',),
                      sample_topic='modal_state', n_samples=n_samples, duration=duration,
                      lockstep=lockstep, domain=domain, start_timeout=start_timeout,
                      setup=watch_touchdown),
             stats)
    table, diags = bag_to_table(out / 'bag', cfg, lockstep=lockstep,
                                n_samples=n_samples if lockstep else None)
    sim_diag = diags.get('plate_sim', {})
    fill_stats(stats, sim_diag, len(table['t']))
    if 'saturated_commands' in diags.get(ctrl_node, {}):
        stats.saturated_commands = int(diags[ctrl_node]['saturated_commands'])
    if sim_diag.get('touchdowns') == '1':
        stats.touchdown = {'time': float(sim_diag['touchdown_time_s']),
                           'unit': int(sim_diag['touchdown_unit']),
                           'kind': sim_diag['touchdown_kind'],
                           'gap': float(sim_diag['touchdown_gap_m'])}
    return table, stats


def bag_to_table(bag: Path, cfg: PlateConfig, *, lockstep: bool,
                 n_samples: int | None = None
                 ) -> tuple[dict[str, np.ndarray], dict[str, dict[str, str]]]:
    """
    Rebuild the core engine's columns from a recorded plate bag.

    Samples are the simulator's modal_state stamps. z (true gap displacements) follow
    from the modal coordinates through the plant model of ``cfg.sim`` (at its tilt);
    i are the true dynamic coil currents of modal_state's effort (NaN in a bag whose
    modal_state has no effort); v are the coil_voltage
    commands, by order (lockstep) or the one in force at each sample (real time).
    Time is relative to the first sample. Missing values are NaN.

    :return: (table, each node's last diagnostics values, by node name).
    """
    series, diags = read_bag(bag)

    stamp = stamp_ns
    samples = unique_samples(series, 'modal_state', n_samples)   # a resend appears twice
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
    for k, (_, msg) in enumerate(samples):
        if len(msg.effort) == m:
            for j in range(m):
                table[f'i{j + 1}'][k] = msg.effort[j]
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
    return table, diags

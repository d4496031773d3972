# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
The SMA closed loop over DDS: every node its own process, recorded to a rosbag.

Lockstep (default): the simulator publishes /clock and waits for each command; every
node uses sim time and pairs inputs by stamp, so a run is deterministic. Real time
(``realtime=True``): wall-clock timers, as on hardware.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping

import numpy as np

from .common import fill_stats, read_bag, RosRunError, RosRunStats, stamp_ns, unique_samples
from .loop import free_domain_id, LoopSpec, run_loop
from .processes import Placement
from ..interfaces import NAMESPACES, published_topics, topic_classes
from ..interfaces.loops import (composition, graph_needs, loop_nodes, node_settings,
                                started_nodes)
from ..params import format_params_yaml, replace_flat
from ..sma.closed_loop import COLUMNS
from ..sma.config import SmaConfig

__all__ = ['NAMESPACE', 'OPEN_LOOP', 'TOPICS', 'RosRunError', 'RosRunStats', 'run_sma_ros',
           'bag_to_table']

NAMESPACE = NAMESPACES['sma']

#: every topic of the loop (relative to the namespace unless absolute) and its type
TOPICS = topic_classes('sma')


#: topics each node publishes (relative to the namespace unless absolute)
PUBLISHES = published_topics('sma')

#: the controller of an excitation run: sma_excitation plays a voltage programme
OPEN_LOOP = 'open-loop'


def _node_sections(cfg: SmaConfig, spec: str, controller: str, duration: float,
                   lockstep: bool) -> dict[str, Any]:
    """Every node's section: its config, what the mode sets, stop time and the SPEC."""
    configs = {'sma_arm_sim': cfg.sim, 'sma_ekf': cfg.ekf, 'sma_sliding_mode': cfg.sliding_mode,
               'sma_stress_pid': cfg.stress_pid, 'sma_position_pid': cfg.position_pid,
               'sma_setpoint': cfg.setpoint, 'sma_excitation': cfg.excitation}
    runner: dict[str, dict[str, Any]] = {'sma_arm_sim': {'node.stop_time': duration}}
    if controller == OPEN_LOOP:
        runner['sma_excitation'] = {'programme': spec}
    else:
        runner['sma_setpoint'] = {'reference': spec}
    return {name: replace_flat(c, {**node_settings('sma', name, lockstep, controller),
                                   **runner.get(name, {})})
            for name, c in configs.items()}


def run_sma_ros(cfg: SmaConfig, spec: str, controller: str, duration: float, out: Path, *,
                realtime: bool = False, domain_id: int | None = None,
                start_timeout: float = 30.0, placement: Mapping[str, Placement] | None = None,
                graph_settle_s: float | None = None, compose: bool = False
                ) -> tuple[dict[str, np.ndarray], RosRunStats]:
    """
    Run the loop as ROS processes, record ``out/bag``, return the table and stats.

    :param cfg: all node parameters (the runner adds lockstep, stop time and reference).
    :param spec: reference SPEC for sma_setpoint; with 'open-loop', the voltage programme
        for sma_excitation.
    :param controller: 'smc' (EKF + sliding mode + stress PID), 'pid' (position PID) or
        'open-loop' (EKF + sma_excitation: the programme with its safety stops).
    :param duration: simulated seconds.
    :param out: output folder; the bag goes to ``out/bag``, node logs to ``out/logs``.
    :param realtime: wall-clock timers instead of lockstep.
    :param domain_id: ROS_DOMAIN_ID for the run (default: a random one in 1..101).
    :param start_timeout: seconds to wait for every node to appear in the graph.
    :param placement: where node processes run, per node name (see
        :class:`~sma_levitation_ros.engine.loop.LoopSpec`); the runner and its recorder
        stay in this process.
    :param graph_settle_s: wall time (s) from a complete graph to the start (None: by the
        mode; see :class:`~sma_levitation_ros.engine.loop.LoopSpec`).
    :param compose: the estimator and the controllers in one ``sma_composed`` process
        (one executor, the same nodes and topics) instead of one process each.

    :raises ValueError: unknown controller, or ``compose`` with the open loop (its
        ``sma_excitation`` keeps its own process).
    :raises RosRunError: a node died, the graph did not form, or the run did not finish.
    """
    lockstep = not realtime
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    params_file = out / 'params.yaml'
    sections = _node_sections(cfg, spec, controller, duration, lockstep)
    params_file.write_text(format_params_yaml(sections, comments=False))
    domain = free_domain_id() if domain_id is None else domain_id
    names = loop_nodes('sma', controller)
    n_samples = int(round(duration * cfg.sim.sample_rate)) + 1
    stats = RosRunStats()
    # real time: the trajectory's t = 0 is the simulator's start; true_state is published
    # once per sample (joint_states again on a resend)
    run_loop(LoopSpec(out=out, params_file=params_file, namespace=NAMESPACE, sim='sma_arm_sim',
                      nodes=names, publishes=PUBLISHES, topics=TOPICS,
                      need_sub=graph_needs('sma', controller, lockstep, recorder=True),
                      start=started_nodes('sma', lockstep, controller),
                      sample_topic='true_state', n_samples=n_samples, duration=duration,
                      lockstep=lockstep, domain=domain, start_timeout=start_timeout,
                      placement=dict(placement or {}), graph_settle_s=graph_settle_s,
                      compose=composition('sma', controller)[1] if compose else ()),
             stats)
    table, diags = bag_to_table(out / 'bag', lockstep=lockstep,
                                n_samples=n_samples if lockstep else None)
    fill_stats(stats, diags.get('sma_arm_sim', {}), len(table['t']))
    stats.diagnostics = diags
    return table, stats


def bag_to_table(bag: Path, *, lockstep: bool, n_samples: int | None = None
                 ) -> tuple[dict[str, np.ndarray], dict[str, dict[str, str]]]:
    """
    Rebuild the core engine's columns from a recorded SMA bag.

    Samples are the simulator's joint_states stamps; stamped topics join by stamp, the
    unstamped command (V_cmd) and martensite fraction by order (lockstep) or by
    reception time (real time). V is the voltage the amplifier applied over the
    interval after each sample: the next sample's joint_states effort (NaN for the last
    sample, and for all if the samples carry no effort). Time is relative to the first
    sample. Missing values are NaN.

    :return: (table, each node's last diagnostics values, by node name).
    """
    series, diags = read_bag(bag)

    stamp = stamp_ns
    samples = unique_samples(series, 'joint_states', n_samples)   # a resend appears twice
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
    # what the amplifier applied after each sample is the next sample's effort
    applied = np.array([m.effort[0] if len(m.effort) else np.nan for _, m in samples[1:]])
    if applied.size and np.isfinite(applied).all():
        table['V'][:-1] = applied
    for topic, col in (('wire_voltage', 'V_cmd'), ('true_martensite_fraction', 'xi')):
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
    return table, diags

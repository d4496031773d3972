# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""What both systems' ros engines share: the error, the stats, reading a run's bag."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

__all__ = ['RosRunError', 'RosRunStats', 'read_bag', 'fill_stats', 'stamp_ns',
           'unique_samples']


class RosRunError(RuntimeError):
    """The ROS run could not start or finish; the message says which node and why."""


@dataclass
class RosRunStats:
    """What the run measured about itself."""

    samples: int = 0
    commands: int = 0
    missed_deadlines: int = 0
    resent_samples: int = 0
    samples_with_command: int = 0
    samples_answered_within_period: int = 0
    command_latency_p50_ms: float | None = None
    command_latency_p99_ms: float | None = None
    wall_time_s: float = 0.0
    run_wall_s: float = 0.0
    simulated_s: float = 0.0
    #: ``time.monotonic()`` (system-wide) at the start call and at the last sample
    started_monotonic_s: float = 0.0
    last_sample_monotonic_s: float = 0.0
    recorded: dict[str, int] = field(default_factory=dict)
    exit_codes: dict[str, int] = field(default_factory=dict)
    #: each node's last diagnostics values, by node name (as :func:`read_bag` gives them)
    diagnostics: dict[str, dict[str, str]] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return {'samples': self.samples, 'commands': self.commands,
                'commands_per_sample': self.commands / max(self.samples, 1),
                'samples_with_command': self.samples_with_command,
                'samples_answered_within_period': self.samples_answered_within_period,
                'command_latency_p50_ms': self.command_latency_p50_ms,
                'command_latency_p99_ms': self.command_latency_p99_ms,
                'missed_deadlines': self.missed_deadlines,
                'resent_samples': self.resent_samples, 'wall_time_s': self.wall_time_s,
                'run_wall_s': self.run_wall_s, 'simulated_s': self.simulated_s,
                'started_monotonic_s': self.started_monotonic_s,
                'last_sample_monotonic_s': self.last_sample_monotonic_s,
                'real_time_factor': self.simulated_s / max(self.run_wall_s, 1e-9),
                'recorded_messages': self.recorded, 'exit_codes': self.exit_codes}


def read_bag(bag: Path) -> tuple[dict[str, list[tuple[int, Any]]], dict[str, dict[str, str]]]:
    """
    Return the messages per topic base name and each node's last diagnostics values.

    Messages are ``[(bag time ns, message)]``; /clock and /diagnostics are not in the
    series. Diagnostics are keyed by node name (``plate_sim``), from the status name
    ``/namespace/node: label``.
    """
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    series: dict[str, list[tuple[int, Any]]] = {}
    diags: dict[str, dict[str, str]] = {}
    with AnyReader([Path(bag)], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as r:
        for conn, t_bag, raw in r.messages():
            name = conn.topic.rsplit('/', 1)[-1]
            if name == 'clock':
                continue
            msg = r.deserialize(raw, conn.msgtype)
            if name == 'diagnostics':
                for st in msg.status:
                    node = st.name.split(':', 1)[0].rsplit('/', 1)[-1]
                    diags[node] = {kv.key: kv.value for kv in st.values}
                continue
            series.setdefault(name, []).append((t_bag, msg))
    return series, diags


def stamp_ns(msg: Any) -> int:
    """Header stamp of a message in nanoseconds."""
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def unique_samples(series: Mapping[str, list[tuple[int, Any]]], topic: str,
                   n_samples: int | None) -> list[tuple[int, Any]]:
    """Return the simulator's samples on ``topic`` in order, a resent one once, at most n."""
    samples, seen = [], set()
    for item in series.get(topic, []):
        key = stamp_ns(item[1])
        if key not in seen:
            seen.add(key)
            samples.append(item)
    return samples if n_samples is None else samples[:n_samples]


def fill_stats(stats: RosRunStats, sim_diag: Mapping[str, str], rows: int) -> None:
    """Copy the simulator's own counters (its last diagnostics) into ``stats``."""
    stats.samples = int(sim_diag.get('samples', rows))
    stats.commands = int(sim_diag.get('commands', 0))
    stats.missed_deadlines = int(sim_diag.get('missed_deadlines', 0))
    stats.resent_samples = int(sim_diag.get('resent_samples', 0))
    stats.samples_with_command = int(sim_diag.get('samples_with_command', 0))
    stats.simulated_s = float(sim_diag.get('sim_time_s', 0.0))
    stats.samples_answered_within_period = int(sim_diag.get('samples_answered_within_period',
                                                            0))
    for key in ('command_latency_p50_ms', 'command_latency_p99_ms'):
        if key in sim_diag:
            setattr(stats, key, float(sim_diag[key]))

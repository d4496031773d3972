# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Fault injection in real time: kill a node of a running loop, watch the safe output, restart.

Each node runs as its own process (as the runner starts them) on this session's
domain; a probe in the test process records every topic with its arrival time. SMA:
the EKF, the sliding-mode node and the stress PID are killed (SIGKILL) one at a time:
the voltage the amplifier applies (each sample's effort, by stamp, so that delivery
delays do not count) must reach 0 V within the stale timeout (plus scheduling slack), no
message anywhere carries a NaN, and after a restart of the node the arm settles to the
set-point again. Plate: the controller is killed; the simulator's amplifiers hand the
plate to their local fallback within command_timeout and hold it; the restarted
controller takes over again. The loops run at 200 Hz (SMA) so that five processes and
the probe do not saturate two cores: what is tested is the fault handling, not the rate.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
import time
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
import numpy as np
import pytest
import rclpy
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rostools import non_finite, spin_until
from sensor_msgs.msg import FluidPressure, JointState
from sma_levitation_ros.engine.processes import NodeProcess, ros_env, stop_all
from sma_levitation_ros.nodes.stamps import stamp_to_sec
from sma_levitation_ros.resources import config_file
from std_msgs.msg import Float64, Float64MultiArray

#: real time depends on the machine's speed, so these run on request only (the default
#: suite stays deterministic): measured on 2 cores, the SMA scenario passed 12 of 16 runs
#: and the plate scenario 9 of 11 (failures: not settled 60 s after a restart, the plate
#: dropped by the modal LQR over DDS before any fault, a 1 s stall of the stress PID)
pytestmark = pytest.mark.skipif(
    os.environ.get('SMA_LEVITATION_REALTIME_TESTS') != '1',
    reason='real-time fault injection depends on the machine speed; run it with '
           'SMA_LEVITATION_REALTIME_TESTS=1')

SMA_NS = '/fault_sma'
PLATE_NS = '/fault_plate'
STEP_DEG = 30.0
#: scheduling slack on a loaded 2-core machine, on top of each timeout (s)
SLACK = 0.15
SETTLED_DEG = 1.5
#: stale timeouts of this test (s): the shipped 50 / 100 ms are for a machine that runs
#: the loop alone; next to the probe and other work on two cores the inputs pause for
#: 50-140 ms now and then, and each pause would be a stale spell (0 V, PID reset)
INPUT_TIMEOUT = 0.2
COMMAND_TIMEOUT = 0.25


class Probe:
    """Records topics of a namespace with arrival times; checks every message is finite."""

    def __init__(self, ns: str, topics: dict[str, Any]) -> None:
        """Subscribe to ``topics`` {relative name: type} and /diagnostics."""
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = Node('fault_probe', namespace=ns, context=self.context)
        self.executor = rclpy.executors.SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.got: dict[str, list[tuple[float, Any]]] = {}
        self.bad: list[str] = []
        for name, cls in {**topics, '/diagnostics': DiagnosticArray}.items():
            self.got[name] = []
            # best effort: a reliable reader that missed a sample gets it repaired up to
            # a heartbeat (seconds) later, with every later sample held back behind it,
            # and arrival times would no longer say when a node published (seen: a 0 V
            # held since the kill arrived as if it began 1.0 s after it)
            self.node.create_subscription(cls, name, self._cb(name), QoSProfile(
                history=HistoryPolicy.KEEP_LAST, depth=1000,
                reliability=ReliabilityPolicy.BEST_EFFORT))

    def _cb(self, name: str) -> Any:
        store = self.got[name]

        def cb(msg: Any) -> None:
            store.append((time.monotonic(), msg))
            bad: list[str] = []
            non_finite(msg, name, bad)
            self.bad.extend(bad)
        return cb

    def spin_until(self, cond: Any, timeout: float) -> bool:
        """Spin until ``cond()`` or ``timeout`` s."""
        return spin_until(self.executor, cond, timeout)

    def since(self, name: str, t: float) -> list[tuple[float, Any]]:
        """Messages of ``name`` that arrived after wall time ``t``."""
        return [(ts, m) for ts, m in self.got[name] if ts > t]

    def statuses(self, node: str, t: float) -> list[tuple[float, Any]]:
        """(arrival, DiagnosticStatus) of ``node`` after ``t``."""
        return [(ts, st) for ts, d in self.since('/diagnostics', t) for st in d.status
                if st.hardware_id == node]

    def close(self) -> None:
        """Destroy the probe and its context."""
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


class Loop:
    """Node processes of one namespace; any can be killed and started again."""

    def __init__(self, ns: str, params_file: Path, log_dir: Path,
                 overrides: dict[str, list[str]]) -> None:
        """Remember how to start each node; ``overrides[name]`` are extra ``-p`` args."""
        self.ns = ns
        self.params_file = params_file
        self.log_dir = log_dir
        self.overrides = overrides
        self.env = ros_env(int(os.environ['ROS_DOMAIN_ID']))
        self.procs: dict[str, NodeProcess] = {}
        self.restarts = 0

    def start(self, name: str) -> None:
        """Start (or restart) node ``name``."""
        args = ['-r', f'__ns:={self.ns}', '--params-file', str(self.params_file)]
        for p in self.overrides.get(name, []):
            args += ['-p', p]
        log_dir = self.log_dir / f'{name}_{self.restarts}'
        log_dir.mkdir(parents=True)
        self.procs[name] = NodeProcess(name, args, self.env, log_dir)

    def kill(self, name: str) -> float:
        """SIGKILL node ``name``; return the wall time of the kill."""
        p = self.procs.pop(name)
        t = time.monotonic()
        p.proc.kill()
        p.proc.wait()
        p.stop()                     # closes its log
        return t

    def check_alive(self) -> None:
        """Fail with the log of a node that died by itself."""
        for name, p in self.procs.items():
            assert p.alive(), f'{name} died:\n{p.log_tail(20)}'

    def close(self) -> None:
        """Stop every process."""
        stop_all(list(self.procs.values()))


@pytest.fixture
def tmp_logs(tmp_path: Path) -> Path:
    return tmp_path


def ros_time_of(t_monotonic: float) -> float:
    """Return the ROS time (real time: the system clock) of a time.monotonic() reading."""
    return time.time() - (time.monotonic() - t_monotonic)


def angle_error_deg(probe: Probe, t0: float) -> np.ndarray:
    """|theta - theta_d| (deg) of the true angle over samples after wall time t0."""
    return np.array([abs(math.degrees(m.position[0] - math.radians(STEP_DEG)))
                     for _, m in probe.since('true_state', t0)])


def wait_settled(probe: Probe, loop: Loop, timeout: float, hold: float = 1.0) -> float:
    """Wait until the true angle stayed within SETTLED_DEG for ``hold`` s; return when."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        probe.spin_until(lambda: False, 0.2)
        loop.check_alive()
        now = time.monotonic()
        recent = probe.since('true_state', now - hold)
        if len(recent) > 10 and angle_error_deg(probe, now - hold).max() < SETTLED_DEG:
            return now
    recent_err = angle_error_deg(probe, time.monotonic() - hold)
    latest = {}
    for _, d in probe.got['/diagnostics']:
        for st in d.status:
            latest[st.hardware_id] = (st.message,
                                      {kv.key: kv.value for kv in st.values})
    raise AssertionError(f'not settled within {timeout} s: error '
                         f'{recent_err.min() if recent_err.size else math.nan:.2f}..'
                         f'{recent_err.max() if recent_err.size else math.nan:.2f} deg; '
                         f'latest diagnostics: {latest}')


#: the truth and each node's output (fewer topics: less load next to the loop)
SMA_TOPICS = {'true_state': JointState, 'joint_states': JointState,
              'state_estimate': JointState, 'stress_setpoint': FluidPressure,
              'wire_voltage': Float64}


def test_sma_loop_goes_safe_when_a_node_dies_and_recovers_after_its_restart(tmp_logs):
    rate = 200.0
    loop = Loop(SMA_NS, config_file('sma_arm.yaml'), tmp_logs, {
        'sma_arm_sim': [f'sample_rate:={rate}', f'node.command_timeout:={COMMAND_TIMEOUT}'],
        'sma_ekf': [f'command_timeout:={COMMAND_TIMEOUT}'],
        'sma_sliding_mode': [f'loop.input_timeout:={INPUT_TIMEOUT}'],
        'sma_stress_pid': [f'loop.input_timeout:={INPUT_TIMEOUT}'],
        'sma_setpoint': [f'reference:=step:{STEP_DEG:g}']})
    probe = Probe(SMA_NS, SMA_TOPICS)
    input_timeout = INPUT_TIMEOUT
    command_timeout = COMMAND_TIMEOUT
    report: dict[str, Any] = {}
    try:
        for name in ('sma_arm_sim', 'sma_ekf', 'sma_sliding_mode', 'sma_stress_pid',
                     'sma_setpoint'):
            loop.start(name)
        wait_settled(probe, loop, timeout=60.0)
        for victim in ('sma_ekf', 'sma_sliding_mode', 'sma_stress_pid'):
            t_kill = loop.kill(victim)
            t_kill_ros = ros_time_of(t_kill)        # the samples' stamps are ROS time
            limit = command_timeout if victim == 'sma_stress_pid' else input_timeout
            probe.spin_until(lambda: False, limit + 1.5)
            # the voltage the amplifier applied, from each sample (joint_states effort),
            # by stamp: 0 V from the first sample of the all-zero tail on (the PID may give
            # 0 V now and then while running), for at least a second
            applied = [(stamp_to_sec(m.header.stamp), m.effort[0])
                       for _, m in probe.since('joint_states', t_kill)]
            applied = [(t, v) for t, v in applied if t > t_kill_ros]
            live = [k for k, (_, v) in enumerate(applied) if v != 0.0]
            tail = applied[live[-1] + 1:] if live else applied
            assert tail and tail[-1][0] - tail[0][0] > 0.5, (
                f'{victim}: applied voltage not held at 0 V: {applied[-5:]}')
            latency = tail[0][0] - t_kill_ros
            before = applied[:len(applied) - len(tail)][-5:]
            detail = 'applied voltage before the 0 V tail (s after the kill, V): ' + str(
                [(round(t - t_kill_ros, 3), v) for t, v in before])
            assert latency <= limit + SLACK, f'{victim}: 0 V after {latency:.3f} s; {detail}'
            if victim == 'sma_stress_pid':      # nobody commands: the simulator says so
                assert any('command stale' in st.message
                           for _, st in probe.statuses('sma_arm_sim', t_kill)), \
                    [(round(ts - t_kill, 3), st.message)
                     for ts, st in probe.statuses('sma_arm_sim', t_kill - 2.0)]
            probe.spin_until(lambda: False, 1.0)         # the arm cools for a while
            loop.check_alive()
            t_restart = time.monotonic()
            loop.restarts += 1
            loop.start(victim)
            t_settled = wait_settled(probe, loop, timeout=60.0)
            report[victim] = (latency, t_settled - t_restart)
        assert not probe.bad, f'non-finite values: {probe.bad[:5]}'
        print('faults (safe-output latency s, resettle after restart s):', report)
    finally:
        probe.close()
        loop.close()


#: the commands only: a probe on every 1 kHz topic would load the two cores the loop needs
PLATE_TOPICS = {'coil_voltage': Float64MultiArray}


def plate_status(probe: Probe, t: float) -> dict[str, str]:
    """Key/values of the newest plate_sim diagnostics after t."""
    st = probe.statuses('plate_sim', t)
    return {kv.key: kv.value for kv in st[-1][1].values} if st else {}


def test_plate_stays_up_on_the_fallback_when_its_controller_dies(tmp_logs):
    from sma_levitation_ros.levitation.params import PlateSimConfig
    loop = Loop(PLATE_NS, config_file('plate.yaml'), tmp_logs, {})
    probe = Probe(PLATE_NS, PLATE_TOPICS)
    command_timeout = PlateSimConfig().node.command_timeout
    try:
        loop.start('plate_modal_lqr')
        loop.start('plate_sim')
        # the controller drives the plate (commands arrive)
        assert probe.spin_until(lambda: len(probe.got['coil_voltage']) > 2000, 60.0)
        loop.check_alive()
        t_kill = loop.kill('plate_modal_lqr')
        t_kill_ros = ros_time_of(t_kill)

        def spell_start() -> float:     # ROS time the simulator's stale spell began
            for _, st in probe.statuses('plate_sim', t_kill):
                values = {kv.key: kv.value for kv in st.values}
                if float(values.get('last_stale_spell_start_s', 0.0)) > t_kill_ros:
                    return float(values['last_stale_spell_start_s'])
            return 0.0
        # by the simulator's own account, not by arrival: a status may be lost or late
        assert probe.spin_until(lambda: spell_start() > 0.0, 5.0)
        latency = spell_start() - t_kill_ros
        assert latency <= command_timeout + SLACK, f'fallback after {latency:.3f} s'
        probe.spin_until(lambda: False, 2.0)             # held by the fallback alone
        loop.check_alive()
        alone = plate_status(probe, time.monotonic() - 1.2)
        assert alone['fallback_active'] == 'True' and alone['touchdowns'] == '0'
        t_restart = time.monotonic()
        loop.restarts += 1
        loop.start('plate_modal_lqr')
        assert probe.spin_until(lambda: len(probe.since('coil_voltage', t_restart)) > 1000,
                                60.0)
        taken = plate_status(probe, time.monotonic() - 1.2)
        probe.spin_until(lambda: False, 2.5)             # the controller holds it again
        loop.check_alive()
        end = plate_status(probe, time.monotonic() - 1.2)
        assert end['touchdowns'] == '0'
        # after the take-over the controller, not the fallback, drives most samples
        samples = float(end['sim_time_s']) - float(taken['sim_time_s'])
        on_fallback = (int(end['fallback_samples']) - int(taken['fallback_samples'])) / (
            samples * 1000.0)
        assert samples > 1.0 and on_fallback < 0.5
        # the plate never came near a touchdown (5 mm gap, touchdown at 0.5 mm)
        assert float(end['max_abs_gap_deviation_m']) < 3e-3
        assert not probe.bad, f'non-finite values: {probe.bad[:5]}'
        print(f'plate: fallback after {latency:.3f} s, '
              f'{int(alone["fallback_samples"])} samples on the fallback alone, after the '
              f'restart {100 * on_fallback:.1f} % on the fallback, max |z| '
              f'{float(end["max_abs_gap_deviation_m"]) * 1e6:.0f} um')
    finally:
        probe.close()
        loop.close()

# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
The SMA loop in real time with the simulator's system clock off (libfaketime).

``sma_arm_sim`` runs under libfaketime (``LD_PRELOAD``, ``FAKETIME_DONT_FAKE_MONOTONIC=1``:
its ROS clock is off, its monotonic clock is not, as after NTP slewed or stepped one
machine's clock); the set-point, EKF, sliding-mode and stress PID processes and the
runner's recorder keep the true clock. Offsets of -0.5 s and +0.3 s, a drift of x1.001,
and a step of -1 s during the run: the arm must reach the 40 deg set-point, the
controllers must drop no more than a few inputs as late and refuse none for its clock,
and the EKF (on the true clock) must have seen the simulator's stamps off by that much
(its ``max_stamp_lead_s`` on /diagnostics).

Opt-in: real time depends on the machine's speed (``SMA_LEVITATION_REALTIME_TESTS=1``,
as test_faults.py), and libfaketime must be installed (Debian/Ubuntu: ``apt-get install
faketime libfaketime``; or ``FAKETIME_LIB=/path/libfaketimeMT.so.1``); skipped with the
reason otherwise.
"""

from __future__ import annotations

import glob
import os
from pathlib import Path
import threading
import time

import numpy as np
import pytest
from rosbags.highlevel import AnyReader
from rosbags.typesys import get_typestore, Stores
from sma_levitation_ros.engine.common import read_bag, stamp_ns
from sma_levitation_ros.engine.processes import Placement
from sma_levitation_ros.engine.sma_ros import run_sma_ros
from sma_levitation_ros.sma.config import SmaConfig


def _libfaketime() -> str | None:
    """Return the path of the multi-threaded libfaketime, or None."""
    env = os.environ.get('FAKETIME_LIB')
    if env:
        return env if os.path.isfile(env) else None
    found = sorted(glob.glob('/usr/lib/*/faketime/libfaketimeMT.so.1')
                   + glob.glob('/usr/lib/faketime/libfaketimeMT.so.1')
                   + glob.glob('/usr/local/lib/faketime/libfaketimeMT.so.1'))
    return found[0] if found else None


LIB = _libfaketime()
pytestmark = [
    pytest.mark.skipif(os.environ.get('SMA_LEVITATION_REALTIME_TESTS') != '1',
                       reason='real time depends on the machine speed; run it with '
                              'SMA_LEVITATION_REALTIME_TESTS=1'),
    pytest.mark.skipif(LIB is None, reason='libfaketime is not installed (Debian/Ubuntu: '
                       'apt-get install faketime libfaketime; or set FAKETIME_LIB)'),
]

STEP_DEG = 40.0
DURATION = 8.0
#: the arm is within this of the set-point over the last second (deg)
SETTLED_DEG = 1.0


def _run(tmp_path: Path, env: dict[str, str]) -> Path:
    """Run the loop with the simulator under libfaketime; return the run's folder."""
    out = tmp_path / 'run'
    env = {'LD_PRELOAD': str(LIB), 'FAKETIME_DONT_FAKE_MONOTONIC': '1', **env}
    run_sma_ros(SmaConfig(), f'step:{STEP_DEG:g}', 'smc', DURATION, out, realtime=True,
                placement={'sma_arm_sim': Placement((), env)}, graph_settle_s=4.0)
    return out


def _check(out: Path) -> tuple[np.ndarray, np.ndarray, dict[str, dict[str, str]]]:
    """
    Check the loop worked; return the EKF's view of the simulator's clock and the diagnostics.

    The arm is within SETTLED_DEG of the set-point over the last 500 samples recorded
    (the recorder may fall behind the 1 kHz streams on a busy machine, so neither its
    clock nor a count per second of it is used); no controller refused an input for its
    clock or dropped more than a few as late. Returned: (the EKF's clock s, its
    ``max_stamp_lead_s``) of each diagnostics period in which it fused measurements:
    the simulator's stamps minus the EKF's (true) clock, less the quickest delivery, and
    each node's last diagnostics values.
    """
    series, diags = read_bag(out / 'bag')
    theta = np.degrees([m.position[0] for _, m in series['true_state']])
    assert len(theta) > 500 * DURATION
    tail = theta[-500:]
    error = np.abs(tail - STEP_DEG).max()
    assert error < SETTLED_DEG, f'arm at {tail.mean():.2f} deg, set-point {STEP_DEG:g} deg'
    late = {}
    for node in ('sma_ekf', 'sma_sliding_mode', 'sma_stress_pid'):
        d = diags[node]
        assert int(d['clock_offset_refused_inputs']) == 0, (node, d)
        late[node] = int(d.get('late_inputs', 0))
        assert late[node] < 20, (node, d)
    t, leads = _ekf_leads(out / 'bag')
    assert len(leads) >= 4, "the EKF reported its inputs' lead in too few periods"
    print(f'\n{out.parent.name}: last 500 samples {tail.mean():.2f} deg (max error '
          f'{error:.2f} deg); EKF max_stamp_lead_s first {leads[0]:+.4f} s, median '
          f'{np.median(leads):+.4f} s, last {leads[-1]:+.4f} s over {len(leads)} periods; '
          f'late inputs {late}; simulator ros_clock_steps '
          f'{diags["sma_arm_sim"].get("ros_clock_steps")}, EKF clock_steps '
          f'{diags["sma_ekf"].get("clock_steps")}')
    return t - t[0], leads, diags


def _ekf_leads(bag: Path) -> tuple[np.ndarray, np.ndarray]:
    """Return (stamp s, max_stamp_lead_s) of the EKF's diagnostics in which it fused samples."""
    t, leads, updates = [], [], 0
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        conns = [c for c in reader.connections if c.topic.endswith('/diagnostics')]
        for conn, _, raw in reader.messages(connections=conns):
            msg = reader.deserialize(raw, conn.msgtype)
            for st in msg.status:
                if st.name.split(':', 1)[0].rsplit('/', 1)[-1] != 'sma_ekf':
                    continue
                v = {kv.key: kv.value for kv in st.values}
                n = int(v.get('updates', 0))
                if n > updates and 'max_stamp_lead_s' in v:
                    t.append(stamp_ns(msg) * 1e-9)
                    leads.append(float(v['max_stamp_lead_s']))
                updates = max(updates, n)
    return np.array(t), np.array(leads)


#: the EKF's max_stamp_lead_s is the offset less the quickest delivery of a period (s)
LEAD_TOL = 0.02


@pytest.mark.parametrize('faketime, offset', [('-0.5', -0.5), ('+0.3', 0.3)])
def test_arm_reaches_the_set_point_with_the_simulators_clock_offset(tmp_path, faketime, offset):
    _, leads, _ = _check(_run(tmp_path, {'FAKETIME': faketime}))
    assert np.median(leads) == pytest.approx(offset, abs=LEAD_TOL)


def test_arm_reaches_the_set_point_with_the_simulators_clock_drifting(tmp_path):
    t, leads, _ = _check(_run(tmp_path, {'FAKETIME': '+0 x1.001'}))
    # the sim's clock gains 1 ms per second on the EKF's
    slope = np.polyfit(t, leads, 1)[0]
    print(f"the simulator's stamps gain {slope * 1e6:+.0f} ppm on the EKF's clock")
    assert slope == pytest.approx(1e-3, abs=2e-4)


def test_arm_reaches_the_set_point_through_a_step_of_the_simulators_clock(tmp_path):
    # libfaketime rereads its offset from the file every second: -1 s during the run
    spec = tmp_path / 'faketime'
    spec.write_text('+0\n')

    def step_later() -> None:
        while not (tmp_path / 'run' / 'bag').exists():
            time.sleep(0.05)
        time.sleep(4.0 + DURATION / 2)    # the graph settles 4 s, then the run
        spec.write_text('-1\n')

    stepper = threading.Thread(target=step_later, daemon=True)
    stepper.start()
    _, leads, diags = _check(_run(tmp_path, {'FAKETIME_TIMESTAMP_FILE': str(spec),
                                             'FAKETIME_CACHE_DURATION': '1'}))
    stepper.join(timeout=1.0)
    assert leads[0] == pytest.approx(0.0, abs=LEAD_TOL)
    assert leads[-1] == pytest.approx(-1.0, abs=LEAD_TOL)
    assert int(diags['sma_arm_sim']['ros_clock_steps']) >= 1
    assert int(diags['sma_ekf']['clock_steps']) >= 1

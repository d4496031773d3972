# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
The SMA loop in real time with the simulator's system clock off (libfaketime).

``sma_arm_sim`` runs under libfaketime (``LD_PRELOAD``, ``FAKETIME_DONT_FAKE_MONOTONIC=1``:
its ROS clock is off, its monotonic clock is not, as after NTP slewed or stepped one
machine's clock); the set-point, EKF, sliding-mode and stress PID processes and the
runner's recorder keep the true clock. Offsets of -0.5 s and +0.3 s, a drift of x1.001,
and a step of -1 s two seconds into the run: the arm must reach the 40 deg set-point,
the controllers must drop no input as late and report no clock offset, and the
recording must show that the simulator's stamps really were off by that much (bag
time minus stamp).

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


def _check(out: Path) -> tuple[np.ndarray, np.ndarray]:
    """
    Check the loop worked; return (bag time s, bag time minus stamp s) of each sample.

    By the recorder's clock (the true one), not by the simulator's stamps: the arm is
    within SETTLED_DEG of the set-point over the run's last second; no controller
    refused an input for its clock or dropped more than a few as late.
    """
    series, diags = read_bag(out / 'bag')
    bag = np.array([t for t, _ in series['true_state']], dtype=np.int64) * 1e-9
    theta = np.degrees([m.position[0] for _, m in series['true_state']])
    tail = theta[bag > bag[-1] - 1.0]
    assert len(tail) > 500
    assert np.abs(tail - STEP_DEG).max() < SETTLED_DEG, (
        f'arm at {tail.mean():.2f} deg, set-point {STEP_DEG:g} deg')
    for node in ('sma_ekf', 'sma_sliding_mode', 'sma_stress_pid'):
        d = diags[node]
        assert int(d['clock_offset_refused_inputs']) == 0, (node, d)
        assert int(d.get('late_inputs', 0)) < 20, (node, d)
    js = series['joint_states']
    t_bag = np.array([t for t, _ in js], dtype=np.int64)
    stamps = np.array([stamp_ns(m) for _, m in js], dtype=np.int64)
    return (t_bag - t_bag[0]) * 1e-9, (t_bag - stamps) * 1e-9


@pytest.mark.parametrize('faketime, lag', [('-0.5', 0.5), ('+0.3', -0.3)])
def test_arm_reaches_the_set_point_with_the_simulators_clock_offset(tmp_path, faketime, lag):
    _, lags = _check(_run(tmp_path, {'FAKETIME': faketime}))
    # the recorder's clock minus the sim's stamps: the offset, plus delivery
    assert np.median(lags) == pytest.approx(lag, abs=0.05)


def test_arm_reaches_the_set_point_with_the_simulators_clock_drifting(tmp_path):
    t, lags = _check(_run(tmp_path, {'FAKETIME': '+0 x1.001'}))
    # the sim's clock gains 1 ms per second on the recorder's
    assert np.polyfit(t, lags, 1)[0] == pytest.approx(-1e-3, abs=2e-4)


def test_arm_reaches_the_set_point_through_a_step_of_the_simulators_clock(tmp_path):
    # libfaketime rereads its offset from the file every second: -1 s halfway through
    spec = tmp_path / 'faketime'
    spec.write_text('+0\n')

    def step_later() -> None:
        while not (tmp_path / 'run' / 'bag').exists():
            time.sleep(0.05)
        time.sleep(4.0 + DURATION / 2)    # the graph settles 4 s, then the run
        spec.write_text('-1\n')

    stepper = threading.Thread(target=step_later, daemon=True)
    stepper.start()
    _, lags = _check(_run(tmp_path, {'FAKETIME_TIMESTAMP_FILE': str(spec),
                                     'FAKETIME_CACHE_DURATION': '1'}))
    stepper.join(timeout=1.0)
    assert np.median(lags[:500]) == pytest.approx(0.0, abs=0.05)
    assert np.median(lags[-500:]) == pytest.approx(1.0, abs=0.05)

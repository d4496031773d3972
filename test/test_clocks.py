# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Real time on clocks that disagree: offsets of +-0.5 s, drift of 1000 ppm, steps of 1 s.

Each sender stamps with its own clock (:class:`SenderClock`: an offset, a drift and one
step against true time); each receiving node gets its messages on its subscription
callbacks with its monotonic clock injected (the message's arrival in true time), so the
runs are deterministic and take no wall time. The stamps start at the receiver's ROS
time, so no run leads it by more than offset + step + the run's length (< 2.5 s, inside
the default ``loop.max_clock_offset`` of 5 s).

A node that judged ages by comparing stamps with its own clock (as before) drops every
input or goes stale at once here; these nodes must compute exactly what they compute on
one clock, keep their diagnostics at OK, and go stale, refuse or report ERROR only where
that is the truth.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Any, Callable

import numpy as np
import pytest
from rostools import pressure_msg as pressure, RosHarness, temperature_msg as temperature
from sensor_msgs.msg import FluidPressure, JointState
from sma_levitation_ros.control.pid import Pid
from sma_levitation_ros.levitation.controllers import modal_lqr, one_dof
from sma_levitation_ros.levitation.params import PlateModalLqrConfig, PlateOneDofConfig
from sma_levitation_ros.nodes.diagnostics import DROPPED_SHARE_ERROR, ERROR, OK, WARN
from sma_levitation_ros.nodes.messages import InputError
from sma_levitation_ros.nodes.plate_modal_lqr import PlateModalLqrNode
from sma_levitation_ros.nodes.plate_one_dof import PlateOneDofNode
from sma_levitation_ros.nodes.plate_sim import GAP_NAMES
from sma_levitation_ros.nodes.sma_arm_sim import SmaArmSim
from sma_levitation_ros.nodes.sma_ekf import SmaEkfNode
from sma_levitation_ros.nodes.sma_excitation import SmaExcitationNode
from sma_levitation_ros.nodes.sma_position_pid import SmaPositionPidNode
from sma_levitation_ros.nodes.sma_setpoint import SmaSetpointNode
from sma_levitation_ros.nodes.sma_sliding_mode import SmaSlidingModeNode
from sma_levitation_ros.nodes.sma_stress_pid import SmaStressPidNode
from sma_levitation_ros.nodes.stamps import now_sec, sec_to_stamp, stamp_to_sec
from sma_levitation_ros.nodes.timing import CLOCK_STEP_S, DRIFT_ALLOWANCE, InputClock, LeadCheck
from sma_levitation_ros.sma.ekf import SmaEkf
from sma_levitation_ros.sma.params import (PositionPidParams, SmaEkfConfig,
                                           SmaExcitationConfig, SmaSlidingModeConfig,
                                           StressPidParams)
from sma_levitation_ros.sma.sliding_mode import SlidingModeController
from std_msgs.msg import Float64

PERIOD = 1e-3            # s, the samples' period in true time
LATENCY = 2e-4           # s, from stamping to the receiver's callback
N = 1000                 # samples per run (1 s)
STEP_AT = 0.6            # s of true time at which a step happens


@dataclass(frozen=True)
class SenderClock:
    """The clock a sender stamps with, against true time t (s) from the run's start."""

    offset: float = 0.0
    drift: float = 0.0           # 1e-3: runs 1000 ppm fast
    step: float = 0.0            # s, once, at STEP_AT

    def at(self, t0: float, t: float) -> float:
        """Return the stamp (s) of true time t, the run starting at t0 (s)."""
        return (t0 + self.offset + (1.0 + self.drift) * t
                + (self.step if t >= STEP_AT else 0.0))


SYNC = SenderClock()
#: the cases every node is driven through: name -> (primary's clock, secondary's clock)
CASES = {
    'offsets -0.5 s / +0.3 s': (SenderClock(offset=-0.5), SenderClock(offset=0.3)),
    'offsets +0.5 s / -0.5 s': (SenderClock(offset=0.5), SenderClock(offset=-0.5)),
    'drift +1000 ppm': (SenderClock(offset=-0.2, drift=1e-3), SYNC),
    'drift -1000 ppm': (SenderClock(offset=0.2, drift=-1e-3), SenderClock(drift=1e-3)),
    'step +1 s': (SenderClock(step=1.0), SYNC),
    'step -1 s': (SenderClock(offset=-0.3, step=-1.0), SenderClock(offset=0.4)),
    'step -1 s of the secondary': (SYNC, SenderClock(step=-1.0)),
}


class Monotonic:
    """An injected monotonic clock (s): the arrival of each message in true time."""

    def __init__(self) -> None:
        """Start at 100 s."""
        self.t = 100.0

    def __call__(self) -> float:
        """Return the time."""
        return self.t


@pytest.fixture
def ros():
    h = RosHarness()
    yield h
    h.close()


def callbacks(node: Any) -> dict[str, Callable[[Any], None]]:
    """Return the node's subscription callbacks by topic base name (gate included)."""
    return {s.topic_name.rsplit('/', 1)[-1]: s.callback for s in node.subscriptions}


def capture(pub: Any, get: Callable[[Any], Any]) -> list[Any]:
    """Collect ``get(msg)`` of each message a publisher is handed (nodes reuse messages)."""
    got: list[Any] = []
    pub.publish = lambda msg: got.append(get(msg))
    return got


def data(m: Any) -> Any:
    return m.data if not hasattr(m.data, 'tolist') else list(m.data)


def data_fp(m: Any) -> float:
    return m.fluid_pressure


def stamped(value: Callable[[Any], Any]) -> Callable[[Any], tuple[float, Any]]:
    return lambda m: (stamp_to_sec(m.header.stamp), value(m))


def joint(t: float, pos: float, vel: float = 0.0, eff: float | None = None) -> JointState:
    m = JointState(name=['arm'], position=[pos], velocity=[vel],
                   effort=[] if eff is None else [eff])
    sec_to_stamp(t, m.header.stamp)
    return m


def gaps(t: float, y: np.ndarray) -> JointState:
    m = JointState(name=list(GAP_NAMES), position=list(y[:5]), effort=list(y[5:]))
    sec_to_stamp(t, m.header.stamp)
    return m


def status(node: Any) -> tuple[int, str]:
    node.update_diagnostics()
    return node.diag.level, node.diag.message


# ------------------------------------------------------------------ InputClock alone
def stream(clock: SenderClock, n: int, period: float, late: float = 0.05,
           delays: dict[int, float] | None = None) -> tuple[InputClock, list[float]]:
    """Feed n samples stamped by ``clock``; return the InputClock and the dts it gave."""
    ic = InputClock(late_after=late)
    dts, prev = [], None
    for k in range(n):
        t = k * period
        a = 100.0 + t + LATENCY + (delays or {}).get(k, 0.0)
        tc = ic.accept(clock.at(0.0, t), a)
        if prev is not None:
            dts.append(tc - prev)
        prev = tc
        assert not ic.late or k in (delays or {}), f'sample {k} late ({ic.lag:.3g} s)'
    return ic, dts


@pytest.mark.parametrize('clock', [SenderClock(offset=-0.5), SenderClock(offset=0.5),
                                   SenderClock(drift=1e-3), SenderClock(drift=-1e-3)],
                         ids=['-0.5 s', '+0.5 s', '+1000 ppm', '-1000 ppm'])
def test_input_clock_takes_offsets_and_drift_for_an_hour_without_a_late_input(clock):
    # 10 Hz for an hour: the offset floor follows a 1000 ppm drift (3.6 s over the run)
    ic, dts = stream(clock, 36_000, 0.1)
    assert ic.steps == 0
    assert np.allclose(dts, 0.1 * (1.0 + clock.drift), rtol=0, atol=1e-9)
    # the lag stays below the drift allowance's lead over the drift: 1000 ppm of 0.1 s
    assert ic.lag <= 1.01e-4


@pytest.mark.parametrize('step', [1.0, -1.0, 0.05, -0.05, 0.006, -0.006])
def test_input_clock_bridges_a_step_of_the_senders_clock(step):
    ic, dts = stream(SenderClock(offset=0.3, step=step), N, PERIOD)
    assert ic.steps == 1
    assert ic.last_step == pytest.approx(step, abs=1e-6)
    # dt is a period everywhere: across the step it is the arrival interval
    assert np.allclose(dts, PERIOD, rtol=0, atol=1e-6)


def test_input_clock_sees_no_step_when_its_first_message_had_waited():
    # the receiver was busy for 6 ms at the start: it takes sample 0 late and then, from
    # its keep-last queue, sample 6; stamps jump 6 ms while arrivals do not, as a step of
    # the sender's clock would, but within the stream's first 0.1 s that is the first
    # message's wait, not a step
    ic = InputClock(late_after=0.05)
    ic.accept(10.0, 100.0 + 0.006 + LATENCY)
    ic.accept(10.006, 100.0 + 0.006 + LATENCY + 1e-5)
    for k in range(7, 300):
        ic.accept(10.0 + 1e-3 * k, 100.0 + 1e-3 * k + LATENCY)
        assert not ic.late, k
    assert ic.steps == 0 and ic.lag == pytest.approx(0.0, abs=1e-4)
    # the same 6 ms forward later on is a step
    ic.accept(10.3 + 0.006, 100.3 + LATENCY)
    assert ic.steps == 1 and ic.last_step == pytest.approx(0.006, abs=1e-6)


def test_input_clock_refuses_repeats_and_small_reorders_and_finds_late_messages():
    ic = InputClock(late_after=0.05)
    ic.accept(10.000, 100.0)
    ic.accept(10.001, 100.001)
    # the receiver's monotonic time of a stamp: the fastest path's
    assert ic.to_arrival(10.0005) == pytest.approx(100.0005, abs=1e-9)
    with pytest.raises(InputError, match='repeated or out of order'):
        ic.accept(10.001, 100.002)                      # a repeat
    with pytest.raises(InputError, match='repeated or out of order'):
        ic.accept(10.001 - 0.8 * CLOCK_STEP_S, 100.002)     # behind by less than a step
    assert ic.stamp == 10.001 and ic.steps == 0          # left as it was
    # a message that waited 60 ms (a stalled process) is late; the newest one, taken
    # right after it (a keep-last-1 queue holds only that), is not
    ic.accept(10.002, 100.062)
    assert ic.late and ic.lag == pytest.approx(0.06 - DRIFT_ALLOWANCE * 0.061, abs=1e-9)
    assert ic.fresh == 100.001                           # a late message is not fresh
    ic.accept(10.062, 100.0621)
    assert not ic.late and ic.age(100.1) == pytest.approx(0.0379, abs=1e-9)


def test_lead_check_refuses_stamps_ahead_beyond_the_tolerance_and_names_both():
    lead = LeadCheck(0.5)
    lead(100.4, 100.0)
    with pytest.raises(InputError, match=r'0\.7 s ahead .*loop\.max_clock_offset \(0\.5 s\)'):
        lead(100.7, 100.0)
    assert lead.refused == 1 and lead.refused_lead == pytest.approx(0.7)
    assert lead.take_max() == pytest.approx(0.7) and lead.take_max() is None


# ------------------------------------------------------------------ the voltage nodes
def run_pair(node: Any, primary: str, secondary: str, make: Callable[[str, float, int], Any],
             clocks: tuple[SenderClock, SenderClock], n: int = N,
             watchdog: Callable[[], None] | None = None) -> Monotonic:
    """Drive a two-input node: secondary, then primary, per sample; the watchdog per 10 ms."""
    mono = Monotonic()
    node.monotonic = mono
    cb = callbacks(node)
    t0 = now_sec(node)
    for k in range(n):
        t = k * PERIOD
        mono.t = 100.0 + t + LATENCY
        cb[secondary](make(secondary, clocks[1].at(t0, t), k))
        mono.t += 1e-5
        cb[primary](make(primary, clocks[0].at(t0, t), k))
        if watchdog is not None and k % 10 == 9:
            watchdog()
    return mono


def stress_inputs(topic: str, t: float, k: int) -> FluidPressure:
    if topic == 'stress_setpoint':      # an error of 0.2 MPa +- 2 MPa: 0..10 V
        return pressure(t, 195.2e6 + 2e6 * math.sin(k / 80.0))
    return pressure(t, 195e6 + 0.5e6 * math.cos(k / 50.0))


@pytest.mark.parametrize('case', list(CASES))
def test_stress_pid_on_disagreeing_clocks_is_the_pid_of_one_clock(ros, case):
    clocks = CASES[case]
    node = ros.start(SmaStressPidNode, use_heating_limit=False)
    volts = capture(node.pub, data)
    mono = run_pair(node, 'stress_setpoint', 'stress_estimate', stress_inputs, clocks,
                    watchdog=node._watchdog)
    pid = Pid(StressPidParams().pid)
    dt = PERIOD * (1.0 + clocks[0].drift)
    want = []
    for k in range(N):
        want.append(pid.update(stress_inputs('stress_setpoint', 0.0, k).fluid_pressure,
                               stress_inputs('stress_estimate', 0.0, k).fluid_pressure,
                               PERIOD if k == 0 else dt))
    got = np.array(volts)
    assert len(got) == N and node.stale == 0 and node.late == 0 and node.rejected == 0
    assert np.mean((got > 0.1) & (got < 19.9)) > 0.8     # the PID's range, not a clamp
    # stamps resolve 0.24 us near 1.8e9 s: dt is the period to 2.4e-4
    assert np.abs(got - np.array(want)).max() < 1e-3
    assert status(node) == (OK, 'running')
    assert node.diag.values['clock_steps'] == sum(c.step != 0.0 for c in clocks)
    # the inputs stop: stale by the node's own monotonic clock, 0 V, ERROR
    mono.t += 0.06
    node._watchdog()
    assert node.safe and volts[-1] == 0.0 and node.stale == 1
    assert status(node)[0] == ERROR and 'stale' in node.diag.message


def joint_inputs(topic: str, t: float, k: int) -> JointState:
    if topic == 'angle_setpoint':
        return joint(t, 0.5 + 0.2 * math.sin(k / 100.0))
    return joint(t, 0.4 + 0.1 * math.cos(k / 70.0))


@pytest.mark.parametrize('case', ['offsets -0.5 s / +0.3 s', 'drift -1000 ppm', 'step -1 s'])
def test_position_pid_on_disagreeing_clocks_is_the_pid_of_one_clock(ros, case):
    clocks = CASES[case]
    node = ros.start(SmaPositionPidNode)
    volts = capture(node.pub, data)
    run_pair(node, 'joint_states', 'angle_setpoint', joint_inputs, clocks,
             watchdog=node._watchdog)
    pid = Pid(PositionPidParams().pid)
    dt = PERIOD * (1.0 + clocks[0].drift)
    want = [min(max(pid.update(joint_inputs('angle_setpoint', 0.0, k).position[0],
                               joint_inputs('joint_states', 0.0, k).position[0],
                               PERIOD if k == 0 else dt), 0.0), 20.0) for k in range(N)]
    got = np.array(volts)
    assert len(got) == N and node.stale == 0 and node.late == 0
    assert np.abs(got - np.array(want)).max() < 1e-3
    assert status(node) == (OK, 'running')


def smc_inputs(topic: str, t: float, k: int) -> JointState:
    if topic == 'angle_setpoint':
        return joint(t, 0.7, 0.1 * math.cos(k / 90.0), 0.01)
    return joint(t, 0.3 + 1e-4 * k, 0.05)


@pytest.mark.parametrize('case', list(CASES))
def test_sliding_mode_on_disagreeing_clocks_acts_on_every_estimate(ros, case):
    node = ros.start(SmaSlidingModeNode, use_heating_limit=False)
    out = capture(node.pub, stamped(lambda m: m.fluid_pressure))
    run_pair(node, 'state_estimate', 'angle_setpoint', smc_inputs, CASES[case])
    cfg = SmaSlidingModeConfig()
    law = SlidingModeController(cfg.arm, cfg.transmission, cfg.smc)
    want = []
    for k in range(N):
        est, sp = smc_inputs('state_estimate', 0.0, k), smc_inputs('angle_setpoint', 0.0, k)
        want.append(law.stress_setpoint(est.position[0], est.velocity[0], sp.position[0],
                                        sp.velocity[0], sp.effort[0]))
    assert len(out) == N and node.stale == 0 and node.late == 0 and node.rejected == 0
    assert np.array_equal([v for _, v in out], want)
    # each output carries its estimate's stamp, as sent
    assert out[-1][0] - out[0][0] == pytest.approx(
        CASES[case][0].at(0.0, (N - 1) * PERIOD) - CASES[case][0].at(0.0, 0.0), abs=1e-6)
    assert status(node) == (OK, 'running')


def test_sliding_mode_set_point_stale_by_arrival_not_by_stamp(ros):
    # the set-point's stamps are 0.4 s behind the estimate's: still fresh; it stops: stale
    node = ros.start(SmaSlidingModeNode, use_heating_limit=False)
    out = capture(node.pub, data_fp)
    clocks = (SenderClock(offset=0.2), SenderClock(offset=-0.2))
    mono = run_pair(node, 'state_estimate', 'angle_setpoint', smc_inputs, clocks, n=100)
    assert len(out) == 100
    cb = callbacks(node)
    t0 = now_sec(node)
    for k in range(100, 200):                       # estimates only, 1 ms apart
        mono.t += PERIOD
        cb['state_estimate'](smc_inputs('state_estimate', clocks[0].at(t0, k * PERIOD), k))
    # the estimates from 50 ms after the last set-point's arrival on find it stale
    assert node.stale == 51 and len(out) == 149
    assert status(node)[0] == ERROR and 'stale' in node.diag.message


# ------------------------------------------------------------------ what a node drops
def test_inputs_ahead_beyond_max_clock_offset_are_refused_with_an_error(ros, capfd):
    node = ros.start(SmaStressPidNode, **{'loop.max_clock_offset': 0.5,
                                          'use_heating_limit': False})
    volts = capture(node.pub, data)
    run_pair(node, 'stress_setpoint', 'stress_estimate', stress_inputs,
             (SenderClock(offset=100.0), SYNC), n=200)
    assert volts == [] and node.lead.refused == 200
    level, message = status(node)
    assert level == ERROR
    assert '200 inputs refused' in message and 'loop.max_clock_offset (0.5 s)' in message
    assert float(message.split('stamped ')[1].split(' s')[0]) == pytest.approx(100.0, abs=0.1)
    assert node.diag.values['clock_offset_refused_inputs'] == 200
    log = capfd.readouterr().err
    assert '[ERROR]' in log and 'ahead of this node' in log and 'loop.max_clock_offset' in log
    # within the tolerance the same stamps pass
    node = ros.start(SmaStressPidNode, **{'loop.max_clock_offset': 200.0,
                                          'use_heating_limit': False})
    volts = capture(node.pub, data)
    run_pair(node, 'stress_setpoint', 'stress_estimate', stress_inputs,
             (SenderClock(offset=100.0), SYNC), n=200)
    assert len(volts) == 200 and status(node) == (OK, 'running')
    assert node.diag.values['max_stamp_lead_s'] == pytest.approx(100.0, abs=0.5)


@pytest.mark.parametrize('late_every, level', [(10, ERROR), (40, WARN), (0, OK)])
def test_a_node_dropping_more_than_a_small_share_reports_error(ros, late_every, level):
    # gap samples at 10 Hz; every late_every-th one waited 80 ms upstream (its stamp in
    # order, its arrival late): dropped as late, 10 % and 2.5 % of the inputs
    node = ros.start(PlateModalLqrNode)
    out = capture(node.pub, data)
    mono = Monotonic()
    node.monotonic = mono
    cb = callbacks(node)['gap_sensors']
    t0 = now_sec(node) - 50.0
    n = 400
    for k in range(n):
        t = k * 0.1
        late = bool(late_every) and k % late_every == late_every - 1
        mono.t = 100.0 + t + LATENCY + 0.08 * late
        cb(gaps(t0 + t, np.zeros(10)))
    dropped = n // late_every if late_every else 0
    assert node.late == dropped and len(out) == n - dropped
    got, message = status(node)
    assert got == level
    assert (dropped / n > DROPPED_SHARE_ERROR) == (level == ERROR)
    if dropped:
        assert f'{dropped} late' in message and (f'of {n} inputs' in message) == (level == ERROR)


def test_a_simulator_refusing_more_than_a_small_share_of_commands_reports_error(ros):
    sim = ros.start(SmaArmSim)
    mono = Monotonic()
    sim.monotonic = mono
    cb = callbacks(sim)['wire_voltage']
    for k in range(100):
        cb(Float64(data=math.nan if k % 10 == 0 else 1.0))     # 10 % refused
    sim._diagnostics_tick()
    assert sim.diag.level == ERROR and '10 of 100 commands refused' in sim.diag.message
    for _ in range(100):
        cb(Float64(data=1.0))
    sim._realtime_tick()                # fresh commands: running
    sim._diagnostics_tick()
    assert sim.diag.level == OK


# ------------------------------------------------------------------ the estimator
def measurements(k: int) -> tuple[float, float]:
    """(angle rad, applied voltage V) of sample k: a heated, moving wire."""
    return 0.2 + 0.1 * math.sin(k / 200.0), 6.0 + 4.0 * math.sin(k / 300.0)


def run_ekf(ros: RosHarness, clock: SenderClock, effort: bool,
            commands: dict[int, float] | None = None, **params: Any) -> tuple[Any, list[Any]]:
    node = ros.start(SmaEkfNode, **params)
    est = capture(node.pub_state, lambda m: (m.position[0], m.velocity[0]))
    temp = capture(node.pub_temp, lambda m: m.temperature)
    mono = Monotonic()
    node.monotonic = mono
    cb = callbacks(node)
    t0 = now_sec(node)
    for k in range(N):
        mono.t = 100.0 + k * PERIOD + LATENCY
        if commands and k in commands:
            cb['wire_voltage'](Float64(data=commands[k]))
        y, v = measurements(k)
        cb['joint_states'](joint(clock.at(t0, k * PERIOD), y, eff=v if effort else None))
    return node, [(*e, t) for e, t in zip(est, temp)]


@pytest.mark.parametrize('case', ['offsets -0.5 s / +0.3 s', 'step +1 s', 'step -1 s'])
def test_ekf_on_a_disagreeing_clock_is_the_filter_of_one_clock(ros, case):
    node, got = run_ekf(ros, CASES[case][0], effort=True)
    cfg = SmaEkfConfig()
    ekf = SmaEkf(cfg.model, cfg.ekf)
    want = []
    for k in range(N):
        y, v = measurements(k)
        if k:
            ekf.predict(measurements(k)[1], PERIOD)
        ekf.update(y)
        want.append((ekf.x[0], ekf.x[1], ekf.x[3]))
    assert len(got) == N and node.rejected == 0
    assert node.ekf.health.resets == 0                  # a 1 s step is no gap: no restart
    assert np.abs(np.array(got) - np.array(want)).max() < 1e-4
    assert status(node) == (OK, 'estimating')


@pytest.mark.parametrize('drift', [1e-3, -1e-3])
def test_ekf_on_a_drifting_clock_integrates_its_stamps(ros, drift):
    # dt is the sender's 1.001 or 0.999 ms: the estimate differs from one clock's by that
    _, sync = run_ekf(ros, SYNC, effort=True)
    node, got = run_ekf(ros, SenderClock(offset=0.4, drift=drift), effort=True)
    diff = np.abs(np.array(got) - np.array(sync)).max(axis=0)
    assert 0.0 < diff[2] < 0.05                         # degC: 0.1 % of the heating
    assert diff[0] < 1e-4                               # rad: the angle is measured
    assert node.ekf.health.resets == 0 and status(node) == (OK, 'estimating')


@pytest.mark.parametrize('clock', [SenderClock(offset=-0.5), SenderClock(offset=0.3),
                                   SenderClock(offset=0.2, step=-1.0)],
                         ids=['-0.5 s', '+0.3 s', 'step -1 s'])
def test_ekf_without_effort_heats_with_the_commands_as_they_arrived(ros, clock):
    # commands arrive at the node's monotonic times; measurements carry no applied
    # voltage: the prediction places the commands by the measurements' arrivals, so the
    # estimate is the same whatever the sensor's clock says
    commands = {100: 12.0, 400: 4.0, 900: 15.0, 1200: 0.0}
    _, sync = run_ekf(ros, SYNC, effort=False, commands=commands)
    node, got = run_ekf(ros, clock, effort=False, commands=commands)
    assert node.from_commands == N - 1
    # to the stamps' resolution (0.24 us near 1.8e9 s; a misplaced command would be
    # off by the clocks' offset, 0.3 s or more: degrees)
    assert np.abs(np.array(got) - np.array(sync)).max() < 1e-4
    # and the commands did heat it: 12-15 V for 1.1 s
    assert max(g[2] for g in got) > 25.0


# ------------------------------------------------------------------ the plate
@pytest.mark.parametrize('cls, factory, cfg_cls', [
    (PlateModalLqrNode, modal_lqr, PlateModalLqrConfig),
    (PlateOneDofNode, one_dof, PlateOneDofConfig)])
@pytest.mark.parametrize('clock', [SenderClock(offset=-0.5), SenderClock(drift=-1e-3),
                                   SenderClock(offset=0.5, step=-1.0)],
                         ids=['-0.5 s', '-1000 ppm', 'step -1 s'])
def test_plate_controller_on_a_disagreeing_clock_computes_every_sample(ros, cls, factory,
                                                                       cfg_cls, clock):
    node = ros.start(cls)
    out = capture(node.pub, data)
    mono = Monotonic()
    node.monotonic = mono
    cb = callbacks(node)['gap_sensors']
    core = factory(cfg_cls())
    rng = np.random.default_rng(3)
    t0 = now_sec(node)
    want = []
    for k in range(N):
        mono.t = 100.0 + k * PERIOD + LATENCY
        y = np.r_[rng.normal(0.0, 1e-4, 5), rng.normal(0.0, 1e-2, 5)]
        cb(gaps(clock.at(t0, k * PERIOD), y))
        want.append(core.update(y).copy())
        if k % 5 == 4:
            node._watchdog()
    assert len(out) == N and node.stale == 0 and node.late == 0 and node.rejected == 0
    got = np.array(out)
    v = np.clip(np.array(want), node.ctrl.v_min, node.ctrl.v_max)
    assert np.array_equal(got, v)
    assert status(node) == (OK, 'running')
    mono.t += cfg_cls().loop.input_timeout + 1e-3       # no input: stale by arrival
    node._watchdog()                                    # (it reports at once)
    assert node.safe and node.diag.level == ERROR and 'stale' in node.diag.message


# ------------------------------------------------------------------ the sources
class RosClock:
    """An injected ROS clock: the monotonic clock plus an offset that drifts and steps."""

    def __init__(self, mono: Monotonic, offset: float) -> None:
        """ROS time = monotonic + offset."""
        self.mono = mono
        self.offset = offset
        self.drift = 0.0
        self._since = mono.t

    def __call__(self) -> float:
        """Return the ROS time (s)."""
        return self.mono.t + self.offset + self.drift * (self.mono.t - self._since)


def test_simulator_stamps_follow_the_ros_clock_as_a_daq_does(ros):
    sim = ros.start(SmaArmSim, **{'node.autostart': False})
    mono = Monotonic()
    ros_clock = RosClock(mono, 1.8e9)
    sim.monotonic = mono
    sim._ros_now = ros_clock
    meas = capture(sim.pub_joint, lambda m: stamp_to_sec(m.header.stamp))
    assert sim.start()
    start = mono.t
    ticks = 0

    def run(seconds: float) -> None:    # one tick per period, half a period late
        nonlocal ticks
        for _ in range(int(round(seconds / sim.dt))):
            ticks += 1
            mono.t = start + (ticks + 0.5) * sim.dt
            sim._realtime_tick()

    def stamps() -> np.ndarray:
        return np.array(meas)

    def sample_instant() -> float:       # the ROS time of the last sample's instant
        return ros_clock() - 0.5 * sim.dt * (1.0 + ros_clock.drift)

    run(0.5)                       # one clock: start + k periods, the ROS time of the sample
    t = stamps()
    assert len(t) == 501 and np.abs(np.diff(t) - sim.dt).max() < 1e-6
    assert t[-1] == pytest.approx(sample_instant(), abs=1e-6)
    # the ROS clock drifts 1000 ppm against the monotonic one: followed smoothly
    ros_clock.drift, ros_clock._since = 1e-3, mono.t
    run(2.0)
    t = stamps()[501:]
    assert np.abs(np.diff(t) / sim.dt - 1.0).max() < 0.012      # within STAMP_SLEW
    assert abs(t[-1] - sample_instant()) < 2e-4                 # 100 us behind at most
    assert sim.clock_steps == 0
    # an NTP step of -1 s: the next stamp is 1 s back at once, counted; the plant's time
    # and its command timeout keep the monotonic clock
    n = len(meas)
    ros_clock.offset -= 1.0
    run(0.01)
    t = stamps()
    assert t[n] - t[n - 1] == pytest.approx(-1.0 + sim.dt, abs=2e-4)
    assert t[-1] == pytest.approx(sample_instant(), abs=2e-4)
    assert sim.clock_steps == 1 and sim.k == 2510 and sim.overruns == 0


def test_setpoint_trajectory_runs_on_the_monotonic_clock(ros):
    node = ros.start(SmaSetpointNode, reference='sine:30,10,2.0')
    out = capture(node.pub, stamped(lambda m: m.position[0]))
    mono = Monotonic()
    node.monotonic = mono
    for k in range(100):
        mono.t = 100.0 + 0.01 * k
        node._on_timer()
    pos = np.array([p for _, p in out])
    want = np.radians(30.0 + 10.0 * np.sin(2.0 * 0.01 * np.arange(100)))
    assert np.allclose(pos, want, atol=1e-12)
    # stamped with the ROS clock
    assert out[-1][0] == pytest.approx(now_sec(node), abs=1.0)


# ------------------------------------------------------------------ the excitation
@pytest.mark.parametrize('case', ['offsets -0.5 s / +0.3 s', 'drift +1000 ppm', 'step -1 s'])
def test_excitation_plays_its_programme_on_the_sensors_timeline(ros, case):
    clocks = CASES[case]
    # levels change 0.5 ms between samples, away from the stamps' resolution
    programme = 'steps:2,6,4@0.2503'
    node = ros.start(SmaExcitationNode, programme=programme)
    volts = capture(node.pub, data)
    mono = run_pair(node, 'joint_states', 'temperature_estimate',
                    lambda topic, t, k: (joint(t, 0.3) if topic == 'joint_states'
                                         else temperature(t, 40.0)),
                    clocks, watchdog=node._watchdog)
    guard = SmaExcitationConfig(programme=programme).excitation()
    # programme time is the sensor's stamps (its drift included), bridged over a step
    rate = 1.0 + clocks[0].drift
    want = [guard.command(k * PERIOD * rate, 0.3, 40.0) for k in range(N)]
    assert volts == want and set(want) == {2.0, 6.0, 4.0, 0.0}     # 0 V: ended
    assert node.rejected == 0 and node.stale == 0
    assert status(node) == (OK, 'running')
    assert node.diag.values['clock_steps'] == (clocks[0].step != 0.0)
    mono.t += 0.06                      # joint_states stop: 0 V by the node's own clock
    node._watchdog()
    assert node.safe and volts[-1] == 0.0 and status(node)[0] == ERROR

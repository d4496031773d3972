# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Voltage programmes, their safety stops and the core open-loop run."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sma_levitation_ros.control.setpoints import SpecError
from sma_levitation_ros.params import ParamError
from sma_levitation_ros.sma.config import load_sma_config
from sma_levitation_ros.sma.excitation import (DEFAULT_PROGRAMME, Excitation, lfsr_bits,
                                               parse_programme)
from sma_levitation_ros.sma.open_loop import simulate_open_loop
from sma_levitation_ros.sma.params import SmaExcitationConfig


@pytest.mark.parametrize('spec, duration', [
    ('steps:0,6,7.5@2', 6.0),
    ('ramp:0,8,2@2', 7.0),                          # 8 V up and 6 V down at 2 V/s
    ('pulses:4,10.5,0.5@4,4', 116.0),
    ('prbs:6,1@0.5,10,7', 10.0),
    ('steps:0@1+ramp:0,4@2+prbs:3,1@0.25,1,1', 4.0),
])
def test_normalised_spec_reparses_equal_with_its_duration(spec, duration):
    prog = parse_programme(spec)
    assert prog.spec == spec
    assert parse_programme(prog.spec) == prog
    assert prog.duration == pytest.approx(duration)
    assert prog.sample(-1e-9) == 0.0 and prog.sample(prog.duration) == 0.0


def test_steps_hold_each_value_for_one_period():
    prog = parse_programme('steps:1,2,3@0.5')
    assert [prog.sample(t) for t in (0.0, 0.499, 0.5, 1.0, 1.499)] == [1, 1, 2, 3, 3]


def test_ramp_is_linear_between_corners_at_the_slope():
    prog = parse_programme('ramp:2,8,5@3')
    t = np.linspace(0.0, prog.duration - 1e-9, 200)
    v = np.array([prog.sample(x) for x in t])
    assert np.max(np.abs(np.diff(v) / np.diff(t))) == pytest.approx(3.0, rel=1e-6)
    assert prog.sample(2.0) == pytest.approx(8.0)
    assert prog.sample(2.5) == pytest.approx(6.5)
    assert prog.duration == pytest.approx(6 / 3 + 3 / 3)


def test_pulses_rise_by_the_step_with_pauses_between():
    prog = parse_programme('pulses:4,5,0.5@1,2')
    assert prog.duration == pytest.approx(2 + 3 * 3)
    on = [prog.sample(2.5 + 3 * k) for k in range(3)]
    off = [prog.sample(t) for t in (0.0, 1.99, 3.5, 10.9)]
    assert on == [4.0, 4.5, 5.0] and off == [0.0] * 4
    assert DEFAULT_PROGRAMME == 'pulses:4,10.5,0.5@4,4'
    assert parse_programme(DEFAULT_PROGRAMME).duration == pytest.approx(4 + 14 * 8)


def test_prbs_is_a_maximum_length_sequence():
    """15-bit register: period 2^15 - 1, 2^14 ones per period, every state once."""
    bits = lfsr_bits(1, 2 * 32767)
    assert bits[:32767] == bits[32767:]
    assert sum(bits[:32767]) == 16384
    assert lfsr_bits(1, 32767) != lfsr_bits(2, 32767)
    prog = parse_programme('prbs:6,1.5@0.2,30,9')
    levels = {prog.sample(t) for t in np.arange(0.0, 30.0, 0.01)}
    assert levels == {4.5, 7.5}
    # each bit holds for BIT_S
    assert prog.sample(0.2 * 7 + 0.01) == prog.sample(0.2 * 7 + 0.19)


@pytest.mark.parametrize('spec, message', [
    ('stp:1@1', "unknown kind 'stp'"),
    ('steps:1,2', 'expected steps:V1,V2,...@PERIOD_S'),
    ('steps:1,x@1', "V2='x' is not a number"),
    ('steps:1,2@0', 'PERIOD_S must be > 0'),
    ('steps:1,nan@1', "V2='nan' is not finite"),
    ('ramp:1@1', 'at least two values'),
    ('pulses:1,2@1,1', 'expected pulses:V_FIRST,V_LAST,V_STEP@ON_S,OFF_S'),
    ('pulses:1,2,0@1,1', 'V_STEP must be > 0'),
    ('prbs:6,1@0.5,10,0', 'SEED=0 is outside [1, 32767]'),
    ('prbs:6,1@0.5,10,1.5', "SEED='1.5' is not an integer"),
    ('prbs:6,-1@0.5,10', 'AMP_V must be >= 0'),
    ('steps:0,25@1', '25 V is outside [0, 20] V'),
    ('steps:0@1+stp:1', "unknown kind 'stp'"),
    ('prbs:6,1@1e-9,10', 'bits are more than'),
])
def test_bad_programmes_are_one_line_errors_naming_the_problem(spec, message):
    with pytest.raises(SpecError) as exc:
        parse_programme(spec, max_voltage=20.0)
    text = str(exc.value)
    assert message in text and '\n' not in text
    assert text.startswith(f'bad programme {spec!r}: ')


def _guard(**kw):
    opts = {'min_angle': math.radians(-5), 'max_angle': math.radians(60),
            'resume_angle': math.radians(5), 'max_temperature': 105.0,
            'temperature_hysteresis': 5.0, 'latch': False, 'max_voltage': 20.0}
    opts.update(kw)
    return Excitation(parse_programme('steps:8@100'), **opts)


def test_a_stop_holds_0v_until_the_arm_is_back_low_and_cool():
    g = _guard()
    assert g.command(0.0, 0.1) == 8.0
    assert g.command(1.0, math.radians(61)) == 0.0 and g.stopped
    assert g.command(2.0, math.radians(30)) == 0.0          # back in range, still high
    assert g.command(3.0, math.radians(4), temperature=103.0) == 0.0   # not cooled by 5 C
    assert g.command(4.0, math.radians(4), temperature=99.0) == 8.0
    assert [t for t, _ in g.stops] == [1.0]
    assert g.command(5.0, 0.0, temperature=106.0) == 0.0
    assert 'temperature 106.0 degC above 105 degC' in g.stops[-1][1]
    assert g.command(6.0, float('nan')) == 0.0               # no angle: stopped still


def test_a_latched_stop_lasts_and_the_output_is_clamped():
    g = _guard(latch=True)
    g.command(0.0, math.radians(-6))
    assert 'angle -6.0 deg outside [-5, 60] deg' in g.stop_reason
    assert all(g.command(t, 0.0, 20.0) == 0.0 for t in (1.0, 50.0))
    low = _guard(max_voltage=5.0)
    assert low.command(0.0, 0.0) == 5.0
    assert low.finished(100.0) and not low.finished(99.9)


def test_excitation_parameters_are_validated_with_a_reason():
    with pytest.raises(ParamError, match="bad programme 'steps:1,30@1': 30 V is outside"):
        SmaExcitationConfig(programme='steps:1,30@1')
    with pytest.raises(ParamError, match='min_angle <= resume_angle <= max_angle'):
        SmaExcitationConfig(resume_angle=1.5)
    cfg = SmaExcitationConfig(programme='steps:3@1', max_angle=1.0, latch=True)
    g = cfg.excitation()
    assert (g.max_angle, g.latch, g.programme.spec) == (1.0, True, 'steps:3@1')


def test_open_loop_run_matches_the_plant_s_heat_balance_and_stops():
    """A held voltage settles the wire where V^2/R balances convection; a runaway stops."""
    cfg = load_sma_config()
    run = simulate_open_loop(cfg, SmaExcitationConfig(programme='steps:5@12'), 12.0)
    temp = run.table['T']
    from sma_levitation_ros.sma.model import SmaModel
    steady = SmaModel(cfg.sim.model).steady_temperature(5.0)
    assert temp[-1] == pytest.approx(steady, abs=0.1)        # 7 time constants
    assert run.applied[0] == 0.0 and np.all(run.applied[1:] == 5.0)
    assert np.all(np.isnan(run.table['theta_ref'])) and not run.stops
    # the EKF, fed the applied voltage, follows the wire's temperature
    assert abs(run.table['T_hat'][-1] - temp[-1]) < 1.0
    hot = simulate_open_loop(cfg, SmaExcitationConfig(programme='steps:9@10'), 10.0)
    stop_t, reason = hot.stops[0]
    k = int(round(stop_t * cfg.sim.sample_rate))
    assert 'angle' in reason and hot.table['theta_measured'][k] > math.radians(60)
    back = k + int(np.argmax(hot.table['V'][k:] > 0.0))      # the programme resumes
    assert back > k and np.all(hot.table['V'][k:back] == 0.0)
    assert hot.table['theta_measured'][back] <= math.radians(5.0)
    assert hot.table['T_hat'][back] < 100.0
    before = slice(k, back - 1)
    assert np.all((hot.table['theta_measured'][before] > math.radians(5.0))
                  | (hot.table['T_hat'][before] >= 100.0))
    assert hot.table['t'][-1] == pytest.approx(10.0)

# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Tests of the reference SPEC parser and the reference trajectories."""

from __future__ import annotations

import math

import pytest

from sma_levitation_ros.control.setpoints import (
    KINDS, parse_reference, RampReference, SineReference, SpecError, StepReference,
    StepsReference,
)

R = math.pi / 180.0


def approx_tuple(values, abs_tol=1e-12):
    return pytest.approx(tuple(values), abs=abs_tol)


def test_step():
    ref = parse_reference('step:30')
    assert isinstance(ref, StepReference)
    for t in (-1.0, 0.0, 0.5, 100.0):
        assert ref.sample(t) == approx_tuple((30 * R, 0.0, 0.0))
    assert ref.targets() == [pytest.approx(30 * R)]
    assert ref.segments(5.0) == [(0.0, 5.0, pytest.approx(30 * R))]
    assert ref.segments(0.0) == []
    assert ref.spec == 'step:30'


def test_steps_switching_times_and_segments():
    ref = parse_reference('steps:10,40@2')
    assert isinstance(ref, StepsReference)
    expected = {-0.5: 10, 0.0: 10, 1.999: 10, 2.0: 40, 3.999: 40, 4.0: 10, 6.0: 40, 9.5: 10}
    for t, deg in expected.items():
        assert ref.sample(t) == approx_tuple((deg * R, 0.0, 0.0)), t
    assert ref.targets() == pytest.approx([10 * R, 40 * R])
    segs = ref.segments(5.0)
    assert [s[:2] for s in segs] == [(0.0, 2.0), (2.0, 4.0), (4.0, 5.0)]
    assert [s[2] for s in segs] == pytest.approx([10 * R, 40 * R, 10 * R])
    assert ref.switch_times(5.0) == [2.0, 4.0]
    assert len(ref.segments(6.0)) == 3  # no zero-length trailing segment
    assert parse_reference('steps:20,20@1').targets() == pytest.approx([20 * R])


def test_ramp_up_and_down():
    up = parse_reference('ramp:0,40@10')
    assert isinstance(up, RampReference)
    assert up.ramp_end == pytest.approx(4.0)
    assert up.sample(-1.0) == approx_tuple((0.0, 0.0, 0.0))
    assert up.sample(0.0) == approx_tuple((0.0, 10 * R, 0.0))
    assert up.sample(2.0) == approx_tuple((20 * R, 10 * R, 0.0))
    assert up.sample(4.0) == approx_tuple((40 * R, 0.0, 0.0))
    assert up.sample(9.0) == approx_tuple((40 * R, 0.0, 0.0))
    assert up.segments(10.0) == [(4.0, 10.0, pytest.approx(40 * R))]
    assert up.segments(3.0) == []
    assert up.targets() == pytest.approx([40 * R])

    down = parse_reference('ramp:60,30@15')
    assert down.ramp_end == pytest.approx(2.0)
    assert down.sample(1.0) == approx_tuple((45 * R, -15 * R, 0.0))
    assert down.sample(2.5) == approx_tuple((30 * R, 0.0, 0.0))

    flat = parse_reference('ramp:20,20@5')
    assert flat.ramp_end == 0.0 and flat.sample(0.0) == approx_tuple((20 * R, 0.0, 0.0))


def test_sine():
    ref = parse_reference('sine:30,10,2')
    assert isinstance(ref, SineReference)
    t = 0.3
    assert ref.sample(t) == approx_tuple((
        (30 + 10 * math.sin(2 * t)) * R, 20 * math.cos(2 * t) * R,
        -40 * math.sin(2 * t) * R))
    assert ref.sample(-1.0) == approx_tuple((30 * R, 0.0, 0.0))
    assert ref.targets() == [] and ref.segments(10.0) == []
    assert parse_reference('sine:30,0,1').sample(5.0) == approx_tuple((30 * R, 0.0, 0.0))


@pytest.mark.parametrize('spec, times', [
    ('step:30', [0.3, 1.7]),
    ('steps:10,40@2', [0.5, 1.3, 2.5, 5.1]),
    ('ramp:0,40@10', [0.5, 2.0, 3.7, 4.3, 8.0]),
    ('ramp:60,-30@25', [0.1, 1.0, 3.5, 4.0]),
    ('sine:30,10,2', [0.1, 0.9, 2.2, 7.3]),
    ('sine:-5,45,31.4', [0.01, 0.2, 1.234]),
])
def test_derivatives_match_finite_differences(spec, times):
    ref = parse_reference(spec)
    h = 1e-5
    for t in times:
        th, thd, thdd = ref.sample(t)
        fd1 = (ref.sample(t + h)[0] - ref.sample(t - h)[0]) / (2 * h)
        fd2 = (ref.sample(t + h)[1] - ref.sample(t - h)[1]) / (2 * h)
        scale = 1.0 + abs(thd)
        assert thd == pytest.approx(fd1, abs=1e-6 * scale), (spec, t)
        assert thdd == pytest.approx(fd2, abs=1e-4 * (1.0 + abs(thdd))), (spec, t)


def test_whitespace_and_normalised_spec():
    ref = parse_reference('  steps: 10 , 40.0 @ 2e0 ')
    assert ref.spec == 'steps:10,40@2'
    assert ref == parse_reference('steps:10,40@2')
    for spec in ('step:-12.5', 'ramp:0,40@10', 'sine:30,10,0.1234567891', 'steps:+1,.5@3.'):
        ref = parse_reference(spec)
        again = parse_reference(ref.spec)
        assert again == ref and again.sample(0.7) == ref.sample(0.7)


def test_range_checks():
    with pytest.raises(SpecError) as exc:
        parse_reference('step:95', min_deg=0, max_deg=90)
    assert str(exc.value) == "bad reference 'step:95': 95° is outside [0, 90]°"
    with pytest.raises(SpecError, match=r'MEAN\+AMP = 100° is outside \[0, 90\]°'):
        parse_reference('sine:60,40,1', min_deg=0, max_deg=90)
    with pytest.raises(SpecError, match='MEAN-AMP = -10°'):
        parse_reference('sine:20,30,1', min_deg=0, max_deg=90)
    with pytest.raises(SpecError, match=r'-5° is outside \[0, inf\]°'):
        parse_reference('ramp:-5,40@10', min_deg=0)
    with pytest.raises(SpecError, match='120°'):
        parse_reference('steps:10,120@1', max_deg=90)
    # Limits are inclusive.
    parse_reference('sine:45,45,1', min_deg=0, max_deg=90)
    parse_reference('steps:0,90@1', min_deg=0, max_deg=90)
    with pytest.raises(ValueError, match='min_deg'):
        parse_reference('step:10', min_deg=50, max_deg=40)


@pytest.mark.parametrize('spec', [
    '', 'step', 'step:', 'step:abc', 'step:30,40', 'step:30@1', 'step:30:40', 'step:1_0',
    'step:nan', 'step:inf', 'step:-inf', 'step:1e400', 'Step:30', 'foo:1', ':30',
    'steps:10,40', 'steps:10@2', 'steps:10,40@2@3', 'steps:10,40@2,3', 'steps:10,40,50@2',
    'steps:10,,@2', 'steps:10,40@0', 'steps:10,40@-1', 'steps:10,40@nan',
    'ramp:0,40', 'ramp:0,40@', 'ramp:0@10', 'ramp:0,40@-10', 'ramp:0,40@0', 'ramp:x,40@1',
    'sine:30,10', 'sine:30,10,1,2', 'sine:30,10@1', 'sine:30,10,-1', 'sine:30,10,0',
    'sine:30,-1,1', 'sine:30,10,inf', 'sine:30,10,1e999',
])
def test_malformed_specs(spec):
    with pytest.raises(SpecError) as exc:
        parse_reference(spec)
    msg = str(exc.value)
    assert '\n' not in msg
    assert msg.startswith(f'bad reference {spec!r}: ')
    assert isinstance(exc.value, ValueError)


@pytest.mark.parametrize('spec, message', [
    ('ramp:0,40', "bad reference 'ramp:0,40': expected ramp:DEG0,DEG1@SLOPE_DEG_PER_S"),
    ('sine:30,10,-1', "bad reference 'sine:30,10,-1': OMEGA must be > 0"),
    ('sine:30,-1,1', "bad reference 'sine:30,-1,1': AMP must be >= 0"),
    ('steps:1,2@0', "bad reference 'steps:1,2@0': PERIOD_S must be > 0"),
    ('step:nan', "bad reference 'step:nan': DEG='nan' is not finite"),
    ('step:abc', "bad reference 'step:abc': DEG='abc' is not a number"),
    ('steps:1,2', "bad reference 'steps:1,2': expected steps:DEG1,DEG2@PERIOD_S"),
])
def test_error_messages(spec, message):
    with pytest.raises(SpecError) as exc:
        parse_reference(spec)
    assert str(exc.value) == message


def test_unknown_kind_lists_known_kinds():
    with pytest.raises(SpecError) as exc:
        parse_reference('square:1,2')
    for kind in KINDS:
        assert kind in str(exc.value)
    assert "'square'" in str(exc.value)


def test_non_string_and_bad_duration():
    with pytest.raises(SpecError):
        parse_reference(30)  # type: ignore[arg-type]
    with pytest.raises(ValueError):
        parse_reference('step:1').segments(-1.0)
    with pytest.raises(ValueError):
        parse_reference('steps:1,2@1').segments(math.inf)

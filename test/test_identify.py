# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Identification: the rig bag, the replay, recovery of known parameters, bad bags, the YAML.

The recording is a core-engine open-loop run on a plant that is not the shipped model
(the simulator's copy changed, as a rig differs); identify sees only the bag. Short
programme and three parameters, so the fit takes seconds.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
import random

import numpy as np
import pytest
from sma_levitation_ros.cli import main
from sma_levitation_ros.control.setpoints import parse_reference
from sma_levitation_ros.params import flatten, ParamError
from sma_levitation_ros.sma.bag import BagError, read_arm_bag, write_arm_bag
from sma_levitation_ros.sma.closed_loop import simulate
from sma_levitation_ros.sma.config import load_sma_config
from sma_levitation_ros.sma.identify import (HELD_SPREAD, identify, IdentifyError,
                                             resolve_fit_names, resolve_spreads, SHIFT,
                                             write_fit)
from sma_levitation_ros.sma.open_loop import simulate_open_loop
from sma_levitation_ros.sma.params import SmaExcitationConfig
from sma_levitation_ros.sma.plant import SmaArmPlant
from sma_levitation_ros.sma.replay import replay_angle
from sma_levitation_ros.sma.report import score_run
import yaml

PROGRAMME = 'pulses:7,9,1@3,4'          # 25 s: two pulses below the band, one through it
SHIFT_TRUE = 2.0
TRUTH = {'wire.h0': 132.0, 'arm.gravity_torque': 0.0604}
FIT = ('h0', SHIFT, 'gravity_torque')
H2_PRIOR = load_sma_config().sim.model.wire.h2


def _truth_overrides(**more):
    base = flatten(load_sma_config().sim.model)
    out = [f'sma_arm_sim.{k}={v!r}' for k, v in {**TRUTH, **more}.items()]
    out += [f'sma_arm_sim.{k}={base[k] + SHIFT_TRUE!r}' for k in
            ('wire.austenite_start', 'wire.austenite_finish', 'wire.martensite_start',
             'wire.martensite_finish')]
    return out


def _record(path, cfg, programme=PROGRAMME, duration=None, **bag):
    exc = SmaExcitationConfig(programme=programme)
    run = simulate_open_loop(cfg, exc, duration or exc.programme_object().duration)
    d = run.table
    write_arm_bag(path, d['t'], d['theta_measured'], run.applied, d['V'], **bag)
    return run


@pytest.fixture(scope='module')
def rig(tmp_path_factory):
    """Record a plant that differs from the shipped model, and fit it."""
    folder = tmp_path_factory.mktemp('rig')
    cfg = load_sma_config(None, _truth_overrides())
    run = _record(folder / 'bag', cfg)
    rec = read_arm_bag(folder / 'bag', max_voltage=20.0)
    prior = load_sma_config()
    result = identify([rec], prior.ekf.model, resolve_fit_names(FIT))
    return {'folder': folder, 'cfg': cfg, 'run': run, 'rec': rec, 'prior': prior,
            'result': result}


def test_replay_is_the_plant_sample_by_sample():
    """The compiled replay steps the plant's integrator from the plant's start: equal."""
    cfg = load_sma_config()
    plant = SmaArmPlant(cfg.sim.model, cfg.sim.sensor)
    rng = random.Random(3)
    volts = np.zeros(6000)
    for k in range(1, len(volts)):
        volts[k] = volts[k - 1] if rng.random() < 0.998 else rng.uniform(0.0, 9.5)
    theta = np.zeros(len(volts))
    for k in range(1, len(volts)):
        plant.step(volts[k], 1e-3)
        theta[k] = plant.x[0]
    assert np.ptp(theta) > math.radians(5)              # it went through the band
    got = replay_angle(cfg.sim.model, volts, np.full(len(volts), 1e-3),
                       cfg.sim.sensor.substeps)
    assert np.array_equal(got, theta)


@pytest.mark.parametrize('storage, version', [('mcap', 9), ('mcap', 8), ('sqlite3', 9),
                                              ('sqlite3', 8)])
def test_bag_round_trip_every_storage_and_metadata_version(tmp_path, storage, version):
    t = np.arange(500) * 1e-3
    angle = np.sin(t)
    applied = np.concatenate(([0.0], np.linspace(0.0, 8.0, 499)))
    write_arm_bag(tmp_path / 'b', t, angle, applied, np.roll(applied, -1), storage=storage,
                  version=version)
    meta = yaml.safe_load((tmp_path / 'b' / 'metadata.yaml').read_text())
    info = meta['rosbag2_bagfile_information']
    assert (info['version'], info['storage_identifier']) == (version, storage)
    rec = read_arm_bag(tmp_path / 'b')
    assert rec.voltage_source == 'effort' and rec.topic == '/sma_arm/joint_states'
    assert np.allclose(rec.t, t, atol=1e-12) and np.array_equal(rec.angle, angle)
    assert np.array_equal(rec.voltage, applied)
    assert rec.sample_interval == pytest.approx(1e-3)


def test_messages_of_different_layouts_are_read_one_by_one(tmp_path):
    """Every tenth sample names a second joint and one is resent: same values as written."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import get_typestore, Stores
    ts = get_typestore(Stores.ROS2_JAZZY)
    joint = ts.types['sensor_msgs/msg/JointState']
    header, stamp = ts.types['std_msgs/msg/Header'], ts.types['builtin_interfaces/msg/Time']
    angle = np.linspace(0.0, 0.5, 300)
    with Writer(tmp_path / 'b', version=9, storage_plugin=StoragePlugin.MCAP) as w:
        c = w.add_connection('/arm2/joint_states', 'sensor_msgs/msg/JointState', typestore=ts)
        for k in list(range(300)) + [150]:
            two = k % 10 == 0
            msg = joint(header=header(stamp=stamp(sec=0, nanosec=k * 1_000_000), frame_id=''),
                        name=['elbow', 'arm'] if two else ['arm'],
                        position=np.array([9.0, angle[k]] if two else [angle[k]]),
                        velocity=np.zeros(0),
                        effort=np.array([0.0, 2.0 * k] if two else [2.0 * k]))
            w.write(c, k, ts.serialize_cdr(msg, 'sensor_msgs/msg/JointState'))
    rec = read_arm_bag(tmp_path / 'b')
    assert np.array_equal(rec.angle, angle)
    assert np.array_equal(rec.voltage, 2.0 * np.arange(300))
    assert rec.notes == ['1 repeated samples (same stamp) read once']


def test_without_effort_the_commands_in_force_are_the_voltage(tmp_path):
    """A command acts over the interval after the sample it answers; NaN refused, clamped."""
    t = np.arange(6) * 1e-3
    commands = np.array([1.0, 2.0, float('inf'), 30.0, -1.0, 5.0])
    write_arm_bag(tmp_path / 'b', t, np.zeros(6), np.zeros(6), commands, effort=False)
    rec = read_arm_bag(tmp_path / 'b', max_voltage=20.0)
    assert rec.voltage_source == 'wire_voltage'
    assert rec.voltage.tolist() == [0.0, 1.0, 2.0, 2.0, 20.0, 0.0]
    assert any('non-finite wire_voltage' in n for n in rec.notes)


def _bag_with(tmp_path, name, t, angle, applied, **kw):
    write_arm_bag(tmp_path / name, t, angle, applied, applied, **kw)
    return tmp_path / name


@pytest.mark.parametrize('case, message', [
    ('nan', 'position is missing or not finite in 1 samples (first at t = 0.200 s)'),
    ('gap', 'the longest is 0.500 s at t = 0.299 s (median sample interval 1 ms)'),
    ('no_voltage', 'no applied voltage'),
    ('joint', "has no sample of joint 'arm'"),
    ('empty', 'not a readable rosbag2'),
])
def test_bad_bags_are_refused_with_a_line_naming_the_problem(tmp_path, case, message):
    t = np.arange(1000) * 1e-3
    angle, volts = np.zeros(1000), np.ones(1000)
    if case == 'nan':
        angle[200] = np.nan
        path = _bag_with(tmp_path, 'b', t, angle, volts)
    elif case == 'gap':
        t[300:] += 0.499
        path = _bag_with(tmp_path, 'b', t, angle, volts)
    elif case == 'no_voltage':
        write_arm_bag(tmp_path / 'b', t, angle, volts, np.full(1000, np.nan), effort=False)
        path = tmp_path / 'b'
    elif case == 'joint':
        path = _bag_with(tmp_path, 'b', t, angle, volts, joint_name='elbow')
    else:
        path = tmp_path / 'b'
        path.mkdir()
    with pytest.raises(BagError) as exc:
        read_arm_bag(path)
    assert message in str(exc.value) and '\n' not in str(exc.value)


def test_a_bag_without_joint_states_is_refused(tmp_path):
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import get_typestore, Stores
    ts = get_typestore(Stores.ROS2_JAZZY)
    with Writer(tmp_path / 'b', version=9, storage_plugin=StoragePlugin.MCAP) as w:
        c = w.add_connection('/sma_arm/true_temperature', 'std_msgs/msg/Float64',
                             typestore=ts)
        w.write(c, 0, ts.serialize_cdr(ts.types['std_msgs/msg/Float64'](data=1.0),
                                       'std_msgs/msg/Float64'))
    with pytest.raises(BagError, match='no joint_states topic .*topics: '
                                       '/sma_arm/true_temperature'):
        read_arm_bag(tmp_path / 'b')


def test_too_short_or_too_little_excitation_is_refused(tmp_path):
    prior = load_sma_config().ekf.model
    rng = np.random.default_rng(1)
    for name, seconds, lift in (('short', 10.0, 0.5), ('cold', 21.0, math.radians(1.5))):
        t = np.arange(int(seconds * 100)) * 1e-2               # 100 Hz: a short bag
        volts = np.where((t % 6.0) < 3.0, 4.0, 0.0)
        angle = lift * (volts / 4.0) + rng.normal(0.0, 1.7e-3, len(t))
        write_arm_bag(tmp_path / name, t, angle, volts, volts)
    with pytest.raises(IdentifyError, match=r'too short: 10\.0 s recorded, at least 20 s'):
        identify([read_arm_bag(tmp_path / 'short')], prior)
    with pytest.raises(IdentifyError, match=r'too little excitation: the arm moved by '
                                            r'2\.\d\d deg at most \(at least 5 deg'):
        identify([read_arm_bag(tmp_path / 'cold')], prior)


def test_fit_names_are_resolved_and_bad_ones_refused():
    assert resolve_fit_names(['h0', 'arm.gravity_torque', SHIFT]) == [
        'wire.h0', 'arm.gravity_torque', SHIFT]
    for bad, message in (('h00', "'h00': not a model parameter"),
                         ('austenite_start', 'together as transformation_shift'),
                         ('minor_loops', 'not a model parameter')):
        with pytest.raises(ParamError, match=message):
            resolve_fit_names([bad])
    with pytest.raises(ParamError, match='named twice'):
        resolve_fit_names(['h0', 'wire.h0'])


def test_spreads_are_resolved_and_bad_ones_refused():
    got = resolve_spreads(['h2=x2', 'ambient_temperature=1.5', 'wire.length=1%'])
    assert got == {'wire.h2': pytest.approx(math.log(2.0)),
                   'wire.ambient_temperature': 1.5,
                   'wire.length': pytest.approx(math.log(1.01))}
    for bad, message in (('h2', 'give NAME=VALUE'), ('h2=2', 'a factor above 1'),
                         ('h2=x0.5', 'a factor above 1'),
                         ('ambient_temperature=-1', 'a positive degC value'),
                         ('ambient_temperature=warm', 'a positive degC value'),
                         ('h00=x2', 'not a model parameter')):
        with pytest.raises(ParamError, match=message):
            resolve_spreads([bad])
    with pytest.raises(ParamError, match='named twice'):
        resolve_spreads(['h2=x2', 'wire.h2=x3'])


def test_a_wrong_ambient_within_its_spread_is_inside_the_interval(tmp_path):
    """
    A held ambient 0.8 degC off moves the shift as much: inside its interval only.

    Only the temperatures relative to the ambient act, so the fitted shift is off by
    0.8 degC: outside what the data alone give, inside the interval that carries the
    ambient's 1 degC spread.
    """
    cfg = load_sma_config(None, _truth_overrides(**{'wire.ambient_temperature': 20.8}))
    _record(tmp_path / 'bag', cfg)
    rec = read_arm_bag(tmp_path / 'bag', max_voltage=20.0)
    r = identify([rec], load_sma_config().ekf.model, resolve_fit_names(FIT))
    k = r.names.index(SHIFT)
    error = r.values[k] - (SHIFT_TRUE - 0.8)
    assert abs(error) < 0.2                     # the shift relative to the ambient is right
    assert abs(r.values[k] - SHIFT_TRUE) > r.ci95_data[k]
    assert abs(r.values[k] - SHIFT_TRUE) < r.ci95[k]
    ambient = r.held['wire.ambient_temperature']
    assert ambient.spread95 == HELD_SPREAD['wire.ambient_temperature']
    assert ambient.effect95[SHIFT] == pytest.approx(1.0, abs=0.1)


def test_known_parameters_are_recovered_from_the_bag_alone(rig):
    r = rig['result']
    got = dict(zip(r.names, r.values))
    ci = dict(zip(r.names, r.ci95))
    assert got['wire.h0'] == pytest.approx(TRUTH['wire.h0'], rel=5e-3)
    assert got['arm.gravity_torque'] == pytest.approx(TRUTH['arm.gravity_torque'], rel=5e-3)
    assert got[SHIFT] == pytest.approx(SHIFT_TRUE, abs=0.2)
    # the model explains the recording down to the sensor noise (0.1 deg)
    noise = math.degrees(load_sma_config().sim.sensor.angle_noise_std)
    assert r.noise_deg == pytest.approx(noise, rel=0.03)
    assert r.rms_deg < 1.05 * noise
    assert not r.warnings
    assert 0.0 < ci['wire.h0'] < 0.05 * got['wire.h0'] and 0.0 < ci[SHIFT] < 2.0
    # the ambient's 1 degC spread is in the shift's interval, not in the data's part
    data = dict(zip(r.names, r.ci95_data))
    assert data[SHIFT] < 0.5 < ci[SHIFT] - data[SHIFT]
    assert all(ci[n] >= data[n] for n in r.names)
    # what it could not fit is held at the prior, and said
    assert r.held['wire.ambient_temperature'].value == 20.0
    assert r.held['wire.ambient_temperature'].moves[SHIFT] == pytest.approx(5.0, abs=0.5)
    assert any('ambient_temperature held at 20 degC' in n for n in r.notes)
    assert r.lumped['heating_band_start_at_rest_degC']['value'] == pytest.approx(
        68.0 + SHIFT_TRUE + rig['run'].table['sigma'][0] / 10.3e6, abs=0.2)


def test_the_fitted_yaml_loads_back_with_every_model_copy_set(rig, tmp_path):
    out = tmp_path / 'fit' / 'arm.yaml'
    write_fit(rig['result'], rig['prior'], [rig['rec']], out)
    cfg = load_sma_config(out)
    model = rig['result'].model
    assert cfg.sim.model == model and cfg.ekf.model == model
    sliding = cfg.sliding_mode
    assert (sliding.arm, sliding.transmission) == (model.arm, model.transmission)
    prior = rig['prior']
    assert (cfg.stress_pid, cfg.setpoint, cfg.ekf.ekf) == (prior.stress_pid, prior.setpoint,
                                                           prior.ekf.ekf)
    # rclpy reads it as ros2 run --params-file does, with the declared types
    from rclpy.parameter import parameter_dict_from_yaml_file
    from rcl_interfaces.msg import ParameterType
    values = parameter_dict_from_yaml_file(str(out), target_nodes=['/**/sma_ekf'])
    h0 = values['wire.h0'].value
    assert h0.type == ParameterType.PARAMETER_DOUBLE
    assert h0.double_value == model.wire.h0
    report = json.loads((out.parent / 'fit.json').read_text())
    assert report['status'] == 'ok' and report['bags'][0]['voltage_source'] == 'effort'
    assert set(report['fit']) == set(rig['result'].names)
    assert (out.parent / 'fit.png').read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'


def test_h2_is_fitted_with_an_interval_no_narrower_than_its_prior(tmp_path):
    """h2 helps the other estimates; its own interval does not claim what the data lack."""
    cfg = load_sma_config(None, _truth_overrides(**{'wire.h2': 1.6 * H2_PRIOR}))
    _record(tmp_path / 'bag', cfg)
    rec = read_arm_bag(tmp_path / 'bag', max_voltage=20.0)
    result = identify([rec], load_sma_config().ekf.model, resolve_fit_names(FIT + ('h2',)))
    fit = dict(zip(result.names, zip(result.values, result.ci95, result.ci95_data)))
    h2, ci, ci_data = fit['wire.h2']
    assert ci >= abs(h2) > ci_data                  # the prior's x/ 2, not the data's
    assert abs(h2 - 1.6 * H2_PRIOR) <= ci           # the truth inside it
    assert any(n.startswith('wire.h2 is fitted as a correction') for n in result.notes)
    assert abs(fit['wire.h0'][0] / TRUTH['wire.h0'] - 1.0) <= 0.05


def test_the_identified_model_restores_the_closed_loop_on_that_plant(rig, tmp_path):
    """The fitted model meets the targets on this plant, as the plant's own parameters do."""
    out = tmp_path / 'arm.yaml'
    write_fit(rig['result'], rig['prior'], [rig['rec']], out)
    plant = rig['cfg'].sim
    # every model copy set to the plant's parameters (NAME=V: every node that has it)
    truth = load_sma_config(None, [o.split('.', 1)[1] for o in _truth_overrides()])
    assert truth.ekf.model == plant.model
    reference = parse_reference('step:40')
    scores = []
    for cfg in (load_sma_config(out), truth):
        cfg = type(cfg)(plant, cfg.ekf, cfg.sliding_mode, cfg.stress_pid, cfg.position_pid,
                        cfg.setpoint)
        scores.append(score_run(simulate(cfg, reference, 'smc', 6.0), reference, plant.wire))
    fitted, true = scores
    print(f"fitted {fitted['settling_time_s']:.3f} s {fitted['overshoot_percent']:.2f} %, "
          f"true model {true['settling_time_s']:.3f} s {true['overshoot_percent']:.2f} %")
    assert fitted['settling_time_s'] <= 2.0 and fitted['overshoot_percent'] <= 2.0
    assert abs(fitted['settling_time_s'] - true['settling_time_s']) <= 0.05
    assert abs(fitted['overshoot_percent'] - true['overshoot_percent']) <= 0.3


def test_open_loop_cli_writes_a_rig_bag(tmp_path):
    run_dir = tmp_path / 'run'
    status = main(['run', 'sma', '--controller', 'open-loop', '--reference',
                   'voltage:steps:0,6@1', '--out', str(run_dir)])
    assert status == 0
    report = json.loads((run_dir / 'report.json').read_text())
    assert report['programme'] == 'steps:0,6@1' and report['duration_s'] == 2.0
    assert report['safety_stops'] == [] and report['peak_voltage_V'] == 6.0
    rec = read_arm_bag(run_dir / 'bag')
    assert rec.duration == pytest.approx(2.0) and rec.voltage_source == 'effort'
    table = np.genfromtxt(run_dir / 'timeseries.csv', delimiter=',', names=True)
    assert np.allclose(rec.angle, table['theta_measured'], rtol=1e-8, atol=1e-12)
    assert np.array_equal(rec.voltage[1:], table['V'][:-1])      # applied after each command
    assert (run_dir / 'run.png').exists()


def test_identify_cli_holds_what_it_cannot_separate_and_exits_4(rig, tmp_path, capsys):
    out = tmp_path / 'fit' / 'arm.yaml'
    status = main(['identify', str(rig['folder'] / 'bag'), '--out', str(out), '--fit',
                   'transformation_shift,ambient_temperature'])
    err = capsys.readouterr().err
    assert status == 4
    assert 'warning: wire.ambient_temperature and transformation_shift cannot be separated' \
        in err and 'held at the prior 20 from --fixed' in err
    assert load_sma_config(out).ekf.wire.ambient_temperature == 20.0
    assert json.loads((out.parent / 'fit.json').read_text())['status'] == 'warnings'


@pytest.mark.parametrize('args, status, message', [
    (['run', 'sma', '--controller', 'smc', '--reference', 'voltage:steps:5@1'], 2,
     'needs --controller open-loop'),
    (['run', 'sma', '--controller', 'open-loop', '--reference', 'step:40'], 2,
     'needs --reference voltage[:PROGRAMME]'),
    (['run', 'sma', '--controller', 'open-loop', '--reference', 'voltage:steps:5@1',
      '--realtime'], 2, '--realtime needs --engine ros'),
    (['run', 'sma', '--controller', 'open-loop', '--reference', 'voltage',
      '--set', 'sma_excitation.resume_angle=1.2'], 2,
     'min_angle <= resume_angle <= max_angle'),
    (['run', 'sma', '--controller', 'open-loop', '--reference', 'voltage:steps:50@1'], 2,
     "bad programme 'steps:50@1': 50 V is outside [0, 20] V"),
    (['identify', 'BAG', '--out', 'OUT/f.yaml', '--fit', 'h00'], 2, 'not a model parameter'),
    (['identify', 'BAG', '--out', 'OUT/f.yaml', '--spread', 'h2=2'], 2, 'a factor above 1'),
    (['identify', 'BAG', '--out', 'OUT/f.yaml', '--spread', 'h0=x2'], 2, 'h0: it is fitted'),
    (['identify', 'MISSING', '--out', 'OUT/f.yaml'], 3, 'nothing: no such bag folder'),
    (['identify', 'SHORT', '--out', 'OUT/f.yaml'], 3, 'refused: too short'),
])
def test_cli_errors_are_one_line_with_their_status(tmp_path, capsys, args, status, message):
    short = tmp_path / 'short'
    t = np.arange(2000) * 1e-3
    write_arm_bag(short, t, np.zeros(2000), np.ones(2000), np.ones(2000))
    subs = {'BAG': str(short), 'MISSING': str(tmp_path / 'nothing'), 'SHORT': str(short),
            'OUT/f.yaml': str(tmp_path / 'out' / 'f.yaml')}
    args = [subs.get(a, a) for a in args]
    if args[0] == 'run':
        args += ['--out', str(tmp_path / 'out')]
    assert main(args) == status
    err = capsys.readouterr().err
    errors = [line for line in err.splitlines() if line.startswith('sma-levitation: ')]
    assert len(errors) == 1 and message in errors[0]
    if status == 2:
        assert err.count('\n') == 1
    assert not Path(tmp_path / 'out').exists()

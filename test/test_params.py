# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Parameter machinery and the shipped config/sma_arm.yaml."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import pytest

from sma_levitation_ros.params import (flatten, from_flat, group, load_params_file,
                                       load_sections, param, ParamError, Params, specs)
from sma_levitation_ros.sma.config import load_sma_config, SECTIONS, SmaConfig

CONFIG = Path(__file__).resolve().parents[1] / 'config' / 'sma_arm.yaml'


@dataclass(frozen=True)
class _Inner(Params):
    x: float = param(1.0, unit='m', description='x', lo=0.0, hi=2.0)
    n: int = param(2, unit='', description='n', lo=1)


@dataclass(frozen=True)
class _Outer(Params):
    inner: _Inner = group(_Inner, x=0.5)
    k: float = param(3.0, unit='', description='k', lo=0.0, lo_open=True)
    mode: str = param('a', unit='', description='mode', choices=('a', 'b'))


def test_group_defaults_and_flatten_roundtrip():
    obj = from_flat(_Outer, {'inner.n': '3', 'k': 2})
    assert obj.inner == _Inner(x=0.5, n=3)
    assert from_flat(_Outer, flatten(obj)) == obj
    assert [(s.name, s.default) for s in specs(_Outer)] == [
        ('inner.x', 0.5), ('inner.n', 2), ('k', 3.0), ('mode', 'a')]


@pytest.mark.parametrize('values, message', [
    ({'inner.y': 1.0}, "unknown parameter 'inner.y'"),
    ({'inner.x': 5.0}, 'inner.x=5 is outside [0, 2] m'),
    ({'k': 0.0}, 'k=0 is outside (0, inf]'),
    ({'inner.n': 1.5}, 'inner.n=1.5 is not of type int'),
    ({'inner.x': 'nan'}, 'inner.x=nan is not finite'),
    ({'inner.x': True}, 'is not of type float'),
    ({'mode': 'c'}, "mode='c' is not one of a, b"),
])
def test_bad_values_are_refused_with_the_name(values, message):
    with pytest.raises(ParamError) as err:
        from_flat(_Outer, values, where='file.yaml: node')
    assert message in str(err.value)
    assert str(err.value).startswith('file.yaml: node: ')


def _sections():
    """Return the shipped file's sections by node name (keys are written /**/NODE)."""
    tree = load_params_file(CONFIG)
    assert all(key.startswith('/**/') for key in tree)
    return {key.split('/')[-1]: value for key, value in tree.items()}


def test_shipped_yaml_holds_every_parameter_at_its_default():
    tree = _sections()
    assert set(tree) == set(SECTIONS)
    for section, cls in SECTIONS.items():
        names = {s.name for s in specs(cls)}
        assert set(tree[section]) == names, section
        assert from_flat(cls, tree[section]) == cls(), section
    assert load_sma_config(CONFIG) == SmaConfig()


def test_yaml_floats_are_written_as_floats():
    """
    Write floats so that rcl, which types a scalar by its text, reads a float.

    A float parameter written '5' would be an int.
    """
    tree = _sections()
    for section, cls in SECTIONS.items():
        for s in specs(cls):
            if s.type is float:
                assert isinstance(tree[section][s.name], float), (section, s.name)


def test_overrides_select_one_section_or_all():
    cfg = load_sma_config(CONFIG, ['sma_sliding_mode.arm.inertia=1.706e-3'])
    assert cfg.sliding_mode.arm.inertia == pytest.approx(1.706e-3)
    assert cfg.sim.arm.inertia == cfg.ekf.arm.inertia == SmaConfig().sim.arm.inertia
    cfg = load_sma_config(CONFIG, ['arm.damping=0.02', 'sensor.seed=7'])
    assert cfg.sim.arm.damping == cfg.ekf.arm.damping == cfg.sliding_mode.arm.damping == 0.02
    assert cfg.sim.sensor.seed == 7


@pytest.mark.parametrize('item, message', [
    ('arm.inertai=1', '--set arm.inertai: unknown parameter'),
    ('sma_ekf.ekf.q_nope=1', "unknown parameter 'ekf.q_nope' of sma_ekf"),
    ('noequals', 'expected KEY=VALUE'),
    ('sma_stress_pid.pid.out_max=50', 'must lie within the amplifier range [0, 20] V'),
    ('wire.austenite_finish=60', 'austenite_start must be below austenite_finish'),
])
def test_bad_overrides(item, message):
    with pytest.raises(ParamError) as err:
        load_sma_config(CONFIG, [item])
    assert message in str(err.value)


def test_unknown_section_and_key_in_a_file(tmp_path):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('sma_ekf:\n  ros__parameters:\n    ekf:\n      q_angel: 1.0\n')
    with pytest.raises(ParamError, match="unknown parameter 'ekf.q_angel'"):
        load_sections(bad, SECTIONS)
    bad.write_text('sma_ekff:\n  ros__parameters:\n    x: 1.0\n')
    with pytest.raises(ParamError, match="unknown node section 'sma_ekff'"):
        load_sections(bad, SECTIONS)
    bad.write_text('sma_ekf:\n  x: 1.0\n')
    with pytest.raises(ParamError, match='has no ros__parameters'):
        load_sections(bad, SECTIONS)


def test_a_ros2_run_file_with_node_level_keys_loads_with_notes(tmp_path):
    """use_sim_time and a lifecycle node's autostart: checked, left to ros2 run, noted."""
    from sma_levitation_ros.levitation.config import load_plate_config, PlateConfig
    f = tmp_path / 'run.yaml'
    f.write_text('/**/sma_stress_pid:\n  ros__parameters:\n    autostart: false\n'
                 '    pid:\n      kp: 2.0e-08\n'
                 '/**/sma_arm_sim:\n  ros__parameters:\n    use_sim_time: true\n'
                 '/**/sma_setpoint:\n  ros__parameters:\n    autostart: false\n')
    notes: list[str] = []
    cfg = load_sma_config(f, notes=notes)
    assert cfg.stress_pid.pid.kp == 2e-8                      # the rest of the file applies
    assert cfg.setpoint.autostart is False                   # the set-point's own parameter
    assert cfg.sim == SmaConfig().sim
    assert len(notes) == 2
    for said in ('sma_stress_pid: autostart: false applies to ros2 run only',
                 'sma_arm_sim: use_sim_time: true applies to ros2 run only'):
        assert sum(said in n for n in notes) == 1, (said, notes)
    assert load_sma_config(f) == cfg                          # notes are optional
    f.write_text('/**/plate_one_dof:\n  ros__parameters:\n    autostart: true\n')
    notes.clear()
    assert load_plate_config(f, notes=notes) == PlateConfig() and len(notes) == 1
    for text, message in (
            # a simulator is no lifecycle node: ros2 run would refuse the key too
            ('/**/sma_arm_sim:\n  ros__parameters:\n    autostart: true\n',
             "sma_arm_sim: unknown parameter 'autostart'"),
            ('/**/sma_ekf:\n  ros__parameters:\n    autostart: 1\n',
             'sma_ekf: autostart=1 must be true or false'),
            ('/**/sma_ekf:\n  ros__parameters:\n    qos_overrides:\n      /sma_arm/joint_states:'
             '\n        subscription:\n          depth: 5\n',
             'the runner sets QoS by mode')):
        f.write_text(text)
        with pytest.raises(ParamError, match=message):
            load_sma_config(f)


def test_shipped_yaml_is_the_generated_one():
    """config/sma_arm.yaml is `python -m sma_levitation_ros.sma.config` (docs in sync)."""
    from sma_levitation_ros.sma.config import config_yaml
    assert CONFIG.read_text() == config_yaml()

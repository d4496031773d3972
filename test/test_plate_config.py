# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Plate parameters: the shipped config/plate.yaml, overrides and validation."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from sma_levitation_ros.levitation.config import (config_yaml, load_plate_config, PlateConfig,
                                                  SECTIONS)
from sma_levitation_ros.levitation.params import PlateSimConfig
from sma_levitation_ros.params import (from_flat, load_params_file, ParamError,
                                       replace_flat, specs)

CONFIG = Path(__file__).resolve().parents[1] / 'config' / 'plate.yaml'


def test_shipped_file_is_the_generated_one():
    """config/plate.yaml is `python -m sma_levitation_ros.levitation.config`."""
    assert CONFIG.read_text() == config_yaml()


def test_shipped_file_loads_to_the_defaults():
    tree = load_params_file(CONFIG)
    assert sorted(k.split('/')[-1] for k in tree) == sorted(SECTIONS)
    assert all(k.startswith('/**/') for k in tree)
    assert load_plate_config(CONFIG) == PlateConfig()


def test_every_parameter_has_unit_text_and_range():
    for cls in SECTIONS.values():
        for spec in specs(cls):
            assert spec.description
            if spec.type is float:
                assert spec.lo is not None and spec.hi is not None, spec.name
    ro = {s.name for cls in SECTIONS.values() for s in specs(cls) if s.read_only}
    assert {'amplifier.max_voltage', 'max_voltage'} <= ro


def test_bare_override_changes_plant_and_every_model_copy():
    cfg = load_plate_config(CONFIG, ['magnet.tilt=0.1'])
    assert cfg.sim.magnet.tilt == cfg.modal_lqr.magnet.tilt == cfg.one_dof.magnet.tilt == 0.1
    cfg = load_plate_config(CONFIG, ['plate_modal_lqr.lqr.q=1e6'])
    assert cfg.modal_lqr.lqr.q == 1e6 and cfg.one_dof.lqr.q == PlateConfig().one_dof.lqr.q


@pytest.mark.parametrize('item, message', [
    ('magnet.tilt=0.2', 'magnet.tilt=0.2 is outside'),
    ('plate_sim.sample_rate=2000', 'sample_rate=1000 Hz differs from plate_sim'),
    ('plate_sim.limits.min_gap=0.006', 'does not hold'),
    ('plate_sim.units.x1=0.9', 'is not on the'),
    ('magnet.nominal_gapp=1', 'unknown parameter'),
])
def test_bad_values_are_refused_with_a_reason(item, message):
    with pytest.raises(ParamError, match=message):
        load_plate_config(CONFIG, [item])


def test_tilt_range_is_the_seeds_ten_degrees():
    spec = {s.name: s for s in specs(PlateSimConfig)}['magnet.tilt']
    assert spec.hi == pytest.approx(math.radians(10.0)) and spec.unit == 'rad'
    from_flat(PlateSimConfig, {'magnet.tilt': math.radians(10.0)})


def test_every_plant_model_parameter_acts():
    from sma_levitation_ros.levitation.model import plant_model
    base = plant_model(PlateSimConfig())
    for key, value in (('model.modes_x', 12), ('model.modes_y', 12),
                       ('model.max_frequency', 10.0), ('model.kind', 'kirchhoff'),
                       ('model.kind', 'five-mode')):
        other = plant_model(from_flat(PlateSimConfig, {key: value}))
        same = (other.count == base.count
                and np.array_equal(np.diag(other.stiffness), np.diag(base.stiffness))
                and np.array_equal(other.phi, base.phi))
        assert not same, key


def test_only_the_modal_lqr_reads_the_plate_damping():
    # the 1-DOF design is lumped: the plate group of its section has no damping to set
    names = {s.name for s in specs(SECTIONS['plate_one_dof'])}
    assert 'plate.modal_damping' not in names and 'plate.thickness' in names
    assert 'plate.modal_damping' in {s.name for s in specs(SECTIONS['plate_modal_lqr'])}
    from sma_levitation_ros.levitation.controllers import modal_lqr
    cfg = PlateConfig()
    damped = modal_lqr(replace_flat(cfg.modal_lqr, {'plate.modal_damping': 0.2}))
    assert not np.allclose(damped.gain, modal_lqr(cfg.modal_lqr).gain)

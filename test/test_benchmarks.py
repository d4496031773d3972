# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""benchmarks/run.py reports a crashed measurement as a target NOT met, with why."""

from __future__ import annotations

import importlib.util
import json
import math
from pathlib import Path
import re

import pytest

RUN = Path(__file__).resolve().parents[1] / 'benchmarks' / 'run.py'


@pytest.fixture(scope='module')
def bench():
    spec = importlib.util.spec_from_file_location('bench_run', RUN)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_a_crashed_or_empty_measurement_is_not_met(bench):
    res = {'core_sma_1kHz': {'error': 'RuntimeError: kernels missing'},
           'core_plate_10kHz': {'sim_s_per_wall_s': 36.0},
           'python_control_sma': {'speedup': math.nan},
           'sma_1kHz': {'commands_per_tick': 0.83, 'within_period': 0.66},
           'sma_1kHz_composed': {'commands_per_tick': 0.995, 'within_period': 0.66}}
    res['ratios'] = bench.ratios(res)
    targets = {t['figure']: t for t in bench.check_targets(res)}
    assert targets['core_sma_1kHz.sim_s_per_wall_s'] == {
        'figure': 'core_sma_1kHz.sim_s_per_wall_s', 'value': None, 'target': 300.0,
        'op': '>=', 'met': False, 'why': 'core_sma_1kHz: RuntimeError: kernels missing'}
    assert targets['core_plate_10kHz.sim_s_per_wall_s']['met'] is True
    assert targets['python_control_sma.speedup']['met'] is False
    assert 'no finite value' in targets['python_control_sma.speedup']['why']
    # a ratio needs its floor from the same run
    ratio = targets['sma_1kHz.commands_per_tick']
    assert ratio['met'] is False and ratio['why'] == 'floor_ring4_1kHz: not measured'
    assert targets['sma_1kHz_composed.commands_per_tick']['met'] is True    # 0.995 >= 0.99
    assert targets['sma_1kHz_composed.within_period']['met'] is False       # 0.66 < 0.97
    assert 'why' not in targets['sma_1kHz_composed.within_period']
    # measurements not run are not targets
    assert not any(name.startswith(('plate_', 'sma_lockstep')) for name in targets)
    res['targets'] = list(targets.values())
    text = bench.table(res)
    assert re.search(r'^  core_sma_1kHz\.sim_s_per_wall_s +- +target >= 300  NOT met '
                     r'\(core_sma_1kHz: RuntimeError: kernels missing\)$', text, re.M)


def test_main_exits_1_when_a_measurement_crashed(bench, tmp_path, monkeypatch, capsys):
    def crash(duration):
        raise RuntimeError('no numba cache')
    monkeypatch.setattr(bench, 'core_sma', crash)
    monkeypatch.setattr(bench, 'python_control_sma', crash)
    assert bench.main(['--only', 'core', '--out', str(tmp_path)]) == 1
    saved = json.loads((tmp_path / 'benchmarks.json').read_text())
    assert saved['core_sma_1kHz'] == {'error': 'RuntimeError: no numba cache'}
    why = {t['figure']: t.get('why') for t in saved['targets']}
    crash = 'RuntimeError: no numba cache'
    assert why == {'core_sma_1kHz.sim_s_per_wall_s': f'core_sma_1kHz: {crash}',
                   'core_plate_10kHz.sim_s_per_wall_s': None,       # measured: met or not
                   'python_control_sma.speedup': f'python_control_sma: {crash}'}
    assert 'bench: failed: core_sma_1kHz, python_control_sma' in capsys.readouterr().err

# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The compiled kernels: nodes never compile mid-run, and the memory wrapper behaves."""

from __future__ import annotations

from numba.core.registry import CPUDispatcher
import numpy as np

from sma_levitation_ros.control.setpoints import parse_reference
from sma_levitation_ros.sma import kernels
from sma_levitation_ros.sma.closed_loop import simulate
from sma_levitation_ros.sma.config import SmaConfig
from sma_levitation_ros.sma.ekf import SmaEkf
from sma_levitation_ros.sma.model import PhaseMemory


def _signatures() -> dict[str, int]:
    return {name: len(f.signatures) for name, f in vars(kernels).items()
            if isinstance(f, CPUDispatcher)}


def test_warm_up_covers_every_call_of_the_loops():
    """A signature first seen mid-run would compile for seconds inside a node's callback."""
    kernels.warm_up()
    before = _signatures()
    private = {n for n in before if n[0] == '_'}
    called_from_python = set(before) - {'load_torque', 'rates'} - private
    assert called_from_python and all(before[n] == 1 for n in called_from_python), before
    cfg = SmaConfig()
    for controller in ('smc', 'pid'):
        simulate(cfg, parse_reference('steps:0,45@0.05'), controller, 0.2)
    ekf = SmaEkf(cfg.ekf.model, cfg.ekf.ekf)
    ekf.predict(0, 0.001)                 # an int voltage, as a careless caller passes
    ekf.update(0)
    ekf.predict(3.0, 1e-3)
    ekf.update(float('inf'))              # refused before any kernel
    from sma_levitation_ros.sma.plant import SmaArmPlant
    plant = SmaArmPlant(cfg.sim.model, cfg.sim.sensor)
    plant.step(5, 1e-3)
    assert 0.0 <= plant.xi <= 1.0
    assert _signatures() == before


def test_phase_memory_fields_are_views_of_its_array():
    mem = PhaseMemory(heating=True, xi_m=0.8, xi_a=0.1, cap=0.7)
    assert mem.heating and mem.xi_m == 0.8 and mem.cap == 0.7 and mem.left_cooling == -1.0
    twin = mem.copy()
    assert twin == mem and twin.array is not mem.array
    twin.heating = False
    twin.floor = 0.3
    assert twin != mem and not twin.heating and twin.array[kernels.M_FLOOR] == 0.3
    assert mem.floor == 0.0
    assert 'xi_m=0.8' in repr(mem)
    np.testing.assert_array_equal(PhaseMemory().array, [0, 1, 0, 1, 0, -1, -1])

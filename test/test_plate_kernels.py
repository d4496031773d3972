# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Plate kernels: after warm_up() nothing compiles mid-run, and one loop for all paths.

A node that compiled a kernel signature at its first sample would stall for seconds;
so after :func:`kernels.warm_up` the core loop of both controllers, the per-sample
methods the nodes call, and one sample of the plate_sim and controller node paths
must add no signature to any kernel. The compiled core loop must give exactly what
the per-sample methods give (same kernels, same random streams).
"""

from __future__ import annotations

import numpy as np
import pytest

from rostools import RosHarness
from sma_levitation_ros.levitation import closed_loop as cl
from sma_levitation_ros.levitation import kernels
from sma_levitation_ros.levitation.config import load_plate_config
from sma_levitation_ros.nodes.plate_modal_lqr import PlateModalLqrNode
from sma_levitation_ros.nodes.plate_one_dof import PlateOneDofNode
from sma_levitation_ros.nodes.plate_sim import coil_voltage_msg, GAP_NAMES, PlateSimNode

CFG = load_plate_config(None, [])


def _signatures() -> dict[str, int]:
    return {k.__name__: len(k.signatures) for k in kernels.kernels()}


def test_nothing_compiles_after_warm_up():
    from sensor_msgs.msg import JointState
    kernels.warm_up()
    before = _signatures()
    assert all(n >= 1 for n in before.values()), before
    for ctrl in cl.CONTROLLERS:
        res = cl.simulate(CFG, ctrl, 0.0, 0.02)
        assert res['touchdown'] is None
        sim, c = cl.build(CFG, ctrl)              # the per-sample path of the nodes
        for _ in range(3):
            sim.step(c.update(sim.measure()))
        sim.rates(sim.equilibrium, np.zeros(5), 0.1)
        sim.clamp_voltage(np.array([1e3, np.nan, 0.0, 0.0, 0.0]))
        assert sim.gaps.shape == (5,) and sim.truth().shape == (15,)
    h = RosHarness()
    try:
        node = h.start(PlateSimNode, **{'node.lockstep': True, 'node.autostart': False})
        node._on_command(coil_voltage_msg([0.1, 0.0, -0.1, 0.0, 0.2]))
        node.publish_sample(0.0)
        assert node.step_plant() is False
        node.publish_sample(node.plant.time)
        for cls in (PlateModalLqrNode, PlateOneDofNode):
            ctrl = h.start(cls, **{'loop.lockstep': True})
            msg = JointState()
            msg.header.stamp.nanosec = 1_000_000
            msg.name = list(GAP_NAMES)
            msg.position = [1e-6] * 5
            msg.effort = [1e-3] * 5
            ctrl._on_gaps(msg)
            assert ctrl.published == 1
    finally:
        h.close()
    assert _signatures() == before


@pytest.mark.parametrize('controller', cl.CONTROLLERS)
def test_compiled_loop_equals_the_per_sample_methods(controller):
    res = cl.simulate(CFG, controller, 0.0, 0.3)
    sim, ctrl = cl.build(CFG, controller)
    rows = []
    for _ in range(res['t'].size):
        truth = sim.truth().copy()
        t = sim.time
        sim.step(ctrl.update(sim.measure()))
        rows.append(np.r_[t, truth[:10], sim.dynamic_voltage, truth[10:]])
    rows = np.array(rows)
    table = np.stack([res[c] for c in cl.COLUMNS], axis=1)
    assert np.array_equal(rows, table)

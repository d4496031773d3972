# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Plate model: equilibrium statics, linearisation and the nonlinear simulator.

The linear model (A, B, C) is checked against central finite differences of the
nonlinear simulator's rates; the equilibrium against rigid-body statics and the
REFERENCE's derived constants; the force law and the coil circuit against hand
formulas; touchdown handling for runaway plates (no NaN, an event).
"""

from __future__ import annotations

import math

import numpy as np

import pytest

from sma_levitation_ros.levitation.model import (ModelError, N_UNITS, plant_model, PlateModel,
                                                 PlateSim)
from sma_levitation_ros.levitation.params import (AmplifierParams, DisturbanceParams,
                                                  GapLimitsParams, MagnetParams,
                                                  PlantModelParams, PlateParams,
                                                  PlateSensorParams, PlateSimConfig,
                                                  UnitsParams)

PLATE = PlateParams()
UNITS = UnitsParams()
TILT7 = math.radians(7.0)
QUIET_SENSOR = PlateSensorParams(gap_noise_std=0.0, current_noise_std=0.0)
NO_DIST = DisturbanceParams(force_std=0.0)


def _model(tilt=0.0, kind='five-mode'):
    if kind == 'five-mode':
        return PlateModel(PLATE, UNITS, MagnetParams(tilt=tilt))
    return plant_model(PlateSimConfig(magnet=MagnetParams(tilt=tilt),
                                      model=PlantModelParams(kind=kind)))


def _sim(tilt=0.0, sensor=QUIET_SENSOR, dist=NO_DIST, ts=1e-3, kind='five-mode', **amp):
    return PlateSim(_model(tilt, kind), AmplifierParams(**amp), GapLimitsParams(), sensor,
                    dist, ts)


def test_reference_constants_follow_from_the_parameters():
    op = _model().op
    assert op.force[:4] == pytest.approx(np.full(4, 1.59), abs=0.01)
    assert op.force[4] == pytest.approx(3.64, abs=0.01)
    assert op.current[:4] == pytest.approx(np.full(4, 0.5), rel=1e-12)
    assert op.current[4] == pytest.approx(0.76, abs=0.005)
    assert op.magnet_constant == pytest.approx(1.59e-4, rel=0.01)
    assert op.inductance == pytest.approx(63e-3, rel=0.01)
    assert op.effective_inductance == pytest.approx(93e-3, rel=0.01)
    assert op.effective_inductance / 10.0 == pytest.approx(9e-3, rel=0.05)
    assert op.k_z[0] == pytest.approx(634.0, rel=0.005)
    assert op.k_i[0] == pytest.approx(6.3, rel=0.01)
    # k (I/Z)^2 at the operating point gives back the forces
    assert op.magnet_constant * (op.current / 5e-3) ** 2 == pytest.approx(op.force, rel=1e-12)


@pytest.mark.parametrize('tilt', [0.0, TILT7])
def test_equilibrium_obeys_rigid_body_statics(tilt):
    model = _model(tilt)
    op = model.op
    mg = model.modes.plate_mass * PLATE.gravity
    vertical = op.cos_tilt * op.force
    pts = model.points
    assert vertical.sum() == pytest.approx(mg, rel=1e-12)
    assert vertical @ (pts[:, 0] - PLATE.length_x / 2) == pytest.approx(0.0, abs=1e-12)
    assert vertical @ (pts[:, 1] - PLATE.length_y / 2) == pytest.approx(0.0, abs=1e-12)
    # horizontal components towards the centre cancel
    hy = op.horizontal_force * np.sign(PLATE.length_y / 2 - pts[:, 1])
    assert hy.sum() == pytest.approx(0.0, abs=1e-12)
    assert np.all(op.horizontal_force[:4] == pytest.approx(op.force[:4] * math.sin(tilt)))


def test_bend_matches_the_tilt_and_natural_deflection_angle():
    model = _model(TILT7)
    bend = model.op.bend

    def w(x, y):
        return float(model.modes.shapes(x, y) @ bend)

    h = 1e-5
    for n, (x, y) in enumerate(UNITS.points[:4]):
        slope = (w(x, y + h) - w(x, y - h)) / (2 * h)      # downward deflection per m
        toward_centre = 1.0 if y < PLATE.length_y / 2 else -1.0
        assert slope * toward_centre == pytest.approx(math.tan(TILT7), rel=1e-6)
    # the centre sags below the outer units
    assert model.op.deflection[4] > model.op.deflection[0]
    # natural deflection: the plate hanging from the four outer units alone (statics:
    # each carries m g / 4); its slope there is the angle at which the centre force
    # of the bent equilibrium vanishes
    modes = model.modes
    mg = modes.plate_mass * PLATE.gravity
    load = modes.gravity_load(PLATE.gravity) - model.phi[:4].T @ np.full(4, mg / 4)
    elastic = modes.is_elastic()
    hang = np.zeros(5)
    hang[elastic] = load[elastic] / np.diag(modes.stiffness)[elastic]
    x1, y1 = UNITS.points[0]
    slope = (float(modes.shapes(x1, y1 + h) @ hang) - float(modes.shapes(x1, y1 - h) @ hang)
             ) / (2 * h)
    angle = model.natural_deflection_angle()
    assert angle == pytest.approx(math.atan(slope), rel=1e-6)
    assert math.degrees(angle) == pytest.approx(8.5, abs=0.1)   # seed: 8.5 deg
    assert model.static_forces(angle)[0][4] == pytest.approx(0.0, abs=1e-9)


def test_tilt_past_natural_deflection_has_no_equilibrium():
    with pytest.raises(ModelError, match='unit 5 would need F0'):
        _model(math.radians(9.0))


def test_open_loop_poles_are_those_of_the_reference():
    ev = np.linalg.eigvals(_model().linear().a)
    unstable = np.sort(ev[ev.real > 0].real)
    assert unstable.size == 5
    assert np.all(np.abs(ev[ev.real > 0].imag) < 1e-9)
    assert unstable[0] == pytest.approx(45.0, abs=1.5)
    assert unstable[-1] == pytest.approx(56.0, abs=1.5)


@pytest.mark.parametrize('kind', ['five-mode', 'shell'])
@pytest.mark.parametrize('tilt', [0.0, TILT7])
def test_equilibrium_currents_hold_the_plate_still(tilt, kind):
    sim = _sim(tilt, kind=kind)
    m = sim.model.count
    r = sim.rates(sim.equilibrium, np.zeros(5))
    assert np.max(np.abs(r[m:2 * m])) < 1e-12 * PLATE.gravity * 100
    assert np.max(np.abs(r[2 * m:])) < 1e-12
    for _ in range(100):                      # 0.1 s at the bias voltages
        assert sim.step(np.zeros(5)) is None
    assert np.max(np.abs(sim.gap_displacement)) < 1e-12
    assert np.max(np.abs(sim.dynamic_current)) < 1e-12


@pytest.mark.parametrize('kind', ['five-mode', 'shell'])
@pytest.mark.parametrize('tilt', [0.0, TILT7])
def test_linear_model_is_the_jacobian_of_the_simulator(tilt, kind):
    sim = _sim(tilt, kind=kind)
    lin = sim.model.linear()
    x0 = sim.equilibrium
    m = sim.model.count
    n = 2 * m + 5
    scale = np.r_[np.full(m, 1e-6), np.full(m, 1e-4), np.full(5, 1e-4)]
    jac = np.zeros((n, n))
    for j in range(n):
        dx = np.zeros(n)
        dx[j] = scale[j]
        jac[:, j] = (sim.rates(x0 + dx, np.zeros(5)) - sim.rates(x0 - dx, np.zeros(5))) / (
            2 * scale[j])
    jb = np.zeros((n, 5))
    for j in range(5):
        dv = np.zeros(5)
        dv[j] = 1e-3
        jb[:, j] = (sim.rates(x0, dv) - sim.rates(x0, -dv)) / 2e-3
    for col in range(n):
        tol = 1e-6 * max(np.abs(lin.a[:, col]).max(), 1.0)
        assert jac[:, col] == pytest.approx(lin.a[:, col], abs=tol)
    assert jb == pytest.approx(lin.b, rel=1e-9, abs=1e-9)
    # outputs: gap displacements and currents of the simulator at a perturbed state
    rng = np.random.default_rng(11)
    dx = rng.standard_normal(n) * scale
    sim.x[:] = x0 + dx
    assert sim.gap_displacement == pytest.approx(lin.c @ dx, rel=1e-9, abs=1e-15)
    assert np.r_[sim.gap_displacement, sim.dynamic_current] == pytest.approx(
        lin.c_measured @ dx, rel=1e-9, abs=1e-15)


def test_magnet_force_law_and_coil_circuit_by_hand():
    sim = _sim()
    op = sim.model.op
    k, z0, m = op.magnet_constant, 5e-3, sim.model.modes.plate_mass
    x = sim.equilibrium
    x[0] = 1e-3                                  # heave: every gap opens by 1 mm
    acc = sim.rates(x, np.zeros(5))[5]
    force = k * (op.current / (z0 + 1e-3)) ** 2
    assert acc == pytest.approx(PLATE.gravity - force.sum() / m, rel=1e-12)
    # coil: a 1 V step at rest gives dI/dt = 1 / (2k/Z + L_leak)
    r = sim.rates(sim.equilibrium, np.ones(5))
    assert r[10:] == pytest.approx(np.full(5, 1.0 / (2 * k / z0 + 30e-3)), rel=1e-12)
    # back-EMF of a heave velocity u: L dI/dt = 2 k I u / Z^2
    x = sim.equilibrium
    x[5] = 0.01
    r = sim.rates(x, np.zeros(5))
    assert r[10:] == pytest.approx(2 * k * op.current * 0.01 / z0 ** 2
                                   / (2 * k / z0 + 30e-3), rel=1e-12)


@pytest.mark.parametrize('volt, kind', [(5.0, 'contact'), (-5.0, 'fall')])
def test_runaway_ends_in_a_touchdown_event_without_nan(volt, kind):
    sim = _sim()
    event = None
    for _ in range(2000):
        event = sim.step(np.full(5, volt)) or event
        if sim.touchdown is not None:
            break
    td = sim.touchdown
    assert td is not None and td.kind == kind and event == td
    assert 0.0 < td.time < 2.0
    assert np.all(np.isfinite(sim.x))
    lim = GapLimitsParams()
    if kind == 'contact':
        assert td.gap <= lim.min_gap
    else:
        assert td.gap >= lim.max_gap
    frozen = sim.x.copy()
    assert sim.step(np.zeros(5)) is None
    assert sim.x == pytest.approx(frozen) and sim.time == td.time


def test_amplifier_clamps_and_rejects_non_finite_commands():
    sim = _sim(max_voltage=12.0)
    bias = sim.model.op.bias_voltage
    v = sim.clamp_voltage(np.array([1e3, -1e3, np.nan, np.inf, 0.5]))
    assert v == pytest.approx([12.0, -12.0, bias[2], bias[3], bias[4] + 0.5])


def test_noise_and_disturbance_are_seeded():
    sensor = PlateSensorParams(seed=5)
    dist = DisturbanceParams(force_std=0.1, seed=9)
    a = _sim(sensor=sensor, dist=dist)
    b = _sim(sensor=sensor, dist=dist)
    c = _sim(sensor=PlateSensorParams(seed=6), dist=DisturbanceParams(force_std=0.1, seed=8))
    ya, yb, yc = [], [], []
    for _ in range(20):
        for sim, out in ((a, ya), (b, yb), (c, yc)):
            out.append(sim.measure().copy())
            sim.step(np.zeros(5))
    assert np.array_equal(np.array(ya), np.array(yb))
    assert not np.allclose(np.array(ya), np.array(yc))
    # over 20 ms the true currents barely move: the measured ones show the sensor noise
    assert np.std(np.array(ya)[:, N_UNITS:]) == pytest.approx(sensor.current_noise_std,
                                                              rel=0.3)

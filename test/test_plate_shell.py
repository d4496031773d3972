# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
The shell plate model against independent solutions and published values.

- flat free plate: a published frequency parameter (completely free square plate) and an
  independent finite-element model (``plate_fe.py``: conforming BFS elements);
- bent plate: the shipped plant's equilibrium shapes (flat and 7 deg) re-analysed by the
  finite-element model, whose membrane field comes from in-plane displacements instead of
  a stress function: frequencies agree, and the two membrane energies bracket the truth;
- the shallow-shell coupling against the published closed form of a simply supported
  shallow cylindrical panel (the code's coupling term on sine functions);
- the equilibrium against statics, the tangent against finite differences of the
  energy, convergence in the number of modes and stress functions.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np
from plate_fe import FreePlateFE
import pytest
from scipy.linalg import eigh
from sma_levitation_ros.levitation.model import ModelError, PlateModel, PlateSim
from sma_levitation_ros.levitation.params import (AmplifierParams, DisturbanceParams,
                                                  GapLimitsParams, MagnetParams,
                                                  PlantModelParams, PlateParams,
                                                  PlateSensorParams, UnitsParams)
from sma_levitation_ros.levitation.shell import (ClampedBeams, FreeBeams, ShellPlate,
                                                 ShellPlateModel)

PLATE = PlateParams()
UNITS = UnitsParams()
MODEL = PlantModelParams()


def _model(deg: float, **kw) -> ShellPlateModel:
    return _cached(deg, tuple(sorted(kw.items())))


_CACHE: dict = {}


def _cached(deg, kw):
    key = (deg, kw)
    if key not in _CACHE:
        _CACHE[key] = ShellPlateModel(PLATE, UNITS, MagnetParams(tilt=math.radians(deg)),
                                      DisturbanceParams(), PlantModelParams(**dict(kw)))
    return _CACHE[key]


def _elastic_frequencies(k: np.ndarray, m: np.ndarray) -> np.ndarray:
    """Signed frequencies (Hz) of (k, m) without the three rigid modes, ascending."""
    lam = eigh(k, m, eigvals_only=True)
    f = np.sign(lam) * np.sqrt(np.abs(lam)) / (2.0 * math.pi)
    return np.delete(f, np.argsort(np.abs(f))[:3])


def _fe(ex: int = 24, ey: int = 18) -> FreePlateFE:
    p = PLATE
    return FreePlateFE(p.length_x, p.length_y, p.thickness, p.youngs_modulus,
                       p.poisson_ratio, p.density, ex, ey)


def _shape_of(model: ShellPlateModel):
    """Return the equilibrium shape as a function (w, w_x, w_y) of points, for the FE."""
    sh, q = model.shell, model.held.q

    def shape(x, y):
        xs, ys = x.ravel(), y.ravel()
        return tuple((sh.shapes(xs, ys, d) @ q).reshape(x.shape)
                     for d in ((0, 0), (1, 0), (0, 1)))

    return shape


def test_free_square_plate_gets_the_published_frequency_parameters():
    # Leissa, Vibration of Plates (NASA SP-160, 1969): completely free square plate,
    # nu = 0.3, lambda = omega a^2 sqrt(rho h / D)
    published = [13.468, 19.596, 24.270, 34.801, 34.801, 61.093, 61.093, 63.686]
    square = PlateParams(length_x=0.6, length_y=0.6)
    beams = FreeBeams(tuple(range(1, 17)))
    sh = ShellPlate(square, beams, beams)
    f = _elastic_frequencies(sh.bending_stiffness, sh.mass_matrix)
    lam = 2.0 * math.pi * f[:8] * 0.6 ** 2 * math.sqrt(sh.surface_density
                                                       / sh.flexural_rigidity)
    # Ritz: upper bounds, 16 functions per side within 0.35 %
    assert np.all(lam >= np.array(published) * (1.0 - 2e-5))
    assert lam == pytest.approx(published, rel=3.5e-3)


def test_flat_free_plate_agrees_with_finite_elements():
    beams_x, beams_y = FreeBeams(tuple(range(1, 17))), FreeBeams(tuple(range(1, 17)))
    sh = ShellPlate(PLATE, beams_x, beams_y)
    ritz = _elastic_frequencies(sh.bending_stiffness, sh.mass_matrix)[:10]
    fe = _fe(16, 12).frequencies(count=10)
    # 1.86 Hz twist, 2.22 Hz first x-bending (outside the seed's basis), 4.12 Hz ...
    assert fe[:2] == pytest.approx([1.864, 2.220], abs=1e-3)
    assert ritz == pytest.approx(fe, rel=4e-3)
    assert np.all(ritz >= fe * (1.0 - 1e-4))      # the FE mesh is the finer of the two


@pytest.mark.parametrize('deg, rel', [(7.0, 5e-3), (0.0, 1.5e-2)])
def test_bent_plate_frequencies_agree_with_finite_elements(deg, rel):
    model = _model(deg)
    ritz = _elastic_frequencies(model.tangent, model.shell.mass_matrix)
    fe = _fe().frequencies(_shape_of(model), count=10)
    assert ritz[:10] == pytest.approx(fe, rel=rel)
    if deg == 0.0:      # flat on five units the plate alone is unstable (the units hold it)
        assert fe[0] < 0.0 and ritz[0] < 0.0


def test_membrane_energies_of_the_bent_plate_bracket_the_truth():
    # stress function (complementary energy) from below, displacements from above
    model = _model(7.0)
    sh, q = model.shell, model.held.q
    g, s = sh._stress(sh.curvatures(q))
    airy = 0.5 * float(g @ s)
    coarse, *_ = _fe(16, 12).membrane_of(_shape_of(model))
    fine, *_ = _fe(24, 18).membrane_of(_shape_of(model))
    assert airy < fine < coarse
    assert fine == pytest.approx(airy, rel=0.1)


@dataclass(frozen=True)
class _Sines:
    """sqrt(2) sin(m pi xi), m in ``indices``: simply supported functions, mean square 1."""

    indices: tuple[int, ...]

    @property
    def count(self) -> int:
        return len(self.indices)

    def values(self, xi, deriv):
        k = np.array(self.indices) * math.pi
        u = np.outer(xi, k)
        return math.sqrt(2.0) * k ** deriv * np.sin(u + deriv * math.pi / 2.0)


def test_shallow_cylindrical_panel_matches_the_published_closed_form():
    # Leissa and Kadi, J. Sound Vib. 16 (1971) 173: a shallow shell of constant curvature
    # kappa_y on shear-diaphragm supports, mode sin(alpha x) sin(beta y):
    # rho h omega^2 = D (alpha^2 + beta^2)^2 + E h kappa^2 alpha^4 / (alpha^2 + beta^2)^2
    kappa = 1.0 / 2.5
    sines = _Sines((1, 2, 3))
    sh = ShellPlate(PLATE, sines, sines, sines, sines)
    n = sh.grid_x.size
    curv = (np.zeros((n, n)), np.full((n, n), kappa), np.zeros((n, n)))
    k = sh.bending_stiffness + sh.membrane_stiffness(curv)
    f = np.sqrt(eigh(k, sh.mass_matrix, eigvals_only=True)) / (2.0 * math.pi)
    want, ratio = [], []
    for i in sines.indices:
        for j in sines.indices:
            al, be = i * math.pi / PLATE.length_x, j * math.pi / PLATE.length_y
            k2 = al ** 2 + be ** 2
            bend = sh.flexural_rigidity * k2 ** 2
            stretch = sh.membrane_rigidity * kappa ** 2 * al ** 4 / k2 ** 2
            want.append(math.sqrt((bend + stretch) / sh.surface_density) / (2.0 * math.pi))
            ratio.append(stretch / bend)
    assert np.sort(f) == pytest.approx(np.sort(want), rel=1e-9)
    assert max(ratio) > 100.0           # a regime where the coupling term dominates


def test_a_bend_along_y_stiffens_only_functions_curved_along_x():
    model = _model(7.0)
    sh = model.shell
    # the shipped bend, and its cylindrical part: the plate's deflection along x = a / 2
    k_m = sh.membrane_stiffness(sh.curvatures(model.held.q))
    kb = np.diag(sh.bending_stiffness)
    pos = {ij: p for p, ij in enumerate((i + 1, j + 1) for i, j in sh.index)}
    # a purely cylindrical bend (w0 = f(y)) leaves every X1 Yj and X2 Yj function free
    n = sh.grid_x.size
    cyl = (np.zeros((n, n)), np.tile(np.linspace(0.3, 0.6, n), (n, 1)), np.zeros((n, n)))
    k_cyl = sh.membrane_stiffness(cyl)
    rigid_x = [pos[(i, j)] for i in (1, 2) for j in range(1, sh.ny + 1)]
    assert np.max(np.abs(k_cyl[np.ix_(rigid_x, rigid_x)])) < 1e-9 * np.max(np.abs(k_cyl))
    # ... and the shipped 7 deg bend stiffens the first x-bending function X3 Y1 by far
    p31 = pos[(3, 1)]
    assert k_m[p31, p31] > 50.0 * kb[p31]
    assert k_cyl[p31, p31] > 50.0 * kb[p31]
    # in the bent plate's modes: the mode most like X3 Y1 is at 9.7 Hz, flat it is 2.2 Hz
    vec = eigh(model.tangent, sh.mass_matrix)[1]
    j = int(np.argmax(np.abs(vec[p31])))
    lam = float(vec[:, j] @ model.tangent @ vec[:, j])
    assert math.sqrt(lam) / (2 * math.pi) == pytest.approx(9.7, abs=0.3)


@pytest.mark.parametrize('deg', [0.0, 0.5, 7.0])
def test_the_held_equilibrium_obeys_statics(deg):
    model = _model(deg)
    held = model.held
    sh = model.shell
    pts = model.points
    weight = sh.surface_density * PLATE.length_x * PLATE.length_y * PLATE.gravity
    r = held.reactions
    assert r.sum() == pytest.approx(weight, rel=1e-9)
    assert r @ (pts[:, 0] - PLATE.length_x / 2) == pytest.approx(0.0, abs=1e-9)
    assert r @ (pts[:, 1] - PLATE.length_y / 2) == pytest.approx(0.0, abs=1e-9)
    assert held.residual < 1e-9 * weight and held.held_stiffness > 0.0
    # held where the design model puts the units
    design = PlateModel(PLATE, UNITS, MagnetParams(tilt=math.radians(deg)))
    assert model.deflection(pts[:, 0], pts[:, 1]) == pytest.approx(design.op.deflection,
                                                                   abs=1e-12)
    assert np.all(model.op.force > 0.0)
    assert model.op.force * model.op.cos_tilt == pytest.approx(r, rel=1e-12)


def test_near_flat_the_symmetric_shape_buckles_and_the_model_takes_the_stable_one():
    model = _model(0.5)
    sh = model.shell
    odd = np.array([i % 2 == 0 and j % 2 == 0 for i, j in sh.index])
    q = model.held.q
    assert np.max(np.abs(q[~odd])) > 0.05 * np.max(np.abs(q[odd]))     # not symmetric
    flat, bent = _model(0.0), _model(1.0)
    for m in (flat, bent):                        # either side: a symmetric shape holds
        odd_q = m.held.q
        assert np.max(np.abs(odd_q[~odd])) < 1e-9 * np.max(np.abs(odd_q[odd]))


def test_gradient_and_tangent_are_derivatives_of_the_energy():
    sh = ShellPlate(PLATE, FreeBeams(tuple(range(1, 7))), FreeBeams(tuple(range(1, 7))),
                    ClampedBeams(tuple(range(1, 9))), ClampedBeams(tuple(range(1, 9))))
    rng = np.random.default_rng(3)
    q = rng.standard_normal(sh.count) * 3e-3
    st = sh.evaluate(q)
    d = rng.standard_normal(sh.count)
    h = 1e-7
    e1, e2 = sh.evaluate(q + h * d, False), sh.evaluate(q - h * d, False)
    assert (e1.energy - e2.energy) / (2 * h) == pytest.approx(st.gradient @ d, rel=1e-6)
    assert (e1.gradient - e2.gradient) / (2 * h) == pytest.approx(
        st.stiffness @ d, rel=1e-5, abs=1e-6 * np.abs(st.stiffness @ d).max())
    # the membrane energy is invariant to rigid motions (Gaussian curvature is)
    rigid = np.zeros(sh.count)
    rigid[[0, 1, sh.ny]] = (0.01, -0.02, 0.03)        # heave, roll, pitch
    assert sh.evaluate(q + rigid, False).energy == pytest.approx(st.energy, rel=1e-12)


def test_convergence_in_the_number_of_modes_and_stress_functions():
    rows = {}
    for n in (10, 13, 16, 19):
        m = _model(7.0, modes_x=n, modes_y=n)
        rows[n] = np.r_[m.all_frequencies[:6], m.op.force[[0, 4]]]
    change = [np.max(np.abs(rows[b] / rows[a] - 1.0)) for a, b in ((10, 13), (13, 16),
                                                                   (16, 19))]
    assert change[0] > change[1] > change[2]
    assert change[2] < 5e-3            # the shipped 16 x 16 within 0.5 % of 19 x 19
    # the stress functions: two beyond the deflection functions, four change < 0.3 %
    from sma_levitation_ros.levitation import shell
    base = rows[16]
    old = shell.STRESS_EXTRA
    try:
        shell.STRESS_EXTRA = 4
        shell._plates.cache_clear()
        more = ShellPlateModel(PLATE, UNITS, MagnetParams(tilt=math.radians(7.0)),
                               DisturbanceParams(), PlantModelParams())
    finally:
        shell.STRESS_EXTRA = old
        shell._plates.cache_clear()
    assert np.r_[more.all_frequencies[:6], more.op.force[[0, 4]]] == pytest.approx(
        base, rel=3e-3)


def test_kirchhoff_plate_does_not_stiffen_with_the_bend():
    flat = _model(0.0, kind='kirchhoff')
    bent = _model(7.0, kind='kirchhoff')
    assert np.array_equal(flat.tangent, flat.shell.bending_stiffness)
    assert bent.all_frequencies == pytest.approx(flat.all_frequencies, rel=1e-12)
    shell7 = _model(7.0)
    # the shell's x-bending modes are stiffer: its 9th mode far above the linear plate's
    assert shell7.all_frequencies[8] > flat.all_frequencies[8]


def test_frequency_limit_sets_the_simulated_modes():
    full = _model(7.0)
    low = _model(7.0, max_frequency=10.0)
    assert np.all(np.abs(low.frequencies) <= 10.0)
    assert low.count < full.count
    assert low.count == 3 + int(np.sum(np.abs(full.all_frequencies) <= 10.0))
    # the modes are the bent free plate's, scaled to modal mass = plate mass
    assert full.frequencies[3:] == pytest.approx(
        full.all_frequencies[:full.count - 3], rel=1e-9)
    assert full.seed_projection[:3, :3] == pytest.approx(np.eye(3))


def test_bad_requests_are_refused():
    with pytest.raises(ModelError, match='natural deflection angle'):
        _model(9.0)
    with pytest.raises(ModelError, match="'shell' or 'kirchhoff'"):
        ShellPlateModel(PLATE, UNITS, MagnetParams(), model=PlantModelParams(kind='five-mode'))


def test_recorded_coordinates_are_the_deflection_along_the_seed_shapes():
    # the simulator's q1..q5: the deflection's mean-square projection on heave, pitch,
    # roll, twist and first bending, here by quadrature of the deflection field itself
    model = _model(7.0)
    sim = PlateSim(model, AmplifierParams(), GapLimitsParams(), PlateSensorParams(),
                   DisturbanceParams(), 1e-3)
    rng = np.random.default_rng(5)
    eta = rng.standard_normal(model.count) * 1e-5
    sim.x[:model.count] = sim.equilibrium[:model.count] + eta
    sh = model.shell
    g, w = np.polynomial.legendre.leggauss(40)
    x = 0.5 * PLATE.length_x * (g + 1.0)
    y = 0.5 * PLATE.length_y * (g + 1.0)
    xx, yy = np.meshgrid(x, y, indexing='ij')
    field = sh.shapes(xx.ravel(), yy.ravel()) @ (model.basis @ eta)
    area = PLATE.length_x * PLATE.length_y
    weights = np.outer(w, w).ravel() * area / 4.0
    seed = PlateModel(PLATE, UNITS, MagnetParams()).modes.shapes(xx.ravel(), yy.ravel())
    projection = (weights * field) @ seed / area
    assert sim.truth()[10:] == pytest.approx(projection, rel=1e-9, abs=1e-18)

# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Modal basis of the levitated plate against beam and plate theory.

Checks: the free-free characteristic equation and tabulated roots; the beam equation
Y'''' = (lambda/L)^4 Y and the free-end conditions Y'' = Y''' = 0 (by finite differences
of the function values, not the coded derivatives); orthonormality by adaptive
quadrature; the twist and bending frequencies against closed forms derived from the
Kirchhoff strain energy; and the static force split against rigid-body statics.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad
from sma_levitation_ros.levitation.modal import (beam_function, free_free_roots, ModalError,
                                                 PlateModes, SEED_MODES)
from sma_levitation_ros.levitation.params import PlateParams, UnitsParams

PLATE = PlateParams()
UNITS = UnitsParams()


@pytest.fixture(scope='module')
def modes() -> PlateModes:
    return PlateModes(PLATE)


def test_roots_solve_the_characteristic_equation_and_match_tables():
    roots = free_free_roots(5)
    assert np.all(np.abs(np.cosh(roots) * np.cos(roots) - 1.0) < 1e-9 * np.cosh(roots))
    # Blevins, Formulas for natural frequency and mode shape, table 8-1
    assert roots[:3] == pytest.approx([4.73004074, 7.85320462, 10.9956078], abs=1e-7)
    # asymptote (2k + 1) pi / 2
    assert roots[4] == pytest.approx(11 * math.pi / 2, abs=1e-6)


def _fd(f, x, order, h=1e-3):
    """Central finite-difference derivative of order 1..4 of f at x (in [h, 1-h] or ends)."""
    stencils = {
        1: ([-0.5, 0.0, 0.5], 1),
        2: ([1.0, -2.0, 1.0], 2),
        3: ([-0.5, 1.0, 0.0, -1.0, 0.5], 3),
        4: ([1.0, -4.0, 6.0, -4.0, 1.0], 4),
    }
    coef, p = stencils[order]
    k = (len(coef) - 1) // 2
    return sum(c * f(x + (j - k) * h) for j, c in enumerate(coef)) / h ** p


@pytest.mark.parametrize('index', [3, 4, 5])
def test_elastic_beam_functions_satisfy_the_beam_equation_and_free_ends(index):
    lam = free_free_roots(index - 2)[-1]

    def y(xi):
        return float(beam_function(index, xi))

    # interior: Y'''' = lambda^4 Y (finite differences of values)
    for xi in (0.1, 0.37, 0.5, 0.81):
        assert _fd(y, xi, 4, h=2e-3) == pytest.approx(lam ** 4 * y(xi), rel=2e-3, abs=1e-2)
    # free ends: bending moment (Y'') and shear (Y''') vanish; one-sided by extension of
    # the analytic function just outside [0, 1]
    for xi in (0.0, 1.0):
        scale2, scale3 = lam ** 2 * 2.0, lam ** 3 * 2.0
        assert abs(_fd(y, xi, 2, h=1e-4)) < 1e-5 * scale2
        assert abs(_fd(y, xi, 3, h=1e-3)) < 1e-4 * scale3
        # and the end value of a normalised free-free function is +-2
        assert abs(y(xi)) == pytest.approx(2.0, rel=1e-9)


@pytest.mark.parametrize('index', [1, 2, 3, 4, 5])
def test_coded_derivatives_agree_with_finite_differences(index):
    for order in (1, 2, 3):
        for xi in (0.2, 0.55, 0.9):
            fd = _fd(lambda s: float(beam_function(index, s)), xi, order, h=1e-3)
            exact = float(beam_function(index, xi, order))
            assert fd == pytest.approx(exact, rel=1e-4, abs=1e-4 * (1 + abs(exact)))


def test_beam_functions_are_orthonormal_by_quadrature():
    idx = [1, 2, 3, 4, 5, 6]
    for i in idx:
        for j in idx:
            val, _ = quad(lambda s: float(beam_function(i, s) * beam_function(j, s)), 0, 1,
                          limit=200, epsabs=1e-12)
            assert val == pytest.approx(1.0 if i == j else 0.0, abs=1e-9)


def test_plate_modes_are_mass_orthogonal_over_the_plate(modes):
    a, b = PLATE.length_x, PLATE.length_y
    n = 60
    gx, wx = np.polynomial.legendre.leggauss(n)
    x = 0.5 * a * (gx + 1.0)
    y = 0.5 * b * (gx + 1.0)
    w2 = np.outer(0.5 * a * wx, 0.5 * b * wx)
    xx, yy = np.meshgrid(x, y, indexing='ij')
    phi = modes.shapes(xx, yy)
    mass = PLATE.density * PLATE.thickness * np.einsum('ij,ijp,ijq->pq', w2, phi, phi)
    assert mass == pytest.approx(np.eye(5) * modes.plate_mass, abs=1e-9)
    assert modes.plate_mass == pytest.approx(1.017, abs=1e-3)   # REFERENCE
    assert modes.mass == pytest.approx(np.full(5, modes.plate_mass))


def test_frequencies_follow_plate_theory(modes):
    p = PLATE
    d = p.youngs_modulus * p.thickness ** 3 / (12.0 * (1.0 - p.poisson_ratio ** 2))
    rho_h = p.density * p.thickness
    a, b = p.length_x, p.length_y
    f = modes.modal_frequencies
    assert modes.modes == SEED_MODES
    assert f[:3] == pytest.approx([0.0, 0.0, 0.0], abs=1e-9)
    # twist w = 3 (1 - 2x/a)(1 - 2y/b): only w_xy = 12/(ab) strains, so
    # U = D (1 - nu) int w_xy^2 = 144 D (1 - nu)/(ab) per unit W^2 and K = 2U
    k_twist = 288.0 * d * (1.0 - p.poisson_ratio) / (a * b)
    f_twist = math.sqrt(k_twist / (rho_h * a * b)) / (2.0 * math.pi)
    assert f[3] == pytest.approx(f_twist, rel=1e-9)
    # eq. 14: beam bending along y
    lam = 4.730040744862704
    f_bend = lam ** 2 / (2.0 * math.pi * b ** 2) * math.sqrt(d / rho_h)
    assert f[4] == pytest.approx(f_bend, rel=1e-9)
    # the REFERENCE values: 1.97 Hz and 4.14 Hz for 0.27 mm
    assert f[3] == pytest.approx(1.97, abs=0.01)
    assert f[4] == pytest.approx(4.14, abs=0.01)
    # the stiffness matrix is diagonal for this basis; frequencies match eigenvalues
    assert np.count_nonzero(modes.stiffness - np.diag(np.diag(modes.stiffness))) == 0
    assert np.sort(modes.frequencies) == pytest.approx(np.sort(f), rel=1e-9)


def test_frequency_scales_with_thickness_as_plate_theory_says():
    f1 = PlateModes(PLATE).modal_frequencies[4]
    thick = PlateParams(thickness=2 * PLATE.thickness)
    # f ~ sqrt(D / rho h) ~ h
    assert PlateModes(thick).modal_frequencies[4] == pytest.approx(2 * f1, rel=1e-9)


def test_x_bending_mode_gets_its_beam_frequency():
    modes = PlateModes(PLATE, [(3, 1)])
    p = PLATE
    d = p.youngs_modulus * p.thickness ** 3 / (12.0 * (1.0 - p.poisson_ratio ** 2))
    f = 4.730040744862704 ** 2 / (2 * math.pi * p.length_x ** 2) * math.sqrt(
        d / (p.density * p.thickness))
    assert modes.modal_frequencies[0] == pytest.approx(f, rel=1e-9)


def test_static_force_split_matches_rigid_body_statics(modes):
    pts = np.array(UNITS.points)
    phi = modes.matrix(pts)
    mg = modes.plate_mass * PLATE.gravity
    force = np.linalg.solve(phi.T, modes.gravity_load(PLATE.gravity))
    assert phi.T @ force == pytest.approx([mg, 0, 0, 0, 0], abs=1e-12)
    # vertical equilibrium and moments about the plate centre (rigid statics)
    assert force.sum() == pytest.approx(mg, rel=1e-12)
    assert force @ (pts[:, 0] - PLATE.length_x / 2) == pytest.approx(0.0, abs=1e-12)
    assert force @ (pts[:, 1] - PLATE.length_y / 2) == pytest.approx(0.0, abs=1e-12)
    # REFERENCE: corners about 1.59 N, centre about 3.64 N
    assert force[:4] == pytest.approx(np.full(4, 1.59), abs=0.01)
    assert force[4] == pytest.approx(3.64, abs=0.01)


def test_bad_requests_are_refused(modes):
    with pytest.raises(ModalError):
        beam_function(0, 0.5)
    with pytest.raises(ModalError):
        beam_function(3, 0.5, deriv=5)
    with pytest.raises(ModalError):
        modes.shapes(1.0, 0.1)
    with pytest.raises(ModalError):
        PlateModes(PLATE, [])

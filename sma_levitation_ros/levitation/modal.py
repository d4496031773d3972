# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Modal basis of the levitated plate (docs/plate_model.md, seed eqs. 6-14).

The plate deflection ``w(x, y, t) = sum_i phi_i(x, y) W_i(t)`` (positive downward, i.e.
opening the magnet gaps) is expanded in products of beam functions ``X_j(x) Y_k(y)``:

- ``j = 1``: translation, ``1``;
- ``j = 2``: rotation, ``sqrt(3) (1 - 2 xi)`` with ``xi = x / a``;
- ``j >= 3``: the free-free beam function of root ``lambda_{j-2}`` of
  ``cosh(l) cos(l) = 1``: ``cosh(l xi) + cos(l xi) - s (sinh(l xi) + sin(l xi))``,
  ``s = (cosh l - cos l) / (sinh l - sin l)``.

Every function has mean square 1 over the span, so the modal masses are all the plate
mass. The seed's five modes are heave ``X1 Y1``, pitch ``X2 Y1``, roll ``X1 Y2``, twist
``X2 Y2`` and the first bending mode ``X1 Y3`` (:data:`SEED_MODES`). Modal stiffnesses
come from the Kirchhoff plate strain energy (Rayleigh-Ritz), so the twist of two rigid
functions has its own stiffness ``D (1 - nu)`` term, and bending gives eq. 14.
"""

from __future__ import annotations

import functools
import math
from typing import Sequence

import numpy as np

from scipy.optimize import brentq

from .params import PlateParams

__all__ = ['SEED_MODES', 'ModalError', 'free_free_roots', 'beam_function',
           'clamped_function', 'axis_integrals', 'kirchhoff_stiffness', 'PlateModes']

#: (x-function index, y-function index) of the seed's five modes, in seed order
SEED_MODES: tuple[tuple[int, int], ...] = ((1, 1), (2, 1), (1, 2), (2, 2), (1, 3))

#: Gauss-Legendre points per span for the energy integrals (exact far beyond need)
_QUADRATURE_POINTS = 96


@functools.lru_cache(maxsize=4)
def _gauss_legendre(count: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre points and weights on [-1, 1] (cached: an eigenproblem each)."""
    x, w = np.polynomial.legendre.leggauss(count)
    x.flags.writeable = False
    w.flags.writeable = False
    return x, w


class ModalError(ValueError):
    """Invalid mode index, derivative order or point; the message names it."""


def free_free_roots(count: int) -> np.ndarray:
    """
    First ``count`` positive roots of ``cosh(l) cos(l) = 1`` (the zero root excluded).

    Solved as ``cos(l) - 1/cosh(l) = 0`` (well scaled) by bracketing each root between
    ``k pi`` and ``(k + 1) pi``, where ``cos`` changes sign exactly once.

    :return: shape (count,), ascending: 4.7300, 7.8532, 10.9956, ...
    """
    if count < 0:
        raise ModalError(f'count={count} must be >= 0')

    return np.array([_root(k) for k in range(count)], dtype=float)


@functools.lru_cache(maxsize=None)
def _root(k: int) -> float:
    """Root k (0-based) of ``cos(l) - 1/cosh(l)`` in ((k + 1) pi, (k + 2) pi)."""
    def g(lam: float) -> float:
        return math.cos(lam) - 1.0 / math.cosh(lam)

    return float(brentq(g, (k + 1) * math.pi, (k + 2) * math.pi, xtol=1e-15, rtol=1e-15))


def _elastic(lam: float, xi: np.ndarray, deriv: int, trig_sign: float = 1.0) -> np.ndarray:
    """
    d^deriv/dxi^deriv of the free-free (``trig_sign`` +1) or clamped-clamped (-1) function.

    Both are ``(cosh u - s sinh u) +- (cos u - s sin u)``, ``u = lam xi``, with the same
    roots and ``s``. ``cosh - s sinh`` is evaluated as ``((1+s) e^-u + (1-s) e^u) / 2``
    with ``1 - s`` computed without cancellation, so high roots stay accurate.
    """
    u = lam * xi
    denom = math.sinh(lam) - math.sin(lam)
    s = (math.cosh(lam) - math.cos(lam)) / denom
    one_minus_s = (-math.exp(-lam) - math.sin(lam) + math.cos(lam)) / denom
    em, ep = np.exp(-u), np.exp(u)
    # hyperbolic part: cosh(u) - s sinh(u) and its derivatives (sign of e^-u alternates)
    sign = -1.0 if deriv % 2 else 1.0
    hyper = 0.5 * (sign * (1.0 + s) * em + one_minus_s * ep)
    # trigonometric part: cos(u) - s sin(u), derivative k shifts the phase by k pi/2
    shift = deriv * math.pi / 2.0
    trig = np.cos(u + shift) - s * np.sin(u + shift)
    return lam ** deriv * (hyper + trig_sign * trig)


def beam_function(index: int, xi: np.ndarray | float, deriv: int = 0) -> np.ndarray:
    """
    Beam function ``index`` (1, 2 rigid; >= 3 elastic) at ``xi`` in [0, 1].

    :param index: 1 translation, 2 rotation, ``j >= 3`` free-free root ``j - 2``.
    :param xi: normalised coordinate(s), any shape.
    :param deriv: derivative order with respect to ``xi`` (0..4).

    :return: values, shape of ``xi`` (dimensionless; divide by span^deriv for 1/m^deriv).
    """
    if deriv < 0 or deriv > 4:
        raise ModalError(f'deriv={deriv} must be in 0..4')
    xi = np.asarray(xi, dtype=float)
    if index == 1:
        return np.ones_like(xi) if deriv == 0 else np.zeros_like(xi)
    if index == 2:
        root3 = math.sqrt(3.0)
        if deriv == 0:
            return root3 * (1.0 - 2.0 * xi)
        return np.full_like(xi, -2.0 * root3) if deriv == 1 else np.zeros_like(xi)
    if index < 1:
        raise ModalError(f'beam function index {index} must be >= 1')
    lam = float(free_free_roots(index - 2)[-1])
    return _elastic(lam, xi, deriv)


def clamped_function(index: int, xi: np.ndarray | float, deriv: int = 0) -> np.ndarray:
    """
    Clamped-clamped beam function ``index`` (>= 1) at ``xi`` in [0, 1].

    ``cosh(l xi) - cos(l xi) - s (sinh(l xi) - sin(l xi))`` with root ``l`` of
    ``cosh(l) cos(l) = 1`` and the free-free ``s``: it and its slope vanish at both ends,
    mean square 1. The stress-function basis of :mod:`.shell` (free edges carry no
    membrane traction).

    :param deriv: derivative order with respect to ``xi`` (0..4).
    :return: values, shape of ``xi`` (divide by span^deriv for 1/m^deriv).
    """
    if deriv < 0 or deriv > 4:
        raise ModalError(f'deriv={deriv} must be in 0..4')
    if index < 1:
        raise ModalError(f'clamped function index {index} must be >= 1')
    lam = float(free_free_roots(index)[-1])
    return _elastic(lam, np.asarray(xi, dtype=float), deriv, trig_sign=-1.0)


def axis_integrals(tables: Sequence[np.ndarray], weights: np.ndarray
                   ) -> dict[tuple[int, int], np.ndarray]:
    """
    Integrals along one axis of products of function derivatives.

    :param tables: ``tables[d]`` the derivative d (0..2) of every function at the
        quadrature points, shape (points, functions), in physical units.
    :param weights: quadrature weights (m), shape (points,).
    :return: ``{(d, k): I}`` with ``I[i, j] = int f_i^(d) f_j^(k)``, each (functions,
        functions).
    """
    return {(d, k): tables[d].T @ (weights[:, None] * tables[k])
            for d in range(3) for k in range(3)}


def kirchhoff_stiffness(ix: dict[tuple[int, int], np.ndarray],
                        iy: dict[tuple[int, int], np.ndarray], d: float, nu: float
                        ) -> np.ndarray:
    """
    Kirchhoff bending stiffness of the products ``X_i Y_j`` (order ``i * ny + j``).

    ``K = D int (w,xx^2 + w,yy^2 + 2 nu w,xx w,yy + 2 (1 - nu) w,xy^2)`` as second
    derivatives of the strain energy, from the :func:`axis_integrals` of both axes (N/m);
    round-off below 1e-12 of the largest entry is dropped (the rigid functions' exact
    zeros stay zero).
    """
    k = d * (np.kron(ix[2, 2], iy[0, 0]) + np.kron(ix[0, 0], iy[2, 2])
             + nu * (np.kron(ix[2, 0], iy[0, 2]) + np.kron(ix[0, 2], iy[2, 0]))
             + 2.0 * (1.0 - nu) * np.kron(ix[1, 1], iy[1, 1]))
    k = 0.5 * (k + k.T)
    k[np.abs(k) < 1e-12 * max(float(np.abs(k).max()), 1e-300)] = 0.0
    return k


class PlateModes:
    """
    The plate's modal basis: shapes, masses, stiffnesses and frequencies.

    :ivar modes: (x index, y index) per mode, length M.
    :ivar mass: modal masses, shape (M,) (kg; all equal to the plate mass).
    :ivar stiffness: modal stiffness matrix from the plate strain energy, shape (M, M)
        (N/m; diagonal for the seed's modes).
    :ivar flexural_rigidity: D = E h^3 / (12 (1 - nu^2)) (N m).
    """

    def __init__(self, plate: PlateParams,
                 modes: Sequence[tuple[int, int]] = SEED_MODES) -> None:
        """Build the basis for ``plate`` with the given (x, y) function indices."""
        if not modes:
            raise ModalError('at least one mode is needed')
        for jx, jy in modes:
            if jx < 1 or jy < 1:
                raise ModalError(f'mode ({jx}, {jy}): indices must be >= 1')
        self.plate = plate
        self.modes = tuple((int(jx), int(jy)) for jx, jy in modes)
        a, b, h = plate.length_x, plate.length_y, plate.thickness
        nu = plate.poisson_ratio
        self.flexural_rigidity = plate.youngs_modulus * h ** 3 / (12.0 * (1.0 - nu ** 2))
        self.surface_density = plate.density * h
        self.plate_mass = self.surface_density * a * b
        gx, wx = _gauss_legendre(_QUADRATURE_POINTS)
        xi = 0.5 * (gx + 1.0)
        xs = sorted({m[0] for m in self.modes})
        ys = sorted({m[1] for m in self.modes})
        ix = axis_integrals([np.stack([beam_function(j, xi, d) / a ** d for j in xs], -1)
                             for d in range(3)], 0.5 * a * wx)
        iy = axis_integrals([np.stack([beam_function(j, xi, d) / b ** d for j in ys], -1)
                             for d in range(3)], 0.5 * b * wx)
        pick = [xs.index(jx) * len(ys) + ys.index(jy) for jx, jy in self.modes]
        sel = np.ix_(pick, pick)
        self.mass_matrix = self.surface_density * np.kron(ix[0, 0], iy[0, 0])[sel]
        self.mass = np.diag(self.mass_matrix).copy()
        self.stiffness = kirchhoff_stiffness(ix, iy, self.flexural_rigidity, nu)[sel]

    @property
    def count(self) -> int:
        """Return the number of modes M."""
        return len(self.modes)

    @property
    def frequencies(self) -> np.ndarray:
        """Free (unsupported) natural frequencies, shape (M,) (Hz; 0 for rigid modes)."""
        lam = np.linalg.eigvals(np.linalg.solve(self.mass_matrix, self.stiffness))
        lam = np.sort(np.clip(lam.real, 0.0, None))
        return np.sqrt(lam) / (2.0 * math.pi)

    @property
    def modal_frequencies(self) -> np.ndarray:
        """sqrt(K_ii / M_ii) / 2 pi per mode, in basis order, shape (M,) (Hz)."""
        return np.sqrt(np.diag(self.stiffness) / self.mass) / (2.0 * math.pi)

    def is_elastic(self) -> np.ndarray:
        """Boolean mask, shape (M,): the mode stores strain energy (K_ii > 0)."""
        return np.diag(self.stiffness) > 0.0

    def shapes(self, x: np.ndarray | float, y: np.ndarray | float,
               deriv: tuple[int, int] = (0, 0)) -> np.ndarray:
        """
        Evaluate every mode (or a derivative of it) at the given points.

        :param x: x coordinates (m), broadcastable with ``y``, inside the plate.
        :param y: y coordinates (m), broadcastable with ``x``, inside the plate.
        :param deriv: derivative orders (d/dx, d/dy).

        :return: shape (..., M); unit 1/m^(dx + dy).
        """
        a, b = self.plate.length_x, self.plate.length_y
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        if np.any((x < 0.0) | (x > a) | (y < 0.0) | (y > b)):
            raise ModalError(f'points must lie on the plate [0, {a:g}] x [0, {b:g}] m')
        dx, dy = deriv
        out = [beam_function(jx, x / a, dx) * beam_function(jy, y / b, dy)
               / (a ** dx * b ** dy) for jx, jy in self.modes]
        return np.stack(np.broadcast_arrays(*out), axis=-1)

    def matrix(self, points: np.ndarray) -> np.ndarray:
        """Phi: mode shapes at points, shape (P, M) for ``points`` of shape (P, 2) (m)."""
        pts = np.asarray(points, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 2:
            raise ModalError(f'points must have shape (P, 2), got {pts.shape}')
        return self.shapes(pts[:, 0], pts[:, 1])

    def gravity_load(self, gravity: float) -> np.ndarray:
        """Modal load of the plate's weight, shape (M,) (N): rho h g times each mean."""
        # every function but the translation is orthogonal to 1: zero mean
        q = np.zeros(self.count)
        for p, (jx, jy) in enumerate(self.modes):
            if jx == 1 and jy == 1:
                q[p] = self.plate_mass * gravity
        return q

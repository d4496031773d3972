# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
A plate whose bend stiffens it: the von Karman plate about its bent equilibrium.

Deflection (positive downward) ``w = sum_p q_p X_i(x) Y_j(y)`` over the beam functions of
:mod:`.modal`, ``i = 1..modes_x``, ``j = 1..modes_y`` (the seed's five are among them).
The membrane field is an Airy stress function ``F = sum_k c_k P_a(x) Q_b(y)`` in
clamped-clamped beam functions, so ``F = dF/dn = 0`` on the edges: free edges carry no
membrane traction (``N_xx = F,yy``, ``N_yy = F,xx``, ``N_xy = -F,xy``).

Energy (the derivation is in docs/plate_shell.md)::

    U(q) = 1/2 q' K_b q + 1/2 g(q)' G^-1 g(q)
    g_k  = int psi_k (w,xx w,yy - w,xy^2) dA          (Gaussian curvature of w)
    G_kl = 1/(E h) int lap psi_k lap psi_l dA

``K_b`` is the Kirchhoff bending stiffness; the second term is the membrane energy of
the stretching the deflection forces (compatibility ``lap^2 F / (E h) = -(w,xx w,yy -
w,xy^2)`` solved by Galerkin; the Poisson term integrates to zero for these ``F``). A
developable deflection (a cylinder, a linear twist-free shape) costs no membrane energy;
bending across a bend does.

The equilibrium (:func:`held_equilibrium`) minimises ``U - gravity work`` with the plate
held at the five units; linearised about it the stiffness is :meth:`ShellPlate.evaluate`'s
tangent ``K_b + J' G^-1 J + H``: ``J`` couples the bend's curvature with the increment's
(``w0,xx w,yy + w0,yy w,xx - 2 w0,xy w,xy``, the shallow-shell / Marguerre coupling),
``H`` is the geometric stiffness of the static membrane stresses.
:class:`ShellPlateModel` turns that into the simulator's plant: the bent free plate's
modes up to a frequency, the five magnets at the bent equilibrium.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
import functools
import math
from typing import Protocol, Sequence

import numpy as np
from scipy.linalg import cho_factor, cho_solve, eigh, null_space, solve_triangular
from scipy.optimize import minimize

from .modal import (axis_integrals, beam_function, clamped_function, kirchhoff_stiffness,
                    ModalError, SEED_MODES)
from .model import (magnet_operating_point, ModalPlant, ModelError, N_UNITS, OUTER_UNITS,
                    PlateModel)
from .params import DisturbanceParams, MagnetParams, PlantModelParams, PlateParams, UnitsParams

__all__ = ['Family', 'FreeBeams', 'ClampedBeams', 'ShellPlate', 'ShellState', 'Held',
           'held_equilibrium', 'ShellPlateModel', 'STRESS_EXTRA']

#: stress functions per direction beyond the deflection functions
STRESS_EXTRA = 2
#: rigid-body functions (x index, y index): heave, pitch, roll
RIGID = ((1, 1), (2, 1), (1, 2))


class Family(Protocol):
    """A 1-D function family on [0, 1]: ``values(xi, deriv)`` has shape (len(xi), count)."""

    @property
    def count(self) -> int:
        """Return the number of functions."""

    def values(self, xi: np.ndarray, deriv: int) -> np.ndarray:
        """Return d^deriv/dxi^deriv of every function at ``xi``, shape (len(xi), count)."""


@dataclass(frozen=True)
class FreeBeams:
    """Free-free beam functions of :func:`.modal.beam_function` with these indices."""

    indices: tuple[int, ...]

    @staticmethod
    def function(index: int, xi: np.ndarray, deriv: int) -> np.ndarray:
        """Return derivative ``deriv`` of the function ``index`` at ``xi``."""
        return beam_function(index, xi, deriv)

    @property
    def count(self) -> int:
        """Return the number of functions."""
        return len(self.indices)

    def values(self, xi: np.ndarray, deriv: int) -> np.ndarray:
        """Return the functions' derivative ``deriv`` at ``xi``, shape (len(xi), count)."""
        return np.stack([self.function(i, xi, deriv) for i in self.indices], axis=-1)


@dataclass(frozen=True)
class ClampedBeams(FreeBeams):
    """Clamped-clamped beam functions of :func:`.modal.clamped_function` (these indices)."""

    @staticmethod
    def function(index: int, xi: np.ndarray, deriv: int) -> np.ndarray:
        """Return derivative ``deriv`` of the function ``index`` at ``xi``."""
        return clamped_function(index, xi, deriv)


@dataclass(frozen=True)
class ShellState:
    """Energy (J), gradient (N, shape (N,)) and tangent stiffness (N/m, (N, N)) at q."""

    energy: float
    gradient: np.ndarray
    stiffness: np.ndarray | None


class ShellPlate:
    """
    The plate's deflection basis, bending and membrane energies and their derivatives.

    :param plate: geometry and material.
    :param wx: deflection functions along x; ``wy`` along y (products ``X_i Y_j``).
    :param fx: stress functions along x; ``fy`` along y (``None``: no membrane field,
        the linear Kirchhoff plate).
    :param quadrature: Gauss-Legendre points per direction (default: enough for the
        highest functions, 4 per function plus 8).

    Coordinates ``q`` are ordered ``i * ny + j``. Integrals are by tensor Gauss-Legendre
    quadrature, separable where the integrand is.
    """

    def __init__(self, plate: PlateParams, wx: Family, wy: Family,
                 fx: Family | None = None, fy: Family | None = None,
                 quadrature: int | None = None) -> None:
        """Tabulate the functions at the quadrature points; bending and mass matrices."""
        if (fx is None) != (fy is None):
            raise ModalError('give both stress-function families or neither')
        self.plate = plate
        a, b, h = plate.length_x, plate.length_y, plate.thickness
        self.a, self.b = a, b
        e, nu = plate.youngs_modulus, plate.poisson_ratio
        self.flexural_rigidity = e * h ** 3 / (12.0 * (1.0 - nu ** 2))
        self.membrane_rigidity = e * h
        self.surface_density = plate.density * h
        self.wx, self.wy, self.fx, self.fy = wx, wy, fx, fy
        self.nx, self.ny = wx.count, wy.count
        counts = [self.nx, self.ny] + ([fx.count, fy.count] if fx and fy else [])
        points = quadrature if quadrature is not None else 4 * max(counts) + 8
        g, wq = np.polynomial.legendre.leggauss(points)
        xi = 0.5 * (g + 1.0)
        self.xi = xi
        self.weights_x, self.weights_y = 0.5 * a * wq, 0.5 * b * wq
        self.grid_x, self.grid_y = a * xi, b * xi
        self._w2 = np.outer(self.weights_x, self.weights_y)
        # tables (points, functions) of derivatives 0..2 in physical units
        self.X = [wx.values(xi, d) / a ** d for d in range(3)]
        self.Y = [wy.values(xi, d) / b ** d for d in range(3)]
        ix = axis_integrals(self.X, self.weights_x)
        iy = axis_integrals(self.Y, self.weights_y)
        self.bending_stiffness = kirchhoff_stiffness(ix, iy, self.flexural_rigidity, nu)
        mass = self.surface_density * np.kron(ix[0, 0], iy[0, 0])
        mass[np.abs(mass) < 1e-12 * float(np.abs(mass).max())] = 0.0
        self.mass_matrix = 0.5 * (mass + mass.T)
        self.count = self.nx * self.ny
        self.index = [(i, j) for i in range(self.nx) for j in range(self.ny)]
        self.gravity_load = (plate.density * h * plate.gravity
                             * np.kron(self.weights_x @ self.X[0], self.weights_y @ self.Y[0]))
        self.membrane = fx is not None and fy is not None
        if fx is not None and fy is not None:
            self.P = [fx.values(xi, d) / a ** d for d in range(3)]
            self.Q = [fy.values(xi, d) / b ** d for d in range(3)]
            jx = axis_integrals(self.P, self.weights_x)
            jy = axis_integrals(self.Q, self.weights_y)
            gm = (np.kron(jx[2, 2], jy[0, 0]) + np.kron(jx[0, 0], jy[2, 2])
                  + np.kron(jx[2, 0], jy[0, 2]) + np.kron(jx[0, 2], jy[2, 0]))
            gm = 0.5 * (gm + gm.T) / self.membrane_rigidity
            self.compliance = gm
            self._chol = cho_factor(gm, lower=True)
            self.stress_count = fx.count * fy.count

    # ------------------------------------------------------------ fields

    def shapes(self, x: np.ndarray | float, y: np.ndarray | float,
               deriv: tuple[int, int] = (0, 0)) -> np.ndarray:
        """Every basis function (or a derivative) at points ``(x, y)`` (m), shape (P, N)."""
        x = np.atleast_1d(np.asarray(x, dtype=float))
        y = np.atleast_1d(np.asarray(y, dtype=float))
        if np.any((x < 0.0) | (x > self.a) | (y < 0.0) | (y > self.b)):
            raise ModalError(f'points must lie on the plate [0, {self.a:g}] x [0, {self.b:g}] m')
        x, y = np.broadcast_arrays(x, y)
        fx = self.wx.values(x / self.a, deriv[0]) / self.a ** deriv[0]
        fy = self.wy.values(y / self.b, deriv[1]) / self.b ** deriv[1]
        return (fx[:, :, None] * fy[:, None, :]).reshape(x.size, self.count)

    def curvatures(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return ``(w,xx, w,yy, w,xy)`` of ``q`` on the quadrature grid (1/m, each (G, G))."""
        c = np.asarray(q, dtype=float).reshape(self.nx, self.ny)
        x, y = self.X, self.Y
        return x[2] @ c @ y[0].T, x[0] @ c @ y[2].T, x[1] @ c @ y[1].T

    def _stress(self, curv: tuple[np.ndarray, np.ndarray, np.ndarray]
                ) -> tuple[np.ndarray, np.ndarray]:
        """``g`` (Gaussian curvature against each stress function) and ``s = G^-1 g``."""
        wxx, wyy, wxy = curv
        g = (self.P[0].T @ (self._w2 * (wxx * wyy - wxy ** 2)) @ self.Q[0]).ravel()
        return g, cho_solve(self._chol, g)

    def coupling(self, curv: tuple[np.ndarray, np.ndarray, np.ndarray]) -> np.ndarray:
        """
        Return ``J``, shape (stress functions, N): the increment's stretching about a shape.

        ``J_kp = int psi_k (w0,xx phi_p,yy + w0,yy phi_p,xx - 2 w0,xy phi_p,xy) dA`` for
        the curvatures ``curv`` of the shape ``w0`` on the grid (:meth:`curvatures`, or
        any shape's), the derivative of ``g`` at ``w0``.
        """
        wxx, wyy, wxy = curv
        p0, q0, x, y = self.P[0], self.Q[0], self.X, self.Y

        def term(field: np.ndarray, dx: int, dy: int) -> np.ndarray:
            t = np.einsum('ia,ic,ij->acj', p0, x[dx], self._w2 * field, optimize=True)
            return np.einsum('acj,jb,jd->abcd', t, q0, y[dy], optimize=True)

        j = term(wxx, 0, 2) + term(wyy, 2, 0) - 2.0 * term(wxy, 1, 1)
        return j.reshape(self.stress_count, self.count)

    def geometric(self, s: np.ndarray) -> np.ndarray:
        """
        Return the geometric stiffness of the membrane stresses, shape (N, N) (N/m).

        ``s = G^-1 g`` (the stress function is ``F = -sum s_k psi_k``).
        """
        fh = self.P[0] @ np.asarray(s).reshape(self.P[0].shape[1], -1) @ self.Q[0].T
        w = self._w2 * fh
        x, y, n = self.X, self.Y, self.count

        def term(dx1: int, dy1: int, dx2: int, dy2: int) -> np.ndarray:
            t = np.einsum('ia,ic,ij->acj', x[dx1], x[dx2], w, optimize=True)
            return np.einsum('acj,jb,jd->abcd', t, y[dy1], y[dy2], optimize=True).reshape(n, n)

        hm = term(2, 0, 0, 2) + term(0, 2, 2, 0) - 2.0 * term(1, 1, 1, 1)
        return 0.5 * (hm + hm.T)

    def membrane_stiffness(self, curv: tuple[np.ndarray, np.ndarray, np.ndarray]
                           ) -> np.ndarray:
        """``J' G^-1 J`` about a shape of curvatures ``curv`` (N/m, (N, N)): no pre-stress."""
        lj = solve_triangular(self._chol[0], self.coupling(curv), lower=True)
        return lj.T @ lj

    def evaluate(self, q: np.ndarray, stiffness: bool = True) -> ShellState:
        """
        Return the strain energy at ``q`` (m), its gradient and (if asked) its Hessian.

        The Hessian is the tangent stiffness ``K_b + J' G^-1 J + H`` (:meth:`coupling`,
        :meth:`geometric`); without a membrane field, ``K_b``.
        """
        q = np.asarray(q, dtype=float)
        kq = self.bending_stiffness @ q
        if not self.membrane:
            return ShellState(0.5 * float(q @ kq), kq,
                              self.bending_stiffness.copy() if stiffness else None)
        curv = self.curvatures(q)
        g, s = self._stress(curv)
        j = self.coupling(curv)
        energy = 0.5 * float(q @ kq) + 0.5 * float(g @ s)
        grad = kq + j.T @ s
        if not stiffness:
            return ShellState(energy, grad, None)
        lj = solve_triangular(self._chol[0], j, lower=True)
        return ShellState(energy, grad,
                          self.bending_stiffness + lj.T @ lj + self.geometric(s))

    def membrane_forces(self, q: np.ndarray, x: np.ndarray | float, y: np.ndarray | float
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return ``(N_xx, N_yy, N_xy)`` (N/m) of the deflection ``q`` at points ``(x, y)``."""
        if not self.membrane or self.fx is None or self.fy is None:
            z = np.zeros(np.broadcast(np.atleast_1d(x), np.atleast_1d(y)).shape)
            return z, z.copy(), z.copy()
        _, s = self._stress(self.curvatures(q))
        c = -s.reshape(self.fx.count, self.fy.count)
        x = np.atleast_1d(np.asarray(x, dtype=float))
        y = np.atleast_1d(np.asarray(y, dtype=float))
        x, y = np.broadcast_arrays(x, y)

        def f(dx: int, dy: int) -> np.ndarray:
            assert self.fx is not None and self.fy is not None
            px = self.fx.values(x / self.a, dx) / self.a ** dx
            py = self.fy.values(y / self.b, dy) / self.b ** dy
            return np.einsum('pa,ab,pb->p', px, c, py)

        return f(0, 2), f(2, 0), -f(1, 1)


@dataclass(frozen=True)
class Held:
    """
    The plate held at points under its weight (:func:`held_equilibrium`).

    :ivar q: deflection coordinates (m), shape (N,).
    :ivar reactions: upward vertical force of each holding point (N), shape (P,).
    :ivar residual: largest equilibrium residual (N) after the reactions.
    :ivar held_stiffness: smallest eigenvalue of the tangent stiffness with the points held
        (N/m): negative means the plate would buckle away from this shape.
    :ivar iterations: minimiser iterations.
    :ivar stiffness: tangent stiffness at ``q`` (N/m), shape (N, N).
    :ivar buckled: the symmetric shape was unstable held and the plate took another.
    """

    q: np.ndarray
    reactions: np.ndarray
    residual: float
    held_stiffness: float
    iterations: int
    stiffness: np.ndarray
    buckled: bool = False


def held_equilibrium(plate: ShellPlate, points: np.ndarray, heights: np.ndarray, *,
                     start: np.ndarray | None = None,
                     symmetric: ShellPlate | None = None,
                     tolerance: float = 1e-9) -> Held:
    """
    Equilibrium of the plate held at ``points`` at ``heights`` (m, downward) under gravity.

    Minimises ``U(q) - gravity_load' q`` with ``w(points) = heights`` (trust region with
    the exact Hessian); the reactions are the Lagrange multipliers. With ``symmetric``
    (the same plate on the doubly symmetric functions only, a subset of ``plate``'s),
    the minimisation runs there first (a doubly symmetric layout and load keep a
    symmetric equilibrium); if that shape is unstable with the points held, the plate
    buckles: the minimisation continues in the full basis from the shape pushed 1 mm
    along the unstable direction (sign fixed: largest component positive), to the
    nearest stable shape.

    :param start: initial coordinates in ``plate``'s basis (satisfying the constraints or
        not); default zero.
    :raises ModelError: the minimiser fails to converge.
    """
    q, iterations = _minimise(plate, symmetric, points, heights, start, tolerance)
    held = _held(plate, points, q, iterations)
    if held.held_stiffness <= 0.0 and symmetric is not None:
        phi = plate.shapes(points[:, 0], points[:, 1])
        free = null_space(phi)
        lam, vec = np.linalg.eigh(free.T @ held.stiffness @ free)
        v = free @ vec[:, 0]
        v *= math.copysign(1.0, v[int(np.argmax(np.abs(v)))])
        grid = plate.X[0] @ v.reshape(plate.nx, plate.ny) @ plate.Y[0].T
        v *= 1e-3 / float(np.max(np.abs(grid)))
        q, more = _minimise(plate, None, points, heights, q + v, tolerance)
        held = dataclasses.replace(_held(plate, points, q, iterations + more), buckled=True)
    return held


def _minimise(plate: ShellPlate, symmetric: ShellPlate | None, points: np.ndarray,
              heights: np.ndarray, start: np.ndarray | None, tolerance: float
              ) -> tuple[np.ndarray, int]:
    """Constrained energy minimum in ``symmetric``'s basis (or ``plate``'s), embedded."""
    sub = symmetric if symmetric is not None else plate
    embed = _embedding(plate, sub)
    phi = sub.shapes(points[:, 0], points[:, 1])
    particular = np.linalg.lstsq(phi, heights, rcond=None)[0]
    free = null_space(phi)
    y0 = np.zeros(free.shape[1])
    if start is not None:
        y0 = free.T @ (np.asarray(start, dtype=float)[embed] - particular)
    load = sub.gravity_load
    cache: dict[bytes, ShellState] = {}

    def state(y: np.ndarray) -> ShellState:
        key = y.tobytes()
        if key not in cache:
            cache.clear()
            cache[key] = sub.evaluate(particular + free @ y)
        return cache[key]

    def hessian(y: np.ndarray) -> np.ndarray:
        k = state(y).stiffness
        assert k is not None
        return free.T @ k @ free

    def gradient(y: np.ndarray) -> np.ndarray:
        return free.T @ (state(y).gradient - load)

    weight = float(np.sum(np.abs(load)))
    res = minimize(lambda y: state(y).energy - float(load @ (particular + free @ y)), y0,
                   jac=gradient, hess=hessian, method='trust-exact',
                   options={'gtol': tolerance * weight, 'maxiter': 2000})
    y = res.x
    for _ in range(8):          # Newton's quadratic convergence polishes the minimum
        g = gradient(y)
        if not np.max(np.abs(g)) > 1e-13 * weight:
            break
        step = np.linalg.solve(hessian(y), g)
        if not np.max(np.abs(gradient(y - step))) < np.max(np.abs(g)):
            break
        y = y - step
    q = np.zeros(plate.count)
    q[embed] = particular + free @ y
    return q, int(res.nit)


def _held(plate: ShellPlate, points: np.ndarray, q: np.ndarray, iterations: int) -> Held:
    """Reactions, residual and held stability of the shape ``q``."""
    full = plate.evaluate(q)
    assert full.stiffness is not None
    phi = plate.shapes(points[:, 0], points[:, 1])
    force = full.gradient - plate.gravity_load            # = -phi' reactions
    reactions = np.linalg.lstsq(phi.T, -force, rcond=None)[0]
    residual = float(np.max(np.abs(force + phi.T @ reactions)))
    weight = float(np.sum(np.abs(plate.gravity_load)))
    if not residual < 1e-6 * max(weight, 1.0):
        raise ModelError(f'the plate held at the units did not converge to an equilibrium '
                         f'(residual {residual:.3g} N after {iterations} iterations)')
    free = null_space(phi)
    k_held = float(np.linalg.eigvalsh(free.T @ full.stiffness @ free).min())
    return Held(q, reactions, residual, k_held, iterations, full.stiffness)


def _embedding(plate: ShellPlate, sub: ShellPlate) -> list[int]:
    """Positions in ``plate``'s coordinates of ``sub``'s basis functions (same families)."""
    if sub is plate:
        return list(range(plate.count))
    xs, ys = _indices(plate.wx), _indices(plate.wy)
    pos = {(i, j): p for p, (i, j) in enumerate((xs[a], ys[b]) for a, b in plate.index)}
    sx, sy = _indices(sub.wx), _indices(sub.wy)
    return [pos[(sx[a], sy[b])] for a, b in sub.index]


def _indices(family: Family) -> tuple[int, ...]:
    return tuple(getattr(family, 'indices'))


@functools.lru_cache(maxsize=8)
def _plates(plate: PlateParams, modes_x: int, modes_y: int, membrane: bool
            ) -> tuple[ShellPlate, ShellPlate]:
    """Return the full basis and its doubly symmetric part (cached: tables take a moment)."""
    def make(xs: Sequence[int], ys: Sequence[int], sx: Sequence[int], sy: Sequence[int]
             ) -> ShellPlate:
        return ShellPlate(plate, FreeBeams(tuple(xs)), FreeBeams(tuple(ys)),
                          ClampedBeams(tuple(sx)) if membrane else None,
                          ClampedBeams(tuple(sy)) if membrane else None,
                          quadrature=4 * max(modes_x, modes_y) + 4 * STRESS_EXTRA + 8)

    fx, fy = modes_x + STRESS_EXTRA, modes_y + STRESS_EXTRA
    full = make(range(1, modes_x + 1), range(1, modes_y + 1), range(1, fx + 1),
                range(1, fy + 1))
    odd = make(range(1, modes_x + 1, 2), range(1, modes_y + 1, 2), range(1, fx + 1, 2),
               range(1, fy + 1, 2))
    return full, odd


@functools.lru_cache(maxsize=64)
def _held_cached(plate: PlateParams, modes_x: int, modes_y: int, membrane: bool,
                 points: tuple[tuple[float, ...], ...], heights: tuple[float, ...],
                 start: tuple[float, ...], symmetric: bool) -> Held:
    """:func:`held_equilibrium` of the cached basis, cached by value (a second each)."""
    full, odd = _plates(plate, modes_x, modes_y, membrane)
    held = held_equilibrium(full, np.array(points), np.array(heights), start=np.array(start),
                            symmetric=odd if symmetric else None)
    for array in (held.q, held.reactions, held.stiffness):
        array.flags.writeable = False       # shared by every model built from it
    return held


def _doubly_symmetric(points: np.ndarray, values: np.ndarray, a: float, b: float) -> bool:
    """Tell whether the points (with their values) map onto themselves in both mirrors."""
    tol = 1e-9 * max(a, b)
    for mirror in ((-1.0, 1.0), (1.0, -1.0)):
        image = points.copy()
        if mirror[0] < 0:
            image[:, 0] = a - image[:, 0]
        else:
            image[:, 1] = b - image[:, 1]
        for p, v in zip(image, values):
            d = np.hypot(*(points - p).T)
            k = int(np.argmin(d))
            if d[k] > tol or abs(values[k] - v) > 1e-9 * (1.0 + float(np.abs(values).max())):
                return False
    return True


class ShellPlateModel(ModalPlant):
    """
    The simulator's plate: the bent von Karman plate held by the five magnet units.

    The units sit where the five-mode design model (:class:`.model.PlateModel`) puts the
    plate at the tilt: all at one height flat; tilted, the outer units raised by the design
    bend. The plate, held there under its weight, takes its own shape
    (:func:`held_equilibrium`); the reactions are the vertical components of the unit
    forces ``F_n cos theta_n`` (``F_n`` along the unit axis, as in the five-mode model,
    whose magnet constant ``k`` the units share). Linearised about that shape, the bent
    free plate's modes (tangent stiffness and mass) up to ``model.max_frequency`` are the
    dynamic coordinates, after the rigid heave, pitch and roll; each elastic mode gets
    ``plate.modal_damping``. Coordinates are about the equilibrium (``op.bend`` is zero).

    :param model: ``kind`` 'shell' (membrane field) or 'kirchhoff' (the same basis, a
        linear plate), the basis size and the frequency limit.

    :raises ModelError: past the natural deflection angle (from the design model), a unit
        that would have to push, a plate that buckles when held, or no convergence.
    """

    def __init__(self, plate: PlateParams, units: UnitsParams, magnet: MagnetParams,
                 disturbance: DisturbanceParams | None = None,
                 model: PlantModelParams | None = None) -> None:
        """Solve the held equilibrium and its free modes, then the magnets' operating point."""
        model = model if model is not None else PlantModelParams()
        if model.kind not in ('shell', 'kirchhoff'):
            raise ModelError(f"model.kind={model.kind!r}: ShellPlateModel is 'shell' or "
                             "'kirchhoff'")
        self.plate, self.units, self.magnet = plate, units, magnet
        self.params = model
        self.design = PlateModel(plate, units, magnet, disturbance)     # raises past 8.5 deg
        full, odd = _plates(plate, model.modes_x, model.modes_y, model.kind == 'shell')
        self.shell = full
        self.points = np.array(units.points, dtype=float)
        heights = self.design.op.deflection
        symmetric = _doubly_symmetric(self.points, heights, plate.length_x, plate.length_y)
        seed_bend = np.zeros(full.count)
        pos = {ij: p for p, ij in enumerate((i + 1, j + 1) for i, j in full.index)}
        for k, ij in enumerate(SEED_MODES):
            seed_bend[pos[ij]] = self.design.op.bend[k]
        self.held = _held_cached(plate, model.modes_x, model.modes_y, model.kind == 'shell',
                                 tuple(map(tuple, self.points)), tuple(heights),
                                 tuple(seed_bend), symmetric)
        if not self.held.held_stiffness > 0.0:
            raise ModelError(
                f'at tilt {math.degrees(magnet.tilt):.2f} deg the plate held at the units '
                f'buckles under its weight (held stiffness {self.held.held_stiffness:.3g} '
                'N/m): no stable equilibrium')
        cos_t = np.ones(N_UNITS)
        cos_t[list(OUTER_UNITS)] = math.cos(magnet.tilt)
        force = self.held.reactions / cos_t
        if np.any(force <= 0.0):
            n = int(np.argmin(force))
            raise ModelError(f'no equilibrium at tilt {math.degrees(magnet.tilt):.2f} deg: '
                             f'unit {n + 1} would need F0 = {force[n]:.3g} N in the '
                             f'{model.kind} plate')
        tangent = self.held.stiffness
        #: tangent stiffness of the held equilibrium in the full basis (N/m)
        self.tangent = tangent
        rigid = [pos[ij] for ij in RIGID]
        elastic = [p for p in range(full.count) if p not in rigid]
        mass = full.mass_matrix
        plate_mass = full.surface_density * plate.length_x * plate.length_y
        lam, vec = eigh(tangent[np.ix_(elastic, elastic)], mass[np.ix_(elastic, elastic)])
        #: every elastic mode of the bent free plate, signed (negative: unstable alone), Hz
        self.all_frequencies = np.sign(lam) * np.sqrt(np.abs(lam)) / (2.0 * math.pi)
        keep = np.flatnonzero(np.abs(self.all_frequencies) <= model.max_frequency)
        basis = np.zeros((full.count, len(RIGID) + keep.size))
        for c, p in enumerate(rigid):
            basis[p, c] = 1.0
        # mass-normalised eigenvectors scaled to modal mass = plate mass (mean square 1)
        basis[np.ix_(elastic, range(len(RIGID), basis.shape[1]))] = (
            vec[:, keep] * math.sqrt(plate_mass))
        self.basis = basis
        m = basis.shape[1]
        modal_k = np.r_[np.zeros(len(RIGID)), lam[keep] * plate_mass]
        self.mass = np.full(m, plate_mass)
        self.stiffness = np.diag(modal_k)
        omega = np.sqrt(np.abs(modal_k) / plate_mass)
        self.damping = np.diag(2.0 * plate.modal_damping * omega * plate_mass)
        self.phi = full.shapes(self.points[:, 0], self.points[:, 1]) @ basis
        d = disturbance if disturbance is not None else DisturbanceParams()
        self.phi_disturbance = (full.shapes(d.x, d.y) @ basis)[0]
        self.seed_projection = basis[[pos[ij] for ij in SEED_MODES]]
        self.static_load = self.phi.T @ self.held.reactions
        self.slope_y = full.shapes(self.points[:, 0], self.points[:, 1], (0, 1)) @ self.held.q
        self.op = magnet_operating_point(magnet, magnet.tilt, cos_t, force, np.zeros(m),
                                         np.asarray(heights, dtype=float).copy(),
                                         self.design.op.magnet_constant)

    @property
    def frequencies(self) -> np.ndarray:
        """Frequencies of the simulated coordinates (Hz, signed; 0 for the rigid ones)."""
        k = np.diag(self.stiffness)
        return np.sign(k) * np.sqrt(np.abs(k) / self.mass) / (2.0 * math.pi)

    def deflection(self, x: np.ndarray | float, y: np.ndarray | float) -> np.ndarray:
        """Return the static deflection w0 (m, downward, from the units' plane) at points."""
        return self.shell.shapes(x, y) @ self.held.q

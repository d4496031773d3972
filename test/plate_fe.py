# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
An independent finite-element model of the free plate, flat or bent, for the tests.

Written apart from ``levitation/shell.py`` and sharing nothing with it: conforming
Bogner-Fox-Schmit rectangles (bicubic Hermite, nodal ``f, f_x, f_y, f_xy``) for the
deflection *and* for the in-plane displacements u, v, so the membrane field comes from
displacements, not from a stress function. About a given shape ``w0`` (its slopes
evaluated exactly at the quadrature points) the shallow-shell strains of an increment
are ``u,x + w0,x w,x``, ``v,y + w0,y w,y``, ``u,y + v,x + w0,x w,y + w0,y w,x``; the
static membrane forces N0 of ``w0`` come from minimising the von Karman membrane energy
of ``w0`` over u, v. The tangent stiffness is bending + membrane (u, v condensed) +
geometric (N0), the mass the consistent mass of w.

The Airy formulation of the package bounds the membrane energy from below (it
restricts the stress field), this one from above (it restricts the displacements).
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Callable

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

# a shape: (x, y) arrays -> (w, w_x, w_y) arrays
Shape = Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]]


def _hermite(s: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Cubic Hermite functions on [0, h] at s in [0, 1] and their first two x-derivatives."""
    n = np.stack([1 - 3 * s ** 2 + 2 * s ** 3, h * (s - 2 * s ** 2 + s ** 3),
                  3 * s ** 2 - 2 * s ** 3, h * (-s ** 2 + s ** 3)], axis=-1)
    d1 = np.stack([(-6 * s + 6 * s ** 2) / h, 1 - 4 * s + 3 * s ** 2,
                   (6 * s - 6 * s ** 2) / h, -2 * s + 3 * s ** 2], axis=-1)
    d2 = np.stack([(-6 + 12 * s) / h ** 2, (-4 + 6 * s) / h, (6 - 12 * s) / h ** 2,
                   (-2 + 6 * s) / h], axis=-1)
    return n, d1, d2


@dataclass
class FreePlateFE:
    """
    A free rectangular plate meshed with ``ex`` x ``ey`` BFS elements.

    :param a: length along x (m); ``b`` along y.
    :param h: thickness (m); ``e`` Young modulus (Pa), ``nu`` Poisson ratio,
        ``rho`` density (kg/m^3).
    :param gauss: quadrature points per element direction.
    """

    a: float
    b: float
    h: float
    e: float
    nu: float
    rho: float
    ex: int
    ey: int
    gauss: int = 5

    def __post_init__(self) -> None:
        """Node numbering, element connectivity and shape functions at the points."""
        self.hx, self.hy = self.a / self.ex, self.b / self.ey
        self.nodes = (self.ex + 1) * (self.ey + 1)
        g, w = np.polynomial.legendre.leggauss(self.gauss)
        s = 0.5 * (g + 1.0)
        nx, dx, ddx = _hermite(s, self.hx)
        ny, dy, ddy = _hermite(s, self.hy)
        # local dof order: corner (0,0),(1,0),(0,1),(1,1) x (f, f_x, f_y, f_xy); the x-
        # Hermite index per corner: value-of-left (0,1), value-of-right (2,3)
        corners = ((0, 0), (1, 0), (0, 1), (1, 1))
        kinds = ((0, 0), (1, 0), (0, 1), (1, 1))     # (x derivative dof, y derivative dof)
        idx = [(2 * cx + kx, 2 * cy + ky) for cx, cy in corners for kx, ky in kinds]
        ix = np.array([i for i, _ in idx])
        iy = np.array([j for _, j in idx])

        def tab(fx: np.ndarray, fy: np.ndarray) -> np.ndarray:
            # (qx, qy, 16): product of the x factor and the y factor of every local dof
            return fx[:, None, ix] * fy[None, :, iy]

        self.N = tab(nx, ny).reshape(-1, 16)
        self.Nx = tab(dx, ny).reshape(-1, 16)
        self.Ny = tab(nx, dy).reshape(-1, 16)
        self.Nxx = tab(ddx, ny).reshape(-1, 16)
        self.Nyy = tab(nx, ddy).reshape(-1, 16)
        self.Nxy = tab(dx, dy).reshape(-1, 16)
        self.wq = (np.outer(w, w) * 0.25 * self.hx * self.hy).ravel()
        self.sq = (s[:, None] + 0 * s[None, :]).ravel(), (0 * s[:, None] + s[None, :]).ravel()
        conn = []
        origin = []
        for i in range(self.ex):
            for j in range(self.ey):
                ns = [self._node(i + cx, j + cy) for cx, cy in corners]
                conn.append([4 * n + k for n in ns for k in range(4)])
                origin.append((i * self.hx, j * self.hy))
        self.conn = np.array(conn)
        self.origin = np.array(origin)
        d = self.e * self.h ** 3 / (12.0 * (1.0 - self.nu ** 2))
        c = np.array([[1.0, self.nu, 0.0], [self.nu, 1.0, 0.0],
                      [0.0, 0.0, 0.5 * (1.0 - self.nu)]])
        self.bend_c = d * c
        self.mem_c = self.e * self.h / (1.0 - self.nu ** 2) * c
        self.dof = 4 * self.nodes

    def _node(self, i: int, j: int) -> int:
        return i * (self.ey + 1) + j

    def points(self) -> tuple[np.ndarray, np.ndarray]:
        """Return the quadrature points of every element, shape (elements, points) each."""
        x = self.origin[:, 0:1] + self.sq[0][None, :] * self.hx
        y = self.origin[:, 1:2] + self.sq[1][None, :] * self.hy
        return x, y

    def _assemble(self, blocks: np.ndarray, rows: np.ndarray, cols: np.ndarray,
                  size: int) -> sp.csr_matrix:
        r = np.repeat(rows[:, :, None], cols.shape[1], axis=2)
        c = np.repeat(cols[:, None, :], rows.shape[1], axis=1)
        return sp.csr_matrix((blocks.ravel(), (r.ravel(), c.ravel())), shape=(size, size))

    def bending_and_mass(self) -> tuple[sp.csr_matrix, sp.csr_matrix]:
        """Kirchhoff bending stiffness and consistent mass of w, sparse (dof, dof)."""
        bb = np.stack([self.Nxx, self.Nyy, 2.0 * self.Nxy], axis=1)       # (q, 3, 16)
        ke = np.einsum('q,qai,ab,qbj->ij', self.wq, bb, self.bend_c, bb)
        me = self.rho * self.h * np.einsum('q,qi,qj->ij', self.wq, self.N, self.N)
        ne = len(self.conn)
        k = self._assemble(np.broadcast_to(ke, (ne, 16, 16)), self.conn, self.conn, self.dof)
        m = self._assemble(np.broadcast_to(me, (ne, 16, 16)), self.conn, self.conn, self.dof)
        return k, m

    def _membrane_dofs(self) -> tuple[np.ndarray, list[int]]:
        """Global u, v dof numbers per element (u then v), and three pinned ones."""
        pinned = [0, self.dof, self.dof + 4 * self._node(self.ex, 0)]   # u, v at (0, 0),
        return np.hstack([self.conn, self.conn + self.dof]), pinned      # v at (a, 0)

    def membrane_of(self, shape: Shape) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
        """
        Minimise the von Karman membrane energy of ``shape`` over u, v.

        :return: (energy (J), N_xx, N_yy, N_xy at the quadrature points (N/m)).
        """
        x, y = self.points()
        _, wx, wy = shape(x, y)
        enl = np.stack([0.5 * wx ** 2, 0.5 * wy ** 2, wx * wy], axis=-1)     # (e, q, 3)
        z = np.zeros_like(self.Nx)
        buv = np.stack([np.hstack([self.Nx, z]), np.hstack([z, self.Ny]),
                        np.hstack([self.Ny, self.Nx])], axis=1)          # (q, 3, 32)
        kuv = np.einsum('q,qai,ab,qbj->ij', self.wq, buv, self.mem_c, buv)
        fe = np.einsum('q,qai,ab,eqb->ei', self.wq, buv, self.mem_c, enl)
        dofs, pinned = self._membrane_dofs()
        keep = np.setdiff1d(np.arange(2 * self.dof), pinned)
        ne = len(dofs)
        k = self._assemble(np.broadcast_to(kuv, (ne, 32, 32)), dofs, dofs, 2 * self.dof)
        f = np.zeros(2 * self.dof)
        np.add.at(f, dofs.ravel(), fe.ravel())
        d = np.zeros(2 * self.dof)
        d[keep] = spla.spsolve(k[keep][:, keep].tocsc(), -f[keep])
        eps = np.einsum('qai,ei->eqa', buv, d[dofs]) + enl
        n = np.einsum('ab,eqb->eqa', self.mem_c, eps)
        energy = 0.5 * float(np.einsum('q,eqa,eqa->', self.wq, eps, n))
        return energy, n[..., 0], n[..., 1], n[..., 2]

    def tangent(self, shape: Shape | None, prestress: bool = True
                ) -> tuple[sp.csc_matrix, sp.csc_matrix]:
        """
        Tangent stiffness and mass about ``shape`` (None: flat) over [u, v, w], sparse.

        Bending + the shallow-shell membrane stiffness of the increment + (if
        ``prestress``) the geometric stiffness of the shape's own membrane forces; u and v
        carry no mass, three of their dofs are pinned against in-plane rigid motion.
        """
        kb, mw = self.bending_and_mass()
        n3 = 3 * self.dof
        w_idx = np.arange(2 * self.dof, n3)
        embed = sp.csr_matrix((np.ones(self.dof), (w_idx, np.arange(self.dof))),
                              shape=(n3, self.dof))
        k = embed @ kb @ embed.T
        if shape is not None:
            x, y = self.points()
            _, w0x, w0y = shape(x, y)
            ne = len(self.conn)
            nx = np.broadcast_to(self.Nx, (ne,) + self.Nx.shape)
            ny = np.broadcast_to(self.Ny, (ne,) + self.Ny.shape)
            zz = np.zeros_like(nx)
            bxx = np.concatenate([nx, zz, w0x[..., None] * nx], axis=-1)
            byy = np.concatenate([zz, ny, w0y[..., None] * ny], axis=-1)
            bxy = np.concatenate([ny, nx, w0x[..., None] * ny + w0y[..., None] * nx],
                                 axis=-1)
            bm = np.stack([bxx, byy, bxy], axis=2)                     # (e, q, 3, 48)
            ke = np.einsum('q,eqai,ab,eqbj->eij', self.wq, bm, self.mem_c, bm,
                           optimize=True)
            dofs_m, _ = self._membrane_dofs()
            dofs = np.hstack([dofs_m, self.conn + 2 * self.dof])
            k = k + self._assemble(ke, dofs, dofs, n3)
            if prestress:
                _, nxx, nyy, nxy = self.membrane_of(shape)
                kg = (np.einsum('q,qi,eq,qj->eij', self.wq, self.Nx, nxx, self.Nx)
                      + np.einsum('q,qi,eq,qj->eij', self.wq, self.Ny, nyy, self.Ny)
                      + np.einsum('q,qi,eq,qj->eij', self.wq, self.Nx, nxy, self.Ny)
                      + np.einsum('q,qi,eq,qj->eij', self.wq, self.Ny, nxy, self.Nx))
                k = k + embed @ self._assemble(kg, self.conn, self.conn, self.dof) @ embed.T
        _, pinned = self._membrane_dofs()
        keep = np.setdiff1d(np.arange(n3), pinned)
        m = embed @ mw @ embed.T
        return k.tocsc()[keep][:, keep], m.tocsc()[keep][:, keep]

    def frequencies(self, shape: Shape | None = None, prestress: bool = True,
                    count: int = 12, below_hz: float = 20.0) -> np.ndarray:
        """
        Return the lowest ``count`` elastic modes' frequencies in Hz (signed), not the rigid.

        Shift-invert Lanczos about ``-(2 pi below_hz)^2``: every eigenvalue above it is
        found in order (a plate unstable on its own has negative ones).
        """
        k, m = self.tangent(shape, prestress)
        if shape is None:       # flat: the membrane dofs decouple; keep w only
            w = np.flatnonzero(m.diagonal() > 0.0)
            k, m = k[w][:, w], m[w][:, w]
        sigma = -(2.0 * math.pi * below_hz) ** 2
        lam = spla.eigsh(k, k=count + 3, M=m, sigma=sigma, which='LM',
                         return_eigenvectors=False)
        lam = np.sort(lam)
        f = np.sign(lam) * np.sqrt(np.abs(lam)) / (2.0 * math.pi)
        rigid = np.argsort(np.abs(f))[:3]
        return np.delete(f, rigid)[:count]

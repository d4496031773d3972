# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Discrete LQR of a continuous cost (MATLAB ``lqrd``) and the zero-order-hold model.

For a continuous plant ``x' = A x + B u`` held by a zero-order hold over ``Ts``, the
continuous cost ``J = int (x'Qx + u'Ru + 2 x'Nu) dt`` equals exactly the discrete cost
``sum x_k'Qd x_k + u_k'Rd u_k + 2 x_k'Nd u_k`` (seed eqs. 20-31). Van Loan's matrix
exponential gives ``Qd, Rd, Nd`` together with ``Phi = e^(A Ts)``, ``Gamma``; the discrete
Riccati equation with the cross term then gives ``u_k = -K x_k``.
"""

from __future__ import annotations

import numpy as np

from scipy.linalg import expm, solve_discrete_are

__all__ = ['LqrdError', 'c2d_zoh', 'discretize_cost', 'dlqr', 'lqrd']


class LqrdError(ValueError):
    """Inconsistent shapes or a non-positive sample period; the message names them."""


def _check(a: np.ndarray, b: np.ndarray, q: np.ndarray | None = None,
           r: np.ndarray | None = None, cross: np.ndarray | None = None
           ) -> tuple[np.ndarray, ...]:
    a = np.atleast_2d(np.asarray(a, dtype=float))
    b = np.asarray(b, dtype=float)
    b = b.reshape(-1, 1) if b.ndim == 1 else np.atleast_2d(b)
    nx = a.shape[0]
    if a.shape != (nx, nx):
        raise LqrdError(f'A must be square, got {a.shape}')
    if b.shape[0] != nx:
        raise LqrdError(f'B must have {nx} rows, got {b.shape}')
    nu = b.shape[1]
    out = [a, b]
    for name, mat, shape in (('Q', q, (nx, nx)), ('R', r, (nu, nu)), ('N', cross, (nx, nu))):
        if mat is None:
            continue
        mat = np.atleast_2d(np.asarray(mat, dtype=float))
        if mat.shape != shape:
            raise LqrdError(f'{name} must have shape {shape}, got {mat.shape}')
        out.append(mat)
    return tuple(out)


def c2d_zoh(a: np.ndarray, b: np.ndarray, ts: float) -> tuple[np.ndarray, np.ndarray]:
    """
    Zero-order-hold discretisation.

    :param a: (n, n).
    :param b: (n, m).
    :param ts: sample period (s, > 0).

    :return: (Phi = e^(A ts), Gamma = int_0^ts e^(A s) ds B), shapes (n, n), (n, m).
    """
    if not ts > 0.0:
        raise LqrdError(f'Ts={ts!r} must be > 0')
    a, b = _check(a, b)
    nx, nu = b.shape
    big = np.zeros((nx + nu, nx + nu))
    big[:nx, :nx] = a
    big[:nx, nx:] = b
    e = expm(big * ts)
    return e[:nx, :nx], e[:nx, nx:]


def discretize_cost(a: np.ndarray, b: np.ndarray, q: np.ndarray, r: np.ndarray,
                    ts: float, cross: np.ndarray | None = None
                    ) -> tuple[np.ndarray, ...]:
    """
    Van Loan: the discrete model and the exact discrete weights of a continuous cost.

    With ``F = [[A, B], [0, 0]]`` and ``W = [[Q, N], [N', R]]``, the exponential of
    ``[[-F', W], [0, F]] ts`` holds ``e^(F ts)`` (lower right) and, premultiplied by
    its transpose, ``int_0^ts e^(F't) W e^(Ft) dt = [[Qd, Nd], [Nd', Rd]]``.

    :param a: (n, n).
    :param b: (n, m).
    :param q: (n, n) state weight.
    :param r: (m, m) input weight.
    :param ts: sample period (s).
    :param cross: (n, m) cross weight N (default 0).

    :return: (Phi, Gamma, Qd, Rd, Nd), shapes (n, n), (n, m), (n, n), (m, m), (n, m).
    """
    if not ts > 0.0:
        raise LqrdError(f'Ts={ts!r} must be > 0')
    if cross is None:
        a, b, q, r = _check(a, b, q, r)
        cross = np.zeros(b.shape)
    else:
        a, b, q, r, cross = _check(a, b, q, r, cross)
    nx, nu = b.shape
    k = nx + nu
    f = np.zeros((k, k))
    f[:nx, :nx] = a
    f[:nx, nx:] = b
    w = np.block([[q, cross], [cross.T, r]])
    big = np.zeros((2 * k, 2 * k))
    big[:k, :k] = -f.T
    big[:k, k:] = w
    big[k:, k:] = f
    e = expm(big * ts)
    ef = e[k:, k:]
    wd = ef.T @ e[:k, k:]
    wd = 0.5 * (wd + wd.T)
    return (ef[:nx, :nx], ef[:nx, nx:], wd[:nx, :nx], wd[nx:, nx:], wd[:nx, nx:])


def dlqr(phi: np.ndarray, gamma: np.ndarray, q: np.ndarray, r: np.ndarray,
         cross: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """
    Discrete LQR ``u_k = -K x_k`` minimising ``sum x'Qx + u'Ru + 2 x'Nu``.

    :param cross: (n, m) cross weight N (default 0).
    :return: (K (m, n), S (n, n) Riccati solution, closed-loop eigenvalues (n,)).
    """
    if cross is None:
        phi, gamma, q, r = _check(phi, gamma, q, r)
        cross = np.zeros(gamma.shape)
    else:
        phi, gamma, q, r, cross = _check(phi, gamma, q, r, cross)
    s = solve_discrete_are(phi, gamma, q, r, s=cross)
    k = np.linalg.solve(r + gamma.T @ s @ gamma, gamma.T @ s @ phi + cross.T)
    return k, s, np.linalg.eigvals(phi - gamma @ k)


def lqrd(a: np.ndarray, b: np.ndarray, q: np.ndarray, r: np.ndarray, ts: float,
         cross: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """
    Discrete LQR gain equivalent to a continuous cost (MATLAB ``lqrd``).

    :param a: (n, n) continuous system matrix.
    :param b: (n, m) input matrix.
    :param q: (n, n) state weight of the continuous cost.
    :param r: (m, m) input weight of the continuous cost.
    :param ts: sample period of the zero-order hold (s, > 0).
    :param cross: (n, m) cross weight N of the continuous cost (default 0).

    :return: (K (m, n) for ``u_k = -K x_k``, S (n, n) discrete Riccati solution,
        closed-loop eigenvalues of ``Phi - Gamma K`` (n,)).
    """
    phi, gamma, qd, rd, nd = discretize_cost(a, b, q, r, ts, cross)
    return dlqr(phi, gamma, qd, rd, nd)

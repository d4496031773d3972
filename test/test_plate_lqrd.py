# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
lqrd (discrete LQR of a continuous cost) against independent solutions.

A scalar plant is solved by hand (integrals in closed form, the Riccati equation as a
quadratic); the Van Loan weights are compared with direct quadrature; the gain tends
to python-control's continuous ``lqr`` as Ts -> 0 and differs from ``dlqr`` on a
``c2d`` model at large Ts.
"""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
from scipy.integrate import quad_vec
from scipy.linalg import expm
from sma_levitation_ros.levitation.lqrd import c2d_zoh, discretize_cost, dlqr, lqrd, LqrdError

# an unstable magnetic-levitation-like plant: position, velocity, current
A3 = np.array([[0.0, 1.0, 0.0], [3900.0, 0.0, -39.0], [0.0, 68.0, -107.0]])
B3 = np.array([[0.0], [0.0], [10.7]])
Q3 = np.diag([3e6, 1e3, 1.0])
R3 = np.array([[1.0]])


def test_scalar_case_against_hand_solution():
    a, b, q, r, ts = 2.0, 3.0, 5.0, 0.7, 0.1
    e1, e2 = math.exp(a * ts), math.exp(2 * a * ts)
    phi, gam = e1, b * (e1 - 1.0) / a
    # int_0^T of e^{2at} q, of q b e^{at}(e^{at}-1)/a, of r + q b^2 (e^{at}-1)^2/a^2
    qd = q * (e2 - 1.0) / (2 * a)
    nd = q * b / a * ((e2 - 1.0) / (2 * a) - (e1 - 1.0) / a)
    rd = r * ts + q * b ** 2 / a ** 2 * ((e2 - 1.0) / (2 * a) - 2 * (e1 - 1.0) / a + ts)
    got = discretize_cost([[a]], [[b]], [[q]], [[r]], ts)
    assert [np.asarray(x).item() for x in got] == pytest.approx([phi, gam, qd, rd, nd], rel=1e-10)
    # DARE with cross term as a quadratic:
    # G^2 P^2 + P (R - F^2 R - Q G^2 + 2 F G N) - (Q R - N^2) = 0, positive root
    c2 = gam ** 2
    c1 = rd - phi ** 2 * rd - qd * gam ** 2 + 2 * phi * gam * nd
    c0 = -(qd * rd - nd ** 2)
    p = (-c1 + math.sqrt(c1 ** 2 - 4 * c2 * c0)) / (2 * c2)
    k_hand = (phi * gam * p + nd) / (rd + gam ** 2 * p)
    k, s, e = lqrd([[a]], [[b]], [[q]], [[r]], ts)
    assert float(s[0, 0]) == pytest.approx(p, rel=1e-9)
    assert float(k[0, 0]) == pytest.approx(k_hand, rel=1e-9)
    assert abs(complex(e[0])) == pytest.approx(abs(phi - gam * k_hand), rel=1e-9)
    assert abs(complex(e[0])) < 1.0


def test_van_loan_weights_equal_direct_quadrature():
    ts = 2e-3
    n = np.array([[1.0], [0.5], [0.0]])
    phi, gam, qd, rd, nd = discretize_cost(A3, B3, Q3, R3, ts, n)

    def gamma_t(t):
        big = np.zeros((4, 4))
        big[:3, :3], big[:3, 3:] = A3, B3
        return expm(big * t)[:3, 3:]

    def integrand(t):
        ph, g = expm(A3 * t), gamma_t(t)
        top = np.hstack([ph.T @ Q3 @ ph, ph.T @ (Q3 @ g + n)])
        bottom = np.hstack([(Q3 @ g + n).T @ ph, g.T @ Q3 @ g + g.T @ n + n.T @ g + R3])
        return np.vstack([top, bottom])

    ref, _ = quad_vec(integrand, 0.0, ts, epsrel=1e-12)
    got = np.block([[qd, nd], [nd.T, rd]])
    assert got == pytest.approx(ref, rel=1e-8, abs=1e-12 * np.abs(ref).max())
    assert phi == pytest.approx(expm(A3 * ts), rel=1e-12)
    assert gam == pytest.approx(gamma_t(ts), rel=1e-10)


def test_zoh_matches_python_control():
    sys = control.c2d(control.ss(A3, B3, np.eye(3), np.zeros((3, 1))), 1e-3, 'zoh')
    phi, gam = c2d_zoh(A3, B3, 1e-3)
    assert phi == pytest.approx(sys.A, rel=1e-10)
    assert gam == pytest.approx(sys.B, rel=1e-10)


def test_tends_to_the_continuous_gain():
    kc, _, _ = control.lqr(A3, B3, Q3, R3)
    errs = []
    for ts in (1e-3, 1e-4, 1e-5):
        kd, _, _ = lqrd(A3, B3, Q3, R3, ts)
        errs.append(np.linalg.norm(kd - kc) / np.linalg.norm(kc))
    assert errs[-1] < 1e-3
    # first order in Ts: ten times smaller period, about ten times smaller error
    assert errs[0] / errs[1] == pytest.approx(10.0, rel=0.2)
    assert errs[1] / errs[2] == pytest.approx(10.0, rel=0.2)


# a double integrator (unit mass on a frictionless line), cost weights of one
A2 = np.array([[0.0, 1.0], [0.0, 0.0]])
B2 = np.array([[0.0], [1.0]])


def _sampled_cost(k, ts, x0, a=A2, b=B2, q=np.eye(2), r=np.eye(1)):
    """Exact continuous cost int x'Qx + u'Ru dt of the ZOH loop u = -K x_k from x0."""
    phi, gam, qd, rd, nd = discretize_cost(a, b, q, r, ts)
    acl = phi - gam @ k
    w = qd - nd @ k - k.T @ nd.T + k.T @ rd @ k
    p = control.dlyap(acl.T, 0.5 * (w + w.T))
    return float(x0 @ p @ x0)


def test_differs_from_dlqr_on_c2d_at_large_ts():
    x0 = np.array([1.0, 0.0])
    for ts, lo, hi in ((1.0, 0.01, 1.0), (1e-2, 0.0, 1e-4)):
        kd, _, e = lqrd(A2, B2, np.eye(2), np.eye(1), ts)
        phi, gam = c2d_zoh(A2, B2, ts)
        kn, _, en = control.dlqr(phi, gam, np.eye(2), np.eye(1))
        rel = np.linalg.norm(kd - kn) / np.linalg.norm(kd)
        assert lo < rel < hi
        assert np.max(np.abs(e)) < 1.0 and np.max(np.abs(en)) < 1.0
        assert np.sort(np.abs(np.linalg.eigvals(phi - gam @ kd))) == pytest.approx(
            np.sort(np.abs(e)), rel=1e-9)
        # lqrd minimises the true continuous cost of the sampled loop; dlqr does not
        assert _sampled_cost(kd, ts, x0) <= _sampled_cost(kn, ts, x0) * (1 + 1e-12)
    ts = 1.0
    kd, _, _ = lqrd(A2, B2, np.eye(2), np.eye(1), ts)
    kn, _, _ = control.dlqr(*c2d_zoh(A2, B2, ts), np.eye(2), np.eye(1))
    assert _sampled_cost(kn, ts, x0) > 1.0001 * _sampled_cost(kd, ts, x0)


def test_closed_loop_poles_inside_unit_circle_for_the_levitation_plant():
    for ts in (1e-4, 1e-3, 1e-2):
        kd, _, e = lqrd(A3, B3, Q3, R3, ts)
        phi, gam = c2d_zoh(A3, B3, ts)
        assert np.max(np.abs(np.linalg.eigvals(phi - gam @ kd))) < 1.0
        assert np.max(np.abs(e)) < 1.0
    assert np.max(np.abs(np.linalg.eigvals(c2d_zoh(A3, B3, 1e-3)[0]))) > 1.0


def test_lqrd_gain_minimises_the_sampled_continuous_cost():
    ts = 5e-3
    kd, s, _ = lqrd(A3, B3, Q3, R3, ts)
    x0 = np.array([1e-3, 0.0, 0.0])

    def cost(k):
        return _sampled_cost(k, ts, x0, A3, B3, Q3, R3)

    base = cost(kd)
    assert base == pytest.approx(float(x0 @ s @ x0), rel=1e-6)
    rng = np.random.default_rng(7)
    for _ in range(5):
        dk = rng.standard_normal(kd.shape) * 0.02 * np.abs(kd)
        assert cost(kd + dk) > base


def test_bad_arguments_are_refused():
    with pytest.raises(LqrdError):
        lqrd(A3, B3, Q3, R3, 0.0)
    with pytest.raises(LqrdError):
        lqrd(A3, B3, np.eye(2), R3, 1e-3)
    with pytest.raises(LqrdError):
        dlqr(A3, np.ones((2, 1)), Q3, R3)

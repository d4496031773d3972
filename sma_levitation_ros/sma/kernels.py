# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Compiled per-sample kernels of the SMA arm: equations, RK4, EKF algebra.

Every function here runs once or several times per sample in a kHz loop, so they are
compiled with numba (cached on disk after the first import). They work on two float
arrays: the model constants ``c`` (indices ``C_*``, filled by
:class:`~.model.SmaModel`) and the hysteresis memory ``m`` (indices ``M_*``, wrapped by
:class:`~.model.PhaseMemory`), which they update in place. :mod:`.model`,
:mod:`.plant` and :mod:`.ekf` are the documented interface; the equations are
docs/sma_model.md, eqs. 1-6.
"""

from __future__ import annotations

import math

from numba import njit
import numpy as np

_PI = math.pi

# model constants
(C_INERTIA, C_DAMPING, C_G_TORQUE, C_K_SPRING, C_TAU_S0, C_K_SIGMA, C_STRAIN_PER_RAD,
 C_RESISTANCE, C_HEAT_CAPACITY, C_LATERAL_AREA, C_H0, C_H2, C_T_AMB, C_D_A, C_D_M,
 C_THETA_COEF, C_EPS_L, C_A_S, C_M_F, C_C_A, C_C_M, C_AA, C_BA, C_AM, C_BM,
 C_RETURN_POINT) = range(26)
N_CONSTANTS = 26

# hysteresis memory
M_HEATING, M_XI_M, M_XI_A, M_CAP, M_FLOOR, M_LEFT_HEATING, M_LEFT_COOLING = range(7)
N_MEMORY = 7

# estimator state: theta, omega, sigma, T, xi, then the heat-balance corrections: beta
# (relative error of the convective loss) and delta (ambient temperature offset, degC)
N_EKF = 7
BETA_MIN, BETA_MAX = -0.8, 3.0
DELTA_MAX = 40.0

_JIT = {'cache': True, 'nogil': True, 'error_model': 'numpy'}


@njit(**_JIT)
def load_torque(c, theta):
    """Gravity plus bias-spring torque (N m)."""
    return c[C_G_TORQUE] * math.cos(theta) + c[C_K_SPRING] * theta + c[C_TAU_S0]


@njit(**_JIT)
def xi_branch(c, m, sigma, temp):
    """Martensite fraction and its partials (xi, dxi/dT, dxi/dsigma) on the branch."""
    if m[M_HEATING] != 0.0:
        aa, ba = c[C_AA], c[C_BA]
        phi = aa * (temp - c[C_A_S]) + ba * sigma
        if phi <= 0.0:
            return min(m[M_XI_M], m[M_CAP], 1.0), 0.0, 0.0
        if phi >= _PI:
            return 0.0, 0.0, 0.0
        half = 0.5 * m[M_XI_M]
        value = half * (math.cos(phi) + 1.0)
        if value >= m[M_CAP]:
            return m[M_CAP], 0.0, 0.0
        s = half * math.sin(phi)
        return value, -s * aa, -s * ba
    am, bm = c[C_AM], c[C_BM]
    phi = am * (temp - c[C_M_F]) + bm * sigma
    if phi <= 0.0:
        return 1.0, 0.0, 0.0
    xi_a = m[M_XI_A]
    if phi >= _PI:
        return max(xi_a, m[M_FLOOR]), 0.0, 0.0
    amp = 0.5 * (1.0 - xi_a)
    value = amp * math.cos(phi) + 0.5 * (1.0 + xi_a)
    if value <= m[M_FLOOR]:
        return m[M_FLOOR], 0.0, 0.0
    s = amp * math.sin(phi)
    return value, -s * am, -s * bm


@njit(**_JIT)
def xi_second(c, m, sigma, temp):
    """Second partials (xi_TT, xi_Ts, xi_ss) on the active branch."""
    _, xi_t, xi_s = xi_branch(c, m, sigma, temp)
    if xi_t == 0.0 and xi_s == 0.0:     # flat: outside the band, capped or floored
        return 0.0, 0.0, 0.0
    if m[M_HEATING] != 0.0:
        a, b = c[C_AA], c[C_BA]
        phi = a * (temp - c[C_A_S]) + b * sigma
        amp = 0.5 * m[M_XI_M]
    else:
        a, b = c[C_AM], c[C_BM]
        phi = a * (temp - c[C_M_F]) + b * sigma
        amp = 0.5 * (1.0 - m[M_XI_A])
    if phi <= 0.0 or phi >= _PI:
        return 0.0, 0.0, 0.0
    k = -amp * math.cos(phi)
    return k * a * a, k * a * b, k * b * b


@njit(**_JIT)
def update_memory(c, m, sigma, temp, dsigma, dtemp):
    """Switch branch if T - sigma/C reverses; see :meth:`.model.SmaModel.update_memory`."""
    return_point = c[C_RETURN_POINT] != 0.0
    if m[M_HEATING] != 0.0:
        if dtemp - dsigma / c[C_C_A] >= 0.0:
            return False
        xi_now = xi_branch(c, m, sigma, temp)[0]
        m[M_HEATING] = 0.0
        m[M_LEFT_HEATING] = xi_now
        if not return_point or abs(xi_now - m[M_LEFT_COOLING]) > 1e-12:
            phi = c[C_AM] * (temp - c[C_M_F]) + c[C_BM] * sigma
            cs = math.cos(min(max(phi, 0.0), _PI))
            xi_a = 0.0 if 1.0 - cs < 1e-12 else (2.0 * xi_now - 1.0 - cs) / (1.0 - cs)
            m[M_XI_A] = min(max(xi_a, 0.0), 1.0)
        m[M_FLOOR] = xi_now
        return True
    if dtemp - dsigma / c[C_C_M] <= 0.0:
        return False
    xi_now = xi_branch(c, m, sigma, temp)[0]
    m[M_HEATING] = 1.0
    m[M_LEFT_COOLING] = xi_now
    if not return_point or abs(xi_now - m[M_LEFT_HEATING]) > 1e-12:
        phi = c[C_AA] * (temp - c[C_A_S]) + c[C_BA] * sigma
        cs = math.cos(min(max(phi, 0.0), _PI))
        m[M_XI_M] = 2.0 * xi_now / (1.0 + cs) if 1.0 + cs > 1e-9 else 1.0
    m[M_CAP] = xi_now
    return True


@njit(**_JIT)
def rates(c, theta, omega, sigma, temp, xi, k_t, k_s, voltage, loss=1.0, amb=0.0):
    """
    Eqs. 1-6 with xi (moduli) and the kinetics' partials k_t, k_s given.

    ``loss`` scales the convective loss and ``amb`` offsets the ambient temperature
    (the estimator's heat-balance corrections; 1 and 0 for the plant). Returns
    (theta', omega', sigma', T', xi'). The stop at theta = 0 holds the arm while the
    wire cannot lift it; a slack wire (sigma <= 0) cannot be compressed.
    """
    torque = c[C_K_SIGMA] * sigma - load_torque(c, theta) - c[C_DAMPING] * omega
    if theta <= 0.0 and omega <= 0.0 and torque <= 0.0:
        dtheta = 0.0
        domega = 0.0
        omega = 0.0
    else:
        dtheta = omega
        domega = torque / c[C_INERTIA]
    h = loss * (c[C_H0] + c[C_H2] * temp * temp)
    dtemp = (voltage * voltage / c[C_RESISTANCE]
             - h * c[C_LATERAL_AREA] * (temp - c[C_T_AMB] - amb)) / c[C_HEAT_CAPACITY]
    mod = c[C_D_A] + xi * (c[C_D_M] - c[C_D_A])
    big_omega = -c[C_EPS_L] * mod
    deps = -c[C_STRAIN_PER_RAD] * omega
    dsigma = ((mod * deps + (c[C_THETA_COEF] + big_omega * k_t) * dtemp)
              / (1.0 - big_omega * k_s))
    if sigma <= 0.0 and dsigma < 0.0:
        dsigma = 0.0
    return dtheta, domega, dsigma, dtemp, k_t * dtemp + k_s * dsigma


@njit(**_JIT)
def derivatives(c, m, theta, omega, sigma, temp, voltage):
    """Rates (theta', omega', sigma', T') of the plant (xi on the branch curve)."""
    xi, k_t, k_s = xi_branch(c, m, sigma, temp)
    r = rates(c, theta, omega, sigma, temp, xi, k_t, k_s, voltage)
    return r[0], r[1], r[2], r[3]


@njit(**_JIT)
def derivatives_xi(c, m, theta, omega, sigma, temp, xi, voltage, beta=0.0, delta=0.0):
    """
    Rates of (theta, omega, sigma, T, xi) with xi a state of its own.

    ``beta``: relative error of the convective loss (the loss is scaled by 1 + beta);
    ``delta``: offset of the ambient temperature (degC). Both are constants (rate 0).
    """
    _, k_t, k_s = xi_branch(c, m, sigma, temp)
    return rates(c, theta, omega, sigma, temp, xi, k_t, k_s, voltage, 1.0 + beta, delta)


@njit(**_JIT)
def jacobian_xi(c, m, theta, omega, sigma, temp, xi, voltage, beta, delta, jac):
    """
    Fill ``jac`` (N_EKF x N_EKF) with the Jacobian of :func:`derivatives_xi`.

    State order: theta, omega, sigma, T, xi, beta, delta (the last two constants).
    """
    jac[:, :] = 0.0
    torque = c[C_K_SIGMA] * sigma - load_torque(c, theta) - c[C_DAMPING] * omega
    on_stop = theta <= 0.0 and omega <= 0.0 and torque <= 0.0
    inertia = c[C_INERTIA]
    if on_stop:
        omega = 0.0
    else:
        jac[0, 1] = 1.0
        jac[1, 0] = (c[C_G_TORQUE] * math.sin(theta) - c[C_K_SPRING]) / inertia
        jac[1, 1] = -c[C_DAMPING] / inertia
        jac[1, 2] = c[C_K_SIGMA] / inertia
    h2, area, heat = c[C_H2], c[C_LATERAL_AREA], c[C_HEAT_CAPACITY]
    t_amb = c[C_T_AMB] + delta
    scale = 1.0 + beta
    h_nom = c[C_H0] + h2 * temp * temp
    h = scale * h_nom
    dtemp = (voltage * voltage / c[C_RESISTANCE] - h * area * (temp - t_amb)) / heat
    dtemp_t = -scale * (2.0 * h2 * temp * (temp - t_amb) + h_nom) * area / heat
    dtemp_b = -h_nom * area * (temp - t_amb) / heat      # dT'/dbeta
    dtemp_d = h * area / heat                             # dT'/ddelta
    jac[3, 3] = dtemp_t
    jac[3, 5] = dtemp_b
    jac[3, 6] = dtemp_d
    _, k_t, k_s = xi_branch(c, m, sigma, temp)
    k_tt, k_ts, k_ss = xi_second(c, m, sigma, temp)
    dmod = c[C_D_M] - c[C_D_A]
    mod = c[C_D_A] + xi * dmod
    eps_l = c[C_EPS_L]
    big = -eps_l * mod
    dbig = -eps_l * dmod
    spr = c[C_STRAIN_PER_RAD]
    deps = -spr * omega
    coef = c[C_THETA_COEF]
    num = mod * deps + (coef + big * k_t) * dtemp
    den = 1.0 - big * k_s
    dsigma = num / den
    if sigma <= 0.0 and dsigma < 0.0:
        dsigma = 0.0
    else:
        den2 = den * den
        if not on_stop:
            jac[2, 1] = -mod * spr / den
        jac[2, 2] = (big * k_ts * dtemp * den + num * big * k_ss) / den2
        jac[2, 3] = ((big * k_tt * dtemp + (coef + big * k_t) * dtemp_t) * den
                     + num * big * k_ts) / den2
        jac[2, 4] = ((dmod * deps + dbig * k_t * dtemp) * den + num * dbig * k_s) / den2
        jac[2, 5] = (coef + big * k_t) * dtemp_b / den
        jac[2, 6] = (coef + big * k_t) * dtemp_d / den
    # xi' = k_t T' + k_s sigma'
    jac[4, 1] = k_s * jac[2, 1]
    jac[4, 2] = k_ts * dtemp + k_ss * dsigma + k_s * jac[2, 2]
    jac[4, 3] = k_tt * dtemp + k_t * dtemp_t + k_ts * dsigma + k_s * jac[2, 3]
    jac[4, 4] = k_s * jac[2, 4]
    jac[4, 5] = k_t * dtemp_b + k_s * jac[2, 5]
    jac[4, 6] = k_t * dtemp_d + k_s * jac[2, 6]


@njit(**_JIT)
def rk4_step(c, m, th, om, sg, tp, voltage, h):
    """
    One RK4 step of the plant, then the stop and slack limits and the memory.

    The branch is constant within a step; the memory is updated after it from the
    end-point rates (xi continuous across the switch).
    """
    k1 = derivatives(c, m, th, om, sg, tp, voltage)
    h2 = 0.5 * h
    k2 = derivatives(c, m, th + h2 * k1[0], om + h2 * k1[1], sg + h2 * k1[2],
                     tp + h2 * k1[3], voltage)
    k3 = derivatives(c, m, th + h2 * k2[0], om + h2 * k2[1], sg + h2 * k2[2],
                     tp + h2 * k2[3], voltage)
    k4 = derivatives(c, m, th + h * k3[0], om + h * k3[1], sg + h * k3[2],
                     tp + h * k3[3], voltage)
    h6 = h / 6.0
    th += h6 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0])
    om += h6 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1])
    sg += h6 * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2])
    tp += h6 * (k1[3] + 2.0 * k2[3] + 2.0 * k3[3] + k4[3])
    if th <= 0.0:          # inelastic stop
        th = 0.0
        om = max(om, 0.0)
    if sg < 0.0:           # slack wire
        sg = 0.0
    d = derivatives(c, m, th, om, sg, tp, voltage)
    update_memory(c, m, sg, tp, d[2], d[3])
    return th, om, sg, tp


@njit(**_JIT)
def plant_steps(c, m, th, om, sg, tp, voltage, h, n):
    """``n`` RK4 steps of length h with a held voltage; the state and xi at the end."""
    for _ in range(n):
        th, om, sg, tp = rk4_step(c, m, th, om, sg, tp, voltage, h)
    return th, om, sg, tp, xi_branch(c, m, sg, tp)[0]


@njit(**_JIT)
def rk4_step_xi(c, m, th, om, sg, tp, xi, voltage, h, beta=0.0, delta=0.0):
    """
    RK4 step of the estimator model, then stop, slack and [0, 1] limits.

    The heat-balance corrections ``beta`` and ``delta`` are held over the step.

    The branch memory follows the kinetics' curve at (sigma, T), not the state xi:
    it decides where the model transforms, the state absorbs what the model misses
    (measured: building it from the state freezes the rate and biases steady states
    by -0.4 deg).
    """
    k1 = derivatives_xi(c, m, th, om, sg, tp, xi, voltage, beta, delta)
    h2 = 0.5 * h
    k2 = derivatives_xi(c, m, th + h2 * k1[0], om + h2 * k1[1], sg + h2 * k1[2],
                        tp + h2 * k1[3], xi + h2 * k1[4], voltage, beta, delta)
    k3 = derivatives_xi(c, m, th + h2 * k2[0], om + h2 * k2[1], sg + h2 * k2[2],
                        tp + h2 * k2[3], xi + h2 * k2[4], voltage, beta, delta)
    k4 = derivatives_xi(c, m, th + h * k3[0], om + h * k3[1], sg + h * k3[2],
                        tp + h * k3[3], xi + h * k3[4], voltage, beta, delta)
    h6 = h / 6.0
    th += h6 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0])
    om += h6 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1])
    sg += h6 * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2])
    tp += h6 * (k1[3] + 2.0 * k2[3] + 2.0 * k3[3] + k4[3])
    xi += h6 * (k1[4] + 2.0 * k2[4] + 2.0 * k3[4] + k4[4])
    if th <= 0.0:
        th = 0.0
        om = max(om, 0.0)
    sg = max(sg, 0.0)
    xi = min(max(xi, 0.0), 1.0)
    d = derivatives_xi(c, m, th, om, sg, tp, xi, voltage, beta, delta)
    update_memory(c, m, sg, tp, d[2], d[3])
    return th, om, sg, tp, xi


@njit(**_JIT)
def _all_finite(a):
    for v in a.flat:
        if not math.isfinite(v):
            return False
    return True


@njit(**_JIT)
def _abt(a, b, out):
    """
    Write a @ b.T into out for N_EKF x N_EKF matrices (loops: no BLAS call per sample).

    The size is the compile-time constant, so the loops unroll (twice as fast as over
    the arrays' shape, the same sums in the same order).
    """
    n = N_EKF
    for i in range(n):
        for j in range(n):
            acc = 0.0
            for k in range(n):
                acc += a[i, k] * b[j, k]
            out[i, j] = acc


@njit(**_JIT)
def _sandwich(f, p, tmp, out):
    """Write f @ p @ f.T into out (tmp: scratch; all N_EKF x N_EKF)."""
    n = N_EKF
    for i in range(n):               # tmp = f @ p
        for j in range(n):
            acc = 0.0
            for k in range(n):
                acc += f[i, k] * p[k, j]
            tmp[i, j] = acc
    _abt(tmp, f, out)


@njit(**_JIT)
def process_noise(c, q, q_fraction, xi, out):
    """
    Q density (N_EKF x N_EKF): diag(q) plus q_fraction g g' with g = (0, 0, Omega(xi), 0, 1, 0, 0).

    ``q`` holds the densities of theta, omega, sigma, T, (xi: unused), beta, delta.
    """
    out[:, :] = 0.0
    for i in range(N_EKF):
        out[i, i] = q[i]
    out[4, 4] = 0.0
    omega = -c[C_EPS_L] * (c[C_D_A] + xi * (c[C_D_M] - c[C_D_A]))
    out[2, 2] += q_fraction * omega * omega
    out[2, 4] += q_fraction * omega
    out[4, 2] += q_fraction * omega
    out[4, 4] += q_fraction


@njit(**_JIT)
def _limit_state(x):
    """Apply the stop (theta >= 0), sigma >= 0, xi in [0, 1], bound the heat balance."""
    if x[0] < 0.0:
        x[0] = 0.0
    if x[2] < 0.0:
        x[2] = 0.0
    x[4] = min(max(x[4], 0.0), 1.0)
    x[5] = min(max(x[5], BETA_MIN), BETA_MAX)
    x[6] = min(max(x[6], -DELTA_MAX), DELTA_MAX)


@njit(**_JIT)
def ekf_predict(c, m, x, p, q, q_fraction, voltage, dt, substeps, work):
    """
    Propagate state ``x`` (N_EKF) and covariance ``p`` (N_EKF x N_EKF) in place over dt.

    Transition ``I + A dt + (A dt)^2 / 2`` from the Jacobian at the start. ``work`` is
    scratch of shape (5, N_EKF, N_EKF): the Jacobian, the transition, a product, the
    noise density and A dt (a smaller one raises ValueError: numba does not bounds-check).
    If the result is not finite, state and memory are kept, ``p`` grows by Q dt and
    False is returned.
    """
    n = N_EKF
    if work.shape[0] < 5 or work.shape[1] != n or work.shape[2] != n:
        raise ValueError('ekf_predict: work must have shape (5, N_EKF, N_EKF)')
    a, f, tmp, qd, ad = work[0], work[1], work[2], work[3], work[4]
    beta, delta = x[5], x[6]
    jacobian_xi(c, m, x[0], x[1], x[2], x[3], x[4], voltage, beta, delta, a)
    process_noise(c, q, q_fraction, x[4], qd)
    mem_before = m.copy()
    th, om, sg, tp, xi = x[0], x[1], x[2], x[3], x[4]
    h = dt / substeps
    for _ in range(substeps):
        th, om, sg, tp, xi = rk4_step_xi(c, m, th, om, sg, tp, xi, voltage, h, beta, delta)
    for i in range(n):
        for j in range(n):
            ad[i, j] = a[i, j] * dt
    for i in range(n):               # f = I + ad + ad @ ad / 2
        for j in range(n):
            acc = 0.0
            for k in range(n):
                acc += ad[i, k] * ad[k, j]
            f[i, j] = ad[i, j] + 0.5 * acc + (1.0 if i == j else 0.0)
    _sandwich(f, p, a, tmp)          # a is free now: scratch
    for i in range(n):
        for j in range(n):
            tmp[i, j] += qd[i, j] * dt
    if not (math.isfinite(th) and math.isfinite(om) and math.isfinite(sg)
            and math.isfinite(tp) and math.isfinite(xi) and _all_finite(tmp)):
        m[:] = mem_before
        process_noise(c, q, q_fraction, x[4], qd)
        p += qd * dt
        return False
    x[0], x[1], x[2], x[3], x[4] = th, om, sg, tp, xi
    for i in range(n):
        for j in range(n):
            p[i, j] = 0.5 * (tmp[i, j] + tmp[j, i])
    return True


@njit(**_JIT)
def ekf_fuse(x, p, r, nu, add_angle, add_velocity, max_temperature_step):
    """
    Joseph-form update of ``x``, ``p`` in place with an angle innovation ``nu``.

    ``add_angle`` and ``add_velocity`` widen the prior's angle and velocity variances
    first (re-acquisition; 0 otherwise). A gain that would move T by more than
    ``max_temperature_step`` (degC) is scaled down to it, all states alike: the kinetics
    are steep, and a linearised correction of many degC overshoots the band; the Joseph
    form keeps the covariance exact for the gain used. Then the limits of
    :func:`_limit_state`. Returns False, changing nothing, if the result is not finite.
    """
    return ekf_fuse_work(x, p, r, nu, add_angle, add_velocity, max_temperature_step,
                         np.empty((5, N_EKF, N_EKF)))


@njit(**_JIT)
def ekf_fuse_work(x, p, r, nu, add_angle, add_velocity, max_temperature_step, work):
    """
    :func:`ekf_fuse` with the scratch ``work`` (shape (5, N_EKF, N_EKF)): no allocation.

    :raises ValueError: ``work`` is smaller (numba does not bounds-check).
    """
    n = N_EKF
    if work.shape[0] < 5 or work.shape[1] != n or work.shape[2] != n:
        raise ValueError('ekf_fuse: work must have shape (5, N_EKF, N_EKF)')
    prior, ikh, tmp, pn = work[0], work[1], work[2], work[3]
    k, xn = work[4, 0], work[4, 1]
    prior[:, :] = p
    prior[0, 0] += add_angle
    prior[1, 1] += add_velocity
    s = prior[0, 0] + r
    for i in range(n):
        k[i] = prior[i, 0] / s
    step = abs(k[3] * nu)
    if step > max_temperature_step:
        scale = max_temperature_step / step
        for i in range(n):
            k[i] *= scale
    for i in range(n):
        xn[i] = x[i] + k[i] * nu
        for j in range(n):
            ikh[i, j] = 1.0 if i == j else 0.0
        ikh[i, 0] -= k[i]
    _sandwich(ikh, prior, tmp, pn)
    for i in range(n):
        for j in range(n):
            pn[i, j] += r * k[i] * k[j]
    if not (_all_finite(xn) and _all_finite(pn)):
        return False
    _limit_state(xn)
    x[:] = xn
    for i in range(n):
        for j in range(n):
            p[i, j] = 0.5 * (pn[i, j] + pn[j, i])
    return True


_warm = False


def warm_up() -> None:
    """
    Load (or compile) every kernel now, not at the first sample (idempotent).

    The first call of a kernel in a process loads its machine code from the cache
    (about 0.5 s for all of them; a first compilation takes about 20 s); nodes do it
    at construction so that no deadline is missed once the loop runs.
    """
    global _warm
    if _warm:
        return
    c = np.ones(N_CONSTANTS)
    m = np.array([0.0, 1.0, 0.0, 1.0, 0.0, -1.0, -1.0])
    x = np.array([0.1, 0.0, 1e8, 30.0, 1.0, 0.0, 0.0])
    p = np.eye(N_EKF)
    plant_steps(c, m, 0.1, 0.0, 1e8, 30.0, 1.0, 1e-3, 1)
    rk4_step_xi(c, m, 0.1, 0.0, 1e8, 30.0, 1.0, 1.0, 1e-3, 0.0, 0.0)
    ekf_predict(c, m, x, p, np.zeros(N_EKF), 0.0, 1.0, 1e-3, 1,
                np.zeros((5, N_EKF, N_EKF)))
    ekf_fuse(x, p, 1e-6, 0.0, 0.0, 0.0, 1.0)
    ekf_fuse_work(x, p, 1e-6, 0.0, 0.0, 0.0, 1.0, np.zeros((5, N_EKF, N_EKF)))
    jacobian_xi(c, m, 0.1, 0.0, 1e8, 30.0, 1.0, 1.0, 0.0, 0.0, np.zeros((N_EKF, N_EKF)))
    process_noise(c, np.zeros(N_EKF), 0.0, 1.0, np.zeros((N_EKF, N_EKF)))
    derivatives(c, m, 0.1, 0.0, 1e8, 30.0, 1.0)
    derivatives_xi(c, m, 0.1, 0.0, 1e8, 30.0, 1.0, 1.0, 0.0, 0.0)
    xi_branch(c, m, 1e8, 30.0)
    xi_second(c, m, 1e8, 30.0)
    update_memory(c, m, 1e8, 30.0, 0.0, 0.0)
    rk4_step(c, m, 0.1, 0.0, 1e8, 30.0, 1.0, 1e-3)
    _warm = True

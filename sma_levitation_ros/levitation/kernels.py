# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Compiled per-sample kernels of the levitated plate: simulator, RK4, the LQG step.

Every function here runs once or several times per sample in a loop of up to 10 kHz,
so they are compiled with numba (cached on disk after the first import) and multiply
their small matrices with loops, not BLAS. They work on flat float arrays:

- the plant constants ``c`` (:func:`sim_constants`; scalars ``C_*``, blocks ``O_*``),
  filled by :class:`~.model.PlateSim`;
- the plant work array ``work`` (:data:`WORK_SHAPE`; rows ``W_*``): RK4 stages, the
  state before the last substep, and in row ``W_AUX`` the held accelerations, the gaps
  after the last substep and the magnet forces;
- the controller constants ``lc`` (:func:`lqg_constants`), filled by
  :class:`~.controllers.DiscreteLqg`.

:mod:`.model` and :mod:`.controllers` are the documented interface (equations in their
docstrings); :func:`closed_loop` is the core engine's sample loop
(:func:`~.closed_loop.simulate`) over these same functions.
"""

from __future__ import annotations

import math

from numba import njit
import numpy as np

N_UNITS = 5  #: units (and modes)
NX = 3 * N_UNITS  #: plant states [W, dW, I]
NY = 2 * N_UNITS  #: measurements [z, i]

# plant scalars
(C_K, C_TWO_K, C_R, C_L_LEAK, C_Z0, C_MIN_GAP, C_MAX_GAP, C_MAX_V) = range(8)
# plant blocks (offsets into c)
O_PHIC = 8                      #: diag(cos theta) Phi, (5, 5): z = O_PHIC W
O_MECH = O_PHIC + N_UNITS * N_UNITS         #: [-M^-1 K, -M^-1 C], (5, 10)
O_FORCE = O_MECH + N_UNITS * 2 * N_UNITS    #: -M^-1 Phi_c', (5, 5): modal acc. of the unit forces
O_OFFSET = O_FORCE + N_UNITS * N_UNITS      #: Z0 - Phi_c W_s, (5,): Z = O_PHIC W + O_OFFSET
O_GRAVITY = O_OFFSET + N_UNITS        #: M^-1 gravity load, (5,)
O_DIST = O_GRAVITY + N_UNITS          #: M^-1 phi at the disturbance point, (5,)
O_BIAS = O_DIST + N_UNITS             #: R I0, (5,)
O_XEQ = O_BIAS + N_UNITS              #: equilibrium [W_s, 0, I0], (15,)
N_CONSTANTS = O_XEQ + NX

# rows of the plant work array
W_K1, W_K2, W_K3, W_K4, W_XT, W_XPREV, W_AUX = range(7)
WORK_SHAPE = (7, NX)
#: columns of row W_AUX: held accelerations, gaps (m), magnet forces (N_UNITS)
A_ACC, A_GAP, A_FORCE = 0, N_UNITS, 2 * N_UNITS

_JIT = {'cache': True, 'nogil': True, 'error_model': 'numpy'}


def sim_constants(k: float, r: float, l_leak: float, z0: float, min_gap: float,
                  max_gap: float, max_voltage: float, phic: np.ndarray, mech: np.ndarray,
                  force_map: np.ndarray, gap_offset: np.ndarray, gravity: np.ndarray,
                  dist_map: np.ndarray, bias: np.ndarray, x_eq: np.ndarray) -> np.ndarray:
    """Pack the plant constants into the flat array ``c`` the kernels read."""
    c = np.zeros(N_CONSTANTS)
    c[[C_K, C_TWO_K, C_R, C_L_LEAK, C_Z0, C_MIN_GAP, C_MAX_GAP, C_MAX_V]] = (
        k, 2.0 * k, r, l_leak, z0, min_gap, max_gap, max_voltage)
    for off, block in ((O_PHIC, phic), (O_MECH, mech), (O_FORCE, force_map),
                       (O_OFFSET, gap_offset), (O_GRAVITY, gravity), (O_DIST, dist_map),
                       (O_BIAS, bias), (O_XEQ, x_eq)):
        flat = np.ascontiguousarray(block, dtype=float).ravel()
        c[off:off + flat.size] = flat
    return c


# ------------------------------------------------------------------------ plant

@njit(**_JIT)
def gaps(c, x, out):
    """Write the true gaps Z_n = (Phi_c W)_n + offset_n (m) into ``out`` (5,)."""
    for i in range(N_UNITS):
        s = 0.0
        for j in range(N_UNITS):
            s += c[O_PHIC + N_UNITS * i + j] * x[j]
        out[i] = s + c[O_OFFSET + i]


@njit(**_JIT)
def truth(c, x, out):
    """
    Write the ground truth into ``out`` (15,).

    Gap displacements Z - Z0 (m), dynamic currents I - I0 (A), modal displacements
    W - W_s (m).
    """
    gaps(c, x, out)
    z0 = c[C_Z0]
    for i in range(N_UNITS):
        out[i] -= z0
        out[N_UNITS + i] = x[2 * N_UNITS + i] - c[O_XEQ + 2 * N_UNITS + i]
        out[2 * N_UNITS + i] = x[i] - c[O_XEQ + i]


@njit(**_JIT)
def hold_accelerations(c, force, acc):
    """
    Write the modal accelerations held over a sample into ``acc`` (5,).

    Gravity and the disturbance point force ``force`` (N_UNITS, downward).
    """
    for i in range(N_UNITS):
        acc[i] = c[O_DIST + i] * force + c[O_GRAVITY + i]


@njit(**_JIT)
def clamp_voltage(c, command, out):
    """
    Write the total coil voltages R I0 + v, clamped to +-max_voltage, into ``out``.

    ``out`` (5,) in V. A non-finite command ``v`` gives the bias voltage on that channel.
    """
    lim = c[C_MAX_V]
    for i in range(N_UNITS):
        v = command[i]
        if not math.isfinite(v):
            v = 0.0
        v += c[O_BIAS + i]
        out[i] = min(max(v, -lim), lim)


@njit(**_JIT)
def rates(c, x, volt, acc, out, frc):
    """
    dx/dt into ``out`` (15,) at the absolute state ``x``.

    ``volt``: total coil voltages (V); ``acc``: held modal accelerations
    (:func:`hold_accelerations`); ``frc`` (5,): scratch, left holding the magnet forces.
    Magnets F = k (I/Z)^2 at Z clamped to min_gap, coils
    ``(2k/Z + L_leak) dI/dt = V - R I + 2k (I/Z) (dZ/Z)``.
    """
    k, two_k, r, l_leak = c[C_K], c[C_TWO_K], c[C_R], c[C_L_LEAK]
    min_gap = c[C_MIN_GAP]
    for i in range(N_UNITS):
        z = 0.0
        dz = 0.0
        for j in range(N_UNITS):
            p = c[O_PHIC + N_UNITS * i + j]
            z += p * x[j]
            dz += p * x[N_UNITS + j]
        z += c[O_OFFSET + i]
        inv = 1.0 / max(z, min_gap)
        cur = x[2 * N_UNITS + i]
        i_z = cur * inv
        frc[i] = i_z * i_z * k
        out[2 * N_UNITS + i] = ((cur * -r + volt[i] + dz * inv * i_z * two_k)
                                / (inv * two_k + l_leak))
    for i in range(N_UNITS):
        a = 0.0
        for j in range(2 * N_UNITS):
            a += c[O_MECH + 2 * N_UNITS * i + j] * x[j]
        a += acc[i]
        f = 0.0
        for j in range(N_UNITS):
            f += c[O_FORCE + N_UNITS * i + j] * frc[j]
        out[N_UNITS + i] = a + f
        out[i] = x[N_UNITS + i]


@njit(**_JIT)
def _all_finite(a):
    for v in a:
        if not math.isfinite(v):
            return False
    return True


@njit(**_JIT)
def step(c, x, volt, work, command, force, h, substeps):
    """
    Advance ``x`` (in place) by one sample.

    Clamp ``command`` (dynamic V) into ``volt``, hold it and ``force``, and take
    ``substeps`` RK4 steps of ``h`` seconds.

    Returns -1, or the index of the substep after which a gap left
    (min_gap, max_gap) or the state stopped being finite (a touchdown: ``x`` is the
    state after that substep, ``work[W_XPREV]`` the one before).
    """
    clamp_voltage(c, command, volt)
    aux = work[W_AUX]
    acc = aux[A_ACC:A_ACC + N_UNITS]
    gap = aux[A_GAP:A_GAP + N_UNITS]
    frc = aux[A_FORCE:A_FORCE + N_UNITS]
    hold_accelerations(c, force, acc)
    k1, k2, k3, k4 = work[W_K1], work[W_K2], work[W_K3], work[W_K4]
    xt, xprev = work[W_XT], work[W_XPREV]
    half = 0.5 * h
    sixth = h / 6.0
    min_gap, max_gap = c[C_MIN_GAP], c[C_MAX_GAP]
    for s in range(substeps):
        xprev[:] = x
        rates(c, x, volt, acc, k1, frc)
        for j in range(NX):
            xt[j] = k1[j] * half + x[j]
        rates(c, xt, volt, acc, k2, frc)
        for j in range(NX):
            xt[j] = k2[j] * half + x[j]
        rates(c, xt, volt, acc, k3, frc)
        for j in range(NX):
            xt[j] = k3[j] * h + x[j]
        rates(c, xt, volt, acc, k4, frc)
        for j in range(NX):
            x[j] += (k1[j] + (k2[j] + k3[j]) * 2.0 + k4[j]) * sixth
        gaps(c, x, gap)
        ok = _all_finite(x)
        for i in range(N_UNITS):
            # a NaN fails both comparisons
            if not (gap[i] > min_gap and gap[i] < max_gap):
                ok = False
        if not ok:
            return s
    return -1


@njit(**_JIT)
def measure(c, x, noise, out):
    """
    Write the measurement [z (m), i (A)] into ``out`` (10,).

    True gap displacements and dynamic currents plus ``noise`` (10,).
    """
    gaps(c, x, out)
    z0 = c[C_Z0]
    for i in range(N_UNITS):
        out[i] = out[i] - z0 + noise[i]
        out[N_UNITS + i] = x[2 * N_UNITS + i] - c[O_XEQ + 2 * N_UNITS + i] + noise[N_UNITS + i]


# ------------------------------------------------------------------------ controller

def lqg_constants(a_corr: np.ndarray, observer_gain: np.ndarray, gain: np.ndarray,
                  phi: np.ndarray, gamma: np.ndarray, v_min: np.ndarray,
                  v_max: np.ndarray) -> np.ndarray:
    """
    Pack the controller's matrices into the flat array ``lc`` :func:`lqg_update` reads.

    Order: A_corr (n, n), L (n, 10), K (5, n), Phi (n, n), Gamma (n, 5), v_min, v_max.
    """
    return np.concatenate([np.ascontiguousarray(a, dtype=float).ravel()
                           for a in (a_corr, observer_gain, gain, phi, gamma, v_min, v_max)])


@njit(**_JIT)
def lqg_update(lc, x_pred, x_est, y, v):
    """
    Run one observer + LQR sample (see :class:`~.controllers.DiscreteLqg`).

    ``x_est = A_corr x_pred + L y``, ``v = clamp(-K x_est)``,
    ``x_pred = Phi x_est + Gamma v``, all in place. Returns True if ``-K x_est`` was
    outside [v_min, v_max] on some channel.
    """
    n = x_pred.shape[0]
    m = v.shape[0]
    p = y.shape[0]
    o_l = n * n
    o_k = o_l + n * p
    o_phi = o_k + m * n
    o_g = o_phi + n * n
    o_lo = o_g + n * m
    o_hi = o_lo + m
    for i in range(n):
        s = 0.0
        for j in range(n):
            s += lc[n * i + j] * x_pred[j]
        t = 0.0
        for j in range(p):
            t += lc[o_l + p * i + j] * y[j]
        x_est[i] = s + t
    saturated = False
    for i in range(m):
        s = 0.0
        for j in range(n):
            s += lc[o_k + n * i + j] * x_est[j]
        u = -s
        lo, hi = lc[o_lo + i], lc[o_hi + i]
        if u < lo or u > hi:
            saturated = True
        v[i] = min(max(u, lo), hi)
    for i in range(n):
        s = 0.0
        for j in range(n):
            s += lc[o_phi + n * i + j] * x_est[j]
        t = 0.0
        for j in range(m):
            t += lc[o_g + m * i + j] * v[j]
        x_pred[i] = s + t
    return saturated


# ------------------------------------------------------------------------ loop

@njit(**_JIT)
def closed_loop(c, x, volt, work, h, substeps, lc, x_pred, x_est, v, meas, noise,
                noise_pos, dist, dist_pos, time, ts, data, k, k_end):
    """
    Run the core engine's samples ``k .. k_end - 1`` (:func:`~.closed_loop.simulate`).

    Per sample: record t and the truth in ``data[k]``, measure (noise row
    ``noise[noise_pos]``, if ``noise`` has rows), controller, step with the disturbance
    ``dist[dist_pos]`` (if ``dist`` has entries, else 0 N_UNITS), record the applied dynamic
    voltages. Stops early when a used draw buffer runs out (the caller refills it) or
    at a touchdown.

    :return: (next k, substep of the touchdown or -1, time, noise_pos, dist_pos,
        saturated samples, last sample saturated, last force).
    """
    tr = np.empty(NX)
    zero = np.zeros(NY)
    use_noise = noise.shape[0] > 0
    use_dist = dist.shape[0] > 0
    count = 0
    sat = False
    force = 0.0
    while k < k_end:
        if (use_noise and noise_pos >= noise.shape[0]) or (use_dist
                                                           and dist_pos >= dist.shape[0]):
            break
        row = data[k]
        row[0] = time
        truth(c, x, tr)
        for i in range(2 * N_UNITS):
            row[1 + i] = tr[i]
        for i in range(N_UNITS):
            row[1 + 3 * N_UNITS + i] = tr[2 * N_UNITS + i]
        if use_noise:
            measure(c, x, noise[noise_pos], meas)
            noise_pos += 1
        else:
            measure(c, x, zero, meas)
        sat = lqg_update(lc, x_pred, x_est, meas, v)
        if sat:
            count += 1
        force = 0.0
        if use_dist:
            force = dist[dist_pos]
            dist_pos += 1
        s = step(c, x, volt, work, v, force, h, substeps)
        for i in range(N_UNITS):
            row[1 + 2 * N_UNITS + i] = volt[i] - c[O_BIAS + i]
        if s >= 0:
            return k, s, time, noise_pos, dist_pos, count, sat, force
        time += ts
        k += 1
    return k, -1, time, noise_pos, dist_pos, count, sat, force


# ------------------------------------------------------------------------ warm-up

_warm = False


def kernels() -> tuple:
    """Return every compiled kernel of this module (to check their ``signatures``)."""
    return (gaps, truth, hold_accelerations, clamp_voltage, rates, _all_finite, step,
            measure, lqg_update, closed_loop)


def warm_up() -> None:
    """
    Load (or compile) every kernel now, not at the first sample (idempotent).

    The first call of a kernel in a process loads its machine code from the cache;
    a first compilation takes tens of seconds. The plant and the controllers call this
    at construction so that no node misses a deadline once its loop runs.
    """
    global _warm
    if _warm:
        return
    c = np.zeros(N_CONSTANTS)
    c[C_MIN_GAP], c[C_MAX_GAP], c[C_MAX_V], c[C_Z0] = 1e-3, 1.0, 1.0, 0.5
    x = np.zeros(NX)
    volt = np.zeros(N_UNITS)
    work = np.zeros(WORK_SHAPE)
    out = np.zeros(NX)
    gaps(c, x, out)
    truth(c, x, out)
    hold_accelerations(c, 0.0, volt)
    clamp_voltage(c, volt, volt)
    rates(c, x, volt, volt, out, np.zeros(N_UNITS))
    _all_finite(x)
    step(c, x, volt, work, np.zeros(N_UNITS), 0.0, 1e-4, 1)
    meas = np.zeros(NY)
    measure(c, x, np.zeros(NY), meas)
    lc = lqg_constants(np.eye(NX), np.zeros((NX, NY)), np.zeros((N_UNITS, NX)), np.eye(NX),
                       np.zeros((NX, N_UNITS)), -np.ones(N_UNITS), np.ones(N_UNITS))
    x_pred, x_est, v = np.zeros(NX), np.zeros(NX), np.zeros(N_UNITS)
    lqg_update(lc, x_pred, x_est, meas, v)
    data = np.zeros((2, 1 + 4 * N_UNITS))
    for noise, dist in ((np.zeros((1, NY)), np.zeros(1)), (np.zeros((0, NY)), np.zeros(0))):
        closed_loop(c, x, volt, work, 1e-4, 1, lc, x_pred, x_est, v, meas, noise, 0, dist,
                    0, 0.0, 1e-4, data, 0, 2)
    _warm = True

# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Compiled per-sample kernels of the levitated plate: simulator, RK4, the LQG step.

Every function here runs once or several times per sample in a loop of up to 10 kHz,
so they are compiled with numba (cached on disk after the first import) and multiply
their small matrices with loops, not BLAS. They work on flat float arrays:

- the plant constants ``c`` (:func:`sim_constants`; scalars ``C_*``, blocks at the
  offsets of :func:`layout` for the model's M modal coordinates), filled by
  :class:`~.model.PlateSim`; the plant state is ``[W (M), dW (M), I (5)]``;
- the plant work array ``work`` (``WORK_ROWS`` x :func:`work_width`; rows ``W_*``): RK4
  stages, the state before the last substep, and in row ``W_AUX`` the held
  accelerations (M), the gaps after the last substep (5) and the magnet forces (5);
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

N_UNITS = 5     #: units (and the seed's modes)
NY = 2 * N_UNITS  #: measurements [z, i]
NT = 3 * N_UNITS  #: ground truth [z, i, seed-shape coordinates]

# plant scalars (C_M: the number M of modal coordinates, as a float)
(C_K, C_TWO_K, C_R, C_L_LEAK, C_Z0, C_MIN_GAP, C_MAX_GAP, C_MAX_V, C_M) = range(9)
#: first block offset; the blocks follow in :func:`layout` order
O_BLOCKS = 10

# rows of the plant work array (width :func:`work_width`)
W_K1, W_K2, W_K3, W_K4, W_XT, W_XPREV, W_AUX = range(7)
WORK_ROWS = 7
#: columns of row W_AUX: held accelerations (M), then gaps (m, 5), magnet forces (N, 5)
A_ACC = 0

_JIT = {'cache': True, 'nogil': True, 'error_model': 'numpy',
        'fastmath': {'reassoc', 'contract'}}   # vectorised sums; NaN and inf kept exact


@njit(**_JIT)
def layout(m):
    """
    Offsets of the plant blocks in ``c`` for ``m`` modal coordinates.

    ``(phic, k, c, force, offset, static, dist, bias, xeq, seed, total)``:
    (diag(cos theta) Phi)' (m, 5: per mode its five gap weights), -K/M (m), -C/M (m)
    (diagonal mechanics), -M^-1 Phi_c' (m, 5), Z0 - Phi_c W_s (5), M^-1 static load (m),
    M^-1 phi at the disturbance point (m), R I0 (5), equilibrium [W_s, 0, I0] (2m + 5),
    seed-shape projection (5, m); the last is the length of ``c``.
    """
    o_phic = O_BLOCKS
    o_k = o_phic + N_UNITS * m
    o_c = o_k + m
    o_force = o_c + m
    o_offset = o_force + N_UNITS * m
    o_static = o_offset + N_UNITS
    o_dist = o_static + m
    o_bias = o_dist + m
    o_xeq = o_bias + N_UNITS
    o_seed = o_xeq + 2 * m + N_UNITS
    return (o_phic, o_k, o_c, o_force, o_offset, o_static, o_dist, o_bias, o_xeq, o_seed,
            o_seed + N_UNITS * m)


def work_width(m: int) -> int:
    """Columns of the work array for ``m`` coordinates (states, or the aux row's needs)."""
    return max(2 * m + N_UNITS, m + 2 * N_UNITS)


def sim_constants(k: float, r: float, l_leak: float, z0: float, min_gap: float,
                  max_gap: float, max_voltage: float, phic: np.ndarray, stiffness: np.ndarray,
                  damping: np.ndarray, force_map: np.ndarray, gap_offset: np.ndarray,
                  static: np.ndarray, dist_map: np.ndarray, bias: np.ndarray,
                  x_eq: np.ndarray, seed: np.ndarray) -> np.ndarray:
    """
    Pack the plant constants into the flat array ``c`` the kernels read.

    ``stiffness`` and ``damping`` are the diagonals of -M^-1 K and -M^-1 C (m,).
    """
    m = int(np.asarray(stiffness).size)
    offsets = layout(m)
    c = np.zeros(offsets[-1])
    c[[C_K, C_TWO_K, C_R, C_L_LEAK, C_Z0, C_MIN_GAP, C_MAX_GAP, C_MAX_V, C_M]] = (
        k, 2.0 * k, r, l_leak, z0, min_gap, max_gap, max_voltage, float(m))
    for off, block in zip(offsets[:-1], (phic.T, stiffness, damping, force_map, gap_offset,
                                         static, dist_map, bias, x_eq, seed)):
        flat = np.ascontiguousarray(block, dtype=float).ravel()
        c[off:off + flat.size] = flat
    return c


# ------------------------------------------------------------------------ plant

@njit(**_JIT)
def gaps(c, x, out):
    """Write the true gaps Z_n = (Phi_c W)_n + offset_n (m) into ``out`` (5,)."""
    m = int(c[C_M])
    lo = layout(m)
    _gaps(c, x, out, m, lo[0], lo[4])


@njit(**_JIT)
def _gaps(c, x, out, m, o_phic, o_offset):
    z0 = z1 = z2 = z3 = z4 = 0.0
    for j in range(m):
        col = o_phic + N_UNITS * j
        w = x[j]
        z0 += c[col] * w
        z1 += c[col + 1] * w
        z2 += c[col + 2] * w
        z3 += c[col + 3] * w
        z4 += c[col + 4] * w
    out[0] = z0 + c[o_offset]
    out[1] = z1 + c[o_offset + 1]
    out[2] = z2 + c[o_offset + 2]
    out[3] = z3 + c[o_offset + 3]
    out[4] = z4 + c[o_offset + 4]


@njit(**_JIT)
def truth(c, x, out):
    """
    Write the ground truth into ``out`` (15,).

    Gap displacements Z - Z0 (m), dynamic currents I - I0 (A), and the deflection's
    components along the seed's five shapes, about the equilibrium (m).
    """
    gaps(c, x, out)
    m = int(c[C_M])
    lo = layout(m)
    o_xeq, o_seed = lo[8], lo[9]
    z0 = c[C_Z0]
    for i in range(N_UNITS):
        out[i] -= z0
        out[N_UNITS + i] = x[2 * m + i] - c[o_xeq + 2 * m + i]
        s = 0.0
        for j in range(m):
            s += c[o_seed + m * i + j] * (x[j] - c[o_xeq + j])
        out[2 * N_UNITS + i] = s


@njit(**_JIT)
def hold_accelerations(c, force, acc):
    """
    Write the modal accelerations held over a sample into ``acc`` (M,).

    The static load and the disturbance point force ``force`` (N, downward).
    """
    m = int(c[C_M])
    lo = layout(m)
    o_static, o_dist = lo[5], lo[6]
    for i in range(m):
        acc[i] = c[o_dist + i] * force + c[o_static + i]


@njit(**_JIT)
def clamp_voltage(c, command, out):
    """
    Write the total coil voltages R I0 + v, clamped to +-max_voltage, into ``out``.

    ``out`` (5,) in V. A non-finite command ``v`` gives the bias voltage on that channel.
    """
    lim = c[C_MAX_V]
    o_bias = layout(int(c[C_M]))[7]
    for i in range(N_UNITS):
        v = command[i]
        if not math.isfinite(v):
            v = 0.0
        v += c[o_bias + i]
        out[i] = min(max(v, -lim), lim)


@njit(**_JIT)
def rates(c, x, volt, acc, out, frc):
    """
    dx/dt into ``out`` (2M + 5,) at the absolute state ``x``.

    ``volt``: total coil voltages (V); ``acc``: held modal accelerations
    (:func:`hold_accelerations`); ``frc`` (5,): scratch, left holding the magnet forces.
    Magnets F = k (I/Z)^2 at Z clamped to min_gap, coils
    ``(2k/Z + L_leak) dI/dt = V - R I + 2k (I/Z) (dZ/Z)``; diagonal modal mechanics.
    """
    m = int(c[C_M])
    lo = layout(m)
    _rates(c, x, volt, acc, out, frc, m, lo[0], lo[1], lo[2], lo[3], lo[4])


@njit(**_JIT)
def _rates(c, x, volt, acc, out, frc, m, o_phic, o_k, o_c, o_force, o_offset):
    """:func:`rates` with the layout offsets given (the RK4 loop computes them once)."""
    k, two_k, r, l_leak = c[C_K], c[C_TWO_K], c[C_R], c[C_L_LEAK]
    min_gap = c[C_MIN_GAP]
    # gaps and their rates: ten independent sums over the modes
    _gaps(c, x, frc, m, o_phic, o_offset)
    d0 = d1 = d2 = d3 = d4 = 0.0
    for j in range(m):
        col = o_phic + N_UNITS * j
        v = x[m + j]
        d0 += c[col] * v
        d1 += c[col + 1] * v
        d2 += c[col + 2] * v
        d3 += c[col + 3] * v
        d4 += c[col + 4] * v
    cur_out = 2 * m          # the gap rates wait in the current rates' slots
    out[cur_out], out[cur_out + 1], out[cur_out + 2] = d0, d1, d2
    out[cur_out + 3], out[cur_out + 4] = d3, d4
    for i in range(N_UNITS):
        z = frc[i]
        dz = out[cur_out + i]
        inv = 1.0 / max(z, min_gap)
        cur = x[2 * m + i]
        i_z = cur * inv
        frc[i] = i_z * i_z * k
        out[2 * m + i] = ((cur * -r + volt[i] + dz * inv * i_z * two_k)
                          / (inv * two_k + l_leak))
    f0, f1, f2, f3, f4 = frc[0], frc[1], frc[2], frc[3], frc[4]
    for j in range(m):
        a = c[o_k + j] * x[j] + c[o_c + j] * x[m + j]
        a += acc[j]
        col = o_force + N_UNITS * j
        f = c[col] * f0
        f += c[col + 1] * f1
        f += c[col + 2] * f2
        f += c[col + 3] * f3
        f += c[col + 4] * f4
        out[m + j] = a + f
        out[j] = x[m + j]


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
    m = int(c[C_M])
    nx = 2 * m + N_UNITS
    lo = layout(m)
    o_phic, o_k, o_c, o_force, o_offset = lo[0], lo[1], lo[2], lo[3], lo[4]
    aux = work[W_AUX]
    acc = aux[A_ACC:A_ACC + m]
    gap = aux[m:m + N_UNITS]
    frc = aux[m + N_UNITS:m + 2 * N_UNITS]
    hold_accelerations(c, force, acc)
    k1, k2, k3, k4 = work[W_K1], work[W_K2], work[W_K3], work[W_K4]
    xt, xprev = work[W_XT], work[W_XPREV]
    half = 0.5 * h
    sixth = h / 6.0
    min_gap, max_gap = c[C_MIN_GAP], c[C_MAX_GAP]
    for s in range(substeps):
        xprev[:nx] = x
        _rates(c, x, volt, acc, k1, frc, m, o_phic, o_k, o_c, o_force, o_offset)
        for j in range(nx):
            xt[j] = k1[j] * half + x[j]
        _rates(c, xt, volt, acc, k2, frc, m, o_phic, o_k, o_c, o_force, o_offset)
        for j in range(nx):
            xt[j] = k2[j] * half + x[j]
        _rates(c, xt, volt, acc, k3, frc, m, o_phic, o_k, o_c, o_force, o_offset)
        for j in range(nx):
            xt[j] = k3[j] * h + x[j]
        _rates(c, xt, volt, acc, k4, frc, m, o_phic, o_k, o_c, o_force, o_offset)
        for j in range(nx):
            x[j] += (k1[j] + (k2[j] + k3[j]) * 2.0 + k4[j]) * sixth
        _gaps(c, x, gap, m, o_phic, o_offset)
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
    m = int(c[C_M])
    o_xeq = layout(m)[8]
    z0 = c[C_Z0]
    for i in range(N_UNITS):
        out[i] = out[i] - z0 + noise[i]
        out[N_UNITS + i] = x[2 * m + i] - c[o_xeq + 2 * m + i] + noise[N_UNITS + i]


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
                noise_pos, dist, dist_pos, time, ts, data, k, k_end, held, applied):
    """
    Run the core engine's samples ``k .. k_end - 1`` (:func:`~.closed_loop.simulate`).

    Per sample: record t and the truth in ``data[k]``, measure (noise row
    ``noise[noise_pos]``, if ``noise`` has rows), controller, step with the disturbance
    ``dist[dist_pos]`` (if ``dist`` has entries, else 0 N), record the applied dynamic
    voltages. The step applies the controller's voltages, copied into ``applied``, unless
    ``held`` has entries and ``held[k]`` is set: then ``applied`` (the previous sample's
    command) holds, as an amplifier holds a late command. Stops early when a used draw
    buffer runs out (the caller refills it) or at a touchdown.

    :return: (next k, substep of the touchdown or -1, time, noise_pos, dist_pos,
        saturated samples, last sample saturated, last force).
    """
    tr = np.empty(NT)
    zero = np.zeros(NY)
    o_bias = layout(int(c[C_M]))[7]
    use_noise = noise.shape[0] > 0
    use_dist = dist.shape[0] > 0
    use_held = held.shape[0] > 0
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
        if not (use_held and held[k]):
            for i in range(N_UNITS):
                applied[i] = v[i]
        s = step(c, x, volt, work, applied, force, h, substeps)
        for i in range(N_UNITS):
            row[1 + 2 * N_UNITS + i] = volt[i] - c[o_bias + i]
        if s >= 0:
            return k, s, time, noise_pos, dist_pos, count, sat, force
        time += ts
        k += 1
    return k, -1, time, noise_pos, dist_pos, count, sat, force


# ------------------------------------------------------------------------ warm-up

_warm = False


def kernels() -> tuple:
    """Return every compiled kernel of this module (to check their ``signatures``)."""
    return (layout, gaps, _gaps, truth, hold_accelerations, clamp_voltage, rates, _rates,
            _all_finite, step, measure, lqg_update, closed_loop)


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
    m = N_UNITS
    nx = 2 * m + N_UNITS
    c = sim_constants(1.0, 1.0, 0.0, 0.5, 1e-3, 1.0, 1.0, np.zeros((N_UNITS, m)), np.zeros(m),
                      np.zeros(m), np.zeros((m, N_UNITS)), np.full(N_UNITS, 0.5), np.zeros(m),
                      np.zeros(m), np.zeros(N_UNITS), np.zeros(nx), np.zeros((N_UNITS, m)))
    x = np.zeros(nx)
    volt = np.zeros(N_UNITS)
    work = np.zeros((WORK_ROWS, work_width(m)))
    out = np.zeros(nx)
    layout(m)
    gaps(c, x, out)
    truth(c, x, out)
    hold_accelerations(c, 0.0, out)
    clamp_voltage(c, volt, volt)
    rates(c, x, volt, out, np.zeros(nx), np.zeros(N_UNITS))
    lo = layout(m)
    _gaps(c, x, volt, m, lo[0], lo[4])
    _rates(c, x, volt, out, np.zeros(nx), np.zeros(N_UNITS), m, lo[0], lo[1], lo[2], lo[3], lo[4])
    _all_finite(x)
    step(c, x, volt, work, np.zeros(N_UNITS), 0.0, 1e-4, 1)
    meas = np.zeros(NY)
    measure(c, x, np.zeros(NY), meas)
    nc = 3 * N_UNITS            # a controller of the five-mode model's size
    lc = lqg_constants(np.eye(nc), np.zeros((nc, NY)), np.zeros((N_UNITS, nc)), np.eye(nc),
                       np.zeros((nc, N_UNITS)), -np.ones(N_UNITS), np.ones(N_UNITS))
    x_pred, x_est, v = np.zeros(nc), np.zeros(nc), np.zeros(N_UNITS)
    lqg_update(lc, x_pred, x_est, meas, v)
    data = np.zeros((2, 1 + 4 * N_UNITS))
    for noise, dist in ((np.zeros((1, NY)), np.zeros(1)), (np.zeros((0, NY)), np.zeros(0))):
        closed_loop(c, x, volt, work, 1e-4, 1, lc, x_pred, x_est, v, meas, noise, 0, dist,
                    0, 0.0, 1e-4, data, 0, 2, np.zeros(2, dtype=np.bool_), np.zeros(N_UNITS))
    _warm = True

# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Compiled per-sample logic of the SMA loop's parts, and the core engine's sample loop.

The estimator's gating, onset correction and bookkeeping (:class:`~.ekf.SmaEkf`), the
heating governor (:class:`~.governor.HeatingGovernor`), the sliding-mode law
(:class:`~.sliding_mode.SlidingModeController`), the amplifier and the sensor
(:class:`~.plant.SmaArmPlant`) are numba functions on the float arrays those classes
hold; the classes call them one at a time (the ROS nodes), :func:`closed_loop` calls
them all for every sample (:func:`~.closed_loop.simulate`). Array layouts are the
index constants below (``EP_``, ``ES_``, ``GP_``, ``SM_``, ``SS_``, ``SP_``, ``PS_``);
the model equations and the EKF algebra are in
:mod:`.kernels`, the PID law in :func:`..control.pid.pid_update`.
"""

from __future__ import annotations

import math

from numba import njit
import numpy as np

from . import kernels as K
from ..control.pid import G_HI, N_GAINS, N_STATE, pid_update

_JIT = K._JIT
_TWO_PI = 2.0 * math.pi

# estimator parameters: gate sigma^2, gate_max_consecutive, onset_std, onset_std^2,
# onset_fraction, q_fraction, onset_q_fraction, angle noise variance, the largest
# temperature step of one fusion (degC; inf: none), the re-acquisition time (s), and
# 2.0: the exponent of a square as Python computes it (libm pow, which may differ from
# v * v in the last bit; an exponent read at run time is not folded into v * v)
(EP_GATE2, EP_GATE_MAX, EP_ONSET_STD, EP_ONSET_VAR, EP_ONSET_FRACTION, EP_Q_FRACTION,
 EP_ONSET_Q_FRACTION, EP_R, EP_MAX_T_STEP, EP_REACQUIRE_TIME, EP_TWO) = range(11)
N_EKF_PARAMS = 11
# estimator status: onset seen (1.0), consecutive gated measurements, last innovation
# (rad) and its NIS, then the health counters
(ES_ONSET_SEEN, ES_GATED_RUN, ES_INNOVATION, ES_NIS, ES_UPDATES, ES_GATED, ES_REACQUIRED,
 ES_REJECTED, ES_RESETS, ES_ONSET_CORRECTIONS) = range(10)
N_EKF_STATUS = 10

# governor parameters (standard deviations squared as the governor uses them)
(GP_KINETICS_VAR, GP_CALIBRATED_VAR, GP_MARGIN_STD, GP_RATE, GP_HOLD_MARGIN,
 GP_HOLD_TIME) = range(6)
N_GOVERNOR = 6

# sliding-mode parameters: the controller's arm model, then the law's gains
(SM_G_TORQUE, SM_K_SPRING, SM_PRELOAD, SM_DAMPING, SM_INERTIA, SM_K_SIGMA, SM_OVER_TRAVEL,
 SM_SLOPE, SM_BOUNDARY, SM_GAIN, SM_MAX_STRESS, SM_HOLD_ERROR) = range(12)
N_SMC = 12
# sliding-mode status: the last surface value, saturated (1.0)
SS_SURFACE, SS_SATURATED = range(2)
N_SMC_STATUS = 2

# sensor and amplifier parameters
(SP_NOISE_STD, SP_MAX_VOLTAGE, SP_SUBSTEPS, SP_MAX_TEMPERATURE, SP_HYSTERESIS, SP_COUNTS,
 SP_DAC, SP_DELAY) = range(8)
N_SENSOR = 8
# amplifier status: cut off (1.0), cut-offs so far, the voltage applied over the last
# step (V), the next slot of the transport-delay ring
PS_CUT_OFF, PS_CUTOFFS, PS_VOLTAGE, PS_SLOT = range(4)
N_PLANT_STATUS = 4


@njit(**_JIT)
def _min(a, b):
    """Python's ``min(a, b)`` (a unless b < a: the same NaN and signed-zero choices)."""
    return b if b < a else a


@njit(**_JIT)
def _max(a, b):
    """Python's ``max(a, b)``."""
    return b if b > a else a


# ------------------------------------------------------------------------ estimator
@njit(**_JIT)
def on_virgin_curve(m):
    """Whether fully martensitic with no transformation since (the first heating)."""
    return m[K.M_HEATING] != 0.0 and m[K.M_XI_M] >= 1.0 and m[K.M_CAP] >= 1.0


@njit(**_JIT)
def heating_curve_temperature(c, m, sigma, xi):
    """
    Temperature (degC) where the active heating curve gives ``xi`` at stress ``sigma`` (Pa).

    At or above the curve's starting fraction: where the band starts, A_s + sigma / C_A.
    """
    start = c[K.C_A_S] + sigma / c[K.C_C_A]
    xi_m = m[K.M_XI_M]
    if xi_m <= 1e-9:            # nothing left to transform
        return start
    arg = _min(_max(2.0 * xi / xi_m - 1.0, -1.0), 1.0)
    return start + math.acos(arg) / c[K.C_AA]


@njit(**_JIT)
def ekf_onset(c, m, x, p, ep, es):
    """
    Place T on the heating curve at the first transformation from fully martensitic.

    Until then the filter predicts no transformation, so on the virgin heating curve
    (fully martensitic, no transformation since) the first motion is explained by xi
    alone, wherever T-hat is: below the band (the wire is hotter, or transforms
    earlier, than the model thought) or already inside it (a colder wire). T is
    measured as the curve's temperature for that xi, with variance onset_std^2; its
    correlation with the ambient offset (the wire started at ambient) corrects that
    too. Afterwards the model's kinetics predict, and a T-hat on or past the curve's
    start is no onset. :func:`ekf_update_step` calls it after each fusion.

    Returns True when it corrected ``x`` and ``p`` (in place).
    """
    if not on_virgin_curve(m) or x[4] > 1.0 - ep[EP_ONSET_FRACTION]:
        return False                # no motion yet
    if es[ES_ONSET_SEEN] != 0.0 and x[3] >= heating_curve_temperature(c, m, x[2], 1.0):
        return False                # the model transforms too
    es[ES_ONSET_SEEN] = 1.0
    target = heating_curve_temperature(c, m, x[2], x[4])
    n = K.N_EKF
    r = ep[EP_ONSET_VAR]
    k = p[:, 3] / (p[3, 3] + r)
    ikh = np.eye(n)
    ikh[:, 3] -= k
    d = target - x[3]
    for i in range(n):
        x[i] += k[i] * d
    pn = np.empty((n, n))
    K._sandwich(ikh, p, np.empty((n, n)), pn)
    for i in range(n):
        for j in range(n):
            pn[i, j] += r * (k[i] * k[j])
    for i in range(n):
        for j in range(n):
            p[i, j] = 0.5 * (pn[i, j] + pn[j, i])
    es[ES_ONSET_CORRECTIONS] += 1.0
    return True


@njit(**_JIT)
def ekf_predict_step(c, c_no_onset, m, x, p, q, ep, es, voltage, dt, substeps, work):
    """
    Propagate over ``dt`` (s) with the applied ``voltage`` (V) (:meth:`.ekf.SmaEkf.predict`).

    Until the onset is seen the model without a transformation (``c_no_onset``) predicts,
    with the onset's process noise once T-hat reaches the band. Returns False if refused
    (counted in ``es``).
    """
    if not (math.isfinite(voltage) and math.isfinite(dt)) or dt <= 0.0:
        es[ES_REJECTED] += 1.0
        return False
    seen = es[ES_ONSET_SEEN] != 0.0
    qf = ep[EP_Q_FRACTION]
    if not seen and x[3] >= heating_curve_temperature(c, m, x[2], 1.0):
        qf = ep[EP_ONSET_Q_FRACTION]    # the band may start here: xi follows fast
    if K.ekf_predict(c if seen else c_no_onset, m, x, p, q, qf, voltage, dt, substeps, work):
        return True
    es[ES_RESETS] += 1.0
    return False


@njit(**_JIT)
def ekf_update_step(c, m, x, p, ep, es, theta_measured, work):
    """
    Fuse one angle measurement (rad) (:meth:`.ekf.SmaEkf.update`); False if refused or gated.

    ``work``: scratch of shape (5, N_EKF, N_EKF).

    A persistent run of gated measurements re-acquires: the angle and velocity variances
    are widened by the innovation before the fusion.
    """
    if not (math.isfinite(theta_measured) and abs(theta_measured) <= _TWO_PI):
        es[ES_REJECTED] += 1.0
        return False
    r = ep[EP_R]
    s = p[0, 0] + r
    nu = theta_measured - x[0]
    nis = nu * nu / s
    es[ES_INNOVATION] = nu
    es[ES_NIS] = nis
    add_angle = 0.0
    add_velocity = 0.0
    reacquire = False
    if nis > ep[EP_GATE2]:
        es[ES_GATED] += 1.0
        es[ES_GATED_RUN] += 1.0
        if es[ES_GATED_RUN] <= ep[EP_GATE_MAX]:
            return False
        # persistent: the filter, not the sensor, is off
        add_angle = nu * nu
        add_velocity = math.pow(nu / ep[EP_REACQUIRE_TIME], ep[EP_TWO])
        reacquire = True
    if not K.ekf_fuse_work(x, p, r, nu, add_angle, add_velocity, ep[EP_MAX_T_STEP], work):
        es[ES_RESETS] += 1.0
        return False
    es[ES_GATED_RUN] = 0.0
    if reacquire:
        es[ES_REACQUIRED] += 1.0
    es[ES_UPDATES] += 1.0
    if ep[EP_ONSET_STD] > 0.0:
        ekf_onset(c, m, x, p, ep, es)
    return True


# ------------------------------------------------------------------------- governor
@njit(**_JIT)
def _heating_voltage(c, rate, cooling, max_voltage):
    """Return the voltage (V) that heats at ``rate`` (degC/s) against ``cooling`` (T' at 0 V)."""
    power = c[K.C_HEAT_CAPACITY] * (rate - cooling)
    return _min(max_voltage, math.sqrt(_max(power, 0.0) * c[K.C_RESISTANCE]))


@njit(**_JIT)
def governor_limits(c, m, x, p, gp, max_voltage):
    """
    Return the approach and hold limits (V) of the next voltage.

    As :class:`.governor.HeatingGovernor` describes them.

    From the estimate ``x``, its covariance ``p``, the estimator's model ``c`` and
    memory ``m``.
    """
    temp = x[3]
    kin2 = gp[GP_KINETICS_VAR] if on_virgin_curve(m) else gp[GP_CALIBRATED_VAR]
    std = math.sqrt(_max(p[3, 3], 0.0) + kin2)
    start = heating_curve_temperature(c, m, x[2], x[4])
    # the estimator's heat balance: C_heat T'(0 V) is minus the loss
    cooling = K.derivatives_xi(c, m, x[0], x[1], x[2], x[3], x[4], 0.0, x[5], x[6])[3]
    if temp + gp[GP_MARGIN_STD] * std >= start:
        approach = _heating_voltage(c, gp[GP_RATE], cooling, max_voltage)
    else:
        approach = max_voltage
    hold_margin = gp[GP_HOLD_MARGIN]
    if hold_margin > 0.0:
        hold = _heating_voltage(c, (start - hold_margin - temp) / gp[GP_HOLD_TIME], cooling,
                                max_voltage)
    else:
        hold = max_voltage
    return approach, hold


@njit(**_JIT)
def voltage_limit(approach, hold, holding):
    """Return the limit (V) that applies: both while holding, else the approach one."""
    return _min(approach, hold) if holding else approach


# ---------------------------------------------------------------------- sliding mode
@njit(**_JIT)
def smc_holding(a, theta, theta_d):
    """Whether the arm (estimate, rad) holds its set-point: at most hold_error below it."""
    return theta - theta_d > -a[SM_HOLD_ERROR]


@njit(**_JIT)
def smc_stress_setpoint(a, st, theta, omega, theta_d, omega_d, accel_d):
    """
    Desired wire stress (Pa) (:meth:`.sliding_mode.SlidingModeController.stress_setpoint`).

    Writes the surface and the saturation flag into ``st``.
    """
    # one test for all five (NaN or inf in any makes the sum non-finite)
    if not math.isfinite(theta + omega + theta_d + omega_d + accel_d):
        st[SS_SATURATED] = 1.0
        return 0.0
    e = theta - theta_d
    slope = a[SM_SLOPE]
    over = a[SM_OVER_TRAVEL]
    if 0.0 < over < e:              # far above: heating can only lift it further
        st[SS_SURFACE] = omega - omega_d + slope * e
        st[SS_SATURATED] = 1.0
        return 0.0
    de = omega - omega_d
    s = de + slope * e
    st[SS_SURFACE] = s
    ratio = s / a[SM_BOUNDARY]
    sat = ratio if -1.0 <= ratio <= 1.0 else math.copysign(1.0, ratio)
    tau = (a[SM_G_TORQUE] * math.cos(theta) + a[SM_K_SPRING] * theta
           + a[SM_PRELOAD] + a[SM_DAMPING] * omega
           + a[SM_INERTIA] * (accel_d - slope * de) - a[SM_GAIN] * sat)
    sigma = tau / a[SM_K_SIGMA]
    if not math.isfinite(sigma):
        sigma = 0.0
    clamped = _min(_max(sigma, 0.0), a[SM_MAX_STRESS])
    st[SS_SATURATED] = 1.0 if clamped != sigma else 0.0
    return clamped


# --------------------------------------------------------------- amplifier, sensor
@njit(**_JIT)
def clamp_voltage(voltage, max_voltage):
    """Amplifier range [0, max_voltage]; a non-finite command gives 0 V."""
    if not math.isfinite(voltage):
        return 0.0
    return _min(_max(voltage, 0.0), max_voltage)


@njit(**_JIT)
def _round_to(value, lsb):
    """``value`` rounded to a multiple of ``lsb``, half to even (as Python's round)."""
    return np.rint(value / lsb) * lsb + 0.0     # + 0.0: no negative zero


@njit(**_JIT)
def sensor_reading(theta, noise, counts):
    """Measured angle (rad): ``theta`` plus the noise draw, then the encoder's counts."""
    y = theta + noise
    if counts != 0.0:
        y = _round_to(y, _TWO_PI / counts)
    return y


@njit(**_JIT)
def gauss_draws(u, pending, std, out):
    """
    Fill ``out`` with Python's ``random.Random.gauss(0.0, std)`` draws, bit for bit.

    CPython's algorithm (Box-Muller on pairs of ``random()``, the pair's second value
    kept for the next call): ``u`` are the generator's next uniforms (two per pair),
    ``pending`` the kept value (NaN: none). Returns the value kept after the last draw
    (NaN: none). :meth:`.plant.SmaArmPlant.noise` feeds it the generator's own stream.
    """
    j = 0
    spare = pending
    for k in range(out.shape[0]):
        if not math.isnan(spare):
            out[k] = 0.0 + spare * std
            spare = math.nan
        else:
            x2pi = u[j] * _TWO_PI
            g2rad = math.sqrt(-2.0 * math.log(1.0 - u[j + 1]))
            j += 2
            out[k] = 0.0 + (math.cos(x2pi) * g2rad) * std
            spare = math.sin(x2pi) * g2rad
    return spare


@njit(**_JIT)
def amplifier(sp, ps, ring, voltage, temp):
    """
    Return the voltage (V) the amplifier applies over the next step for the command.

    Clamped, ``len(ring)`` samples late (``ring``: the commands on their way), rounded
    to the DAC step, 0 V while cut off by the wire temperature ``temp`` (degC, with
    hysteresis). Updates ``ps`` and ``ring``.
    """
    limit = sp[SP_MAX_TEMPERATURE]
    if ps[PS_CUT_OFF] == 0.0 and temp > limit:
        ps[PS_CUT_OFF] = 1.0
        ps[PS_CUTOFFS] += 1.0
    elif ps[PS_CUT_OFF] != 0.0 and temp < limit - sp[SP_HYSTERESIS]:
        ps[PS_CUT_OFF] = 0.0
    vmax = sp[SP_MAX_VOLTAGE]
    v = clamp_voltage(voltage, vmax)
    if ring.shape[0]:
        slot = int(ps[PS_SLOT])
        v, ring[slot] = ring[slot], v
        ps[PS_SLOT] = (slot + 1) % ring.shape[0]
    lsb = sp[SP_DAC]
    if lsb > 0.0:
        v = _min(_round_to(v, lsb), vmax)
    if ps[PS_CUT_OFF] != 0.0:
        v = 0.0
    ps[PS_VOLTAGE] = v
    return v


@njit(**_JIT)
def plant_step(c, m, sp, ps, ring, th, om, sg, tp, voltage, dt):
    """Apply ``voltage`` through the amplifier for ``dt`` s: the new state and xi."""
    v = amplifier(sp, ps, ring, voltage, tp)
    n = int(sp[SP_SUBSTEPS])
    return K.plant_steps(c, m, th, om, sg, tp, v, dt / n, n)


# ----------------------------------------------------------------------- the loop
@njit(**_JIT)
def closed_loop(pc, pm, sp, ps, ring, th, om, sg, tp,
                ec, ec_no_onset, em, x, p, q, ep, es, work, substeps, gp, gov_max_voltage,
                smc, sa, ss, pid_gains, pid_state, noise, refs, dt, out, cov, extra):
    """
    Run every sample of :func:`~.closed_loop.simulate` (the order of its docstring).

    Plant (``pc``, ``pm``, ``sp``, ``ps``, ``ring``, initial state ``th .. tp``),
    estimator (``ec .. substeps``), governor (``gp``, ``gov_max_voltage``), controller
    (``smc``: sliding mode ``sa``/``ss`` into the stress PID; else the position PID;
    ``pid_gains``/``pid_state``), all arrays updated in place as their classes would.
    ``noise[k]`` is sample k's noise draw, ``refs[k]`` its set-point (theta_d, omega_d,
    accel_d). Writes ``out[k]`` in :data:`~.closed_loop.COLUMNS` order; if ``cov`` has
    rows, ``cov[k]`` gets the covariance of the first five states after the update and
    ``extra[k]`` (xi-hat, NIS) of that update.

    :return: the plant's final (theta, omega, sigma, T, xi).
    """
    n = out.shape[0]
    vmax = sp[SP_MAX_VOLTAGE]
    counts = sp[SP_COUNTS]
    record = cov.shape[0] > 0
    xi = K.xi_branch(pc, pm, sg, tp)[0]
    for k in range(n):
        t = k * dt
        y = sensor_reading(th, noise[k], counts)
        if k:
            ekf_predict_step(ec, ec_no_onset, em, x, p, q, ep, es, ps[PS_VOLTAGE], dt,
                             substeps, work)
        ekf_update_step(ec, em, x, p, ep, es, y, work)
        if record:
            for i in range(5):
                for j in range(5):
                    cov[k, i, j] = p[i, j]
            extra[k, 0] = x[4]
            extra[k, 1] = es[ES_NIS]
        r0 = refs[k, 0]
        if smc:
            approach, hold = governor_limits(ec, em, x, p, gp, gov_max_voltage)
            sigma_ref = smc_stress_setpoint(sa, ss, x[0], x[1], r0, refs[k, 1], refs[k, 2])
            limit = voltage_limit(approach, hold, smc_holding(sa, x[0], r0))
            u = pid_update(pid_gains, pid_state, sigma_ref, x[2], dt, 0.0, limit)
        else:
            sigma_ref = math.nan
            u = pid_update(pid_gains, pid_state, r0, y, dt, 0.0, math.nan)
        voltage = clamp_voltage(u, vmax)
        row = out[k]
        row[0] = t
        row[1] = th
        row[2] = y
        row[3] = r0
        row[4] = om
        row[5] = sg
        row[6] = x[2]
        row[7] = sigma_ref
        row[8] = tp
        row[9] = x[3]
        row[10] = xi
        th, om, sg, tp, xi = plant_step(pc, pm, sp, ps, ring, th, om, sg, tp, voltage, dt)
        row[11] = ps[PS_VOLTAGE]
        row[12] = x[0]
        row[13] = x[1]
        row[14] = voltage
    return th, om, sg, tp, xi


# ------------------------------------------------------------------- disk cache
def _cached_on_dependencies() -> None:
    """
    Key the disk cache of this module's kernels on the files they compile in too.

    numba checks a cached function against its own source file only, but these
    kernels compile :mod:`.kernels` and :mod:`..control.pid` into their machine code:
    without this, an edit there would leave the compiled loop running the old code
    while the classes ran the new. The cache stamp (numba's ``IndexDataCacheFile``) is
    made the (mtime, size) of all three files.
    """
    from pathlib import Path
    from ..control import pid
    files = (Path(__file__), Path(K.__file__), Path(pid.__file__))
    stamp = tuple((f.stat().st_mtime, f.stat().st_size) for f in files)
    for value in globals().values():
        cache_file = getattr(getattr(value, '_cache', None), '_cache_file', None)
        if cache_file is not None and hasattr(cache_file, '_source_stamp'):
            cache_file._source_stamp = stamp


_cached_on_dependencies()


# ------------------------------------------------------------------------ warm-up
_warm = False


def warm_up() -> None:
    """
    Load (or compile) the kernels the classes call, and :mod:`.kernels` (idempotent).

    With the types every caller passes, so that no call compiles mid-run (in a node's
    callback). :func:`closed_loop` is left to its first call (by
    :func:`~.closed_loop.simulate`, not a node).
    """
    global _warm
    if _warm:
        return
    K.warm_up()
    c = np.ones(K.N_CONSTANTS)
    m = np.array([0.0, 1.0, 0.0, 1.0, 0.0, -1.0, -1.0])
    x = np.array([0.1, 0.0, 1e8, 30.0, 1.0, 0.0, 0.0])
    p = np.eye(K.N_EKF)
    q = np.zeros(K.N_EKF)
    ep = np.zeros(N_EKF_PARAMS)
    ep[EP_R] = ep[EP_REACQUIRE_TIME] = ep[EP_TWO] = 1.0
    es = np.zeros(N_EKF_STATUS)
    work = np.zeros((5, K.N_EKF, K.N_EKF))
    gp = np.ones(N_GOVERNOR)
    sa = np.ones(N_SMC)
    ss = np.zeros(N_SMC_STATUS)
    sp = np.ones(N_SENSOR)
    ps = np.zeros(N_PLANT_STATUS)
    ring = np.zeros(0)
    gains = np.zeros(N_GAINS)
    gains[G_HI] = 1.0
    state = np.zeros(N_STATE)
    on_virgin_curve(m)
    heating_curve_temperature(c, m, 1e8, 1.0)
    ekf_predict_step(c, c, m, x, p, q, ep, es, 1.0, 1e-3, 1, work)
    ekf_update_step(c, m, x, p, ep, es, 0.1, work)
    ekf_onset(c, m, x, p, ep, es)
    governor_limits(c, m, x, p, gp, 20.0)
    voltage_limit(1.0, 2.0, True)
    smc_holding(sa, 0.1, 0.2)
    smc_stress_setpoint(sa, ss, 0.1, 0.0, 0.2, 0.0, 0.0)
    clamp_voltage(1.0, 20.0)
    sensor_reading(0.1, 0.0, 4096.0)
    gauss_draws(np.full(2, 0.5), math.nan, 1.0, np.zeros(2))
    amplifier(sp, ps, ring, 1.0, 30.0)
    plant_step(c, m, sp, ps, ring, 0.1, 0.0, 1e8, 30.0, 1.0, 1e-3)
    pid_update(gains, state, 1.0, 0.0, 1e-3, 0.0, math.nan)
    _warm = True

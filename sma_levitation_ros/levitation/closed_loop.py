# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
The plate closed loop in one process ("core engine"), sample by sample, and its scores.

Per sample k (t = k Ts), in the order the ROS nodes run it: measure the gaps and
dynamic coil currents -> controller -> dynamic voltages held over the next period.
The sample loop is compiled (:func:`.kernels.closed_loop`) over the same kernels that
:class:`~.model.PlateSim` and :class:`~.controllers.DiscreteLqg` call one sample at a time.
The run ends early at a touchdown (a gap limit reached), reported, never a NaN.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
from scipy.linalg import solve_discrete_lyapunov

from . import kernels
from .config import PlateConfig
from .controllers import DiscreteLqg, modal_lqr, one_dof
from .lqrd import c2d_zoh
from .modal import SEED_MODES
from .model import ModalPlant, ModelError, N_UNITS, plant_model, PlateModel, PlateSim
from .params import ScoreParams
from ..params import replace_flat

__all__ = ['CONTROLLERS', 'COLUMNS', 'LinearLoop', 'with_tilt', 'build', 'simulate', 'score',
           'amplitude_spectrum', 'linear_closed_loop', 'linear_amplitude_spectrum',
           'linear_gap_std', 'linear_held_gap_std', 'sensor_noise_observer', 'HELD_PROBABILITY',
           'closed_loop_modes', 'elastic_mode_index', 'try_simulate', 'resonance_peak',
           'spectrum_at', 'SEED_BENDING']

CONTROLLERS = ('modal-lqr', 'one-dof')
#: the share of late (held) commands the figures and the config header report
HELD_PROBABILITY = 0.05
#: recorded columns (SI: s, m, A, V, m): true gap displacements, dynamic currents,
#: applied dynamic voltages, the deflection's components along the seed's five shapes
#: about the equilibrium (heave, pitch, roll, twist, first bending)
COLUMNS = (('t',) + tuple(f'z{n}' for n in range(1, 6)) + tuple(f'i{n}' for n in range(1, 6))
           + tuple(f'v{n}' for n in range(1, 6)) + tuple(f'q{n}' for n in range(1, 6)))


def with_tilt(cfg: PlateConfig, tilt: float) -> PlateConfig:
    """Copy of ``cfg`` with the outer-unit tilt (rad) of the plant and every model."""
    change = {'magnet.tilt': float(tilt)}
    return PlateConfig(sim=replace_flat(cfg.sim, change),
                       modal_lqr=replace_flat(cfg.modal_lqr, change),
                       one_dof=replace_flat(cfg.one_dof, change))


def build(cfg: PlateConfig, controller: str) -> tuple[PlateSim, DiscreteLqg]:
    """
    Build the plant (``cfg.sim.model`` selects it) and the named controller.

    Each from its own parameters; the controllers always use the five-mode model.

    :raises ValueError: unknown controller name.
    :raises ModelError: no equilibrium (tilt past the natural deflection angle).
    """
    if controller not in CONTROLLERS:
        raise ValueError(f'controller {controller!r} is not one of {", ".join(CONTROLLERS)}')
    s = cfg.sim
    sim = PlateSim(plant_model(s), s.amplifier, s.limits, s.sensor, s.disturbance,
                   1.0 / s.sample_rate)
    ctrl = modal_lqr(cfg.modal_lqr) if controller == 'modal-lqr' else one_dof(cfg.one_dof)
    return sim, ctrl


def simulate(cfg: PlateConfig, controller: str = 'modal-lqr', tilt_rad: float | None = None,
             duration: float = 20.0, hold_probability: float = 0.0,
             hold_seed: int = 0) -> dict[str, Any]:
    """
    Run the closed loop for ``duration`` seconds (shorter at a touchdown).

    :param cfg: all node parameters.
    :param controller: one of :data:`CONTROLLERS`.
    :param tilt_rad: outer-unit tilt (rad) for plant and models; None keeps ``cfg``'s.
    :param duration: simulated time (s).
    :param hold_probability: chance in [0, 1) that a sample's command comes too late:
        the amplifiers then hold the previous command for that sample (what a real-time
        loop does when it misses a deadline), independently per sample.
    :param hold_seed: seed of the held samples' draw.

    :return: ``{column: array (N,)}`` for :data:`COLUMNS` plus ``touchdown`` (None or
        ``{'time', 'unit', 'kind', 'gap'}``), ``saturated_samples`` (int), ``held_samples``
        (int), ``tilt`` (rad), ``controller`` and ``sample_period`` (s).

    :raises ModelError: the tilt has no equilibrium (past the natural deflection angle).
    :raises ValueError: ``hold_probability`` outside [0, 1).
    """
    if not 0.0 <= hold_probability < 1.0:
        raise ValueError(f'hold_probability={hold_probability!r} must be in [0, 1)')
    if tilt_rad is not None:
        cfg = with_tilt(cfg, tilt_rad)
    sim, ctrl = build(cfg, controller)
    ts = sim.sample_period
    n = int(round(duration / ts)) + 1
    held = (np.random.default_rng(hold_seed).random(n) < hold_probability
            if hold_probability > 0.0 else np.zeros(0, dtype=np.bool_))
    applied = np.zeros(N_UNITS)
    data = np.empty((n, len(COLUMNS)))
    saturated = 0
    count = k = 0
    meas = np.empty(2 * N_UNITS)
    # the samples run in the compiled loop, in blocks between refills of the draws
    while k < n:
        noise, noise_pos, dist, dist_pos = sim.draws()
        k, substep, time, noise_pos, dist_pos, sat, last, force = kernels.closed_loop(
            sim.c, sim.x, sim.voltage, sim.work, sim.substep_period, sim.sensor.substeps,
            ctrl.lc, ctrl.x_pred, ctrl.x_est, ctrl.v, meas, noise, noise_pos, dist, dist_pos,
            sim.time, ts, data, k, n, held, applied)
        sim.consume(noise_pos, dist_pos)
        saturated += sat
        ctrl.saturated = bool(last)
        count = k
        if sim.after_steps(time, substep, force) is not None:
            count = k + 1
            break
    out: dict[str, Any] = {c: data[:count, j].copy() for j, c in enumerate(COLUMNS)}
    td = sim.touchdown
    out['touchdown'] = None if td is None else dataclasses.asdict(td)
    out['saturated_samples'] = saturated
    out['held_samples'] = int(np.count_nonzero(held[:count]))
    out['tilt'] = sim.model.op.tilt
    out['controller'] = controller
    out['sample_period'] = ts
    return out


def amplitude_spectrum(x: np.ndarray, ts: float, segment: float
                       ) -> tuple[np.ndarray, np.ndarray]:
    """
    Averaged single-sided amplitude spectrum (Welch, Hann, 50 % overlap).

    Scaled so that a sinusoid of amplitude A shows a peak of about A; segments are
    averaged in power (root mean square of the amplitudes).

    :param x: signal, shape (N,).
    :param ts: sample period (s).
    :param segment: segment length (s).

    :return: (frequencies (Hz), amplitudes (unit of x)).
    """
    x = np.asarray(x, dtype=float)
    nseg = min(x.size, max(8, int(round(segment / ts))))
    step = max(1, nseg // 2)
    win = np.hanning(nseg)
    starts = range(0, x.size - nseg + 1, step)
    acc = np.zeros(nseg // 2 + 1)
    count = 0
    for s in starts:
        seg = x[s:s + nseg]
        spec = np.fft.rfft((seg - seg.mean()) * win)
        acc += np.abs(spec) ** 2
        count += 1
    amp = 2.0 * np.sqrt(acc / max(count, 1)) / win.sum()
    return np.fft.rfftfreq(nseg, ts), amp


def score(result: dict[str, Any], cfg: PlateConfig,
          params: ScoreParams | None = None) -> dict[str, Any]:
    """
    Scores of one run (after ``params.settle_time``); ``cfg`` at the run's tilt.

    The band is the seed's free first elastic frequency +- ``params.band``.

    :return: ``std`` (5,) gap std (m); ``peak``, ``peak_frequency``: the largest
        amplitude-spectrum value of z1 in the band (m, Hz; often its lower edge);
        ``resonance``, ``resonance_frequency``, ``resonance_kind``: the largest interior
        local maximum of that spectrum in the band ('interior maximum'), or, without one,
        the spectrum at the linear closed loop's elastic frequency ('at the linear
        elastic frequency', power mean over +-1/segment Hz); ``band`` (Hz pair);
        ``elastic_amplitude`` spectrum of z1 at the free elastic frequency (power mean
        over +-1/segment Hz, m); ``min_gap`` smallest true gap (m); ``min_clearance``
        smallest distance to either gap limit (m); ``touchdowns`` (0 or 1); ``duration``
        (s); and, computed from the linearised closed loop of the plant model and the
        run's controller (:func:`closed_loop_modes`), not measured in the run,
        ``elastic_frequency`` (Hz) and ``elastic_damping`` (ratio).
    """
    params = params if params is not None else ScoreParams()
    cfg = with_tilt(cfg, result['tilt'])
    s = cfg.sim
    model = PlateModel(s.plate, s.units, s.magnet, s.disturbance)
    f_el = float(model.modes.modal_frequencies[elastic_mode_index(model)])
    t = result['t']
    z = np.stack([result[f'z{n}'] for n in range(1, 6)], axis=1)
    mask = t >= params.settle_time
    ts = result['sample_period']
    gap = z + s.magnet.nominal_gap
    out: dict[str, Any] = {
        'touchdowns': 0 if result['touchdown'] is None else 1,
        'duration': float(t[-1]) if t.size else 0.0,
        'min_gap': float(gap.min()),
        'min_clearance': float(min(gap.min() - s.limits.min_gap,
                                   s.limits.max_gap - gap.max())),
        'band': (f_el * (1.0 - params.band), f_el * (1.0 + params.band)),
    }
    try:
        modes = closed_loop_modes(cfg, result['controller'])
        out['elastic_frequency'] = modes['elastic_frequency']
        out['elastic_damping'] = modes['elastic_damping']
    except ModelError:              # a plant model with no equilibrium: nothing to say
        out['elastic_frequency'] = out['elastic_damping'] = math.nan
    if np.count_nonzero(mask) < 16:
        out.update(std=np.full(N_UNITS, math.nan), peak=math.nan, peak_frequency=math.nan,
                   elastic_amplitude=math.nan, resonance=math.nan,
                   resonance_frequency=math.nan, resonance_kind='none')
        return out
    zs = z[mask]
    out['std'] = zs.std(axis=0)
    f, amp = amplitude_spectrum(zs[:, 0], ts, params.segment)
    lo, hi = out['band']
    sel = (f >= lo) & (f <= hi)
    j = int(np.argmax(np.where(sel, amp, -1.0)))
    out['peak'] = float(amp[j])
    out['peak_frequency'] = float(f[j])
    out['elastic_amplitude'] = spectrum_at(f, amp, f_el, params.segment)
    out.update(zip(('resonance', 'resonance_frequency', 'resonance_kind'),
                   resonance_peak(f, amp, out['band'], out['elastic_frequency'],
                                  params.segment)))
    return out


def resonance_peak(f: np.ndarray, amp: np.ndarray, band: tuple[float, float],
                   elastic_frequency: float, segment: float) -> tuple[float, float, str]:
    """
    Return the resonance in ``band`` of an amplitude spectrum: (amplitude, frequency, kind).

    The largest local maximum strictly inside the band ('interior maximum'); without
    one, the power mean of the spectrum over ``elastic_frequency`` +- 1/``segment`` Hz
    ('at the linear elastic frequency'); NaN and 'none' if that is not known either.
    """
    idx = np.flatnonzero((f >= band[0]) & (f <= band[1]))
    inner = [k for k in idx[1:-1] if amp[k] > amp[k - 1] and amp[k] > amp[k + 1]]
    if inner:
        k = max(inner, key=lambda i: amp[i])
        return float(amp[k]), float(f[k]), 'interior maximum'
    value = spectrum_at(f, amp, elastic_frequency, segment)
    if not math.isfinite(value):
        return math.nan, math.nan, 'none'
    return value, float(elastic_frequency), 'at the linear elastic frequency'


def spectrum_at(f: np.ndarray, amp: np.ndarray, frequency: float, segment: float) -> float:
    """Power mean of an amplitude spectrum over ``frequency`` +- 1/``segment`` Hz (NaN off it)."""
    near = np.abs(f - frequency) <= 1.0 / segment
    return float(np.sqrt(np.mean(amp[near] ** 2))) if np.any(near) else math.nan


def elastic_mode_index(model: PlateModel) -> int:
    """Index of the first bending mode: the elastic mode of highest free frequency."""
    freq = np.where(model.modes.is_elastic(), model.modes.modal_frequencies, -1.0)
    return int(np.argmax(freq))


#: index of the first bending shape X1 Y3 among the seed's five
SEED_BENDING = SEED_MODES.index((1, 3))


@dataclasses.dataclass(frozen=True)
class LinearLoop:
    """
    The linear closed loop (plant's linear model, ZOH, and the unsaturated controller).

    ``x+ = a x + b w`` with the state ``[plant (2 M + 5), controller (nc)]`` and the inputs
    ``w = [disturbance point force (N), gap noise (5, m), current noise (5, A)]``, each a
    new value per sample; ``noise_std`` (11,) are their standard deviations in the plant
    configuration. ``c_gaps`` (5, 2 M + 5 + nc) gives the true gap displacements (m);
    ``model`` is the plant's. The commanded dynamic voltages are
    ``v = v_state x + v_input w`` ((5, 2 M + 5 + nc), (5, 11)); they enter the plant's
    rows of ``a`` through ``gamma`` (2 M + 5, 5).
    """

    model: ModalPlant
    a: np.ndarray
    b: np.ndarray
    c_gaps: np.ndarray
    noise_std: np.ndarray
    sample_period: float
    plant_states: int
    v_state: np.ndarray
    v_input: np.ndarray
    gamma: np.ndarray


def linear_closed_loop(cfg: PlateConfig, controller: str) -> LinearLoop:
    """
    Close the plant's linear model (ZOH over Ts) with the controller's state space.

    :raises ValueError: unknown controller.
    :raises ModelError: no equilibrium at ``cfg``'s tilt.
    """
    sim, ctrl = build(cfg, controller)
    lin = sim.model.linear()
    ts = sim.sample_period
    phi, g = c2d_zoh(lin.a, np.column_stack([lin.b, lin.e_point]), ts)
    gamma, gd = g[:, :N_UNITS], g[:, N_UNITS]
    ac, bc, cc, dc = ctrl.state_space()
    cm = lin.c_measured
    n, nc = phi.shape[0], ac.shape[0]
    a = np.block([[phi + gamma @ dc @ cm, gamma @ cc], [bc @ cm, ac]])
    b = np.zeros((n + nc, 1 + 2 * N_UNITS))
    b[:n, 0] = gd
    b[:n, 1:] = gamma @ dc            # sensor noise enters through the controller
    b[n:, 1:] = bc
    c_gaps = np.zeros((N_UNITS, n + nc))
    c_gaps[:, :n] = lin.c
    s = cfg.sim
    noise = np.r_[s.disturbance.force_std, np.full(N_UNITS, s.sensor.gap_noise_std),
                  np.full(N_UNITS, s.sensor.current_noise_std)]
    v_input = np.zeros((N_UNITS, 1 + 2 * N_UNITS))
    v_input[:, 1:] = dc
    return LinearLoop(sim.model, a, b, c_gaps, noise, ts, n, np.hstack([dc @ cm, cc]),
                      v_input, gamma)


def linear_amplitude_spectrum(cfg: PlateConfig, controller: str, freqs: np.ndarray,
                              segment: float, unit: int = 0,
                              loop: LinearLoop | None = None) -> np.ndarray:
    """
    Return the expected :func:`amplitude_spectrum` of gap ``unit`` of the linear loop.

    The stationary response of :func:`linear_closed_loop` to the configured white
    disturbance force and sensor noise, scaled as :func:`amplitude_spectrum` scales a
    Welch estimate with Hann segments of ``segment`` seconds (window leakage neglected):
    ``2 sqrt(sum(w^2) S(f)) / sum(w)``, ``S(f) = sum_j |H_j(e^(j 2 pi f Ts))|^2 std_j^2``.

    :param freqs: frequencies (Hz), shape (K,), below the Nyquist frequency.
    :param segment: Welch segment length (s).
    :param unit: gap index 0..4.
    :param loop: :func:`linear_closed_loop` of ``cfg`` and ``controller``, if already built.

    :return: amplitudes (m), shape (K,).

    :raises ValueError: an unstable loop (no stationary spectrum), a bad unit or frequency.
    """
    if not 0 <= unit < N_UNITS:
        raise ValueError(f'unit={unit} is not in 0..{N_UNITS - 1}')
    loop = linear_closed_loop(cfg, controller) if loop is None else loop
    ts = loop.sample_period
    freqs = np.asarray(freqs, dtype=float)
    if freqs.size and not (np.all(np.isfinite(freqs)) and freqs.min() >= 0.0
                           and freqs.max() < 0.5 / ts):
        raise ValueError(f'frequencies must lie in [0, {0.5 / ts:g}) Hz')
    evals, vecs = np.linalg.eig(loop.a)
    if np.max(np.abs(evals)) >= 1.0:
        raise ValueError(f'{controller} closed loop is unstable: no stationary spectrum')
    # modal form: H(z) = c V diag(1/(z - lambda)) V^-1 b
    cv = loop.c_gaps[unit] @ vecs
    vb = np.linalg.solve(vecs, loop.b * loop.noise_std)
    zk = np.exp(2j * math.pi * freqs * ts)
    h = (cv[None, :] / (zk[:, None] - evals[None, :])) @ vb        # (K, inputs)
    psd = np.sum(np.abs(h) ** 2, axis=1)
    nseg = max(8, int(round(segment / ts)))
    win = np.hanning(nseg)
    return 2.0 * np.sqrt(np.sum(win ** 2) * psd) / win.sum()


def _stable_loop(cfg: PlateConfig, controller: str, loop: LinearLoop | None) -> LinearLoop:
    """Return ``loop`` (built if None); ValueError if it has no stationary std."""
    loop = linear_closed_loop(cfg, controller) if loop is None else loop
    if np.max(np.abs(np.linalg.eigvals(loop.a))) >= 1.0:
        raise ValueError(f'{controller} closed loop is unstable: no stationary std')
    return loop


def sensor_noise_observer(cfg: PlateConfig) -> dict[str, float]:
    """
    Return the modal LQR observer changes that assume the sensors' own noise levels.

    The plant's gap noise and the 1-DOF loop's voltage noise in place of the shipped
    observer's larger design values (the variant that does not tolerate late commands).
    """
    return {'observer.gap_std': cfg.sim.sensor.gap_noise_std,
            'observer.voltage_std': cfg.one_dof.observer.voltage_std}


def linear_gap_std(cfg: PlateConfig, controller: str,
                   loop: LinearLoop | None = None) -> np.ndarray:
    """
    Return the stationary std (m) of the five true gaps of the linear loop, shape (5,).

    The discrete Lyapunov solution of :func:`linear_closed_loop` driven by the configured
    white disturbance force and sensor noise. ``loop``: that loop, if already built.

    :raises ValueError: an unstable loop (no stationary std).
    """
    loop = _stable_loop(cfg, controller, loop)
    bw = loop.b * loop.noise_std
    cov = solve_discrete_lyapunov(loop.a, bw @ bw.T)
    return np.sqrt(np.maximum(np.diag(loop.c_gaps @ cov @ loop.c_gaps.T), 0.0))


def linear_held_gap_std(cfg: PlateConfig, controller: str, hold_probability: float,
                        loop: LinearLoop | None = None) -> np.ndarray:
    """
    Return the stationary std (m) of the five true gaps when commands are held at random.

    The linear loop of :func:`linear_closed_loop`, in which each sample's command is,
    with probability ``hold_probability`` and independently of the others, replaced by
    the previous applied one (the amplifiers hold a late command; the controller does
    not know). The loop state gains the last applied voltages; its covariance obeys
    ``P+ = (1 - p) (A0 P A0' + B0 W B0') + p (A1 P A1' + B1 W B1')`` (no hold / hold),
    solved for its fixed point. With ``hold_probability`` 0 this is
    :func:`linear_gap_std`.

    :raises ValueError: ``hold_probability`` outside [0, 1), or a loop that is not
        mean-square stable (no stationary std).
    """
    if not 0.0 <= hold_probability < 1.0:
        raise ValueError(f'hold_probability={hold_probability!r} must be in [0, 1)')
    loop = _stable_loop(cfg, controller, loop)
    ns, m = loop.a.shape[0], N_UNITS
    g = np.zeros((ns, m))
    g[:loop.plant_states] = loop.gamma
    bw = loop.b * loop.noise_std
    vw = loop.v_input * loop.noise_std
    a0 = np.block([[loop.a, np.zeros((ns, m))], [loop.v_state, np.zeros((m, m))]])
    b0 = np.vstack([bw, vw])
    a1 = np.block([[loop.a - g @ loop.v_state, g], [np.zeros((m, ns)), np.eye(m)]])
    b1 = np.vstack([bw - g @ vw, np.zeros((m, bw.shape[1]))])
    p = float(hold_probability)
    q = (1.0 - p) * (b0 @ b0.T) + p * (b1 @ b1.T)
    cov = _switched_covariance(((1.0 - p, a0), (p, a1)), q)
    c = np.hstack([loop.c_gaps, np.zeros((m, m))])
    var = np.diag(c @ cov @ c.T)
    if not (np.all(np.isfinite(var)) and np.all(var >= 0.0)
            and np.all(np.linalg.eigvalsh(0.5 * (cov + cov.T)) > -1e-9 * np.abs(cov).max())):
        raise ValueError(f'{controller} closed loop with {p:g} of its commands held is not '
                         'mean-square stable: no stationary std')
    return np.sqrt(var)


def _switched_covariance(modes: tuple[tuple[float, np.ndarray], ...],
                         q: np.ndarray) -> np.ndarray:
    """
    Solve ``P = sum_k w_k A_k P A_k' + Q`` for a symmetric P (upper triangle unknowns).

    ``modes``: pairs (w_k, A_k (N, N)). The linear system in the N (N + 1) / 2 entries
    ``P_ij``, i <= j, is solved directly. Not positive semidefinite (or singular) when
    the switched system is not mean-square stable.
    """
    n = q.shape[0]
    iu, ju = np.triu_indices(n)
    off = iu != ju
    big = np.zeros((iu.size, iu.size))
    for w, a in modes:
        # (A P A')_ij = sum_kl A_ik A_jl P_kl; P_kl = P_lk folds the lower triangle in
        t = a[iu][:, :, None] * a[ju][:, None, :]               # (rows, k, l)
        big -= w * np.where(off[None, :], t[:, iu, ju] + t[:, ju, iu], t[:, iu, ju])
    big[np.diag_indices_from(big)] += 1.0
    try:
        u = np.linalg.solve(big, q[iu, ju])
    except np.linalg.LinAlgError:
        return np.full((n, n), np.nan)
    cov = np.empty((n, n))
    cov[iu, ju] = u
    cov[ju, iu] = u
    return cov


def closed_loop_modes(cfg: PlateConfig, controller: str,
                      loop: LinearLoop | None = None) -> dict[str, Any]:
    """
    Eigen-analysis of the linear closed loop (true plant model, unsaturated).

    The plant's linear model is discretised (ZOH) and closed with the controller's
    state-space form (:func:`linear_closed_loop`). The first elastic mode is the
    oscillatory closed-loop pole that dominates the response of the bending coordinate
    (the deflection's component along the seed's first bending shape) to a load with
    that shape: the pole with the largest resonance contribution
    ``|residue| / |e^(j w Ts) - z_k|``. ``loop``: the :func:`linear_closed_loop` of
    ``cfg`` and ``controller``, if already built.

    :return: ``poles`` (continuous equivalents ln(z)/Ts, 1/s), ``elastic_frequency`` (Hz),
        ``elastic_damping`` (ratio), ``max_abs_z`` (spectral radius), ``stable``.
    """
    loop = linear_closed_loop(cfg, controller) if loop is None else loop
    model = loop.model
    lin = model.linear()
    ts = loop.sample_period
    m = model.count
    # the bending coordinate: the deflection's component along the seed's bending shape
    shape = model.seed_projection[SEED_BENDING]
    force = np.zeros(lin.a.shape[0])
    force[m:2 * m] = shape / model.mass      # a load distributed as that shape
    _, g_el = c2d_zoh(lin.a, force[:, None], ts)
    n = loop.plant_states
    zeig, right = np.linalg.eig(loop.a)
    left = np.linalg.inv(right)              # rows: left eigenvectors, normalised
    s = np.log(zeig.astype(complex)) / ts
    b_el = np.zeros(loop.a.shape[0])
    b_el[:n] = g_el[:, 0]
    residue = np.abs((shape @ right[:m, :]) * (left @ b_el))
    on_circle = np.exp(1j * np.abs(s.imag) * ts)
    contribution = residue / np.maximum(np.abs(on_circle - zeig), 1e-300)
    contribution = np.where(s.imag > 1e-9, contribution, 0.0)
    k = int(np.argmax(contribution))
    wn = abs(s[k])
    return {
        'poles': s,
        'elastic_frequency': wn / (2.0 * math.pi),
        'elastic_damping': float(-s[k].real / wn) if wn > 0 else math.nan,
        'max_abs_z': float(np.max(np.abs(zeig))),
        'stable': bool(np.max(np.abs(zeig)) < 1.0),
    }


def try_simulate(cfg: PlateConfig, controller: str, tilt_rad: float,
                 duration: float) -> dict[str, Any] | str:
    """:func:`simulate`, or the reason (text) when the tilt has no equilibrium."""
    try:
        return simulate(cfg, controller, tilt_rad, duration)
    except ModelError as exc:
        return str(exc)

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
from .model import ModelError, N_UNITS, PlateModel, PlateSim
from .params import ScoreParams
from ..params import replace_flat

__all__ = ['CONTROLLERS', 'COLUMNS', 'LinearLoop', 'with_tilt', 'build', 'simulate', 'score',
           'amplitude_spectrum', 'linear_closed_loop', 'linear_amplitude_spectrum',
           'linear_gap_std', 'closed_loop_modes', 'elastic_mode_index', 'try_simulate']

CONTROLLERS = ('modal-lqr', 'one-dof')
#: recorded columns (SI: s, m, A, V, m): true gap displacements, dynamic currents,
#: applied dynamic voltages, modal coordinates about the equilibrium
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
    Build the plant and the named controller, each from its own parameters.

    :raises ValueError: unknown controller name.
    :raises ModelError: no equilibrium (tilt past the natural deflection angle).
    """
    if controller not in CONTROLLERS:
        raise ValueError(f'controller {controller!r} is not one of {", ".join(CONTROLLERS)}')
    s = cfg.sim
    model = PlateModel(s.plate, s.units, s.magnet, s.disturbance)
    sim = PlateSim(model, s.amplifier, s.limits, s.sensor, s.disturbance,
                   1.0 / s.sample_rate)
    ctrl = modal_lqr(cfg.modal_lqr) if controller == 'modal-lqr' else one_dof(cfg.one_dof)
    return sim, ctrl


def simulate(cfg: PlateConfig, controller: str = 'modal-lqr', tilt_rad: float | None = None,
             duration: float = 20.0) -> dict[str, Any]:
    """
    Run the closed loop for ``duration`` seconds (shorter at a touchdown).

    :param cfg: all node parameters.
    :param controller: one of :data:`CONTROLLERS`.
    :param tilt_rad: outer-unit tilt (rad) for plant and models; None keeps ``cfg``'s.
    :param duration: simulated time (s).

    :return: ``{column: array (N,)}`` for :data:`COLUMNS` plus ``touchdown`` (None or
        ``{'time', 'unit', 'kind', 'gap'}``), ``saturated_samples`` (int), ``tilt``
        (rad), ``controller`` and ``sample_period`` (s).

    :raises ModelError: the tilt has no equilibrium (past the natural deflection angle).
    """
    if tilt_rad is not None:
        cfg = with_tilt(cfg, tilt_rad)
    sim, ctrl = build(cfg, controller)
    ts = sim.sample_period
    n = int(round(duration / ts)) + 1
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
            sim.time, ts, data, k, n)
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

    :return: ``std`` (5,) gap std (m), ``peak`` amplitude-spectrum peak of z1 in the band
        around the free first elastic mode (m), ``peak_frequency`` (Hz), ``band`` (Hz
        pair), ``elastic_amplitude`` spectrum of z1 at the free elastic frequency
        (power mean over +-1/segment Hz, m), ``min_gap`` smallest true gap (m),
        ``min_clearance`` smallest distance to either gap limit (m), ``touchdowns``
        (0 or 1), ``duration`` (s), and from
        :func:`closed_loop_modes` of the run's controller ``elastic_frequency`` (Hz),
        ``elastic_damping`` (ratio) of the linear closed loop.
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
    modes = closed_loop_modes(cfg, result['controller'])
    out['elastic_frequency'] = modes['elastic_frequency']
    out['elastic_damping'] = modes['elastic_damping']
    if np.count_nonzero(mask) < 16:
        out.update(std=np.full(N_UNITS, math.nan), peak=math.nan, peak_frequency=math.nan,
                   elastic_amplitude=math.nan)
        return out
    zs = z[mask]
    out['std'] = zs.std(axis=0)
    f, amp = amplitude_spectrum(zs[:, 0], ts, params.segment)
    lo, hi = out['band']
    sel = (f >= lo) & (f <= hi)
    j = int(np.argmax(np.where(sel, amp, -1.0)))
    out['peak'] = float(amp[j])
    out['peak_frequency'] = float(f[j])
    near = np.abs(f - f_el) <= 1.0 / params.segment
    out['elastic_amplitude'] = float(np.sqrt(np.mean(amp[near] ** 2)))
    return out


def elastic_mode_index(model: PlateModel) -> int:
    """Index of the first bending mode: the elastic mode of highest free frequency."""
    freq = np.where(model.modes.is_elastic(), model.modes.modal_frequencies, -1.0)
    return int(np.argmax(freq))


@dataclasses.dataclass(frozen=True)
class LinearLoop:
    """
    The linear closed loop (plant's 15-state model, ZOH, and the unsaturated controller).

    ``x+ = a x + b w`` with the state ``[plant (15), controller (nc)]`` and the inputs
    ``w = [disturbance point force (N), gap noise (5, m), current noise (5, A)]``, each a
    new value per sample; ``noise_std`` (11,) are their standard deviations in the plant
    configuration. ``c_gaps`` (5, 15 + nc) gives the true gap displacements (m);
    ``model`` is the plant's.
    """

    model: PlateModel
    a: np.ndarray
    b: np.ndarray
    c_gaps: np.ndarray
    noise_std: np.ndarray
    sample_period: float
    plant_states: int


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
    return LinearLoop(sim.model, a, b, c_gaps, noise, ts, n)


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


def linear_gap_std(cfg: PlateConfig, controller: str,
                   loop: LinearLoop | None = None) -> np.ndarray:
    """
    Return the stationary std (m) of the five true gaps of the linear loop, shape (5,).

    The discrete Lyapunov solution of :func:`linear_closed_loop` driven by the configured
    white disturbance force and sensor noise. ``loop``: that loop, if already built.

    :raises ValueError: an unstable loop (no stationary std).
    """
    loop = linear_closed_loop(cfg, controller) if loop is None else loop
    if np.max(np.abs(np.linalg.eigvals(loop.a))) >= 1.0:
        raise ValueError(f'{controller} closed loop is unstable: no stationary std')
    bw = loop.b * loop.noise_std
    cov = solve_discrete_lyapunov(loop.a, bw @ bw.T)
    return np.sqrt(np.maximum(np.diag(loop.c_gaps @ cov @ loop.c_gaps.T), 0.0))


def closed_loop_modes(cfg: PlateConfig, controller: str,
                      loop: LinearLoop | None = None) -> dict[str, Any]:
    """
    Eigen-analysis of the linear closed loop (true plant model, unsaturated).

    The plant's 15-state model is discretised (ZOH) and closed with the controller's
    state-space form (:func:`linear_closed_loop`). The first elastic mode is the
    oscillatory closed-loop pole that dominates the response of the bending coordinate
    to a bending-mode force: the pole with the largest resonance contribution
    ``|residue| / |e^(j w Ts) - z_k|``. ``loop``: the :func:`linear_closed_loop` of
    ``cfg`` and ``controller``, if already built.

    :return: ``poles`` (continuous equivalents ln(z)/Ts, 1/s), ``elastic_frequency`` (Hz),
        ``elastic_damping`` (ratio), ``max_abs_z`` (spectral radius), ``stable``.
    """
    loop = linear_closed_loop(cfg, controller) if loop is None else loop
    model = loop.model
    lin = model.linear()
    ts = loop.sample_period
    j_el = elastic_mode_index(model)
    _, g_el = c2d_zoh(lin.a, lin.e_units @ np.linalg.pinv(model.phi.T)[:, [j_el]], ts)
    n = loop.plant_states
    zeig, right = np.linalg.eig(loop.a)
    left = np.linalg.inv(right)              # rows: left eigenvectors, normalised
    s = np.log(zeig.astype(complex)) / ts
    b_el = np.zeros(loop.a.shape[0])
    b_el[:n] = g_el[:, 0]
    residue = np.abs(right[j_el, :] * (left @ b_el))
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

# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Fit the arm model to a rig's recordings: the measured angle and the applied voltage.

The recorded voltage is replayed through the plant model (:mod:`.replay`, the plant's
own integrator) and scipy's least squares minimises the angle error over the chosen
parameters, in stages that keep it out of the many local minima of an open-loop
replay (a small change of the wire's heat balance moves the moment the arm runs away):

1. heat balance (h0, resistance, ...) on the samples before the wire first
   transforms, with the transformation moved out of reach: there the angle follows the
   wire's thermal expansion only;
2. grids of starts over the transformation shift, C_A, the gravity torque and C_M, one
   after the other, scored on all samples (a robust cost);
3. the other parameters from the best starts with the heat balance held, with a robust
   loss (a replay that runs away a moment early or late does not dominate);
4. a plain least-squares polish of all, restarted nearby; a Jacobian around it and the
   spread of the restarts give the confidence intervals, the correlations and the
   identifiability analysis; each held parameter is moved and everything re-fitted (a
   probe), which carries its prior's spread into the intervals.

The transformation shift is fitted as the shift of the heating band at the stress that
holds the arm at rest, and C_M as the hysteresis width there (:class:`_Space`): the
angle determines those by themselves.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
import dataclasses
from dataclasses import dataclass, field
import json
import math
import os
from pathlib import Path
import time
from typing import Any, Callable, Sequence

import numpy as np

from .bag import ArmRecording
from .config import config_sections, SmaConfig
from .params import SmaModelParams
from ..control.metrics import json_safe
from ..params import flatten, format_params_yaml, from_flat, ParamError, specs

__all__ = ['DEFAULT_FIT', 'FitResult', 'HELD_SPREAD', 'IdentifyError', 'SHIFT',
           'check_recordings', 'fitted_config', 'identify', 'resolve_fit_names',
           'resolve_spreads', 'write_fit']

#: pseudo-parameter: degC added to A_s, A_f, M_s and M_f together
SHIFT = 'transformation_shift'
#: fitted unless ``--fit`` says otherwise
DEFAULT_FIT = ('wire.h0', 'wire.h2', 'wire.resistance_per_length', SHIFT,
               'wire.stress_influence_austenite', 'wire.stress_influence_martensite',
               'arm.gravity_torque')
#: parameters that act before the wire transforms (fitted first, stage 1); h2 acts
#: where the wire is hot, after it transformed: it is fitted from stage 3 on
THERMAL = ('wire.h0', 'wire.resistance_per_length', 'wire.specific_heat', 'wire.density')
#: (held, fitted, why): pairs the angle and voltage do not separate; with both asked
#: for, the first is held at its prior
INSEPARABLE = (
    ('wire.ambient_temperature', SHIFT,
     'the heat balance and the phase kinetics depend on the temperatures relative to '
     'the ambient only (the term h2 T^2 aside)'),
)
#: 95 % spread of a held parameter's prior unless ``--spread`` says otherwise: degC for a
#: temperature (a thermometer's reading), else ln of the factor (h2 within x/ 2 of the prior)
HELD_SPREAD = {'wire.ambient_temperature': 1.0, 'wire.h2': math.log(2.0)}
#: fitted as corrections that let the other estimates fit, but not determined by the
#: recording (on simulated rigs of the shipped programme h2 came out 1-125 % off with
#: statistical intervals of 0.5-10 %): the interval is at least the prior's spread
#: (:data:`HELD_SPREAD`), and a note says so
UNDETERMINED = ('wire.h2',)
_CM = 'wire.stress_influence_martensite'
_TRANSFORMATION = ('wire.austenite_start', 'wire.austenite_finish',
                   'wire.martensite_start', 'wire.martensite_finish')
#: refusals: shortest total recording (s); smallest angle swing that shows the wire
#: transformed (rad). Stage 1: the lift above which the wire transforms (rad) and the
#: time before it left out (s)
MIN_DURATION_S = 20.0
MIN_SWING_RAD = math.radians(5.0)
STAGE1_LIFT_RAD = math.radians(2.0)
STAGE1_MARGIN_S = 1.0
#: warnings: relative confidence half-width, temperature half-width (degC), residual
#: against the sensor noise; a note: correlation
WARN_RELATIVE_CI = 0.05
#: looser where the parameter is a small correction: h2 (h2 T^2 is a few % of h) warns
#: when the recording narrows it no more than its prior spread (x/ 2) does
WARN_RELATIVE_CI_OF = {'wire.h2': 0.5}
WARN_TEMPERATURE_CI = 1.0
NOTE_CORRELATION = 0.99
#: smallest singular value of the column-scaled Jacobian, relative to the largest, for
#: the fitted parameters to count as separable
SEPARABLE_SV = 1e-6
WARN_RESIDUAL_RATIO = 1.3
#: stage 3 stops trying starts at a residual below this many times the sensor noise
GOOD_RESIDUAL_RATIO = 1.5
#: polish restarts near the fit (their spread widens the intervals) and their seed
RESTARTS = 3
RESTART_SEED = 15
RESTART_ALIKE = 1.02
#: how far the restarts start from the fit (standard deviations: ln of the value over
#: the fit; degC), wider for h2, which the recording determines to ~20 %
RESTART_STEP_LOG = 2e-2
RESTART_STEP_DEGC = 0.8
RESTART_STEP_OF = {'wire.h2': 0.2}
#: how far a held parameter is moved to see what the data say about it
PROBE_AMBIENT = 5.0
PROBE_H2 = 2.0
#: evaluations of each probe's re-fit
PROBE_NFEV = 2
#: residuals of this many seconds are taken as correlated (confidence intervals)
BLOCK_S = 2.0
_ROBUST_SCALE_RAD = math.radians(1.0)
#: stage 2: coordinate grids, in this order (band coordinates in degC, others ln)
_GRIDS = (
    (SHIFT, np.arange(-20.0, 20.01, 2.0)),
    ('wire.stress_influence_austenite', np.log([0.8, 0.9, 1.0, 1.1, 1.2])),
    ('arm.gravity_torque', np.log([0.8, 0.9, 1.0, 1.1, 1.2])),
    ('wire.stress_influence_martensite', np.arange(-6.0, 6.01, 2.0)),
)


class IdentifyError(ValueError):
    """The recordings cannot give a fit (too short, too little excitation): named."""


def _units() -> dict[str, str]:
    out = {s.name: s.unit for s in specs(SmaModelParams)}
    out[SHIFT] = 'degC'
    return out


def resolve_fit_names(names: Sequence[str]) -> list[str]:
    """
    Full parameter names for ``--fit`` items (``h0`` or ``wire.h0``; ``transformation_shift``).

    :raises ParamError: an unknown name, a name that is not a float, or a repeat.
    """
    floats = [s.name for s in specs(SmaModelParams) if s.type is float]
    out: list[str] = []
    for item in names:
        item = item.strip()
        hits = [SHIFT] if item == SHIFT else [n for n in floats if n == item
                                              or n.rsplit('.', 1)[-1] == item]
        if len(hits) != 1:
            raise ParamError(f'--fit {item!r}: not a model parameter (e.g. wire.h0, '
                             f'{SHIFT}, arm.gravity_torque)')
        if hits[0] in _TRANSFORMATION:
            raise ParamError(f'--fit {item!r}: fit the four transformation temperatures '
                             f'together as {SHIFT}')
        if hits[0] in out:
            raise ParamError(f'--fit {item!r}: named twice')
        out.append(hits[0])
    if not out:
        raise ParamError('--fit: no parameter named')
    return out


def resolve_spreads(items: Sequence[str]) -> dict[str, float]:
    """
    95 % spreads of priors from ``--spread`` items ``NAME=VALUE``.

    A temperature's VALUE is in degC (``ambient_temperature=2``); any other parameter's
    is a factor (``h2=x2``: the truth within x/ 2 of the prior) or a percentage
    (``length=1%``).

    :return: full name -> the spread (degC, or ln of the factor).
    :raises ParamError: an unknown name, a malformed or non-positive value, a repeat.
    """
    units = _units()
    out: dict[str, float] = {}
    for item in items:
        name, sep, text = item.strip().partition('=')
        if not sep:
            raise ParamError(f'--spread {item!r}: give NAME=VALUE (e.g. h2=x2, '
                             'ambient_temperature=1)')
        (full,) = resolve_fit_names([name])
        if full == SHIFT:
            raise ParamError(f'--spread {item!r}: the shift is fitted, not held')
        text = text.strip()
        try:
            if units[full] == 'degC':
                value = float(text)
            elif text.startswith('x'):
                value = math.log(float(text[1:]))
            elif text.endswith('%'):
                value = math.log1p(float(text[:-1]) / 100.0)
            else:
                raise ValueError
        except ValueError:
            value = math.nan
        if not (value > 0.0 and math.isfinite(value)):
            kind = 'a positive degC value' if units[full] == 'degC' else \
                'a factor above 1 (x2) or a positive percentage (5%)'
            raise ParamError(f'--spread {item!r}: give {kind}')
        if full in out:
            raise ParamError(f'--spread {item!r}: named twice')
        out[full] = value
    return out


@dataclass
class Held:
    """
    A parameter held at its prior although a user might expect it fitted.

    :ivar value: the prior (from ``--fixed``).
    :ivar reason: why it is held.
    :ivar probe: how it was moved to see what the data say (e.g. ``+5 degC``).
    :ivar rms_deg: the residual after re-fitting every fitted parameter with it moved.
    :ivar moves: how far each estimate moved then (units of the estimate).
    :ivar spread95: the prior's 95 % spread (degC, or ln of a factor), in the intervals.
    :ivar effect95: how far each estimate moves when this parameter is off by its
        spread (units of the estimate; the probe's moves scaled to the spread).
    :ivar step: the probe's move (degC, or ln of the factor).
    """

    value: float
    reason: str
    probe: str = ''
    rms_deg: float = math.nan
    moves: dict[str, float] = field(default_factory=dict)
    spread95: float = math.nan
    effect95: dict[str, float] = field(default_factory=dict)
    step: float = math.nan


@dataclass
class FitResult:
    """
    Outcome of :func:`identify`.

    :ivar model: the prior with the fitted values.
    :ivar names: fitted parameters (full names; :data:`SHIFT` in degC).
    :ivar values: fitted values; ``prior``: the starting values.
    :ivar ci95: 95 % confidence half-widths (same units): the data's, and the held
        parameters' prior spreads propagated through the fit.
    :ivar ci95_data: the part the recording alone gives (noise, model misfit, restarts).
    :ivar correlation: correlation matrix of the estimates (order of ``names``).
    :ivar held: parameters held at their priors that a user might expect fitted.
    :ivar lumped: combinations the data determine better than their parts.
    :ivar rms_deg: residual RMS over all samples (deg); ``noise_deg``: the sensor noise
        estimated from the samples' differences; ``bag_rms_deg``: per recording.
    :ivar fitted: the replayed angle of each recording (rad).
    :ivar warnings: what the user must look at (the command exits with 4).
    :ivar notes: what was done (held parameters, lumped combinations).
    """

    model: SmaModelParams
    names: list[str]
    values: list[float]
    prior: list[float]
    ci95: list[float]
    correlation: np.ndarray
    held: dict[str, Held]
    lumped: dict[str, dict[str, float]]
    rms_deg: float
    noise_deg: float
    bag_rms_deg: list[float]
    fitted: list[np.ndarray]
    ci95_data: list[float]
    residual_lag1: float
    simulations: int
    elapsed_s: float
    warnings: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    stages: list[dict[str, Any]] = field(default_factory=list)

    def as_dict(self) -> dict[str, Any]:
        """Return the result as plain data (fit.json)."""
        units = _units()
        return {
            'status': 'warnings' if self.warnings else 'ok',
            'warnings': self.warnings,
            'notes': self.notes,
            'fit': {n: {'value': v, 'prior': p, 'ci95_halfwidth': c,
                        'ci95_halfwidth_data_only': d, 'unit': units[n]}
                    for n, v, p, c, d in zip(self.names, self.values, self.prior,
                                             self.ci95, self.ci95_data)},
            'held': {n: {'value': h.value, 'unit': units[n], 'reason': h.reason,
                         'prior_spread95': _spread_text(h.spread95, units[n]),
                         'estimates_move_by_at_spread95': h.effect95,
                         'probe': h.probe, 'residual_rms_deg_after_refit': h.rms_deg,
                         'estimates_move_by': h.moves} for n, h in self.held.items()},
            'lumped': self.lumped,
            'correlation': {'names': self.names, 'matrix': self.correlation.tolist()},
            'residual_rms_deg': self.rms_deg,
            'sensor_noise_deg': self.noise_deg,
            'residual_rms_per_bag_deg': self.bag_rms_deg,
            'residual_lag1_autocorrelation': self.residual_lag1,
            'simulations': self.simulations,
            'elapsed_s': self.elapsed_s,
            'stages': self.stages,
        }


def _spread_text(spread: float, unit: str) -> str:
    if not math.isfinite(spread):
        return 'none'
    return f'+-{spread:g} degC' if unit == 'degC' else f'x/ {math.exp(spread):.4g}'


def noise_std(angle: np.ndarray) -> float:
    """Sensor noise (rad) from successive differences (robust: median absolute deviation)."""
    d = np.diff(angle)
    return float(1.4826 * np.median(np.abs(d - np.median(d))) / math.sqrt(2.0))


def check_recordings(recs: Sequence[ArmRecording]) -> None:
    """
    Refuse recordings that cannot give a fit.

    :raises IdentifyError: shorter than :data:`MIN_DURATION_S` in total, or no
        recording in which the arm swung by :data:`MIN_SWING_RAD` (the wire never
        transformed) or the voltage changed.
    """
    total = sum(r.duration for r in recs)
    if total < MIN_DURATION_S:
        raise IdentifyError(f'too short: {total:.1f} s recorded, at least '
                            f'{MIN_DURATION_S:g} s needed (the shipped programme takes 116 s)')
    swing = max(float(np.ptp(r.angle)) for r in recs)
    if swing < MIN_SWING_RAD:
        raise IdentifyError(
            f'too little excitation: the arm moved by {math.degrees(swing):.2f} deg at most '
            f'(at least {math.degrees(MIN_SWING_RAD):g} deg shows the wire transformed): '
            "raise the programme's voltage")
    if max(float(np.ptp(r.voltage)) for r in recs) <= 0.0:
        raise IdentifyError('too little excitation: the voltage never changed')


class _Space:
    """
    Maps the optimiser's vector to model parameters.

    Coordinates: ``log`` (ln of the value over the prior), ``abs`` (degC from the prior),
    and two band coordinates that the angle determines directly, so the cost is better
    conditioned: :data:`SHIFT` is the shift of the heating band at the stress holding the
    arm at rest (A_s + sigma_s(0)/C_A, from the prior's), and C_M is the change of the
    cooling band there relative to the heating band (M_s + sigma_s(0)/C_M minus the
    former: the hysteresis width at rest, from the prior's).
    """

    def __init__(self, prior: SmaModelParams, names: Sequence[str]) -> None:
        from .model import SmaModel     # numba: imported when a fit runs, not with the CLI
        self._model = SmaModel
        self.prior = prior
        self.flat = flatten(prior)
        self.names = list(names)
        spec = {s.name: s for s in specs(SmaModelParams)}
        sigma0 = SmaModel(prior).static_stress(0.0)
        self.a0 = sigma0 / prior.wire.stress_influence_austenite
        self.m0 = sigma0 / prior.wire.stress_influence_martensite
        self.kind: list[str] = []
        self.lo: list[float] = []
        self.hi: list[float] = []
        for n in self.names:
            s, p0 = spec.get(n), self.flat.get(n, 0.0)
            if n == SHIFT:
                self.kind.append('band')
                self.lo.append(-30.0)
                self.hi.append(30.0)
            elif n == _CM:
                self.kind.append('band')
                self.lo.append(-15.0)
                self.hi.append(15.0)
            elif s is not None and s.unit == 'degC':
                self.kind.append('abs')
                self.lo.append(max(-30.0, (s.lo if s.lo is not None else -1e9) - p0))
                self.hi.append(min(30.0, (s.hi if s.hi is not None else 1e9) - p0))
            elif s is not None and p0 > 0.0 and s.lo is not None and s.lo >= 0.0:
                self.kind.append('log')
                lo = math.log(s.lo / p0) if s.lo > 0.0 else -math.log(4.0)
                hi = math.log(s.hi / p0) if s.hi is not None else math.log(4.0)
                self.lo.append(max(lo, -math.log(4.0)) * (1 - 1e-9))
                self.hi.append(min(hi, math.log(4.0)) * (1 - 1e-9))
            else:
                raise ParamError(f'--fit {n}: its prior {p0:g} is not positive; give a '
                                 'positive prior with --fixed')
        self.step_coarse = np.array([2e-3 if k == 'log' else 0.05 for k in self.kind])
        self.step_fine = np.array([2e-4 if k == 'log' else 0.01 for k in self.kind])
        self.step_jacobian = np.array([5e-3 if k == 'log' else 0.2 for k in self.kind])
        self.step_restart = np.array([
            RESTART_STEP_OF.get(n, RESTART_STEP_LOG if k == 'log' else RESTART_STEP_DEGC)
            for n, k in zip(self.names, self.kind)])

    def values(self, x: np.ndarray, base: dict[str, float] | None = None
               ) -> dict[str, float]:
        """Physical values of the fitted parameters (the shift: of the four temperatures)."""
        flat = dict(self.flat if base is None else base)
        out: dict[str, float] = {}
        for n, k, xi in zip(self.names, self.kind, x):
            if k == 'abs':
                out[n] = flat[n] + xi
            elif k == 'log':
                out[n] = flat[n] * math.exp(xi)
        if SHIFT in self.names or _CM in self.names:
            flat.update(out)
            sigma = self._model(from_flat(SmaModelParams, flat)).static_stress(0.0)
            heating = sigma / flat['wire.stress_influence_austenite'] - self.a0
            if SHIFT in self.names:
                out[SHIFT] = float(x[self.names.index(SHIFT)]) - heating
            if _CM in self.names:
                wider = float(x[self.names.index(_CM)])
                out[_CM] = sigma / (self.m0 + heating + wider)
        return out

    def params(self, x: np.ndarray, extra: dict[str, float] | None = None
               ) -> SmaModelParams:
        """Return the model at ``x`` (``extra``: further flattened values, e.g. held ones)."""
        flat = dict(self.flat)
        if extra:
            flat.update(extra)
        vals = self.values(x, flat)
        shift = vals.pop(SHIFT, 0.0)
        flat.update(vals)
        for n in _TRANSFORMATION:
            flat[n] = flat[n] + shift
        return from_flat(SmaModelParams, flat)


class _Replayer:
    """Residuals of a parameter vector over all recordings; counts replays."""

    def __init__(self, recs: Sequence[ArmRecording], space: _Space, substeps: int,
                 pool: ThreadPoolExecutor, windows: Sequence[int] | None = None,
                 extra: dict[str, float] | None = None) -> None:
        self.recs = recs
        self.space = space
        self.substeps = substeps
        self.pool = pool
        self.extra = extra
        from .replay import replay_angle
        self._replay = replay_angle
        self.ends = [len(r.t) for r in recs] if windows is None else list(windows)
        self.dts = [np.concatenate(([0.0], np.diff(r.t))) for r in recs]
        self.y = np.concatenate([r.angle[:k] for r, k in zip(recs, self.ends)])
        self.count = 0

    def angles(self, x: np.ndarray) -> list[np.ndarray]:
        try:
            p = self.space.params(x, self.extra)
        except ParamError:
            return [np.full(k, 1e3) for k in self.ends]   # outside a parameter's range
        self.count += len(self.recs)
        return [self._replay(p, r.voltage[:k], dt[:k], self.substeps)
                for r, dt, k in zip(self.recs, self.dts, self.ends)]

    def residual(self, x: np.ndarray) -> np.ndarray:
        return np.concatenate(self.angles(x)) - self.y

    def central_jacobian(self, x: np.ndarray, steps: np.ndarray) -> np.ndarray:
        """Return d residual / d x by central differences over ``steps`` (in the bounds)."""
        def column(i: int) -> np.ndarray:
            up, dn = x.copy(), x.copy()
            up[i] = min(x[i] + steps[i], self.space.hi[i])
            dn[i] = max(x[i] - steps[i], self.space.lo[i])
            return (self.residual(up) - self.residual(dn)) / (up[i] - dn[i])
        return np.column_stack(list(self.pool.map(column, range(len(x)))))

    def jacobian(self, x: np.ndarray, f0: np.ndarray, steps: np.ndarray) -> np.ndarray:
        def column(i: int) -> np.ndarray:
            xx = x.copy()
            h = steps[i] if x[i] + steps[i] <= self.space.hi[i] else -steps[i]
            xx[i] += h
            return (self.residual(xx) - f0) / h
        return np.column_stack(list(self.pool.map(column, range(len(x)))))


def _least_squares(rep: _Replayer, x0: np.ndarray, steps: np.ndarray, *, robust: bool,
                   max_nfev: int, tol: float) -> Any:
    from scipy.optimize import least_squares
    cache: dict[bytes, np.ndarray] = {}

    def fun(x: np.ndarray) -> np.ndarray:
        key = x.tobytes()
        if key not in cache:
            cache.clear()
            cache[key] = rep.residual(x)
        return cache[key]

    def jac(x: np.ndarray) -> np.ndarray:
        return rep.jacobian(x, fun(x), steps)

    lo = np.array(rep.space.lo)
    hi = np.array(rep.space.hi)
    x0 = np.clip(x0, lo + 1e-12, hi - 1e-12)
    return least_squares(fun, x0, jac=jac, bounds=(lo, hi), x_scale=steps * 10.0,
                         method='trf', loss='soft_l1' if robust else 'linear',
                         f_scale=_ROBUST_SCALE_RAD, max_nfev=max_nfev, ftol=tol, xtol=tol,
                         gtol=tol)


def _robust_cost(r: np.ndarray) -> float:
    s = _ROBUST_SCALE_RAD
    return float(np.mean(2.0 * s * s * (np.sqrt(1.0 + (r / s) ** 2) - 1.0)))


def _rms_deg(r: np.ndarray) -> float:
    return math.degrees(float(np.sqrt(np.mean(r * r)))) if len(r) else math.nan


def _stage1_windows(recs: Sequence[ArmRecording]) -> list[int]:
    """Count the samples of each recording before the arm lifts by more than expansion."""
    out = []
    for r in recs:
        lifted = np.nonzero(np.abs(r.angle - r.angle[0]) > STAGE1_LIFT_RAD)[0]
        end = int(lifted[0]) if len(lifted) else len(r.t)
        end = int(np.searchsorted(r.t, r.t[end - 1] - STAGE1_MARGIN_S)) if lifted.size else end
        out.append(max(end, 0))
    return out


def identify(recs: Sequence[ArmRecording], prior: SmaModelParams,
             fit: Sequence[str] = DEFAULT_FIT, *, substeps: int = 2,
             progress: Callable[[str], None] | None = None,
             threads: int | None = None,
             spreads: dict[str, float] | None = None) -> FitResult:
    """
    Fit ``fit`` (full names) of ``prior`` to the recordings.

    :param recs: recordings that start at rest with a cold wire, as the plant starts.
    :param prior: the model whose other parameters are held (``--fixed``).
    :param fit: parameters to fit (see :func:`resolve_fit_names`).
    :param substeps: RK4 steps per sample interval (the simulator's ``sensor.substeps``).
    :param progress: called with one line per stage.
    :param threads: replays run side by side (default: the CPU count, at most 4).
    :param spreads: 95 % spreads of held priors (:func:`resolve_spreads`), over
        :data:`HELD_SPREAD`; a parameter named here is held and its spread enters the
        intervals.
    :raises IdentifyError: see :func:`check_recordings`.
    :raises ParamError: a spread for a fitted parameter.
    """
    started = time.perf_counter()
    say = progress or (lambda text: None)
    check_recordings(recs)
    warnings: list[str] = []
    notes: list[str] = []
    held: dict[str, Held] = {}
    names = list(fit)
    flat = flatten(prior)
    for hold, other, why in INSEPARABLE:
        if other not in names:
            continue
        if hold in names:
            names.remove(hold)
            warnings.append(f'{hold} and {other} cannot be separated from angle and voltage '
                            f'({why}): {hold} held at the prior {flat[hold]:g} from --fixed')
        held[hold] = Held(flat[hold], f'not separable from {other} ({why}); the prior '
                                      'from --fixed')
    spreads = dict(spreads or {})
    for name in HELD_SPREAD:
        if name not in names and name not in held:
            held[name] = Held(flat[name], 'not in --fit: the prior from --fixed')
    for name in spreads:
        if name in names:
            raise ParamError(f'--spread {name}: it is fitted; a spread is for a held prior')
        if name not in held:
            held[name] = Held(flat[name], 'held at the prior from --fixed, with the spread '
                                          'from --spread')
    for name, h in held.items():
        h.spread95 = spreads.get(name, HELD_SPREAD.get(name, math.nan))
    space = _Space(prior, names)
    noise = float(np.median([noise_std(r.angle) for r in recs]))
    workers = threads or min(4, os.cpu_count() or 1)
    stages: list[dict[str, Any]] = []
    count = 0

    def log(stage: str, rep: _Replayer, r: np.ndarray) -> None:
        nonlocal count
        count += rep.count
        stages.append({'stage': stage, 'rms_deg': _rms_deg(r), 'simulations': rep.count,
                       'elapsed_s': time.perf_counter() - started})
        say(f'{stage}: residual {_rms_deg(r):.3f} deg RMS, {rep.count} replays, '
            f'{time.perf_counter() - started:.0f} s')

    with ThreadPoolExecutor(workers) as pool:
        x = np.zeros(len(names))
        thermal = [i for i, n in enumerate(names) if n in THERMAL]
        windows = _stage1_windows(recs)
        window_s = sum(float(r.t[k - 1]) for r, k in zip(recs, windows) if k > 1)
        stage1 = bool(thermal) and window_s >= 5.0
        if stage1:
            sub = _Space(prior, [names[i] for i in thermal])
            off = {n: flat[n] + 100.0 for n in _TRANSFORMATION}   # no transformation
            rep = _Replayer(recs, sub, substeps, pool, windows, off)
            sol = _least_squares(rep, np.zeros(len(thermal)), sub.step_fine, robust=False,
                                 max_nfev=30, tol=1e-6)
            x[thermal] = sol.x
            log(f'1/4 heat balance on the first {window_s:.0f} s', rep, sol.fun)
        elif thermal:
            notes.append('the wire transformed within 5 s: the heat balance was fitted '
                         'with the rest (no separate stage)')
        rep = _Replayer(recs, space, substeps, pool)
        starts = [x]
        grids = [(n, g) for n, g in _GRIDS if n in names]
        for k, (name, grid_values) in enumerate(grids):
            i = names.index(name)
            chosen = []
            for base in starts:
                trials = []
                for v in grid_values:
                    xs = base.copy()
                    xs[i] = v
                    trials.append(xs)
                costs = list(pool.map(lambda xs: _robust_cost(rep.residual(xs)), trials))
                order = [int(j) for j in np.argsort(costs)]
                chosen.append(trials[order[0]])
                if k == 0:       # a second start: the best one at least 4 degC away
                    far = [j for j in order[1:]
                           if abs(trials[j][i] - trials[order[0]][i]) >= 4.0]
                    chosen += [trials[far[0]]] if far else []
            starts = chosen
            log(f'2/4 starts: {name} grid of {len(grid_values)}', rep,
                rep.residual(starts[0]))
        # stage 3 holds the heat balance of stage 1: free, the robust loss trades it
        # against the band and lands in a worse minimum
        free = [i for i in range(len(names)) if i not in thermal or not stage1]
        sub = _Space(prior, [names[i] for i in free])
        heat = {names[i]: float(v) for i, v in zip(thermal, x[thermal])} if stage1 else {}
        heat_values = space.values(np.array([heat.get(n, 0.0) for n in names]))
        extra = {n: heat_values[n] for n in heat}
        best, best_x = None, x
        for j, x0 in enumerate(starts):
            rep = _Replayer(recs, sub, substeps, pool, extra=extra)
            sol = _least_squares(rep, x0[free], sub.step_coarse, robust=True, max_nfev=30,
                                 tol=1e-5)
            log(f'3/4 robust fit from start {j + 1} of {len(starts)}', rep, sol.fun)
            if best is None or sol.cost < best.cost:
                best, best_x = sol, x0.copy()
                best_x[free] = sol.x
            if _rms_deg(sol.fun) < GOOD_RESIDUAL_RATIO * math.degrees(noise):
                break
        # polish, then again from RESTARTS points nearby: the replay is not smooth in the
        # parameters (a hysteresis branch switches at an integration step), so the
        # minimum is only located to within how far apart these land
        rng = np.random.default_rng(RESTART_SEED)
        solutions: list[Any] = []
        for j in range(RESTARTS + 1):
            x0 = best_x if not j else \
                solutions[0].x + rng.standard_normal(len(names)) * space.step_restart
            rep = _Replayer(recs, space, substeps, pool)
            solutions.append(_least_squares(rep, x0, space.step_fine, robust=False,
                                            max_nfev=8, tol=1e-8))
            log('4/4 polish' + (f', restart {j} of {RESTARTS}' if j else ''), rep,
                solutions[-1].fun)
        sol = min(solutions, key=lambda s: float(s.cost))
        # the restarts that explain the data as well; one in a worse minimum does not count
        alike = [s for s in solutions if _rms_deg(s.fun) <= RESTART_ALIKE * _rms_deg(sol.fun)]
        spread_x = [s.x - sol.x for s in alike]
        notes.append(f'{len(alike) - 1} of {RESTARTS} polish restarts near the fit reached a '
                     f'residual within {100 * (RESTART_ALIKE - 1):.0f} % of it; how far apart '
                     'they land is added to the intervals')
        f = sol.fun
        # the intervals' Jacobian: central differences over steps wider than the
        # polish's, which see the branch switches more than the trend
        rep = _Replayer(recs, space, substeps, pool)
        jac = rep.central_jacobian(sol.x, space.step_jacobian)
        count += rep.count
        count += _profiles(recs, space, sol.x, held, substeps, pool)
    x = sol.x
    model = space.params(x)
    physical = space.values(x)
    est = [physical[n] for n in names]
    prior_vals = [0.0 if n == SHIFT else flat[n] for n in names]
    n_par = len(names)
    lag1 = float(np.dot(f[:-1], f[1:]) / max(np.dot(f, f), 1e-300))
    cov_x = _sandwich(jac, f, _blocks(recs), n_par)
    g = _value_jacobian(space, x)
    cov_data = g @ cov_x @ g.T
    # a consider covariance: each held prior's spread through the re-fit's response to it
    cov = cov_data.copy()
    for name, h in held.items():
        if not (math.isfinite(h.spread95) and h.moves):
            if math.isfinite(h.spread95):
                notes.append(f'{name} could not be probed: its spread is not in the '
                             'intervals')
            continue
        per_unit = np.array([h.moves[n] for n in names]) / h.step
        h.effect95 = {n: float(v) for n, v in zip(names, per_unit * h.spread95)}
        cov += np.outer(per_unit, per_unit) * (h.spread95 / 1.96) ** 2
    sd = np.sqrt(np.maximum(np.diag(cov), 0.0))
    sd_data = np.sqrt(np.maximum(np.diag(cov_data), 0.0))
    spread = np.max(np.abs(np.array([g @ d for d in spread_x])), axis=0)
    noise = math.sqrt(float(np.mean(np.diff(f) ** 2)) / 2.0)   # white part of the residual
    corr = _correlation(cov)
    corr_x = _correlation(cov_x)
    ci = [float(1.96 * a + b) for a, b in zip(sd, spread)]
    ci_data = [float(1.96 * a + b) for a, b in zip(sd_data, spread)]
    for i, n in enumerate(names):
        if n in UNDETERMINED:
            ci[i] = max(ci[i], abs(est[i]) * math.expm1(HELD_SPREAD[n]))
            notes.append(f'{n} is fitted as a correction (the other estimates fit better '
                         'with it) but the recording does not determine it: its interval '
                         f'is at least its prior spread (x/ {math.exp(HELD_SPREAD[n]):g})')
    units = _units()
    # what the recording determines: the held priors' part is the user's to narrow
    for n, v, c in zip(names, est, ci_data):
        if units[n] == 'degC':
            if c > WARN_TEMPERATURE_CI:
                warnings.append(f'{n} is poorly determined: {v:+.2f} +- {c:.2f} degC '
                                '(95 %); lengthen the recording or hold it with --fixed')
        elif v != 0.0 and c / abs(v) > WARN_RELATIVE_CI_OF.get(n, WARN_RELATIVE_CI):
            warnings.append(f'{n} is poorly determined: {v:.4g} +- {100 * c / abs(v):.1f} % '
                            '(95 %); lengthen the recording or hold it with --fixed')
    for i in range(n_par):
        for j in range(i + 1, n_par):
            if abs(corr_x[i, j]) > NOTE_CORRELATION:
                notes.append(f'{names[i]} and {names[j]} are strongly correlated '
                             f'({corr_x[i, j]:+.4f} in the fitted coordinates): the data fix '
                             'a combination; each is determined to its interval')
    scale = np.linalg.norm(jac, axis=0)
    if n_par and np.all(scale > 0.0):
        _, sv, vt = np.linalg.svd(jac / scale, full_matrices=False)
        if sv[-1] < SEPARABLE_SV * sv[0]:
            weak = [names[k] for k in np.nonzero(np.abs(vt[-1]) > 0.3)[0]]
            warnings.append(f'{" and ".join(weak)} cannot be separated: they move the angle '
                            'alike in this recording; hold all but one with --fixed')
    for n, c in zip(names, scale):
        if c == 0.0:
            warnings.append(f'{n} does not act on the angle in this recording: held at its '
                            'prior in effect; drop it from --fit')
    rms = _rms_deg(f)
    if rms > WARN_RESIDUAL_RATIO * math.degrees(noise):
        warnings.append(f'the model does not explain the recording: residual {rms:.3f} deg '
                        f'RMS against sensor noise {math.degrees(noise):.3f} deg (a '
                        'parameter outside --fit differs, or the fit found a local minimum)')
    for name, h in held.items():
        moves = ', '.join(f'{n} {v:+.3g}' for n, v in h.moves.items())
        notes.append(f'{name} held at {h.value:g} {units[name]}: {h.reason}. Moved by '
                     f'{h.probe} with everything re-fitted, the residual is {h.rms_deg:.4f} '
                     f'deg RMS (fit {rms:.4f}) and the estimates move by: {moves}')
    lumped: dict[str, dict[str, Any]] = {}
    m = space._model(model)
    sigma = m.static_stress(0.0)
    dx = np.max(np.abs(np.array(spread_x)), axis=0)
    bands = []
    if SHIFT in names:
        bands.append(('heating_band_start_at_rest_degC', m.a_s + sigma / m.c_a,
                      [names.index(SHIFT)], 'A_s + sigma_s(0)/C_A: where the heated wire '
                      'starts to lift the arm from rest'))
    if _CM in names:
        bands.append(('cooling_band_start_at_rest_degC', m.m_s + sigma / m.c_m,
                      [names.index(n) for n in (SHIFT, _CM) if n in names],
                      'M_s + sigma_s(0)/C_M: where the cooling wire starts to lower the '
                      'arm'))
    for key, value, idx, meaning in bands:
        ones = np.ones(len(idx))
        sd_band = math.sqrt(max(float(ones @ cov_x[np.ix_(idx, idx)] @ ones), 0.0))
        lumped[key] = {'value': value, 'unit': 'degC', 'meaning': meaning,
                       'ci95_halfwidth': 1.96 * sd_band + float(np.sum(dx[idx]))}
    if SHIFT in names:
        notes.append(f'{SHIFT} is fitted as the shift of the heating band at the stress that '
                     'holds the arm at rest (lumped: heating_band_start_at_rest_degC, better '
                     'determined than its parts)')
    if _CM in names:
        notes.append(f'{_CM} is fitted as the change of the cooling band at rest relative to '
                     'the heating band (lumped: cooling_band_start_at_rest_degC)')
    bag_rms, fitted = [], []
    start = 0
    for r in recs:
        seg = f[start:start + len(r.t)]
        fitted.append(r.angle + seg)
        bag_rms.append(_rms_deg(seg))
        start += len(r.t)
    return FitResult(model=model, names=names, values=[float(v) for v in est],
                     prior=prior_vals, ci95=ci, ci95_data=ci_data,
                     correlation=corr, held=held, lumped=lumped, rms_deg=rms,
                     noise_deg=math.degrees(noise), bag_rms_deg=bag_rms, fitted=fitted,
                     residual_lag1=lag1, simulations=count,
                     elapsed_s=time.perf_counter() - started, warnings=warnings,
                     notes=notes, stages=stages)


def _correlation(cov: np.ndarray) -> np.ndarray:
    sd = np.sqrt(np.maximum(np.diag(cov), 0.0))
    with np.errstate(invalid='ignore', divide='ignore'):
        return np.nan_to_num(cov / np.outer(sd, sd))


def _blocks(recs: Sequence[ArmRecording]) -> np.ndarray:
    """Block index of every residual: BLOCK_S of one recording each."""
    out, offset = [], 0
    for r in recs:
        b = np.floor(r.t / BLOCK_S).astype(np.int64)
        out.append(b + offset)
        offset = int(b[-1]) + offset + 1
    return np.concatenate(out)


def _sandwich(jac: np.ndarray, f: np.ndarray, blocks: np.ndarray, n_par: int) -> np.ndarray:
    """
    Covariance of the estimate that allows residuals correlated within blocks.

    (J'J)^-1 (sum over blocks of g g') (J'J)^-1 with g = J_b' r_b: a misfit that lasts
    seconds (a model error) widens the intervals; for white noise it is s^2 (J'J)^-1.
    """
    bread = np.linalg.pinv(jac.T @ jac)
    n_blocks = int(blocks[-1]) + 1
    g = np.zeros((n_blocks, n_par))
    np.add.at(g, blocks, jac * f[:, None])
    meat = g.T @ g * n_blocks / max(n_blocks - n_par, 1)
    return bread @ meat @ bread


def _value_jacobian(space: _Space, x: np.ndarray) -> np.ndarray:
    """d(physical values)/d(optimiser vector), by central differences (no replays)."""
    names = space.names
    g = np.zeros((len(names), len(names)))
    for j in range(len(names)):
        h = space.step_fine[j]
        up, dn = x.copy(), x.copy()
        up[j] += h
        dn[j] -= h
        a, b = space.values(up), space.values(dn)
        g[:, j] = [(a[n] - b[n]) / (2 * h) for n in names]
    return g


def _profiles(recs: Sequence[ArmRecording], space: _Space, x: np.ndarray,
              held: dict[str, Held], substeps: int, pool: ThreadPoolExecutor) -> int:
    """
    Move each held parameter, re-fit everything from there, record what changes.

    The start of the re-fit carries the change the data cannot see (the temperatures with
    the ambient; h0 keeping h(80 degC) with h2); a parameter held by ``--spread`` is
    moved by its spread. Fills each :class:`Held`'s probe, ``step`` and ``moves``.

    :return: the number of replays.
    """
    count = 0
    model = flatten(space.params(x))
    before = space.values(x)
    units = _units()
    for name, h in held.items():
        changed = dict(model)
        if name == 'wire.ambient_temperature':
            changed[name] += PROBE_AMBIENT
            for n in _TRANSFORMATION:
                changed[n] += PROBE_AMBIENT
            h.step = PROBE_AMBIENT
        elif name == 'wire.h2':
            changed['wire.h0'] -= changed[name] * (PROBE_H2 - 1.0) * 80.0 ** 2
            changed[name] *= PROBE_H2
            h.step = math.log(PROBE_H2)
        elif math.isfinite(h.spread95):
            h.step = h.spread95
            if units[name] == 'degC':
                changed[name] += h.step
            else:
                changed[name] *= math.exp(h.step)
        else:
            continue
        h.probe = _spread_text(h.step, units[name]).replace('+-', '+').replace('x/ ', 'x')
        try:
            sub = _Space(from_flat(SmaModelParams, changed), space.names)
        except ParamError:
            h.probe += ' (outside the parameter ranges: not probed)'
            continue
        rep = _Replayer(recs, sub, substeps, pool)
        sol = _least_squares(rep, np.zeros(len(space.names)), sub.step_fine, robust=False,
                             max_nfev=PROBE_NFEV, tol=1e-8)
        count += rep.count
        h.rms_deg = _rms_deg(sol.fun)
        after = sub.values(sol.x)
        carried = PROBE_AMBIENT if name == 'wire.ambient_temperature' else 0.0
        h.moves = {n: after[n] + (carried + before[SHIFT] if n == SHIFT else 0.0) - before[n]
                   for n in space.names}
    return count


def fitted_config(cfg: SmaConfig, model: SmaModelParams) -> SmaConfig:
    """Return ``cfg`` with every model copy (simulator, EKF, sliding mode) set to ``model``."""
    arm, tr, wire = model.arm, model.transmission, model.wire
    return dataclasses.replace(
        cfg,
        sim=dataclasses.replace(cfg.sim, arm=arm, transmission=tr, wire=wire),
        ekf=dataclasses.replace(cfg.ekf, arm=arm, transmission=tr, wire=wire),
        sliding_mode=dataclasses.replace(cfg.sliding_mode, arm=arm, transmission=tr))


def _header(result: FitResult, bags: Sequence[str]) -> str:
    units = _units()
    lines = ['# Parameters of the SMA-actuated arm with the model fitted by',
             '#   sma-levitation identify ' + ' '.join(bags),
             '# Every model copy (sma_arm_sim, sma_ekf, sma_sliding_mode) holds the fit '
             '(95 % intervals):']
    for n, v, p, c in zip(result.names, result.values, result.prior, result.ci95):
        lines.append(f'#   {n} = {v:.6g} +- {c:.2g} {units[n]} (prior {p:.6g})')
    for n, h in result.held.items():
        lines.append(f'#   {n} = {h.value:g} {units[n]}, held at the prior (see fit.json)')
    lines.append(f'# Residual {result.rms_deg:.3f} deg RMS (sensor noise '
                 f'{result.noise_deg:.3f} deg); fit.json and fit.png beside this file.')
    lines += [f'# WARNING: {w}' for w in result.warnings]
    return '\n'.join(lines) + '\n\n'


def write_fit(result: FitResult, cfg: SmaConfig, recs: Sequence[ArmRecording],
              out: Path) -> Path:
    """
    Write the params YAML ``out`` and, beside it, fit.json and fit.png.

    The YAML is ``cfg`` (every section, in the package's format) with the model copies
    set to the fit: ``sma-levitation run --params`` and ``ros2 run ... --params-file``
    load it as it is.

    :return: the folder written to.
    """
    out = Path(out)
    folder = out.parent
    folder.mkdir(parents=True, exist_ok=True)
    bags = [str(r.path) for r in recs]
    text = _header(result, bags) + format_params_yaml(
        config_sections(fitted_config(cfg, result.model)))
    out.write_text(text)
    data = result.as_dict()
    data['params_file'] = str(out)
    data['bags'] = [{'path': str(r.path), 'topic': r.topic, 'samples': len(r.t),
                     'duration_s': r.duration, 'sample_interval_s': r.sample_interval,
                     'voltage_source': r.voltage_source, 'notes': r.notes,
                     'residual_rms_deg': rms}
                    for r, rms in zip(recs, result.bag_rms_deg)]
    (folder / 'fit.json').write_text(json.dumps(json_safe(data), indent=2) + '\n')
    plot_fit(result, recs, folder / 'fit.png')
    return folder


def plot_fit(result: FitResult, recs: Sequence[ArmRecording], path: Path) -> None:
    """Voltage, measured and fitted angle, residual; one column per recording (at most 4)."""
    from ..plotting import figure, save
    shown = list(zip(recs, result.fitted))[:4]
    fig, axes = figure(3, len(shown), width=5.0 * len(shown) + 1.0, height=2.0,
                       sharex='col')
    for col, (r, fitted) in enumerate(shown):
        ax_v, ax_a, ax_r = axes[:, col]
        ax_v.plot(r.t, r.voltage, lw=0.8)
        ax_v.set_ylabel('applied V (V)')
        ax_v.set_title(f'{r.path.parent.name}/{r.path.name}', fontsize='small')
        ax_a.plot(r.t, np.degrees(r.angle), lw=0.6, label='measured')
        ax_a.plot(r.t, np.degrees(fitted), lw=0.8, label='fitted model')
        ax_a.set_ylabel('angle (deg)')
        ax_a.legend(fontsize='small', loc='best')
        ax_r.plot(r.t, np.degrees(r.angle - fitted), lw=0.5)
        ax_r.set_ylabel('residual (deg)')
        ax_r.set_xlabel('time (s)')
    save(fig, path, f'identify: residual {result.rms_deg:.3f} deg RMS, sensor noise '
                    f'{result.noise_deg:.3f} deg')

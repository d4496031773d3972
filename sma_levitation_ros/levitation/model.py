# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Levitated plate: operating point, linear 15-state model and nonlinear simulator.

Conventions (SI): ``w`` is the plate deflection, positive downward, i.e. opening the
gaps; ``z_n`` is the change of gap ``n`` from Z0 measured along the unit's axis; ``i_n``
and ``v_n`` are the dynamic coil current and voltage (deviations from I0_n and R I0_n).

Linear model (REFERENCE eqs. 3-5, 15-19), states ``x = [W_1..5, dW_1..5, i_1..5]``::

    M ddW + C dW + K W = -Phi_c' (K_i i - K_z z),    z = Phi_c W
    L_eff di/dt + R i - K_i dz/dt = v
    Phi_c = diag(cos theta_n) Phi,  k = F0 Z0^2 / I0^2,  L0 = 2 k / Z0,  L_eff = L0 + L_leak
    k_i = 2 F0 / I0,  k_z = 2 F0 / Z0

Magnet tilt (seed Fig. 4), modelled as simply as the five-mode basis allows:

- The outer units 1-4 are tilted by theta in the y-z plane, their faces rising towards
  the nearer long edge. The plate is bent (static bend ``W_s`` in the elastic modes, least
  squares) until its slope dw/dy at each outer unit equals the face tilt, so the gap is
  uniform under the face and each force F_n is normal to the plate there.
- The vertical components ``F_n cos theta_n`` carry the weight and hold the bend:
  ``Phi' diag(cos theta) F0 = m g e_1 - K W_s`` (5 equations, 5 forces). The horizontal
  components ``F_n sin theta_n`` (towards the centre) cancel between opposite units; as
  they act along the bent plate's normal they put no membrane force into it (neglected
  second-order effects: membrane stiffening, the wedge gap of a dynamic slope change).
- Gaps are measured along the tilted axis: ``z_n = cos theta_n (w(p_n) - w_s(p_n))``.
- The bend moves weight from the centre unit to the outer units. At the *natural
  deflection angle* (:meth:`PlateModel.natural_deflection_angle`: the slope at the outer
  units of the plate hanging from them alone) the centre force reaches zero; beyond it
  no equilibrium with attracting magnets exists (:class:`ModelError`).
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np
from scipy.optimize import brentq

from . import kernels
from .modal import PlateModes
from .params import (AmplifierParams, DisturbanceParams, GapLimitsParams, MagnetParams,
                     PlateParams, PlateSensorParams, UnitsParams)

__all__ = ['ModelError', 'OperatingPoint', 'LinearModel', 'PlateModel', 'Touchdown',
           'PlateSim', 'OUTER_UNITS', 'N_UNITS']

N_UNITS = kernels.N_UNITS
#: indices (0-based) of the tilted outer units
OUTER_UNITS = (0, 1, 2, 3)
#: random numbers drawn per refill of the noise buffers (speed, not physics)
_NOISE_BLOCK = 4096


class ModelError(ValueError):
    """No equilibrium or an invalid model request; the message gives the numbers."""


@dataclass(frozen=True)
class OperatingPoint:
    """
    The levitated equilibrium (bent for a tilt) and its linearisation constants.

    Arrays have shape (5,) per unit unless stated.
    """

    tilt: float                  #: outer-unit tilt theta (rad)
    cos_tilt: np.ndarray         #: cos theta_n (1 for the centre unit)
    bend: np.ndarray             #: static modal coordinates W_s, shape (M,) (m)
    deflection: np.ndarray       #: static deflection w_s at the units (m, downward)
    force: np.ndarray            #: F0_n along each unit's axis (N)
    horizontal_force: np.ndarray  #: F0_n sin theta_n, towards the centre (N)
    current: np.ndarray          #: I0_n (A)
    magnet_constant: float       #: k = F0 Z0^2 / I0^2 of every unit (N m^2/A^2)
    k_i: np.ndarray              #: 2 F0 / I0 (N/A)
    k_z: np.ndarray              #: 2 F0 / Z0 (N/m)
    inductance: float            #: L0 = 2 k / Z0 at the nominal gap (H)
    effective_inductance: float  #: L_eff = L0 + L_leak (H)
    bias_voltage: np.ndarray     #: R I0_n (V)


@dataclass(frozen=True)
class LinearModel:
    """
    x' = A x + B v + E d,  y = C x (gaps),  y_m = C_measured x (gaps and currents).

    :ivar a: (15, 15).
    :ivar b: (15, 5), input dynamic coil voltages (V).
    :ivar c: (5, 15), gap displacements at the sensors (m).
    :ivar c_measured: (10, 15), gaps then dynamic currents (A).
    :ivar e_units: (15, 5), vertical forces at the units (N, downward).
    :ivar e_point: (15,), the disturbance point force (N, downward).
    """

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    c_measured: np.ndarray
    e_units: np.ndarray
    e_point: np.ndarray


class PlateModel:
    """
    Modal plate with five magnet units: equilibrium and linear model.

    :param plate: parameter group of the plate.
    :param units: parameter group of the magnet units.
    :param magnet: parameter group of the magnets (``magnet.tilt`` selects the bend).
    :param disturbance: where the disturbance force acts (for ``e_point``); optional.

    :raises ModelError: the tilt is at or beyond the natural deflection angle.
    """

    def __init__(self, plate: PlateParams, units: UnitsParams, magnet: MagnetParams,
                 disturbance: DisturbanceParams | None = None) -> None:
        """Build the modal basis, the shapes at the units and the operating point."""
        self.plate = plate
        self.units = units
        self.magnet = magnet
        self.modes = PlateModes(plate)
        self.points = np.array(units.points, dtype=float)
        self.phi = self.modes.matrix(self.points)
        self.slope_y = self.modes.shapes(self.points[:, 0], self.points[:, 1], (0, 1))
        if abs(np.linalg.det(self.phi)) < 1e-9:
            raise ModelError('mode shapes at the units are singular: the units cannot '
                             'hold every mode')
        self.gravity_load = self.modes.gravity_load(plate.gravity)
        d = disturbance if disturbance is not None else DisturbanceParams()
        self.phi_disturbance = self.modes.shapes(d.x, d.y)
        k_diag = np.diag(self.modes.stiffness)
        elastic = self.modes.is_elastic()
        omega = np.sqrt(np.where(elastic, k_diag, 0.0) / self.modes.mass)
        self.damping = np.diag(2.0 * plate.modal_damping * omega * self.modes.mass)
        self.op = self.operating_point(magnet.tilt)

    # ---------------------------------------------------------------- equilibrium

    def _outer_sign(self) -> np.ndarray:
        """+1 for outer units on the y < b/2 side, -1 on the other, 0 for the centre."""
        s = np.zeros(N_UNITS)
        for n in OUTER_UNITS:
            s[n] = 1.0 if self.points[n, 1] < 0.5 * self.plate.length_y else -1.0
        return s

    def bend_for(self, tilt: float) -> np.ndarray:
        """
        Return the static bend W_s whose slope dw/dy at the outer units is the tilt.

        Least squares over the elastic modes (rigid modes stay zero), shape (M,) (m).
        """
        elastic = np.flatnonzero(self.modes.is_elastic())
        outer = list(OUTER_UNITS)
        target = math.tan(tilt) * self._outer_sign()[outer]
        bend = np.zeros(self.modes.count)
        if tilt == 0.0 or elastic.size == 0:
            return bend
        sol, *_ = np.linalg.lstsq(self.slope_y[np.ix_(np.asarray(outer), elastic)], target,
                                  rcond=None)
        bend[elastic] = sol
        return bend

    def static_forces(self, tilt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """
        Return the forces along the unit axes that hold the plate bent for ``tilt``.

        :return: (F0 (5,) N, cos theta_n (5,), W_s (M,) m); F0 may be negative (no equilibrium).
        """
        cos_t = np.ones(N_UNITS)
        cos_t[list(OUTER_UNITS)] = math.cos(tilt)
        bend = self.bend_for(tilt)
        load = self.gravity_load - self.modes.stiffness @ bend
        force = np.linalg.solve(self.phi.T * cos_t, load)
        return force, cos_t, bend

    def natural_deflection_angle(self) -> float:
        """
        Tilt (rad) at which some unit's static force reaches zero (the centre's).

        Equivalently the slope at the outer units of the plate hanging from them alone.
        """
        def smallest(t: float) -> float:
            return float(np.min(self.static_forces(t)[0]))

        hi = 0.5 * math.pi * 0.999
        if smallest(hi) > 0.0:
            return math.inf
        return brentq(smallest, 0.0, hi, xtol=1e-14)

    def operating_point(self, tilt: float) -> OperatingPoint:
        """
        Equilibrium and linearisation constants for outer-unit tilt ``tilt`` (rad).

        :raises ModelError: a static force is not positive (tilt past natural deflection).
        """
        mg = self.magnet
        force, cos_t, bend = self.static_forces(tilt)
        if np.any(force <= 0.0):
            n = int(np.argmin(force))
            raise ModelError(
                f'no equilibrium at tilt {math.degrees(tilt):.2f} deg: unit {n + 1} would '
                f'need F0 = {force[n]:.3g} N (natural deflection angle '
                f'{math.degrees(self.natural_deflection_angle()):.2f} deg)')
        z0 = mg.nominal_gap
        # the magnet constant is set by the corner units of the flat plate
        flat, _, _ = self.static_forces(0.0)
        k = float(flat[OUTER_UNITS[0]]) * z0 ** 2 / mg.corner_current ** 2
        current = z0 * np.sqrt(force / k)
        l0 = 2.0 * k / z0
        return OperatingPoint(
            tilt=float(tilt), cos_tilt=cos_t, bend=bend, deflection=self.phi @ bend,
            force=force, horizontal_force=force * np.sqrt(1.0 - cos_t ** 2),
            current=current, magnet_constant=k, k_i=2.0 * force / current,
            k_z=2.0 * force / z0, inductance=l0,
            effective_inductance=l0 + mg.leakage_inductance,
            bias_voltage=mg.resistance * current)

    # ---------------------------------------------------------------- linear model

    def linear(self) -> LinearModel:
        """Return the 15-state linear model at the operating point (eqs. 15-19)."""
        op = self.op
        m = N_UNITS
        minv = 1.0 / self.modes.mass
        phic = op.cos_tilt[:, None] * self.phi
        a = np.zeros((3 * m, 3 * m))
        a[:m, m:2 * m] = np.eye(m)
        a[m:2 * m, :m] = -minv[:, None] * (self.modes.stiffness
                                           - phic.T @ (op.k_z[:, None] * phic))
        a[m:2 * m, m:2 * m] = -minv[:, None] * self.damping
        a[m:2 * m, 2 * m:] = -minv[:, None] * (phic.T * op.k_i)
        a[2 * m:, m:2 * m] = (op.k_i[:, None] * phic) / op.effective_inductance
        a[2 * m:, 2 * m:] = -np.eye(m) * self.magnet.resistance / op.effective_inductance
        b = np.zeros((3 * m, m))
        b[2 * m:, :] = np.eye(m) / op.effective_inductance
        c = np.zeros((m, 3 * m))
        c[:, :m] = phic
        cm = np.zeros((2 * m, 3 * m))
        cm[:m, :m] = phic
        cm[m:, 2 * m:] = np.eye(m)
        e_units = np.zeros((3 * m, m))
        e_units[m:2 * m, :] = minv[:, None] * self.phi.T
        e_point = np.zeros(3 * m)
        e_point[m:2 * m] = minv * self.phi_disturbance
        return LinearModel(a, b, c, cm, e_units, e_point)


@dataclass(frozen=True)
class Touchdown:
    """A gap limit was reached: the run ends there."""

    time: float   #: simulated time (s)
    unit: int     #: unit number 1..5
    kind: str     #: 'contact' (gap <= min_gap) or 'fall' (gap >= max_gap)
    gap: float    #: the gap at detection (m)


class PlateSim:
    """
    Nonlinear plate plant: five modes, five magnets F = k (I/Z)^2, five coils.

    State (absolute): modal coordinates W (m), their rates (m/s), coil currents I (A).
    Per substep (fixed-step RK4): the true gaps from the modal coordinates, the magnet
    forces at those gaps, coil circuits ``L(Z) dI/dt = V - R I + (2 k I / Z^2) dZ/dt``
    with ``L(Z) = 2 k / Z + L_leak``, gravity, internal damping and the disturbance force
    (held over the sample). The coil voltage is clamped to +-max_voltage.

    A gap at or below ``min_gap`` or at or above ``max_gap`` after a substep is a
    :class:`Touchdown`; the state is frozen there and later steps do nothing.

    The arithmetic of a sample is in :mod:`.kernels` (compiled: :func:`.kernels.rates`,
    :func:`.kernels.step`, :func:`.kernels.measure`); this class holds the constants,
    the state, the random draws and the touchdown record.
    """

    def __init__(self, model: PlateModel, amplifier: AmplifierParams,
                 limits: GapLimitsParams, sensor: PlateSensorParams,
                 disturbance: DisturbanceParams, sample_period: float) -> None:
        """Build the plant at its (bent) equilibrium; ``sample_period`` in s."""
        if not sample_period > 0.0:
            raise ModelError(f'sample_period={sample_period!r} must be > 0')
        self.model = model
        self.amplifier = amplifier
        self.limits = limits
        self.sensor = sensor
        self.disturbance = disturbance
        self.sample_period = float(sample_period)
        op = model.op
        m = N_UNITS
        mg = model.magnet
        self._z0 = mg.nominal_gap
        self._min_gap = limits.min_gap
        self._max_gap = limits.max_gap
        minv = 1.0 / model.modes.mass
        phic = op.cos_tilt[:, None] * model.phi
        self._bias = op.bias_voltage.copy()
        self._x_eq = np.concatenate([op.bend, np.zeros(m), op.current])
        #: the constants in the kernels' order (:mod:`.kernels`, ``C_*`` and ``O_*``)
        self.c = kernels.sim_constants(
            k=op.magnet_constant, r=mg.resistance, l_leak=mg.leakage_inductance,
            z0=self._z0, min_gap=limits.min_gap, max_gap=limits.max_gap,
            max_voltage=amplifier.max_voltage, phic=phic,
            mech=np.hstack([-minv[:, None] * model.modes.stiffness,
                            -minv[:, None] * model.damping]),
            force_map=-minv[:, None] * phic.T,             # vertical components
            gap_offset=self._z0 - phic @ op.bend, gravity=minv * model.gravity_load,
            dist_map=minv * model.phi_disturbance, bias=self._bias, x_eq=self._x_eq)
        # preallocated work arrays of the step
        self.x = self._x_eq.copy()
        self.voltage = self._bias.copy()
        #: the kernels' work array (:data:`.kernels.WORK_SHAPE`)
        self.work = np.zeros(kernels.WORK_SHAPE)
        aux = self.work[kernels.W_AUX]
        self._acc = aux[kernels.A_ACC:kernels.A_ACC + m]
        self._gap = aux[kernels.A_GAP:kernels.A_GAP + m]
        self._frc = aux[kernels.A_FORCE:kernels.A_FORCE + m]
        self._truth = np.empty(3 * m)
        self._volt = np.empty(m)
        self._meas = np.empty(2 * m)
        self._no_noise = np.zeros(2 * m)
        #: RK4 step (s): the sample period over sensor.substeps
        self.substep_period = self.sample_period / sensor.substeps
        kernels.warm_up()
        self.reset()

    # ---------------------------------------------------------------- state

    def reset(self) -> None:
        """Back to the equilibrium at t = 0, noise generators re-seeded."""
        self.x[:] = self._x_eq
        self.time = 0.0
        self.touchdown: Touchdown | None = None
        self.voltage[:] = self._bias
        self.force = 0.0
        self._noise_rng = np.random.default_rng(self.sensor.seed)
        self._dist_rng = np.random.default_rng(self.disturbance.seed)
        self._noise = np.empty((0, 2 * N_UNITS))
        self._dist = np.empty(0)
        self._noise_pos = 0
        self._dist_pos = 0

    @property
    def equilibrium(self) -> np.ndarray:
        """Absolute equilibrium state [W_s, 0, I0], shape (15,)."""
        return self._x_eq.copy()

    @property
    def gaps(self) -> np.ndarray:
        """Return the true gaps Z_n (m), shape (5,)."""
        out = np.empty(N_UNITS)
        kernels.gaps(self.c, self.x, out)
        return out

    def truth(self) -> np.ndarray:
        """
        Ground truth [z (5, m), i (5, A), W - W_s (5, m)] now, shape (15,).

        The three properties below in one call (:func:`.kernels.truth`); the returned
        array is reused by the next call, copy it to keep it.
        """
        kernels.truth(self.c, self.x, self._truth)
        return self._truth

    @property
    def gap_displacement(self) -> np.ndarray:
        """Return the true z_n = Z_n - Z0 (m), shape (5,)."""
        return self.truth()[:N_UNITS].copy()

    @property
    def dynamic_current(self) -> np.ndarray:
        """Return the true i_n = I_n - I0_n (A), shape (5,)."""
        return self.truth()[N_UNITS:2 * N_UNITS].copy()

    @property
    def modal_displacement(self) -> np.ndarray:
        """W - W_s (m), shape (M,)."""
        return self.truth()[2 * N_UNITS:].copy()

    @property
    def dynamic_voltage(self) -> np.ndarray:
        """Return the applied V_n - R I0_n (V) over the last step, shape (5,)."""
        return self.voltage - self._bias

    # ---------------------------------------------------------------- dynamics

    def rates(self, state: np.ndarray, dynamic_voltage: np.ndarray,
              force: float = 0.0) -> np.ndarray:
        """
        Return dx/dt, shape (15,), at an absolute ``state`` (no voltage clamp).

        For tests and linearisation checks: ``dynamic_voltage`` (V, (5,)) is added to
        the bias voltages; ``force`` (N, downward) acts at the disturbance point.
        """
        self._volt[:] = self._bias + np.asarray(dynamic_voltage, dtype=float)
        kernels.hold_accelerations(self.c, float(force), self._acc)
        out = np.empty(3 * N_UNITS)
        kernels.rates(self.c, np.ascontiguousarray(state, dtype=float), self._volt, self._acc,
                      out, self._frc)
        return out

    def clamp_voltage(self, dynamic_voltage: np.ndarray) -> np.ndarray:
        """
        Total coil voltages R I0 + v clamped to +-max_voltage, shape (5,) (V).

        A non-finite command gives the bias voltage (v = 0) on that channel.
        """
        out = np.empty(N_UNITS)
        kernels.clamp_voltage(self.c, np.ascontiguousarray(dynamic_voltage, dtype=float), out)
        return out

    def draws(self) -> tuple[np.ndarray, int, np.ndarray, int]:
        """
        Return the random draws for the coming samples, refilled when used up.

        :return: (sensor noise block (rows, 10) (m, A), next row, disturbance forces (N) (N,),
            next entry); a source with zero std has an empty buffer (no draws).
            Advance with :meth:`consume`. The streams are the same whether the
            samples are taken one by one or in blocks (:func:`.closed_loop.simulate`).
        """
        m = N_UNITS
        sg, si = self.sensor.gap_noise_std, self.sensor.current_noise_std
        if (sg > 0.0 or si > 0.0) and self._noise_pos >= self._noise.shape[0]:
            self._noise = self._noise_rng.standard_normal((_NOISE_BLOCK, 2 * m))
            self._noise[:, :m] *= sg
            self._noise[:, m:] *= si
            self._noise_pos = 0
        std = self.disturbance.force_std
        if std != 0.0 and self._dist_pos >= self._dist.size:
            self._dist = self._dist_rng.standard_normal(_NOISE_BLOCK) * std
            self._dist_pos = 0
        return self._noise, self._noise_pos, self._dist, self._dist_pos

    def consume(self, noise_pos: int, dist_pos: int) -> None:
        """Set the next unused noise row and disturbance entry (after :meth:`draws`)."""
        self._noise_pos = int(noise_pos)
        self._dist_pos = int(dist_pos)

    def _next_force(self) -> float:
        _, _, dist, pos = self.draws()
        if dist.size == 0:
            return 0.0
        self._dist_pos = pos + 1
        return float(dist[pos])

    def step(self, dynamic_voltage: np.ndarray) -> Touchdown | None:
        """
        Hold the voltages (V, (5,), clamped) for one sample period.

        :return: the touchdown, if one happened during this step (also in ``self.touchdown``).
        """
        if self.touchdown is not None:
            return None
        self.force = self._next_force()
        s = kernels.step(self.c, self.x, self.voltage, self.work,
                         np.ascontiguousarray(dynamic_voltage, dtype=float), self.force,
                         self.substep_period, self.sensor.substeps)
        if s >= 0:
            return self._touchdown(self.time + (s + 1) * self.substep_period)
        self.time += self.sample_period
        return None

    def after_steps(self, time: float, substep: int, force: float) -> Touchdown | None:
        """
        Take over the outcome of kernel steps (:func:`.kernels.closed_loop`).

        ``time`` (s) is the time before the last step if ``substep`` >= 0 (the touchdown
        after that substep), else after it; ``force`` (N) the last disturbance force.
        """
        self.time = float(time)
        self.force = float(force)
        if substep >= 0:
            return self._touchdown(self.time + (substep + 1) * self.substep_period)
        return None

    def _touchdown(self, t: float) -> Touchdown:
        """Record the touchdown after a substep ending at ``t``; never keep a NaN."""
        if not np.all(np.isfinite(self.x)):
            self.x[:] = self.work[kernels.W_XPREV]
            self._gap[:] = self.gaps
        gap = self._gap
        lo, hi = int(np.argmin(gap)), int(np.argmax(gap))
        if gap[lo] <= self._min_gap or not np.all(np.isfinite(gap)):
            self.touchdown = Touchdown(t, lo + 1, 'contact', float(gap[lo]))
        elif gap[hi] >= self._max_gap:
            self.touchdown = Touchdown(t, hi + 1, 'fall', float(gap[hi]))
        else:   # non-finite rates from a finite state: report as contact at the minimum
            self.touchdown = Touchdown(t, lo + 1, 'contact', float(gap[lo]))
        self.time = t
        return self.touchdown

    def measure(self) -> np.ndarray:
        """
        Measured [z_1..5 (m), i_1..5 (A)] with sensor noise, shape (10,).

        The returned array is reused by the next call; copy it to keep it.
        """
        noise, pos, _, _ = self.draws()
        if noise.shape[0]:
            kernels.measure(self.c, self.x, noise[pos], self._meas)
            self._noise_pos = pos + 1
        else:
            kernels.measure(self.c, self.x, self._no_noise, self._meas)
        return self._meas

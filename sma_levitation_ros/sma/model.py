# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Equations of the SMA-actuated arm (REFERENCE.md §1, eqs. 1-6).

State ``x = (theta, omega, sigma, T)``: arm angle (rad, from horizontal), angular
velocity (rad/s), wire stress (Pa), wire temperature (degC). In the plant the
martensite fraction xi is an algebraic function of (sigma, T) on the active branch of
the cosine kinetics; the branch memory (:class:`PhaseMemory`) switches on every
reversal so that xi stays continuous, with return-point memory for minor loops. The
EKF uses the estimator form (:meth:`SmaModel.derivatives_xi`), where xi is a state of
its own. The simulator and the EKF share this module.

The per-sample arithmetic is in :mod:`.kernels` (compiled); this module is its
interface: constants from the parameters, the memory, and the statics.
"""

from __future__ import annotations

import math

import numpy as np

from . import kernels
from .params import SmaModelParams

__all__ = ['PhaseMemory', 'SmaModel']

_PI = math.pi


class PhaseMemory:
    """
    Hysteresis memory of the phase kinetics (a view of a float array for the kernels).

    :ivar heating: True on the heating (M -> A) branch, False on cooling (A -> M).
    :ivar xi_m: amplitude of the heating curve (eq. 4).
    :ivar xi_a: offset of the cooling curve (eq. 5).
    :ivar cap: heating branch: xi never exceeds the fraction at the last reversal.
    :ivar floor: cooling branch: xi never falls below the fraction at the last reversal.
    :ivar left_heating: xi when the heating branch was last left (-1: never).
    :ivar left_cooling: xi when the cooling branch was last left (-1: never).
    :ivar array: the values in the kernels' order (:mod:`.kernels`, ``M_*``).
    """

    __slots__ = ('array',)

    def __init__(self, heating: bool = False, xi_m: float = 1.0, xi_a: float = 0.0,
                 cap: float = 1.0, floor: float = 0.0, left_heating: float = -1.0,
                 left_cooling: float = -1.0) -> None:
        """Memory with the given branch and curve parameters."""
        self.array = np.array([1.0 if heating else 0.0, xi_m, xi_a, cap, floor,
                               left_heating, left_cooling], dtype=float)

    def copy(self) -> PhaseMemory:
        """Independent copy."""
        new = PhaseMemory.__new__(PhaseMemory)
        new.array = self.array.copy()
        return new

    def __eq__(self, other: object) -> bool:
        """Equal branch and curve parameters."""
        if not isinstance(other, PhaseMemory):
            return NotImplemented
        return bool(np.array_equal(self.array, other.array))

    def __repr__(self) -> str:
        """Field by field."""
        fields = ', '.join(f'{name}={getattr(self, name)!r}' for name in _MEM_FIELDS)
        return f'PhaseMemory({fields})'

    @property
    def heating(self) -> bool:
        """Return True on the heating branch."""
        return bool(self.array[kernels.M_HEATING] != 0.0)

    @heating.setter
    def heating(self, value: bool) -> None:
        self.array[kernels.M_HEATING] = 1.0 if value else 0.0


def _mem_field(index: int, doc: str) -> property:
    def get(self: PhaseMemory) -> float:
        return float(self.array[index])

    def put(self: PhaseMemory, value: float) -> None:
        self.array[index] = value
    return property(get, put, doc=doc)


_MEM_FIELDS = ('heating', 'xi_m', 'xi_a', 'cap', 'floor', 'left_heating', 'left_cooling')
for _i, _name in enumerate(_MEM_FIELDS[1:], start=1):
    setattr(PhaseMemory, _name, _mem_field(_i, _name))


class SmaModel:
    """Continuous-time arm, wire and heat equations with analytic Jacobian."""

    def __init__(self, params: SmaModelParams) -> None:
        """Precompute the constants of ``params`` (an SmaModelParams)."""
        self.params = params
        arm, tr, w = params.arm, params.transmission, params.wire
        self.inertia = arm.inertia
        self.damping = arm.damping
        self.g_torque = arm.gravity_torque
        self.k_spring = arm.spring_stiffness
        self.tau_s0 = arm.spring_preload
        self.k_sigma = tr.torque_per_stress              # N m / Pa
        self.strain_per_rad = tr.wire_count * tr.pulley_radius / w.length
        area = tr.wire_area
        self.resistance = w.resistance_per_length * w.length
        self.heat_capacity = w.density * area * w.length * w.specific_heat   # J/degC
        self.lateral_area = math.pi * tr.wire_diameter * w.length
        self.h0, self.h2 = w.h0, w.h2
        self.t_amb = w.ambient_temperature
        self.d_a, self.d_m = w.modulus_austenite, w.modulus_martensite
        self.theta_coef = w.thermal_coefficient
        self.eps_l = w.max_recoverable_strain
        self.a_s, self.a_f = w.austenite_start, w.austenite_finish
        self.m_s, self.m_f = w.martensite_start, w.martensite_finish
        self.c_a, self.c_m = w.stress_influence_austenite, w.stress_influence_martensite
        self.aa = _PI / (self.a_f - self.a_s)
        self.ba = -self.aa / self.c_a
        self.am = _PI / (self.m_s - self.m_f)
        self.bm = -self.am / self.c_m
        self.return_point = w.minor_loops == 'return_point'
        c = np.zeros(kernels.N_CONSTANTS)
        for index, value in ((kernels.C_INERTIA, self.inertia),
                             (kernels.C_DAMPING, self.damping),
                             (kernels.C_G_TORQUE, self.g_torque),
                             (kernels.C_K_SPRING, self.k_spring),
                             (kernels.C_TAU_S0, self.tau_s0), (kernels.C_K_SIGMA, self.k_sigma),
                             (kernels.C_STRAIN_PER_RAD, self.strain_per_rad),
                             (kernels.C_RESISTANCE, self.resistance),
                             (kernels.C_HEAT_CAPACITY, self.heat_capacity),
                             (kernels.C_LATERAL_AREA, self.lateral_area),
                             (kernels.C_H0, self.h0), (kernels.C_H2, self.h2),
                             (kernels.C_T_AMB, self.t_amb), (kernels.C_D_A, self.d_a),
                             (kernels.C_D_M, self.d_m), (kernels.C_THETA_COEF, self.theta_coef),
                             (kernels.C_EPS_L, self.eps_l), (kernels.C_A_S, self.a_s),
                             (kernels.C_M_F, self.m_f), (kernels.C_C_A, self.c_a),
                             (kernels.C_C_M, self.c_m),
                             (kernels.C_AA, self.aa), (kernels.C_BA, self.ba),
                             (kernels.C_AM, self.am), (kernels.C_BM, self.bm),
                             (kernels.C_RETURN_POINT, 1.0 if self.return_point else 0.0)):
            c[index] = value
        #: the constants in the kernels' order (:mod:`.kernels`, ``C_*``)
        self.c = c
        kernels.warm_up()

    # ----------------------------------------------------------------- statics
    def load_torque(self, theta: float) -> float:
        """Gravity plus bias-spring torque tau_g + tau_s (N m) at angle theta (rad)."""
        return self.g_torque * math.cos(theta) + self.k_spring * theta + self.tau_s0

    def static_stress(self, theta: float) -> float:
        """Wire stress holding the arm still at theta (Pa): sigma_s of Fig. 2."""
        return self.load_torque(theta) / self.k_sigma

    def cooling_time_constant(self, temperature: float | None = None) -> float:
        """Return m c_p / (h(T) A_c) (s), at T (degC; ambient if None)."""
        t = self.t_amb if temperature is None else temperature
        return self.heat_capacity / ((self.h0 + self.h2 * t * t) * self.lateral_area)

    def steady_temperature(self, voltage: float) -> float:
        """Wire temperature (degC) where V^2/R balances convection."""
        p = voltage * voltage / self.resistance
        lo, hi = self.t_amb, self.t_amb + 2000.0
        for _ in range(80):
            mid = 0.5 * (lo + hi)
            h = self.h0 + self.h2 * mid * mid
            if h * self.lateral_area * (mid - self.t_amb) < p:
                lo = mid
            else:
                hi = mid
        return 0.5 * (lo + hi)

    def transformation_band(self, sigma: float, heating: bool = True) -> tuple[float, float]:
        """Stress-shifted (start, finish) temperatures (degC) at stress sigma (Pa)."""
        if heating:
            return self.a_s + sigma / self.c_a, self.a_f + sigma / self.c_a
        return self.m_s + sigma / self.c_m, self.m_f + sigma / self.c_m

    # ---------------------------------------------------------- phase kinetics
    def xi(self, sigma: float, temp: float, mem: PhaseMemory) -> tuple[float, float, float]:
        """Martensite fraction and its partials (xi, dxi/dT, dxi/dsigma) on the branch."""
        return kernels.xi_branch(self.c, mem.array, sigma, temp)

    def _xi2(self, sigma: float, temp: float,
             mem: PhaseMemory) -> tuple[float, float, float]:
        """Second partials (xi_TT, xi_Ts, xi_ss) on the active branch."""
        return kernels.xi_second(self.c, mem.array, sigma, temp)

    def update_memory(self, mem: PhaseMemory, sigma: float, temp: float,
                      dsigma: float, dtemp: float) -> bool:
        """
        Switch branch if the effective temperature T - sigma/C reverses.

        xi stays continuous across the switch. If xi has not changed since the new
        branch was last left (a reversal without transformation in between), that
        branch's curve is kept and capped (heating) or floored (cooling) at xi: the
        minor loop retraces (return-point memory), so temperature dithers cannot
        ratchet xi. Otherwise the new curve passes through the current point.
        Returns True when the branch switched.
        """
        return kernels.update_memory(self.c, mem.array, sigma, temp, dsigma, dtemp)

    # ---------------------------------------------------------------- dynamics
    def derivatives(self, theta: float, omega: float, sigma: float, temp: float,
                    voltage: float, mem: PhaseMemory) -> tuple[float, float, float, float]:
        """
        Return the state's time derivatives: theta', omega', sigma', T'.

        The stop at theta = 0 holds the arm while the wire cannot lift it; a slack
        wire (sigma <= 0) cannot be compressed.
        """
        return kernels.derivatives(self.c, mem.array, theta, omega, sigma, temp, voltage)

    # ------------------------------------------------- estimator form (xi a state)
    def derivatives_xi(self, theta: float, omega: float, sigma: float, temp: float,
                       xi: float, voltage: float,
                       mem: PhaseMemory) -> tuple[float, float, float, float, float]:
        """
        Rates of (theta, omega, sigma, T, xi) with xi a state of its own.

        The kinetics give xi' = k_T T' + k_s sigma' with the partials of the active
        branch's curve at (sigma, T); the moduli use the state xi. Where xi equals
        the curve, this is :meth:`derivatives` plus xi'. The EKF uses this form so that
        it can correct xi from the measured motion.
        """
        return kernels.derivatives_xi(self.c, mem.array, theta, omega, sigma, temp, xi, voltage)

    def jacobian_xi(self, theta: float, omega: float, sigma: float, temp: float, xi: float,
                    voltage: float, mem: PhaseMemory) -> np.ndarray:
        """Analytic 5x5 Jacobian of :meth:`derivatives_xi` w.r.t. (theta, omega, sigma, T, xi)."""
        jac = np.zeros((5, 5))
        kernels.jacobian_xi(self.c, mem.array, theta, omega, sigma, temp, xi, voltage, jac)
        return jac

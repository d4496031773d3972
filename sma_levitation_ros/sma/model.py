# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Equations of the SMA-actuated arm (REFERENCE.md §1, eqs. 1-6).

State ``x = (theta, omega, sigma, T)``: arm angle (rad, from horizontal), angular
velocity (rad/s), wire stress (Pa), wire temperature (degC). In the plant the
martensite fraction xi is an algebraic function of (sigma, T) on the active branch of
the cosine kinetics; the branch memory (:class:`PhaseMemory`) switches on every
reversal so that xi stays continuous, with return-point memory for minor loops. The
EKF uses the estimator form (:meth:`SmaModel.derivatives_xi`), where xi is a state of
its own. The simulator and the EKF share this module.

Scalar ``math`` throughout: it runs at every step of a kHz loop.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .params import SmaModelParams

__all__ = ['PhaseMemory', 'SmaModel']

_PI = math.pi


@dataclass
class PhaseMemory:
    """Hysteresis memory of the phase kinetics.

    Attributes:
        heating: True on the heating (M -> A) branch, False on cooling (A -> M).
        xi_m: amplitude of the heating curve (eq. 4).
        xi_a: offset of the cooling curve (eq. 5).
        cap: heating branch: xi never exceeds the fraction at the last reversal.
        floor: cooling branch: xi never falls below the fraction at the last reversal.
        left_heating, left_cooling: xi when each branch was last left (-1: never).
    """

    heating: bool = False
    xi_m: float = 1.0
    xi_a: float = 0.0
    cap: float = 1.0
    floor: float = 0.0
    left_heating: float = -1.0
    left_cooling: float = -1.0

    def copy(self) -> PhaseMemory:
        """Independent copy."""
        return PhaseMemory(self.heating, self.xi_m, self.xi_a, self.cap, self.floor,
                           self.left_heating, self.left_cooling)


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

    # ----------------------------------------------------------------- statics
    def load_torque(self, theta: float) -> float:
        """Gravity plus bias-spring torque tau_g + tau_s (N m) at angle theta (rad)."""
        return self.g_torque * math.cos(theta) + self.k_spring * theta + self.tau_s0

    def static_stress(self, theta: float) -> float:
        """Wire stress holding the arm still at theta (Pa): sigma_s of Fig. 2."""
        return self.load_torque(theta) / self.k_sigma

    def cooling_time_constant(self, temperature: float | None = None) -> float:
        """m c_p / (h(T) A_c) (s), at T (degC; ambient if None)."""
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
        if mem.heating:
            phi = self.aa * (temp - self.a_s) + self.ba * sigma
            if phi <= 0.0:
                return min(mem.xi_m, mem.cap, 1.0), 0.0, 0.0
            if phi >= _PI:
                return 0.0, 0.0, 0.0
            half = 0.5 * mem.xi_m
            value = half * (math.cos(phi) + 1.0)
            if value >= mem.cap:
                return mem.cap, 0.0, 0.0
            s = half * math.sin(phi)
            return value, -s * self.aa, -s * self.ba
        phi = self.am * (temp - self.m_f) + self.bm * sigma
        if phi <= 0.0:
            return 1.0, 0.0, 0.0
        if phi >= _PI:
            return max(mem.xi_a, mem.floor), 0.0, 0.0
        amp = 0.5 * (1.0 - mem.xi_a)
        value = amp * math.cos(phi) + 0.5 * (1.0 + mem.xi_a)
        if value <= mem.floor:
            return mem.floor, 0.0, 0.0
        s = amp * math.sin(phi)
        return value, -s * self.am, -s * self.bm

    def _xi2(self, sigma: float, temp: float,
             mem: PhaseMemory) -> tuple[float, float, float]:
        """Second partials (xi_TT, xi_Ts, xi_ss) on the active branch."""
        _, xi_t, xi_s = self.xi(sigma, temp, mem)
        if xi_t == 0.0 and xi_s == 0.0:     # flat: outside the band, capped or floored
            return 0.0, 0.0, 0.0
        if mem.heating:
            phi = self.aa * (temp - self.a_s) + self.ba * sigma
            a, b, amp = self.aa, self.ba, 0.5 * mem.xi_m
        else:
            phi = self.am * (temp - self.m_f) + self.bm * sigma
            a, b, amp = self.am, self.bm, 0.5 * (1.0 - mem.xi_a)
        if phi <= 0.0 or phi >= _PI:
            return 0.0, 0.0, 0.0
        c = -amp * math.cos(phi)
        return c * a * a, c * a * b, c * b * b

    def update_memory(self, mem: PhaseMemory, sigma: float, temp: float,
                      dsigma: float, dtemp: float) -> bool:
        """Switch branch if the effective temperature T - sigma/C reverses.

        xi stays continuous across the switch. If xi has not changed since the new
        branch was last left (a reversal without transformation in between), that
        branch's curve is kept and capped (heating) or floored (cooling) at xi: the
        minor loop retraces (return-point memory), so temperature dithers cannot
        ratchet xi. Otherwise the new curve passes through the current point.
        Returns True when the branch switched.
        """
        if mem.heating:
            if dtemp - dsigma / self.c_a >= 0.0:
                return False
            xi_now = self.xi(sigma, temp, mem)[0]
            mem.heating = False
            mem.left_heating = xi_now
            if not self.return_point or abs(xi_now - mem.left_cooling) > 1e-12:
                phi = self.am * (temp - self.m_f) + self.bm * sigma
                c = math.cos(min(max(phi, 0.0), _PI))
                xi_a = 0.0 if 1.0 - c < 1e-12 else (2.0 * xi_now - 1.0 - c) / (1.0 - c)
                mem.xi_a = min(max(xi_a, 0.0), 1.0)
            mem.floor = xi_now
            return True
        if dtemp - dsigma / self.c_m <= 0.0:
            return False
        xi_now = self.xi(sigma, temp, mem)[0]
        mem.heating = True
        mem.left_cooling = xi_now
        if not self.return_point or abs(xi_now - mem.left_heating) > 1e-12:
            phi = self.aa * (temp - self.a_s) + self.ba * sigma
            c = math.cos(min(max(phi, 0.0), _PI))
            mem.xi_m = 2.0 * xi_now / (1.0 + c) if 1.0 + c > 1e-9 else 1.0
        mem.cap = xi_now
        return True

    # ---------------------------------------------------------------- dynamics
    def derivatives(self, theta: float, omega: float, sigma: float, temp: float,
                    voltage: float, mem: PhaseMemory) -> tuple[float, float, float, float]:
        """Time derivatives (theta', omega', sigma', T') of the state.

        The stop at theta = 0 holds the arm while the wire cannot lift it; a slack
        wire (sigma <= 0) cannot be compressed.
        """
        xi, k_t, k_s = self.xi(sigma, temp, mem)
        return self._rates(theta, omega, sigma, temp, xi, k_t, k_s, voltage)[:4]

    # ------------------------------------------------- estimator form (xi a state)
    def derivatives_xi(self, theta: float, omega: float, sigma: float, temp: float,
                       xi: float, voltage: float,
                       mem: PhaseMemory) -> tuple[float, float, float, float, float]:
        """Rates of (theta, omega, sigma, T, xi) with xi a state of its own.

        The kinetics give xi' = k_T T' + k_s sigma' with the partials of the active
        branch's curve at (sigma, T); the moduli use the state xi. Where xi equals
        the curve, this is :meth:`derivatives` plus xi'. The EKF uses this form so that
        it can correct xi from the measured motion.
        """
        _, k_t, k_s = self.xi(sigma, temp, mem)
        return self._rates(theta, omega, sigma, temp, xi, k_t, k_s, voltage)

    def _rates(self, theta: float, omega: float, sigma: float, temp: float, xi: float,
               k_t: float, k_s: float,
               voltage: float) -> tuple[float, float, float, float, float]:
        """Eqs. 1-6 with xi (moduli) and the kinetics' partials k_t, k_s given."""
        torque = self.k_sigma * sigma - self.load_torque(theta) - self.damping * omega
        if theta <= 0.0 and omega <= 0.0 and torque <= 0.0:
            dtheta = domega = omega = 0.0
        else:
            dtheta = omega
            domega = torque / self.inertia
        h = self.h0 + self.h2 * temp * temp
        dtemp = (voltage * voltage / self.resistance
                 - h * self.lateral_area * (temp - self.t_amb)) / self.heat_capacity
        mod = self.d_a + xi * (self.d_m - self.d_a)
        big_omega = -self.eps_l * mod
        deps = -self.strain_per_rad * omega
        dsigma = ((mod * deps + (self.theta_coef + big_omega * k_t) * dtemp)
                  / (1.0 - big_omega * k_s))
        if sigma <= 0.0 and dsigma < 0.0:
            dsigma = 0.0
        return dtheta, domega, dsigma, dtemp, k_t * dtemp + k_s * dsigma

    def jacobian_xi(self, theta: float, omega: float, sigma: float, temp: float, xi: float,
                    voltage: float, mem: PhaseMemory) -> list[list[float]]:
        """Analytic 5x5 Jacobian of :meth:`derivatives_xi` w.r.t. (theta, omega, sigma, T, xi)."""
        jac = [[0.0] * 5 for _ in range(5)]
        torque = self.k_sigma * sigma - self.load_torque(theta) - self.damping * omega
        on_stop = theta <= 0.0 and omega <= 0.0 and torque <= 0.0
        if on_stop:
            omega = 0.0
        else:
            jac[0][1] = 1.0
            jac[1][0] = (self.g_torque * math.sin(theta) - self.k_spring) / self.inertia
            jac[1][1] = -self.damping / self.inertia
            jac[1][2] = self.k_sigma / self.inertia
        h = self.h0 + self.h2 * temp * temp
        dtemp = (voltage * voltage / self.resistance
                 - h * self.lateral_area * (temp - self.t_amb)) / self.heat_capacity
        dtemp_t = -(2.0 * self.h2 * temp * (temp - self.t_amb) + h) \
            * self.lateral_area / self.heat_capacity
        jac[3][3] = dtemp_t
        _, k_t, k_s = self.xi(sigma, temp, mem)
        k_tt, k_ts, k_ss = self._xi2(sigma, temp, mem)
        dmod = self.d_m - self.d_a
        mod = self.d_a + xi * dmod
        big = -self.eps_l * mod
        dbig = -self.eps_l * dmod
        deps = -self.strain_per_rad * omega
        num = mod * deps + (self.theta_coef + big * k_t) * dtemp
        den = 1.0 - big * k_s
        dsigma = num / den
        slack = sigma <= 0.0 and dsigma < 0.0
        if slack:
            dsigma = 0.0
        else:
            den2 = den * den
            if not on_stop:
                jac[2][1] = -mod * self.strain_per_rad / den
            jac[2][2] = (big * k_ts * dtemp * den + num * big * k_ss) / den2
            jac[2][3] = ((big * k_tt * dtemp + (self.theta_coef + big * k_t) * dtemp_t) * den
                         + num * big * k_ts) / den2
            jac[2][4] = ((dmod * deps + dbig * k_t * dtemp) * den + num * dbig * k_s) / den2
        # xi' = k_t T' + k_s sigma'
        jac[4][1] = k_s * jac[2][1]
        jac[4][2] = k_ts * dtemp + k_ss * dsigma + k_s * jac[2][2]
        jac[4][3] = k_tt * dtemp + k_t * dtemp_t + k_ts * dsigma + k_s * jac[2][3]
        jac[4][4] = k_s * jac[2][4]
        return jac

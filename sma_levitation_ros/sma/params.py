# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Parameter groups of the SMA-actuated arm (docs/sma_model.md).

Defaults are the shipped, calibrated set (config/sma_arm.yaml repeats them with the
reasons). Derived wire quantities (area, mass, resistance, lateral area) are computed
from diameter, length, density and resistance per metre, so they cannot disagree.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Any

from .excitation import DEFAULT_PROGRAMME, Excitation, parse_programme, Programme
from ..control.pid import PidParams
from ..control.setpoints import parse_reference, Reference, SpecError
from ..params import group, param, ParamError, Params

__all__ = [
    'ArmParams', 'TransmissionParams', 'WireParams', 'SmaModelParams', 'SensorParams',
    'EkfParams', 'HeatingGovernorParams', 'SlidingModeParams', 'StressPidParams',
    'PositionPidParams', 'SimNodeParams', 'LoopParams', 'StressLoopParams',
    'EstimatorLoopParams', 'SetpointLoopParams', 'SmaSimConfig', 'SmaEkfConfig',
    'SmaSlidingModeConfig', 'SmaSetpointConfig', 'SmaExcitationConfig',
    'max_clock_offset_param',
]


# ------------------------------------------------------------------ node timing
# Used by the ROS nodes only; the core engine runs sample by sample and ignores them.

@dataclass(frozen=True)
class SimNodeParams(Params):
    """How sma_arm_sim keeps time."""

    lockstep: bool = param(False, unit='', description=(
        'advance one sample only when the command for the last one has arrived, '
        'and publish /clock (all other nodes use_sim_time)'))
    lockstep_timeout: float = param(1.0, unit='s', lo=1e-3, hi=60.0, description=(
        'lockstep: wall time to wait for a command before counting a missed deadline '
        'and holding the last command'))
    lockstep_start_timeout: float = param(10.0, unit='s', lo=1e-3, hi=600.0, description=(
        'lockstep: wall time the first sample waits for its command before lockstep_timeout '
        'applies (the nodes may still be matching their endpoints; the sample reaches '
        'each reader when it matches)'))
    lockstep_resends: int = param(3, unit='', lo=0, hi=1000, description=(
        'lockstep: after a missed deadline, publish the same sample again this many times '
        '(a message lost while a node was still matching is recovered, and the run stays '
        'deterministic) before advancing with the last command'))
    autostart: bool = param(True, unit='', description=(
        'start at once; false: wait for a call of the ~/start service (std_srvs/Trigger)'))
    stop_time: float = param(0.0, unit='s', lo=0.0, hi=1e6, description=(
        'stop advancing at this simulated time (0: never)'))
    command_timeout: float = param(0.1, unit='s', lo=1e-3, hi=10.0, description=(
        "real time: a command older than this is replaced by the simulator's safe command "
        '(arm: 0 V; plate: its fallback)'))


def _lockstep() -> Any:
    return param(False, unit='', description=(
        'wait for inputs with equal stamps before computing (deterministic with a '
        'lockstep simulator)'))


def _expected_rate() -> Any:
    return param(1000.0, unit='Hz', lo=0.0, hi=100000.0, description=(
        "real time: the rate of the node's per-sample input (the simulator's sample_rate); "
        'below 90 % of it the diagnostics WARN; 0: not checked'))


def max_clock_offset_param() -> Any:
    """Return the field of ``loop.max_clock_offset``: the one check that compares clocks."""
    return param(5.0, unit='s', lo=0.01, hi=1e6, description=(
        "an input stamped more than this ahead of this node's clock is refused (ERROR "
        'diagnostic and log line naming the offset): the clocks disagree, or the node is '
        'on sim time without /clock; ages are judged on arrival and need no synchronised '
        'clocks'))


def _joint_name() -> Any:
    return param('arm', unit='', description='joint name of the arm in JointState')


@dataclass(frozen=True)
class LoopParams(Params):
    """How a controller node treats its inputs (sliding mode, position PID)."""

    lockstep: bool = _lockstep()
    input_timeout: float = param(0.05, unit='s', lo=1e-3, hi=10.0, description=(
        "real time: no fresh input for this long (by arrival, on this node's clock) is "
        'stale: safe output and an ERROR diagnostic; an input that took this much longer '
        "to come than its stream's fastest is late and not acted on"))
    expected_rate: float = _expected_rate()
    max_clock_offset: float = max_clock_offset_param()
    joint_name: str = _joint_name()


@dataclass(frozen=True)
class StressLoopParams(Params):
    """How the stress PID treats its inputs (no JointState: no joint name)."""

    lockstep: bool = _lockstep()
    input_timeout: float = param(0.05, unit='s', lo=1e-3, hi=10.0, description=(
        "real time: no fresh input for this long (by arrival, on this node's clock) is "
        'stale: 0 V and an ERROR diagnostic; an input that took this much longer to come '
        "than its stream's fastest is late and not acted on"))
    expected_rate: float = _expected_rate()
    max_clock_offset: float = max_clock_offset_param()


@dataclass(frozen=True)
class EstimatorLoopParams(Params):
    """How the EKF treats its inputs."""

    lockstep: bool = _lockstep()
    input_timeout: float = param(1.0, unit='s', lo=1e-3, hi=60.0, description=(
        'a measurement more than this after the previous one finds the estimate stale: '
        'the filter restarts instead of predicting through the gap (WARN diagnostic)'))
    expected_rate: float = _expected_rate()
    max_clock_offset: float = max_clock_offset_param()
    joint_name: str = _joint_name()


@dataclass(frozen=True)
class SetpointLoopParams(Params):
    """How the set-point source keeps time (it has no input to time out)."""

    lockstep: bool = param(False, unit='', description=(
        'publish one set-point per /clock tick, stamped with it (use_sim_time)'))
    joint_name: str = _joint_name()


@dataclass(frozen=True)
class ArmParams(Params):
    """Rigid arm on a pulley (eq. 1): inertia, damping, gravity and bias spring."""

    inertia: float = param(8.53e-4, unit='kg m^2', lo=1e-6, hi=1.0,
                           description='effective moment of inertia I_e')
    damping: float = param(0.01, unit='N m s/rad', lo=0.0, hi=10.0,
                           description='torsional damping c')
    gravity_torque: float = param(0.0549, unit='N m', lo=0.0, hi=10.0,
                                  description='M g L_c: gravity torque at theta = 0')
    spring_stiffness: float = param(0.025, unit='N m/rad', lo=0.0, hi=10.0,
                                    description='bias spring k_t')
    spring_preload: float = param(0.005, unit='N m', lo=-10.0, hi=10.0,
                                  description='bias spring torque at theta = 0, tau_s0')


@dataclass(frozen=True)
class TransmissionParams(Params):
    """Wire-to-arm transmission: tau_w = n r_p A sigma, eps' = -n r_p omega / l0."""

    pulley_radius: float = param(0.02, unit='m', lo=1e-3, hi=0.5,
                                 description='pulley radius r_p')
    wire_count: float = param(1.0, unit='', lo=0.5, hi=4.0,
                              description='transmission factor n (seed eq. 2)')
    wire_diameter: float = param(150e-6, unit='m', lo=10e-6, hi=2e-3,
                                 description='wire diameter d')

    @property
    def wire_area(self) -> float:
        """Wire cross-section A = pi d^2 / 4 (m^2)."""
        return math.pi * self.wire_diameter ** 2 / 4.0

    @property
    def torque_per_stress(self) -> float:
        """Return n r_p A (N m/Pa)."""
        return self.wire_count * self.pulley_radius * self.wire_area


@dataclass(frozen=True)
class WireParams(Params):
    """NiTi wire: constitutive law, phase kinetics and heat balance (eqs. 3-6)."""

    length: float = param(0.5, unit='m', lo=0.01, hi=10.0, description='wire length l0')
    density: float = param(6450.0, unit='kg/m^3', lo=1000.0, hi=20000.0,
                           description='wire density')
    resistance_per_length: float = param(50.8, unit='ohm/m', lo=0.1, hi=1e4,
                                         description='electrical resistance per metre')
    specific_heat: float = param(837.4, unit='J/(kg degC)', lo=1.0, hi=1e4,
                                 description='specific heat c_p')
    h0: float = param(120.0, unit='W/(m^2 degC)', lo=1.0, hi=1e4,
                      description='convection coefficient h(T) = h0 + h2 T^2, constant part')
    h2: float = param(1e-4, unit='W/(m^2 degC^3)', lo=0.0, hi=1.0,
                      description='convection coefficient, quadratic part')
    ambient_temperature: float = param(20.0, unit='degC', lo=-40.0, hi=60.0,
                                       description='ambient temperature T_inf')
    modulus_austenite: float = param(75e9, unit='Pa', lo=1e9, hi=500e9,
                                     description='Young modulus of austenite D_A')
    modulus_martensite: float = param(28e9, unit='Pa', lo=1e9, hi=500e9,
                                      description='Young modulus of martensite D_M')
    thermal_coefficient: float = param(0.55e6, unit='Pa/degC', lo=0.0, hi=1e8,
                                       description='thermoelastic tensor Theta')
    max_recoverable_strain: float = param(0.067, unit='', lo=0.001, hi=0.2,
                                          description='maximum recoverable strain eps_L')
    austenite_start: float = param(68.0, unit='degC', lo=-100.0, hi=300.0,
                                   description='A_s at zero stress')
    austenite_finish: float = param(78.0, unit='degC', lo=-100.0, hi=300.0,
                                    description='A_f at zero stress')
    martensite_start: float = param(52.0, unit='degC', lo=-100.0, hi=300.0,
                                    description='M_s at zero stress')
    martensite_finish: float = param(42.0, unit='degC', lo=-100.0, hi=300.0,
                                     description='M_f at zero stress')
    stress_influence_austenite: float = param(10.3e6, unit='Pa/degC', lo=1e5, hi=1e9,
                                              description='C_A: stress shift of A_s, A_f')
    stress_influence_martensite: float = param(10.3e6, unit='Pa/degC', lo=1e5, hi=1e9,
                                               description='C_M: stress shift of M_s, M_f')
    minor_loops: str = param('return_point', unit='', choices=('return_point', 'reset'),
                             description=(
        'reversal rule: return_point retraces a minor loop without transformation; '
        'reset restarts the cosine through the reversal point (may ratchet)'))

    def validate(self) -> None:
        """Check that the transformation temperatures are ordered M_f < M_s, A_s < A_f."""
        if not self.martensite_finish < self.martensite_start:
            raise ParamError('martensite_finish must be below martensite_start')
        if not self.austenite_start < self.austenite_finish:
            raise ParamError('austenite_start must be below austenite_finish')


@dataclass(frozen=True)
class SmaModelParams(Params):
    """Everything the arm model needs: the plant's truth or an estimator's model."""

    arm: ArmParams = group(ArmParams, 'rigid arm')
    transmission: TransmissionParams = group(TransmissionParams, 'wire to arm')
    wire: WireParams = group(WireParams, 'SMA wire')


@dataclass(frozen=True)
class SensorParams(Params):
    """Angle sensor and amplifier of the simulated arm."""

    angle_noise_std: float = param(1.745e-3, unit='rad', lo=0.0, hi=0.1,
                                   description='standard deviation of angle noise (0.1 deg)')
    seed: int = param(1, unit='', lo=0, hi=2**31 - 1, description='noise random seed')
    max_voltage: float = param(20.0, unit='V', lo=0.0, hi=100.0, read_only=True,
                               description='amplifier output limit')
    substeps: int = param(2, unit='', lo=1, hi=1000,
                          description='RK4 steps per sample period')
    max_temperature: float = param(
        110.0, unit='degC', lo=30.0, hi=300.0, read_only=True,
        description=('wire temperature cut-off: above it the amplifier gives 0 V until the wire '
                     'has cooled by cutoff_hysteresis'))
    cutoff_hysteresis: float = param(5.0, unit='degC', lo=0.0, hi=50.0, read_only=True,
                                     description='cooling needed to re-enable the amplifier')
    encoder_counts_per_turn: int = param(0, unit='', lo=0, hi=2**31 - 1, description=(
        'encoder resolution: the measured angle is rounded to a multiple of 2 pi / counts '
        '(after the noise); 0: no quantisation'))
    dac_resolution: float = param(0.0, unit='V', lo=0.0, hi=5.0, description=(
        'amplifier DAC step: the applied voltage is rounded to a multiple of it; 0: ideal'))
    transport_delay: int = param(0, unit='samples', lo=0, hi=100, description=(
        'the amplifier applies each command this many samples late; 0: at once'))


@dataclass(frozen=True)
class EkfParams(Params):
    """Extended Kalman filter on [theta, omega, sigma, T, xi] with measurement theta."""

    angle_noise_std: float = param(1.745e-3, unit='rad', lo=1e-6, hi=0.1,
                                   description='assumed angle measurement noise (R = std^2)')
    q_angle: float = param(1e-8, unit='rad^2/s', lo=0.0, hi=1.0,
                           description='process noise density on theta')
    q_velocity: float = param(1e-2, unit='rad^2/s^3', lo=0.0, hi=1e4,
                              description='process noise density on omega')
    q_stress: float = param(1e13, unit='Pa^2/s', lo=0.0, hi=1e18,
                            description='process noise density on sigma')
    q_temperature: float = param(1.0, unit='degC^2/s', lo=0.0, hi=1e4,
                                 description='process noise density on T')
    q_fraction: float = param(1e-5, unit='1/s', lo=0.0, hi=100.0,
                              description='process noise density on xi')
    initial_std_stress: float = param(5e6, unit='Pa', lo=0.0, hi=1e9,
                                      description='initial standard deviation of sigma')
    initial_std_temperature: float = param(2.0, unit='degC', lo=0.0, hi=100.0,
                                           description='initial standard deviation of T')
    initial_std_fraction: float = param(1e-3, unit='', lo=0.0, hi=1.0,
                                        description='initial standard deviation of xi')
    q_loss: float = param(1e-3, unit='1/s', lo=0.0, hi=10.0, description=(
        'process noise density on beta, the relative error of the convective loss'))
    q_ambient: float = param(1e-2, unit='degC^2/s', lo=0.0, hi=100.0, description=(
        'process noise density on delta, the offset of the ambient temperature'))
    initial_std_loss: float = param(0.15, unit='', lo=0.0, hi=2.0, description=(
        'initial standard deviation of beta (the convective loss is h (1 + beta))'))
    initial_std_ambient: float = param(0.0, unit='degC', lo=0.0, hi=30.0, description=(
        'initial standard deviation of delta (the ambient temperature is '
        'ambient_temperature + delta); the wire starts at it'))
    onset_std: float = param(1.0, unit='degC', lo=0.0, hi=50.0, description=(
        'the first transformation from fully martensitic measures T on the heating curve '
        'with this standard deviation (0: off)'))
    onset_q_fraction: float = param(1e-4, unit='1/s', lo=0.0, hi=100.0, description=(
        'process noise density on xi before the first transformation once T-hat is past '
        "the heating curve's start (the filter predicts no transformation until it sees one)"))
    onset_fraction: float = param(0.005, unit='', lo=1e-4, hi=0.5, description=(
        'how far xi must fall below 1, unexplained by the model, to count as that first '
        'transformation'))
    max_temperature_step: float = param(0.2, unit='degC', lo=0.0, hi=100.0, description=(
        'largest correction of T by one measurement (the whole correction is scaled down '
        'to it); 0: unbounded'))
    gate_sigma: float = param(6.0, unit='', lo=1.0, hi=1e3,
                              description='innovation gate in standard deviations')
    gate_max_consecutive: int = param(5, unit='', lo=0, hi=10000, description=(
        'after this many gated measurements in a row the filter re-acquires '
        '(covariance inflated by the innovation)'))


@dataclass(frozen=True)
class HeatingGovernorParams(Params):
    """Upper limit of the wire voltage from the estimate and its covariance."""

    rate: float = param(38.0, unit='degC/s', lo=1.0, hi=1e4, description=(
        "fastest heating, in the estimator's heat balance, once T may have reached the "
        'heating curve (its estimate plus margin_std combined standard deviations)'))
    kinetics_std: float = param(12.0, unit='degC', lo=0.0, hi=100.0, description=(
        'before the first transformation: uncertainty of where the heating curve lies, '
        "beyond the estimate's own (ambient, transformation temperatures, stress influence)"))
    calibrated_std: float = param(2.0, unit='degC', lo=0.0, hi=100.0, description=(
        'the same after the first transformation has located the curve'))
    margin_std: float = param(2.0, unit='', lo=0.0, hi=10.0, description=(
        'margin in combined standard deviations before the heating curve'))
    hold_margin: float = param(1.0, unit='degC', lo=0.0, hi=50.0, description=(
        'while the arm holds its set-point, T is kept this far below the heating curve (no '
        'further transformation); 0: off'))
    hold_time: float = param(0.05, unit='s', lo=1e-3, hi=10.0, description=(
        'time in which the hold limit brings T back to hold_margin below the curve'))


@dataclass(frozen=True)
class SlidingModeParams(Params):
    """Sliding-mode outer loop (eq. 14): angle set-point -> wire stress set-point."""

    surface_slope: float = param(4.0, unit='1/s', lo=0.01, hi=100.0,
                                 description='lambda in s = de/dt + lambda e')
    gain: float = param(0.01, unit='N m', lo=0.0, hi=1.0,
                        description='K: discontinuity gain on the desired torque')
    boundary_layer: float = param(0.3, unit='rad/s', lo=1e-4, hi=100.0,
                                  description='Phi: boundary-layer width of sat(s/Phi)')
    max_stress: float = param(400e6, unit='Pa', lo=1e6, hi=2e9,
                              description='upper clamp of the stress set-point')
    hold_error: float = param(0.0017, unit='rad', lo=0.0, hi=1.0, description=(
        "the arm holds (the heating governor's hold limit applies too) while its estimate "
        'is at most this far below the set-point'))
    over_travel: float = param(0.087, unit='rad', lo=0.0, hi=3.0, description=(
        'the arm this far above the set-point gets the zero stress set-point (no heating: '
        'the wire can only lift it further); 0: off'))


@dataclass(frozen=True)
class StressPidParams(Params):
    """Inner loop: stress error -> wire voltage."""

    pid: PidParams = group(PidParams, 'stress PID (error in Pa, output in V)',
                           kp=5e-7, ki=2e-5, kd=0.0, derivative_filter_tau=0.005,
                           antiwindup_gain=10.0, out_min=0.0, out_max=20.0)
    max_voltage: float = param(20.0, unit='V', lo=0.0, hi=100.0, read_only=True,
                               description='amplifier limit; the PID output must lie within')
    use_heating_limit: bool = param(True, unit='', read_only=True, description=(
        "join each stress set-point with sma_sliding_mode's voltage_limit and cap the "
        'output by it; false: the PID alone'))
    loop: StressLoopParams = group(StressLoopParams, 'inputs (ROS node)')

    def validate(self) -> None:
        """Check that the PID's output range lies within [0, max_voltage]."""
        _check_voltage_range(self.pid, self.max_voltage)


@dataclass(frozen=True)
class PositionPidParams(Params):
    """Baseline: angle error -> wire voltage."""

    pid: PidParams = group(PidParams, 'position PID (error in rad, output in V)',
                           kp=20.0, ki=10.0, kd=4.0, derivative_filter_tau=0.02,
                           antiwindup_gain=0.5, out_min=0.0, out_max=20.0)
    max_voltage: float = param(20.0, unit='V', lo=0.0, hi=100.0, read_only=True,
                               description='amplifier limit; the PID output must lie within')
    loop: LoopParams = group(LoopParams, 'inputs (ROS node)')

    def validate(self) -> None:
        """Check that the PID's output range lies within [0, max_voltage]."""
        _check_voltage_range(self.pid, self.max_voltage)


def _check_voltage_range(pid: PidParams, max_voltage: float) -> None:
    if pid.out_min < 0.0 or pid.out_max > max_voltage:
        raise ParamError(f'pid output range [{pid.out_min:g}, {pid.out_max:g}] V must lie '
                         f'within the amplifier range [0, {max_voltage:g}] V')


# ------------------------------------------------------------------ node configs
# One group per executable; the section of config/sma_arm.yaml with the same name
# holds exactly these keys. The estimator and the controller carry their own model.

@dataclass(frozen=True)
class SmaSimConfig(Params):
    """sma_arm_sim: the true plant, its sensor and amplifier."""

    arm: ArmParams = group(ArmParams, 'rigid arm')
    transmission: TransmissionParams = group(TransmissionParams, 'wire to arm')
    wire: WireParams = group(WireParams, 'SMA wire')
    sensor: SensorParams = group(SensorParams, 'angle sensor and amplifier')
    sample_rate: float = param(1000.0, unit='Hz', lo=10.0, hi=100000.0,
                               description='sample (and control) rate')
    # 20 ms: a controller stall at a high voltage heats the wire for no longer than this
    # (at 20 V about 7 degC; in the transformation band 0.3 degC moves the arm ~10 deg)
    node: SimNodeParams = group(SimNodeParams, 'time keeping (ROS node)',
                                command_timeout=0.02)
    joint_name: str = param('arm', unit='', description='joint name of the arm in JointState')

    @property
    def model(self) -> SmaModelParams:
        """Return the plant's model parameters."""
        return SmaModelParams(self.arm, self.transmission, self.wire)


@dataclass(frozen=True)
class SmaEkfConfig(Params):
    """sma_ekf: the estimator's model and noise settings."""

    arm: ArmParams = group(ArmParams, 'rigid arm (estimator model)')
    transmission: TransmissionParams = group(TransmissionParams, 'wire to arm')
    wire: WireParams = group(WireParams, 'SMA wire (estimator model)')
    ekf: EkfParams = group(EkfParams, 'filter tuning')
    governor: HeatingGovernorParams = group(HeatingGovernorParams, 'heating limit')
    max_voltage: float = param(20.0, unit='V', lo=0.0, hi=100.0, read_only=True, description=(
        'amplifier limit: a wire_voltage command is clamped to [0, max_voltage] before '
        'the prediction, as the amplifier clamps it'))
    command_timeout: float = param(0.02, unit='s', lo=1e-3, hi=10.0, description=(
        'real time, a measurement without effort: a command older than this is predicted '
        "as 0 V, as the amplifier (sma_arm_sim's node.command_timeout) applies it"))
    loop: EstimatorLoopParams = group(EstimatorLoopParams, 'inputs (ROS node)')

    @property
    def model(self) -> SmaModelParams:
        """Return the estimator's model parameters."""
        return SmaModelParams(self.arm, self.transmission, self.wire)


@dataclass(frozen=True)
class SmaSlidingModeConfig(Params):
    """sma_sliding_mode: the controller's model and the sliding-mode gains."""

    arm: ArmParams = group(ArmParams, 'rigid arm (controller model)')
    transmission: TransmissionParams = group(TransmissionParams, 'wire to arm')
    smc: SlidingModeParams = group(SlidingModeParams, 'sliding-mode gains')
    use_heating_limit: bool = param(True, unit='', read_only=True, description=(
        "join each state estimate with sma_ekf's heating_limit and publish voltage_limit "
        '(the approach limit, and the hold limit while holding); false: neither'))
    loop: LoopParams = group(LoopParams, 'inputs (ROS node)')


@dataclass(frozen=True)
class SmaSetpointConfig(Params):
    """sma_setpoint: the angle trajectory source."""

    reference: str = param('step:40', unit='', description=(
        'step:DEG | steps:DEG1,DEG2@PERIOD_S | ramp:DEG0,DEG1@SLOPE_DEG_PER_S | '
        'sine:MEAN_DEG,AMP_DEG,OMEGA_RAD_PER_S'))
    rate: float = param(100.0, unit='Hz', lo=1.0, hi=100000.0, description=(
        'publication rate in real time (lockstep: every /clock); the sliding mode uses '
        'the latest set-point'))
    max_angle: float = param(math.pi / 2, unit='rad', lo=0.1, hi=3.0,
                             description='largest angle the reference may reach')
    autostart: bool = param(True, unit='', description=(
        'start the trajectory (t = 0) at once; false: at a call of ~/start '
        '(std_srvs/Trigger), so a real-time run starts it with the simulator'))
    loop: SetpointLoopParams = group(SetpointLoopParams, 'time keeping (ROS node)')

    def reference_object(self) -> Reference:
        """Return the parsed reference (radians)."""
        return parse_reference(self.reference, min_deg=0.0,
                               max_deg=math.degrees(self.max_angle))

    def validate(self) -> None:
        """Check that the reference parses and stays within [0, max_angle]."""
        try:
            self.reference_object()
        except SpecError as exc:
            raise ParamError(str(exc)) from None


@dataclass(frozen=True)
class SmaExcitationConfig(Params):
    """sma_excitation: an open-loop voltage programme with safety stops (identification)."""

    programme: str = param(DEFAULT_PROGRAMME, unit='', description=(
        'steps:V1,V2,...@PERIOD_S | ramp:V0,V1,...@SLOPE_V_PER_S | '
        'pulses:V_FIRST,V_LAST,V_STEP@ON_S,OFF_S | prbs:MEAN_V,AMP_V@BIT_S,DURATION_S[,SEED]'
        ' | SPEC+SPEC; 0 V once it has ended'))
    max_voltage: float = param(20.0, unit='V', lo=0.0, hi=100.0, read_only=True,
                               description='amplifier limit; every programme level must lie '
                                           'within')
    min_angle: float = param(math.radians(-5.0), unit='rad', lo=-3.0, hi=3.0, description=(
        'safety stop (0 V) when the measured angle is below this'))
    max_angle: float = param(math.radians(60.0), unit='rad', lo=-3.0, hi=3.0, description=(
        'safety stop (0 V) when the measured angle is above this; the heat stored in the wire '
        'lifts the arm further, so leave a margin to the mechanical limit'))
    resume_angle: float = param(math.radians(5.0), unit='rad', lo=-3.0, hi=3.0, description=(
        'after a stop the programme resumes once the arm is back below this angle (and the '
        'temperature below max_temperature - temperature_hysteresis)'))
    max_temperature: float = param(105.0, unit='degC', lo=0.0, hi=300.0, description=(
        'safety stop (0 V) when temperature_estimate passes this (not checked without one)'))
    temperature_hysteresis: float = param(5.0, unit='degC', lo=0.0, hi=100.0, description=(
        'cooling below max_temperature needed before the programme resumes'))
    latch: bool = param(False, unit='', description=(
        'a stop holds 0 V for the rest of the programme instead of resuming'))
    loop: LoopParams = group(LoopParams, 'inputs (ROS node)')

    def programme_object(self) -> Programme:
        """Return the parsed programme."""
        return parse_programme(self.programme, max_voltage=self.max_voltage)

    def excitation(self) -> Excitation:
        """Return the programme guarded by these safety stops."""
        return Excitation(self.programme_object(), min_angle=self.min_angle,
                          max_angle=self.max_angle, resume_angle=self.resume_angle,
                          max_temperature=self.max_temperature,
                          temperature_hysteresis=self.temperature_hysteresis,
                          latch=self.latch, max_voltage=self.max_voltage)

    def validate(self) -> None:
        """Check the programme and that min_angle <= resume_angle <= max_angle."""
        try:
            self.programme_object()
        except SpecError as exc:
            raise ParamError(str(exc)) from None
        if not self.min_angle <= self.resume_angle <= self.max_angle:
            raise ParamError('angles must satisfy min_angle <= resume_angle <= max_angle')

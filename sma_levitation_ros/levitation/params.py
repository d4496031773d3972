# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Parameter groups of the levitated flexible plate (docs/plate_model.md).

Values marked *assumed* in a description were lost from the seed paper (listed in
docs/plate_model.md); config/plate.yaml repeats them with the reasons. Derived
quantities (flexural rigidity, magnet constant, static forces, inductances) are
computed by :mod:`.modal` and :mod:`.model`, never stored here.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
import math

from ..params import group, param, ParamError, Params
from ..sma.params import max_clock_offset_param, SimNodeParams

__all__ = [
    'PlateGeometryParams', 'PlateParams', 'PlantModelParams', 'UnitsParams', 'MagnetParams',
    'AmplifierParams', 'GapLimitsParams',
    'PlateSensorParams', 'DisturbanceParams', 'LqrWeights', 'ObserverParams',
    'PlateLoopParams', 'ScoreParams', 'PlateSimConfig', 'PlateModalLqrConfig',
    'PlateOneDofConfig', 'MAX_TILT',
]

#: largest magnet tilt the model accepts (10 deg, the seed's largest angle), rad
MAX_TILT = math.radians(10.0)


@dataclass(frozen=True)
class PlateGeometryParams(Params):
    """The steel plate: geometry, material, gravity (no dynamics)."""

    length_x: float = param(0.8, unit='m', lo=0.05, hi=10.0,
                            description='plate length a along x (seed: 800 mm)')
    length_y: float = param(0.6, unit='m', lo=0.05, hi=10.0,
                            description='plate width b along y (seed: 600 mm)')
    thickness: float = param(0.27e-3, unit='m', lo=1e-5, hi=0.01,
                             description='plate thickness h (seed: 0.27 mm)')
    youngs_modulus: float = param(206e9, unit='Pa', lo=1e9, hi=1e12,
                                  description='Young modulus E (seed Table 1)')
    poisson_ratio: float = param(0.3, unit='', lo=0.0, hi=0.5, hi_open=True,
                                 description='Poisson ratio nu (seed Table 1)')
    density: float = param(7850.0, unit='kg/m^3', lo=100.0, hi=30000.0,
                           description='density rho (seed Table 1)')
    gravity: float = param(9.81, unit='m/s^2', lo=9.7, hi=9.9,
                           description='gravitational acceleration g')


@dataclass(frozen=True)
class PlateParams(PlateGeometryParams):
    """The steel plate: geometry, material, gravity and internal damping."""

    modal_damping: float = param(0.005, unit='', lo=0.0, hi=1.0, description=(
        'internal damping as a ratio of the free elastic modes (assumed 0.5 %); '
        'rigid modes are undamped'))

    @classmethod
    def of(cls, geometry: PlateGeometryParams, modal_damping: float = 0.005
           ) -> 'PlateParams':
        """Return the plate ``geometry`` with a modal damping ratio."""
        return cls(**{f.name: getattr(geometry, f.name)
                      for f in dataclasses.fields(PlateGeometryParams)},
                   modal_damping=modal_damping)


@dataclass(frozen=True)
class PlantModelParams(Params):
    """Which plate model plate_sim simulates (the controllers keep the five-mode model)."""

    kind: str = param('shell', unit='', choices=('shell', 'kirchhoff', 'five-mode'),
                      description=(
                          "'shell': the bent plate as a von Karman plate (bending couples "
                          'to stretching, so a bend stiffens it) with modes_x x modes_y '
                          "beam functions; 'kirchhoff': the same basis as a linear plate "
                          "(no membrane field); 'five-mode': the seed's five modes (the "
                          "controllers' design model)"))
    modes_x: int = param(16, unit='', lo=2, hi=24, description=(
        'beam functions along x (1, 2 rigid, then free-free bending), shell and kirchhoff'))
    modes_y: int = param(16, unit='', lo=3, hi=24, description=(
        'beam functions along y (1, 2 rigid, then free-free bending), shell and kirchhoff'))
    max_frequency: float = param(30.0, unit='Hz', lo=1.0, hi=500.0, description=(
        'bent free-plate modes up to this frequency are simulated (shell and kirchhoff; '
        'with the shipped weights modes up to 40 Hz destabilise the 1-DOF loop, up to '
        '60 Hz the modal LQR)'))


@dataclass(frozen=True)
class UnitsParams(Params):
    """
    Positions of the five magnet units with their gap sensors (seed Table 1).

    Units 1-4 are the outer (corner) units, unit 5 the centre unit. Each unit acts at
    its sensor point (the two poles of a coupled magnet are lumped into one force).
    """

    x1: float = param(0.155, unit='m', lo=0.0, hi=10.0, description='unit 1 x (155 mm)')
    y1: float = param(0.085, unit='m', lo=0.0, hi=10.0, description='unit 1 y (85 mm)')
    x2: float = param(0.645, unit='m', lo=0.0, hi=10.0, description='unit 2 x (645 mm)')
    y2: float = param(0.085, unit='m', lo=0.0, hi=10.0, description='unit 2 y (85 mm)')
    x3: float = param(0.155, unit='m', lo=0.0, hi=10.0, description='unit 3 x (155 mm)')
    y3: float = param(0.515, unit='m', lo=0.0, hi=10.0, description='unit 3 y (515 mm)')
    x4: float = param(0.645, unit='m', lo=0.0, hi=10.0, description='unit 4 x (645 mm)')
    y4: float = param(0.515, unit='m', lo=0.0, hi=10.0, description='unit 4 y (515 mm)')
    x5: float = param(0.4, unit='m', lo=0.0, hi=10.0, description='unit 5 x (400 mm)')
    y5: float = param(0.3, unit='m', lo=0.0, hi=10.0, description='unit 5 y (300 mm)')

    @property
    def points(self) -> tuple[tuple[float, float], ...]:
        """(x, y) of units 1..5 (m)."""
        return ((self.x1, self.y1), (self.x2, self.y2), (self.x3, self.y3),
                (self.x4, self.y4), (self.x5, self.y5))


@dataclass(frozen=True)
class MagnetParams(Params):
    """Electromagnet units: operating point, coil circuit and tilt of the outer units."""

    nominal_gap: float = param(5e-3, unit='m', lo=1e-4, hi=0.05,
                               description='equilibrium gap Z0 of every unit (assumed)')
    corner_current: float = param(0.5, unit='A', lo=0.01, hi=20.0, description=(
        'equilibrium current I0 of the corner units on the flat plate (assumed); fixes '
        'the magnet constant k = F0 Z0^2 / I0^2 shared by all units'))
    resistance: float = param(10.0, unit='ohm', lo=0.1, hi=1000.0,
                              description='coil resistance R of one unit (assumed)')
    leakage_inductance: float = param(30e-3, unit='H', lo=0.0, hi=10.0,
                                      description='leakage inductance L_leak (assumed)')
    tilt: float = param(0.0, unit='rad', lo=0.0, hi=MAX_TILT, description=(
        'tilt theta of the outer units 1-4 towards the plate centre in the y-z plane '
        '(seed Fig. 4: 0, 5, 7, 10 deg); the plate is bent to match it'))


@dataclass(frozen=True)
class AmplifierParams(Params):
    """Coil amplifiers (one per unit)."""

    max_voltage: float = param(
        24.0, unit='V', lo=0.0, hi=200.0, read_only=True,
        description='bipolar limit of the total coil voltage R I0 + v (assumed)')


@dataclass(frozen=True)
class GapLimitsParams(Params):
    """Touchdown limits: reaching either ends the run (an event, never a NaN)."""

    min_gap: float = param(0.5e-3, unit='m', lo=0.0, lo_open=True, hi=0.05, description=(
        'gap at which the plate touches the magnet cover (assumed 0.5 mm); the force '
        'law is never evaluated below it'))
    max_gap: float = param(15e-3, unit='m', lo=1e-4, hi=0.5,
                           description='gap beyond which the plate has fallen off')


@dataclass(frozen=True)
class PlateSensorParams(Params):
    """Gap sensors and coil current sensors of the simulated rig."""

    gap_noise_std: float = param(1e-6, unit='m', lo=0.0, hi=1e-3,
                                 description='standard deviation of gap noise (assumed)')
    current_noise_std: float = param(1e-3, unit='A', lo=0.0, hi=1.0,
                                     description='standard deviation of current noise '
                                                 '(assumed)')
    seed: int = param(2, unit='', lo=0, hi=2**31 - 1, description='noise random seed')
    substeps: int = param(2, unit='', lo=1, hi=1000,
                          description='RK4 steps per sample period')


@dataclass(frozen=True)
class DisturbanceParams(Params):
    """Broadband force on the plate: a vertical point force, white, held per sample."""

    force_std: float = param(0.2, unit='N', lo=0.0, hi=10.0, description=(
        'standard deviation of the force, a new Gaussian value each sample (assumed)'))
    x: float = param(0.4, unit='m', lo=0.0, hi=10.0,
                     description='x of the point of application')
    y: float = param(0.3, unit='m', lo=0.0, hi=10.0,
                     description='y of the point of application')
    seed: int = param(3, unit='', lo=0, hi=2**31 - 1, description='disturbance random seed')


@dataclass(frozen=True)
class LqrWeights(Params):
    """
    Continuous LQR cost J = int x'Qx + v'Rv dt, discretised exactly (lqrd).

    Q = diag(q, q_s, q_i) per unit or mode; R = r per input. The same numbers serve
    the modal LQR (on W, dW, i) and the 1-DOF baseline (on each unit's z, dz, i).
    """

    q: float = param(5e6, unit='1/m^2', lo=0.0, hi=1e12, description=(
        'weight on displacements (assumed; the two controllers ship different weights, '
        'the header of config/plate.yaml says why)'))
    q_s: float = param(1e3, unit='s^2/m^2', lo=0.0, hi=1e9,
                       description='weight on velocities (assumed)')
    q_i: float = param(1.0, unit='1/A^2', lo=0.0, hi=1e9,
                       description='weight on dynamic coil currents (assumed)')
    r: float = param(1.0, unit='1/V^2', lo=0.0, lo_open=True, hi=1e9,
                     description='weight on dynamic coil voltages (assumed)')


@dataclass(frozen=True)
class ObserverParams(Params):
    """
    Steady-state Kalman observer of the unmeasured velocities (design noise levels).

    The controller measures gaps and dynamic coil currents; the process noise is a
    force held per sample at each unit and a voltage noise on each coil.
    """

    force_std: float = param(0.2, unit='N', lo=0.0, hi=100.0,
                             description='assumed force noise per unit and sample')
    voltage_std: float = param(0.01, unit='V', lo=0.0, hi=100.0,
                               description='assumed coil voltage noise per sample')
    gap_std: float = param(1e-6, unit='m', lo=1e-9, hi=1e-2,
                           description='assumed gap measurement noise')
    current_std: float = param(1e-3, unit='A', lo=1e-9, hi=10.0,
                               description='assumed current measurement noise')


@dataclass(frozen=True)
class PlateLoopParams(Params):
    """How a plate controller node treats its inputs (ROS node only)."""

    lockstep: bool = param(False, unit='', description=(
        'wait for the sample of every sensor before computing (deterministic with a '
        'lockstep simulator)'))
    input_timeout: float = param(0.01, unit='s', lo=1e-4, hi=10.0, description=(
        "real time: while no fresh gap input has arrived for this long (by this node's "
        "clock) the node stops commanding (the amplifiers' command timeout takes over, "
        'plate_sim: its fallback) and raises an ERROR diagnostic; a sample that took this '
        "much longer to come than its stream's fastest is late and not computed; "
        'lockstep: a jump of the sample stamps by more than this restarts the estimator'))
    max_clock_offset: float = max_clock_offset_param()


@dataclass(frozen=True)
class ScoreParams(Params):
    """How a plate run is scored (offline post-processing)."""

    settle_time: float = param(2.0, unit='s', lo=0.0, hi=1e4,
                               description='initial stretch left out of every score')
    segment: float = param(2.0, unit='s', lo=0.1, hi=1e4, description=(
        'Welch segment length of the amplitude spectrum (resolution 1/segment)'))
    band: float = param(0.3, unit='', lo=0.01, hi=0.9, description=(
        'half-width of the band around the first elastic mode searched for the '
        'spectrum peak, as a fraction of its free frequency'))


_SAMPLE_RATE_TEXT = ('sample (and control) rate: 1 kHz resolves the closed-loop modes '
                     '(< 75 Hz) with > 13 samples and the coil time constant with 9')


@dataclass(frozen=True)
class PlateSimConfig(Params):
    """plate_sim: the true plant, its sensors, amplifiers and disturbance."""

    plate: PlateParams = group(PlateParams, 'steel plate')
    model: PlantModelParams = group(PlantModelParams, 'plate model of the simulation')
    units: UnitsParams = group(UnitsParams, 'magnet and sensor positions')
    magnet: MagnetParams = group(MagnetParams, 'electromagnet units')
    amplifier: AmplifierParams = group(AmplifierParams, 'coil amplifiers')
    limits: GapLimitsParams = group(GapLimitsParams, 'touchdown limits')
    sensor: PlateSensorParams = group(PlateSensorParams, 'gap and current sensors')
    disturbance: DisturbanceParams = group(DisturbanceParams, 'force disturbance')
    sample_rate: float = param(1000.0, unit='Hz', lo=1000.0, hi=10000.0,
                               description=_SAMPLE_RATE_TEXT)
    fallback: str = param('one-dof', unit='', choices=('one-dof', 'bias'), description=(
        "real time: the amplifiers' behaviour while the command is stale: 'one-dof' "
        'holds the plate with a local 1-DOF loop per unit on its own gap and current '
        '(the baseline design, default weights) until commands return; '
        "'bias' applies the bias currents only (the plate is unstable and touches down "
        'within about 0.1 s)'))
    node: SimNodeParams = group(SimNodeParams, 'time keeping (ROS node)',
                                command_timeout=0.02)

    def validate(self) -> None:
        """Points on the plate; the gap limits bracket the nominal gap."""
        _check_points(self.plate, self.units)
        p = self.plate
        if not (0.0 <= self.disturbance.x <= p.length_x
                and 0.0 <= self.disturbance.y <= p.length_y):
            raise ParamError(f'disturbance point ({self.disturbance.x:g}, '
                             f'{self.disturbance.y:g}) m is not on the plate')
        z0 = self.magnet.nominal_gap
        if not self.limits.min_gap < z0 < self.limits.max_gap:
            raise ParamError(f'limits.min_gap={self.limits.min_gap:g} m < '
                             f'magnet.nominal_gap={z0:g} m < limits.max_gap='
                             f'{self.limits.max_gap:g} m does not hold')


@dataclass(frozen=True)
class PlateOneDofConfig(Params):
    """
    plate_one_dof: baseline, each unit on its own sensor with its lumped model.

    The plate, units and magnet groups only fix each unit's static share of the plate
    weight (its lumped mass) and operating point; the elasticity is ignored, so the
    plate group has no damping.
    """

    plate: PlateGeometryParams = group(PlateGeometryParams,
                                       'steel plate (static shares of the weight)')
    units: UnitsParams = group(UnitsParams, 'magnet and sensor positions (controller model)')
    magnet: MagnetParams = group(MagnetParams, 'electromagnet units (controller model)')
    lqr: LqrWeights = group(LqrWeights, 'LQR weights')
    observer: ObserverParams = group(ObserverParams, 'velocity observer')
    sample_rate: float = param(1000.0, unit='Hz', lo=1000.0, hi=10000.0,
                               description="design sample rate 1/Ts (equal to the plant's)")
    max_voltage: float = param(24.0, unit='V', lo=0.0, hi=200.0, read_only=True,
                               description='amplifier limit of the total coil voltage')
    loop: PlateLoopParams = group(PlateLoopParams, 'inputs (ROS node)')

    def validate(self) -> None:
        """Check that the unit points lie on the plate."""
        _check_points(self.plate, self.units)


@dataclass(frozen=True)
class PlateModalLqrConfig(PlateOneDofConfig):
    """
    plate_modal_lqr: 15-state modal discrete LQR with a Kalman observer.

    Its own defaults (README "Plate (measured)", ``modal_lqr_design`` in figures.json):
    heavier weights than the 1-DOF's (q 7e7, q_s 2e5); a design force noise of 5 N per
    unit, which stands for the forces of the plate modes the five-mode model leaves out,
    so that the observer trusts the gaps more than its model; and design gap and voltage
    noise (3 um, 1 V) above the sensors' and the amplifiers', which slow the observer and
    let it follow a late command that the amplifiers held (real time).
    """

    plate: PlateParams = group(PlateParams, 'steel plate (controller model)')
    lqr: LqrWeights = group(LqrWeights, 'LQR weights', q=7e7, q_s=2e5)
    observer: ObserverParams = group(ObserverParams, 'velocity observer',
                                     force_std=5.0, gap_std=3e-6, voltage_std=1.0)


def _check_points(plate: PlateGeometryParams, units: UnitsParams) -> None:
    for n, (x, y) in enumerate(units.points, start=1):
        if not (0.0 <= x <= plate.length_x and 0.0 <= y <= plate.length_y):
            raise ParamError(f'units.x{n}, units.y{n} = ({x:g}, {y:g}) m is not on the '
                             f'{plate.length_x:g} x {plate.length_y:g} m plate')

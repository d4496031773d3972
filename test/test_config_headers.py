# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The generated config headers compute their figures from the parameters: none is typed."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.optimize import brentq

from sma_levitation_ros.levitation.config import header as plate_header, PlateConfig
from sma_levitation_ros.params import replace_flat
from sma_levitation_ros.sma.config import header as sma_header, SmaConfig
from test_sma_model import load_torque, wire_constants


def flat_text(header: str) -> str:
    """Return the header's comment lines as one line of text."""
    return ' '.join(line.lstrip('# ') for line in header.splitlines())


@pytest.mark.parametrize('length', [0.5, 1.0])
def test_sma_header_figures_follow_the_parameters(length):
    """The generated config/sma_arm.yaml header computes its figures, none is typed."""
    cfg = SmaConfig()
    cfg = dataclasses.replace(cfg, sim=replace_flat(cfg.sim, {'wire.length': length}))
    params = cfg.sim.model
    w, k = params.wire, wire_constants(params)
    text = flat_text(sma_header(cfg))

    def steady(volts):
        return brentq(lambda t: volts ** 2 / k['R'] - (w.h0 + w.h2 * t * t) * k['Ac']
                      * (t - w.ambient_temperature), w.ambient_temperature, 1000.0)
    sigma0 = load_torque(0.0, params) / k['k_sigma']
    theta = np.linspace(0.0, 1.0, 100001)
    stress = np.array([load_torque(x, params) for x in theta]) / k['k_sigma']
    for figure in (f'R = {k["R"]:.1f} ohm',
                   f'= {k["mcp"] / (w.h0 + w.h2 * w.ambient_temperature ** 2) / k["Ac"]:.2f} s',
                   f'{steady(7.0):.1f} degC at 7.0 V', f'{steady(7.2):.1f} degC at 7.2 V',
                   f'({sigma0 * 1e-6:.1f} MPa) is '
                   f'{w.austenite_start + sigma0 / w.stress_influence_austenite:.1f}..'
                   f'{w.austenite_finish + sigma0 / w.stress_influence_austenite:.1f} degC',
                   f'needs {k["strain_per_rad"] * math.pi / 3.0 * 100:.1f} % strain',
                   f'maximum {stress.max() * 1e-6:.1f} MPa at '
                   f'{math.degrees(theta[stress.argmax()]):.1f} deg'):
        assert figure in text, figure


def test_plate_header_figures_scale_with_the_thickness():
    """
    A thinner plate: mass and static forces shrink as h, and so do the free frequencies.

    Bending and twist frequencies go as sqrt(D / (rho h)) with D ~ h^3, i.e. as h; the
    flat plate's static forces share its weight, ~ h.
    """
    base = PlateConfig()
    # thinner, not thicker: a stiffer plate has no equilibrium at the header's 7 deg
    thick = dataclasses.replace(base, sim=replace_flat(base.sim, {'plate.thickness': 0.25e-3}))
    ratio = 0.25 / 0.27
    texts = [flat_text(plate_header(cfg)) for cfg in (base, thick)]
    plate = base.sim.plate
    mass = plate.density * plate.length_x * plate.length_y * plate.thickness
    rigidity = (plate.youngs_modulus * plate.thickness ** 3
                / (12.0 * (1.0 - plate.poisson_ratio ** 2)))
    assert f'plate mass {mass:.3f} kg' in texts[0]
    assert f'= {rigidity:.3f} N m' in texts[0]
    assert f'plate mass {mass * ratio:.3f} kg' in texts[1]
    assert f'= {rigidity * ratio ** 3:.3f} N m' in texts[1]

    def figures(text: str, before: str, count: int) -> list[float]:
        tail = text.split(before, 1)[1].replace(',', ' ').split()
        return [float(v) for v in tail if v.replace('.', '', 1).isdigit()][:count]
    # printed to 2 and 3 decimals: each side rounds by half a unit
    for before, count, tol in (('free modes', 5, 0.011), ('corner F0 =', 2, 0.0011)):
        flat_plate, thicker = (np.array(figures(t, before, count)) for t in texts)
        assert thicker == pytest.approx(flat_plate * ratio, abs=tol), before
    assert figures(texts[0], 'free modes', 5)[3:] == pytest.approx([1.97, 4.14], abs=0.005)

# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Outputs of a plate run: timeseries.csv, report.json and a figure of sensor 1."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from .closed_loop import amplitude_spectrum, COLUMNS
from .params import ScoreParams
from ..control.metrics import json_safe
from ..tables import write_table

__all__ = ['write_run', 'plot_run']


def write_run(out: Path, result: dict[str, Any], scores: dict[str, Any],
              meta: dict[str, Any]) -> dict[str, Any]:
    """Write ``out/timeseries.csv``, ``out/report.json`` and ``out/run.png``; the report."""
    out.mkdir(parents=True, exist_ok=True)
    write_table(out / 'timeseries.csv', result, COLUMNS)
    report = dict(meta)
    report.update({
        'std_m': list(np.asarray(scores['std'], dtype=float)),
        'band_max_m': scores['peak'],
        'band_max_frequency_Hz': scores['peak_frequency'],
        'spectrum_band_Hz': list(scores['band']),
        'resonance_peak_m': scores['resonance'],
        'resonance_peak_frequency_Hz': scores['resonance_frequency'],
        'resonance_peak_kind': scores['resonance_kind'],
        'elastic_mode_amplitude_m': scores['elastic_amplitude'],
        'linear_model_elastic_frequency_Hz': scores['elastic_frequency'],
        'linear_model_elastic_damping': scores['elastic_damping'],
        'linear_model_note': ('elastic frequency and damping of the linearised closed loop '
                              '(plant model and controller), computed, not measured in '
                              'this run'),
        'min_gap_m': scores['min_gap'],
        'min_clearance_m': scores['min_clearance'],
        'touchdowns': scores['touchdowns'],
        'touchdown': result['touchdown'],
        'saturated_samples': result['saturated_samples'],
        'duration_s': scores['duration'],
        'tilt_deg': math.degrees(result['tilt']),
    })
    (out / 'report.json').write_text(json.dumps(json_safe(report), indent=2) + '\n')
    plot_run(result, scores, out / 'run.png', title=f'{result["controller"]}  '
             f'tilt {math.degrees(result["tilt"]):g} deg')
    return report


def plot_run(result: dict[str, Any], scores: dict[str, Any], path: Path,
             title: str = '') -> None:
    """Gap displacement at sensor 1 over time and its amplitude spectrum (seed Figs. 5-8)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(9, 6), layout='constrained')
    FigureCanvasAgg(fig)
    ax_t, ax_f = fig.subplots(2, 1)
    t = result['t']
    ax_t.plot(t, result['z1'] * 1e6, lw=0.8)
    ax_t.set_xlabel('time t (s)')
    ax_t.set_ylabel('gap displacement z1 (µm)')
    ax_t.grid(alpha=0.3)
    settle = ScoreParams().settle_time
    mask = t >= settle
    if np.count_nonzero(mask) > 16:
        f, amp = amplitude_spectrum(result['z1'][mask], result['sample_period'],
                                    ScoreParams().segment)
        ax_f.plot(f, amp * 1e6, lw=0.9)
        lo, hi = scores['band']
        ax_f.axvspan(lo, hi, alpha=0.15, label='first elastic mode band')
        ax_f.set_xlim(0.0, 20.0)
        ax_f.legend()
    ax_f.set_xlabel('frequency (Hz)')
    ax_f.set_ylabel('amplitude at sensor 1 (µm)')
    ax_f.grid(alpha=0.3)
    if title:
        fig.suptitle(title)
    fig.savefig(path, dpi=110)

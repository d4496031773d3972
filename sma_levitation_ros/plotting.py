# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Matplotlib basics shared by the figure modules: Agg figures, no pyplot state."""

from __future__ import annotations

import os
from pathlib import Path
import threading
from typing import Any, Literal

import numpy as np

__all__ = ['DPI', 'figure', 'preload', 'save']

DPI = 110


def preload() -> None:
    """
    Import matplotlib's Agg backend in a background thread (about 0.4 s).

    A ros-engine run calls it as it starts its nodes: the import runs while the runner
    waits for them, and the time from the last sample to the exit does not include it.
    A figure made before it is done waits for it (Python's import lock).
    """
    def load() -> None:
        from matplotlib.backends import backend_agg  # noqa: F401
        from matplotlib import figure as _figure  # noqa: F401
    threading.Thread(target=load, name='matplotlib-preload', daemon=True).start()


def figure(nrows: int, ncols: int = 1, *, width: float = 8.0, height: float = 2.4,
           sharex: bool | Literal['none', 'all', 'row', 'col'] = True
           ) -> tuple[Any, np.ndarray]:
    """Make an Agg figure with an ``(nrows, ncols)`` array of gridded axes."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    fig = Figure(figsize=(width, height * nrows + 0.6), dpi=DPI, layout='constrained')
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrows, ncols, sharex=sharex, squeeze=False)
    for ax in axes.flat:
        ax.grid(True, alpha=0.3)
    return fig, axes


def save(fig: Any, path: str | os.PathLike[str], title: str) -> None:
    """Title (if any), then write the figure as PNG, creating the folder."""
    if title:
        fig.suptitle(title)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, format='png')

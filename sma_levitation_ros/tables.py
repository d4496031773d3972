# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Time series as CSV with a header row: the runners' timeseries.csv."""

from __future__ import annotations

from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

__all__ = ['write_table', 'read_table']


def write_table(path: Path, data: Mapping[str, np.ndarray], columns: Sequence[str]) -> None:
    """Write ``columns`` of ``data`` (equal-length arrays) as CSV; undefined is ``nan``."""
    table = np.column_stack([np.asarray(data[c], dtype=float) for c in columns])
    np.savetxt(path, table, delimiter=',', header=','.join(columns), comments='', fmt='%.9g')


def read_table(path: Path) -> dict[str, np.ndarray]:
    """Read a CSV written by :func:`write_table` into ``{column: array}``."""
    table = np.genfromtxt(path, delimiter=',', names=True)
    if table.dtype.names is None:
        raise ValueError(f'{path}: no header row of column names')
    return {name: np.asarray(table[name]) for name in table.dtype.names}

# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Where the shipped parameter files are: source tree, pip prefix or colcon install."""

from __future__ import annotations

from pathlib import Path
import sys

__all__ = ['PACKAGE', 'config_file']

PACKAGE = 'sma_levitation_ros'


def config_file(name: str) -> Path:
    """
    Path of ``config/<name>`` shipped with the package.

    :raises FileNotFoundError: the file is in none of the known places (named).
    """
    here = Path(__file__).resolve().parent
    candidates = [here.parent / 'config' / name,
                  Path(sys.prefix) / 'share' / PACKAGE / 'config' / name]
    try:
        from ament_index_python.packages import get_package_share_directory
        candidates.append(Path(get_package_share_directory(PACKAGE)) / 'config' / name)
    except Exception:  # noqa: BLE001 - no ament index: not a colcon install
        pass
    for path in candidates:
        if path.is_file():
            return path
    raise FileNotFoundError(f'config/{name} not found in ' + ', '.join(map(str, candidates)))

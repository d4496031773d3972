# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Where the shipped parameter files are: source tree, pip prefix or colcon install."""

from __future__ import annotations

from pathlib import Path
import sys
from typing import Mapping

__all__ = ['PACKAGE', 'config_file', 'DDS_PROFILE_VARIABLES', 'dds_profile_env']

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


#: the variables Fast DDS reads its XML profiles file from (2.x, 3.x)
DDS_PROFILE_VARIABLES = ('FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE')


def dds_profile_env(environ: Mapping[str, str]) -> dict[str, str]:
    """
    Environment additions giving node processes the package's Fast DDS profile.

    ``config/fastdds.xml`` (a 50 ms heartbeat: a node's last messages are acknowledged
    before it exits), unless ``environ`` names a profiles file already: then nothing.

    :raises FileNotFoundError: the profile is not installed.
    """
    if any(environ.get(v) for v in DDS_PROFILE_VARIABLES):
        return {}
    return {DDS_PROFILE_VARIABLES[0]: str(config_file('fastdds.xml'))}

# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
plate_one_dof: the 1-DOF baseline (each unit on its own lumped model), as a node.

gap_sensors -> coil_voltage; clamp, input checks, stale-input watchdog and lifecycle
(``autostart``, safe deactivation) are those of
:class:`.plate_controller.PlateControllerNode`.
"""

from __future__ import annotations

from typing import Any

from .plate_controller import controller_main, PlateControllerNode
from ..levitation.controllers import one_dof
from ..levitation.params import PlateOneDofConfig

__all__ = ['PlateOneDofNode', 'main']


class PlateOneDofNode(PlateControllerNode[PlateOneDofConfig]):
    """1-DOF baseline controller node."""

    def __init__(self, **node_kwargs: Any) -> None:
        """Create the lifecycle node, unconfigured."""
        super().__init__('plate_one_dof', one_dof, '1-DOF', **node_kwargs)


def main(args: list[str] | None = None) -> int:
    """Console entry point."""
    return controller_main(PlateOneDofNode, args)


if __name__ == '__main__':
    raise SystemExit(main())

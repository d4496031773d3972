# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
plate_modal_lqr: the 15-state modal discrete LQR with its Kalman observer, as a node.

gap_sensors -> coil_voltage; clamp, input checks, stale-input watchdog and lifecycle
(``autostart``, safe deactivation) are those of
:class:`.plate_controller.PlateControllerNode`.
"""

from __future__ import annotations

from typing import Any

from .plate_controller import controller_main, PlateControllerNode
from ..levitation.controllers import modal_lqr
from ..levitation.params import PlateModalLqrConfig

__all__ = ['PlateModalLqrNode', 'main']


class PlateModalLqrNode(PlateControllerNode[PlateModalLqrConfig]):
    """Modal LQR controller node."""

    def __init__(self, **node_kwargs: Any) -> None:
        """Create the lifecycle node, unconfigured."""
        super().__init__('plate_modal_lqr', modal_lqr, 'modal LQR', **node_kwargs)


def main(args: list[str] | None = None) -> int:
    """Console entry point."""
    return controller_main(PlateModalLqrNode, args)


if __name__ == '__main__':
    raise SystemExit(main())

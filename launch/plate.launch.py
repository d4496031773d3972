# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
The levitated plate loop: plate_sim and a controller, one process each.

``ros2 launch sma_levitation_ros plate.launch.py --show-args`` lists the arguments:
``namespace`` (plate), ``params_file`` (the shipped config/plate.yaml), ``controller``
(modal-lqr | one-dof), ``lockstep`` (false: real time), ``record`` (false),
``compose`` (false only: the plate has no composed mode), ``timeout`` (60 s for the nodes
to come up), ``bag``.
"""

from sma_levitation_ros.launching import loop_launch_description


def generate_launch_description():
    """Return the levitated plate loop."""
    return loop_launch_description('plate')

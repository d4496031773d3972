# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
The SMA arm loop: sma_arm_sim, sma_setpoint, sma_ekf and a controller, one process each.

``ros2 launch sma_levitation_ros sma_arm.launch.py --show-args`` lists the arguments:
``namespace`` (sma_arm), ``params_file`` (the shipped config/sma_arm.yaml), ``controller``
(smc | pid | open-loop), ``lockstep`` (false: real time), ``record`` (false),
``compose`` (false; true: the EKF and the controllers in one process), ``timeout`` (60 s
for the nodes to come up), ``bag``.
"""

from sma_levitation_ros.launching import loop_launch_description


def generate_launch_description():
    """Return the SMA arm loop."""
    return loop_launch_description('sma')

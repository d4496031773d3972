# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""ROS 2 nodes: one module per executable, and the plumbing they share."""

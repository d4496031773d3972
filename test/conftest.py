# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Test isolation: every run of the suite talks DDS on its own domain, on this host only."""

from __future__ import annotations

import os
import random

# Before rclpy is imported anywhere: a domain of our own (runs of the suite side by side
# and the ros engine's per-run domains 1..101 never meet), discovery on localhost.
os.environ['ROS_DOMAIN_ID'] = str(random.SystemRandom().randint(120, 230))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')
os.environ.setdefault('MPLBACKEND', 'Agg')

# Compile (or load) the core's kernels once, before any test starts node processes:
# a first compilation takes about 20 s, and node processes then load the cache.
from sma_levitation_ros.levitation import kernels as plate_kernels  # noqa: E402
from sma_levitation_ros.sma import kernels  # noqa: E402

kernels.warm_up()
plate_kernels.warm_up()

# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Simulators, estimators, controllers and ROS 2 nodes of an SMA arm and a levitated plate.

The loops multiply matrices of at most 15 x 15 once per sample; a multi-threaded BLAS
only adds wake-up latency there (measured: 345 -> 179 us per plate sample at 1 kHz
with one thread). Unless the environment says otherwise, OpenBLAS gets one thread,
which takes effect when this package is imported before numpy.
"""

import os

os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')

# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""``python -m sma_levitation_ros.interfaces``: print, write or check the interface docs."""

from .docs import main

raise SystemExit(main())

# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0

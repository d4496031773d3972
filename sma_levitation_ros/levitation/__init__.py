# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Levitated flexible plate core (no rclpy): modal model, magnets, lqrd, controllers.

Modules: :mod:`.params` (parameter groups), :mod:`.config` (config/plate.yaml),
:mod:`.modal` (beam-function basis), :mod:`.model` (linear model and nonlinear plant),
:mod:`.lqrd` (discrete LQR of a continuous cost), :mod:`.controllers` (modal LQR and
1-DOF baseline), :mod:`.closed_loop` (core-engine loop and scores). Import them directly.
"""

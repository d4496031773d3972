# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Heavy closed-loop runs of the suite, outside the coverage tracer."""

from __future__ import annotations

from contextlib import contextmanager
from typing import Iterator


@contextmanager
def untraced() -> Iterator[None]:
    """
    Pause coverage's line tracer, if one runs, for the block.

    The suite's coverage counts the lines its faster tests run; the heavy runs (every
    figure at full length, Monte Carlo draws) run those lines again hundreds of thousands
    of times and take two to four times as long under the tracer. Worker processes forked
    inside the block start untraced too.
    """
    try:
        import coverage
    except ImportError:           # the suite without coverage (./dev test FILES)
        yield
        return
    cov = coverage.Coverage.current()
    if cov is None:
        yield
        return
    cov.stop()
    try:
        yield
    finally:
        cov.start()

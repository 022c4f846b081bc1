"""The OpenMP spin bound shared by the CLI, the benchmarks and the tests (set before torch loads).

torch's idle OpenMP threads busy-wait before they sleep (libgomp: 300,000 spins). Beside render worker processes
a long spin takes the cores the workers draw on, and no spin (``OMP_WAIT_POLICY=PASSIVE``) makes every small
kernel wait for a wake-up; a short spin is fastest for both the pixel and the state-only loop
(docs/benchmarks.md). libgomp reads it once, when torch loads. This module imports nothing heavy, so it can run first.
"""

from __future__ import annotations

import os

SPIN_COUNT = "30000"


def bound_openmp_spin() -> None:
    """Set ``GOMP_SPINCOUNT`` to :data:`SPIN_COUNT` unless the environment already chose a value."""
    os.environ.setdefault("GOMP_SPINCOUNT", SPIN_COUNT)

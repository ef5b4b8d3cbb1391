"""Pacing the steps to the wall clock, the way a real-time target runs, and counting overruns."""

from __future__ import annotations

import time


class RealTimeTimer:
    """Waits until simulated time ``t`` has passed on the wall clock; records steps that finished late.

    An overrun is a step whose results were ready only after its deadline (the wall time at which the
    simulated time of its end passed). A real-time target would have missed that deadline.
    """

    def __init__(self, start_time: float, wall_start: float | None = None) -> None:
        self.start_time = start_time
        self.wall_start = time.perf_counter() if wall_start is None else wall_start
        self.overruns = 0
        self.max_lateness = 0.0

    def wait_until(self, simulated_time: float) -> None:
        deadline = self.wall_start + (simulated_time - self.start_time)
        now = time.perf_counter()
        if now < deadline:
            time.sleep(deadline - now)
        else:
            lateness = now - deadline
            self.overruns += 1
            self.max_lateness = max(self.max_lateness, lateness)

"""Pacing the steps to the wall clock, the way a real-time target runs, and measuring how well it went.

Step ``k`` has its deadline when the simulated time of its end, ``t_(k+1) - t_0``, has passed on the wall
clock since the loop began. After each step :meth:`RealTimeTimer.wait_until` waits for that deadline: it
sleeps until :data:`SPIN_S` before it (an operating system sleep ends up to some tens of microseconds
late), then reads the clock in a loop until the deadline has passed. A step whose results were ready only
after its deadline is an *overrun*; a real-time target would have missed that deadline.

Lateness of a step: how long after its deadline the master was ready to begin the next step (its results
ready, or the wait ended); an overrun's lateness is how late its results were. The lateness of every step
goes into a histogram of 1 us bins (flat memory whatever the run's length), from which
:meth:`RealTimeTimer.report` gives p50, p99, p99.9 and the maximum.

After an overrun the master does not run steps back to back to catch up: the schedule moves by the
overrun's lateness (the next step's deadline is one step after the moment the late step was ready), and
``shift_s`` adds up how far the run fell behind the wall clock. With ``catch_up=True`` the schedule stays
and the steps after an overrun run without waiting until they are on time again.

:class:`ProcessorClaim` takes the standard measures of a real-time process where the user is allowed:
the process on one processor of its own (the other processes it names, the results writer, on the
others), SCHED_FIFO scheduling, and no garbage collection pauses (the objects that exist are frozen out of
the collector's way, automatic collection is off, and :class:`SlackCollection` collects what the loop made
in the slack of a step, once a second). It says what was granted and gives back what it changed. The
master's loop (:func:`claim_the_processor`) takes the highest-numbered processor, a served DCP slave's
real-time run (:mod:`master.dcp.srt_clock`) the lowest-numbered other one (:func:`loop_processor`,
:func:`served_slave_processor`): two SCHED_FIFO processes of equal priority on one processor would take
turns only when one sleeps, and the master reads the clock without sleeping for the last
:data:`SPIN_S` before each deadline.

The claim is taken for every thread of the interpreter (:func:`threads_of_the_interpreter`), not only
the calling one: Linux schedules threads, and ``sched_setscheduler(0)`` and ``sched_setaffinity(0)``
change the caller alone. A thread left at the normal priority on any processor (the master's heartbeats to
a DCP slave, :mod:`master.dcp.heartbeat`, started before the run) that holds the interpreter lock when a
busy process preempts it keeps the SCHED_FIFO loop waiting for the lock for the normal scheduler's slice,
several milliseconds: a priority inversion. Claimed, such a thread runs on the loop's processor at the
loop's priority, between the loop's steps, and lets go of the lock before the loop needs it again;
threads started after the claim inherit it from the thread that starts them. The loop's waits are sleeps
but for the last :data:`SPIN_S` of each step, so the kernel's real-time throttling
(``/proc/sys/kernel/sched_rt_runtime_us``: SCHED_FIFO gets 950 ms of each second) never comes near it,
and a SCHED_FIFO thread's sleeps have no timer slack (the kernel ignores it for real-time threads).
"""

from __future__ import annotations

import gc
import math
import os
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

import numpy as np

SPIN_S = 2e-4  # [s] the wait's last part, spent reading the clock rather than asleep
BINS_PER_SECOND = 1_000_000  # the lateness histogram's resolution: 1 us
HISTOGRAM_BIN_S = 1.0 / BINS_PER_SECOND
HISTOGRAM_BINS = 100_000  # up to 100 ms; later steps count in the last bin (the maximum is exact)
COLLECTION_INTERVAL_S = 1.0  # [s] of wall time between garbage collections in the slack
COLLECTION_SLACK_S = 5e-4  # [s] a collection runs only with at least this much time before the deadline
FIFO_PRIORITY = 10  # SCHED_FIFO priority asked for (1 to 99; low, so kernel threads still come first)


class RealTimeTimer:
    """Waits until simulated time ``t`` has passed on the wall clock; measures each step's lateness."""

    def __init__(
        self,
        start_time: float,
        wall_start: float | None = None,
        catch_up: bool = False,
        collect_garbage: bool = False,
    ) -> None:
        self.start_time = start_time
        self.wall_start = time.perf_counter() if wall_start is None else wall_start
        self.catch_up = catch_up
        self.collect_garbage = collect_garbage
        self.overruns = 0
        self.steps = 0
        self.max_lateness = 0.0
        self.shift = 0.0  # [s] how far the schedule moved after overruns
        self.histogram = np.zeros(HISTOGRAM_BINS, dtype=np.int64)
        self._collection = SlackCollection(self.wall_start)

    def wait_until(self, simulated_time: float) -> None:
        deadline = self.wall_start + self.shift + (simulated_time - self.start_time)
        now = time.perf_counter()
        if now >= deadline:
            self.overruns += 1
            if not self.catch_up:
                self.shift += now - deadline
        else:
            if self.collect_garbage and self._collection.collect_if_due(now, deadline - now):
                now = time.perf_counter()
            if deadline - now > SPIN_S:
                time.sleep(deadline - now - SPIN_S)
            while now < deadline:
                now = time.perf_counter()
        lateness = now - deadline
        self.steps += 1
        self.max_lateness = max(self.max_lateness, lateness)
        self.histogram[min(int(lateness * BINS_PER_SECOND), HISTOGRAM_BINS - 1)] += 1

    def percentiles(self, fractions: list[float]) -> list[float | None]:
        """The lateness [s] that each fraction of the steps did not exceed (to its bin's upper edge)."""
        if self.steps == 0:
            return [None for _ in fractions]
        counts = np.cumsum(self.histogram)
        bins = [int(np.searchsorted(counts, math.ceil(f * self.steps))) for f in fractions]
        return [min((index + 1) / BINS_PER_SECOND, self.max_lateness) for index in bins]

    def report(self) -> dict[str, Any]:
        """The figures summary.json holds for a paced run."""
        p50, p99, p999 = self.percentiles([0.5, 0.99, 0.999])
        return {
            "realtime_steps": self.steps,
            "realtime_overruns": self.overruns,
            "realtime_lateness_p50_s": p50,
            "realtime_lateness_p99_s": p99,
            "realtime_lateness_p999_s": p999,
            "realtime_max_lateness_s": self.max_lateness,
            "realtime_shift_s": self.shift,
            "realtime_catch_up": self.catch_up,
        }


FLOOR_PERIOD_S = 1e-3  # [s] a floor's wake-ups: the period of the master's steps and the slave's ticks
# [s] a wake-up later than each is counted; 10 ms: a stall that ends an SRT run over DCP at a 1 ms step
# (master.dcp.remote's MAX_LATE_STEPS)
FLOOR_THRESHOLDS_S = (1e-4, 5e-4, 1e-3, 5e-3, 1e-2)


class WakeupTally:
    """The lateness of a periodic task's wake-ups (the machine's own floor, ``benchmarks.durable_runs
    floor``): how many were later than each of ``thresholds_s``, the latest, and how many periods passed
    without a wake-up at all (inside the late ones)."""

    def __init__(
        self, period_s: float = FLOOR_PERIOD_S, thresholds_s: tuple[float, ...] = FLOOR_THRESHOLDS_S
    ) -> None:
        self.period_s = period_s
        self.thresholds_s = thresholds_s
        self.counts = [0] * len(thresholds_s)
        self.wakeups = 0
        self.longest_s = 0.0
        self.periods_missed = 0

    def add(self, deadline: float, woke: float) -> float:
        """Count a wake-up at ``woke`` [s] for ``deadline`` [s]; the next deadline, the first period boundary
        after ``woke`` (a stall counts once, the periods it covered as missed)."""
        lateness = max(0.0, woke - deadline)
        self.wakeups += 1
        self.longest_s = max(self.longest_s, lateness)
        for k, threshold in enumerate(self.thresholds_s):
            self.counts[k] += lateness > threshold
        missed = math.floor(lateness / self.period_s)
        self.periods_missed += missed
        return deadline + (missed + 1) * self.period_s

    def figures(self) -> dict[str, float | int]:
        """The tally as ``floor --json`` prints it, keyed by what :func:`floor_line` reads."""
        figures: dict[str, float | int] = {"wakeups": self.wakeups}
        for threshold, count in zip(self.thresholds_s, self.counts, strict=True):
            figures[later_than(threshold)] = count
        figures["longest_s"] = self.longest_s
        figures["periods_missed"] = self.periods_missed
        return figures


def later_than(threshold_s: float) -> str:
    """The key of :meth:`WakeupTally.figures` that counts the wake-ups later than ``threshold_s`` [s]."""
    return f"later_than_{threshold_s:g}_s"


def floor_line(figures: dict[str, float | int]) -> str:
    """A tally's figures (:meth:`WakeupTally.figures`) in a line."""
    return (
        f"{figures['wakeups']} wake-ups, late "
        + ", ".join(
            f"> {1e3 * threshold:g} ms {figures[later_than(threshold)]}"
            for threshold in FLOOR_THRESHOLDS_S
            if later_than(threshold) in figures
        )
        + f", longest {1e3 * figures['longest_s']:.2f} ms, {figures['periods_missed']} periods missed"
    )


def loop_processor(allowed: set[int]) -> int | None:
    """The processor a paced master loop takes among ``allowed``: the highest-numbered one (None with a
    single processor: there is nothing to take)."""
    return max(allowed) if len(allowed) > 1 else None


def served_slave_processor(allowed: set[int]) -> int | None:
    """The processor a served DCP slave's real-time run takes among ``allowed``: the lowest-numbered one
    that is not the master loop's (:func:`loop_processor`), so that a master and a slave on one machine
    each have one of their own and neither's wait for its clock holds the other off (None with a single
    processor)."""
    loop = loop_processor(allowed)
    return None if loop is None else min(allowed - {loop})


class SlackCollection:
    """Garbage collection out of a real-time loop's way: with the collector off, :meth:`collect_if_due`
    collects once every :data:`COLLECTION_INTERVAL_S` of wall time, and only in a slack of at least
    :data:`COLLECTION_SLACK_S` before the next deadline."""

    def __init__(self, start: float) -> None:
        self._next_collection = start + COLLECTION_INTERVAL_S  # [s] on time.perf_counter

    def collect_if_due(self, now: float, slack: float) -> bool:
        """Collect if one is due at ``now`` [s] and ``slack`` [s] is left before the deadline; whether it
        collected."""
        if now < self._next_collection or slack <= COLLECTION_SLACK_S:
            return False
        gc.collect()
        self._next_collection = now + COLLECTION_INTERVAL_S
        return True


class ProcessorClaim:
    """The standard measures of a real-time process, taken by :meth:`take` and given back by
    :meth:`give_back`: every thread of the interpreter pinned to one processor (the other processes named
    on the others) and at SCHED_FIFO, and the garbage collector's objects frozen with automatic collection off
    (collect in the slack with :class:`SlackCollection`)."""

    def __init__(self) -> None:
        self._previous: dict[int, tuple[Any, Any, Any]] | None = None  # thread: affinity, policy, parameters
        self._was_collecting = False

    @property
    def taken(self) -> bool:
        return self._previous is not None

    def take(
        self, choose: Callable[[set[int]], int | None], other_processes: list[int] | None = None
    ) -> dict[str, Any]:
        """Pin every thread of the interpreter to the processor ``choose`` picks from those the calling thread
        may use (and ``other_processes`` to the rest), ask for SCHED_FIFO for each and stop the collector;
        what was granted."""
        if self._previous is not None:
            raise RuntimeError("the processor is claimed already")
        granted: dict[str, Any] = {"cpu": None, "scheduler": "SCHED_OTHER", "garbage_collection": None}
        threads = threads_of_the_interpreter()
        self._previous = {thread: _settings_of(thread) for thread in threads}
        self._was_collecting = gc.isenabled()
        affinity = self._previous[threads[0]][0]
        cpu = None if affinity is None else choose(set(affinity))
        if cpu is not None and _ask(os.sched_setaffinity, 0, {cpu}) is not None:
            granted["cpu"] = cpu
            for pid in other_processes or []:
                _ask(os.sched_setaffinity, pid, set(affinity) - {cpu})
        if hasattr(os, "SCHED_FIFO"):
            if _ask(os.sched_setscheduler, 0, os.SCHED_FIFO, os.sched_param(FIFO_PRIORITY)) is None:
                granted["scheduler"] = "SCHED_OTHER (SCHED_FIFO not permitted)"
            else:
                granted["scheduler"] = f"SCHED_FIFO {FIFO_PRIORITY}"
        for thread in threads[1:]:  # the others as the calling thread now is (a thread gone meanwhile: none)
            if granted["cpu"] is not None:
                _ask(os.sched_setaffinity, thread, {cpu})
            if granted["scheduler"].startswith("SCHED_FIFO"):
                _ask(os.sched_setscheduler, thread, os.SCHED_FIFO, os.sched_param(FIFO_PRIORITY))
        granted["threads"] = len(threads)
        gc.collect()
        gc.freeze()
        gc.disable()
        granted["garbage_collection"] = "frozen, off, collected in the slack once a second"
        return granted

    def give_back(self) -> None:
        """Give back what :meth:`take` changed (nothing if nothing is taken), to each thread that is still
        there."""
        if self._previous is None:
            return
        previous, self._previous = self._previous, None
        if self._was_collecting:
            gc.enable()
        gc.unfreeze()
        calling = threads_of_the_interpreter()[0]
        for thread, (affinity, policy, parameters) in previous.items():
            target = 0 if thread == calling else thread
            if policy is not None and parameters is not None:
                _ask(os.sched_setscheduler, target, policy, parameters)
            if affinity is not None:
                _ask(os.sched_setaffinity, target, affinity)


def threads_of_the_interpreter() -> list[int]:
    """The operating system's ids (``threading.get_native_id``) of this interpreter's threads, the calling
    thread's first: those that take the interpreter lock. A library's own worker threads (OpenBLAS's
    pool) are not among them and keep their scheduling: such a pool's caller waits for its workers by
    spinning, and workers pinned to the caller's processor at the caller's SCHED_FIFO priority would never
    run while it spins."""
    calling = threading.get_native_id()
    others = {thread.native_id for thread in threading.enumerate() if thread.native_id is not None}
    return [calling, *sorted(others - {calling})]


def _settings_of(thread: int) -> tuple[Any, Any, Any]:
    """The affinity, scheduling policy and its parameters of ``thread`` (None where unknown)."""
    return (
        _ask(os.sched_getaffinity, thread),
        _ask(os.sched_getscheduler, thread),
        _ask(os.sched_getparam, thread),
    )


@contextmanager
def claim_the_processor(other_processes: list[int]) -> Iterator[dict[str, Any]]:
    """The master loop's :class:`ProcessorClaim` on :func:`loop_processor` for the block; yield what was
    granted (for summary.json) and give it all back afterwards."""
    claim = ProcessorClaim()
    try:
        yield claim.take(loop_processor, other_processes)
    finally:
        claim.give_back()


def _ask(function, *arguments):
    """What ``function(*arguments)`` returns (True for None), or None if the operating system refused."""
    try:
        answer = function(*arguments)
    except (OSError, AttributeError, ValueError):
        return None
    return True if answer is None else answer

"""The machine's state during a benchmark round: how much of the cores other processes use.

The benchmark machine is shared; these helpers measure, from /proc/stat and this process's own
CPU time, the share of all cores that other processes took during a round, and can wait for a
quiet moment before one starts.
"""

from __future__ import annotations

import os
import resource
import time


def busy_cpu_seconds() -> float:
    """CPU seconds every process of the machine has used since boot (/proc/stat)."""
    with open("/proc/stat", encoding="ascii") as fh:
        fields = [int(x) for x in fh.readline().split()[1:]]
    # user nice system idle iowait irq softirq steal ...: all but idle and iowait
    return (sum(fields[:8]) - fields[3] - fields[4]) / os.sysconf("SC_CLK_TCK")


def own_cpu_seconds() -> float:
    """CPU seconds of this process and its finished children."""
    own = resource.getrusage(resource.RUSAGE_SELF)
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


class OtherLoad:
    """Share of the machine's cores that other processes used between start() and stop()."""

    def start(self) -> OtherLoad:
        self.wall, self.busy, self.own = time.perf_counter(), busy_cpu_seconds(), own_cpu_seconds()
        return self

    def stop(self) -> float:
        wall = time.perf_counter() - self.wall
        others = (busy_cpu_seconds() - self.busy) - (own_cpu_seconds() - self.own)
        return max(0.0, others) / (wall * (os.cpu_count() or 1))


def wait_for_quiet(max_wait_s: float, threshold: float = 0.1, window_s: float = 3.0) -> float:
    """Wait (at most ``max_wait_s``) until other processes use below ``threshold`` of the
    cores over ``window_s``; returns the seconds waited. The machine is shared: this keeps a
    run from starting in the middle of someone else's burst (it can still be hit by one)."""
    start = time.perf_counter()
    while time.perf_counter() - start < max_wait_s:
        probe = OtherLoad().start()
        time.sleep(window_s)
        if probe.stop() < threshold:
            break
    return time.perf_counter() - start

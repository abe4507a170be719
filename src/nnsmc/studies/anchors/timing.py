"""The one measure of every anchor section: each side's time in rounds, the sides taking turns within
a round, so that the machine's load falls on all of them alike; the median round gives the time."""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np


def alternated(sides: dict[str, Callable[[], float]], rounds: int) -> dict[str, float]:
    """The median over `rounds` rounds of each side's measure (a callable that runs the side once and
    gives its time, s), the sides measured in the order given within each round."""
    times: dict[str, list[float]] = {name: [] for name in sides}
    for _ in range(rounds):
        for name, measure in sides.items():
            times[name].append(measure())
    return {name: float(np.median(t)) for name, t in times.items()}


def wall(run: Callable[[], object]) -> float:
    """Seconds of one call of `run`."""
    started = time.perf_counter()
    run()
    return time.perf_counter() - started

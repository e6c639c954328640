"""Timing figures of a real-time loop: latencies and lateness, kept whole and summarised at the end (no rclpy)."""

from __future__ import annotations

from array import array


class TimingSamples:
    """Samples of one duration in nanoseconds (an hour at 1 kHz is 29 MB): count, median, p99, max in us."""

    def __init__(self) -> None:
        self._samples = array("q")

    def add(self, duration_ns: int) -> None:
        """One sample."""
        self._samples.append(duration_ns)

    def summary(self) -> dict[str, float | int | None]:
        """``count``, ``p50_us``, ``p99_us``, ``max_us`` (None without samples); nearest-rank percentiles."""
        ordered = sorted(self._samples)
        if not ordered:
            return {"count": 0, "p50_us": None, "p99_us": None, "max_us": None}

        def rank(p: float) -> float:
            return ordered[min(len(ordered) - 1, max(0, round(p * len(ordered)) - 1))] / 1e3

        return {"count": len(ordered), "p50_us": rank(0.5), "p99_us": rank(0.99), "max_us": ordered[-1] / 1e3}

"""Sensor channels: range, resolution, linearity, noise, filter, update rate, faults.

A reading is built from the true value as

.. math:: y = Q_{res}\\left(\\operatorname{clip}\\left(F(x) + e_{lin}(x) + \\sigma w + d(t)\\right)\\right),
   \\qquad e_{lin}(x) = L \\sin\\left(2\\pi \\frac{x - x_{min}}{x_{max} - x_{min}}\\right)

with :math:`F` a first-order filter whose 90 % settling time is the
channel's (table 7.2), :math:`L` the linearity bound (tables 7.1, 7.2),
:math:`w` white noise from the truck's seeded generator and :math:`d` a drift
fault. Between updates (CAN periods) the reading is held.
"""

from __future__ import annotations

import math

import numpy as np

from dcsteer_plant.truck_parameters import ChannelParameters

_NOISE_BLOCK = 4096


class NoiseSource:
    """Standard normal numbers from a seeded numpy Generator, drawn in blocks (fast, reproducible)."""

    def __init__(self, seed: int) -> None:
        self._rng = np.random.default_rng(seed)
        self._block: list[float] = []
        self._index = 0

    def normal(self) -> float:
        """The next standard normal number."""
        if self._index >= len(self._block):
            self._block = self._rng.standard_normal(_NOISE_BLOCK).tolist()
            self._index = 0
        value = self._block[self._index]
        self._index += 1
        return value


class Channel:
    """One sensor channel with its faults (stuck, drift, extra noise, dropped)."""

    def __init__(self, params: ChannelParameters, noise: NoiseSource) -> None:
        self.params = params
        self._noise = noise
        # The parameters read on every call, as attributes of the channel itself.
        self._range_min, self._range_max = params.range_min, params.range_max
        self._span = params.range_max - params.range_min
        self._linearity, self._resolution = params.linearity, params.resolution
        self._update_period_s, self._noise_std = params.update_period_s, params.noise_std
        self._time_constant_s = params.settling_time_s / math.log(10.0)
        self._filter_step_s = math.nan
        self._filter_gain = 0.0
        self.reset()

    def reset(self) -> None:
        """No reading yet, no fault."""
        self._filtered: float | None = None
        self._held = math.nan
        self._next_update_s = 0.0
        self.stuck = False
        self.dropped = False
        self.drift_rate = 0.0
        self.drift_start_s = 0.0
        self.extra_noise_std = 0.0

    @property
    def filtered(self) -> bool:
        """True if the channel has an output filter that :meth:`track` must advance every step."""
        return self._time_constant_s > 0.0

    def track(self, true_value: float, step_s: float) -> None:
        """Advance the channel's output filter by one plant step."""
        if self._filtered is None:
            self._filtered = true_value
            return
        if step_s != self._filter_step_s:
            self._filter_gain = 1.0 - math.exp(-step_s / self._time_constant_s)
            self._filter_step_s = step_s
        self._filtered += (true_value - self._filtered) * self._filter_gain

    def read(self, true_value: float, time_s: float) -> float:
        """The reading at ``time_s``; NaN while the channel is dropped.

        A filtered channel reads its tracked value, the others ``true_value``.
        """
        measured = self._filtered if self._filtered is not None else true_value
        if self.dropped:
            return math.nan
        held = self._held
        if (self.stuck or time_s + 1e-9 < self._next_update_s) and not math.isnan(held):
            return held
        self._next_update_s = time_s + self._update_period_s
        value = measured
        if self._linearity > 0.0:
            value += self._linearity * math.sin(2.0 * math.pi * (measured - self._range_min) / self._span)
        sigma = self._noise_std + self.extra_noise_std
        if sigma > 0.0:
            value += sigma * self._noise.normal()
        if self.drift_rate != 0.0:
            value += self.drift_rate * (time_s - self.drift_start_s)
        value = min(self._range_max, max(self._range_min, value))
        if self._resolution > 0.0:
            value = round(value / self._resolution) * self._resolution
        self._held = value
        return value

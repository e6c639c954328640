"""Discrete filters: a first-order low-pass and a filtered differentiator (section 5.2.3)."""

from __future__ import annotations

import math
from dataclasses import dataclass


class LowPassFilter:
    r"""First-order low-pass, discretized exactly for a held input.

    .. math::

        \frac{Y(s)}{U(s)} = \frac{\omega_f}{s + \omega_f}, \qquad
        y_{k+1} = y_k + (1 - e^{-\omega_f \Delta t})(u_k - y_k)

    Parameters
    ----------
    cutoff_rad_s : float
        Corner frequency :math:`\omega_f`, rad/s, > 0.
    """

    def __init__(self, cutoff_rad_s: float) -> None:
        if cutoff_rad_s <= 0.0:
            raise ValueError(f"cutoff_rad_s = {cutoff_rad_s} must be > 0")
        self._cutoff_rad_s = cutoff_rad_s
        self._value: float | None = None

    def reset(self) -> None:
        """Forget the state; the next input initializes it."""
        self._value = None

    def update(self, value: float, dt_s: float) -> float:
        """Filter one sample taken ``dt_s`` after the previous one."""
        if self._value is None:
            self._value = value
        else:
            self._value += (1.0 - math.exp(-self._cutoff_rad_s * dt_s)) * (value - self._value)
        return self._value


@dataclass(frozen=True)
class FilteredDerivatives:
    """A signal through a second-order low-pass and its first two derivatives."""

    value: float
    first: float
    second: float


class StateVariableFilter:
    r"""Second-order state-variable filter: a smoothed signal and its first two derivatives.

    .. math::

        \frac{Y(s)}{U(s)} = \frac{\omega_f^2}{s^2 + 2\zeta_f\omega_f s + \omega_f^2},
        \qquad \dot y, \quad \ddot y = \omega_f^2 (u - y) - 2\zeta_f\omega_f \dot y

    The derivatives are states of the filter, not differences of samples,
    so measurement noise of density :math:`N` is amplified by about
    :math:`\omega_f` in :math:`\dot y` and :math:`\omega_f^2` in
    :math:`\ddot y`; the price is a phase lag of
    :math:`\arctan(2\zeta_f\omega/\omega_f)`-ish at frequency :math:`\omega`
    (section 5.2.3: the dilemma of ARC I). Discretized with the bilinear
    (Tustin) transform, stable for any step.

    Parameters
    ----------
    cutoff_rad_s : float
        Natural frequency :math:`\omega_f`, rad/s, > 0.
    damping : float
        Damping ratio :math:`\zeta_f`, > 0.
    """

    def __init__(self, cutoff_rad_s: float, damping: float) -> None:
        if cutoff_rad_s <= 0.0 or damping <= 0.0:
            raise ValueError(f"cutoff_rad_s = {cutoff_rad_s} and damping = {damping} must be > 0")
        self._w = cutoff_rad_s
        self._z = damping
        self._state: tuple[float, float] | None = None
        self._last_input = 0.0

    def reset(self) -> None:
        """Forget the state; the next input initializes it at rest."""
        self._state = None

    def update(self, value: float, dt_s: float) -> FilteredDerivatives:
        """Filter one sample taken ``dt_s`` after the previous one."""
        w2 = self._w * self._w
        if self._state is None:
            self._state = (value, 0.0)
        else:
            # Tustin step of x' = A x + B u with A = [[0, 1], [-w2, -2 z w]], B = [0, w2].
            y, dy = self._state
            h = 0.5 * dt_s
            a21, a22 = -w2, -2.0 * self._z * self._w
            rhs0 = y + h * dy
            rhs1 = dy + h * (a21 * y + a22 * dy) + h * w2 * (self._last_input + value)
            # (I - h A) x_next = rhs, solved in closed form for the 2x2 case.
            m11, m12, m21, m22 = 1.0, -h, -h * a21, 1.0 - h * a22
            det = m11 * m22 - m12 * m21
            self._state = ((m22 * rhs0 - m12 * rhs1) / det, (-m21 * rhs0 + m11 * rhs1) / det)
        self._last_input = value
        y, dy = self._state
        return FilteredDerivatives(y, dy, w2 * (value - y) - 2.0 * self._z * self._w * dy)

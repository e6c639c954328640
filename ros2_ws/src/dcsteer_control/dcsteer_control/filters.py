"""Discrete filters: a first-order low-pass, a filtered differentiator (section 5.2.3) and a setpoint shaper."""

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

    @property
    def value(self) -> float | None:
        """The output so far (None before the first sample): what a lost input holds."""
        return self._value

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


@dataclass(frozen=True)
class ShapedSetpoint:
    """One step of :class:`SetpointShaper`: position, its velocity, and whether a limit cut the request."""

    position: float
    velocity: float
    limited: bool


class SetpointShaper:
    r"""Follows a requested position with bounded velocity and acceleration, stopping inside a stroke.

    The setpoint :math:`x` and its velocity :math:`v` are states; each step

    .. math::

        v^* &= \operatorname{sat}_{[\dot r - b(|g|),\ \dot r + b(|g|)]}
              \left(\frac{e}{\Delta t}\right), \quad e = r_k - x_{k-1}, \quad g = e - \dot r\Delta t \\
        v^* &\leftarrow \operatorname{sat}_{[-b(x_{max} + x_{k-1}),\ b(x_{max} - x_{k-1})]}(v^*) \\
        v_k &= \operatorname{sat}_{\dot x_{max}}\left(
              \operatorname{sat}_{[v_{k-1} - a_{max}\Delta t,\ v_{k-1} + a_{max}\Delta t]}(v^*)\right),
              \qquad x_k = x_{k-1} + v_k \Delta t

    :math:`e/\Delta t` reaches the request in one step when the limits allow
    (then :math:`x_k = r_k`); the first bound lets :math:`x` close on a
    request moving at :math:`\dot r` no faster than it can brake to match
    it (time-optimal approach, :math:`v^2 = 2 a e`), so it does not
    overshoot, and near :math:`e = 0` makes :math:`v = \dot r`, the clean
    rate instead of the difference of quantized samples; the second brakes
    before the stroke :math:`\pm x_{max}`. The reported velocity is the
    setpoint's own derivative, so a controller's feedforward of it is
    consistent with the position, and :math:`|v_k - v_{k-1}| \le a_{max}\Delta t`,
    :math:`|v_k| \le \dot x_{max}` at every step. :math:`b(d) \approx \sqrt{2 a_{max} d}`
    is the braking speed of :meth:`_braking_speed`. ``limited`` is true when
    the rate or acceleration bound changed the step.

    Parameters
    ----------
    velocity_max : float
        :math:`\dot x_{max}`, > 0.
    acceleration_max : float
        :math:`a_{max}`, > 0.
    position_max : float
        :math:`x_{max}`, > 0.
    """

    def __init__(self, velocity_max: float, acceleration_max: float, position_max: float) -> None:
        if velocity_max <= 0.0 or acceleration_max <= 0.0 or position_max <= 0.0:
            raise ValueError(
                f"velocity_max = {velocity_max}, acceleration_max = {acceleration_max} and "
                f"position_max = {position_max} must be > 0"
            )
        self._v_max = velocity_max
        self._a_max = acceleration_max
        self._x_max = position_max
        self._state: tuple[float, float] | None = None

    def reset(self) -> None:
        """Forget the state; the next :meth:`start` or :meth:`update` begins at rest."""
        self._state = None

    @property
    def started(self) -> bool:
        """True once a start position is set."""
        return self._state is not None

    def start(self, position: float) -> None:
        """Begin at rest at ``position`` (limited to the stroke)."""
        self._state = (min(self._x_max, max(-self._x_max, position)), 0.0)

    def update(self, request: float, request_rate: float, dt_s: float) -> ShapedSetpoint:
        """One step toward ``request`` moving at ``request_rate``; starts at the request if not started."""
        if self._state is None:
            self.start(request)
        assert self._state is not None
        x, v = self._state
        error = request - x
        # The gap left if the setpoint moved at the request's rate: what the relative speed must close.
        approach = self._braking_speed(abs(error - request_rate * dt_s), dt_s)
        wanted = min(request_rate + approach, max(request_rate - approach, error / dt_s))
        wanted = min(self._braking_speed(self._x_max - x, dt_s), wanted)
        wanted = max(-self._braking_speed(self._x_max + x, dt_s), wanted)
        step_dv = self._a_max * dt_s
        velocity = min(v + step_dv, max(v - step_dv, wanted))
        velocity = min(self._v_max, max(-self._v_max, velocity))
        # The braking bounds stop exactly at the stroke up to round-off; the clip removes that too.
        unclipped = x + velocity * dt_s
        position = min(self._x_max, max(-self._x_max, unclipped))
        if position != unclipped:
            velocity = (position - x) / dt_s
        self._state = (position, velocity)
        return ShapedSetpoint(position, velocity, velocity != wanted)

    def _braking_speed(self, distance: float, dt_s: float) -> float:
        r"""Largest speed from which steps that slow by at most :math:`a_{max}\Delta t` stop exactly at ``distance``.

        The speeds :math:`v, v - a\Delta t, \dots, r` with :math:`0 < r \le a\Delta t`,
        then 0, cover :math:`\Delta t\,(m r + a\Delta t\, m(m-1)/2)` in :math:`m` steps:
        :math:`m` is the least whole number with :math:`a\Delta t^2 m(m+1)/2 \ge d`, and
        :math:`v = r + (m-1)a\Delta t` (the discrete :math:`\sqrt{2 a d}`). One step
        later the rest of the same sequence is left, so a setpoint that keeps to
        this speed stops at ``distance`` without ever slowing by more than
        :math:`a\Delta t` a step (a continuous braking curve would, at the last step).
        """
        if distance <= 0.0:
            return 0.0
        step_dv = self._a_max * dt_s
        area = distance / (step_dv * dt_s)  # the distance in units of a dt^2
        steps = max(1, math.ceil((math.sqrt(1.0 + 8.0 * area) - 1.0) / 2.0))
        # Round-off of the square root may put m one off the least whole number.
        if steps * (steps + 1) / 2.0 < area:
            steps += 1
        elif steps > 1 and (steps - 1) * steps / 2.0 >= area:
            steps -= 1
        remainder = (distance / dt_s - step_dv * steps * (steps - 1) / 2.0) / steps
        return remainder + (steps - 1) * step_dv

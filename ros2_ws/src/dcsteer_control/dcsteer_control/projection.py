"""The discontinuous projection of the ARC adaptation laws (eqs. 5.31-5.34)."""

from __future__ import annotations

from dcsteer_common.spec import ParameterError


def project(estimate: float, rate: float, low: float, high: float) -> float:
    r"""The discontinuous projection of an adaptation rate, eq. (5.31).

    .. math::

        \operatorname{Proj}_{\hat\eta}(\bullet) =
        \begin{cases}
            0 & \hat\eta = \eta_{max} \text{ and } \bullet > 0 \\
            0 & \hat\eta = \eta_{min} \text{ and } \bullet < 0 \\
            \bullet & \text{otherwise}
        \end{cases}

    Parameters
    ----------
    estimate : float
        Current estimate :math:`\hat\eta`, inside ``[low, high]``.
    rate : float
        Unprojected rate :math:`\Gamma \tau`.
    low, high : float
        Bounds :math:`\eta_{min} < \eta_{max}` of the parameter.

    Returns
    -------
    float
        The projected rate :math:`\dot{\hat\eta}` of eq. (5.32).
    """
    if (estimate >= high and rate > 0.0) or (estimate <= low and rate < 0.0):
        return 0.0
    return rate


def projected_step(estimate: float, rate: float, dt_s: float, low: float, high: float) -> float:
    r"""One step of :math:`\dot{\hat\eta} = \operatorname{Proj}_{\hat\eta}(\Gamma\tau)`, eq. (5.32).

    With the rate held over the step (zero-order hold), the projected ODE
    moves the estimate at ``rate`` until it reaches a bound, where (5.31)
    makes the rate zero, so the exact step is

    .. math::

        \hat\eta_{k+1} = \min(\eta_{max}, \max(\eta_{min}, \hat\eta_k + \Delta t\, \Gamma\tau_k))

    which keeps property (5.33), :math:`\hat\eta \in [\eta_{min}, \eta_{max}]`,
    for every input sequence, and property (5.34),
    :math:`\tilde\eta(\operatorname{Proj}(\Gamma\tau) - \Gamma\tau) \le 0`, step by step
    for any true :math:`\eta` within the bounds.

    Parameters
    ----------
    estimate : float
        :math:`\hat\eta_k`, inside ``[low, high]``.
    rate : float
        Unprojected rate :math:`\Gamma\tau_k`, units of the estimate per second.
    dt_s : float
        Step, s, >= 0.
    low, high : float
        Bounds of the parameter.
    """
    return min(high, max(low, estimate + dt_s * project(estimate, rate, low, high)))


def check_bounds(name: str, low: float, initial: float, high: float) -> None:
    """Refuse projection bounds that are empty or do not hold the initial estimate.

    Raises
    ------
    ParameterError
        Naming ``name`` (the parameter's dotted prefix) and the values.
    """
    if not low < high or not low <= initial <= high:
        raise ParameterError(
            f"{name}: need {name}_min < {name}_max and the initial estimate between them; "
            f"got min {low:g}, initial {initial:g}, max {high:g}"
        )

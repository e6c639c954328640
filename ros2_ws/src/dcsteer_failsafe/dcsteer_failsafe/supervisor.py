r"""The fail-safe supervisor: detects a lost front steering and steers the truck by what is left (chapter 6).

Modes (dcsteer_msgs/FailSafeStatus), in order of severity:

``NORMAL``
    The DC steer-by-wire steers the front axle.
``DEGRADED``
    Something is off but not confirmed (a front fault shorter than its
    confirmation time, a controller holding its output, no vehicle state, the
    rear axle unavailable): steering goes on; clears by itself.
``REAR_AXLE``
    The front is lost (confirmed): the rear axle steers with the feedforward
    (6.16) and the yaw-rate feedback (6.26), section 6.2.
``CLUTCH``
    The front is lost and the rear axle is not there (or no vehicle state to
    steer it by, or the truck too slow for the model): the clutch puts the
    driver on the mechanical steering gear, section 6.1.
``DIFFERENTIAL_BRAKING``
    As ``CLUTCH`` on a truck without the clutch path: differential braking
    yaws the truck toward the driver's yaw rate, for at most
    ``differential_braking_max_s`` (section 6.3: only temporarily).
``SAFE_STOP``
    No steering path left: everything neutral, the status tells the driver
    (and any stopping function) to stop.

A lost front is latched: once in ``REAR_AXLE`` or beyond the mode never goes
back to a less severe one while the node runs, because a front that failed
once is not trusted again without a service check. From there the mode only
moves on when the means it uses goes too.

Front faults, each confirmed when it lasts ``fault_confirm_s``:

- ``tracking_error``: :math:`|z_1|` of /steering/controller_state beyond ``tracking_error_max_m``
  while the controller is not saturated (saturated, the pump gives all it has and the error is the
  setpoint outrunning it: a handwheel step at a 600 rev/min pump reaches 9 mm);
- ``pump_speed_low``: the DC pump's shaft below ``pump_speed_min_rpm`` (no flow, eq. 5.20);

these two for ``fault_confirm_s``;

- ``swash_plate_not_following``: the command minus the measured swash-plate angle, low-passed at
  ``beta_residual_cutoff_rad_s`` (the plate's own lag and a chattering command average out),
  beyond ``beta_error_max`` for ``beta_confirm_s`` (a stuck plate or valve, which saturates the
  controller);
- ``charge_pressure_low``: the charge pressure below ``charge_pressure_min_pa`` for
  ``charge_pressure_confirm_s`` (no swash-plate control, A.4);
- ``controller_holding``: the steering controller held its output (inputs missing, stale or
  not finite) for ``controller_hold_confirm_s``;
- ``front_silent``: no controller state or pump state at all (the node is given NaN).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import Any

from dcsteer_common.limits import SteeringLimits
from dcsteer_common.spec import flag, quantity
from dcsteer_control.guard import saturate
from dcsteer_failsafe.rear_steer import DesiredYawRate, LinearVehicleModel, RearSteerFeedforward, rate_limited


class Mode(enum.IntEnum):
    """The modes of FailSafeStatus, in order of severity (the values are the message's constants)."""

    NORMAL = 0
    DEGRADED = 1
    REAR_AXLE = 2
    CLUTCH = 3
    DIFFERENTIAL_BRAKING = 4
    SAFE_STOP = 5


#: The modes a lost front leads to; once in one of them the mode never returns below REAR_AXLE.
FRONT_LOST_MODES = (Mode.REAR_AXLE, Mode.CLUTCH, Mode.DIFFERENTIAL_BRAKING, Mode.SAFE_STOP)


@dataclass(frozen=True)
class SupervisorParameters:
    """Thresholds and gains of the supervisor (node key ``failsafe_supervisor``)."""

    vehicle: LinearVehicleModel
    tracking_error_max_m: float = quantity(1e-4, 0.1, "m", "|z_1| beyond this is a front fault")
    pump_speed_min_rpm: float = quantity(0.0, 3000.0, "rev/min", "DC pump shaft speed below this is a front fault")
    charge_pressure_min_pa: float = quantity(0.0, 1e7, "Pa", "charge pressure (absolute) below this is a front fault")
    fault_confirm_s: float = quantity(0.0, 2.0, "s", "a tracking error or low pump speed this long loses the front")
    charge_pressure_confirm_s: float = quantity(0.0, 5.0, "s", "a low charge pressure this long loses the front")
    beta_error_max: float = quantity(0.01, 2.0, "1", "low-passed |beta command - measured beta| beyond this: fault")
    beta_residual_cutoff_rad_s: float = quantity(0.1, 100.0, "rad/s", "low-pass of the swash-plate residual")
    beta_confirm_s: float = quantity(0.0, 5.0, "s", "a swash plate not following this long loses the front")
    controller_hold_confirm_s: float = quantity(0.0, 5.0, "s", "the controller holding this long loses the front")
    rear_axle_speed_min_m_s: float = quantity(0.0, 10.0, "m/s", "below this the rear axle does not take over")
    yaw_rate_gain_s: float = quantity(0.0, 5.0, "s", "|k_yr| of eq. 6.26: rear wheel rad per rad/s of yaw error")
    clutch_installed: bool = flag("true: the mechanical steering gear and its clutch are fitted (section 6.1)")
    yaw_moment_gain_1_s: float = quantity(0.0, 50.0, "1/s", "differential braking: I_v times this per rad/s of error")
    differential_braking_max_s: float = quantity(0.0, 120.0, "s", "longest differential braking before SAFE_STOP")


@dataclass(frozen=True)
class SupervisorInputs:
    """One step's view of the truck; NaN (or False) for what is missing or stale."""

    tracking_error_m: float  # /steering/controller_state
    controller_inputs_valid: bool  # /steering/controller_state
    controller_saturated: bool  # /steering/controller_state
    beta_command: float  # /steering/controller_state
    beta_measured: float  # /pump/state
    pump_speed_rpm: float  # /pump/state
    charge_pressure_pa: float  # /pump/state
    driver_wheel_angle_rad: float  # /steering/setpoint: the front wheel angle the driver asks for
    speed_m_s: float  # /vehicle/state
    yaw_rate_rad_s: float  # /vehicle/state
    rear_axle_available: bool  # /rear_axle/state

    @classmethod
    def from_messages(
        cls, controller_state: Any, pump: Any, setpoint: Any, vehicle: Any, rear_axle: Any
    ) -> SupervisorInputs:
        """From the five topics' messages (or objects with their fields); NaN or False for a None."""
        nan = math.nan
        return cls(
            tracking_error_m=controller_state.tracking_error_m if controller_state else nan,
            controller_inputs_valid=bool(controller_state.inputs_valid) if controller_state else False,
            controller_saturated=bool(controller_state.saturated) if controller_state else False,
            beta_command=controller_state.beta_command if controller_state else nan,
            beta_measured=pump.beta if pump else nan,
            pump_speed_rpm=pump.shaft_speed_rpm if pump else nan,
            charge_pressure_pa=pump.charge_pressure_pa if pump else nan,
            driver_wheel_angle_rad=setpoint.road_wheel_angle_rad if setpoint else nan,
            speed_m_s=vehicle.speed_m_s if vehicle else nan,
            yaw_rate_rad_s=vehicle.yaw_rate_rad_s if vehicle else nan,
            rear_axle_available=bool(rear_axle.available) if rear_axle else False,
        )


@dataclass(frozen=True)
class SupervisorOutput:
    """The mode and the commands of one step."""

    mode: Mode
    active_faults: tuple[str, ...]
    reason: str
    rear_angle_rad: float
    rear_feedforward_rad: float
    rear_feedback_rad: float
    rear_active: bool
    rear_saturated: bool
    clutch_engaged: bool
    yaw_moment_nm: float
    yaw_moment_active: bool
    desired_yaw_rate_rad_s: float


def _finite_or(value: float, default: float) -> float:
    return value if math.isfinite(value) else default


class FailSafeSupervisor:
    """Mode logic and the commands of each mode; ``reset()`` and ``update(inputs, dt)``.

    Parameters
    ----------
    parameters : SupervisorParameters
    limits : SteeringLimits
        ``rear_wheel_angle_max_rad``, ``rear_wheel_rate_max_rad_s`` and
        ``yaw_moment_max_nm``, the same the plant and every node are given.
    """

    def __init__(self, parameters: SupervisorParameters, limits: SteeringLimits) -> None:
        self._p = parameters
        self._limits = limits
        self._desired = DesiredYawRate(parameters.vehicle)
        self._feedforward = RearSteerFeedforward(parameters.vehicle)
        self.reset()

    def reset(self) -> None:
        """NORMAL, no fault seen, the rear axle straight."""
        self._desired.reset()
        self._feedforward.reset()
        self._mode = Mode.NORMAL
        self._reason = "no fault"
        self._fault_since_s: dict[str, float] = {}
        self._time_s = 0.0
        self._braking_since_s: float | None = None
        self._rear_angle_rad = 0.0
        self._beta_residual = 0.0

    @property
    def mode(self) -> Mode:
        """The current mode."""
        return self._mode

    def _front_faults(self, inputs: SupervisorInputs, dt_s: float) -> dict[str, float]:
        """Each front fault present now and how long it must last to be confirmed, s."""
        p = self._p
        beta_difference = inputs.beta_command - inputs.beta_measured
        if math.isfinite(beta_difference):
            self._beta_residual += (1.0 - math.exp(-p.beta_residual_cutoff_rad_s * dt_s)) * (
                beta_difference - self._beta_residual)
        present: dict[str, float] = {}
        if not (math.isfinite(inputs.tracking_error_m) and math.isfinite(inputs.pump_speed_rpm)):
            present["front_silent"] = p.controller_hold_confirm_s
        if abs(inputs.tracking_error_m) > p.tracking_error_max_m and not inputs.controller_saturated:
            present["tracking_error"] = p.fault_confirm_s
        if abs(self._beta_residual) > p.beta_error_max:
            present["swash_plate_not_following"] = p.beta_confirm_s
        if inputs.pump_speed_rpm < p.pump_speed_min_rpm:
            present["pump_speed_low"] = p.fault_confirm_s
        if inputs.charge_pressure_pa < p.charge_pressure_min_pa:
            present["charge_pressure_low"] = p.charge_pressure_confirm_s
        if not inputs.controller_inputs_valid:
            present["controller_holding"] = p.controller_hold_confirm_s
        return present

    def _fallback_mode(self, inputs: SupervisorInputs, vehicle_known: bool) -> tuple[Mode, str]:
        """The least severe mode a lost front can use now, and why."""
        p = self._p
        if inputs.rear_axle_available and vehicle_known and inputs.speed_m_s >= p.rear_axle_speed_min_m_s:
            return Mode.REAR_AXLE, "rear axle steers"
        why = "rear axle unavailable" if not inputs.rear_axle_available else (
            "no vehicle state" if not vehicle_known else "too slow for rear-axle steering")
        if p.clutch_installed:
            return Mode.CLUTCH, f"{why}: mechanical steering through the clutch"
        if vehicle_known and (self._braking_since_s is None
                              or self._time_s - self._braking_since_s < p.differential_braking_max_s):
            return Mode.DIFFERENTIAL_BRAKING, f"{why}, no clutch: differential braking"
        return Mode.SAFE_STOP, f"{why}, no clutch, differential braking over or impossible: stop"

    def update(self, inputs: SupervisorInputs, dt_s: float) -> SupervisorOutput:
        """One step of ``dt_s`` seconds: the mode, then its commands."""
        if not (math.isfinite(dt_s) and dt_s > 0.0):
            raise ValueError(f"failsafe: time step dt_s = {dt_s} s must be finite and > 0")
        self._time_s += dt_s
        present = self._front_faults(inputs, dt_s)
        for name in list(self._fault_since_s):
            if name not in present:
                del self._fault_since_s[name]
        for name in present:
            self._fault_since_s.setdefault(name, self._time_s - dt_s)
        confirmed = sorted(n for n, hold_s in present.items() if self._time_s - self._fault_since_s[n] >= hold_s)
        vehicle_known = math.isfinite(inputs.speed_m_s) and math.isfinite(inputs.yaw_rate_rad_s)
        notes = [] if vehicle_known else ["vehicle_state_missing"]
        if not inputs.rear_axle_available:
            notes.append("rear_axle_unavailable")
        active = tuple(sorted(present)) + tuple(notes)

        if self._mode in FRONT_LOST_MODES or confirmed:
            fallback, why = self._fallback_mode(inputs, vehicle_known)
            if self._mode not in FRONT_LOST_MODES:
                self._reason = f"front lost ({', '.join(confirmed)}): {why}"
                self._mode = fallback
            elif fallback > self._mode:
                self._reason = f"{self._reason}; then {why}"
                self._mode = fallback
        elif active:
            self._mode, self._reason = Mode.DEGRADED, ", ".join(active)
        else:
            self._mode, self._reason = Mode.NORMAL, "no fault"
        if self._mode is Mode.DIFFERENTIAL_BRAKING and self._braking_since_s is None:
            self._braking_since_s = self._time_s
        return self._commands(inputs, dt_s, vehicle_known, active)

    def _commands(
        self, inputs: SupervisorInputs, dt_s: float, vehicle_known: bool, active: tuple[str, ...]
    ) -> SupervisorOutput:
        p, limits, mode = self._p, self._limits, self._mode
        speed = _finite_or(inputs.speed_m_s, 0.0)
        command = _finite_or(inputs.driver_wheel_angle_rad, 0.0)
        # The filters run in every mode, so they are settled on the driver's command when the rear takes over.
        desired_yaw = self._desired.update(command, speed, dt_s)
        feedforward = self._feedforward.update(command, speed, dt_s)
        yaw_error = desired_yaw - _finite_or(inputs.yaw_rate_rad_s, desired_yaw)
        gains = p.vehicle.steady_yaw_gains(speed)
        # k_yr of (6.26) takes the sign of the rear axle's steady yaw gain, so the feedback is negative.
        feedback = math.copysign(p.yaw_rate_gain_s, gains[1]) * yaw_error

        rear_active = mode is Mode.REAR_AXLE
        target = feedforward + feedback if rear_active else 0.0
        target, angle_cut = saturate(target, limits.rear_wheel_angle_max_rad)
        self._rear_angle_rad, rate_cut = rate_limited(
            target, self._rear_angle_rad, limits.rear_wheel_rate_max_rad_s, dt_s
        )

        braking = mode is Mode.DIFFERENTIAL_BRAKING and vehicle_known
        moment = 0.0
        if braking:
            moment_feedforward = desired_yaw / gains[2]
            moment, _ = saturate(
                moment_feedforward + p.yaw_moment_gain_1_s * p.vehicle.yaw_inertia_kg_m2 * yaw_error,
                limits.yaw_moment_max_nm,
            )
        return SupervisorOutput(
            mode=mode,
            active_faults=active,
            reason=self._reason,
            rear_angle_rad=self._rear_angle_rad,
            rear_feedforward_rad=feedforward if rear_active else 0.0,
            rear_feedback_rad=feedback if rear_active else 0.0,
            rear_active=rear_active,
            rear_saturated=angle_cut or rate_cut,
            clutch_engaged=p.clutch_installed and mode in FRONT_LOST_MODES and mode is not Mode.REAR_AXLE,
            yaw_moment_nm=moment,
            yaw_moment_active=braking,
            desired_yaw_rate_rad_s=desired_yaw,
        )

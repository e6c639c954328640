r"""The fail-safe supervisor: detects a lost front steering and steers the truck by what is left (chapter 6).

Modes (dcsteer_msgs/FailSafeStatus), in order of severity:

``NORMAL``
    The DC steer-by-wire steers the front axle.
``DEGRADED``
    Something is off but the front is not lost: a front fault not confirmed
    yet, or at standstill (below), no vehicle state, the rear axle
    unavailable. Steering goes on; it clears by itself.
``REAR_AXLE``
    The front is lost: the rear axle steers with the feedforward (6.16) of
    the part of the driver's command the front does not deliver, plus the
    yaw-rate feedback (6.26), section 6.2. A lost front whose cylinder
    chambers both stay below ``caster_pressure_max_pa`` for
    ``fallback_confirm_s`` is castered: nothing holds the piston (both hoses
    burst), and the status says ``front_castered``. Its feedforward is
    ``castered_front_filter``: ``locked``, (6.16) as for a locked front, as
    section 7.3's truck tests found best with the feedback (the free wheels
    stay near the centre), or ``castered``, (6.24) of the whole command, for
    wheels that make no side force at all. (The wheels' motion does not
    tell a castered front: a DC pump that stops traps the oil, yet its
    leakage lets a locked front drift 0.03-0.05 rad in a 20 m/s lane change,
    most of the 0.06 rad a free front moves at 10 m/s.)
``CLUTCH``
    The front is lost and the rear axle cannot steer (failed, no vehicle
    state to steer it by, or the truck below ``rear_axle_speed_min_m_s``):
    the clutch puts the driver on the mechanical steering gear (6.1).
``DIFFERENTIAL_BRAKING``
    As ``CLUTCH`` on a truck without the clutch path, while it moves:
    differential braking yaws the truck toward the driver's yaw rate, for at
    most ``differential_braking_max_s`` in all (section 6.3: only temporarily).
``SAFE_STOP``
    No steering path left, or standing without the clutch path: everything
    neutral but the service brakes, asked for ``safe_stop_deceleration_m_s2``
    (on /brake/yaw_request) until the truck stands, and held there; the
    status tells the driver. The simulated truck ends its run once it stands
    on that request.

**Front faults**, each confirmed when it lasts its time:

- ``tracking_error``: :math:`|z_1|` of /steering/controller_state beyond
  ``tracking_error_max_m`` while the controller is not saturated, or beyond
  ``tracking_error_saturated_max_m`` while it is (saturated, the pump gives
  all it has and the error may be the setpoint outrunning it: a handwheel
  step at a 600 rev/min pump reaches 9 mm); ``fault_confirm_s`` and
  ``saturated_confirm_s``;
- ``pump_speed_low``: the DC pump's shaft below ``pump_speed_min_rpm`` (no
  flow, eq. 5.20), ``fault_confirm_s``;
- ``swash_plate_not_following``: the measured swash-plate angle against the
  angle a healthy plate would have reached, the command through the
  swash-plate loop (first order at ``swash_plate_bandwidth_rad_s``, its
  stroke rate at most ``swash_plate_rate_max_1_s``), low-passed at
  ``beta_residual_cutoff_rad_s``, beyond ``beta_error_max``,
  ``beta_confirm_s`` (a stuck plate or valve);
- ``piston_not_following_flow``: the measured piston motion that the pump's
  measured flow does not explain (:mod:`dcsteer_failsafe.flow_residual`,
  4.1-4.10) beyond what the model's uncertainty explains,
  ``flow_residual_confirm_s``: the position sensor stuck, drifting or
  jumping (not judged in ``CLUTCH``, whose bypass joins the chambers, nor on
  a castered front);
- ``charge_pressure_low``: below ``charge_pressure_min_pa``,
  ``charge_pressure_confirm_s`` (no swash-plate control, A.4);
- ``controller_holding``: the steering controller held its output (inputs
  missing, stale or not finite), ``controller_hold_confirm_s``;
- ``front_silent``: no controller state, valve command or pump state at all,
  ``controller_hold_confirm_s``.

Every condition is timed in whole control steps, so a confirmation time
means the same number of steps whenever it starts.

**Arming.** Nothing latches until every input (the controller state, the
pump state, the vehicle state) has come for ``arm_after_s`` in a row: while
a graph starts, or the node restarts, a silence is no lost front. A front
fault before that is ``DEGRADED``, "not armed yet"; from then on a fault
latches as below, even one present since the start.

**Latching.** A front fault confirmed while the truck moves loses the front,
and the mode stays at ``REAR_AXLE`` or beyond, because a front that failed
once is not trusted again on the move. At standstill (a fresh speed below
``standstill_speed_m_s``: key-on before the engine runs, a stall,
start-stop; a missing speed counts as moving) a front fault is only
``DEGRADED``, and a lost front is re-armed once the front has been healthy
there for ``rearm_after_s``. Among the fallbacks the mode follows what is
available, each change confirmed over ``fallback_confirm_s``: a rear axle
that drops out while the front is lost is not trusted again (before, it is
only ``DEGRADED``); a missing vehicle state or a low speed moves to
``CLUTCH`` and back once it is over; the filters hold the last value of each
vehicle signal meanwhile.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from dcsteer_common.limits import SteeringLimits
from dcsteer_common.spec import choice, flag, quantity
from dcsteer_control.guard import saturate
from dcsteer_failsafe.flow_residual import FlowReadings, FlowResidual, FlowResidualParameters
from dcsteer_failsafe.rear_steer import (
    CasteredRearSteerFeedforward,
    DesiredYawRate,
    LinearVehicleModel,
    RearSteerFeedforward,
    rate_limited,
)

#: Slack on a confirmation time, s: far below one control step, above the sum's round-off.
_TIME_SLACK_S = 1e-9


class Mode(enum.IntEnum):
    """The modes of FailSafeStatus, in order of severity (the values are the message's constants)."""

    NORMAL = 0
    DEGRADED = 1
    REAR_AXLE = 2
    CLUTCH = 3
    DIFFERENTIAL_BRAKING = 4
    SAFE_STOP = 5


#: The modes of a lost front.
FRONT_LOST_MODES = (Mode.REAR_AXLE, Mode.CLUTCH, Mode.DIFFERENTIAL_BRAKING, Mode.SAFE_STOP)

#: What /failsafe/status's ``active_faults`` can hold: the front faults (each confirmed over its time, above),
#: and the conditions that choose among the fallbacks (two of them reported while the front steers).
FRONT_FAULT_NAMES = frozenset({"front_silent", "tracking_error", "pump_speed_low", "swash_plate_not_following",
                               "piston_not_following_flow", "charge_pressure_low", "controller_holding"})
REPORTED_CONDITION_NAMES = frozenset({"rear_axle_unavailable", "vehicle_state_missing"})


@dataclass(frozen=True)
class SupervisorParameters:
    """Thresholds and gains of the supervisor (node key ``failsafe_supervisor``)."""

    vehicle: LinearVehicleModel
    flow: FlowResidualParameters
    tracking_error_max_m: float = quantity(1e-4, 0.1, "m", "|z_1| beyond this, not saturated, is a front fault")
    fault_confirm_s: float = quantity(0.0, 2.0, "s", "a tracking error or low pump speed this long loses the front")
    tracking_error_saturated_max_m: float = quantity(1e-4, 0.2, "m", "|z_1| beyond this, saturated: a front fault")
    saturated_confirm_s: float = quantity(0.0, 5.0, "s", "a saturated tracking error this long loses the front")
    pump_speed_min_rpm: float = quantity(0.0, 3000.0, "rev/min", "DC pump shaft speed below this is a front fault")
    swash_plate_bandwidth_rad_s: float = quantity(1.0, 1e4, "rad/s", "the swash-plate loop's bandwidth: a "
                                                  "healthy plate follows the command as a first order at it")
    swash_plate_rate_max_1_s: float = quantity(0.1, 1e3, "1/s", "the plate's fastest stroke, normalized angle "
                                               "per second")
    beta_error_max: float = quantity(0.01, 2.0, "1", "low-passed |beta a healthy plate reaches - measured beta| "
                                     "beyond this: fault")
    beta_residual_cutoff_rad_s: float = quantity(0.1, 100.0, "rad/s", "low-pass of the swash-plate residual")
    beta_confirm_s: float = quantity(0.0, 5.0, "s", "a swash plate not following this long loses the front")
    flow_residual_confirm_s: float = quantity(0.0, 5.0, "s", "a piston not following the flow this long loses "
                                              "the front")
    charge_pressure_min_pa: float = quantity(0.0, 1e7, "Pa", "charge pressure (absolute) below this is a front fault")
    charge_pressure_confirm_s: float = quantity(0.0, 5.0, "s", "a low charge pressure this long loses the front")
    controller_hold_confirm_s: float = quantity(0.0, 5.0, "s", "the controller holding this long loses the front")
    arm_after_s: float = quantity(0.0, 10.0, "s", "a front fault latches only after every input came this long")
    standstill_speed_m_s: float = quantity(0.0, 5.0, "m/s", "below: a front fault does not latch, a lost one re-arms")
    rearm_after_s: float = quantity(0.0, 60.0, "s", "at standstill, a front healthy this long is trusted again")
    fallback_confirm_s: float = quantity(0.0, 2.0, "s", "rear axle out, no vehicle state, too slow: for this long")
    rear_axle_speed_min_m_s: float = quantity(0.0, 10.0, "m/s", "below this the rear axle does not steer")
    yaw_rate_gain_s: float = quantity(0.0, 5.0, "s", "|k_yr| of eq. 6.26: rear wheel rad per rad/s of yaw error")
    caster_pressure_max_pa: float = quantity(0.0, 1e7, "Pa", "a lost front with both cylinder chambers below "
                                             "this (absolute) is castered")
    castered_front_filter: str = choice(("locked", "castered"), "the rear's feedforward for a castered front: "
                                        "locked: 6.16 of the shortfall; castered: 6.24 of the command")
    clutch_installed: bool = flag("true: the mechanical steering gear and its clutch are fitted (section 6.1)")
    yaw_moment_gain_1_s: float = quantity(0.0, 50.0, "1/s", "differential braking: I_v times this per rad/s of error")
    differential_braking_max_s: float = quantity(0.0, 120.0, "s", "longest differential braking before SAFE_STOP")
    safe_stop_deceleration_m_s2: float = quantity(0.0, 10.0, "m/s^2", "SAFE_STOP: deceleration asked of the "
                                                  "service brakes while the truck moves and stands (at most "
                                                  "limits.deceleration_max_m_s2)")


@dataclass(frozen=True)
class SupervisorInputs:
    """One step's view of the truck; NaN (or False) for what is missing or stale."""

    tracking_error_m: float  # /steering/controller_state
    controller_inputs_valid: bool  # /steering/controller_state
    controller_saturated: bool  # /steering/controller_state
    beta_command: float  # /steering/controller_state
    valve_voltage_v: float  # /pump/valve_command: the swash-plate controller speaks
    beta_measured: float  # /pump/state
    pump_speed_rpm: float  # /pump/state
    charge_pressure_pa: float  # /pump/state
    driver_wheel_angle_rad: float  # /steering/setpoint: the front wheel angle the driver asks for
    speed_m_s: float  # /vehicle/state
    yaw_rate_rad_s: float  # /vehicle/state
    front_wheel_angle_rad: float  # /vehicle/state: what the front delivers
    rear_axle_available: bool  # /rear_axle/state
    piston_position_m: float  # /actuator/state
    pressure_a_pa: float  # /actuator/state
    pressure_b_pa: float  # /actuator/state
    actuator_stamp_s: float = math.nan  # /actuator/state's header stamp (NaN: none)

    @property
    def chamber_pressure_max_pa(self) -> float:
        """The higher of the steering cylinder's two chamber pressures (NaN if either is missing)."""
        return math.nan if math.isnan(self.pressure_a_pa + self.pressure_b_pa) else max(self.pressure_a_pa,
                                                                                         self.pressure_b_pa)

    @classmethod
    def from_messages(cls, messages: Mapping[str, Any], input_age_s: float = 0.0) -> SupervisorInputs:
        """From the messages (or objects with their fields) of the seven inputs, by the names of
        FailSafeSupervisorNode's streams: controller_state, valve, pump, setpoint, vehicle, rear_axle, actuator;
        NaN or False for a None. ``input_age_s`` (every core's ``from_messages`` takes it, so the ROS-free loop
        calls them alike) is not used: the supervisor judges silence by its timers."""
        nan = math.nan
        state, valve, pump = messages["controller_state"], messages["valve"], messages["pump"]
        setpoint, vehicle, rear_axle = messages["setpoint"], messages["vehicle"], messages["rear_axle"]
        actuator = messages["actuator"]
        return cls(
            tracking_error_m=state.tracking_error_m if state else nan,
            controller_inputs_valid=bool(state.inputs_valid) if state else False,
            controller_saturated=bool(state.saturated) if state else False,
            beta_command=state.beta_command if state else nan,
            valve_voltage_v=valve.voltage_v if valve else nan,
            beta_measured=pump.beta if pump else nan,
            pump_speed_rpm=pump.shaft_speed_rpm if pump else nan,
            charge_pressure_pa=pump.charge_pressure_pa if pump else nan,
            driver_wheel_angle_rad=setpoint.road_wheel_angle_rad if setpoint else nan,
            speed_m_s=vehicle.speed_m_s if vehicle else nan,
            yaw_rate_rad_s=vehicle.yaw_rate_rad_s if vehicle else nan,
            front_wheel_angle_rad=vehicle.front_wheel_angle_rad if vehicle else nan,
            rear_axle_available=bool(rear_axle.available) if rear_axle else False,
            piston_position_m=actuator.position_m if actuator else nan,
            pressure_a_pa=actuator.pressure_a_pa if actuator else nan,
            pressure_b_pa=actuator.pressure_b_pa if actuator else nan,
            actuator_stamp_s=_stamp_s(actuator),
        )


def _stamp_s(message: Any) -> float:
    """A message's header stamp, s; NaN for none (the ROS-free loop's messages carry no header)."""
    header = getattr(message, "header", None)
    return header.stamp.sec + header.stamp.nanosec * 1e-9 if header is not None else math.nan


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
    deceleration_m_s2: float  # of the service brakes (SAFE_STOP), else 0
    front_castered: bool  # the lost front pivots freely (both chambers vented)
    flow_residual_m: float  # the piston motion the pump's flow does not explain (flow_residual)
    flow_threshold_m: float  # what the model's uncertainty explains of it


class _Timers:
    """How long each named condition has been present, s, summed over whole steps."""

    def __init__(self) -> None:
        self.since: dict[str, float] = {}

    def update(self, present: Mapping[str, float], dt_s: float) -> list[str]:
        """Advance by ``dt_s`` with ``present`` (name: its confirmation time); the confirmed names."""
        self.since = {name: self.since.get(name, 0.0) + dt_s for name in present}
        return sorted(n for n, hold_s in present.items() if self.since[n] >= hold_s - _TIME_SLACK_S)


class FailSafeSupervisor:
    """Mode logic and the commands of each mode; ``reset()`` and ``update(inputs, dt)`` every control step.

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
        self._castered_feedforward = CasteredRearSteerFeedforward(parameters.vehicle)
        self._flow_residual = FlowResidual(parameters.flow)
        self.reset()

    def reset(self) -> None:
        """NORMAL, no fault seen, the rear axle straight."""
        self._desired.reset()
        self._feedforward.reset()
        self._castered_feedforward.reset()
        self._flow_residual.reset()
        self._mode = Mode.NORMAL
        self._reason = "no fault"
        self._front_lost = False
        self._armed = False
        self._heard_s = 0.0
        self._rear_failed = False
        self._braking_used_s = 0.0
        self._front_timers = _Timers()
        self._fallback_timers = _Timers()
        self._healthy_s = 0.0
        self._beta_residual = 0.0
        self._beta_expected = 0.0
        self._rear_angle_rad = 0.0
        self._front_castered = False
        # The last vehicle state seen: speed, yaw rate, front wheel angle (NaN: never seen).
        self._vehicle = (math.nan, math.nan, math.nan)

    @property
    def mode(self) -> Mode:
        """The current mode."""
        return self._mode

    def _front_faults(self, inputs: SupervisorInputs, dt_s: float) -> dict[str, float]:
        """Each front fault present now and how long it must last to be confirmed, s."""
        p = self._p
        if math.isfinite(inputs.beta_command):
            # Where a healthy plate would be: the command through the loop's first order and its stroke rate.
            rate, _ = saturate(p.swash_plate_bandwidth_rad_s * (inputs.beta_command - self._beta_expected),
                               p.swash_plate_rate_max_1_s)
            self._beta_expected += rate * dt_s
        beta_difference = self._beta_expected - inputs.beta_measured
        if math.isfinite(beta_difference):
            self._beta_residual += (1.0 - math.exp(-p.beta_residual_cutoff_rad_s * dt_s)) * (
                beta_difference - self._beta_residual)
        if self._mode is Mode.CLUTCH or self._front_castered:
            # The clutch's bypass joins the chambers, burst hoses vent them: the piston is not the pump's.
            self._flow_residual.reset()
        else:
            self._flow_residual.update(FlowReadings(inputs.piston_position_m, inputs.beta_measured,
                                                    inputs.pump_speed_rpm, inputs.pressure_a_pa, inputs.pressure_b_pa,
                                                    inputs.charge_pressure_pa, inputs.actuator_stamp_s), dt_s)
        present: dict[str, float] = {}
        if not (math.isfinite(inputs.tracking_error_m) and math.isfinite(inputs.valve_voltage_v)
                and math.isfinite(inputs.pump_speed_rpm)):
            present["front_silent"] = p.controller_hold_confirm_s
        error = abs(inputs.tracking_error_m)
        if inputs.controller_saturated and error > p.tracking_error_saturated_max_m:
            present["tracking_error"] = p.saturated_confirm_s
        elif not inputs.controller_saturated and error > p.tracking_error_max_m:
            present["tracking_error"] = p.fault_confirm_s
        if inputs.pump_speed_rpm < p.pump_speed_min_rpm:
            present["pump_speed_low"] = p.fault_confirm_s
        if abs(self._beta_residual) > p.beta_error_max:
            present["swash_plate_not_following"] = p.beta_confirm_s
        if self._flow_residual.exceeded:
            present["piston_not_following_flow"] = p.flow_residual_confirm_s
        if inputs.charge_pressure_pa < p.charge_pressure_min_pa:
            present["charge_pressure_low"] = p.charge_pressure_confirm_s
        if not inputs.controller_inputs_valid:
            present["controller_holding"] = p.controller_hold_confirm_s
        return present

    def _fallback(self, confirmed: list[str], at_standstill: bool) -> tuple[Mode, str]:
        """The least severe mode a lost front can use now, and why."""
        p = self._p
        if self._rear_failed:
            why = "rear axle failed"
        elif "vehicle_state_missing" in confirmed:
            why = "no vehicle state"
        elif "too_slow" in confirmed:
            why = f"below {p.rear_axle_speed_min_m_s:g} m/s"
        else:
            return Mode.REAR_AXLE, "rear axle steers"
        if p.clutch_installed:
            return Mode.CLUTCH, f"{why}: mechanical steering through the clutch"
        if at_standstill:
            return Mode.SAFE_STOP, f"{why}, no clutch, standing: stay stopped"
        if "vehicle_state_missing" not in confirmed and self._braking_used_s < p.differential_braking_max_s:
            return Mode.DIFFERENTIAL_BRAKING, f"{why}, no clutch: differential braking"
        return Mode.SAFE_STOP, f"{why}, no clutch, no differential braking: stop"

    @staticmethod
    def output_messages(inputs: SupervisorInputs, out: SupervisorOutput) -> dict[str, dict[str, Any]]:
        """The fields of the node's output messages of one step, by topic (the node sends the commands every
        vehicle period and the status when it changes)."""
        return {
            "rear_axle/command": {"angle_rad": out.rear_angle_rad, "feedforward_rad": out.rear_feedforward_rad,
                                  "feedback_rad": out.rear_feedback_rad, "active": out.rear_active},
            "clutch/command": {"engaged": out.clutch_engaged},
            "brake/yaw_request": {"yaw_moment_nm": out.yaw_moment_nm, "active": out.yaw_moment_active,
                                  "deceleration_m_s2": out.deceleration_m_s2},
            "failsafe/status": {"mode": int(out.mode), "mode_name": out.mode.name,
                                "active_faults": list(out.active_faults), "reason": out.reason,
                                "front_castered": out.front_castered},
        }

    @property
    def armed(self) -> bool:
        """Whether every input has come for ``arm_after_s`` in a row (from then on a front fault latches)."""
        return self._armed

    def update(self, inputs: SupervisorInputs, dt_s: float) -> SupervisorOutput:
        """One control step of ``dt_s`` seconds: the mode, then its commands."""
        if not (math.isfinite(dt_s) and dt_s > 0.0):
            raise ValueError(f"failsafe: time step dt_s = {dt_s} s must be finite and > 0")
        p = self._p
        # The filters hold the last finite value of each vehicle signal; standstill needs a fresh speed.
        self._vehicle = tuple(  # type: ignore[assignment]
            new if math.isfinite(new) else old
            for new, old in zip((inputs.speed_m_s, inputs.yaw_rate_rad_s, inputs.front_wheel_angle_rad),
                                self._vehicle, strict=True)
        )
        vehicle_now = math.isfinite(inputs.speed_m_s) and math.isfinite(inputs.yaw_rate_rad_s)
        # A missing speed counts as moving, so a fault latches (the cautious side).
        at_standstill = math.isfinite(inputs.speed_m_s) and inputs.speed_m_s < p.standstill_speed_m_s

        present = self._front_faults(inputs, dt_s)
        confirmed = self._front_timers.update(present, dt_s)
        # Re-arming counts healthy time at standstill only; arming, the time every input has come.
        self._healthy_s = self._healthy_s + dt_s if not present and at_standstill else 0.0
        heard = vehicle_now and math.isfinite(inputs.tracking_error_m) and math.isfinite(inputs.pump_speed_rpm)
        self._heard_s = self._heard_s + dt_s if heard else 0.0
        self._armed = self._armed or self._heard_s >= p.arm_after_s - _TIME_SLACK_S
        conditions: dict[str, float] = {}
        if not inputs.rear_axle_available:
            conditions["rear_axle_unavailable"] = p.fallback_confirm_s
        if not vehicle_now:
            conditions["vehicle_state_missing"] = p.fallback_confirm_s
        if math.isfinite(inputs.speed_m_s) and inputs.speed_m_s < p.rear_axle_speed_min_m_s:
            conditions["too_slow"] = p.fallback_confirm_s
        if inputs.chamber_pressure_max_pa < p.caster_pressure_max_pa:
            conditions["chambers_vented"] = p.fallback_confirm_s
        fallback_confirmed = self._fallback_timers.update(conditions, dt_s)
        notes = tuple(n for n in sorted(REPORTED_CONDITION_NAMES) if n in conditions)
        active = tuple(sorted(present)) + notes

        if self._front_lost and at_standstill and self._healthy_s >= p.rearm_after_s - _TIME_SLACK_S:
            self._front_lost, self._rear_failed, self._braking_used_s = False, False, 0.0
            self._front_castered = False
        if not self._front_lost and confirmed and self._armed and not at_standstill:
            self._front_lost = True
            self._reason = f"front lost ({', '.join(confirmed)})"
        if self._front_lost and "chambers_vented" in fallback_confirmed and not self._front_castered:
            self._front_castered = True  # latched with the lost front: a burst hose does not mend on the move
            self._reason += f"; front castered (chambers at {inputs.chamber_pressure_max_pa / 1e5:.1f} bar or less)"
        if self._front_lost:
            if "rear_axle_unavailable" in fallback_confirmed:
                self._rear_failed = True  # a rear axle that drops out once the front is lost is not trusted again
            self._mode, why = self._fallback(fallback_confirmed, at_standstill)
            reason = f"{self._reason}: {why}"
        elif active:
            where = (" at standstill" if at_standstill else "") + ("" if self._armed else " (not armed yet)")
            self._mode, reason = Mode.DEGRADED, ", ".join(active) + where
        else:
            self._mode, reason = Mode.NORMAL, "no fault"
        if self._mode is Mode.DIFFERENTIAL_BRAKING:
            self._braking_used_s += dt_s
        return self._commands(inputs, dt_s, active, reason)

    def _commands(
        self, inputs: SupervisorInputs, dt_s: float, active: tuple[str, ...], reason: str
    ) -> SupervisorOutput:
        p, limits, mode = self._p, self._limits, self._mode
        speed, yaw_rate, front = (v if math.isfinite(v) else 0.0 for v in self._vehicle)
        command = inputs.driver_wheel_angle_rad if math.isfinite(inputs.driver_wheel_angle_rad) else 0.0
        # The filters run in every mode, so they are settled on the driver's command when the rear takes over.
        desired_yaw = self._desired.update(command, speed, dt_s)
        # By superposition in (6.7), the rear supplies what the front does not: (6.16) of delta_c - delta_1,
        # which is (6.16) itself with the front held straight.
        shortfall = command - front
        locked_feedforward = self._feedforward.update(shortfall, speed, dt_s)
        # A castered front makes no side force: (6.24) of the whole command.
        castered_feedforward = self._castered_feedforward.update(command, speed, dt_s)
        castered = self._front_castered and p.castered_front_filter == "castered"
        feedforward = castered_feedforward if castered else locked_feedforward
        yaw_error = desired_yaw - yaw_rate
        gains = p.vehicle.steady_yaw_gains(speed)
        # k_yr of (6.26) takes the sign of the rear axle's steady yaw gain, so the feedback is negative.
        feedback = math.copysign(p.yaw_rate_gain_s, gains[1]) * yaw_error

        rear_active = mode is Mode.REAR_AXLE
        target = feedforward + feedback if rear_active else 0.0
        target, angle_cut = saturate(target, limits.rear_wheel_angle_max_rad)
        self._rear_angle_rad, rate_cut = rate_limited(
            target, self._rear_angle_rad, limits.rear_wheel_rate_max_rad_s, dt_s
        )

        braking = mode is Mode.DIFFERENTIAL_BRAKING
        moment = 0.0
        if braking:
            # The steady moment that yaws as the front's shortfall would (6.7 at s = 0), plus feedback.
            moment_feedforward = gains[0] * shortfall / gains[2]
            moment, _ = saturate(
                moment_feedforward + p.yaw_moment_gain_1_s * p.vehicle.yaw_inertia_kg_m2 * yaw_error,
                limits.yaw_moment_max_nm,
            )
        return SupervisorOutput(
            mode=mode,
            active_faults=active,
            reason=reason,
            rear_angle_rad=self._rear_angle_rad,
            rear_feedforward_rad=feedforward if rear_active else 0.0,
            rear_feedback_rad=feedback if rear_active else 0.0,
            rear_active=rear_active,
            rear_saturated=angle_cut or rate_cut,
            clutch_engaged=mode is Mode.CLUTCH,
            yaw_moment_nm=moment,
            yaw_moment_active=braking,
            desired_yaw_rate_rad_s=desired_yaw,
            deceleration_m_s2=min(p.safe_stop_deceleration_m_s2, limits.deceleration_max_m_s2)
            if mode is Mode.SAFE_STOP else 0.0,
            front_castered=self._front_castered,
            flow_residual_m=self._flow_residual.residual_m,
            flow_threshold_m=self._flow_residual.threshold_m,
        )

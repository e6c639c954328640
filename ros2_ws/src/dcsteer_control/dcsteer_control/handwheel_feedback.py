r"""Handwheel feedback: the piston setpoint from the handwheel, and the synthetic steering feel.

Kinematics (eq. 4.14): the road wheel angle :math:`\delta_w = \theta_{hw}/i(v)` for a
speed-scheduled steering ratio :math:`i(v)` (handwheel angle over road wheel
angle); the rotary output :math:`\theta = R_{link}\delta_w` of a single-rack
actuator; the piston :math:`x = r\theta = r R_{link}\delta_w` (pitch radius
:math:`r`). A linear cylinder has no rotary output; its :math:`r R_{link}` is
the steering arm, piston travel per road wheel radian.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from dcsteer_common.limits import SteeringLimits
from dcsteer_common.spec import ParameterError, flag, quantity
from dcsteer_control.filters import LowPassFilter, SetpointShaper
from dcsteer_control.guard import InputFault, LastSafeOutput, all_finite, input_fault, saturate


@dataclass(frozen=True)
class SpeedSchedule:
    """Vehicle speeds between which ratio and feel blend from parking to highway values."""

    speed_parking_m_s: float = quantity(0.0, 20.0, "m/s", "at and below: parking ratio and feel")
    speed_highway_m_s: float = quantity(1.0, 50.0, "m/s", "at and above: highway ratio and feel")

    def weight(self, speed_m_s: float) -> float:
        """0 when parking, 1 at highway speed, linear between: non-decreasing in speed."""
        span = self.speed_highway_m_s - self.speed_parking_m_s
        return min(1.0, max(0.0, (speed_m_s - self.speed_parking_m_s) / span))


@dataclass(frozen=True)
class LinkageParameters:
    """From road wheel angle to piston travel and rotary output angle (eq. 4.14)."""

    rotary_output: bool = flag("true for a single-rack actuator with a rotary output shaft")
    pitch_radius_m: float = quantity(0.005, 1.0, "m", "r: piston travel per radian of output (steering arm if linear)")
    linkage_ratio: float = quantity(0.2, 5.0, "1", "R_link: output angle over road wheel angle, eq. 4.14")


@dataclass(frozen=True)
class FeelParameters:
    """The synthetic steering feel for the tactile device (section 7.2.6)."""

    stiffness_parking_nm_rad: float = quantity(0.0, 50.0, "N m/rad", "centring torque per handwheel radian, parking")
    stiffness_highway_nm_rad: float = quantity(0.0, 50.0, "N m/rad", "centring torque per handwheel radian, highway")
    damping_parking_nm_s_rad: float = quantity(0.0, 10.0, "N m s/rad", "damping torque per handwheel rad/s, parking")
    damping_highway_nm_s_rad: float = quantity(0.0, 10.0, "N m s/rad", "damping torque per handwheel rad/s, highway")
    friction_nm: float = quantity(0.0, 5.0, "N m", "Coulomb friction felt at the rim")
    friction_rate_rad_s: float = quantity(0.001, 10.0, "rad/s", "handwheel rate over which friction builds (tanh)")
    end_stop_stiffness_nm_rad: float = quantity(0.0, 1000.0, "N m/rad", "torque per radian beyond the end of travel")
    road_feel_gain_nm_mpa: float = quantity(0.0, 5.0, "N m/MPa", "feel torque per MPa of p_B - p_A")
    road_feel_max_nm: float = quantity(0.0, 20.0, "N m", "largest road-feel share of the torque")
    road_feel_cutoff_rad_s: float = quantity(0.1, 1000.0, "rad/s", "low-pass on the pressure difference")


@dataclass(frozen=True)
class HandwheelFeedbackParameters:
    """Everything the handwheel feedback node reads (node key ``handwheel_feedback``)."""

    schedule: SpeedSchedule
    linkage: LinkageParameters
    feel: FeelParameters
    steering_ratio_parking: float = quantity(5.0, 40.0, "1", "handwheel over road wheel angle when parking")
    steering_ratio_highway: float = quantity(5.0, 40.0, "1", "handwheel over road wheel angle at highway speed")
    acceleration_max_m_s2: float = quantity(0.01, 100.0, "m/s^2", "piston acceleration the swash plate can deliver")
    speed_filter_cutoff_rad_s: float = quantity(0.01, 100.0, "rad/s", "low-pass on the vehicle speed for the schedule")

    def __post_init__(self) -> None:
        if not self.schedule.speed_parking_m_s < self.schedule.speed_highway_m_s:
            raise ParameterError(
                f"schedule.speed_parking_m_s = {self.schedule.speed_parking_m_s:g} must be below "
                f"schedule.speed_highway_m_s = {self.schedule.speed_highway_m_s:g}"
            )
        if self.steering_ratio_highway < self.steering_ratio_parking:
            raise ParameterError(
                f"steering_ratio_highway = {self.steering_ratio_highway:g} must be at least "
                f"steering_ratio_parking = {self.steering_ratio_parking:g} (fewer turns lock to lock when parking)"
            )
        if self.feel.stiffness_highway_nm_rad < self.feel.stiffness_parking_nm_rad:
            raise ParameterError(
                f"feel.stiffness_highway_nm_rad = {self.feel.stiffness_highway_nm_rad:g} must be at least "
                f"feel.stiffness_parking_nm_rad = {self.feel.stiffness_parking_nm_rad:g} (firmer at speed)"
            )

    def steering_ratio(self, speed_m_s: float) -> float:
        """The ratio in use at ``speed_m_s``: non-decreasing in speed."""
        w = self.schedule.weight(speed_m_s)
        return self.steering_ratio_parking + w * (self.steering_ratio_highway - self.steering_ratio_parking)


@dataclass(frozen=True)
class HandwheelInputs:
    """One step's handwheel, vehicle and cylinder pressure measurements."""

    handwheel_angle_rad: float
    handwheel_rate_rad_s: float
    handwheel_torque_nm: float  # checked only: the device closes its own torque loop (section 7.2.6)
    vehicle_speed_m_s: float
    front_wheel_angle_rad: float  # where the first setpoint starts, so it too respects the rate limit
    pressure_a_pa: float
    pressure_b_pa: float
    input_age_s: float

    @classmethod
    def from_messages(cls, messages: Mapping[str, Any], input_age_s: float) -> HandwheelInputs:
        """From the messages (or objects with their fields) of the node's inputs by their names in
        dcsteer_common.streams.NODE_STREAMS: handwheel, actuator, vehicle; NaN for a None."""
        handwheel, actuator, vehicle = messages["handwheel"], messages["actuator"], messages["vehicle"]
        return cls(
            handwheel_angle_rad=handwheel.angle_rad if handwheel else math.nan,
            handwheel_rate_rad_s=handwheel.rate_rad_s if handwheel else math.nan,
            handwheel_torque_nm=handwheel.torque_nm if handwheel else math.nan,
            vehicle_speed_m_s=vehicle.speed_m_s if vehicle else math.nan,
            front_wheel_angle_rad=actuator.road_wheel_angle_rad if actuator else math.nan,
            pressure_a_pa=actuator.pressure_a_pa if actuator else math.nan,
            pressure_b_pa=actuator.pressure_b_pa if actuator else math.nan,
            input_age_s=input_age_s,
        )


@dataclass(frozen=True)
class HandwheelOutput:
    """/steering/setpoint and /handwheel/torque_command of one step."""

    position_m: float
    velocity_m_s: float
    output_angle_rad: float
    road_wheel_angle_rad: float
    steering_ratio: float
    limited: bool  # the stroke, or the rate or acceleration the pump delivers, cut the request
    feel_torque_nm: float
    torque_saturated: bool
    inputs_valid: bool
    fault: InputFault
    held_count: int
    speed_missing: bool = False  # no vehicle speed this step: the schedule ran on the last one


#: Inputs the setpoint does without: the speed (the schedule holds the last one) and the pressures (road feel).
OPTIONAL_INPUTS = ("vehicle_speed_m_s", "pressure_a_pa", "pressure_b_pa")
#: Inputs taken from each stream (NODE_STREAMS names) the setpoint needs: their age decides whether to hold.
REQUIRED_STREAMS = ("handwheel", "actuator")


class HandwheelFeedback:
    r"""Speed-scheduled setpoint with stroke and rate limits, and the feel torque.

    Setpoint:

    .. math::

        i(v) &= i_p + w(v)(i_h - i_p), \quad
            w(v) = \operatorname{sat}_{[0,1]}\frac{v - v_p}{v_h - v_p} \\
        x_{req} &= \operatorname{sat}_{x_{max}}\!\left(r R_{link}\frac{\theta_{hw}}{i(v)}\right), \quad
            x_{max} = r R_{link}\min\left(\delta_{max}, \frac{x_{lim}}{r R_{link}}\right) \\
        (x_k, \dot x_k) &= \mathrm{shape}_{\dot x_{max}, a_{max}, x_{max}}
            \left(x_{req}, \dot x_{req}\right), \quad
            \dot x_{req} = r R_{link}\frac{\dot\theta_{hw}}{i(v)} \ (0 \text{ at the stroke})

    with :math:`x_{lim}` the stroke, :math:`\delta_{max}` the road wheel limit and
    :math:`\dot x_{max}` the piston rate the pump delivers (appendix A:
    2 handwheel rev/s at the worm lead), all from :class:`SteeringLimits`, and
    :math:`\mathrm{shape}` the :class:`~dcsteer_control.filters.SetpointShaper`:
    the setpoint follows the request exactly where it can and otherwise with
    :math:`|\dot x| \le \dot x_{max}`, :math:`|\ddot x| \le a_{max}`, braking into
    the stroke. :math:`a_{max}` is what the swash plate can deliver: a request
    whose velocity jumps (the corner of the dry park's triangle, the stroke,
    the end of a rate limit) would otherwise ask for a step of :math:`\beta`
    the swash plate slews through in tens of milliseconds (its rate limit,
    :attr:`SwashPlateParameters.beta_rate_max_1_s`), an error of millimetres
    that no position law can avoid. The desired velocity is the setpoint's
    own derivative, so the feedforward :math:`\dot x_{1,d}` of the steering
    laws is consistent with :math:`x_{1,d}`.

    The speed :math:`v` of the schedule is the measured vehicle speed through a
    first-order low-pass (:math:`\omega_v`): the wheel-speed reading is noisy
    and held for 100 ms (J1939 CCVS), and every jump of :math:`v` steps the
    ratio and with it the setpoint, a position step with no velocity, which
    the steering law sees as tracking error.

    Feel torque (applied to the rim, positive counter-clockwise):

    .. math::

        T = \operatorname{sat}_{T_{max}}\Big(&-K(v)\theta_{hw} - c(v)\dot\theta_{hw}
             - T_f\tanh(\dot\theta_{hw}/\omega_f) \\
             &- k_e\,\mathrm{sign}(\theta_{hw})\max(0, |\theta_{hw}| - i(v)\,x_{max}/(r R_{link}))
             - \operatorname{sat}_{T_{r}}(g_r\,\mathrm{LP}(p_B - p_A))\Big)

    :math:`K` and :math:`c` blend with the same :math:`w(v)`: light when
    parking, firmer and centred at speed. The end of travel is where the
    setpoint reaches the stroke at the current ratio. :math:`p_B - p_A` is
    what holds the piston against the load (eq. 4.16), so the driver feels
    the aligning moment and the dry-park effort through it.

    Bad handwheel or actuator inputs hold the last setpoint with zero
    velocity and zero feel torque (position 0 if none yet), flagged. A
    missing vehicle speed does not: the schedule runs on the last filtered
    speed (the highway ratio, the slowest, if none came yet) and says so
    (``speed_missing``), and missing pressures only drop the road feel, so
    the driver keeps steering when the wheel-speed signal is lost.

    Parameters
    ----------
    parameters : HandwheelFeedbackParameters
    limits : SteeringLimits
    """

    def __init__(self, parameters: HandwheelFeedbackParameters, limits: SteeringLimits) -> None:
        self._p = parameters
        self._limits = limits
        self._travel_per_rad_m = parameters.linkage.pitch_radius_m * parameters.linkage.linkage_ratio
        wheel_max_rad = min(limits.road_wheel_angle_max_rad, limits.piston_position_max_m / self._travel_per_rad_m)
        self._position_max_m = wheel_max_rad * self._travel_per_rad_m
        self._wheel_max_rad = wheel_max_rad
        self._pressure_filter = LowPassFilter(parameters.feel.road_feel_cutoff_rad_s)
        self._speed_filter = LowPassFilter(parameters.speed_filter_cutoff_rad_s)
        self._shaper = SetpointShaper(
            limits.piston_velocity_max_m_s, parameters.acceleration_max_m_s2, self._position_max_m
        )
        fallback = HandwheelOutput(
            0.0, 0.0, 0.0, 0.0, parameters.steering_ratio_parking, False, 0.0, False, False, InputFault.NONE, 0
        )
        self._last = LastSafeOutput(fallback)

    @property
    def position_max_m(self) -> float:
        """Largest setpoint magnitude: the stroke or the road wheel limit, whichever is nearer."""
        return self._position_max_m

    def reset(self) -> None:
        """Forget the previous setpoint, the speed and pressure filters and the held output."""
        self._shaper.reset()
        self._pressure_filter.reset()
        self._speed_filter.reset()
        self._last.reset()

    @staticmethod
    def output_messages(inputs: HandwheelInputs, out: HandwheelOutput) -> dict[str, dict[str, Any]]:
        """The fields of the node's output messages of one step, by topic (the node publishes them, the
        ROS-free loop hands them on)."""
        return {
            "steering/setpoint": {
                "position_m": out.position_m, "velocity_m_s": out.velocity_m_s,
                "output_angle_rad": out.output_angle_rad, "road_wheel_angle_rad": out.road_wheel_angle_rad,
                "steering_ratio": out.steering_ratio, "limited": out.limited,
            },
            "handwheel/torque_command": {"torque_nm": out.feel_torque_nm, "saturated": out.torque_saturated},
        }

    def update(self, inputs: HandwheelInputs, dt_s: float) -> HandwheelOutput:
        """One step of ``dt_s`` seconds."""
        fault = input_fault(inputs, self._limits.input_timeout_s, dt_s, OPTIONAL_INPUTS)
        if fault is not InputFault.NONE:
            return self._last.hold(fault)
        speed_missing = not math.isfinite(inputs.vehicle_speed_m_s)
        if not speed_missing:
            speed_m_s = self._speed_filter.update(inputs.vehicle_speed_m_s, dt_s)
        else:
            held = self._speed_filter.value
            speed_m_s = held if held is not None else self._p.schedule.speed_highway_m_s
        ratio = self._p.steering_ratio(speed_m_s)
        requested, stroke_limited = saturate(
            self._travel_per_rad_m * inputs.handwheel_angle_rad / ratio, self._position_max_m
        )
        if not self._shaper.started:
            self._shaper.start(self._travel_per_rad_m * inputs.front_wheel_angle_rad)
        requested_rate = 0.0 if stroke_limited else self._travel_per_rad_m * inputs.handwheel_rate_rad_s / ratio
        shaped = self._shaper.update(requested, requested_rate, dt_s)
        position, velocity = shaped.position, shaped.velocity
        wheel_rad = position / self._travel_per_rad_m
        torque, torque_saturated = saturate(
            self._feel_torque(inputs, speed_m_s, ratio, dt_s), self._limits.handwheel_torque_max_nm
        )
        output = HandwheelOutput(
            position_m=position,
            velocity_m_s=velocity,
            output_angle_rad=self._p.linkage.linkage_ratio * wheel_rad if self._p.linkage.rotary_output else 0.0,
            road_wheel_angle_rad=wheel_rad,
            steering_ratio=ratio,
            limited=stroke_limited or shaped.limited,
            feel_torque_nm=torque,
            torque_saturated=torque_saturated,
            inputs_valid=True,
            fault=InputFault.NONE,
            held_count=self._last.held_count,
            speed_missing=speed_missing,
        )
        if not all_finite(output):
            return self._last.hold(InputFault.OUTPUT_NOT_FINITE)
        self._last.remember(output, velocity_m_s=0.0, feel_torque_nm=0.0, torque_saturated=False)
        return output

    def _feel_torque(self, inputs: HandwheelInputs, speed_m_s: float, ratio: float, dt_s: float) -> float:
        feel = self._p.feel
        w = self._p.schedule.weight(speed_m_s)
        stiffness = feel.stiffness_parking_nm_rad + w * (feel.stiffness_highway_nm_rad - feel.stiffness_parking_nm_rad)
        damping = feel.damping_parking_nm_s_rad + w * (feel.damping_highway_nm_s_rad - feel.damping_parking_nm_s_rad)
        angle, rate = inputs.handwheel_angle_rad, inputs.handwheel_rate_rad_s
        end_angle = ratio * self._wheel_max_rad
        beyond_end = math.copysign(max(0.0, abs(angle) - end_angle), angle)
        load_pa = inputs.pressure_b_pa - inputs.pressure_a_pa
        road_nm = 0.0  # no pressure reading, no road feel
        if math.isfinite(load_pa):
            pressure_mpa = self._pressure_filter.update(load_pa * 1e-6, dt_s)
            road_nm, _ = saturate(feel.road_feel_gain_nm_mpa * pressure_mpa, feel.road_feel_max_nm)
        return (
            -stiffness * angle
            - damping * rate
            - feel.friction_nm * math.tanh(rate / feel.friction_rate_rad_s)
            - feel.end_stop_stiffness_nm_rad * beyond_end
            - road_nm
        )

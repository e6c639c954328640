r"""ROS-free closed loop: the real control cores on the real plant core, in lockstep at 1 kHz.

:func:`run_closed_loop` computes, step by step, what the graph computes in
lockstep mode (``graph_lockstep.yaml``), from the graph's own description
(:mod:`dcsteer_common.streams`) rather than a copy of it. At step :math:`k`:

1. the plant's readings of step :math:`k` on the sensor topics due at
   :math:`k` (the vehicle's every ``graph.vehicle_period_steps``), field by
   field as the plant node publishes them (:mod:`dcsteer_plant.truck_io`);
2. each node's core in :func:`dcsteer_common.streams.step_order` (handwheel
   feedback, steering controller, swash-plate controller, fail-safe
   supervisor), from its inputs by the names of ``NODE_STREAMS`` (the
   newest message of each topic: a slow stream's is that of step
   :math:`k - k \bmod N_{veh}`, the lockstep alignment of
   :mod:`dcsteer_common.lockstep`), through the core's own
   ``from_messages`` and ``output_messages`` as the node does, with
   ``input_age_s = 0`` as in lockstep; an output reaches the others at the
   steps its stream is due at (the supervisor's commands every vehicle
   period);
3. ``truck.step`` with the commands the truck applies at :math:`k` (those
   stamped :math:`k`, the supervisor's stamped a vehicle period earlier:
   ``Stream.applied_late_steps``), as the plant node applies them
   (:data:`dcsteer_plant.truck_io.APPLY`); the others are held. A front the
   supervisor has declared lost gets the parked valve, as the plant node and
   the CAN bridge give it (:mod:`dcsteer_plant.front_silence`).

A new field of a message, or a new node in ``NODE_STREAMS`` with its core
here, is one edit. The robustness runs perturb the plant, never the
controllers: :func:`perturb_plant` (bulk modulus, pump leakage, equivalent
mass, viscous damping, piston friction, tires, contact patch, sensor noise)
and :func:`sweep_engine` (the pump speed ramp).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from types import SimpleNamespace
from typing import Any, TypeVar

import numpy as np

from dcsteer_common.config import share_path
from dcsteer_common.graph import GraphTiming, lockstep_timing
from dcsteer_common.limits import ACTUATORS, LIMITS_PREFIX, SteeringLimits
from dcsteer_common.node_launch import FRONT_SILENCE, NODE_LAUNCHES
from dcsteer_common.spec import build, load_yaml, quantity, read_parameter_file
from dcsteer_common.streams import NODE_STREAMS, ON_CHANGE, STREAMS, TRUCK_COMMANDS, step_order
from dcsteer_control.handwheel_feedback import HandwheelFeedback, HandwheelFeedbackParameters, HandwheelInputs
from dcsteer_control.steering import CONTROLLERS, SteeringController, SteeringControllerParameters, SteeringInputs
from dcsteer_control.swash_plate_control import SwashPlateController, SwashPlateInputs, SwashPlateParameters
from dcsteer_failsafe.supervisor import FailSafeSupervisor, SupervisorInputs, SupervisorParameters
from dcsteer_plant.driver import Scenario
from dcsteer_plant.faults import Fault
from dcsteer_plant.front_silence import ENGAGES_FALLBACK, FrontSilence, FrontSilenceParameters, graph_front_silence
from dcsteer_plant.truck import Truck
from dcsteer_plant.truck_io import PARKED_VALVE, apply_commands, readings, sensor_topics_at
from dcsteer_plant.truck_parameters import TruckParameters

T = TypeVar("T")


def _common_config() -> Path:
    return share_path("dcsteer_common", "config")


def load_merged(cls: type[T], node_key: str, paths: list[Path]) -> T:
    """Build ``cls`` from parameter files of ``node_key``, later files overriding earlier ones."""
    values: dict[str, object] = {}
    for path in paths:
        values.update(read_parameter_file(path, node_key))
    return build(cls, values)


@dataclass(frozen=True)
class ControllerParameters:
    """The parameter sets of the three control nodes, the fail-safe supervisor and the shared limits."""

    handwheel: HandwheelFeedbackParameters
    steering: SteeringControllerParameters
    swash_plate: SwashPlateParameters
    failsafe: SupervisorParameters
    limits: SteeringLimits

    def with_law(self, controller: str) -> ControllerParameters:
        """The same set with the steering law ``controller`` (arc2, arc1, pid)."""
        if controller not in CONTROLLERS:
            raise ValueError(f"controller {controller!r} is not one of {', '.join(CONTROLLERS)}")
        return replace(self, steering=replace(self.steering, controller=controller))


def controller_parameters(actuator: str, controller: str = "arc2") -> ControllerParameters:
    """The control nodes' and the supervisor's installed files for ``actuator`` (single_rack, linear), as the
    graph reads them (:data:`dcsteer_common.node_launch.NODE_LAUNCHES`), with the law ``controller``."""
    if actuator not in ACTUATORS:
        raise ValueError(f"actuator {actuator!r} is not one of {', '.join(ACTUATORS)}")

    def files(node: str) -> list[Path]:
        return NODE_LAUNCHES[node].own_paths(actuator)

    parameters = ControllerParameters(
        handwheel=load_merged(HandwheelFeedbackParameters, "handwheel_feedback", files("handwheel_feedback")),
        steering=load_merged(SteeringControllerParameters, "steering_controller", files("steering_controller")),
        swash_plate=load_merged(SwashPlateParameters, "swash_plate_controller", files("swash_plate_controller")),
        failsafe=load_merged(SupervisorParameters, "failsafe_supervisor", files("failsafe_supervisor")),
        limits=load_yaml(SteeringLimits, _common_config() / f"limits_{actuator}.yaml", "/**", prefix=LIMITS_PREFIX),
    )
    return parameters.with_law(controller)


def front_silence(timing: GraphTiming) -> FrontSilence:
    """How the graph's plant silences a lost front (``front_silence.yaml``), at ``timing``."""
    params = load_yaml(FrontSilenceParameters, share_path(FRONT_SILENCE.package, "config") / FRONT_SILENCE.name, "/**",
                       prefix="front_silence.")
    return graph_front_silence(params, timing)


@dataclass(frozen=True)
class PlantPerturbation:
    """How the robustness runs change the plant (the controllers keep their nominal parameters)."""

    bulk_modulus_factor: float = quantity(0.1, 10.0, "1", "effective bulk modulus times this")
    pump_leakage_factor: float = quantity(0.0, 10.0, "1", "every leakage coefficient K_Q of the pump times this")
    equivalent_mass_factor: float = quantity(0.1, 10.0, "1", "m_eq (moving mass and wheel yaw inertia) times this")
    viscous_damping_factor: float = quantity(0.0, 10.0, "1", "the cylinder's viscous damping b times this")
    engine_speed_start_rpm: float = quantity(0.0, 3000.0, "rev/min", "pump speed at the start of the sweep")
    engine_speed_end_rpm: float = quantity(0.0, 3000.0, "rev/min", "pump speed at the end of the run")
    piston_friction_factor: float = quantity(0.0, 5.0, "1", "the piston's sliding and breakaway friction times this")
    cornering_stiffness_factor: float = quantity(0.2, 5.0, "1", "every axle's tire cornering stiffness times this")
    patch_stiffness_factor: float = quantity(0.01, 50.0, "1", "the contact patch's twist stiffness (dry park) times "
                                             "this")
    scrub_friction_factor: float = quantity(0.1, 1.8, "1", "the tire-road friction of the dry-park twist times this "
                                            "(at most its 1.5 limit)")
    sensor_noise_factor: float = quantity(0.0, 10.0, "1", "every sensor channel's noise standard deviation times "
                                          "this")

    @classmethod
    def none(cls, engine_speed_rpm: float = 0.0) -> PlantPerturbation:
        """No change of the plant (every factor 1), the pump speed at ``engine_speed_rpm`` start and end."""
        factors = {f.name: 1.0 for f in dataclasses.fields(cls)}
        return cls(**{**factors, "engine_speed_start_rpm": engine_speed_rpm, "engine_speed_end_rpm": engine_speed_rpm})


def with_sensor_noise(params: TruckParameters, factor: float) -> TruckParameters:
    """``params`` with every sensor channel's noise standard deviation times ``factor``."""
    sensors = params.sensors
    channels = {f.name: getattr(sensors, f.name) for f in dataclasses.fields(sensors)}
    scaled = {name: replace(c, noise_std=c.noise_std * factor) for name, c in channels.items()}
    return replace(params, sensors=replace(sensors, **scaled))


def perturb_plant(params: TruckParameters, perturbation: PlantPerturbation) -> TruckParameters:
    """The plant with bulk modulus, pump leakage, equivalent mass, viscous damping, the piston's friction, the
    tires' cornering stiffness, the contact patch and the sensors' noise scaled.

    The equivalent mass (4.16) is scaled exactly by scaling both of its parts,
    the moving mass and the road wheels' yaw inertia. The dry-park twist's
    friction is capped at its parameter's limit (1.5).
    """
    p = perturbation
    leak = p.pump_leakage_factor
    pump = replace(
        params.pump,
        k_q_001=params.pump.k_q_001 * leak,
        k_q_011=params.pump.k_q_011 * leak,
        k_q_101=params.pump.k_q_101 * leak,
        k_q_002=params.pump.k_q_002 * leak,
    )
    circuit = replace(params.circuit, bulk_modulus_pa=params.circuit.bulk_modulus_pa * p.bulk_modulus_factor)
    actuator = replace(
        params.actuator,
        moving_mass_kg=params.actuator.moving_mass_kg * p.equivalent_mass_factor,
        viscous_damping_n_s_m=params.actuator.viscous_damping_n_s_m * p.viscous_damping_factor,
        coulomb_friction_n=params.actuator.coulomb_friction_n * p.piston_friction_factor,
        breakaway_friction_n=params.actuator.breakaway_friction_n * p.piston_friction_factor,
    )
    g = params.steering_geometry
    geometry = replace(
        g, road_wheel_yaw_inertia_kg_m2=g.road_wheel_yaw_inertia_kg_m2 * p.equivalent_mass_factor,
        scrub_torsional_stiffness_nm_rad=g.scrub_torsional_stiffness_nm_rad * p.patch_stiffness_factor,
        scrub_friction_coefficient=min(1.5, g.scrub_friction_coefficient * p.scrub_friction_factor),
    )
    v, c = params.vehicle, p.cornering_stiffness_factor
    vehicle = replace(v, front_cornering_stiffness_n_rad=v.front_cornering_stiffness_n_rad * c,
                      drive_cornering_stiffness_n_rad=v.drive_cornering_stiffness_n_rad * c,
                      rear_cornering_stiffness_n_rad=v.rear_cornering_stiffness_n_rad * c)
    changed = replace(params, pump=pump, circuit=circuit, actuator=actuator, steering_geometry=geometry,
                      vehicle=vehicle)
    return with_sensor_noise(changed, p.sensor_noise_factor)


def sweep_engine(scenario: Scenario, perturbation: PlantPerturbation, duration_s: float) -> Scenario:
    """``scenario`` with the engine (pump) speed ramped from the start to the end speed over ``duration_s``."""
    return replace(
        scenario,
        engine_speed_rpm=perturbation.engine_speed_start_rpm,
        engine_speed_end_rpm=perturbation.engine_speed_end_rpm,
        engine_sweep_s=duration_s,
    )


@dataclass(frozen=True)
class ClosedLoopRun:
    """Time series of one closed-loop run, one sample per control step (before the plant steps).

    ``position_desired_m`` is the setpoint after the controller's stroke
    limit; ``position_measured_m`` the reading the controller used;
    ``position_true_m`` the plant's true piston position. Errors are
    position minus desired (:math:`z_1`).
    """

    time_s: np.ndarray
    position_desired_m: np.ndarray
    velocity_desired_m_s: np.ndarray
    position_measured_m: np.ndarray
    position_true_m: np.ndarray
    beta_feedforward: np.ndarray
    beta_feedback: np.ndarray
    beta_command: np.ndarray
    beta_true: np.ndarray
    saturated: np.ndarray
    valve_voltage_v: np.ndarray
    pump_speed_rpm: np.ndarray  # true
    pressure_difference_pa: np.ndarray  # true p_B - p_A
    handwheel_angle_rad: np.ndarray  # true
    lateral_position_m: np.ndarray  # true y of the centre of gravity
    feel_torque_nm: np.ndarray
    inputs_valid: np.ndarray  # every core used its inputs (nothing held)
    failsafe_mode: np.ndarray  # the supervisor's Mode, every step
    front_castered: np.ndarray  # the supervisor takes the lost front for castered (its rear filter is 6.24)
    front_silenced: np.ndarray  # the truck got the parked valve in place of the front's command
    flow_residual_m: np.ndarray  # the supervisor's piston motion that the pump's flow does not explain
    flow_threshold_m: np.ndarray  # what the model's uncertainty explains of it
    rear_angle_command_rad: np.ndarray  # the supervisor's /rear_axle/command
    rear_wheel_angle_rad: np.ndarray  # true
    front_wheel_angle_rad: np.ndarray  # true
    yaw_rate_rad_s: np.ndarray  # true
    desired_yaw_rate_rad_s: np.ndarray  # the supervisor's eq. 6.12
    clutch_engaged: np.ndarray  # true
    yaw_moment_request_nm: np.ndarray
    x_m: np.ndarray  # true x of the centre of gravity
    speed_m_s: np.ndarray  # true forward speed
    heading_rad: np.ndarray  # true
    estimates: dict[str, np.ndarray]  # the law's parameter estimates by name (eta_1_m_s for ARC II)
    #: (time, mode name, active faults) of the supervisor at its first step and whenever either changed.
    failsafe_changes: list[tuple[float, str, tuple[str, ...]]]

    @property
    def error_measured_m(self) -> np.ndarray:
        """:math:`z_1` as the controller saw it: measured minus desired."""
        return self.position_measured_m - self.position_desired_m

    @property
    def error_true_m(self) -> np.ndarray:
        """True piston position minus desired (includes the sensor's linearity error)."""
        return self.position_true_m - self.position_desired_m


_SERIES = [f.name for f in dataclasses.fields(ClosedLoopRun) if f.name not in ("estimates", "failsafe_changes")]
#: The nodes whose cores the loop computes, in the graph's order within a step (the plant's readings first).
_CHAIN = step_order()[1:]
#: What the supervisor commands (held at the start commands when it does not supervise).
_SUPERVISOR_OUTPUTS = frozenset(NODE_STREAMS["failsafe_supervisor"].outputs)


def node_cores(controllers: ControllerParameters) -> dict[str, tuple[Any, Any]]:
    """Each node's core, built from ``controllers``, and the type its inputs are read into."""
    cores = {
        "handwheel_feedback": (HandwheelFeedback(controllers.handwheel, controllers.limits), HandwheelInputs),
        "steering_controller": (SteeringController(controllers.steering, controllers.limits), SteeringInputs),
        "swash_plate_controller": (SwashPlateController(controllers.swash_plate, controllers.limits),
                                   SwashPlateInputs),
        "failsafe_supervisor": (FailSafeSupervisor(controllers.failsafe, controllers.limits), SupervisorInputs),
    }
    if set(cores) != set(_CHAIN):
        raise RuntimeError(f"the loop has cores of {sorted(cores)}, the graph's nodes are {sorted(_CHAIN)}")
    return cores


def run_closed_loop(
    truck_params: TruckParameters,
    scenario: Scenario,
    controllers: ControllerParameters,
    duration_s: float,
    seed: int,
    *,
    timing: GraphTiming | None = None,
    faults: Sequence[Fault] = (),
    supervise: bool = True,
    plant_change: tuple[float, TruckParameters] | None = None,
) -> ClosedLoopRun:
    """Simulate ``duration_s`` of the truck with the three control cores, as the lockstep graph does.

    Parameters
    ----------
    truck_params : TruckParameters
        The plant (nominal, or from :func:`perturb_plant`).
    scenario : Scenario
        The driver's task and the engine speed (profile, :func:`sweep_engine`).
    controllers : ControllerParameters
        From :func:`controller_parameters`; the law is ``controllers.steering.controller``.
    duration_s : float
        Simulated time, s.
    seed : int
        Seed of the plant's sensor noise: the same seed gives the same run.
    timing : GraphTiming, optional
        Control period and vehicle-state period; :func:`lockstep_timing` if not given.
    faults : sequence of Fault, optional
        Injected into the truck before the run, each at its ``time_s`` (``--fault`` of ``dcsteer sim``).
    supervise : bool, optional
        False: the supervisor decides (its figures are in the run) but its commands do not reach the
        truck, which holds its start commands (rear axle straight, clutch open) and never silences the
        front: a graph without it.
    plant_change : (float, TruckParameters), optional
        At that simulated time, s, the truck goes on with these parameters' pump and bulk modulus
        (``Truck.change_hydraulics``): the step change of the plant that an adaptive law must follow.

    Returns
    -------
    ClosedLoopRun
    """
    timing = timing if timing is not None else lockstep_timing()
    dt_s, step_ns = timing.control_period_s, timing.step_ns
    period = timing.vehicle_period_steps
    truck = Truck(truck_params, scenario, seed)
    cores = node_cores(controllers)
    silence = front_silence(timing)
    for fault in faults:
        truck.inject(fault)
    lever_m_rad = truck_params.actuator.piston_per_wheel_m_rad
    rows: dict[str, list[Any]] = {name: [] for name in _SERIES}
    estimates: dict[str, list[float]] = {}
    latest: dict[str, SimpleNamespace] = {}  # the newest message of each topic
    # The streams that carry a message at k, by k mod the vehicle period (an on-change one whenever computed).
    due_by_phase = [frozenset(t for t, s in STREAMS.items() if s.rate == ON_CHANGE or s.due_at(j, period))
                    for j in range(period)]
    late = {topic: STREAMS[topic].applied_late_steps(period) for _, topic in TRUCK_COMMANDS}
    issued: dict[tuple[str, int], SimpleNamespace] = {}  # the truck's commands by (topic, stamp) until applied
    change_step = None if plant_change is None else round(plant_change[0] / dt_s)
    failsafe_changes: list[tuple[float, str, tuple[str, ...]]] = []
    last_failsafe: tuple[Any, tuple[str, ...]] | None = None
    for k in range(round(duration_s / dt_s)):
        if k == change_step and plant_change is not None:
            truck.change_hydraulics(plant_change[1])
        m = truck.measure()
        for topic, fields in readings(m, lever_m_rad, sensor_topics_at(k, period)).items():
            latest[topic] = SimpleNamespace(**fields)
        outs: dict[str, Any] = {}
        due = due_by_phase[k % period]
        for name in _CHAIN:
            core, inputs_type = cores[name]
            inputs = inputs_type.from_messages({n: latest.get(t) for n, t in NODE_STREAMS[name].inputs}, 0.0)
            outs[name] = out = core.update(inputs, dt_s)
            for topic, fields in core.output_messages(inputs, out).items():
                if topic in due:
                    latest[topic] = SimpleNamespace(**fields)
                    if topic in late:
                        issued[(topic, k)] = latest[topic]
                    if topic in ENGAGES_FALLBACK:
                        silence.on_supervisor_command(topic, k * step_ns, latest[topic])
        applied: dict[str, tuple[str, Any]] = {
            name: (topic, issued.pop((topic, k - late[topic]), None)) for name, topic in TRUCK_COMMANDS}
        silenced = supervise and not silence.allows(k * step_ns)[0]
        if silenced:
            applied["valve"] = (applied["valve"][0], PARKED_VALVE)
        commands = apply_commands(truck.commands, {
            name: msg for name, (topic, msg) in applied.items()
            if msg is not None and (supervise or topic not in _SUPERVISOR_OUTPUTS)
        })
        setpoint, steer = outs["handwheel_feedback"], outs["steering_controller"]
        valve, failsafe = outs["swash_plate_controller"], outs["failsafe_supervisor"]
        truth = truck.true_state()
        for name, value in (
            ("time_s", truth.time_s),
            ("position_desired_m", steer.position_desired_m),
            ("velocity_desired_m_s", setpoint.velocity_m_s),
            ("position_measured_m", m.piston_position_m),
            ("position_true_m", truth.piston_position_m),
            ("beta_feedforward", steer.beta_feedforward),
            ("beta_feedback", steer.beta_feedback),
            ("beta_command", steer.beta_command),
            ("beta_true", truth.beta),
            ("saturated", steer.saturated),
            ("valve_voltage_v", valve.valve_voltage_v),
            ("pump_speed_rpm", truth.pump_speed_rpm),
            ("pressure_difference_pa", truth.pressure_b_pa - truth.pressure_a_pa),
            ("handwheel_angle_rad", truth.handwheel_angle_rad),
            ("lateral_position_m", truth.y_m),
            ("feel_torque_nm", setpoint.feel_torque_nm),
            ("inputs_valid", setpoint.inputs_valid and steer.inputs_valid and valve.inputs_valid),
            ("failsafe_mode", int(failsafe.mode)),
            ("front_castered", failsafe.front_castered),
            ("front_silenced", silenced),
            ("flow_residual_m", failsafe.flow_residual_m),
            ("flow_threshold_m", failsafe.flow_threshold_m),
            ("rear_angle_command_rad", failsafe.rear_angle_rad),
            ("rear_wheel_angle_rad", truth.rear_wheel_angle_rad),
            ("front_wheel_angle_rad", truth.front_wheel_angle_rad),
            ("yaw_rate_rad_s", truth.yaw_rate_rad_s),
            ("desired_yaw_rate_rad_s", failsafe.desired_yaw_rate_rad_s),
            ("clutch_engaged", truth.clutch_engaged),
            ("yaw_moment_request_nm", failsafe.yaw_moment_nm),
            ("x_m", truth.x_m),
            ("speed_m_s", truth.speed_m_s),
            ("heading_rad", truth.heading_rad),
        ):
            rows[name].append(value)
        if (failsafe.mode, failsafe.active_faults) != last_failsafe:
            last_failsafe = (failsafe.mode, failsafe.active_faults)
            failsafe_changes.append((truth.time_s, failsafe.mode.name, failsafe.active_faults))
        for name in estimates.keys() | steer.parameter_estimates.keys():
            # A held step before the first good one has no estimates: NaN keeps the series aligned.
            estimates.setdefault(name, [math.nan] * k).append(steer.parameter_estimates.get(name, math.nan))
        truck.step(commands, dt_s)
    return ClosedLoopRun(
        **{name: np.asarray(values) for name, values in rows.items()},
        estimates={name: np.asarray(values) for name, values in estimates.items()},
        failsafe_changes=failsafe_changes,
    )

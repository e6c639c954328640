"""The ROS-free closed loop: real cores on the real plant, step following, determinism, perturbations."""

from __future__ import annotations

from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest

from dcsteer_bench.bench_tracking import holds_after_s, load_bench
from dcsteer_bench.ros_free_loop import (
    PlantPerturbation,
    controller_parameters,
    node_cores,
    perturb_plant,
    run_closed_loop,
    sweep_engine,
)
from dcsteer_common.streams import NODE_STREAMS, STREAMS, TRUCK_SENSORS, step_order
from dcsteer_plant.driver import Scenario
from dcsteer_plant.truck import Truck
from dcsteer_plant.truck_io import readings
from dcsteer_plant.truck_parameters import fl60_parameters

# Handwheel steps of +-2 rad at 1 m/s (parking ratio 12): +-25 mm of piston on the 0.15 m steering arm.
STEP = Scenario("square", speed_m_s=1.0, engine_speed_rpm=1000.0, path_size_m=0.0, amplitude_rad=2.0, frequency_hz=0.25)


def perturbation() -> PlantPerturbation:
    return load_bench()[0].perturbation


def test_arc2_follows_a_step_on_the_nominal_linear_plant() -> None:
    """1.8 s after the step starts the piston is settled within 0.1 mm (bench tracking's steady-state target)."""
    params = fl60_parameters("linear")
    run = run_closed_loop(params, STEP, controller_parameters("linear", "arc2"), 2.0, seed=1)
    settled = run.time_s >= 1.8
    assert np.ptp(run.position_desired_m[settled]) < 1e-4  # the handwheel has (nearly) settled there
    # The driver's hands give way to the feel torque (centring and road feel) at their stiffness.
    give_way_rad = run.feel_torque_nm[-1] / params.handwheel.hands_stiffness_nm_rad
    assert run.handwheel_angle_rad[-1] == pytest.approx(2.0 + give_way_rad, abs=0.005)
    assert run.position_desired_m[-1] == pytest.approx(0.0125 * run.handwheel_angle_rad[-1], rel=1e-3)
    assert np.max(np.abs(run.error_measured_m[settled])) < 1e-4
    assert np.max(np.abs(run.error_true_m[settled])) < 2e-4  # plus the transducer's linearity
    assert np.all(run.inputs_valid[run.time_s >= 0.02])  # after the first pump speed reading


def test_arc2_follows_a_step_on_the_nominal_single_rack_plant_within_its_sensor() -> None:
    """The tilt sensor's 0.1 deg resolution and 0.1 s filter leave about half a millimetre."""
    run = run_closed_loop(
        fl60_parameters("single_rack"), STEP, controller_parameters("single_rack", "arc2"), 2.0, seed=1
    )
    settled = run.time_s >= 1.5
    assert run.position_desired_m[-1] > 0.007
    assert np.max(np.abs(run.error_measured_m[settled])) < 1e-3


def test_the_same_seed_gives_the_same_series_another_seed_other_noise() -> None:
    params, controllers = fl60_parameters("linear"), controller_parameters("linear", "arc2")
    first = run_closed_loop(params, STEP, controllers, 0.3, seed=4)
    again = run_closed_loop(params, STEP, controllers, 0.3, seed=4)
    other = run_closed_loop(params, STEP, controllers, 0.3, seed=5)
    for name in ("position_measured_m", "position_true_m", "beta_command", "valve_voltage_v"):
        assert np.array_equal(getattr(first, name), getattr(again, name)), name
    assert np.array_equal(first.estimates["eta_1_m_s"], again.estimates["eta_1_m_s"], equal_nan=True)
    assert not np.array_equal(first.position_measured_m, other.position_measured_m)


@pytest.mark.parametrize("actuator", ["single_rack", "linear"])
def test_perturbations_change_the_plant_as_issue_4_states(actuator: str) -> None:
    nominal = fl60_parameters(actuator)
    perturbed = perturb_plant(nominal, perturbation())
    assert perturbed.circuit.bulk_modulus_pa == pytest.approx(0.6 * nominal.circuit.bulk_modulus_pa, rel=1e-12)
    for name in ("k_q_001", "k_q_011", "k_q_101", "k_q_002"):
        assert getattr(perturbed.pump, name) == pytest.approx(3.0 * getattr(nominal.pump, name), rel=1e-12)
    assert perturbed.equivalent_mass_kg == pytest.approx(1.5 * nominal.equivalent_mass_kg, rel=1e-12)
    assert perturbed.actuator.viscous_damping_n_s_m == pytest.approx(2.0 * nominal.actuator.viscous_damping_n_s_m)
    # Nothing else moves: the same parameters once the four are put back.
    restored = replace(
        perturbed,
        pump=nominal.pump,
        circuit=nominal.circuit,
        actuator=nominal.actuator,
        steering_geometry=nominal.steering_geometry,
    )
    assert restored == nominal


def test_the_pump_speed_sweeps_600_to_2000_rpm_over_the_run() -> None:
    scenario = sweep_engine(STEP, perturbation(), duration_s=1.0)
    assert scenario.engine_speed_at(0.0) == 600.0
    assert scenario.engine_speed_at(0.5) == pytest.approx(1300.0)
    assert scenario.engine_speed_at(1.0) == scenario.engine_speed_at(5.0) == 2000.0
    run = run_closed_loop(
        fl60_parameters("linear"), scenario, controller_parameters("linear", "arc2"), 1.0, seed=1
    )
    assert run.pump_speed_rpm[1] == pytest.approx(600.0, abs=2.0)
    assert run.pump_speed_rpm[-1] == pytest.approx(2000.0, abs=5.0)  # the last sample is a step early


def test_controllers_keep_their_nominal_parameters_and_switch_law() -> None:
    arc2 = controller_parameters("linear", "arc2")
    pid = arc2.with_law("pid")
    assert pid.steering.controller == "pid" and pid.steering.arc2 == arc2.steering.arc2
    with pytest.raises(ValueError, match="controller"):
        arc2.with_law("lqr")
    single = controller_parameters("single_rack")
    assert arc2.steering.actuator.piston_area_a_m2 < single.steering.actuator.piston_area_a_m2
    assert not arc2.handwheel.linkage.rotary_output and single.handwheel.linkage.rotary_output


def test_each_core_gives_exactly_its_nodes_outputs_with_exactly_their_messages_fields() -> None:
    """The loop hands on what the nodes publish: one core step of each node, from the plant's first readings."""
    params = fl60_parameters("single_rack")
    truck = Truck(params, STEP, seed=2)
    latest = {topic: SimpleNamespace(**values) for topic, values in readings(
        truck.measure(), params.actuator.piston_per_wheel_m_rad, TRUCK_SENSORS).items()}
    cores = node_cores(controller_parameters("single_rack", "arc2"))
    assert tuple(cores) == step_order()[1:]
    for name, (core, inputs_type) in cores.items():
        inputs = inputs_type.from_messages({n: latest.get(t) for n, t in NODE_STREAMS[name].inputs}, 0.0)
        messages = core.output_messages(inputs, core.update(inputs, 1e-3))
        assert tuple(messages) == NODE_STREAMS[name].outputs, name
        for topic, values in messages.items():
            assert set(values) == set(STREAMS[topic].msg_type.get_fields_and_field_types()) - {"header"}, topic
            STREAMS[topic].msg_type(**values)
            latest[topic] = SimpleNamespace(**values)


def test_a_plant_change_mid_run_changes_nothing_before_it_and_the_plant_after_it() -> None:
    params = fl60_parameters("linear")
    worn = perturb_plant(params, replace(PlantPerturbation.none(), pump_leakage_factor=3.0))
    controllers = controller_parameters("linear", "arc2")
    steady = run_closed_loop(params, STEP, controllers, 0.6, seed=4, supervise=False)
    changed = run_closed_loop(params, STEP, controllers, 0.6, seed=4, supervise=False, plant_change=(0.3, worn))
    before = steady.time_s < 0.3
    assert np.array_equal(steady.position_true_m[before], changed.position_true_m[before])
    assert not np.array_equal(steady.position_true_m[~before], changed.position_true_m[~before])


def test_only_the_pump_and_the_bulk_modulus_change_while_the_truck_drives() -> None:
    params = fl60_parameters("linear")
    truck = Truck(params, STEP, seed=1)
    heavier = replace(params, vehicle=replace(params.vehicle, mass_kg=20000.0))
    with pytest.raises(ValueError, match=r"change while the truck drives, not vehicle$"):
        truck.change_hydraulics(heavier)
    warm = replace(params, circuit=replace(params.circuit, bulk_modulus_pa=0.6 * params.circuit.bulk_modulus_pa))
    truck.change_hydraulics(warm)
    assert truck.cylinder.circuit.bulk_modulus_pa == warm.circuit.bulk_modulus_pa


def test_a_figure_holds_after_the_last_step_it_failed() -> None:
    time_s = np.arange(10) * 0.5
    ok = np.array([True, False, True, True, False, True, True, True, True, True])
    assert holds_after_s(time_s, ok, 1.0) == 1.5  # failed last at 2.0 s: holds from 2.5 s, 1.5 s after 1.0 s
    assert holds_after_s(time_s, np.ones(10, dtype=bool), 1.0) == 0.0
    assert holds_after_s(time_s, ~np.eye(10, dtype=bool)[-1], 1.0) is None  # fails at the end: never holds


def test_each_factor_of_a_perturbation_scales_its_parameters_and_none_changes_nothing() -> None:
    from dcsteer_bench.ros_free_loop import PlantPerturbation, perturb_plant
    from dcsteer_plant.truck_parameters import fl60_parameters

    params = fl60_parameters("single_rack")
    assert perturb_plant(params, PlantPerturbation.none(1000.0)) == params
    changed = perturb_plant(params, replace(PlantPerturbation.none(), piston_friction_factor=2.0,
                                            cornering_stiffness_factor=0.7, patch_stiffness_factor=10.0,
                                            scrub_friction_factor=1.75, sensor_noise_factor=0.5))
    assert changed.actuator.coulomb_friction_n == 2.0 * params.actuator.coulomb_friction_n
    assert changed.actuator.breakaway_friction_n == 2.0 * params.actuator.breakaway_friction_n
    for axle in ("front", "drive", "rear"):
        name = f"{axle}_cornering_stiffness_n_rad"
        assert getattr(changed.vehicle, name) == pytest.approx(0.7 * getattr(params.vehicle, name))
    geometry = changed.steering_geometry
    assert geometry.scrub_torsional_stiffness_nm_rad == 10.0 * params.steering_geometry.scrub_torsional_stiffness_nm_rad
    assert geometry.scrub_friction_coefficient == pytest.approx(1.4)  # 0.8 x 1.75, under the 1.5 cap
    assert changed.sensors.beta.noise_std == 0.5 * params.sensors.beta.noise_std
    dry = replace(params, steering_geometry=replace(params.steering_geometry, scrub_friction_coefficient=1.0))
    capped = perturb_plant(dry, replace(PlantPerturbation.none(), scrub_friction_factor=1.8))
    assert capped.steering_geometry.scrub_friction_coefficient == 1.5  # the parameter's limit

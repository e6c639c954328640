"""The graph's one description of how each node starts: it names real executables and files, each file is the
node's own, and the launch profiles, the replay and the ROS-free loop read their files from it."""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest
import yaml

from dcsteer_common.node_launch import ACTUATORS, GRAPH_FILES, NODE_LAUNCHES, ParameterFile
from dcsteer_common.streams import NODE_STREAMS

SRC = Path(__file__).resolve().parents[2] / "ros2_ws/src"


@pytest.mark.parametrize("executable", NODE_LAUNCHES)
def test_each_node_is_an_installed_executable_whose_files_exist_and_are_its_own(executable: str) -> None:
    node = NODE_LAUNCHES[executable]
    assert f'"{executable} = {node.package}.' in (SRC / node.package / "setup.py").read_text()
    for mode in ("lockstep", "realtime"):
        for actuator in ACTUATORS:
            uris = node.parameter_uris(mode, actuator)
            assert uris[:2] == [f"package://dcsteer_common/config/graph_{mode}.yaml",
                                f"package://dcsteer_common/config/limits_{actuator}.yaml"]
            for uri in uris:
                package, _, name = uri.removeprefix("package://").partition("/config/")
                document = yaml.safe_load((SRC / package / "config" / name).read_text())
                # A file of the graph goes to every node (/**); the node's own file is under its name.
                assert "/**" in document or node.name in document, (executable, uri)


def test_every_stepped_node_is_described() -> None:
    names = {node.name for node in NODE_LAUNCHES.values()}
    assert set(NODE_STREAMS) <= names


def test_an_override_of_the_linear_cylinder_comes_after_its_base_and_only_with_it() -> None:
    single = NODE_LAUNCHES["steering_controller"].parameter_uris("lockstep", "single_rack")
    linear = NODE_LAUNCHES["steering_controller"].parameter_uris("lockstep", "linear")
    assert single[-1] == "package://dcsteer_control/config/arc_controller.yaml"
    assert linear[-2:] == ["package://dcsteer_control/config/arc_controller.yaml",
                           "package://dcsteer_control/config/arc_controller_linear.yaml"]
    assert NODE_LAUNCHES["truck_sim"].parameter_uris("realtime", "linear")[3] == \
        "package://dcsteer_plant/config/actuator_linear.yaml"


def test_an_unknown_actuator_is_refused_by_name() -> None:
    with pytest.raises(ValueError, match="actuator 'hydrostatic' is not one of single_rack, linear"):
        ParameterFile("dcsteer_plant", "actuator_{actuator}.yaml").resolve("lockstep", "hydrostatic")
    assert [f.resolve("realtime", "linear") for f in GRAPH_FILES] == ["graph_realtime.yaml", "limits_linear.yaml"]


@pytest.mark.parametrize("plant", ["sim", "can"])
def test_a_sim_profile_lists_each_node_as_the_description_says(plant: str) -> None:
    from dcsteer_bringup.sim import sim_nodes

    args = argparse.Namespace(mode="realtime", actuator="linear", plant=plant, layout="isolated")
    nodes = sim_nodes(args)
    by_executable = {n["executable"]: n for n in nodes}
    expected = {"recorder", "handwheel_feedback", "steering_controller", "swash_plate_controller",
                "failsafe_supervisor", *(("truck_sim",) if plant == "sim" else ("truck_can_sim", "can_bridge"))}
    assert set(by_executable) == expected
    for executable, entry in by_executable.items():
        node = NODE_LAUNCHES[executable]
        assert (entry["name"], entry["package"]) == (node.name, node.package)
        assert entry["parameters"] == node.parameter_uris("realtime", "linear")
    assert by_executable["steering_controller"]["parameters"] == [
        "package://dcsteer_common/config/graph_realtime.yaml", "package://dcsteer_common/config/limits_linear.yaml",
        "package://dcsteer_control/config/arc_controller.yaml",
        "package://dcsteer_control/config/arc_controller_linear.yaml"]
    files = by_executable["truck_sim" if plant == "sim" else "truck_can_sim"]["parameters"]
    assert files[2:] == ["package://dcsteer_plant/config/fl60_truck.yaml",
                         "package://dcsteer_plant/config/actuator_linear.yaml",
                         "package://dcsteer_plant/config/simulation.yaml",
                         "package://dcsteer_plant/config/front_silence.yaml" if plant == "sim"
                         else "package://dcsteer_plant/config/can_truck.yaml"]


def test_the_ros_free_loop_reads_the_files_the_graph_gives_its_nodes() -> None:
    from dcsteer_bench.ros_free_loop import controller_parameters
    from dcsteer_common.spec import read_parameter_file

    linear = controller_parameters("linear")
    override = read_parameter_file(NODE_LAUNCHES["steering_controller"].own_paths("linear")[-1], "steering_controller")
    assert override, "the linear override of the steering controller sets nothing"
    name, value = next(iter(override.items()))
    section, _, field = name.partition(".")
    held = getattr(getattr(linear.steering, section), field) if field else getattr(linear.steering, section)
    assert held == pytest.approx(value)

"""How each node of the steering graph is started: its package, executable and parameter files (no rclpy).

One description, beside :mod:`dcsteer_common.streams` (what each node reads
and writes, and at which rate): ``sim`` and ``truck`` build their launch
profiles from it (``dcsteer_bringup.sim``), a replay starts its control
nodes from it (``dcsteer_bringup.replay_through``), and the ROS-free loop loads the
same files (``dcsteer_bench.ros_free_loop``). Every node of the graph reads
the graph-wide files first (:data:`GRAPH_FILES`: the timing of the mode, the
limits of the actuator), then its own, in order: a later file overrides an
earlier one, so an actuator's override comes after the file it overrides.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from dcsteer_common.config import share_path
from dcsteer_common.limits import ACTUATORS


@dataclass(frozen=True)
class ParameterFile:
    """A parameter file in ``share/<package>/config``: ``name`` may hold ``{mode}`` and ``{actuator}``, the run's;
    ``actuator`` set: read only with that actuator (an override)."""

    package: str
    name: str
    actuator: str = ""

    def resolve(self, mode: str, actuator: str) -> str | None:
        """The file's name in a run of ``mode`` and ``actuator``; None where the run does not read it."""
        if actuator not in ACTUATORS:
            raise ValueError(f"actuator {actuator!r} is not one of {', '.join(ACTUATORS)}")
        if self.actuator and self.actuator != actuator:
            return None
        return self.name.format(mode=mode, actuator=actuator)


#: What every node reads before its own files: the graph's timing and the limits both sides enforce.
GRAPH_FILES = (ParameterFile("dcsteer_common", "graph_{mode}.yaml"),
               ParameterFile("dcsteer_common", "limits_{actuator}.yaml"))


@dataclass(frozen=True)
class NodeLaunch:
    """A node of the graph: its name in the graph, the package and executable that run it, its own files."""

    name: str
    package: str
    executable: str
    files: tuple[ParameterFile, ...]

    def parameter_uris(self, mode: str, actuator: str) -> list[str]:
        """``package://`` URIs of every file the node reads in a run, the graph's first (as a profile lists them)."""
        return [f"package://{f.package}/config/{name}" for f in (*GRAPH_FILES, *self.files)
                if (name := f.resolve(mode, actuator)) is not None]

    def own_paths(self, actuator: str) -> list[Path]:
        """The installed paths of the node's own files (not the graph's) for ``actuator``."""
        return [share_path(f.package, "config") / name for f in self.files
                if (name := f.resolve("", actuator)) is not None]


def _with_linear(package: str, stem: str) -> tuple[ParameterFile, ...]:
    """A control node's files: the single-rack set, then the linear cylinder's overrides."""
    return ParameterFile(package, f"{stem}.yaml"), ParameterFile(package, f"{stem}_linear.yaml", "linear")


#: The truck model's files (dcsteer_plant.truck_parameters.TruckParameters): the FL60, then its actuator.
TRUCK_MODEL_FILES = (ParameterFile("dcsteer_plant", "fl60_truck.yaml"),
                     ParameterFile("dcsteer_plant", "actuator_{actuator}.yaml"))
#: The simulated truck's own files, on topics and behind its CAN bus alike: the model and the simulation's.
TRUCK_FILES = (*TRUCK_MODEL_FILES, ParameterFile("dcsteer_plant", "simulation.yaml"))
#: Who silences a lost front reads this: the CAN bridge, or the simulated plant on topics in its place.
FRONT_SILENCE = ParameterFile("dcsteer_plant", "front_silence.yaml")

#: The graph's nodes by executable. ``truck_sim`` is the plant on topics; on a bus, ``can_bridge`` speaks the
#: plant's topics and ``truck_can_sim`` (the simulated truck behind its bus) or the truck itself the frames.
NODE_LAUNCHES: dict[str, NodeLaunch] = {n.executable: n for n in (
    NodeLaunch("recorder", "dcsteer_bag", "recorder", (ParameterFile("dcsteer_bag", "recorder.yaml"),)),
    NodeLaunch("plant", "dcsteer_plant", "truck_sim", (*TRUCK_FILES, FRONT_SILENCE)),
    NodeLaunch("plant", "dcsteer_plant", "truck_can_sim",
              (*TRUCK_FILES, ParameterFile("dcsteer_plant", "can_truck.yaml"))),
    NodeLaunch("can_bridge", "dcsteer_plant", "can_bridge", (ParameterFile("dcsteer_plant", "can_bridge.yaml"),
                                                            FRONT_SILENCE)),
    NodeLaunch("handwheel_feedback", "dcsteer_control", "handwheel_feedback",
              _with_linear("dcsteer_control", "handwheel_feedback")),
    NodeLaunch("steering_controller", "dcsteer_control", "steering_controller",
              _with_linear("dcsteer_control", "arc_controller")),
    NodeLaunch("swash_plate_controller", "dcsteer_control", "swash_plate_controller",
              (ParameterFile("dcsteer_control", "swash_plate_controller.yaml"),)),
    NodeLaunch("failsafe_supervisor", "dcsteer_failsafe", "failsafe_supervisor",
              _with_linear("dcsteer_failsafe", "failsafe_supervisor")),
)}

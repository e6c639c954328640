"""Declare a parameter dataclass (:mod:`dcsteer_common.spec`) as ROS parameters."""

from __future__ import annotations

import difflib
from typing import Any, TypeVar

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType
from rclpy.exceptions import (
    InvalidParameterTypeException,
    InvalidParameterValueException,
    ParameterUninitializedException,
)
from rclpy.node import Node
from rclpy.parameter import Parameter

from dcsteer_common.spec import FieldSpec, ParameterError, build, field_specs

T = TypeVar("T")

_ROS_TYPES = {
    float: Parameter.Type.DOUBLE,
    int: Parameter.Type.INTEGER,
    bool: Parameter.Type.BOOL,
    str: Parameter.Type.STRING,
}
_DESCRIPTOR_TYPES = {
    float: ParameterType.PARAMETER_DOUBLE,
    int: ParameterType.PARAMETER_INTEGER,
    bool: ParameterType.PARAMETER_BOOL,
    str: ParameterType.PARAMETER_STRING,
}


def descriptor_for(name: str, spec: FieldSpec) -> ParameterDescriptor:
    """A ParameterDescriptor with the unit in the description and the range attached."""
    unit = f" [{spec.unit}]" if spec.unit else ""
    descriptor = ParameterDescriptor(
        name=name,
        type=_DESCRIPTOR_TYPES[spec.kind],
        description=f"{spec.description}{unit}",
        additional_constraints=f"allowed: {spec.describe_range()}",
        read_only=spec.read_only,
    )
    if spec.kind is float and spec.low is not None and spec.high is not None:
        descriptor.floating_point_range = [FloatingPointRange(from_value=spec.low, to_value=spec.high, step=0.0)]
    elif spec.kind is int and spec.low is not None and spec.high is not None:
        descriptor.integer_range = [IntegerRange(from_value=int(spec.low), to_value=int(spec.high), step=1)]
    return descriptor


def refuse_undeclared(node: Node, shared_prefixes: tuple[str, ...]) -> None:
    """Refuse a value from the node's parameter files that names no parameter of the node.

    A misspelt name, or a file meant for another node, would otherwise be kept
    silently by rclpy while the node runs on another value. Only names under
    ``shared_prefixes`` (the graph-wide files every node is given under
    ``/**``) may go unused, and only by a node that declares none of that prefix.
    Raises ParameterError naming the parameters.
    """
    declared = node.list_parameters([], 0).names
    used_shared = {p for p in shared_prefixes if any(name.startswith(p) for name in declared)}
    # rclpy (Jazzy) has no public accessor for the overrides it was given.
    unknown = sorted(
        name for name in node._parameter_overrides
        if not node.has_parameter(name)
        and not any(name.startswith(p) and p not in used_shared for p in shared_prefixes)
    )
    if unknown:
        named = []
        for name in unknown:
            close = difflib.get_close_matches(name, declared, n=1, cutoff=0.75)
            named.append(f"{name!r} (did you mean {close[0]!r}?)" if close else repr(name))
        raise ParameterError(
            f"node '{node.get_name()}' has no parameter {', '.join(named)}: "
            "misspelt, or in a parameter file meant for another node"
        )


def declare(node: Node, cls: type[T], prefix: str = "") -> T:
    """Declare every field of ``cls`` on ``node`` and build it from the node's values.

    Every value must come from the node's parameter files (or overrides):
    there are no defaults in code, so each number has one home, the YAML.
    Raises ParameterError naming the parameter, the value and the range.
    """
    values: dict[str, Any] = {}
    for name, spec in field_specs(cls, prefix):
        try:
            node.declare_parameter(name, _ROS_TYPES[spec.kind], descriptor_for(name, spec))
            value = node.get_parameter(name).value
        except ParameterUninitializedException:
            raise ParameterError(
                f"parameter '{name}' is missing from the parameter file; expected {spec.kind.__name__} "
                f"in {spec.describe_range()} ({spec.description})"
            ) from None
        except InvalidParameterTypeException as exc:
            raise ParameterError(
                f"parameter '{name}' has the wrong type: expected {spec.kind.__name__} "
                f"in {spec.describe_range()} ({exc})"
            ) from None
        except InvalidParameterValueException as exc:
            raise ParameterError(f"parameter '{name}' refused: {exc}; allowed: {spec.describe_range()}") from None
        values[name] = value
    return build(cls, values, prefix)

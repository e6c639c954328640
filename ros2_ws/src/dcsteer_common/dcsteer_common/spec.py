"""Typed, range-checked parameter sets, loaded from ROS 2 parameter YAML.

A parameter set is a frozen dataclass whose fields carry their unit, their
allowed range and a description (:func:`quantity`, :func:`integer`,
:func:`flag`, :func:`choice`). Nested dataclasses give dotted ROS parameter
names (``pump.displacement_m3_rev``). The numbers themselves live only in the
YAML files installed to ``share/<pkg>/config``: a node declares the fields as
ROS parameters (:mod:`dcsteer_common.parameters`), a ROS-free batch run reads
the same file with :func:`load_yaml`, and both build the dataclass through
:func:`build`, which refuses a missing or out-of-range value with the
parameter's name, the value and the range.

This module does not import rclpy.
"""

from __future__ import annotations

import dataclasses
import math
import re
import signal
import typing
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any, TypeVar

import yaml

T = TypeVar("T")

_SPEC_KEY = "dcsteer_spec"


class _RosYamlLoader(yaml.SafeLoader):
    """YAML as rcl reads parameter files: ``1e9`` and ``1.0e-3`` are floats.

    PyYAML follows YAML 1.1, where a float needs a dot and a signed
    exponent, so ``1.0e9`` would be a string; rcl (libyaml + strtod) reads a
    double, and the two readers of one file must agree.
    """


_RosYamlLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(
        r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
        |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
        |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
        |[-+]?\.(?:inf|Inf|INF)
        |\.(?:nan|NaN|NAN))$""",
        re.X,
    ),
    list("-+0123456789."),
)


def parse_yaml(text: str) -> Any:
    """Parse parameter-file YAML with rcl's reading of numbers."""
    return yaml.load(text, Loader=_RosYamlLoader)


#: Parameters that rclpy gives every node: a parameter file may set them for the node, never for its core.
NODE_PARAMETERS = frozenset({"use_sim_time"})


#: The exit code of a node that refused its parameters (it never ran), and of a launch whose only failures
#: were such refusals; a crash is 1.
REFUSED_EXIT_CODE = 2
#: The signal on which a node's process writes every thread's Python stack to stderr (faulthandler): the
#: launcher sends it to a process that did not stop in time, before it kills it.
STACKS_SIGNAL = signal.SIGUSR1


class ParameterError(ValueError):
    """A parameter is missing, of the wrong type or outside its range."""


@dataclasses.dataclass(frozen=True)
class FieldSpec:
    """What a parameter field allows: kind, unit, range, meaning."""

    kind: type
    description: str
    unit: str = ""
    low: float | None = None
    high: float | None = None
    choices: tuple[str, ...] = ()
    read_only: bool = True

    def describe_range(self) -> str:
        """The allowed values in words, for error messages and descriptors."""
        if self.choices:
            return "one of " + ", ".join(repr(c) for c in self.choices)
        if self.low is not None and self.high is not None:
            return f"[{self.low:g}, {self.high:g}]" + (f" {self.unit}" if self.unit else "")
        return f"any {self.kind.__name__}"

    def check(self, name: str, value: Any) -> Any:
        """Return ``value`` converted to the field's kind, or raise ParameterError."""
        if self.kind is bool:
            if not isinstance(value, bool):
                raise ParameterError(f"parameter '{name}' = {value!r} must be true or false ({self.description})")
            return value
        if self.kind is str:
            if not isinstance(value, str) or (self.choices and value not in self.choices):
                raise ParameterError(
                    f"parameter '{name}' = {value!r} is not allowed: {self.describe_range()} ({self.description})"
                )
            return value
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ParameterError(
                f"parameter '{name}' = {value!r} must be a number in {self.describe_range()} ({self.description})"
            )
        if self.kind is int and not float(value).is_integer():
            raise ParameterError(f"parameter '{name}' = {value!r} must be a whole number in {self.describe_range()}")
        number = int(value) if self.kind is int else float(value)
        if not math.isfinite(number):
            raise ParameterError(f"parameter '{name}' = {value!r} is not finite; allowed: {self.describe_range()}")
        if (self.low is not None and number < self.low) or (self.high is not None and number > self.high):
            raise ParameterError(
                f"parameter '{name}' = {number:g} is outside its range {self.describe_range()} ({self.description})"
            )
        return number


def quantity(low: float, high: float, unit: str, description: str, *, read_only: bool = True) -> Any:
    """A float parameter in ``[low, high]`` of the given unit."""
    spec = FieldSpec(float, description, unit, float(low), float(high), read_only=read_only)
    return dataclasses.field(metadata={_SPEC_KEY: spec})


def integer(low: int, high: int, unit: str, description: str, *, read_only: bool = True) -> Any:
    """An integer parameter in ``[low, high]``."""
    spec = FieldSpec(int, description, unit, low, high, read_only=read_only)
    return dataclasses.field(metadata={_SPEC_KEY: spec})


def flag(description: str, *, read_only: bool = True) -> Any:
    """A boolean parameter."""
    return dataclasses.field(metadata={_SPEC_KEY: FieldSpec(bool, description, read_only=read_only)})


def choice(choices: tuple[str, ...], description: str, *, read_only: bool = True) -> Any:
    """A string parameter that must be one of ``choices``."""
    spec = FieldSpec(str, description, choices=choices, read_only=read_only)
    return dataclasses.field(metadata={_SPEC_KEY: spec})


def text(description: str, *, read_only: bool = True) -> Any:
    """A free string parameter (a path, a name)."""
    return dataclasses.field(metadata={_SPEC_KEY: FieldSpec(str, description, read_only=read_only)})


def field_specs(cls: type, prefix: str = "") -> Iterator[tuple[str, FieldSpec]]:
    """Yield ``(dotted_name, spec)`` for every leaf field of a parameter dataclass."""
    hints = typing.get_type_hints(cls)
    for fld in dataclasses.fields(cls):
        name = f"{prefix}{fld.name}"
        hint = hints[fld.name]
        if dataclasses.is_dataclass(hint):
            yield from field_specs(typing.cast(type, hint), f"{name}.")
        elif _SPEC_KEY in fld.metadata:
            yield name, fld.metadata[_SPEC_KEY]
        else:
            raise TypeError(f"{cls.__name__}.{fld.name} has no unit/range spec (use quantity(), integer(), ...)")


def build(cls: type[T], values: Mapping[str, Any], prefix: str = "") -> T:
    """Build the dataclass ``cls`` from a flat mapping of dotted names.

    Raises ParameterError naming the first missing or invalid parameter;
    names in ``values`` that ``cls`` does not know are refused too, since a
    misspelt parameter would otherwise silently keep its old meaning.
    """
    known = {name for name, _ in field_specs(cls, prefix)}
    unknown = sorted(k for k in values if k.startswith(prefix) and k not in known and k not in NODE_PARAMETERS)
    if unknown:
        raise ParameterError(f"unknown parameter(s) {', '.join(unknown)} for {cls.__name__}")
    return _build(cls, values, prefix)


def _build(cls: type[T], values: Mapping[str, Any], prefix: str) -> T:
    hints = typing.get_type_hints(cls)
    kwargs: dict[str, Any] = {}
    for fld in dataclasses.fields(cls):  # type: ignore[arg-type]
        name = f"{prefix}{fld.name}"
        hint = hints[fld.name]
        if dataclasses.is_dataclass(hint):
            kwargs[fld.name] = _build(typing.cast(type, hint), values, f"{name}.")
            continue
        spec: FieldSpec = fld.metadata[_SPEC_KEY]
        if name not in values:
            raise ParameterError(
                f"parameter '{name}' is missing; expected {spec.kind.__name__} in {spec.describe_range()} "
                f"({spec.description})"
            )
        kwargs[fld.name] = spec.check(name, values[name])
    return cls(**kwargs)


def flatten(tree: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested YAML mappings to dotted ROS parameter names, as rcl does."""
    flat: dict[str, Any] = {}
    for key, value in tree.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            flat.update(flatten(value, f"{name}."))
        else:
            flat[name] = value
    return flat


def read_parameter_file(path: Path | str, node_name: str) -> dict[str, Any]:
    """The flat parameters a ROS 2 parameter YAML file gives ``node_name``.

    Entries under ``/**`` apply to every node, as with ``--params-file``;
    the node's own entries override them.
    """
    path = Path(path)
    try:
        document = parse_yaml(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise ParameterError(f"parameter file {path}: {exc}") from exc
    if not isinstance(document, Mapping):
        raise ParameterError(f"parameter file {path}: top level must map node names to ros__parameters")
    values: dict[str, Any] = {}
    for key in ("/**", node_name, node_name.lstrip("/"), "/" + node_name.lstrip("/")):
        entry = document.get(key)
        if isinstance(entry, Mapping) and isinstance(entry.get("ros__parameters"), Mapping):
            values.update(flatten(entry["ros__parameters"]))
    return values


def load_yaml(cls: type[T], path: Path | str, node_name: str, prefix: str = "") -> T:
    """Build ``cls`` from the entries a parameter file gives ``node_name`` (ROS-free runs)."""
    values = read_parameter_file(path, node_name)
    try:
        return build(cls, values, prefix)
    except ParameterError as exc:
        raise ParameterError(f"{path}: {exc}") from exc

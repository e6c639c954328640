"""Parameter sets declared on a real rclpy node: descriptors, ranges, refusals."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import pytest
import rclpy
from rclpy.context import Context
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions

from dcsteer_common.parameters import declare, refuse_undeclared
from dcsteer_common.spec import ParameterError, integer, quantity


@dataclass(frozen=True)
class Gains:
    gain_k1: float = quantity(0.0, 100.0, "1/s", "position feedback gain")
    window: int = integer(1, 50, "samples", "filter window")


@pytest.fixture
def context() -> Iterator[Context]:
    ctx = Context()
    rclpy.init(context=ctx, signal_handler_options=SignalHandlerOptions.NO)
    yield ctx
    rclpy.try_shutdown(context=ctx)


def _node(context: Context, **overrides: Any) -> Any:
    return rclpy.create_node(
        "gains_node", context=context,
        parameter_overrides=[Parameter(k, value=v) for k, v in overrides.items()],
    )


def test_declared_with_unit_range_and_read_only(context: Context) -> None:
    node = _node(context, gain_k1=12.5, window=4)
    gains = declare(node, Gains)
    assert gains == Gains(12.5, 4)
    descriptor = node.describe_parameter("gain_k1")
    assert descriptor.description == "position feedback gain [1/s]"
    assert descriptor.read_only
    assert (descriptor.floating_point_range[0].from_value, descriptor.floating_point_range[0].to_value) == (0.0, 100.0)
    assert node.describe_parameter("window").integer_range[0].to_value == 50
    node.destroy_node()


def test_out_of_range_value_refused_with_name_value_and_range(context: Context) -> None:
    node = _node(context, gain_k1=250.0, window=4)
    with pytest.raises(ParameterError) as refused:
        declare(node, Gains)
    text = str(refused.value)
    assert "gain_k1" in text and "250" in text and "[0, 100] 1/s" in text
    node.destroy_node()


def test_missing_and_mistyped_values_refused(context: Context) -> None:
    node = _node(context, window=4)
    with pytest.raises(ParameterError, match=r"'gain_k1' is missing from the parameter file; expected float in \[0"):
        declare(node, Gains)
    node.destroy_node()
    node = _node(context, gain_k1="fast", window=4)
    with pytest.raises(ParameterError, match="'gain_k1' has the wrong type: expected float"):
        declare(node, Gains)
    node.destroy_node()


SHARED = ("graph.", "limits.")


def test_a_value_that_names_no_parameter_is_refused(context: Context) -> None:
    node = _node(context, gain_k1=12.5, window=4, gain_k2=3.0)
    declare(node, Gains)
    said = r"node 'gains_node' has no parameter 'gain_k2' \(did you mean 'gain_k1'\?\): misspelt"
    with pytest.raises(ParameterError, match=said):
        refuse_undeclared(node, SHARED)
    node.destroy_node()


def test_shared_files_may_go_unused_but_not_misspelt_where_used(context: Context) -> None:
    """A node that reads no limits ignores the limits file; one that reads them refuses a stray name there."""
    node = _node(context, gain_k1=12.5, window=4, **{"limits.beta_max": 1.0, "graph.mode": "lockstep"})
    declare(node, Gains)
    refuse_undeclared(node, SHARED)
    node.destroy_node()
    node = _node(context, **{"limits.gain_k1": 1.0, "limits.window": 4, "limits.gain_k3": 2.0})
    declare(node, Gains, "limits.")
    with pytest.raises(ParameterError, match=r"has no parameter 'limits\.gain_k3'"):
        refuse_undeclared(node, SHARED)
    node.destroy_node()

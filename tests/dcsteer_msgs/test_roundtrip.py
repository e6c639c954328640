"""Every message of the contract crosses to another process and back unchanged."""

from __future__ import annotations

import importlib
import random
from pathlib import Path
from typing import Any

import pytest
import yaml

from dcsteer_bringup.launcher import Graph
from dcsteer_bringup.profile import load_profile

pytestmark = pytest.mark.graph

MSG_DIR = Path(__file__).resolve().parents[2] / "ros2_ws/src/dcsteer_msgs/msg"
TYPE_NAMES = sorted(p.stem for p in MSG_DIR.glob("*.msg"))


def _value(type_name: str, rng: random.Random) -> Any:
    if type_name in ("double", "float"):
        return rng.uniform(-1e6, 1e6)
    if type_name == "boolean":
        return rng.random() < 0.5
    if type_name in ("uint8", "octet"):
        return rng.randrange(256)
    if type_name == "uint32":
        return rng.randrange(2**29)
    if type_name == "uint64":
        return rng.randrange(2**63)
    if type_name in ("int32", "int64"):
        return rng.randrange(-(2**31), 2**31)
    if type_name == "string":
        return "".join(rng.choice("abcxyz_ÄÖ/") for _ in range(rng.randrange(12)))
    if type_name.startswith("sequence<"):
        inner, _, bound = type_name[len("sequence<"):-1].partition(", ")
        count = rng.randrange(int(bound) + 1 if bound else 6)
        return [_value(inner, rng) for _ in range(count)]
    package, name = type_name.split("/")
    return _filled(getattr(importlib.import_module(f"{package}.msg"), name), rng)


def _filled(msg_type: Any, rng: random.Random) -> Any:
    msg = msg_type()
    for field, field_type in msg_type.get_fields_and_field_types().items():
        setattr(msg, field, _value(field_type, rng))
    return msg


def test_every_contract_message_crosses_processes_unchanged(tmp_path: Path, ros_node: Any, spin: Any) -> None:
    from dcsteer_msgs import msg as contract

    assert len(TYPE_NAMES) >= 18
    routes = [f"dcsteer_msgs/msg/{name} /rt/in/{name} /rt/out/{name}" for name in TYPE_NAMES]
    (tmp_path / "relay.yaml").write_text(yaml.safe_dump({"echo": {"ros__parameters": {"routes": routes}}}))
    (tmp_path / "profile.yaml").write_text(yaml.safe_dump({
        "nodes": [{"name": "echo", "package": "dcsteer_bag", "executable": "topic_relay",
                   "parameters": ["relay.yaml"]}],
    }))
    graph = Graph(load_profile(str(tmp_path / "profile.yaml")))
    rng = random.Random(7)
    sent = {name: [_filled(getattr(contract, name), rng) for _ in range(3)] for name in TYPE_NAMES}
    received: dict[str, list[Any]] = {name: [] for name in TYPE_NAMES}
    publishers = {}
    for name in TYPE_NAMES:
        msg_type = getattr(contract, name)
        publishers[name] = ros_node.create_publisher(msg_type, f"/rt/in/{name}", 10)
        ros_node.create_subscription(msg_type, f"/rt/out/{name}", received[name].append, 10)
    graph.start()
    try:
        graph.wait_ready()
        assert spin(ros_node, lambda: all(p.get_subscription_count() > 0 for p in publishers.values()), 10.0)
        assert spin(ros_node, lambda: all(ros_node.count_publishers(f"/rt/out/{n}") > 0 for n in TYPE_NAMES), 10.0)
        spin(ros_node, lambda: False, 0.5)  # let discovery of the reverse path settle
        for name in TYPE_NAMES:
            for msg in sent[name]:
                publishers[name].publish(msg)
        assert spin(ros_node, lambda: all(len(received[n]) == 3 for n in TYPE_NAMES), 15.0), {
            n: len(v) for n, v in received.items()
        }
    finally:
        graph.stop()
    for name in TYPE_NAMES:
        assert received[name] == sent[name], name

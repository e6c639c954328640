"""Message classes from their ROS names ("pkg/msg/Type"), without rosidl_runtime_py."""

from __future__ import annotations

import importlib
from typing import Any


def message_class(type_name: str) -> Any:
    """The Python class of ``pkg/msg/Type``; ValueError names what is wrong."""
    parts = type_name.split("/")
    if len(parts) != 3 or parts[1] != "msg" or not all(parts):
        raise ValueError(f"message type {type_name!r} is not of the form pkg/msg/Type")
    package, _, name = parts
    try:
        module = importlib.import_module(f"{package}.msg")
    except ImportError as exc:
        raise ValueError(f"message type {type_name!r}: package {package!r} not found ({exc})") from None
    try:
        return getattr(module, name)
    except AttributeError:
        raise ValueError(f"message type {type_name!r}: {package} has no message {name!r}") from None

"""Full message definitions as rosbag2 stores them in MCAP schemas (encoding "ros2msg").

The type's own .msg text, then every type it uses, each once, introduced by a
line of 80 "=" and ``MSG: pkg/msg/Type``.
"""

from __future__ import annotations

import functools
import re
from pathlib import Path

PRIMITIVES = frozenset({
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
    "int32", "uint32", "int64", "uint64", "string", "wstring",
})
SEPARATOR = "=" * 80
_ARRAY = re.compile(r"\[[^\]]*\]$")
_CONSTANT = re.compile(r"^\S+\s+[A-Z][A-Z0-9_]*\s*=")
_BOUNDED_STRING = re.compile(r"^(w?string)<=\d+$")


def msg_file(type_name: str) -> Path:
    """The installed .msg file of ``pkg/msg/Type``."""
    from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

    package, _, name = type_name.split("/")
    try:
        share = Path(get_package_share_directory(package))
    except PackageNotFoundError:
        raise ValueError(f"message type {type_name!r}: package {package!r} is not installed") from None
    path = share / "msg" / f"{name}.msg"
    if not path.is_file():
        raise ValueError(f"message type {type_name!r}: no definition at {path}")
    return path


def field_types(text: str, package: str) -> list[str]:
    """The non-primitive types ``pkg/msg/Type`` that a .msg text uses, in order."""
    used: list[str] = []
    for raw in text.splitlines():
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        if _CONSTANT.match(line):
            continue
        type_token = line.split()[0]
        base = _BOUNDED_STRING.sub(r"\1", _ARRAY.sub("", type_token))
        if base in PRIMITIVES:
            continue
        parts = base.split("/")
        full = {1: f"{package}/msg/{base}", 2: f"{parts[0]}/msg/{parts[-1]}", 3: base}[len(parts)]
        if full not in used:
            used.append(full)
    return used


@functools.cache
def full_definition(type_name: str) -> str:
    """The definition text rosbag2 writes for ``type_name`` (cached per type)."""
    main_text = msg_file(type_name).read_text()
    parts = [main_text.rstrip("\n")]
    seen = {type_name}
    pending = field_types(main_text, type_name.split("/", maxsplit=1)[0])
    while pending:
        dependency = pending.pop(0)
        if dependency in seen:
            continue
        seen.add(dependency)
        text = msg_file(dependency).read_text()
        parts.append(f"{SEPARATOR}\nMSG: {dependency}\n{text.rstrip(chr(10))}")
        pending.extend(field_types(text, dependency.split("/")[0]))
    return "\n".join(parts) + "\n"

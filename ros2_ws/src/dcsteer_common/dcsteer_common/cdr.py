"""ROS messages to CDR bytes with their alignment padding zeroed: one message is the same bytes every time.

rclpy's ``serialize_message`` hands ``rmw_serialize`` a fresh, uninitialized
buffer, so the padding that CDR puts before an 8-byte field is whatever the
heap held there (one ActuatorState, three processes: three different byte
strings), and it ends the message at its last byte where a DDS payload is
padded to a multiple of 4. A DDS write pads in zeroed payload memory, so
bags written from DDS are the same from run to run. :class:`CdrSerializer` calls the same
``rmw_serialize`` of the process's RMW, through the message type's own
conversion functions (as rclpy does), into a buffer it keeps zeroed; a
message of numbers and strings only (every message the 1 kHz chain sends) it
packs itself with :mod:`struct`, to the same bytes, several times faster.
"""

from __future__ import annotations

import ctypes
import importlib
import operator
import os
import struct
import sys
from array import array
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from rosidl_parser.definition import (
    AbstractNestedType,
    AbstractString,
    AbstractWString,
    Array,
    BasicType,
    NamespacedType,
)

# Every call keeps the GIL (PYFUNCTYPE, PyDLL): each call is a few microseconds, and a call that released it
# would hand the GIL to another thread of the process (the CAN bridge's receiver) and wait to get it back.
_api = ctypes.pythonapi
_api.PyCapsule_GetPointer.restype = ctypes.c_void_p
_api.PyCapsule_GetPointer.argtypes = [ctypes.py_object, ctypes.c_char_p]
_CREATE = ctypes.PYFUNCTYPE(ctypes.c_void_p)
_CONVERT = ctypes.PYFUNCTYPE(ctypes.c_bool, ctypes.py_object, ctypes.c_void_p)  # raises what a failure sets
_DESTROY = ctypes.PYFUNCTYPE(None, ctypes.c_void_p)
_memset = ctypes.PYFUNCTYPE(ctypes.c_void_p, ctypes.c_void_p, ctypes.c_int, ctypes.c_size_t)(
    ctypes.cast(ctypes.memset, ctypes.c_void_p).value or 0)


#: struct codes of the CDR primitives (little endian, packed: the padding is written explicitly).
_PRIMITIVE_CODES = {"boolean": "?", "octet": "c", "float": "f", "double": "d", "int8": "b", "uint8": "B",
                    "int16": "h", "uint16": "H", "int32": "i", "uint32": "I", "int64": "q", "uint64": "Q"}
_ENCAPSULATION = b"\x00\x01\x00\x00"  # CDR, little endian
_LENGTH = struct.Struct("<I")
_PADS = tuple(bytes(n) for n in range(8))
#: rclpy keeps a number sequence as an array.array, whose bytes on a little-endian host are CDR's.
_ARRAY_BYTES_ARE_CDR = sys.byteorder == "little"


@dataclass(frozen=True)
class _NumberRun:
    """Consecutive number fields: one Struct for each phase of the run's start against 8-byte alignment."""

    values: Callable[[Any], tuple[Any, ...]]
    structs: tuple[struct.Struct, ...]


@dataclass(frozen=True)
class _Text:
    value: Callable[[Any], str]


@dataclass(frozen=True)
class _Elements:
    """A sequence (``counted``) or a fixed array of numbers (struct ``code``), strings or messages (``plan``)."""

    value: Callable[[Any], Any]
    counted: bool
    code: str = ""
    plan: list[_Part] | None = None
    size: int = field(init=False)  # bytes of one number: read for every sequence packed, so computed once

    def __post_init__(self) -> None:
        object.__setattr__(self, "size", struct.calcsize("<" + self.code))


_Part = _NumberRun | _Text | _Elements


def _element(slot: Any) -> str | list[_Part] | None:
    """An element's struct code, "" for a string, a message's plan; None for a type the packer cannot write."""
    if isinstance(slot, BasicType):
        return _PRIMITIVE_CODES.get(slot.typename)
    if isinstance(slot, AbstractString):
        return None if isinstance(slot, AbstractWString) else ""
    if isinstance(slot, NamespacedType):
        return _packing_plan(_message_class(slot))
    return None


def _message_class(slot: NamespacedType) -> Any:
    return getattr(importlib.import_module(".".join(slot.namespaces)), slot.name)


def _leaves(msg_type: Any, prefix: str = "") -> list[tuple[str, Any]] | None:
    """(dotted path, struct code of a number | "" of a string | an _Elements) of each field in CDR order,
    nested messages flattened; None if a field is of a kind the packer cannot write (a wide string, a char)."""
    leaves: list[tuple[str, Any]] = []
    for name, slot in zip(msg_type.get_fields_and_field_types(), msg_type.SLOT_TYPES, strict=True):
        path = f"{prefix}_{name}"  # the slot behind the field's property: read without a Python call
        if isinstance(slot, NamespacedType):
            inner = _leaves(_message_class(slot), path + ".")
            if inner is None:
                return None
            leaves += inner
            continue
        if isinstance(slot, AbstractNestedType):
            element = _element(slot.value_type)
            if element is None:
                return None
            counted = not isinstance(slot, Array)
            leaves.append((path, _Elements(operator.attrgetter(path), counted, *(
                (element, None) if isinstance(element, str) else ("", element)))))
            continue
        code = _element(slot)
        if not isinstance(code, str):
            return None
        leaves.append((path, code))
    return leaves


def _number_run(fields: list[tuple[str, str]]) -> _NumberRun:
    structs = []
    for phase in range(8):
        codes, offset = ["<"], phase
        for _, code in fields:
            size = struct.calcsize("<" + code)
            pad = -offset % size  # CDR aligns a primitive to its size, relative to the payload's start
            codes.append("x" * pad + code)
            offset += pad + size
        structs.append(struct.Struct("".join(codes)))
    get = operator.attrgetter(*(path for path, _ in fields))
    values = (lambda msg: (get(msg),)) if len(fields) == 1 else get
    return _NumberRun(values, tuple(structs))


def _packing_plan(msg_type: Any) -> list[_Part] | None:
    """How :func:`_pack_into` writes ``msg_type``: consecutive numbers packed by one Struct, then each
    string or sequence; None for a type with a field it cannot write."""
    leaves = _leaves(msg_type)
    if leaves is None:
        return None
    plan: list[_Part] = []
    run: list[tuple[str, str]] = []
    for path, kind in leaves:
        if isinstance(kind, str) and kind:
            run.append((path, kind))
            continue
        if run:
            plan.append(_number_run(run))
            run = []
        plan.append(kind if isinstance(kind, _Elements) else _Text(operator.attrgetter(path)))
    if run:
        plan.append(_number_run(run))
    return plan


def _pack_text(out: bytearray, value: str) -> None:
    text = value.encode()
    out += _PADS[-(len(out) - 4) % 4]
    out += _LENGTH.pack(len(text) + 1)
    out += text
    out.append(0)


def _pack_elements(out: bytearray, part: _Elements, values: Any) -> None:
    if part.counted:
        out += _PADS[-(len(out) - 4) % 4]
        out += _LENGTH.pack(len(values))
    if part.plan is not None:
        for value in values:
            _pack_into(out, part.plan, value)
    elif not part.code:
        for value in values:
            _pack_text(out, value)
    elif len(values):
        out += _PADS[-(len(out) - 4) % part.size]
        if part.code in "Bc":
            out += bytes(values)
        elif _ARRAY_BYTES_ARE_CDR and isinstance(values, array) and values.itemsize == part.size:
            out += values.tobytes()
        else:
            out += struct.pack(f"<{len(values)}{part.code}", *values)


def _pack_into(out: bytearray, plan: list[_Part], msg: Any) -> None:
    """``msg`` appended to ``out`` (which starts with the 4-byte encapsulation) as CDR, padding zeroed."""
    for part in plan:
        if isinstance(part, _NumberRun):
            out += part.structs[(len(out) - 4) % 8].pack(*part.values(msg))
        elif isinstance(part, _Text):
            _pack_text(out, part.value(msg))
        else:
            _pack_elements(out, part, part.value(msg))


def _pack(plan: list[_Part], msg: Any) -> bytes:
    """``msg`` as a DDS payload: encapsulation, CDR with zero padding, the end padded to 4 bytes."""
    out = bytearray(_ENCAPSULATION)
    _pack_into(out, plan, msg)
    out += _PADS[-len(out) % 4]
    return bytes(out)


class _Allocator(ctypes.Structure):
    _fields_ = [("allocate", ctypes.c_void_p), ("deallocate", ctypes.c_void_p), ("reallocate", ctypes.c_void_p),
                ("zero_allocate", ctypes.c_void_p), ("state", ctypes.c_void_p)]


class _SerializedMessage(ctypes.Structure):
    """rcutils_uint8_array_t (rmw_serialized_message_t)."""

    _fields_ = [("buffer", ctypes.c_void_p), ("buffer_length", ctypes.c_size_t),
                ("buffer_capacity", ctypes.c_size_t), ("allocator", _Allocator)]


@dataclass(frozen=True)
class _TypeFunctions:
    create: Any
    convert: Any
    destroy: Any
    type_support: int


def _capsule(metaclass: Any, name: str) -> int:
    pointer = _api.PyCapsule_GetPointer(getattr(metaclass, name), None)
    if not pointer:
        raise RuntimeError(f"{metaclass.__name__}.{name} holds no pointer")
    return int(pointer)


class CdrSerializer:
    """Serializes messages as DDS would write them, padding zeroed; one per thread (it owns a buffer).

    Parameters
    ----------
    capacity_bytes : int
        The buffer kept for one message, bytes; a larger message grows it (and is serialized again into
        the zeroed larger buffer).
    """

    def __init__(self, capacity_bytes: int = 1 << 16) -> None:
        self._rcutils = ctypes.PyDLL("librcutils.so")
        self._rcutils.rcutils_get_default_allocator.restype = _Allocator
        self._rcutils.rcutils_uint8_array_init.argtypes = [ctypes.POINTER(_SerializedMessage), ctypes.c_size_t,
                                                           ctypes.POINTER(_Allocator)]
        rmw_name = os.environ.get("RMW_IMPLEMENTATION") or "rmw_fastrtps_cpp"
        self._rmw = ctypes.PyDLL(f"lib{rmw_name}.so")
        self._rmw.rmw_serialize.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.POINTER(_SerializedMessage)]
        self._rcutils.rcutils_uint8_array_resize.argtypes = [ctypes.POINTER(_SerializedMessage), ctypes.c_size_t]
        self._message = _SerializedMessage()
        allocator = self._rcutils.rcutils_get_default_allocator()
        if self._rcutils.rcutils_uint8_array_init(ctypes.byref(self._message), capacity_bytes,
                                                  ctypes.byref(allocator)) != 0:
            raise MemoryError(f"no buffer of {capacity_bytes} bytes for serializing")
        _memset(self._message.buffer, 0, capacity_bytes)
        self._capacity = capacity_bytes
        self._types: dict[type, _TypeFunctions] = {}
        self._plans: dict[type, list[_Part] | None] = {}

    def _grow(self, capacity_bytes: int) -> None:
        """The buffer (as rmw_serialize left it) resized to ``capacity_bytes``, all zeros."""
        self._message.buffer_capacity = self._message.buffer_length
        if self._rcutils.rcutils_uint8_array_resize(ctypes.byref(self._message), capacity_bytes) != 0:
            raise MemoryError(f"no buffer of {capacity_bytes} bytes for serializing")
        _memset(self._message.buffer, 0, capacity_bytes)
        self._capacity = capacity_bytes

    def _functions(self, msg_type: type) -> _TypeFunctions:
        metaclass: Any = type(msg_type)
        if getattr(metaclass, "_TYPE_SUPPORT", None) is None:
            metaclass.__import_type_support__()
        functions = _TypeFunctions(_CREATE(_capsule(metaclass, "_CREATE_ROS_MESSAGE")),
                                   _CONVERT(_capsule(metaclass, "_CONVERT_FROM_PY")),
                                   _DESTROY(_capsule(metaclass, "_DESTROY_ROS_MESSAGE")),
                                   _capsule(metaclass, "_TYPE_SUPPORT"))
        self._types[msg_type] = functions
        return functions

    def serialize(self, msg: Any) -> bytes:
        """``msg`` in CDR (with its encapsulation header) as a DDS write carries it: rclpy's serialize_message
        with the padding zeroed and the end padded to a multiple of 4 bytes."""
        msg_type = type(msg)
        plan = self._plans[msg_type] if msg_type in self._plans else self._plans.setdefault(
            msg_type, _packing_plan(msg_type))
        if plan is not None:
            return _pack(plan, msg)
        return self.serialize_by_rmw(msg)

    def serialize_by_rmw(self, msg: Any) -> bytes:
        """:meth:`serialize` through the RMW's own ``rmw_serialize``, for a message of any type."""
        functions = self._types.get(type(msg)) or self._functions(type(msg))
        ros_message = functions.create()
        if not ros_message:
            raise MemoryError(f"no memory for a {type(msg).__name__}")
        try:
            functions.convert(msg, ros_message)
            out = self._message
            while True:
                buffer = out.buffer
                out.buffer_capacity = self._capacity  # rmw_serialize sets it to the message's length
                code = self._rmw.rmw_serialize(ros_message, functions.type_support, ctypes.byref(out))
                if code != 0:
                    raise RuntimeError(f"rmw_serialize of a {type(msg).__name__} failed (rmw_ret_t {code})")
                if out.buffer == buffer:
                    break
                # It grew the buffer, whose new bytes are not zeroed: serialize again into a zeroed one.
                self._grow(max(2 * self._capacity, out.buffer_length))
            length = out.buffer_length
            # A DDS payload ends padded with zeros to a multiple of 4 bytes (CDR's encapsulation); so does this.
            data = ctypes.string_at(out.buffer, length) + bytes(-length % 4)
            _memset(out.buffer, 0, length)
            return data
        finally:
            functions.destroy(ros_message)

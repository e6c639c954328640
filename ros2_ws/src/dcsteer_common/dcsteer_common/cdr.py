"""ROS messages to CDR bytes with their alignment padding zeroed: one message is the same bytes every time.

rclpy's ``serialize_message`` hands ``rmw_serialize`` a fresh, uninitialized
buffer, so the padding that CDR puts before an 8-byte field is whatever the
heap held there (one ActuatorState, three processes: three different byte
strings), and it ends the message at its last byte where a DDS payload is
padded to a multiple of 4. A DDS write pads in zeroed payload memory, so
bags written from DDS are the same from run to run. :class:`CdrSerializer` calls the same
``rmw_serialize`` of the process's RMW, through the message type's own
conversion functions (as rclpy does), into a buffer it keeps zeroed.
"""

from __future__ import annotations

import ctypes
import os
from dataclasses import dataclass
from typing import Any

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

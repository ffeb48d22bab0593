"""ROS 2 message and service classes generated from rosbags' ROS2_JAZZY typestore.

Every type in the typestore gets an rclpy-like class: keyword construction with ROS
defaults, constants as class attributes, numeric arrays held as numpy arrays. The CDR
codec is rosbags' own generated serializer, so bytes equal ROS 2's by construction.
No middleware import here: both backends and the tools share this module.
"""

from __future__ import annotations

import keyword
import struct
from functools import lru_cache
from types import SimpleNamespace
from typing import Any, ClassVar

import numpy as np
from rosbags.typesys import Stores, get_typestore, get_types_from_msg
from rosbags.typesys.base import Nodetype
from rosbags.typesys.store import Typestore

# Services are not in the typestore; these are the definitions of ros2/common_interfaces
# and ros2/rcl_interfaces (jazzy). Empty halves are one uint8, as rosidl generates them.
_EMPTY = "uint8 structure_needs_at_least_one_member\n"
_SERVICES: dict[str, tuple[str, str]] = {
    "std_srvs/srv/Empty": (_EMPTY, _EMPTY),
    "std_srvs/srv/Trigger": (_EMPTY, "bool success\nstring message\n"),
    "std_srvs/srv/SetBool": ("bool data\n", "bool success\nstring message\n"),
    # rcl_interfaces (jazzy): the parameter services every node offers (`ros2 param`).
    "rcl_interfaces/srv/ListParameters": (
        "string[] prefixes\nuint64 depth\n",
        "rcl_interfaces/ListParametersResult result\n"),
    "rcl_interfaces/srv/GetParameters": (
        "string[] names\n", "rcl_interfaces/ParameterValue[] values\n"),
    "rcl_interfaces/srv/SetParameters": (
        "rcl_interfaces/Parameter[] parameters\n", "rcl_interfaces/SetParametersResult[] results\n"),
    "rcl_interfaces/srv/SetParametersAtomically": (
        "rcl_interfaces/Parameter[] parameters\n", "rcl_interfaces/SetParametersResult result\n"),
    "rcl_interfaces/srv/DescribeParameters": (
        "string[] names\n", "rcl_interfaces/ParameterDescriptor[] descriptors\n"),
    "rcl_interfaces/srv/GetParameterTypes": ("string[] names\n", "uint8[] types\n"),
}

# rmw_dds_common (jazzy): the node graph topic `ros_discovery_info`.
_GRAPH_TYPES = {
    "rmw_dds_common/msg/Gid": "char[16] data\n",
    "rmw_dds_common/msg/NodeEntitiesInfo": (
        "string<=256 node_namespace\nstring<=256 node_name\n"
        "rmw_dds_common/Gid[] reader_gid_seq\nrmw_dds_common/Gid[] writer_gid_seq\n"
    ),
    "rmw_dds_common/msg/ParticipantEntitiesInfo": (
        "rmw_dds_common/Gid gid\nrmw_dds_common/NodeEntitiesInfo[] node_entities_info_seq\n"
    ),
}

# Non-zero defaults declared in common_interfaces .msg files (rosbags drops defaults).
_FIELD_DEFAULTS: dict[tuple[str, str], Any] = {
    ("geometry_msgs/msg/Quaternion", "w"): 1.0,  # geometry_msgs/msg/Quaternion.msg: float64 w 1
}

_DTYPES = {
    "bool": np.bool_, "int8": np.int8, "uint8": np.uint8, "byte": np.uint8, "char": np.uint8,
    "int16": np.int16, "uint16": np.uint16, "int32": np.int32, "uint32": np.uint32,
    "int64": np.int64, "uint64": np.uint64, "float32": np.float32, "float64": np.float64,
}


class MessageError(ValueError):
    """An unknown type name or a value that does not fit a field."""


class Message:
    """Base of every generated message class (rclpy-like)."""

    __slots__ = ()
    __msgtype__: ClassVar[str] = ""
    _fields: ClassVar[tuple[str, ...]] = ()
    _arrays: ClassVar[dict[str, Any]] = {}  # field -> numpy dtype, for numeric arrays
    _defaults: ClassVar[dict[str, Any]] = {}  # field -> callable returning a default

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        if len(args) > len(self._fields):
            raise TypeError(f"{self.__msgtype__} takes at most {len(self._fields)} fields")
        values = dict(zip(self._fields, args))
        unknown = set(kwargs) - set(self._fields)
        if unknown:
            raise TypeError(f"{self.__msgtype__} has no field(s) {', '.join(sorted(unknown))}")
        values.update(kwargs)
        for name in self._fields:
            if name in values:
                setattr(self, name, values[name])
            else:
                object.__setattr__(self, name, self._defaults[name]())

    def __eq__(self, other: object) -> bool:
        if type(other) is not type(self):
            return NotImplemented
        return all(_equal(getattr(self, f), getattr(other, f)) for f in self._fields)

    def __repr__(self) -> str:
        body = ", ".join(f"{f}={getattr(self, f)!r}" for f in self._fields)
        return f"{self.__msgtype__.replace('/msg/', '.msg.')}({body})"

    @classmethod
    def get_fields_and_field_types(cls) -> dict[str, str]:
        """Field names and ROS type strings, as rclpy messages offer."""
        return dict(cls._field_types)  # type: ignore[attr-defined]


class ArrayMessage(Message):
    """A message with numeric array fields: assigned lists become numpy arrays, as
    rclpy turns them into array.array. (Other messages keep plain, fast attributes.)"""

    __slots__ = ()

    def __setattr__(self, name: str, value: Any) -> None:
        dtype = self._arrays.get(name)
        if dtype is not None and not (isinstance(value, np.ndarray) and value.dtype == dtype):
            value = _to_array(value, dtype)
        object.__setattr__(self, name, value)


def _to_array(value: Any, dtype: Any) -> np.ndarray:
    if isinstance(value, (bytes, bytearray, memoryview)):
        return np.frombuffer(value, dtype=np.uint8).astype(dtype, copy=False)
    return np.asarray(value, dtype=dtype).reshape(-1)


def _equal(a: Any, b: Any) -> bool:
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return bool(np.array_equal(a, b))
    return bool(a == b)


class _Registry:
    """The typestore plus one generated class per message type."""

    def __init__(self) -> None:
        self.store = get_typestore(Stores.ROS2_JAZZY)
        extra: dict[str, Any] = {}
        for name, text in _GRAPH_TYPES.items():
            extra.update(get_types_from_msg(text, name))
        for srv, (request, response) in _SERVICES.items():
            for half, text in (("_Request", request), ("_Response", response)):
                # rosbags parses .msg text only; parse as msg, file under the srv name.
                parsed = get_types_from_msg(text, srv.replace("/srv/", "/msg/") + half)
                extra[srv + half] = next(iter(parsed.values()))
        self.store.register(extra)
        self.classes: dict[str, type[Message]] = {}

    def get(self, name: str) -> type[Message]:
        if name not in self.classes:
            if name not in self.store.fielddefs:
                raise MessageError(f"unknown message type '{name}'")
            self.classes[name] = self._generate(name)
            # rosbags' deserializer builds its result with store.types[name](*values).
            self.store.types[name] = self.classes[name]
            self.store.cache.pop(name, None)
        return self.classes[name]

    def _generate(self, name: str) -> type[Message]:
        consts, fields = self.store.fielddefs[name]
        for nested in _nested_types(fields):
            self.get(nested)  # before rosbags builds a decoder that would use its own class
        attrs: dict[str, Any] = {c[0]: c[2] for c in consts}
        names = tuple(f for f, _ in fields)
        defaults: dict[str, Any] = {}
        arrays: dict[str, Any] = {}
        for field, desc in fields:
            defaults[field], dtype = self._default(name, field, desc)
            if dtype is not None:
                arrays[field] = dtype
        attrs.update(
            __slots__=names, __msgtype__=name, _fields=names, _arrays=arrays,
            _defaults=defaults, _field_types={f: _type_string(d) for f, d in fields},
        )
        base = ArrayMessage if arrays else Message
        return type(name.rsplit("/", 1)[-1], (base,), attrs)

    def _default(self, owner: str, field: str, desc: Any) -> tuple[Any, Any]:
        kind, rest = desc
        if kind == Nodetype.BASE:
            base = rest[0]
            value = _FIELD_DEFAULTS.get((owner, field), _zero(base))
            return (lambda: value), None
        if kind == Nodetype.NAME:
            return (lambda: self.get(rest)()), None
        (inner_kind, inner), length = rest
        if inner_kind == Nodetype.BASE and inner[0] in _DTYPES:
            dtype = _DTYPES[inner[0]]
            size = length if kind == Nodetype.ARRAY else 0
            return (lambda: np.zeros(size, dtype=dtype)), dtype
        if kind == Nodetype.SEQUENCE:
            return list, None
        if inner_kind == Nodetype.BASE:
            return (lambda: [""] * length), None
        return (lambda: [self.get(inner)() for _ in range(length)]), None


def _nested_types(fields: list[tuple[str, Any]]) -> list[str]:
    out = []
    for _, (kind, rest) in fields:
        if kind == Nodetype.NAME:
            out.append(rest)
        elif kind in (Nodetype.ARRAY, Nodetype.SEQUENCE) and rest[0][0] == Nodetype.NAME:
            out.append(rest[0][1])
    return out


def _zero(base: str) -> Any:
    if base == "bool":
        return False
    if base == "string":
        return ""
    return 0.0 if base.startswith("float") else 0


def _type_string(desc: Any) -> str:
    kind, rest = desc
    if kind == Nodetype.BASE:
        return rest[0] if not rest[1] else f"{rest[0]}<={rest[1]}"
    if kind == Nodetype.NAME:
        return rest.replace("/msg/", "/")
    inner, length = rest
    bracket = f"[{length}]" if kind == Nodetype.ARRAY else (f"[<={length}]" if length else "[]")
    return _type_string(inner) + bracket


@lru_cache(maxsize=1)
def registry() -> _Registry:
    """The process-wide registry (built once; the typestore takes ~50 ms to load)."""
    return _Registry()


def msg_type(name: str) -> type[Message]:
    """The class of ROS message `pkg/msg/Name` (also accepts `pkg/Name`)."""
    return registry().get(normalize_type_name(name))


class ServiceType:
    """A service type: `Request` and `Response` classes, like rclpy's srv modules."""

    def __init__(self, name: str) -> None:
        self.__srvtype__ = name
        self.Request = registry().get(name + "_Request")
        self.Response = registry().get(name + "_Response")

    def __repr__(self) -> str:
        return f"ServiceType({self.__srvtype__!r})"


@lru_cache(maxsize=None)
def srv_type(name: str) -> ServiceType:
    """The service type `pkg/srv/Name` (std_srvs Empty, Trigger, SetBool are defined)."""
    full = normalize_type_name(name, "srv")
    if full + "_Request" not in registry().store.fielddefs:
        raise MessageError(f"unknown service type '{name}'")
    return ServiceType(full)


def normalize_type_name(name: str, kind: str = "msg") -> str:
    """`pkg/Name` -> `pkg/msg/Name`; `pkg/msg/Name` is returned as it is."""
    parts = name.strip().split("/")
    if len(parts) == 2 and all(parts):
        return f"{parts[0]}/{kind}/{parts[1]}"
    if len(parts) == 3 and all(parts):
        return name.strip()
    raise MessageError(f"'{name}' is not a type name of the form pkg/{kind}/Name")


def type_name_of(cls_or_msg: Any) -> str:
    """The ROS type name of a message class or instance (ours or rclpy's)."""
    name = getattr(cls_or_msg, "__msgtype__", None)
    if name:
        return name
    cls = cls_or_msg if isinstance(cls_or_msg, type) else type(cls_or_msg)
    module = cls.__module__.split(".")  # rclpy: sensor_msgs.msg._joint_state
    return f"{module[0]}/{module[1]}/{cls.__name__}"


def dds_type_name(ros_type: str) -> str:
    """`pkg/msg/Name` -> `pkg::msg::dds_::Name_` (rmw_cyclonedds naming)."""
    pkg, kind, name = ros_type.split("/")
    return f"{pkg}::{kind}::dds_::{name}_"


def serialize(msg: Message) -> bytes:
    """CDR little-endian with encapsulation header, as ROS 2 puts it on the wire."""
    store = registry().store
    msgdef = _msgdef(msg.__msgtype__)
    size = 4 + msgdef.getsize_cdr(0, msg, store)
    buffer = bytearray(size)
    buffer[1] = 1  # encapsulation 00 01 00 00: CDR little-endian
    msgdef.serialize_cdr_le(memoryview(buffer)[4:], 0, msg, store)
    return bytes(buffer)


def deserialize(data: bytes | memoryview, ros_type: str) -> Message:
    """Decode CDR bytes into an instance of the generated class for `ros_type`."""
    if len(data) < 4 or bytes(data[:2]) not in (b"\x00\x00", b"\x00\x01"):
        raise MessageError(f"not CDR data for {ros_type} (bad encapsulation header)")
    msgdef = _msgdef(ros_type)
    decode = msgdef.deserialize_cdr_le if data[1] else msgdef.deserialize_cdr_be
    try:
        message, _ = decode(memoryview(data)[4:], 0, msgdef.cls, registry().store)
    except (struct.error, UnicodeDecodeError, ValueError, IndexError) as exc:
        raise MessageError(f"could not decode {ros_type}: {exc}") from None
    return message


@lru_cache(maxsize=None)
def _msgdef(ros_type: str) -> Any:
    """rosbags' generated codec for a type, looked up once (the hot path of every publish)."""
    registry().get(ros_type)
    return registry().store.get_msgdef(ros_type)


def type_hash(ros_type: str) -> str:
    """The REP 2011 type hash `RIHS01_<hex>` of a message type, as rosidl computes it."""
    registry().get(ros_type)
    return rihs01(registry().store.fielddefs, ros_type)


def rihs01(fielddefs: dict[str, Any], ros_type: str) -> str:
    """REP 2011 hash over rosbags-style field definitions. rosidl turns a .msg `char`
    into IDL `uint8` before hashing (rosidl_adapter's MSG_TYPE_TO_IDL), so `char` fields
    hash as uint8; rosbags keeps them as char, which gives different hashes."""
    return Typestore.hash_rihs01(  # type: ignore[arg-type]
        SimpleNamespace(fielddefs=_CharAsUint8(fielddefs)), ros_type)


class _CharAsUint8(dict):
    """A read-through view of field definitions with `char` read as `uint8`."""

    def __init__(self, fielddefs: dict[str, Any]) -> None:
        super().__init__()
        self._defs = fielddefs

    def __getitem__(self, name: str) -> Any:
        consts, fields = self._defs[name]
        return consts, [(f, _char_to_uint8(d)) for f, d in fields]

    def __contains__(self, name: object) -> bool:
        return name in self._defs


def _char_to_uint8(desc: Any) -> Any:
    kind, rest = desc
    if kind == Nodetype.BASE:
        return (kind, ("uint8", rest[1])) if rest[0] == "char" else desc
    if kind in (Nodetype.ARRAY, Nodetype.SEQUENCE):
        return (kind, (_char_to_uint8(rest[0]), rest[1]))
    return desc


def all_type_names() -> list[str]:
    """Every message type the registry knows."""
    return sorted(registry().store.fielddefs)


def field_names(cls: type[Message]) -> tuple[str, ...]:
    """Field names of a generated class, with Python keywords' trailing _ removed."""
    return tuple(f[:-1] if keyword.iskeyword(f[:-1]) else f for f in cls._fields)

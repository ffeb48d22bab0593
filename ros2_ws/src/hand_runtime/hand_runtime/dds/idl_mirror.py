"""Cyclone IdlStruct classes that mirror ROS message layouts, for discovery only.

Cyclone announces a topic's type (name and XTypes structure) from its IdlStruct; the
payload itself is encoded by rosbags (see `hand_runtime.messages`). A mirror must be
structurally exact so that other Cyclone participants with the same type match.
"""

from __future__ import annotations

import dataclasses
from functools import lru_cache
from typing import Any

from cyclonedds.idl import IdlMeta, IdlStruct
from cyclonedds.idl import types as t
from rosbags.typesys.base import Nodetype

from hand_runtime.messages import dds_type_name, registry

_BASE: dict[str, Any] = {
    # rosidl turns a .msg char into IDL uint8, so the DDS type has uint8 there.
    "bool": bool, "byte": t.byte, "char": t.uint8, "int8": t.int8, "uint8": t.uint8,
    "int16": t.int16, "uint16": t.uint16, "int32": t.int32, "uint32": t.uint32,
    "int64": t.int64, "uint64": t.uint64, "float32": t.float32, "float64": t.float64,
    "string": str,
}


def _field_type(desc: Any) -> Any:
    kind, rest = desc
    if kind == Nodetype.BASE:
        name, bound = rest
        return t.bounded_str[bound] if name == "string" and bound else _BASE[name]
    if kind == Nodetype.NAME:
        return mirror(rest)
    inner, length = rest
    if kind == Nodetype.ARRAY:
        return t.array[_field_type(inner), length]
    return t.sequence[_field_type(inner), length] if length else t.sequence[_field_type(inner)]


def make_struct(class_name: str, typename: str, fields: list[tuple[str, Any]]) -> type:
    """A dataclass IdlStruct named `typename` (DDS name) with the given members."""
    ns = IdlMeta.__prepare__(class_name, (IdlStruct,), typename=typename)
    for name, ftype in fields:
        ns["__annotations__"][name] = ftype
    cls = IdlMeta(class_name, (IdlStruct,), ns, typename=typename)
    return dataclasses.dataclass(cls)


@lru_cache(maxsize=None)
def mirror(ros_type: str, header: bool = False) -> type:
    """The IdlStruct for `ros_type`; `header` prepends rmw_cyclonedds' service header."""
    _, fields = registry().store.fielddefs[ros_type]
    members = [(name, _field_type(desc)) for name, desc in fields]
    if header:
        members = [("guid", t.uint64), ("seq", t.int64), *members]
    return make_struct(ros_type.rsplit("/", 1)[-1], dds_type_name(ros_type), members)

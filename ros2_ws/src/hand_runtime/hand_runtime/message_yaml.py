"""Messages to and from plain data and YAML, as `ros2 topic pub/echo` read and print them.

Works on rclpy's generated classes through their SLOT_TYPES (rosidl_parser definitions).
Hand-written because rosidl_runtime_py (set_message_fields, message_to_yaml) is not among
the ROS 2 wheels on PyPI; the errors name the field, as `ros2 topic pub` does.
"""

from __future__ import annotations

import array
import sys
from typing import Any

import numpy as np
import yaml
from rosidl_parser import definition as d

from hand_runtime.type_names import MessageError, msg_type, type_name_of


def _is_message(value: Any) -> bool:
    return hasattr(type(value), "get_fields_and_field_types")


def _type_label(t: Any) -> str:
    """An element type as rosidl_runtime_py names it in an array summary."""
    if isinstance(t, d.BasicType):
        return t.typename
    if isinstance(t, d.AbstractWString):
        return "wstring"
    if isinstance(t, d.AbstractString):
        return "string"
    if isinstance(t, d.NamespacedType):
        return "/".join(t.namespaced_name())
    return getattr(t, "name", "unknown")


def _array_summary(value: Any, t: Any) -> str:
    """`ros2 topic echo --no-arr`'s text for an array or sequence field (the wording of
    rosidl_runtime_py's message_to_yaml)."""
    label = _type_label(t.value_type)
    if isinstance(t, d.Array):
        return f"<array type: {label}[{t.size}]>"
    if isinstance(t, d.BoundedSequence):
        return f"<sequence type: {label}[{t.maximum_size}], length: {len(value)}>"
    return f"<sequence type: {label}, length: {len(value)}>"


def to_dict(msg: Any, no_arrays: bool = False) -> Any:
    """Nested dicts / lists / scalars, in field order; `no_arrays` summarises arrays and
    sequences as `ros2 topic echo --no-arr` does."""
    if _is_message(msg):
        out = {}
        for name, t in zip(msg.get_fields_and_field_types(), msg.SLOT_TYPES):
            value = getattr(msg, name)
            if no_arrays and isinstance(t, d.AbstractNestedType):
                out[name] = _array_summary(value, t)
            else:
                out[name] = to_dict(value, no_arrays)
        return out
    if isinstance(msg, (np.ndarray, array.array)):
        return msg.tolist()
    if isinstance(msg, (list, tuple)):
        return [to_dict(v, no_arrays) for v in msg]
    if isinstance(msg, bytes):  # a byte, or a byte array's item: as characters, as ros2 does
        return "".join(chr(c) for c in msg)
    if isinstance(msg, np.generic):
        return msg.item()
    return msg


def to_yaml(msg: Any, no_arrays: bool = False) -> str:
    """Block-style YAML like `ros2 topic echo` prints (without the trailing ---)."""
    return yaml.safe_dump(to_dict(msg, no_arrays), sort_keys=False, allow_unicode=True,
                          width=sys.maxsize, default_flow_style=False).rstrip()


def flatten(msg: Any) -> list[Any]:
    """Every leaf value in field order, for `echo --csv`."""
    out: list[Any] = []

    def walk(v: Any) -> None:
        if isinstance(v, dict):
            for item in v.values():
                walk(item)
        elif isinstance(v, list):
            for item in v:
                walk(item)
        else:
            out.append(v)

    walk(to_dict(msg))
    return out


def from_yaml(type_name: str, text: str) -> Any:
    """Build a message from the YAML that `ros2 topic pub` takes ("{data: true}")."""
    try:
        values = yaml.safe_load(text) if text.strip() else {}
    except yaml.YAMLError as exc:
        first = str(exc).strip().splitlines()[0]
        raise MessageError(f"message YAML for {type_name} is malformed: {first}") from None
    if values is None:
        values = {}
    if not isinstance(values, dict):
        raise MessageError(f"message YAML for {type_name} must be a mapping, got {values!r}")
    return from_dict(msg_type(type_name), values)


def from_dict(cls: Any, values: dict[str, Any], path: str = "") -> Any:
    """A message of class `cls` (a generated class or a `pkg/msg/Name`) from a mapping;
    unset fields keep their defaults."""
    if isinstance(cls, str):
        cls = msg_type(cls)
    slots = dict(zip(cls.get_fields_and_field_types(), cls.SLOT_TYPES))
    msg = cls()
    for key, value in values.items():
        where = f"{path}{key}"
        if key not in slots:
            raise MessageError(f"{type_name_of(cls)} has no field '{where}' "
                               f"(fields: {', '.join(slots)})")
        try:
            setattr(msg, key, _convert(slots[key], value, where))
        except (AssertionError, TypeError, ValueError) as exc:
            if isinstance(exc, MessageError):
                raise
            raise MessageError(f"field '{where}': {exc}") from None
    return msg


def _namespaced_class(t: d.NamespacedType) -> Any:
    return msg_type("/".join([*t.namespaces, t.name]))


def _convert(t: Any, value: Any, where: str) -> Any:
    if isinstance(t, d.NamespacedType):
        if not isinstance(value, dict):
            raise MessageError(f"field '{where}' is a {'/'.join([*t.namespaces, t.name])}, "
                               "give a mapping")
        return from_dict(_namespaced_class(t), value, where + ".")
    if isinstance(t, d.AbstractNestedType):
        if not isinstance(value, list):
            raise MessageError(f"field '{where}' is a list, got {value!r}")
        if isinstance(t, d.Array) and len(value) != t.size:
            raise MessageError(f"field '{where}' needs exactly {t.size} values, got {len(value)}")
        if isinstance(t, d.BoundedSequence) and len(value) > t.maximum_size:
            raise MessageError(f"field '{where}' takes at most {t.maximum_size} values")
        return [_convert(t.value_type, v, f"{where}[{i}]") for i, v in enumerate(value)]
    if isinstance(t, d.AbstractGenericString):
        text = value if isinstance(value, str) else str(value)
        if isinstance(t, (d.BoundedString, d.BoundedWString)) and len(text) > t.maximum_size:
            raise MessageError(f"field '{where}' takes at most {t.maximum_size} characters")
        return text
    return _scalar(t.typename, value, where)


_INTEGER_DTYPES = {"byte": "uint8", "char": "uint8", "octet": "uint8", "uint8": "uint8",
                   "int8": "int8", "uint16": "uint16", "int16": "int16",
                   "uint32": "uint32", "int32": "int32", "uint64": "uint64", "int64": "int64"}


def _scalar(base: str, value: Any, where: str) -> Any:
    if base == "boolean":
        if not isinstance(value, bool):
            raise MessageError(f"field '{where}' is a bool, got {value!r}")
        return value
    if base == "byte" and isinstance(value, str) and len(value) == 1 and ord(value) < 256:
        return value.encode("latin-1")  # as `ros2 topic echo` prints a byte: a character
    is_float = base in ("float", "double", "long double")
    if is_float and isinstance(value, str):
        # YAML 1.1 reads 1e9 (no dot) as a string; ros2 topic pub (rosidl_runtime_py's
        # set_message_fields) gives a float field float(value), so it takes it: so do we
        try:
            return float(value)
        except ValueError:
            raise MessageError(f"field '{where}' is a {base}, got {value!r}") from None
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise MessageError(f"field '{where}' is a {base}, got {value!r}")
    if is_float:
        return float(value)
    if float(value) != int(value):
        raise MessageError(f"field '{where}' is a {base}, got {value!r}")
    info = np.iinfo(getattr(np, _INTEGER_DTYPES[base]))
    if not info.min <= int(value) <= info.max:
        raise MessageError(f"field '{where}' ({base}) must be in {info.min}..{info.max}")
    return bytes([int(value)]) if base == "byte" else int(value)

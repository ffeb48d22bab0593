"""Messages to and from plain data and YAML, as `ros2 topic pub/echo` read and print them."""

from __future__ import annotations

from typing import Any

import numpy as np
import yaml

from hand_runtime.messages import Message, MessageError, msg_type, registry


def to_dict(msg: Any, no_arrays: bool = False) -> Any:
    """Nested dicts / lists / scalars, in field order; `no_arrays` summarises arrays and
    sequences as `ros2 topic echo --no-arr` does."""
    if isinstance(msg, Message):
        return {f: to_dict(getattr(msg, f), no_arrays) for f in msg._fields}
    if isinstance(msg, np.ndarray):
        return f"<array type: {msg.dtype}, length: {len(msg)}>" if no_arrays else msg.tolist()
    if isinstance(msg, (list, tuple)):
        if no_arrays:
            return f"<sequence length: {len(msg)}>"
        return [to_dict(v) for v in msg]
    if isinstance(msg, np.generic):
        return msg.item()
    return msg


def to_yaml(msg: Any, no_arrays: bool = False) -> str:
    """Block-style YAML like `ros2 topic echo` prints (without the trailing ---)."""
    return yaml.safe_dump(to_dict(msg, no_arrays), sort_keys=False,
                          default_flow_style=False).rstrip()


def flatten(msg: Any) -> list[Any]:
    """Every leaf value in field order, for `echo --csv`."""
    data = to_dict(msg)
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

    walk(data)
    return out


def from_yaml(type_name: str, text: str) -> Message:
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
    return from_dict(type_name, values)


def from_dict(type_name: str, values: dict[str, Any], path: str = "") -> Message:
    cls = msg_type(type_name)
    fields = dict(registry().store.fielddefs[cls.__msgtype__][1])
    msg = cls()
    for key, value in values.items():
        where = f"{path}{key}"
        if key not in fields:
            raise MessageError(f"{cls.__msgtype__} has no field '{where}' "
                               f"(fields: {', '.join(cls._fields)})")
        setattr(msg, key, _convert(fields[key], value, where))
    return msg


def _convert(desc: Any, value: Any, where: str) -> Any:
    from rosbags.typesys.base import Nodetype

    kind, rest = desc
    if kind == Nodetype.NAME:
        if not isinstance(value, dict):
            raise MessageError(f"field '{where}' is a {rest}, give a mapping")
        return from_dict(rest, value, where + ".")
    if kind == Nodetype.BASE:
        return _scalar(rest[0], value, where)
    inner, length = rest
    if not isinstance(value, list):
        raise MessageError(f"field '{where}' is a list, got {value!r}")
    if kind == Nodetype.ARRAY and len(value) != length:
        raise MessageError(f"field '{where}' needs exactly {length} values, got {len(value)}")
    if length and kind == Nodetype.SEQUENCE and len(value) > length:
        raise MessageError(f"field '{where}' takes at most {length} values")
    return [_convert(inner, v, f"{where}[{i}]") for i, v in enumerate(value)]


def _scalar(base: str, value: Any, where: str) -> Any:
    if base == "string":
        if not isinstance(value, str):
            return str(value)
        return value
    if base == "bool":
        if not isinstance(value, bool):
            raise MessageError(f"field '{where}' is a bool, got {value!r}")
        return value
    if base.startswith("float") and isinstance(value, str):
        # YAML 1.1 reads 1e9 (no dot) as a string; ros2 topic pub (rosidl_runtime_py's
        # set_message_fields) gives a float field float(value), so it takes it: so do we
        try:
            return float(value)
        except ValueError:
            raise MessageError(f"field '{where}' is a {base}, got {value!r}") from None
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise MessageError(f"field '{where}' is a {base}, got {value!r}")
    if base.startswith("float"):
        return float(value)
    if float(value) != int(value):
        raise MessageError(f"field '{where}' is a {base}, got {value!r}")
    info = np.iinfo(getattr(np, base if base not in ("byte", "char") else "uint8"))
    if not info.min <= int(value) <= info.max:
        raise MessageError(f"field '{where}' ({base}) must be in {info.min}..{info.max}")
    return int(value)

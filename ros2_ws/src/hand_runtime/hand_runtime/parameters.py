"""Parameters as rclpy has them (Parameter, Parameter.Type, SetParametersResult)."""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import Any


class ParameterType(enum.IntEnum):
    """rcl_interfaces/msg/ParameterType values."""

    NOT_SET = 0
    BOOL = 1
    INTEGER = 2
    DOUBLE = 3
    STRING = 4
    BYTE_ARRAY = 5
    BOOL_ARRAY = 6
    INTEGER_ARRAY = 7
    DOUBLE_ARRAY = 8
    STRING_ARRAY = 9

    @classmethod
    def from_value(cls, value: Any) -> "ParameterType":
        if value is None:
            return cls.NOT_SET
        if isinstance(value, bool):
            return cls.BOOL
        if isinstance(value, int):
            return cls.INTEGER
        if isinstance(value, float):
            return cls.DOUBLE
        if isinstance(value, str):
            return cls.STRING
        if isinstance(value, (bytes, bytearray)):
            return cls.BYTE_ARRAY
        if isinstance(value, (list, tuple)):
            kinds = {cls.from_value(v) for v in value} or {cls.STRING}
            if kinds == {cls.INTEGER, cls.DOUBLE}:
                return cls.DOUBLE_ARRAY
            if len(kinds) == 1:
                kind = kinds.pop()
                arrays = {cls.BOOL: cls.BOOL_ARRAY, cls.INTEGER: cls.INTEGER_ARRAY,
                          cls.DOUBLE: cls.DOUBLE_ARRAY, cls.STRING: cls.STRING_ARRAY}
                if kind in arrays:
                    return arrays[kind]
        raise TypeError(f"{value!r} is not a valid parameter value")


class ParameterError(ValueError):
    """Undeclared parameter, or a value of the wrong type."""


class Parameter:
    """A named, typed value (rclpy.parameter.Parameter)."""

    Type = ParameterType

    def __init__(self, name: str, type_: ParameterType | None = None, value: Any = None) -> None:
        if type_ is None:
            type_ = ParameterType.from_value(value)
        if isinstance(value, tuple):
            value = list(value)
        self._name, self._type, self._value = name, ParameterType(type_), value

    @property
    def name(self) -> str:
        return self._name

    @property
    def type_(self) -> ParameterType:
        return self._type

    @property
    def value(self) -> Any:
        return self._value

    def __repr__(self) -> str:
        return f"Parameter({self._name!r}, {self._type.name}, {self._value!r})"


@dataclass
class SetParametersResult:
    """rcl_interfaces/msg/SetParametersResult."""

    successful: bool = True
    reason: str = ""


def coerce(name: str, declared: ParameterType, value: Any) -> Any:
    """A value set on a declared parameter must keep its type, as rclpy insists: an
    integer for a double is refused (`-p rate:=500` for a double: write 500.0), as
    rclpy raises InvalidParameterTypeException."""
    actual = ParameterType.from_value(value)
    if actual == declared or declared == ParameterType.NOT_SET:
        return value
    if not value and isinstance(value, list) and declared.name.endswith("_ARRAY"):
        return value
    raise ParameterError(
        f"parameter '{name}' is {declared.name.lower()}, got {actual.name.lower()} {value!r}"
    )


# rcl_interfaces/msg/ParameterValue field holding each type's value
_VALUE_FIELDS = {
    ParameterType.BOOL: "bool_value", ParameterType.INTEGER: "integer_value",
    ParameterType.DOUBLE: "double_value", ParameterType.STRING: "string_value",
    ParameterType.BYTE_ARRAY: "byte_array_value", ParameterType.BOOL_ARRAY: "bool_array_value",
    ParameterType.INTEGER_ARRAY: "integer_array_value",
    ParameterType.DOUBLE_ARRAY: "double_array_value",
    ParameterType.STRING_ARRAY: "string_array_value",
}


def to_value_msg(param: Parameter) -> Any:
    """A Parameter's value as rcl_interfaces/msg/ParameterValue."""
    from hand_runtime.messages import msg_type

    msg = msg_type("rcl_interfaces/msg/ParameterValue")(type=int(param.type_))
    if param.type_ in _VALUE_FIELDS:
        setattr(msg, _VALUE_FIELDS[param.type_], param.value)
    return msg


def from_value_msg(msg: Any) -> Any:
    """The Python value of an rcl_interfaces/msg/ParameterValue (None when NOT_SET)."""
    kind = ParameterType(msg.type)
    if kind not in _VALUE_FIELDS:
        return None
    value = getattr(msg, _VALUE_FIELDS[kind])
    return value.tolist() if hasattr(value, "tolist") else value

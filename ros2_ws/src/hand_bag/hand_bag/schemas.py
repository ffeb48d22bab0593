"""Message definitions in and out of MCAP schemas (ROS 2 profile), through rosbags.

Writing: `ros2msg` text from rosbags' `generate_msgdef(type, ros_version=2)`, the format
`ros2 bag record` writes. Reading: `ros2msg` and `ros2idl` schemas parsed into a rosbags
typestore, so bags with types we have never seen (their definitions travel in the file)
decode and play.
"""

from __future__ import annotations

from functools import lru_cache
from typing import Any

from rosbags.typesys import Stores, get_types_from_idl, get_types_from_msg, get_typestore

_SEPARATOR = "=" * 80 + "\n"


@lru_cache(maxsize=1)
def default_store() -> Any:
    """rosbags' ROS 2 Jazzy typestore (every common_interfaces type)."""
    return get_typestore(Stores.ROS2_JAZZY)


def message_definition(type_name: str, store: Any | None = None) -> str:
    """The `ros2msg` schema text of a type, with its dependencies, for an MCAP schema."""
    return (store or default_store()).generate_msgdef(type_name, ros_version=2)[0]


def types_from_schema(name: str, encoding: str, text: str) -> dict[str, Any]:
    """rosbags type definitions parsed from one MCAP schema record."""
    if encoding == "ros2msg":
        return get_types_from_msg(text, name)
    if encoding == "ros2idl":
        types: dict[str, Any] = {}
        if text.startswith(_SEPARATOR + "IDL: "):
            for section in text.split(_SEPARATOR)[1:]:
                _header, idl = section.split("\n", 1)
                types.update(get_types_from_idl(idl))
        else:
            types.update(get_types_from_idl(text))
        return types
    raise ValueError(f"schema '{name}' has encoding '{encoding}'; a ROS 2 bag needs "
                     "'ros2msg' or 'ros2idl'")


def register_schema(store: Any, name: str, encoding: str, text: str) -> None:
    """Add a schema's types to `store`, keeping the store's own where a name is taken."""
    types = types_from_schema(name, encoding, text)
    new = {k: v for k, v in types.items() if k not in store.fielddefs}
    if new:
        store.register(new)

"""MCAP schemas of ROS 2 types, built from the interface files the packages install.

Plain Python, no middleware. The text is what rosbag2 Jazzy's recorder writes
(`LocalMessageDefinitionSource`): the type's own `.msg` file, then each dependency not yet
written, depth first in sorted order, after a line of 80 `=` and a `MSG: pkg/Name` line;
a type without a `.msg` file falls back to its `.idl` files (`IDL: pkg/msg/Name`, encoding
`ros2idl`). Interface files are found as rosbag2 finds them: in the package's share folder
of the ament index (a sourced ROS 2), else under `<sys.prefix>/share/<pkg>`, where the PyPI
wheels install them.

Service event types (`pkg/srv/Name_Event`, the `*/_service_event` topics) have no file of
their own; rosbag2 writes the service's `.srv` text (request, `---`, response) under an
`SRV: pkg/srv/Name` line, and so do we.
"""

from __future__ import annotations

import json
import os
import re
import sys
from functools import lru_cache
from pathlib import Path

SEPARATOR = "=" * 80 + "\n"
# A field's type at the start of a line ("foo_msgs/Bar" in "foo_msgs/Bar[] bar"): the
# expression rosbag2 uses, so the dependency set (and the text) is the same as its own.
_MSG_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
_IDL_INCLUDE = re.compile(r'(?:^|\n)#include\s+(?:"|<)([a-zA-Z0-9_/]+)\.idl(?:"|>)')
_PRIMITIVES = frozenset({"bool", "byte", "char", "float32", "float64", "int8", "uint8",
                         "int16", "uint16", "int32", "uint32", "int64", "uint64", "string"})
_TYPE_NAME = re.compile(r"^([a-zA-Z][a-zA-Z0-9_]*)/(?:(msg|srv|action)/)?([a-zA-Z][a-zA-Z0-9_]*)$")
_MAX_DEPTH = 50


class DefinitionNotFound(LookupError):
    """No interface file describes the type here."""


def share_directory(package: str) -> Path:
    """The package's share folder: the ament index's when one is set up (a sourced ROS 2),
    else `<sys.prefix>/share/<package>` (the PyPI wheels' install prefix)."""
    if os.environ.get("AMENT_PREFIX_PATH"):
        from ament_index_python.packages import (PackageNotFoundError,
                                                 get_package_share_directory)
        try:
            return Path(get_package_share_directory(package))
        except PackageNotFoundError:
            pass
    path = Path(sys.prefix) / "share" / package
    if path.is_dir():
        return path
    raise DefinitionNotFound(f"package '{package}' is not installed here (no share folder)")


def split_type_name(type_name: str) -> tuple[str, str, str]:
    """`pkg/msg/Name` or `pkg/Name` -> (pkg, kind, Name); kind defaults to msg."""
    match = _TYPE_NAME.match(type_name.strip())
    if match is None:
        raise DefinitionNotFound(f"'{type_name}' is not a ROS type name (pkg/msg/Name)")
    package, kind, name = match.groups()
    return package, kind or "msg", name


def service_of_event(type_name: str) -> str | None:
    """`pkg/srv/Name` for a service event type `pkg/srv/Name_Event`, else None."""
    try:
        package, kind, name = split_type_name(type_name)
    except DefinitionNotFound:
        return None
    if kind == "srv" and name.endswith("_Event") and len(name) > len("_Event"):
        return f"{package}/srv/{name[:-len('_Event')]}"
    return None


def _read(package: str, kind: str, name: str, extension: str) -> str:
    path = share_directory(package) / kind / f"{name}{extension}"
    try:
        return path.read_text()
    except OSError:
        raise DefinitionNotFound(f"no {path}") from None


def _msg_dependencies(text: str, package: str) -> list[str]:
    found = set()
    for match in _MSG_FIELD_TYPE.finditer(text):
        field_type = match.group(1)
        if field_type in _PRIMITIVES:
            continue
        found.add(field_type if "/" in field_type else f"{package}/{field_type}")
    return sorted(found)  # rosbag2 keeps them in a std::set: byte order


class _Definitions:
    """One full text: the dependencies written so far are remembered across the recursion."""

    def __init__(self) -> None:
        self.seen: set[str] = set()

    def msg(self, dep: str, depth: int = _MAX_DEPTH) -> str:
        if depth <= 0:
            raise DefinitionNotFound(f"dependencies of {dep} nest too deep")
        package, kind, name = split_type_name(dep)
        text = _read(package, kind, name, ".msg")
        out = text
        for child in _msg_dependencies(text, package):
            if child not in self.seen:
                self.seen.add(child)
                out += "\n" + SEPARATOR + f"MSG: {child}\n" + self.msg(child, depth - 1)
        return out

    def idl(self, dep: str, depth: int = _MAX_DEPTH) -> str:
        if depth <= 0:
            raise DefinitionNotFound(f"dependencies of {dep} nest too deep")
        package, kind, name = split_type_name(dep)
        text = _read(package, kind, name, ".idl")
        out = text
        for child in sorted(set(_IDL_INCLUDE.findall(text))):
            if child not in self.seen:
                self.seen.add(child)
                out += "\n" + SEPARATOR + f"IDL: {child}\n" + self.idl(child, depth - 1)
        return out


def _service_event_definition(service: str) -> tuple[str, str]:
    """(encoding, text) of a service event type, as rosbag2 Jazzy's recorder writes it:
    the `.srv` file under an `SRV: pkg/srv/Name` line, then the messages its request and
    response use. (rosbag2 labels the encoding `ros2msg` when there are such messages,
    `unknown` when there are none; the same here, so both tools write the same schema.)"""
    package, _kind, name = split_type_name(service)
    text = _read(package, "srv", name, ".srv")
    defs = _Definitions()
    dependencies = _msg_dependencies(text, package)
    out = SEPARATOR + f"SRV: {service}\n" + text
    for child in dependencies:
        if child not in defs.seen:
            defs.seen.add(child)
            out += "\n" + SEPARATOR + f"MSG: {child}\n" + defs.msg(child)
    return ("ros2msg" if dependencies else "unknown"), out


@lru_cache(maxsize=None)
def message_definition(type_name: str) -> tuple[str, str]:
    """(schema encoding, full text) for an MCAP schema of `type_name`, as rosbag2 writes
    it: `ros2msg` from .msg files, else `ros2idl` from .idl files. Raises
    DefinitionNotFound when no interface file describes the type."""
    service = service_of_event(type_name)
    if service is not None:
        return _service_event_definition(service)
    try:
        return "ros2msg", _Definitions().msg(type_name)
    except DefinitionNotFound:
        defs = _Definitions()
        return "ros2idl", SEPARATOR + f"IDL: {type_name}\n" + defs.idl(type_name)


@lru_cache(maxsize=None)
def type_hash(type_name: str) -> str:
    """The type's RIHS01 hash from the type description the package installs beside its
    interface files (`<Name>.json`), or "" when there is none."""
    service = service_of_event(type_name)
    try:
        package, kind, name = split_type_name(service or type_name)
        path = share_directory(package) / kind / f"{name}.json"
        hashes = json.loads(path.read_text()).get("type_hashes", [])
    except (DefinitionNotFound, OSError, ValueError):
        return ""
    full = "/".join(split_type_name(type_name))
    return next((h.get("hash_string", "") for h in hashes if h.get("type_name") == full), "")

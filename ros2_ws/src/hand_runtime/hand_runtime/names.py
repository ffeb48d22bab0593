"""ROS 2 name expansion and remapping (rcl semantics), and the rmw_cyclonedds mangling."""

from __future__ import annotations

import re
from dataclasses import dataclass

_TOKEN = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


class InvalidNameError(ValueError):
    """An invalid node, namespace or topic name."""


def validate_node_name(name: str) -> str:
    if not _TOKEN.match(name):
        raise InvalidNameError(f"invalid node name '{name}': use letters, digits and _, not first a digit")
    return name


def normalize_namespace(namespace: str | None) -> str:
    """'' or None -> '/'; 'hand' -> '/hand'; trailing slashes dropped."""
    ns = "/" + (namespace or "").strip("/")
    for token in ns.strip("/").split("/"):
        if token and not _TOKEN.match(token):
            raise InvalidNameError(f"invalid namespace '{namespace}'")
    return ns


def expand_topic_name(name: str, node_name: str, namespace: str) -> str:
    """Absolute name of `name` for a node: '~' is the node, relative names join the ns."""
    if not name:
        raise InvalidNameError("topic or service name must not be empty")
    ns = normalize_namespace(namespace)
    if "~" in name[1:]:
        raise InvalidNameError(f"invalid topic or service name '{name}': '~' may only "
                               "begin a name")
    if name.startswith("~"):
        base = ns.rstrip("/") + "/" + node_name
        name = base + name[1:]
    elif not name.startswith("/"):
        name = ns.rstrip("/") + "/" + name
    tokens = name.strip("/").split("/")
    # ROS 2 name rules (rcl_validate_topic_name): tokens of letters, digits and _, none
    # starting with a digit, no empty token, no trailing slash.
    if name.endswith("/") or not all(_TOKEN.match(t) for t in tokens):
        raise InvalidNameError(f"invalid topic or service name '{name}': tokens are letters, "
                               "digits and _, not starting with a digit, separated by one /")
    return name


@dataclass(frozen=True)
class Remap:
    """One `-r [node:]from:=to` rule."""

    source: str
    target: str
    node: str | None = None

    @classmethod
    def parse(cls, rule: str) -> "Remap":
        if ":=" not in rule:
            raise InvalidNameError(f"remap rule '{rule}' has no ':=' (expected from:=to)")
        left, target = rule.split(":=", 1)
        node, _, source = left.rpartition(":")
        if not source or not target:
            raise InvalidNameError(f"remap rule '{rule}' needs a name on both sides of ':='")
        return cls(source=source, target=target, node=node or None)


def remap_name(name: str, rules: list[Remap], node_name: str, namespace: str) -> str:
    """Apply the first matching rule to an expanded name, as rcl_remap_topic_name does."""
    for rule in rules:
        if rule.source.startswith("__") or (rule.node and rule.node != node_name):
            continue
        if expand_topic_name(rule.source, node_name, namespace) == name:
            return expand_topic_name(rule.target, node_name, namespace)
    return name


def special_remap(rules: list[Remap], key: str, node_name: str | None) -> str | None:
    """The value of `__node` or `__ns` from the rules (node-specific ones win)."""
    found = None
    for rule in rules:
        if rule.source == key and (rule.node is None or rule.node == node_name):
            found = rule.target
            if rule.node:
                break
    return found


def dds_topic(name: str) -> str:
    """/a/b -> rt/a/b"""
    return "rt" + name


def dds_service_topics(name: str) -> tuple[str, str]:
    """/a/s -> (rq/a/sRequest, rr/a/sReply)"""
    return "rq" + name + "Request", "rr" + name + "Reply"


def ros_name_from_dds(topic: str, dds_type: str) -> tuple[str, str, str] | None:
    """(kind, ros name, ros type) for a DDS endpoint; None for non-ROS topics."""
    ros_type = _ros_type_from_dds(dds_type)
    if ros_type is None:
        return None
    if topic.startswith("rt/"):
        return "topic", topic[2:], ros_type
    for prefix, suffix, half in (("rq/", "Request", "_Request"), ("rr/", "Reply", "_Response")):
        if topic.startswith(prefix) and topic.endswith(suffix):
            return "service", topic[2:-len(suffix)], ros_type.removesuffix(half)
    return None


def _ros_type_from_dds(dds_type: str) -> str | None:
    parts = dds_type.split("::")
    if len(parts) != 4 or parts[2] != "dds_" or not parts[3].endswith("_"):
        return None
    return f"{parts[0]}/{parts[1]}/{parts[3][:-1]}"

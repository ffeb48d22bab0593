"""QoS profiles as rosbag2 stores them (`offered_qos_profiles`), in both of its dialects.

Jazzy writes names (`reliability: reliable`) and infinite durations as
9223372036 s 854775807 ns; bags from older distributions write the rmw enum numbers
(`reliability: 1`). We write the Jazzy form and read both. A profile here is a plain dict
{history, depth, reliability, durability}: no middleware import.
"""

from __future__ import annotations

from typing import Any

import yaml

_INFINITE = {"sec": 9223372036, "nsec": 854775807}
# rmw_qos_*_policy_e numbers, as older rosbag2 versions wrote them.
_HISTORY = {0: "system_default", 1: "keep_last", 2: "keep_all", 3: "unknown"}
_RELIABILITY = {0: "system_default", 1: "reliable", 2: "best_effort", 3: "unknown",
                4: "best_available"}
_DURABILITY = {0: "system_default", 1: "transient_local", 2: "volatile", 3: "unknown",
               4: "best_available"}


def profile(reliability: str = "reliable", durability: str = "volatile",
            history: str = "keep_last", depth: int = 10) -> dict[str, Any]:
    """A QoS profile dict with the policies recorder and player care about."""
    return {"history": history, "depth": int(depth), "reliability": reliability,
            "durability": durability}


def to_rosbag2(profiles: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The list rosbag2 (Jazzy) writes for a topic's publishers."""
    return [{
        "history": p["history"], "depth": int(p["depth"]), "reliability": p["reliability"],
        "durability": p["durability"], "deadline": dict(_INFINITE), "lifespan": dict(_INFINITE),
        "liveliness": "automatic", "liveliness_lease_duration": dict(_INFINITE),
        "avoid_ros_namespace_conventions": False,
    } for p in profiles]


def dump(profiles: list[dict[str, Any]]) -> str:
    """The YAML text rosbag2 puts in an MCAP channel's `offered_qos_profiles`."""
    return yaml.safe_dump(to_rosbag2(profiles), sort_keys=False).rstrip("\n")


def parse(value: Any) -> list[dict[str, Any]]:
    """Profiles from rosbag2 metadata: a YAML string or an already-parsed list; [] if none."""
    if isinstance(value, str):
        if not value.strip():
            return []
        try:
            value = yaml.safe_load(value)
        except yaml.YAMLError:
            return []
    if not isinstance(value, list):
        return []
    out = []
    for item in value:
        if not isinstance(item, dict):
            continue
        out.append(profile(
            reliability=_name(item.get("reliability", "reliable"), _RELIABILITY),
            durability=_name(item.get("durability", "volatile"), _DURABILITY),
            history=_name(item.get("history", "keep_last"), _HISTORY),
            depth=int(item.get("depth", 10) or 0)))
    return out


def _name(value: Any, table: dict[int, str]) -> str:
    if isinstance(value, int):
        return table.get(value, "unknown")
    return str(value).lower()


def playback_profile(profiles: list[dict[str, Any]], default_depth: int = 10) -> dict[str, Any]:
    """One profile to publish a recorded topic with, as rosbag2's player chooses it:
    the recorded one when all publishers agreed, else reliable + volatile. Transient local
    is kept only when every publisher offered it (latched topics stay latched)."""
    if not profiles:
        return profile(depth=default_depth)
    reliable = all(p["reliability"] != "best_effort" for p in profiles)
    latched = all(p["durability"] == "transient_local" for p in profiles)
    depth = max((p["depth"] for p in profiles if p["history"] == "keep_last"), default=0)
    return profile("reliable" if reliable else "best_effort",
                   "transient_local" if latched else "volatile",
                   "keep_last", depth if depth > 0 else default_depth)


def subscription_profile(profiles: list[dict[str, Any]], depth: int) -> dict[str, Any]:
    """The QoS a recorder subscribes with so that it matches every publisher it found
    (rosbag2's adaptive rule): reliable only if all offer reliable, transient local only
    if all offer it."""
    reliable = bool(profiles) and all(p["reliability"] == "reliable" for p in profiles)
    latched = bool(profiles) and all(p["durability"] == "transient_local" for p in profiles)
    return profile("reliable" if reliable else "best_effort",
                   "transient_local" if latched else "volatile", "keep_last", depth)


def compatible(reader: dict[str, Any], writer: dict[str, Any]) -> bool:
    """DDS matches a reader with a writer: a reliable reader needs a reliable writer, a
    transient-local reader a transient-local writer (the other way round is fine)."""
    if reader["reliability"] == "reliable" and writer["reliability"] == "best_effort":
        return False
    return not (reader["durability"] == "transient_local"
                and writer["durability"] == "volatile")

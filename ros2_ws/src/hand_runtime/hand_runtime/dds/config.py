"""Cyclone DDS configuration, built as rmw_cyclonedds_cpp (Jazzy) builds it.

ROS_AUTOMATIC_DISCOVERY_RANGE (default LOCALHOST) and ROS_STATIC_PEERS select a config
fragment; the user's CYCLONEDDS_URI is appended after it, so the user's settings win, as
in rmw_cyclonedds' check_create_domain().
"""

from __future__ import annotations

import os
import sys

# rmw_cyclonedds scans participant indices 0..32 on each peer: a participant with a
# higher index is never found by a real ROS 2 process.
MAX_AUTO_PARTICIPANT_INDEX = 32

RANGES = ("LOCALHOST", "SUBNET", "OFF", "SYSTEM_DEFAULT")


def domain_id() -> int:
    """ROS_DOMAIN_ID (0 when unset), validated like rcl does (0..232)."""
    raw = os.environ.get("ROS_DOMAIN_ID", "").strip()
    if not raw:
        return 0
    if not raw.isdigit() or int(raw) > 232:
        raise ValueError(f"ROS_DOMAIN_ID must be an integer 0..232, got '{raw}'")
    return int(raw)


def discovery_range() -> str:
    """ROS_AUTOMATIC_DISCOVERY_RANGE as rcl reads it: unset or empty is LOCALHOST, an
    unknown value is warned about and read as LOCALHOST."""
    raw = os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE", "").strip()
    if not raw:
        return "LOCALHOST"
    if raw not in RANGES:
        print(f"hand_runtime: invalid ROS_AUTOMATIC_DISCOVERY_RANGE '{raw}' "
              f"(expected {', '.join(RANGES)}); assuming LOCALHOST", file=sys.stderr)
        return "LOCALHOST"
    return raw


def static_peers() -> list[str]:
    """ROS_STATIC_PEERS: peers separated by ';' (rcl_get_discovery_static_peers)."""
    return [p.strip() for p in os.environ.get("ROS_STATIC_PEERS", "").split(";") if p.strip()]


def discovery_fragment(scope: str, peers: list[str], user_config: bool = False) -> str:
    """The XML that rmw_cyclonedds puts before the user's CYCLONEDDS_URI.

    LOCALHOST here also pins the interface to `lo` unless static peers or a user config
    are given: nothing of ours leaves the machine unless the user opts in
    (rmw_cyclonedds only turns multicast off and peers localhost; on one host the
    traffic is the same). A user config picks its own interfaces (Cyclone refuses one
    selected twice)."""
    if scope == "SYSTEM_DEFAULT":
        return ""
    local = scope == "LOCALHOST"
    use_peers = scope in ("LOCALHOST", "SUBNET") and peers
    xml = "<CycloneDDS><Domain>"
    if scope in ("LOCALHOST", "OFF"):
        xml += "<General>"
        if local and not use_peers and not user_config:
            xml += '<Interfaces><NetworkInterface name="lo" multicast="false"/></Interfaces>'
        xml += "<AllowMulticast>false</AllowMulticast></General>"
    if scope == "OFF":
        xml += (f"<Discovery><ParticipantIndex>none</ParticipantIndex>"
                f"<Tag>ros_discovery_off_{os.getpid()}</Tag>")
    else:
        xml += ("<Discovery><ParticipantIndex>auto</ParticipantIndex>"
                f"<MaxAutoParticipantIndex>{MAX_AUTO_PARTICIPANT_INDEX}"
                "</MaxAutoParticipantIndex>")
    if local or use_peers:
        xml += "<Peers>"
        if local:
            xml += '<Peer address="127.0.0.1"/>'  # rmw_cyclonedds: "localhost"
        for peer in (peers if use_peers else []):
            xml += f'<Peer address="{_xml_attr(peer)}"/>'
        xml += "</Peers>"
    return xml + "</Discovery></Domain></CycloneDDS>"


def _xml_attr(text: str) -> str:
    return (text.replace("&", "&amp;").replace('"', "&quot;").replace("<", "&lt;")
            .replace(">", "&gt;"))


def cyclone_config() -> str:
    """The config string handed to Cyclone: our fragment, then CYCLONEDDS_URI."""
    user = os.environ.get("CYCLONEDDS_URI", "").strip()
    parts = [discovery_fragment(discovery_range(), static_peers(), bool(user)), user]
    return ",".join(p for p in parts if p)

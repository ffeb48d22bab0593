"""Cyclone DDS configuration: loopback only unless the user opts in to the network."""

from __future__ import annotations

import os

# Checked on these machines (shared/reference/measurements.md): interface lo, no
# multicast, unicast discovery to 127.0.0.1 with an automatic participant index.
LOOPBACK_CONFIG = (
    '<CycloneDDS><Domain Id="any"><General><Interfaces>'
    '<NetworkInterface name="lo" multicast="false"/></Interfaces>'
    "<AllowMulticast>false</AllowMulticast></General>"
    "<Discovery><ParticipantIndex>auto</ParticipantIndex>"
    "<MaxAutoParticipantIndex>{max_index}</MaxAutoParticipantIndex>"
    '<Peers><Peer address="127.0.0.1"/></Peers></Discovery>'
    "</Domain></CycloneDDS>"
)


def domain_id() -> int:
    """ROS_DOMAIN_ID (0 when unset), validated like rcl does (0..232)."""
    raw = os.environ.get("ROS_DOMAIN_ID", "").strip()
    if not raw:
        return 0
    if not raw.isdigit() or int(raw) > 232:
        raise ValueError(f"ROS_DOMAIN_ID must be an integer 0..232, got '{raw}'")
    return int(raw)


def cyclone_config() -> str | None:
    """The XML handed to Cyclone; None lets Cyclone use its defaults and CYCLONEDDS_URI.

    Jazzy semantics: ROS_AUTOMATIC_DISCOVERY_RANGE defaults to LOCALHOST; only SUBNET
    lets discovery leave the machine.
    """
    scope = os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST").strip().upper()
    if scope == "SUBNET":
        return None
    if scope not in ("", "LOCALHOST", "OFF", "SYSTEM_DEFAULT"):
        raise ValueError(
            f"ROS_AUTOMATIC_DISCOVERY_RANGE must be LOCALHOST, SUBNET or OFF, got '{scope}'"
        )
    max_index = int(os.environ.get("HAND_DDS_MAX_PARTICIPANTS", "64"))
    return LOOPBACK_CONFIG.format(max_index=max_index)

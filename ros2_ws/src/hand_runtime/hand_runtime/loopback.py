"""Loopback by default: the Fast DDS profile every hand process uses unless told otherwise.

Fast DDS with no profile announces itself by multicast on every interface. The hand stack's
processes (nodes, the `hand` command, launch files, tests) instead point
FASTRTPS_DEFAULT_PROFILES_FILE at `fastdds_loopback.xml` (UDP on 127.0.0.1, unicast
discovery to 127.0.0.1, shared memory), before rclpy creates its participant. A user opts
in to the network with ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET or a profile of their own;
other RMWs (rmw_cyclonedds_cpp under a sourced Jazzy) read their own configuration and
ignore this one.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import MutableMapping

PROFILE_ENV = "FASTRTPS_DEFAULT_PROFILES_FILE"
PROFILE_PATH = Path(__file__).with_name("fastdds_loopback.xml")


def wants_network(env: MutableMapping[str, str]) -> bool:
    """The user chose network discovery, or a Fast DDS profile of their own."""
    return (bool(env.get(PROFILE_ENV, "").strip())
            or env.get("ROS_AUTOMATIC_DISCOVERY_RANGE", "").strip().upper() == "SUBNET")


def apply_loopback_default(env: MutableMapping[str, str] | None = None) -> bool:
    """Set FASTRTPS_DEFAULT_PROFILES_FILE to the loopback profile unless the user chose
    otherwise; True when it did. With `env` None it is this process's environment (and so
    its children's), which rmw_fastrtps reads when rclpy.init() creates the participant."""
    env = os.environ if env is None else env
    if wants_network(env):
        return False
    env[PROFILE_ENV] = str(PROFILE_PATH)
    # rmw_fastrtps answers LOCALHOST with transports of its own beside the profile's (a
    # node started with it opened UDP sockets on 0.0.0.0 and on the machine's other
    # address, read from /proc/net/udp); the profile alone is the stricter loopback, so
    # LOCALHOST is dropped for the processes we start. Drop it before they start: a node
    # that had it in its initial environment still opened them in one harness.
    if env.get("ROS_AUTOMATIC_DISCOVERY_RANGE", "").strip().upper() == "LOCALHOST":
        del env["ROS_AUTOMATIC_DISCOVERY_RANGE"]
    return True

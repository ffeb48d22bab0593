"""Loopback by default: a node started through run_node opens UDP sockets on 127.0.0.1 only
(read from the kernel's own socket table, /proc/net/udp*, not from our configuration), and
the profile gives way to a user's choice of network."""

import os
import socket
import struct
import sys
from pathlib import Path

from hand_runtime.loopback import PROFILE_ENV, PROFILE_PATH, apply_loopback_default
from hand_runtime.testing import NodeProcess, wait_for

TINY = str(Path(__file__).with_name("tiny_node.py"))


def udp_sockets(pid: int) -> list[tuple[str, int]]:
    """(local address, port) of every UDP socket the process holds, from /proc."""
    inodes = set()
    for fd in os.listdir(f"/proc/{pid}/fd"):
        try:
            target = os.readlink(f"/proc/{pid}/fd/{fd}")
        except OSError:
            continue
        if target.startswith("socket:["):
            inodes.add(target[8:-1])
    found = []
    for table, family in (("/proc/net/udp", socket.AF_INET), ("/proc/net/udp6", socket.AF_INET6)):
        if not os.path.exists(table):
            continue
        for line in Path(table).read_text().splitlines()[1:]:
            fields = line.split()
            if fields[9] not in inodes:
                continue
            addr_hex, port_hex = fields[1].split(":")
            raw = bytes.fromhex(addr_hex)
            if family == socket.AF_INET:
                addr = socket.inet_ntop(family, struct.pack("<I", int(addr_hex, 16)))
            else:
                addr = socket.inet_ntop(family, b"".join(raw[i:i + 4][::-1]
                                                         for i in range(0, 16, 4)))
            found.append((addr, int(port_hex, 16)))
    return found


def test_a_node_binds_udp_on_loopback_only():
    """Every UDP socket of a running node is bound to 127.0.0.1: none on 0.0.0.0 or on the
    machine's other address (Fast DDS without the profile binds those)."""
    env = {k: v for k, v in os.environ.items() if k != PROFILE_ENV}
    with NodeProcess([sys.executable, TINY], env=env) as proc:
        assert wait_for(lambda: "tiny is up" in proc.output, 30), proc.output
        wait_for(lambda: False, 1.0)  # discovery running
        sockets = udp_sockets(proc.proc.pid)
    assert sockets, "no UDP socket found: the check itself is broken"
    assert all(addr == "127.0.0.1" for addr, _ in sockets), sockets


def test_profile_applies_by_default_and_gives_way_to_the_user():
    """Unset: our profile; the user's own profile or SUBNET: left as the user set it."""
    env = {}
    assert apply_loopback_default(env) and env[PROFILE_ENV] == str(PROFILE_PATH)
    assert PROFILE_PATH.is_file()
    mine = {PROFILE_ENV: "/etc/my_profile.xml"}
    assert not apply_loopback_default(mine) and mine[PROFILE_ENV] == "/etc/my_profile.xml"
    subnet = {"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"}
    assert not apply_loopback_default(subnet) and PROFILE_ENV not in subnet

"""`hand node list`, after `ros2 node list`: node names from ros_discovery_info."""

from __future__ import annotations

import argparse
import time
from typing import Any

from hand_bringup.cli_node import cli_node


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "node", help="list the nodes on the DDS domain (like ros2 node list)",
        epilog="example:\n  hand node list", formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="verb", metavar="VERB", required=True)
    p = sub.add_parser("list", help="fully qualified names of every node seen")
    p.add_argument("-a", "--all", action="store_true", help="include hidden nodes (_name)")
    p.add_argument("--spin-time", type=float, default=1.0)
    p.set_defaults(func=cmd_list)


def cmd_list(args: argparse.Namespace) -> int:
    with cli_node("node") as node:
        time.sleep(args.spin_time)
        found = {ns.rstrip("/") + "/" + name for name, ns in node.get_node_names_and_namespaces()}
        for fq_name in sorted(found):
            if args.all or not fq_name.rsplit("/", 1)[-1].startswith("_"):
                print(fq_name)
    return 0

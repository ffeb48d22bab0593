"""`hand node list | info`, after `ros2 node`, from rclpy's graph queries."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from hand_bringup.cli_node import DDS_NOTE, add_spin_time, cli_node, node_name, settled

EPILOG = """examples:
  hand node list
  hand node info /hand/hand_sim
"""


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "node", help="list the nodes on the DDS domain and what they offer (like ros2 node)",
        epilog=EPILOG + DDS_NOTE, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="verb", metavar="VERB", required=True)
    p = sub.add_parser("list", help="fully qualified names of every node seen")
    p.add_argument("-a", "--all", action="store_true", help="include hidden nodes (_name)")
    add_spin_time(p)
    p.set_defaults(func=cmd_list)
    p = sub.add_parser("info", help="a node's subscribers, publishers, services and actions")
    p.add_argument("node", help="fully qualified node name, e.g. /hand/hand_sim")
    p.add_argument("--include-hidden", action="store_true",
                   help="also show hidden topics and services (_name)")
    add_spin_time(p)
    p.set_defaults(func=cmd_info)


def _full_names(node: Any) -> list[str]:
    return sorted(ns.rstrip("/") + "/" + name
                  for name, ns in node.get_node_names_and_namespaces())


def _hidden(name: str) -> bool:
    return any(part.startswith("_") for part in name.split("/"))


def cmd_list(args: argparse.Namespace) -> int:
    with cli_node("node") as node:
        for fq_name in settled(node, lambda: _full_names(node), args.spin_time):
            if args.all or not fq_name.rsplit("/", 1)[-1].startswith("_"):
                print(fq_name)
    return 0


def cmd_info(args: argparse.Namespace) -> int:
    wanted = node_name(args.node)
    namespace, name = wanted.rsplit("/", 1)
    namespace = namespace or "/"
    with cli_node("node") as node:
        def interfaces() -> Any:
            if wanted not in _full_names(node):
                return None
            return [query(name, namespace) for query in (
                node.get_subscriber_names_and_types_by_node,
                node.get_publisher_names_and_types_by_node,
                node.get_service_names_and_types_by_node,
                node.get_client_names_and_types_by_node,
                lambda n, ns: _actions(node, "server", n, ns),
                lambda n, ns: _actions(node, "client", n, ns))]
        found = settled(node, interfaces, args.spin_time,
                        ready=lambda: wanted in _full_names(node))
        if found is None:
            print(f"Unable to find node '{wanted}'", file=sys.stderr)
            return 1
        print(wanted)  # laid out as `ros2 node info` prints it
        for title, names_and_types in zip(("Subscribers", "Publishers", "Service Servers",
                                           "Service Clients", "Action Servers",
                                           "Action Clients"), found):
            print(f"  {title}:")
            # one line each; an empty section is one empty line, as ros2 node info has it
            print(*[f"    {topic}: {', '.join(types)}" for topic, types in names_and_types
                    if args.include_hidden or not _hidden(topic)], sep="\n")
    return 0


def _actions(node: Any, kind: str, name: str, namespace: str) -> list[tuple[str, list[str]]]:
    from rclpy.action import get_action_client_names_and_types_by_node as clients
    from rclpy.action import get_action_server_names_and_types_by_node as servers

    return (servers if kind == "server" else clients)(node, name, namespace)

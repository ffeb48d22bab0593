"""`hand service list | call | type`, after `ros2 service`, on rclpy."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from hand_bringup.cli_node import (
    DDS_NOTE,     add_spin_time, call, cli_node, list_names, settled, topic_name, wait_for_server,
    yaml_mapping,
)
from hand_runtime import message_yaml
from hand_runtime.cli_errors import UsageError
from hand_runtime.type_names import MessageError, srv_type

EPILOG = """examples:
  hand service list -t
  hand service type /hand/sim/reset
  hand service call /hand/sim/reset std_srvs/srv/Trigger
  hand service call /hand/sim/pause std_srvs/srv/SetBool "{data: true}"
"""


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "service", help="list and call services (like ros2 service)", epilog=EPILOG + DDS_NOTE,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="verb", metavar="VERB", required=True)
    p = sub.add_parser("list", help="services seen by DDS discovery")
    p.add_argument("-t", "--show-types", action="store_true")
    add_spin_time(p)
    p.set_defaults(func=cmd_list)
    p = sub.add_parser("type", help="the type of a service (exit 1 if none is seen)")
    p.add_argument("service")
    add_spin_time(p)
    p.set_defaults(func=cmd_type)
    p = sub.add_parser("call", help="call a service with a YAML request")
    p.add_argument("service")
    p.add_argument("type", help="service type, e.g. std_srvs/srv/Trigger")
    p.add_argument("values", nargs="?", default="{}", help='YAML request, e.g. "{data: true}"')
    p.add_argument("--timeout", type=float, default=10.0,
                   help="seconds to wait for the service and for its reply")
    p.set_defaults(func=cmd_call)


def cmd_list(args: argparse.Namespace) -> int:
    return list_names("service", args.spin_time, args.show_types)


def cmd_type(args: argparse.Namespace) -> int:
    name = topic_name(args.service, "service")
    with cli_node("service") as node:
        def types() -> list[str]:
            return next((t for n, t in node.get_service_names_and_types() if n == name), [])
        found = settled(node, types, args.spin_time, ready=lambda: bool(types()))
    for type_name in found:
        print(type_name)
    return 0 if found else 1


def cmd_call(args: argparse.Namespace) -> int:
    name = topic_name(args.service, "service")
    try:
        srv = srv_type(args.type)
        request = message_yaml.from_dict(srv.Request, yaml_mapping(args.values, "request"))
    except MessageError as exc:
        raise UsageError(str(exc)) from None
    with cli_node("service") as node:
        client = node.create_client(srv, name)
        print("waiting for service to become available...", flush=True)
        if not wait_for_server(node, client, args.timeout):
            print(f"hand service call: service '{name}' not available after "
                  f"{args.timeout:g} s", file=sys.stderr)
            return 1
        print(f"requester: making request: {request}", flush=True)
        response = call(node, client, request, args.timeout)
        if response is None:
            print(f"hand service call: no reply within {args.timeout:g} s", file=sys.stderr)
            return 1
        print(f"\nresponse:\n{message_yaml.to_yaml(response)}")
    return 0

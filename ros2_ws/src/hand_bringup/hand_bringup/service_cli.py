"""`hand service list | call`, after `ros2 service`."""

from __future__ import annotations

import argparse
import sys
from typing import Any

import hand_runtime as rt
from hand_bringup.cli_node import cli_node, list_names, usage_error, wait_for_server
from hand_runtime import convert, message_yaml, messages
from hand_runtime.messages import MessageError

EPILOG = """examples:
  hand service list -t
  hand service call /hand/sim/reset std_srvs/srv/Trigger
  hand service call /hand/sim/pause std_srvs/srv/SetBool "{data: true}"
"""


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "service", help="list and call services (like ros2 service)", epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="verb", metavar="VERB", required=True)
    p = sub.add_parser("list", help="services seen by DDS discovery")
    p.add_argument("-t", "--show-types", action="store_true")
    p.add_argument("--spin-time", type=float, default=1.0)
    p.set_defaults(func=cmd_list)
    p = sub.add_parser("call", help="call a service with a YAML request")
    p.add_argument("service")
    p.add_argument("type", help="service type, e.g. std_srvs/srv/Trigger")
    p.add_argument("values", nargs="?", default="{}", help='YAML request, e.g. "{data: true}"')
    p.add_argument("--timeout", type=float, default=10.0,
                   help="seconds to wait for the service and for its reply")
    p.set_defaults(func=cmd_call)


def cmd_list(args: argparse.Namespace) -> int:
    return list_names("service", args.spin_time, args.show_types)


def cmd_call(args: argparse.Namespace) -> int:
    try:
        srv = rt.srv_type(args.type)
        ours = messages.srv_type(args.type)
        request = message_yaml.from_yaml(ours.Request.__msgtype__, args.values)
    except MessageError as exc:
        raise usage_error(str(exc)) from None
    with cli_node("service") as node:
        client = node.create_client(srv, args.service)
        print("waiting for service to become available...", flush=True)
        if not wait_for_server(node, client, args.timeout):
            print(f"hand service call: service '{args.service}' not available after "
                  f"{args.timeout:g} s", file=sys.stderr)
            return 1
        print(f"requester: making request: {request}", flush=True)
        response = convert.call(node, client, request, args.timeout)
        if response is None:
            print(f"hand service call: no reply within {args.timeout:g} s", file=sys.stderr)
            return 1
        print(f"\nresponse:\n{message_yaml.to_yaml(response)}")
    return 0

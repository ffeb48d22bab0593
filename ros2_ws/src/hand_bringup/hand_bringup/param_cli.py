"""`hand param list | get | set | describe`, after `ros2 param`, through the parameter
services every node offers."""

from __future__ import annotations

import argparse
import sys
import time
from typing import Any

import hand_runtime as rt
from hand_runtime import convert, messages
from hand_bringup.cli_node import cli_node, usage_error, wait_for_server
from hand_runtime.names import InvalidNameError, expand_topic_name
from hand_runtime.parameters import (
    Parameter, ParameterType, from_value_msg, to_value_msg,
)
from hand_runtime.ros_args import RosArgsError, parse_param_value

EPILOG = """examples:
  hand param list /hand/hand_sim
  hand param get /hand/hand_sim real_time_factor
  hand param set /hand/hand_sim real_time_factor 0.5
  hand param describe /hand/hand_sim scene
"""

_LABELS = {ParameterType.BOOL: "Boolean", ParameterType.INTEGER: "Integer",
           ParameterType.DOUBLE: "Double", ParameterType.STRING: "String",
           ParameterType.BYTE_ARRAY: "Byte values", ParameterType.BOOL_ARRAY: "Boolean values",
           ParameterType.INTEGER_ARRAY: "Integer values",
           ParameterType.DOUBLE_ARRAY: "Double values",
           ParameterType.STRING_ARRAY: "String values"}


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "param", help="list, get and set node parameters (like ros2 param)", epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="verb", metavar="VERB", required=True)
    for verb, helptext, extra in (("list", "names of a node's parameters", ()),
                                  ("get", "a parameter's value", ("name",)),
                                  ("set", "set a parameter (value read as YAML)",
                                   ("name", "value")),
                                  ("describe", "a parameter's type and description", ("name",))):
        p = sub.add_parser(verb, help=helptext)
        p.add_argument("node", help="fully qualified node name, e.g. /hand/hand_sim")
        for arg in extra:
            p.add_argument(arg)
        p.add_argument("--timeout", type=float, default=5.0,
                       help="seconds to wait for the node's parameter services")
        p.set_defaults(func=lambda args, verb=verb: _run(args, verb))


def _run(args: argparse.Namespace, verb: str) -> int:
    try:
        node_name = expand_topic_name(args.node, "hand", "/")
    except InvalidNameError as exc:
        raise usage_error(str(exc)) from None
    value = None
    if verb == "set":
        try:
            value = parse_param_value(args.value)
        except RosArgsError as exc:
            raise usage_error(str(exc)) from None
    service = f"{verb}_parameters"  # ~/list_parameters, ~/get_parameters, ...
    with cli_node("param") as node:
        srv = rt.srv_type(f"rcl_interfaces/srv/{verb.title()}Parameters")
        client = node.create_client(srv, f"{node_name}/{service}")
        if not wait_for_server(node, client, args.timeout):
            print(f"hand param: node '{node_name}' not found (no parameter services after "
                  f"{args.timeout:g} s)", file=sys.stderr)
            return 1
        # Our messages, converted at the call (rclpy's own classes on that backend).
        ours = messages.srv_type(f"rcl_interfaces/srv/{verb.title()}Parameters")
        request = _request(ours, verb, args, value)
        # Parameter requests are idempotent: ask again if a reply was lost (a server on
        # rmw_cyclonedds drops it when it has not matched our reply reader in 100 ms).
        deadline = time.monotonic() + args.timeout
        response = None
        while response is None and time.monotonic() < deadline:
            response = convert.call(node, client, request,
                                    min(2.0, max(0.1, deadline - time.monotonic())))
        if response is None:
            print(f"hand param: no reply from '{node_name}'", file=sys.stderr)
            return 1
        return _show(verb, args, response)


def _request(srv: Any, verb: str, args: argparse.Namespace, value: Any) -> Any:
    request = srv.Request()
    if verb in ("get", "describe"):
        request.names = [args.name]
    elif verb == "set":
        param = messages.msg_type("rcl_interfaces/msg/Parameter")(name=args.name)
        param.value = to_value_msg(Parameter(args.name, None, value))
        request.parameters = [param]
    return request


def _show(verb: str, args: argparse.Namespace, response: Any) -> int:
    if verb == "list":
        for name in response.result.names:
            print(f"  {name}")
        return 0
    if verb == "get":
        value = response.values[0]
        if value.type == ParameterType.NOT_SET:
            print("Parameter not set.")
            return 1
        print(f"{_LABELS[ParameterType(value.type)]} value is: {from_value_msg(value)}")
        return 0
    if verb == "set":
        result = response.results[0]
        print("Set parameter successful" if result.successful
              else f"Setting parameter failed: {result.reason}")
        return 0 if result.successful else 1
    for d in response.descriptors:  # laid out as `ros2 param describe` does
        print(f"Parameter name: {d.name}\n  Type: {_TYPE_WORDS.get(ParameterType(d.type), '?')}")
        if d.description:
            print(f"  Description: {d.description}")
        print("  Constraints:")
        if d.read_only:
            print("    Read only: true")
        ranges = list(d.floating_point_range) + list(d.integer_range)
        if ranges:
            print(f"    Min value: {ranges[0].from_value}\n    Max value: {ranges[0].to_value}")
            if ranges[0].step:
                print(f"    Step: {ranges[0].step}")
        if d.additional_constraints:
            print(f"    Additional constraints: {d.additional_constraints}")
    return 0


# ros2param.api.get_parameter_type_string's words
_TYPE_WORDS = {
    ParameterType.BOOL: "boolean", ParameterType.INTEGER: "integer",
    ParameterType.DOUBLE: "double", ParameterType.STRING: "string",
    ParameterType.BYTE_ARRAY: "byte array", ParameterType.BOOL_ARRAY: "boolean array",
    ParameterType.INTEGER_ARRAY: "integer array", ParameterType.DOUBLE_ARRAY: "double array",
    ParameterType.STRING_ARRAY: "string array", ParameterType.NOT_SET: "not set",
}

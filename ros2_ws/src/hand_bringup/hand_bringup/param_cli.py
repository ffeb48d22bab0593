"""`hand param list | get | set | describe | dump`, after `ros2 param`: rclpy's parameter
client (rcl_interfaces services, call_async + spin) with ros2param's output."""

from __future__ import annotations

import argparse
import sys
import time
from typing import Any

from hand_bringup.cli_node import DDS_NOTE, cli_node, node_name, running

EPILOG = """examples:
  hand param list /hand/hand_sim
  hand param get /hand/hand_sim real_time_factor
  hand param set /hand/hand_sim real_time_factor 0.5
  hand param describe /hand/hand_sim scene
  hand param dump /hand/hand_sim > sim_params.yaml
"""

_VERBS = (("list", "names of a node's parameters", ()),
          ("get", "a parameter's value", ("name",)),
          ("set", "set a parameter (value read as YAML, typed as ros2 param set types it)",
           ("name", "value")),
          ("describe", "a parameter's type, description and constraints", ("name",)),
          ("dump", "every parameter with its value, as a ROS 2 params file", ()))


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "param", help="list, get, set and dump node parameters (like ros2 param)",
        epilog=EPILOG + DDS_NOTE, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="verb", metavar="VERB", required=True)
    for verb, helptext, extra in _VERBS:
        p = sub.add_parser(verb, help=helptext)
        p.add_argument("node", help="fully qualified node name, e.g. /hand/hand_sim")
        for arg in extra:
            p.add_argument(arg)
        p.add_argument("--timeout", type=float, default=5.0,
                       help="seconds to wait for the node's parameter services")
        p.set_defaults(func=lambda args, verb=verb: _run(args, verb))


def _run(args: argparse.Namespace, verb: str) -> int:
    from rclpy.parameter_client import AsyncParameterClient

    target = node_name(args.node)
    with cli_node("param") as node:
        client = AsyncParameterClient(node, target)
        if not client.wait_for_services(timeout_sec=args.timeout):
            print(f"hand param: node '{target}' not found (no parameter services after "
                  f"{args.timeout:g} s)", file=sys.stderr)
            return 1
        try:
            return _verb(verb, args, target, _Asker(node, client, args.timeout))
        except _NoReply as exc:
            print(f"hand param: {exc} from '{target}'", file=sys.stderr)
            return 1


def _verb(verb: str, args: argparse.Namespace, target: str, ask: _Asker) -> int:
    if verb == "list":
        for name in sorted(ask("list_parameters").result.names):
            print(f"  {name}")
        return 0
    if verb == "dump":
        return _dump(target, ask)
    if verb == "get":
        return _get(ask("get_parameters", [args.name]).values)
    if verb == "set":
        return _set(ask, args.name, args.value)
    for descriptor in ask("describe_parameters", [args.name]).descriptors:
        _describe(descriptor)
    return 0


class _NoReply(Exception):
    """A parameter service did not answer in time."""


class _Asker:
    """One parameter request, asked again when its reply is lost (they are idempotent,
    and a server on rmw_cyclonedds drops a reply to a reader it has not yet matched)."""

    def __init__(self, node: Any, client: Any, timeout: float) -> None:
        self.node, self.client, self.timeout = node, client, timeout

    def __call__(self, method: str, *request: Any) -> Any:
        import rclpy

        deadline = time.monotonic() + self.timeout
        while running() and time.monotonic() < deadline:
            future = getattr(self.client, method)(*request)
            rclpy.spin_until_future_complete(
                self.node, future, timeout_sec=min(2.0, max(0.1, deadline - time.monotonic())))
            if future.done() and future.result() is not None:
                return future.result()
        raise _NoReply(f"no reply to {method} within {self.timeout:g} s")


def _get(values: Any) -> int:
    from rclpy.parameter import parameter_value_to_python

    if not values or parameter_value_to_python(values[0]) is None:
        print("Parameter not set.")
        return 1
    print(_words()[values[0].type][0], parameter_value_to_python(values[0]))
    return 0


def _set(ask: _Asker, name: str, text: str) -> int:
    from rcl_interfaces.msg import Parameter
    from rclpy.parameter import get_parameter_value

    # typed from its YAML as `ros2 param set` types it: 1 integer, 1.0 double, true bool
    result = ask("set_parameters", [Parameter(name=name, value=get_parameter_value(text))]
                 ).results[0]
    message = "Set parameter successful" if result.successful else "Setting parameter failed"
    print(message + (f": {result.reason}" if result.reason else ""))
    return 0 if result.successful else 1  # ros2 exits 0 either way; scripts want to know


def _dump(target: str, ask: _Asker) -> int:
    import yaml
    from rclpy.parameter import PARAMETER_SEPARATOR_STRING, parameter_value_to_python

    names = sorted(ask("list_parameters").result.names)
    values = ask("get_parameters", names).values if names else []
    tree: dict[str, Any] = {}
    for name, value in zip(names, values):
        *groups, leaf = name.split(PARAMETER_SEPARATOR_STRING)
        branch = tree
        for group in groups:  # gains.kp -> gains: {kp: ...}, as ros2 param dump nests
            branch = branch.setdefault(group, {})
        branch[leaf] = parameter_value_to_python(value)
    print(yaml.safe_dump({target: {"ros__parameters": tree}}, default_flow_style=False))
    return 0


def _describe(d: Any) -> None:
    """As `ros2 param describe` prints a descriptor."""
    print(f"Parameter name: {d.name}\n  Type: {_words()[d.type][1]}")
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


def _words() -> dict[int, tuple[str, str]]:
    """Parameter type -> ros2param's label (get) and word (describe)."""
    from rcl_interfaces.msg import ParameterType as T

    return {T.PARAMETER_NOT_SET: ("Parameter not set.", "not set"),
            T.PARAMETER_BOOL: ("Boolean value is:", "boolean"),
            T.PARAMETER_INTEGER: ("Integer value is:", "integer"),
            T.PARAMETER_DOUBLE: ("Double value is:", "double"),
            T.PARAMETER_STRING: ("String value is:", "string"),
            T.PARAMETER_BYTE_ARRAY: ("Byte values are:", "byte array"),
            T.PARAMETER_BOOL_ARRAY: ("Boolean values are:", "boolean array"),
            T.PARAMETER_INTEGER_ARRAY: ("Integer values are:", "integer array"),
            T.PARAMETER_DOUBLE_ARRAY: ("Double values are:", "double array"),
            T.PARAMETER_STRING_ARRAY: ("String values are:", "string array")}

"""Prints, as JSON, how the backend (HAND_RMW) treats parameters, params files, log
levels and names: the interop test runs it on our DDS backend and on real rclpy and
compares the two outputs."""

import json
import sys

import hand_runtime as rt

out = {}
rt.init(args=sys.argv)
node = rt.Node("probe", namespace="/hand")
for name in ("bare", "full", "all", "star", "deep", "other_ns"):
    out[name] = node.declare_parameter(name, "unset").value
try:
    out["rate"] = node.declare_parameter("rate", 1.0).value
except Exception as exc:  # noqa: BLE001 - rclpy: InvalidParameterTypeException
    out["rate"] = "refused"
level = node.get_logger().get_effective_level()
out["level"] = {10: "debug", 20: "info", 30: "warn", 40: "error", 50: "fatal"}.get(
    getattr(level, "value", level), level)
for name in ("chatter", "~/state", "/abs/name", "~", "2d/points", "a//b", "a/", "~x", "a~b",
             "x/_y", "x/3"):
    try:
        out[f"name {name}"] = node.resolve_topic_name(name)
    except Exception:  # noqa: BLE001 - rclpy raises its own validation errors
        out[f"name {name}"] = "invalid"
node.destroy_node()
try:
    node.get_logger().info("logged after destroy_node")
    out["log_after_destroy"] = "ok"
except Exception as exc:  # noqa: BLE001
    out["log_after_destroy"] = type(exc).__name__
rt.try_shutdown()
print("RESULT " + json.dumps(out, sort_keys=True))

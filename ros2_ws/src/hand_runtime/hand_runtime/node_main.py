"""What every node executable shares: declared parameters, --help, errors, spin, shutdown."""

from __future__ import annotations

import signal
import sys
import traceback
from dataclasses import dataclass
from typing import Any, Callable, Sequence


@dataclass(frozen=True)
class ParameterSpec:
    """A node parameter: its default (which fixes its type) and what it means."""

    name: str
    default: Any
    description: str
    read_only: bool = False


def declare_parameters(node: Any, specs: Sequence[ParameterSpec]) -> dict[str, Any]:
    """Declare each parameter with a ParameterDescriptor; the resulting values by name."""
    import hand_runtime

    descriptor_cls = hand_runtime.msg_type("rcl_interfaces/msg/ParameterDescriptor")
    values = {}
    for spec in specs:
        descriptor = descriptor_cls(description=spec.description, read_only=spec.read_only)
        values[spec.name] = node.declare_parameter(spec.name, spec.default, descriptor).value
    return values


def help_text(executable: str, description: str, specs: Sequence[ParameterSpec]) -> str:
    lines = [f"usage: {executable} [--ros-args [-p name:=value] [--params-file FILE] "
             "[-r from:=to] [--log-level LEVEL]]", "", description.strip(), ""]
    if specs:
        lines.append("parameters:")
        width = max(len(s.name) for s in specs)
        for s in specs:
            lines.append(f"  {s.name:<{width}}  {s.description} (default: {s.default!r})")
        lines.append("")
    lines += [
        "ROS arguments (after --ros-args):",
        "  -p name:=value       set a parameter (value read as YAML)",
        "  --params-file FILE   ROS 2 params file: <node>: {ros__parameters: {...}}",
        "  -r from:=to          remap a topic or service; -r __ns:=/x, -r __node:=name",
        "  --log-level LEVEL    debug, info, warn, error or fatal",
        "",
        "environment: ROS_DOMAIN_ID, HAND_RMW=rclpy|dds, "
        "ROS_AUTOMATIC_DISCOVERY_RANGE (default LOCALHOST: DDS stays on loopback)",
    ]
    return "\n".join(lines)


def run_node(make_node: Callable[[], Any], *, executable: str, description: str,
             parameters: Sequence[ParameterSpec] | None = None,
             argv: list[str] | None = None) -> int:
    """Init, build the node, spin until Ctrl-C or SIGTERM, shut down. Exit code 2 on bad
    arguments or configuration (while the node is being built), with a one-line message;
    an exception from the running node is printed with its traceback, exit code 1.
    `parameters` defaults to the node class's PARAMETERS, so --help lists them without
    starting DDS."""
    import hand_runtime

    if parameters is None:
        parameters = getattr(make_node, "PARAMETERS", ())
    argv = list(sys.argv[1:] if argv is None else argv)
    user_args = argv[: argv.index("--ros-args")] if "--ros-args" in argv else argv
    if "-h" in user_args or "--help" in user_args:
        print(help_text(executable, description, parameters))
        return 0
    node = None
    interrupted = False
    previous = _stop_on_first_signal()
    try:
        try:
            hand_runtime.init(args=argv)
            node = make_node()
        except (ValueError, TypeError, OSError) as exc:
            print(f"{executable}: error: {exc}", file=sys.stderr)
            return 2
        try:
            hand_runtime.spin(node)
        except KeyboardInterrupt:
            raise
        except Exception:  # noqa: BLE001 - the node's own failure: show where, exit 1
            traceback.print_exc()
            print(f"{executable}: the node failed (traceback above)", file=sys.stderr)
            return 1
    except KeyboardInterrupt:
        interrupted = True
    finally:
        try:
            if node is not None:
                node.destroy_node()
            hand_runtime.try_shutdown()
        finally:
            for sig, handler in previous.items():
                # Stopped by a signal, the process is on its way out: a later SIGTERM (a
                # launcher's escalation, a group kill) must not turn the clean exit into
                # "killed by SIGTERM" (exit -15). SIGINT goes back as it was, so an
                # in-process caller (a test) keeps its Ctrl-C.
                ignore = interrupted and sig == signal.SIGTERM
                signal.signal(sig, signal.SIG_IGN if ignore else handler)
    return 0


def _stop_on_first_signal() -> dict:
    """SIGINT and SIGTERM stop the node once; later ones are ignored, since launchers and
    `timeout` signal whole process groups and must not interrupt the clean shutdown that
    the first one started. Returns the handlers it replaced."""
    stopping = []

    def handler(signum: int, frame: Any) -> None:
        if not stopping:
            stopping.append(signum)
            raise KeyboardInterrupt

    return {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}

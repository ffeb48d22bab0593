"""What every node executable shares: declared parameters, --help, errors, spin, shutdown.

Signals are rclpy's own: its handler shuts the context down on SIGINT or SIGTERM and the
spin ends with ExternalShutdownException. Python's SIGINT handler is made a no-op first,
since a KeyboardInterrupt raised inside rclpy's C++ calls (a take converting a message)
surfaces as "RuntimeError: Unable to convert call argument" instead of a clean stop.
"""

from __future__ import annotations

import faulthandler
import signal
import sys
import traceback
from dataclasses import dataclass
from typing import Any, Callable, Sequence

from hand_runtime.loopback import apply_loopback_default


@dataclass(frozen=True)
class ParameterSpec:
    """A node parameter: its default (which fixes its type) and what it means.

    Read-only unless said otherwise: our nodes read their parameters once, at start, so a
    `ros2 param set` that rclpy accepted would change nothing (a max_effort "set
    successfully" and still the old limit). rclpy refuses a set of a read-only parameter
    with its own reason. read_only=False is for a parameter the node applies at run time,
    in its own set-parameters callback."""

    name: str
    default: Any
    description: str
    read_only: bool = True


def declare_parameters(node: Any, specs: Sequence[ParameterSpec]) -> dict[str, Any]:
    """Declare each parameter with a ParameterDescriptor; the resulting values by name."""
    from rcl_interfaces.msg import ParameterDescriptor

    values = {}
    for spec in specs:
        descriptor = ParameterDescriptor(description=spec.description, read_only=spec.read_only)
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
        "environment: ROS_DOMAIN_ID; DDS stays on loopback (a Fast DDS profile of the "
        "workspace) unless ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET or "
        "FASTRTPS_DEFAULT_PROFILES_FILE names a profile of your own",
    ]
    return "\n".join(lines)


def _configuration_errors() -> tuple[type[BaseException], ...]:
    """What building a node raises for bad arguments or parameters: exit 2, one line."""
    from rclpy.exceptions import ParameterException
    from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

    return (ValueError, TypeError, OSError, ParameterException, _rclpy.RCLError)


def build_or_destroy(node: Any, build: Callable[[], None]) -> None:
    """Run the rest of a node's __init__ (`build`); on any failure destroy the node and
    re-raise. run_node never gets a node whose __init__ failed, so nothing else would stop
    what `build` started (a plant or bus thread left running into interpreter exit
    crashes it). The node's destroy_node must cope with a half-built node."""
    try:
        build()
    except BaseException:
        node.destroy_node()
        raise


def run_node(make_node: Callable[[], Any], *, executable: str, description: str,
             parameters: Sequence[ParameterSpec] | None = None,
             argv: list[str] | None = None) -> int:
    """Init, build the node, spin until SIGINT or SIGTERM, shut down. Exit code 2 on bad
    arguments or configuration (while the node is being built), with a one-line message;
    an exception from the running node is printed with its traceback, exit code 1; 0 after
    a signal. `parameters` defaults to the node class's PARAMETERS, so --help lists them
    without starting DDS."""
    if parameters is None:
        parameters = getattr(make_node, "PARAMETERS", ())
    argv = list(sys.argv[1:] if argv is None else argv)
    user_args = argv[: argv.index("--ros-args")] if "--ros-args" in argv else argv
    if "-h" in user_args or "--help" in user_args:
        print(help_text(executable, description, parameters))
        return 0
    # A crash in native code (rclpy, MuJoCo, a driver) prints every thread's Python stack
    # instead of a bare "exit -11".
    faulthandler.enable()
    apply_loopback_default()
    import rclpy
    from rclpy.executors import ExternalShutdownException

    stopped = []
    previous = {s: signal.signal(s, lambda signum, frame: stopped.append(signum))
                for s in (signal.SIGINT, signal.SIGTERM)}
    errors = _configuration_errors()
    node = None
    initialized = False
    try:
        try:
            rclpy.init(args=[executable, *argv])
            initialized = True
            node = make_node()
        except ExternalShutdownException:
            return 0  # a signal while the node was being built
        except Exception as exc:
            # A signal while the node was being built invalidates the context, so the
            # build's next rclpy call raises ("context is invalid"): that is the stop.
            if stopped or (initialized and not rclpy.ok()):
                return 0
            if not isinstance(exc, errors):
                raise
            print(f"{executable}: error: {_one_line(exc)}", file=sys.stderr)
            return 2
        if stopped:  # a signal before rclpy's handler was installed
            return 0
        try:
            rclpy.spin(node)
        except (ExternalShutdownException, KeyboardInterrupt):
            pass
        except Exception:  # noqa: BLE001 - the node's own failure: show where, exit 1
            if not rclpy.ok():  # a callback cut short by the shutdown a signal began
                return 0
            traceback.print_exc()
            print(f"{executable}: the node failed (traceback above)", file=sys.stderr)
            return 1
        return 0
    finally:
        # On the way out: later signals (a launcher's escalation, a group kill) must not
        # turn the clean exit into "killed by SIGTERM".
        for sig in previous:
            signal.signal(sig, signal.SIG_IGN)
        if node is not None:
            try:
                node.destroy_node()
            except Exception:  # noqa: BLE001 - destroying after shutdown is best effort
                pass
        rclpy.try_shutdown()
        for sig, handler in previous.items():
            if sig == signal.SIGINT or not stopped:  # an in-process caller keeps Ctrl-C
                signal.signal(sig, handler)


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return text or type(exc).__name__

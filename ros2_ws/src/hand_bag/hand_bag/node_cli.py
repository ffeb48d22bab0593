"""`ros2 bag`-style flags for the recorder and player executables.

Each flag sets one declared node parameter, so `recorder_node -o run1 --compression lz4`
and `recorder_node --ros-args -p output:=run1 -p compression:=lz4` are the same; what
follows `--ros-args` goes to the node as usual.
"""

from __future__ import annotations

import argparse
import inspect
import sys
from typing import Any, Callable, Sequence

from hand_runtime.node_main import ParameterSpec, run_node


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # type: ignore[override]
        raise SystemExit(f"{self.prog}: error: {message} (see '{self.prog} --help')")


def make_parser(prog: str, description: str, epilog: str) -> argparse.ArgumentParser:
    return _Parser(prog=prog, description=inspect.cleandoc(description), epilog=epilog,
                   formatter_class=argparse.RawDescriptionHelpFormatter)


def parameter_help(specs: Sequence[ParameterSpec]) -> str:
    width = max(len(s.name) for s in specs)
    lines = ["node parameters (each flag above sets one; also --ros-args -p name:=value):"]
    lines += [f"  {s.name:<{width}}  {s.description} (default: {s.default!r})" for s in specs]
    lines.append("environment: ROS_DOMAIN_ID; DDS stays on loopback unless "
                 "ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET or FASTRTPS_DEFAULT_PROFILES_FILE names "
                 "a profile of your own")
    return "\n".join(lines)


def run_with_flags(node_cls: Any, parser: argparse.ArgumentParser,
                   to_parameters: Callable[[argparse.Namespace], tuple[dict, list[str]]],
                   argv: Sequence[str] | None, *, executable: str) -> int:
    """Parse flags, then run the node with them as parameter overrides; the exit code.
    `to_parameters` returns (parameter values, extra ROS arguments such as remaps)."""
    from rclpy.parameter import Parameter

    argv = list(sys.argv[1:] if argv is None else argv)
    split = argv.index("--ros-args") if "--ros-args" in argv else len(argv)
    flags, ros_args = argv[:split], argv[split:]
    if "-h" in flags or "--help" in flags:
        print(parser.format_help())
        print(parameter_help(node_cls.PARAMETERS))
        return 0
    try:
        values, extra = to_parameters(parser.parse_args(flags))
    except SystemExit as exc:
        if isinstance(exc.code, str):
            print(exc.code, file=sys.stderr)
            return 2
        return int(exc.code or 0)
    overrides = [Parameter(k, value=v) for k, v in values.items()]
    if extra:
        ros_args = (ros_args or ["--ros-args"]) + extra
    holder: dict[str, Any] = {}

    def make() -> Any:
        holder["node"] = node_cls(parameter_overrides=overrides)
        return holder["node"]

    code = run_node(make, executable=executable, description=node_cls.__doc__ or "",
                    parameters=node_cls.PARAMETERS, argv=ros_args)
    node = holder.get("node")
    return code or int(getattr(node, "exit_code", 0))

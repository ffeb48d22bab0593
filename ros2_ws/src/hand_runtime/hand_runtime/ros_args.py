"""`--ros-args` parsing and ROS 2 params-file loading, as rcl_arguments does it."""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from hand_runtime.names import InvalidNameError, Remap

LOG_LEVELS = ("debug", "info", "warn", "error", "fatal")


class RosArgsError(ValueError):
    """Malformed --ros-args or params file; the message names the problem."""


@dataclass
class RosArgs:
    """What a process was given after --ros-args, plus the remaining user arguments."""

    user_args: list[str] = field(default_factory=list)
    params: list[tuple[str | None, str, Any]] = field(default_factory=list)  # (node, name, value)
    params_files: list[Path] = field(default_factory=list)
    remaps: list[Remap] = field(default_factory=list)
    log_level: str | None = None
    log_levels: dict[str, str] = field(default_factory=dict)  # logger name -> level
    enclave: str | None = None
    # (is_file, index into params_files or params) in command-line order: rcl applies
    # --params-file and -p in the order given, a later value replacing an earlier one.
    order: list[tuple[bool, int]] = field(default_factory=list)

    def parameter_overrides(self, node_name: str, fq_name: str) -> dict[str, Any]:
        """Parameter values for one node: params files and -p in command-line order,
        later wins, as rcl_arguments does (files first where the order is not known)."""
        order = self.order or ([(True, i) for i in range(len(self.params_files))]
                               + [(False, i) for i in range(len(self.params))])
        values: dict[str, Any] = {}
        for is_file, index in order:
            if is_file:
                values.update(load_params_file(self.params_files[index], fq_name))
                continue
            node, name, value = self.params[index]
            if node is None or node in (node_name, fq_name):
                values[name] = value
        return values


def parse_ros_args(argv: list[str]) -> RosArgs:
    """Split argv into user args and the --ros-args sections (ended by --)."""
    out = RosArgs()
    i, in_ros = 0, False
    while i < len(argv):
        arg = argv[i]
        if arg == "--ros-args":
            in_ros = True
        elif arg == "--" and in_ros:
            in_ros = False
        elif not in_ros:
            out.user_args.append(arg)
        else:
            i = _parse_ros_flag(argv, i, out)
        i += 1
    return out


def _parse_ros_flag(argv: list[str], i: int, out: RosArgs) -> int:
    flag = argv[i]
    takes_value = ("-p", "--param", "-r", "--remap", "--params-file", "--log-level", "-e",
                   "--enclave")
    if flag not in takes_value:
        if flag in ("--disable-rosout-logs", "--disable-stdout-logs", "--enable-rosout-logs",
                    "--enable-stdout-logs", "--disable-external-lib-logs"):
            return i
        raise RosArgsError(f"unknown --ros-args flag '{flag}'")
    if i + 1 >= len(argv):
        raise RosArgsError(f"'{flag}' needs a value")
    value = argv[i + 1]
    if flag in ("-p", "--param"):
        out.params.append(parse_param_rule(value))
        out.order.append((False, len(out.params) - 1))
    elif flag in ("-r", "--remap"):
        try:
            out.remaps.append(Remap.parse(value))
        except InvalidNameError as exc:
            raise RosArgsError(str(exc)) from None
    elif flag == "--params-file":
        out.params_files.append(Path(value))
        out.order.append((True, len(out.params_files) - 1))
        load_params_file(Path(value), "/check")  # fail early on a malformed file
    elif flag == "--log-level":
        name, sep, level = value.rpartition(":=")
        if sep:  # --log-level logger.name:=level, as rcl takes it
            out.log_levels[name.strip()] = parse_log_level(level)
        else:
            out.log_level = parse_log_level(value)
    else:
        out.enclave = value
    return i + 1


def parse_param_rule(rule: str) -> tuple[str | None, str, Any]:
    """`[node:]name:=value` with the value read as YAML, like rcl."""
    if ":=" not in rule:
        raise RosArgsError(f"parameter rule '{rule}' has no ':=' (expected name:=value)")
    left, raw = rule.split(":=", 1)
    node, _, name = left.rpartition(":")
    if not name:
        raise RosArgsError(f"parameter rule '{rule}' has no parameter name")
    return node or None, name, parse_param_value(raw)


def parse_param_value(raw: str) -> Any:
    try:
        value = yaml.safe_load(raw) if raw.strip() else ""
    except yaml.YAMLError:
        return raw
    return check_param_value(value, raw)


def check_param_value(value: Any, where: str) -> Any:
    """A parameter value must be a scalar or a homogeneous list of scalars."""
    if value is None:
        return ""  # rcl reads an empty value as the string ""
    if isinstance(value, (bool, int, float, str)):
        return value
    if isinstance(value, list):
        kinds = {bool if isinstance(v, bool) else type(v) for v in value}
        if kinds <= {int, float} and len(kinds) == 2:
            return [float(v) for v in value]
        if len(kinds) <= 1 and kinds <= {bool, int, float, str}:
            return value
    raise RosArgsError(f"parameter value {where!r} must be a scalar or a list of one type")


def parse_log_level(value: str) -> str:
    level = value.split(":")[-1].strip().lower()
    level = "warn" if level == "warning" else level
    if level not in LOG_LEVELS:
        raise RosArgsError(f"log level '{value}' is not one of {', '.join(LOG_LEVELS)}")
    return level


def load_params_file(path: Path, fq_node_name: str) -> dict[str, Any]:
    """Parameters in a ROS 2 params file that apply to `fq_node_name` (e.g. /hand/sim).

    Format: `<node or /ns/node or /** or wildcard>: {ros__parameters: {name: value}}`,
    nested mappings flattened with dots.
    """
    try:
        doc = yaml.safe_load(Path(path).read_text())
    except OSError as exc:
        raise RosArgsError(f"params file {path}: cannot read ({exc.strerror})") from None
    except yaml.YAMLError as exc:
        raise RosArgsError(f"params file {path}: not valid YAML ({_first_line(exc)})") from None
    if not isinstance(doc, dict):
        raise RosArgsError(f"params file {path}: expected a mapping of node names at the top")
    values: dict[str, Any] = {}
    for key, body in doc.items():
        if not isinstance(body, dict) or set(body) != {"ros__parameters"}:
            raise RosArgsError(
                f"params file {path}: '{key}' must hold exactly one key 'ros__parameters'"
            )
        if not isinstance(body["ros__parameters"], dict):
            raise RosArgsError(f"params file {path}: '{key}.ros__parameters' must be a mapping")
        flat = _flatten(body["ros__parameters"], "", path)
        if _node_matches(str(key), fq_node_name):
            values.update(flat)
    return values


def _flatten(tree: dict, prefix: str, path: Path) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for name, value in tree.items():
        full = f"{prefix}{name}"
        if isinstance(value, dict):
            out.update(_flatten(value, full + ".", path))
        else:
            try:
                out[full] = check_param_value(value, f"{path}: {full}")
            except RosArgsError as exc:
                raise RosArgsError(f"params file {exc}") from None
    return out


def _node_matches(pattern: str, fq_name: str) -> bool:
    """rcl's rule: the key is a fully qualified node name (a bare `name` is `/name`, the
    root namespace), where `*` stands for one token and `**` for any number of them."""
    tokens = pattern.strip("/").split("/")
    regex = ""
    for token in tokens:
        if token == "**":
            regex += "(?:/[^/]+)*"
        else:
            regex += "/" + re.escape(token).replace(r"\*", "[^/]*")
    return re.fullmatch(regex or "/", fq_name) is not None


def _first_line(exc: Exception) -> str:
    return str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__

"""Read ROS 2 YAML launch files (the `launch_yaml` frontend of `ros2 launch`) into node specs.

Pure: no processes are started. The subset read here keeps the meaning `ros2 launch` gives
it, so one file serves both::

    launch:
      - arg: {name: preset, default: pupin, description: hand preset}
      - let: {name: ns, value: /hand}
      - node:
          pkg: hand_sim
          exec: sim_node
          name: sim
          namespace: $(var ns)
          args: --verbose
          ros_args: --log-level debug
          param:
            - {name: preset, value: $(var preset)}
            - {name: gains, param: [{name: kp, value: 2.0}]}     # gains.kp
            - {from: $(find-pkg-share hand_bringup)/config/sim.yaml}
          remap: [{from: joint_states, to: /hand/joint_states}]
          env: [{name: MUJOCO_GL, value: egl}]
      - include:
          file: $(dirname)/other.launch.yaml
          arg: [{name: preset, value: $(var preset)}]
      - group:                      # a second hand: everything below in /left_hand
          scoped: true              # (the default) what is set inside stays inside
          children:
            - push-ros-namespace: {namespace: left_hand}
            - node: {pkg: hand_sim, exec: sim_node}               # /left_hand/hand_sim
            - node: {pkg: hand_control, exec: controller_node, namespace: ctl}  # /left_hand/ctl

Actions: ``arg``, ``let``, ``node``, ``include``, ``group`` (``scoped``, ``forwarding``,
``keep``, ``children``, or just a list of actions) and ``push-ros-namespace`` (also spelt
``push_ros_namespace``), each optionally with ``if``/``unless``. Substitutions: ``$(var n)``,
``$(env N [default])``, ``$(optenv N [default])``, ``$(find-pkg-share pkg)``, ``$(dirname)``,
``$(filename)``. As in `ros2 launch`, an included file sees and changes the includer's
launch configurations (no scoping; a scoped group is what scopes), relative include paths
are relative to the working directory, and text in ``args`` is split like a shell while
each substitution's value stays inside one argument.

Namespaces follow launch_ros: a pushed namespace is the launch configuration
``ros_namespace``; a node's relative ``namespace`` goes under it, an absolute one replaces
it, and a node without one gets it (or none, and keeps the namespace its code gives it).
"""

from __future__ import annotations

import os
import re
import shlex
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from hand_bringup import executables
from hand_runtime.cli_errors import UsageError

# Actions `ros2 launch` has that this reader does not (yet): named so that the error says
# "not supported" rather than "unknown", which would suggest a typo.
_UNSUPPORTED_ACTIONS = frozenset({
    "executable", "timer", "log", "set_env", "unset_env", "append_env",
    "set_parameter", "set_remap", "set_use_sim_time",
    "node_container", "load_composable_node", "composable_node", "lifecycle_node", "for",
    "reset", "shutdown",
})
_SUPPORTED = "arg, let, node, include, group, push-ros-namespace"
_MAX_INCLUDE_DEPTH = 32
ROS_NAMESPACE = "ros_namespace"  # the launch configuration launch_ros pushes namespaces in
# rcl's namespace rule: absolute, tokens of alphanumerics and _ not starting with a digit
_NAMESPACE = re.compile(r"/|(/[A-Za-z_][A-Za-z0-9_]*)+")


@dataclass(frozen=True)
class LaunchArgument:
    """An ``arg`` a launch file declares: what `hand launch file name:=value` may set."""

    name: str
    default: str | None = None
    description: str = ""


@dataclass(frozen=True)
class NodeSpec:
    """One node to start, with every substitution resolved."""

    package: str
    executable: str
    name: str | None = None
    namespace: str | None = None  # absolute, as launch_ros makes it
    args: tuple[str, ...] = ()  # before --ros-args
    params: tuple[tuple[str, str], ...] = ()  # (dotted name, value as `-p` reads it)
    params_files: tuple[str, ...] = ()
    remaps: tuple[tuple[str, str], ...] = ()
    ros_args: tuple[str, ...] = ()  # the node's `ros_args`, verbatim
    env: tuple[tuple[str, str], ...] = ()
    exec_name: str | None = None
    source: str = ""  # the launch file that declared the node
    # ("-p", "name:=value") and ("--params-file", path) in the order the file lists them:
    # rcl applies them in command-line order, later wins (as launch_ros passes them).
    param_args: tuple[tuple[str, str], ...] = ()

    @property
    def label(self) -> str:
        """The name its output is prefixed with: exec_name, else name, else executable."""
        return self.exec_name or self.name or self.executable

    def argv(self) -> list[str]:
        """The node's command-line arguments, in the form `ros2 run` would be given them."""
        ros: list[str] = []
        if self.name is not None:
            ros += ["-r", f"__node:={self.name}"]
        if self.namespace is not None:
            ros += ["-r", f"__ns:={self.namespace}"]
        if self.param_args:
            ros += [word for pair in self.param_args for word in pair]
        else:  # a spec built by hand: files first, so that its values win
            for path in self.params_files:
                ros += ["--params-file", path]
            for key, value in self.params:
                ros += ["-p", f"{key}:={value}"]
        for source, target in self.remaps:
            ros += ["-r", f"{source}:={target}"]
        ros += self.ros_args
        return [*self.args, "--ros-args", *ros] if ros else list(self.args)


@dataclass
class LaunchDescription:
    """What a launch file (with its includes) starts, and the arguments it declares."""

    nodes: list[NodeSpec] = field(default_factory=list)
    arguments: list[LaunchArgument] = field(default_factory=list)


def parse_launch_file(path: str | os.PathLike[str],
                      arguments: Mapping[str, str] | None = None) -> LaunchDescription:
    """Read the launch file at ``path`` with command-line launch ``arguments``.

    Raises UsageError naming the problem for a missing file, bad YAML, an unknown action or
    key, a missing required or an undeclared launch argument.
    """
    return _parse(lambda state: state.include(Path(path)), arguments)


def parse_launch_text(text: str, arguments: Mapping[str, str] | None = None,
                      path: str | os.PathLike[str] = "<string>") -> LaunchDescription:
    """Like :func:`parse_launch_file` for YAML text; ``path`` names it (and its dirname)."""
    return _parse(lambda state: state.run_file(text, Path(path).absolute()), arguments)


def _parse(body: Callable[[_State], None],
           arguments: Mapping[str, str] | None) -> LaunchDescription:
    given = dict(arguments or {})
    state = _State(configs=dict(given))
    body(state)
    declared = {a.name for a in state.out.arguments}
    unknown = sorted(set(given) - declared)
    if unknown:
        raise UsageError(f"unknown launch argument '{unknown[0]}' (declared: "
                         f"{', '.join(sorted(declared)) or 'none'})")
    return state.out


@dataclass
class _State:
    configs: dict[str, str]  # launch configurations, shared with includes as in ros2 launch
    out: LaunchDescription = field(default_factory=LaunchDescription)
    files: list[Path] = field(default_factory=list)  # the include stack; [-1] is current

    # -- files and actions -------------------------------------------------------------

    def error(self, message: str) -> UsageError:
        where = f"{self.files[-1]}: " if self.files else ""
        return UsageError(where + message)

    def include(self, path: Path) -> None:
        if path.suffix not in (".yaml", ".yml"):
            raise self.error(f"'{path}' is not a YAML launch file; hand launch reads "
                             "*.launch.yaml files only")
        try:
            text = path.read_text(encoding="utf-8")
        except FileNotFoundError:
            raise self.error(f"launch file not found: {path}") from None
        except OSError as exc:
            raise self.error(f"cannot read launch file {path}: {exc.strerror}") from None
        self.run_file(text, path.absolute())

    def run_file(self, text: str, path: Path) -> None:
        if path in self.files or len(self.files) >= _MAX_INCLUDE_DEPTH:
            raise self.error(f"include cycle: {path} includes itself")
        self.files.append(path)
        try:
            try:
                root = yaml.safe_load(text)
            except yaml.YAMLError as exc:
                mark = getattr(exc, "problem_mark", None)
                line = f" (line {mark.line + 1})" if mark is not None else ""
                problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
                raise self.error(f"invalid YAML: {problem}{line}") from None
            if not isinstance(root, dict) or list(root) != ["launch"]:
                raise self.error("a YAML launch file is a mapping with the single key "
                                 "'launch' holding a list of actions")
            actions = root["launch"] or []
            if not isinstance(actions, list):
                raise self.error("'launch' must hold a list of actions")
            for entry in actions:
                self.action(entry)
        finally:
            self.files.pop()

    def action(self, entry: Any) -> None:
        if not isinstance(entry, dict) or len(entry) != 1:
            raise self.error(f"each action is a mapping with one key, like '- node: {{...}}'; "
                             f"got {entry!r}")
        kind, body = next(iter(entry.items()))
        handler = {"arg": self.arg, "let": self.let, "node": self.node,
                   "include": self.include_action, "group": self.group,
                   "push-ros-namespace": self.push_ros_namespace,
                   "push_ros_namespace": self.push_ros_namespace}.get(kind)
        if handler is None:
            if kind in _UNSUPPORTED_ACTIONS:
                raise self.error(f"action '{kind}' is not supported by hand launch "
                                 f"(supported: {_SUPPORTED})")
            raise self.error(f"unknown action '{kind}' (supported: {_SUPPORTED})")
        if kind == "include" and isinstance(body, str):
            body = {"file": body}  # launch_yaml's short form `- include: path`
        if kind == "group" and isinstance(body, list):
            body = {"children": body}  # launch_yaml's short form: the actions themselves
        if not isinstance(body, dict):
            raise self.error(f"'{kind}' must be a mapping of attributes, got {body!r}")
        if self.condition(kind, body):
            handler(body)

    def condition(self, kind: str, body: dict[str, Any]) -> bool:
        if "if" in body and "unless" in body:
            raise self.error(f"{kind}: 'if' and 'unless' cannot be used together")
        for key, wanted in (("if", True), ("unless", False)):
            if key in body:
                value = self.text(body[key], f"{kind}.{key}").strip().lower()
                if value not in ("true", "1", "false", "0"):
                    raise self.error(f"{kind}.{key}: {body[key]} is '{value}', expected "
                                     "true, false, 1 or 0")
                return (value in ("true", "1")) == wanted
        return True

    def keys(self, kind: str, body: dict[str, Any], required: set[str], optional: set[str]
             ) -> None:
        allowed = required | optional | {"if", "unless"}
        for key in body:
            if key not in allowed:
                raise self.error(f"{kind}: unknown key '{key}' (allowed: "
                                 f"{', '.join(sorted(allowed))})")
        for key in sorted(required):
            if key not in body:
                raise self.error(f"{kind}: missing required key '{key}'")

    def arg(self, body: dict[str, Any]) -> None:
        if "choices" in body:  # launch has it in Python; Jazzy's launch_yaml rejects it
            raise self.error("arg: 'choices' is not supported: ros2 launch on Jazzy rejects "
                             "it in YAML launch files (\"Unexpected attribute in `arg`\")")
        self.keys("arg", body, {"name"}, {"default", "description"})
        name = self.text(body["name"], "arg.name")
        default = self.text(body["default"], "arg.default") if "default" in body else None
        declared = LaunchArgument(name, default, str(body.get("description", "")))
        if all(a.name != name for a in self.out.arguments):
            self.out.arguments.append(declared)
        if name not in self.configs:
            if default is None:
                hint = f" ({declared.description})" if declared.description else ""
                raise self.error(f"launch argument '{name}' is required{hint}: "
                                 f"pass {name}:=<value>")
            self.configs[name] = default

    def let(self, body: dict[str, Any]) -> None:
        self.keys("let", body, {"name", "value"}, set())
        self.configs[self.text(body["name"], "let.name")] = self.text(body["value"], "let.value")

    def include_action(self, body: dict[str, Any]) -> None:
        self.keys("include", body, {"file"}, {"arg", "let"})
        path = Path(self.text(body["file"], "include.file"))
        # Values are all expanded before any is set, in the includer's context.
        values = [(self.text(a.get("name"), "include.arg.name"),
                   self.text(a.get("value"), "include.arg.value"))
                  for a in self.entries(body, "arg", "include", {"name", "value"})
                  + self.entries(body, "let", "include", {"name", "value"})]
        self.configs.update(values)
        self.include(path)

    def node(self, body: dict[str, Any]) -> None:
        self.keys("node", body, {"pkg", "exec"},
                  {"name", "namespace", "exec_name", "args", "ros_args", "param", "remap",
                   "env", "output", "emulate_tty"})  # output: every node prints to screen
        params: list[tuple[str, str]] = []
        files: list[str] = []
        ordered: list[tuple[str, str]] = []
        for entry in self.entries(body, "param", "node", {"name", "value", "param", "from"}):
            if "from" in entry:
                if "name" in entry or "value" in entry or "param" in entry:
                    raise self.error("node.param: 'from' (a params file) takes no "
                                     "name, value or param")
                files.append(self.text(entry["from"], "node.param.from"))
                ordered.append(("--params-file", files[-1]))
            else:
                values = self.param(entry, "")
                params += values
                ordered += [("-p", f"{key}:={value}") for key, value in values]
        own = self.text(body["namespace"], "node.namespace") if "namespace" in body else None
        namespace = self.namespace(self.configs.get(ROS_NAMESPACE), own)
        self.out.nodes.append(NodeSpec(
            package=self.text(body["pkg"], "node.pkg"),
            executable=self.text(body["exec"], "node.exec"),
            name=self.optional_text(body, "name", "node"),
            namespace=namespace,
            args=self.command_line(body.get("args"), "node.args"),
            params=tuple(params),
            params_files=tuple(files),
            remaps=tuple((self.text(r.get("from"), "node.remap.from"),
                          self.text(r.get("to"), "node.remap.to"))
                         for r in self.entries(body, "remap", "node", {"from", "to"})),
            ros_args=self.command_line(body.get("ros_args"), "node.ros_args"),
            env=tuple((self.text(e.get("name"), "node.env.name"),
                       self.text(e.get("value"), "node.env.value"))
                      for e in self.entries(body, "env", "node", {"name", "value"})),
            exec_name=self.optional_text(body, "exec_name", "node"),
            source=str(self.files[-1]),
            param_args=tuple(ordered),
        ))

    def group(self, body: dict[str, Any]) -> None:
        self.keys("group", body, {"children"}, {"scoped", "forwarding", "keep"})
        scoped = self.flag(body, "scoped", True)
        forwarding = self.flag(body, "forwarding", True)
        children = body["children"] or []
        if not isinstance(children, list):
            raise self.error("group.children must be a list of actions")
        # keep: launch configurations for the group, evaluated before any is cleared
        kept = {self.text(k.get("name"), "group.keep.name"):
                self.text(k.get("value"), "group.keep.value")
                for k in self.entries(body, "keep", "group", {"name", "value"})}
        outer = dict(self.configs)
        if scoped and not forwarding:
            self.configs.clear()
        self.configs.update(kept)
        try:
            for entry in children:
                self.action(entry)
        finally:
            if scoped:  # what the children set (a pushed namespace too) ends here
                self.configs.clear()
                self.configs.update(outer)

    def push_ros_namespace(self, body: dict[str, Any]) -> None:
        self.keys("push-ros-namespace", body, {"namespace"}, set())
        pushed = self.text(body["namespace"], "push-ros-namespace.namespace")
        self.configs[ROS_NAMESPACE] = self.namespace(self.configs.get(ROS_NAMESPACE), pushed)

    def namespace(self, base: str | None, ns: str | None) -> str | None:
        """launch_ros's prefix_namespace then make_namespace_absolute, checked by rcl's
        rule: `ns` under `base` when relative, `ns` alone when absolute."""
        if ns is None and base is None:
            return None
        if ns is None:
            combined = base
        elif not base or ns.startswith("/"):
            combined = ns
        else:
            combined = ("" if base == "/" else base) + "/" + ns
        combined = "/" + combined.strip("/")
        if not _NAMESPACE.fullmatch(combined):
            raise self.error(f"invalid namespace '{combined}': it must be absolute, made "
                             "of alphanumerics and '_', no token starting with a digit")
        return combined

    def flag(self, body: dict[str, Any], key: str, default: bool) -> bool:
        # launch_yaml takes a YAML bool here, not text (no substitutions)
        if key not in body:
            return default
        if not isinstance(body[key], bool):
            raise self.error(f"group.{key} must be true or false, got {body[key]!r}")
        return body[key]

    def param(self, entry: dict[str, Any], prefix: str) -> list[tuple[str, str]]:
        if "name" not in entry or ("value" in entry) == ("param" in entry):
            raise self.error(f"node.param: each parameter needs 'name' and either 'value' or "
                             f"nested 'param', got {entry!r}")
        name = prefix + self.text(entry["name"], "node.param.name")
        if "param" in entry:  # a group: its parameters are named <group>.<name>
            nested = self.entries(entry, "param", "node.param", {"name", "value", "param"})
            return [p for sub in nested for p in self.param(sub, name + ".")]
        return [(name, self.param_value(entry["value"]))]

    def param_value(self, value: Any) -> str:
        # A string is passed as its substituted text: `-p` reads it as YAML, just as
        # launch_ros reads a substituted string, so '2' is an int and "'2'" a string.
        if isinstance(value, str):
            return self.expand(value)
        if isinstance(value, list):
            value = [self.expand(v) if isinstance(v, str) else v for v in value]
        if value is None or isinstance(value, dict):
            raise self.error(f"node.param: unsupported value {value!r}")
        dumped = yaml.safe_dump(value, default_flow_style=True, width=1 << 30)
        return dumped.removesuffix("...\n").strip()

    # -- values ------------------------------------------------------------------------

    def entries(self, body: dict[str, Any], key: str, kind: str, allowed: set[str]
                ) -> list[dict[str, Any]]:
        items = body.get(key) or []
        if not isinstance(items, list) or not all(isinstance(i, dict) for i in items):
            raise self.error(f"{kind}.{key} must be a list of mappings")
        for item in items:
            for k in item:
                if k not in allowed:
                    raise self.error(f"{kind}.{key}: unknown key '{k}' (allowed: "
                                     f"{', '.join(sorted(allowed))})")
        return items

    def optional_text(self, body: dict[str, Any], key: str, kind: str) -> str | None:
        return self.text(body[key], f"{kind}.{key}") if key in body else None

    def text(self, value: Any, where: str) -> str:
        if isinstance(value, bool):
            return "true" if value else "false"
        if isinstance(value, (int, float)):
            return str(value)
        if not isinstance(value, str):
            raise self.error(f"{where}: expected text, got {value!r}")
        return self.expand(value)

    def command_line(self, value: Any, where: str) -> tuple[str, ...]:
        if value is None:
            return ()
        if isinstance(value, list):  # one argument per item (a hand launch convenience)
            return tuple(self.text(v, where) for v in value)
        if not isinstance(value, str):
            raise self.error(f"{where}: expected a command line, got {value!r}")
        words: list[str] = []
        current: str | None = None
        for is_substitution, piece in self.parts(value):
            if is_substitution:  # a substituted value is never split, as in launch
                current = (current or "") + piece
                continue
            try:
                split = shlex.split(piece)
            except ValueError as exc:
                raise self.error(f"{where}: {exc} in {value!r}") from None
            if piece[:1].isspace() or (not split and piece.strip() == ""):
                if current is not None:
                    words.append(current)
                current = None
            for i, word in enumerate(split):
                if i > 0 and current is not None:
                    words.append(current)
                    current = None
                current = (current or "") + word
            if piece[-1:].isspace() and current is not None:
                words.append(current)
                current = None
        if current is not None:
            words.append(current)
        return tuple(words)

    # -- substitutions -----------------------------------------------------------------

    def expand(self, text: str) -> str:
        return "".join(piece for _, piece in self.parts(text))

    def parts(self, text: str) -> list[tuple[bool, str]]:
        """``text`` as (is_substitution, value) pieces, substitutions resolved."""
        pieces: list[tuple[bool, str]] = []
        i = 0
        while i < len(text):
            start = text.find("$(", i)
            if start < 0:
                pieces.append((False, text[i:]))
                break
            if start > i:
                pieces.append((False, text[i:start]))
            value, i = self.substitution(text, start + 2)
            pieces.append((True, value))
        return pieces

    def substitution(self, text: str, i: int) -> tuple[str, int]:
        """Resolve the substitution whose name starts at ``text[i]``; return it and the end."""
        words: list[str] = []
        word: str | None = None
        while True:
            if i >= len(text):
                raise self.error(f"unterminated substitution in {text!r}")
            char = text[i]
            if char == ")":
                i += 1
                break
            if char.isspace():
                if word is not None:
                    words.append(word)
                word = None
                i += 1
            elif text.startswith("$(", i):
                value, i = self.substitution(text, i + 2)
                word = (word or "") + value
            elif char in "'\"":
                end = text.find(char, i + 1)
                if end < 0:
                    raise self.error(f"unterminated quote in {text!r}")
                word = (word or "") + self.expand(text[i + 1:end])
                i = end + 1
            else:
                word = (word or "") + char
                i += 1
        if word is not None:
            words.append(word)
        if not words:
            raise self.error(f"empty substitution '$()' in {text!r}")
        return self.resolve(words[0], words[1:]), i

    def resolve(self, name: str, args: list[str]) -> str:
        def arity(low: int, high: int) -> None:
            if not low <= len(args) <= high:
                count = str(low) if low == high else f"{low} to {high}"
                raise self.error(f"$({name} ...) takes {count} argument(s), got {len(args)}")

        if name == "var":
            arity(1, 1)
            if args[0] not in self.configs:
                raise self.error(f"$(var {args[0]}): launch configuration '{args[0]}' is not "
                                 "set (declare it with 'arg' or 'let' before using it)")
            return self.configs[args[0]]
        if name in ("env", "optenv"):
            arity(1, 2)
            if args[0] in os.environ:
                return os.environ[args[0]]
            if len(args) == 2 or name == "optenv":
                return args[1] if len(args) == 2 else ""
            raise self.error(f"$(env {args[0]}): environment variable '{args[0]}' is not set "
                             f"(give a default: $(env {args[0]} <default>))")
        if name == "find-pkg-share":
            arity(1, 1)
            return str(executables.package_share_directory(args[0]))
        if name in ("dirname", "filename"):
            arity(0, 0)
            current = self.files[-1] if self.files else Path.cwd() / "<string>"
            return str(current.parent if name == "dirname" else current)
        raise self.error(f"unknown substitution '$({name})' (supported: var, env, optenv, "
                         "find-pkg-share, dirname, filename)")

"""Package READMEs' parameter tables, generated from the nodes' PARAMETERS (issue 24).

A node's parameters are declared once, in its class's `PARAMETERS` (`ParameterSpec`s:
name, default, description, read-only); `--help` and `ros2 param describe` show them from
there, and so does its package README, between markers this module rewrites:

    <!-- parameters: hand_sim.sim_node:SimNode -->
    (the generated table)
    <!-- end parameters -->

    python -m hand_runtime.parameter_docs --write   # regenerate every README's tables
    python -m hand_runtime.parameter_docs --check   # exit 1 if any table is stale

`--check` also fails for a node class with `PARAMETERS` (found by parsing each package's
non-test code, not by importing it) whose package README has no block, and for a block
naming a class that does not exist or lives in another package: nothing is left
undocumented, nothing documented that is gone. The node modules are imported by name
(importlib) only to read their `PARAMETERS`, so this bottom-layer package imports no
other hand_* package of its own.
"""

from __future__ import annotations

import argparse
import ast
import difflib
import importlib
import json
import math
import re
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import yaml

# Markers count only on a line of their own (a README may quote one in its text).
BEGIN = re.compile(r"^<!-- parameters: (?P<target>[\w.]+:\w+) -->[ \t]*$", re.MULTILINE)
END = "<!-- end parameters -->"
_END = re.compile(rf"^{re.escape(END)}[ \t]*$", re.MULTILINE)
# Build output and tests are not a package's nodes (a test's tiny node documents nothing).
_SKIPPED_DIRS = {"test", "tests", "build", "install", "log"}


def default_workspace() -> Path:
    """ros2_ws/src of the checkout this module is in (an editable install's source tree),
    else ./ros2_ws/src: READMEs are not installed, so the docs are made in a checkout."""
    here = Path(__file__).resolve().parents[2]
    if (here / "hand_runtime" / "package.xml").is_file():
        return here
    return Path.cwd() / "ros2_ws" / "src"


def ros_type(value: Any) -> str:
    """The ROS parameter type rclpy gives a parameter declared with this default, by
    rclpy's own rule (bool before integer, an empty list a byte_array)."""
    from rclpy.parameter import Parameter

    try:
        kind = Parameter.Type.from_parameter_value(value)
    except TypeError:
        raise TypeError(f"{value!r} is not a ROS parameter value") from None
    return "not set" if kind == Parameter.Type.NOT_SET else kind.name.lower()


def format_default(value: Any) -> str:
    """The default as one writes it after `-p name:=` or in a params file (YAML), in a
    code span: true/false, numbers as Python prints them, strings bare unless YAML would
    read them as something else (then quoted)."""
    return f"`{_yaml_text(value)}`".replace("|", "\\|")


def _yaml_text(value: Any) -> str:
    if value is None:
        return "~"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        if math.isnan(value):
            return ".nan"
        return repr(value) if math.isfinite(value) else ("-.inf" if value < 0 else ".inf")
    if isinstance(value, int):
        return str(value)
    if isinstance(value, str):
        try:
            bare = value != "" and yaml.safe_load(value) == value and value.strip() == value
        except yaml.YAMLError:
            bare = False
        return value if bare else json.dumps(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_yaml_text(v) for v in value) + "]"
    return repr(value)


def _cell(text: str) -> str:
    """A description as one table cell: one line, `|` escaped (it would end the cell),
    and outside code spans `*` and `<` too (emphasis in N*m*s, `<finger>` taken for an
    HTML tag and dropped)."""
    pieces = " ".join(str(text).split()).split("`")
    for i in range(0, len(pieces), 2):  # the even pieces are outside code spans
        pieces[i] = pieces[i].replace("*", "\\*").replace("<", "\\<")
    return "`".join(pieces).replace("|", "\\|")


def render_table(specs: Sequence[Any]) -> str:
    """The Markdown table of `specs` (ParameterSpec-like: name, default, description,
    read_only), in declaration order, as `--help` lists them."""
    lines = ["| parameter | type | default | read-only | description |",
             "|---|---|---|---|---|"]
    for spec in specs:
        lines.append(f"| `{spec.name}` | {ros_type(spec.default)} | "
                     f"{format_default(spec.default)} | "
                     f"{'yes' if spec.read_only else 'no'} | "
                     f"{_cell(spec.description)} |")
    return "\n".join(lines)


def load_node_class(target: str | type) -> type:
    """A node class from "package.module:Class" (imported by name), or the class itself."""
    if isinstance(target, type):
        return target
    module_name, _, class_name = target.partition(":")
    if not class_name:
        raise ValueError(f"{target!r}: expected module:Class")
    cls = getattr(importlib.import_module(module_name), class_name, None)
    if not isinstance(cls, type):
        raise ValueError(f"{target}: {module_name} has no class {class_name}")
    return cls


def render_block_body(target: str | type) -> str:
    """What goes between a block's markers: a note for whoever edits the README (invisible
    when rendered), then the table."""
    cls = load_node_class(target)
    specs = getattr(cls, "PARAMETERS", None)
    if specs is None:
        raise ValueError(f"{cls.__module__}:{cls.__qualname__} has no PARAMETERS")
    names = [s.name for s in specs]
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        raise ValueError(f"{cls.__qualname__}.PARAMETERS declares {', '.join(repeated)} twice")
    note = (f"<!-- generated from {cls.__qualname__}.PARAMETERS in "
            f"{cls.__module__.replace('.', '/')}.py by `python -m hand_runtime.parameter_docs "
            f"--write`: edit the code, not this table -->")
    return f"{note}\n{render_table(specs)}"


def node_classes(package_root: Path) -> list[str]:
    """"module:Class" of every class in the package's own (non-test) code that assigns a
    PARAMETERS class attribute, found by parsing, not importing."""
    found = []
    for path in sorted(package_root.rglob("*.py")):
        parts = path.relative_to(package_root).parts
        if any(p in _SKIPPED_DIRS or p.endswith(".egg-info") for p in parts[:-1]):
            continue
        if parts[-1] == "setup.py" and len(parts) == 1:
            continue
        module = ".".join(Path(*parts).with_suffix("").parts)
        module = module.removesuffix(".__init__")
        tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
        for node in ast.walk(tree):
            if isinstance(node, ast.ClassDef) and any(_assigns_parameters(s) for s in node.body):
                found.append(f"{module}:{node.name}")
    return found


def _assigns_parameters(statement: ast.stmt) -> bool:
    if isinstance(statement, ast.Assign):
        return any(isinstance(t, ast.Name) and t.id == "PARAMETERS" for t in statement.targets)
    if isinstance(statement, ast.AnnAssign):
        return isinstance(statement.target, ast.Name) and statement.target.id == "PARAMETERS"
    return False


@dataclass
class Block:
    """One marked block in a README: what it names and where its body lies."""

    target: str
    start: int  # offset just past the begin marker's line
    end: int  # offset of the end marker
    line: int  # 1-based line of the begin marker


def find_blocks(text: str) -> list[Block]:
    """The parameter blocks of a README; ValueError for a begin without its end."""
    blocks = []
    for match in BEGIN.finditer(text):
        start = text.find("\n", match.end())
        start = len(text) if start < 0 else start + 1
        found = _END.search(text, start)
        end = found.start() if found else -1
        nxt = BEGIN.search(text, match.end())
        line = text.count("\n", 0, match.start()) + 1
        if end < 0 or (nxt is not None and nxt.start() < end):
            raise ValueError(f"line {line}: '{match.group(0)}' has no '{END}' after it")
        blocks.append(Block(match.group("target"), start, end, line))
    return blocks


def update_text(text: str, expected: Sequence[str], where: str = "README.md"
                ) -> tuple[str, list[str]]:
    """The README with every block regenerated, and what is wrong with it: a node of
    `expected` ("module:Class") without a block, a block for no such node, a block twice,
    a node that cannot be imported."""
    problems: list[str] = []
    try:
        blocks = find_blocks(text)
    except ValueError as exc:
        return text, [f"{where}: {exc}"]
    seen: dict[str, int] = {}
    out, last = [], 0
    for block in blocks:
        if block.target in seen:
            problems.append(f"{where}:{block.line}: {block.target} already has a block "
                            f"(line {seen[block.target]})")
        seen.setdefault(block.target, block.line)
        if block.target not in expected:
            problems.append(f"{where}:{block.line}: {block.target} is not a node of this "
                            f"package with PARAMETERS (one of: {', '.join(expected) or 'none'})")
            continue
        try:
            body = render_block_body(block.target) + "\n"
        # (a module may refuse to import with SystemExit, as hand_sim's GL preflight does)
        except (Exception, SystemExit) as exc:  # noqa: BLE001 - names what is missing
            problems.append(f"{where}:{block.line}: {block.target}: {type(exc).__name__}: {exc}")
            continue
        out += [text[last:block.start], body]
        last = block.end
    out.append(text[last:])
    for target in expected:
        if target not in seen:
            problems.append(f"{where}: no '<!-- parameters: {target} -->' ... '{END}' block: "
                            f"{target} declares PARAMETERS")
    return "".join(out), problems


@dataclass
class Result:
    """One README: its path, whether its tables were stale, and what else is wrong."""

    readme: Path
    stale: bool
    problems: list[str]
    text: str  # as regenerated
    old: str = ""  # as it is

    def diff(self) -> str:
        """What --write would change, as a unified diff without context."""
        return "".join(difflib.unified_diff(
            self.old.splitlines(keepends=True), self.text.splitlines(keepends=True),
            _shown(self.readme), f"{_shown(self.readme)} (from the code)", n=0))


def check_workspace(src: Path | None = None) -> list[Result]:
    """Every package README under `src` (a directory of packages, each with package.xml),
    regenerated in memory against the nodes of its package."""
    src = src or default_workspace()
    results = []
    for xml in sorted(src.glob("*/package.xml")):
        root = xml.parent
        readme = root / "README.md"
        expected = node_classes(root)
        where = _shown(readme)
        if not readme.is_file():
            problems = [f"{where}: missing"] if expected else []
            results.append(Result(readme, False, problems, ""))
            continue
        text = readme.read_text(encoding="utf-8")
        new, problems = update_text(text, expected, where)
        results.append(Result(readme, new != text, problems, new, text))
    return results


def _shown(path: Path) -> str:
    """A path as messages show it: relative to the working directory where it is below."""
    try:
        return str(path.resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(path)


def main(argv: list[str] | None = None) -> int:
    """--check: exit 1 naming each stale table or undocumented node; --write: rewrite
    the stale tables (a node without a block still fails: where it goes is for a person
    to say); a module:Class alone prints its table."""
    parser = argparse.ArgumentParser(
        prog="python -m hand_runtime.parameter_docs",
        description="Parameter tables of the package READMEs, from the nodes' PARAMETERS.")
    mode = parser.add_mutually_exclusive_group(required=True)
    mode.add_argument("--check", action="store_true", help="fail if any README is stale")
    mode.add_argument("--write", action="store_true", help="regenerate the READMEs' tables")
    mode.add_argument("target", nargs="?", help="print the table of one node (module:Class)")
    parser.add_argument("--src", type=Path, default=None,
                        help="the directory of packages (default: this checkout's ros2_ws/src)")
    args = parser.parse_args(argv)
    if args.target:
        try:
            print(render_block_body(args.target).split("\n", 1)[1])
        except Exception as exc:  # noqa: BLE001 - one line for a wrong name
            print(f"parameter_docs: error: {exc}", file=sys.stderr)
            return 2
        return 0
    failed = False
    for result in check_workspace(args.src):
        for problem in result.problems:
            print(problem, file=sys.stderr)
            failed = True
        if result.stale and args.write:
            result.readme.write_text(result.text, encoding="utf-8")
            print(f"wrote {_shown(result.readme)}")
        elif result.stale:
            print(f"{_shown(result.readme)}: parameter table out of date with the code "
                  "(python -m hand_runtime.parameter_docs --write):\n" + result.diff(),
                  file=sys.stderr)
            failed = True
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())

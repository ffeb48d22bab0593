"""The package READMEs cannot drift from the code (issue 24): their parameter tables are
generated from each node's PARAMETERS and checked here, and their hand-written topic
tables are checked against the topics, services and actions the code creates.

No middleware: the node modules are imported (to read PARAMETERS) and parsed with `ast`.
"""

from __future__ import annotations

import ast
import re
import sys
import textwrap
from dataclasses import dataclass
from pathlib import Path

import pytest
from rclpy.parameter import Parameter

from hand_runtime import ParameterSpec
from hand_runtime import parameter_docs as docs

SRC = Path(__file__).resolve().parents[2]  # ros2_ws/src
PACKAGES = sorted(p.parent.name for p in SRC.glob("*/package.xml"))


# -- the real READMEs --------------------------------------------------------------------
def test_every_readme_parameter_table_matches_the_code():
    """`python -m hand_runtime.parameter_docs --check` passes: every node with PARAMETERS
    has its table in its package README, and every table is what the code declares."""
    results = docs.check_workspace(SRC)
    assert {r.readme.parent.name for r in results} == set(PACKAGES)
    wrong = [p for r in results for p in r.problems]
    wrong += [f"{r.readme}: parameter table out of date with the code:\n{r.diff()}"
              for r in results if r.stale]
    assert not wrong, ("\n".join(wrong) + "\n(after changing a ParameterSpec: "
                       "python -m hand_runtime.parameter_docs --write)")


def test_the_workspace_has_the_nodes_it_documents():
    """The scan finds the nodes (an empty scan would make the check above vacuous)."""
    found = {t for pkg in PACKAGES for t in docs.node_classes(SRC / pkg)}
    assert {"hand_sim.sim_node:SimNode", "hand_control.controller_node:ControllerNode",
            "hand_servo_bridge.bridge_node:BridgeNode"} <= found
    assert len(found) >= 9


def test_a_settable_parameter_belongs_to_a_node_that_applies_changes():
    """A parameter not read-only is one `ros2 param set` changes: its node must have a
    set-parameters callback, or rclpy would report "successful" and nothing would change."""
    import inspect

    settable = {}
    for target in (t for pkg in PACKAGES for t in docs.node_classes(SRC / pkg)):
        cls = docs.load_node_class(target)
        names = [spec.name for spec in cls.PARAMETERS if not spec.read_only]
        if names and "add_on_set_parameters_callback" not in inspect.getsource(cls):
            settable[target] = names
    assert not settable, f"settable, but nothing applies a change: {settable}"


# -- rendering, on a fake node -----------------------------------------------------------
class FakeNode:
    PARAMETERS = [
        ParameterSpec("flag", True, "a bool", read_only=False),
        ParameterSpec("count", 3, "an int"),  # read-only by default
        ParameterSpec("gain", 0.5, "a float, N*m*s/rad"),
        ParameterSpec("name", "pupin", "a string"),
        ParameterSpec("empty", "", "nothing | or something"),
        ParameterSpec("mode", "off", "YAML would read a bare off as false"),
        ParameterSpec("names", ["a", "b"], "strings, per `<finger>`"),
        ParameterSpec("rates", [1.0, 2.5], "floats"),
        ParameterSpec("ids", [1, 2], "ints"),
        ParameterSpec("frame", "<ns>/x", "a tag-like <ns> outside code"),
    ]


def test_a_fake_node_renders_types_defaults_and_read_only():
    assert docs.render_table(FakeNode.PARAMETERS) == textwrap.dedent("""\
        | parameter | type | default | read-only | description |
        |---|---|---|---|---|
        | `flag` | bool | `true` | no | a bool |
        | `count` | integer | `3` | yes | an int |
        | `gain` | double | `0.5` | yes | a float, N\\*m\\*s/rad |
        | `name` | string | `pupin` | yes | a string |
        | `empty` | string | `""` | yes | nothing \\| or something |
        | `mode` | string | `"off"` | yes | YAML would read a bare off as false |
        | `names` | string_array | `[a, b]` | yes | strings, per `<finger>` |
        | `rates` | double_array | `[1.0, 2.5]` | yes | floats |
        | `ids` | integer_array | `[1, 2]` | yes | ints |
        | `frame` | string | `<ns>/x` | yes | a tag-like \\<ns> outside code |""")


@pytest.mark.parametrize("value", [True, False, 0, -1, 1 << 40, 0.0, 1e-3, "", "x", [],
                                   [True], [1, 2], [0.5], ["a"], [b"\x00"], None])
def test_types_are_the_ones_rclpy_gives(value):
    """ros_type is rclpy's own choice for a declared default (bool before int, an empty
    list a byte_array), named as the tables name it."""
    expected = Parameter.Type.from_parameter_value(value).name.lower()
    assert docs.ros_type(value) == ("not set" if expected == "not_set" else expected)


def test_block_body_names_where_the_parameters_are_declared():
    body = docs.render_block_body(FakeNode)
    note, table = body.split("\n", 1)
    assert note.startswith("<!-- generated from FakeNode.PARAMETERS in ") and note.endswith("-->")
    assert table == docs.render_table(FakeNode.PARAMETERS)


def test_repeated_parameter_names_are_refused():
    class Twice:
        PARAMETERS = [ParameterSpec("a", 1, "x"), ParameterSpec("a", 2, "y")]
    with pytest.raises(ValueError, match="declares a twice"):
        docs.render_block_body(Twice)


# -- --check and --write on a workspace of one fake package -------------------------------
NODE_SOURCE = '''\
from hand_runtime import ParameterSpec


class {cls}:
    PARAMETERS = [
        ParameterSpec("rate", {default}, "loop rate, Hz", read_only=False),
        ParameterSpec("preset", "pupin", "hand preset", read_only=True),
    ]
'''


@pytest.fixture()
def fake_workspace(tmp_path, monkeypatch):
    """src/<pkg>/ with a node module and a README holding its block; the package is
    importable by name, as a real one is through its editable install."""
    pkg = f"fake_docs_pkg_{abs(hash(tmp_path)) % 10**8}"
    root = tmp_path / "src" / pkg
    (root / pkg).mkdir(parents=True)
    (root / "package.xml").write_text(f"<package><name>{pkg}</name></package>")
    (root / pkg / "__init__.py").write_text("")
    (root / pkg / "fake_node.py").write_text(NODE_SOURCE.format(cls="FakeNode", default="10.0"))
    (root / "README.md").write_text(f"# {pkg}\n\n<!-- parameters: {pkg}.fake_node:FakeNode -->\n"
                                    "<!-- end parameters -->\n\nMore text.\n")
    monkeypatch.syspath_prepend(str(root))
    yield tmp_path / "src", root, pkg
    for name in [m for m in sys.modules if m.split(".")[0] == pkg]:
        del sys.modules[name]


def _reimport(pkg):
    for name in [m for m in sys.modules if m.split(".")[0] == pkg]:
        del sys.modules[name]


def test_write_fills_the_block_and_check_then_passes(fake_workspace, capsys):
    src, root, pkg = fake_workspace
    assert docs.main(["--check", "--src", str(src)]) == 1  # the empty block is stale
    assert docs.main(["--write", "--src", str(src)]) == 0
    text = (root / "README.md").read_text()
    assert "| `rate` | double | `10.0` | no | loop rate, Hz |" in text
    assert "| `preset` | string | `pupin` | yes | hand preset |" in text
    assert text.startswith(f"# {pkg}\n\n<!-- parameters: ") and text.endswith(
        "<!-- end parameters -->\n\nMore text.\n")
    assert docs.main(["--check", "--src", str(src)]) == 0
    assert docs.main(["--write", "--src", str(src)]) == 0  # nothing to do: unchanged
    assert (root / "README.md").read_text() == text


def test_a_changed_default_fails_check(fake_workspace, capsys):
    src, root, pkg = fake_workspace
    assert docs.main(["--write", "--src", str(src)]) == 0
    (root / pkg / "fake_node.py").write_text(NODE_SOURCE.format(cls="FakeNode", default="20.0"))
    _reimport(pkg)
    capsys.readouterr()
    assert docs.main(["--check", "--src", str(src)]) == 1
    assert "parameter table out of date" in capsys.readouterr().err
    assert docs.main(["--write", "--src", str(src)]) == 0
    assert "| `rate` | double | `20.0` |" in (root / "README.md").read_text()


def test_a_node_without_a_block_fails_even_write(fake_workspace, capsys):
    """A new node class with PARAMETERS must be documented: --write cannot say where."""
    src, root, pkg = fake_workspace
    (root / pkg / "other_node.py").write_text(NODE_SOURCE.format(cls="OtherNode", default="1.0"))
    assert docs.main(["--write", "--src", str(src)]) == 1
    err = capsys.readouterr().err
    assert f"no '<!-- parameters: {pkg}.other_node:OtherNode -->'" in err


def test_a_block_for_a_class_that_is_gone_fails(fake_workspace, capsys):
    src, root, pkg = fake_workspace
    readme = root / "README.md"
    readme.write_text(readme.read_text() + f"\n<!-- parameters: {pkg}.fake_node:Gone -->\n"
                      "<!-- end parameters -->\n")
    assert docs.main(["--check", "--src", str(src)]) == 1
    assert f"{pkg}.fake_node:Gone is not a node of this package" in capsys.readouterr().err


def test_a_begin_marker_without_its_end_fails(fake_workspace, capsys):
    src, root, pkg = fake_workspace
    (root / "README.md").write_text(f"<!-- parameters: {pkg}.fake_node:FakeNode -->\n")
    assert docs.main(["--check", "--src", str(src)]) == 1
    assert "has no '<!-- end parameters -->'" in capsys.readouterr().err


def test_a_marker_quoted_in_text_is_not_a_block():
    text = "Blocks look like `<!-- parameters: a.b:C -->` ... `<!-- end parameters -->`.\n"
    assert docs.find_blocks(text) == []
    assert docs.update_text(text, []) == (text, [])


def test_tests_are_not_scanned_for_nodes():
    """hand_runtime's test/tiny_node.py has PARAMETERS, but it is no package node."""
    assert docs.node_classes(SRC / "hand_runtime") == []


# -- topic tables ------------------------------------------------------------------------
# `<!-- topics: module:Class -->` and a table below it: | name | type | where | what |,
# "where" saying "published in `pkg/file.py`" (or subscribed in, service in, action
# server in). A name in backticks is a topic; a row without one (a recorder's "every
# topic the selection takes") names topics only the code's data decides.
TOPICS = re.compile(r"^<!-- topics: (?P<target>[\w.]+:\w+) -->[ \t]*$", re.MULTILINE)
WHERE = re.compile(r"(?P<kind>published|subscribed|service|action server) in `(?P<file>[\w/]+\.py)`")
# what creates each kind, and the argument position of its name
CREATORS = {"create_publisher": ("published", 1), "create_subscription": ("subscribed", 1),
            "subscribe_any_durability": ("subscribed", 2), "create_service": ("service", 1),
            "ActionServer": ("action server", 2)}
NAME_KEYWORDS = ("topic", "srv_name", "action_name")


@dataclass(frozen=True)
class Row:
    name: str | None  # None: topics the code's data decides
    kind: str
    file: str
    line: str


@dataclass(frozen=True)
class Created:
    """A name the code creates: the literal, or an f-string's pattern; None when the
    name is a variable."""

    kind: str
    literal: str | None
    pattern: re.Pattern | None
    line: int

    def matches(self, name: str) -> bool:
        if self.literal is not None:
            return name == self.literal
        return self.pattern is not None and self.pattern.fullmatch(name) is not None


def _topic_tables(readme: Path) -> dict[str, list[Row]]:
    text = readme.read_text(encoding="utf-8")
    tables: dict[str, list[Row]] = {}
    for match in TOPICS.finditer(text):
        lines = text[match.end():].lstrip("\n").splitlines()
        rows = []
        for line in lines[2:]:  # after the header and the rule
            if not line.startswith("|"):
                break
            cells = [c.strip() for c in re.split(r"(?<!\\)\|", line.strip())[1:-1]]
            assert len(cells) == 4, f"{readme}: topic row needs 4 cells: {line}"
            where = WHERE.search(cells[2])
            assert where, f"{readme}: say 'published in `pkg/file.py`' (or subscribed in, " \
                          f"service in, action server in): {line}"
            name = re.fullmatch(r"`([^`]+)`", cells[0])
            rows.append(Row(name.group(1) if name else None, where.group("kind"),
                            where.group("file"), line))
        assert rows, f"{readme}: {match.group(0)} is not followed by a table"
        tables[match.group("target")] = rows
    return tables


def _created(path: Path) -> list[Created]:
    found = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
        if not isinstance(node, ast.Call):
            continue
        func = node.func
        called = func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", None)
        if called not in CREATORS:
            continue
        kind, index = CREATORS[called]
        arg = next((k.value for k in node.keywords if k.arg in NAME_KEYWORDS), None)
        if arg is None and len(node.args) > index:
            arg = node.args[index]
        if isinstance(arg, ast.Constant) and isinstance(arg.value, str):
            found.append(Created(kind, arg.value, None, node.lineno))
        elif isinstance(arg, ast.JoinedStr):
            parts = [re.escape(v.value) if isinstance(v, ast.Constant) else ".+"
                     for v in arg.values]
            found.append(Created(kind, None, re.compile("".join(parts)), node.lineno))
        else:
            found.append(Created(kind, None, None, node.lineno))
    return found


def _string_constants(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
    return {n.value for n in ast.walk(tree) if isinstance(n, ast.Constant)
            and isinstance(n.value, str)}


@pytest.mark.parametrize("package", PACKAGES)
def test_topic_tables_match_the_code(package):
    """Every node has a topic table; each topic in it is created, as the row says
    (published, subscribed, service, action), in the file the row names; and every
    topic, service and action those files create is in the tables."""
    root = SRC / package
    nodes = docs.node_classes(root)
    tables = _topic_tables(root / "README.md") if (root / "README.md").is_file() else {}
    wrong = [f"{package}/README.md: no '<!-- topics: {n} -->' table" for n in nodes
             if n not in tables]
    wrong += [f"{package}/README.md: topic table for {t}, not a node of {package}"
              for t in tables if t not in nodes]
    files: dict[str, list[Row]] = {}  # file -> the rows of every table that names it
    for target, rows in tables.items():
        module_file = target.split(":")[0].replace(".", "/") + ".py"
        files.setdefault(module_file, [])  # a node's own module is checked whole
        for row in rows:
            files.setdefault(row.file, []).append(row)
    for file, rows in files.items():
        path = root / file
        if not path.is_file():
            wrong += [f"{package}/README.md: {file} does not exist: {r.line}" for r in rows]
            continue
        created = _created(path)
        constants = _string_constants(path)
        for row in rows:
            of_kind = [c for c in created if c.kind == row.kind]
            if row.name is None:
                ok = any(c.literal is None and c.pattern is None for c in of_kind)
            else:
                # a literal or f-string name, or a variable name whose value is a string
                # of the file (the controller's `for topic in ("tendon_forces", ...)`)
                ok = any(c.matches(row.name) for c in of_kind) or (
                    row.name in constants
                    and any(c.literal is None and c.pattern is None for c in of_kind))
            if not ok:
                wrong.append(f"{package}/README.md: not {row.kind} in {file}: {row.line}")
        names = [r.name for r in rows if r.name is not None]
        for c in created:
            if (c.literal is not None or c.pattern is not None) and not any(
                    c.matches(n) for n in names):
                shown = c.literal if c.literal is not None else c.pattern.pattern
                wrong.append(f"{package}/{file}:{c.line}: {c.kind} {shown!r} is in no "
                             f"topic table of {package}/README.md")
    assert not wrong, "\n".join(wrong)


# -- the nodes tables --------------------------------------------------------------------
NODE_ROW = re.compile(r"^\| `(?P<exe>[\w-]+)` \| `(?P<target>[\w.]+:\w+)` \| `(?P<name>/[\w/]+)` \|",
                      re.MULTILINE)
ENTRY = re.compile(r"[\"'](?P<exe>[\w-]+)\s*=\s*(?P<module>[\w.]+):(?P<func>\w+)[\"']")


@pytest.mark.parametrize("package", PACKAGES)
def test_nodes_tables_match_setup_py(package):
    """Each node row (| `executable` | `module:Class` | `/ns/name` | ...) names a console
    script of setup.py that runs that module, and a node name the module gives; every
    console script of a node module is in the table."""
    root = SRC / package
    entries = {m["exe"]: m["module"] for m in ENTRY.finditer((root / "setup.py").read_text())}
    readme = (root / "README.md").read_text(encoding="utf-8")
    rows = {m["exe"]: m for m in NODE_ROW.finditer(readme)}
    nodes = docs.node_classes(root)
    wrong = []
    for exe, row in rows.items():
        module = row["target"].split(":")[0]
        if entries.get(exe) != module:
            wrong.append(f"{exe}: setup.py runs {entries.get(exe)}, the README says {module}")
        if row["target"] not in nodes:
            wrong.append(f"{exe}: {row['target']} is no node class with PARAMETERS")
        source = (root / (module.replace(".", "/") + ".py"))
        if source.is_file() and row["name"].rsplit("/", 1)[1] not in _string_constants(source):
            wrong.append(f"{exe}: node name {row['name']} is not given in {source.name}")
    for exe, module in entries.items():
        if any(n.split(":")[0] == module for n in nodes) and exe not in rows:
            wrong.append(f"{package}/README.md: no nodes-table row for the executable {exe}")
    assert not wrong, "\n".join(wrong)

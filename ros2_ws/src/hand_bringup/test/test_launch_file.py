"""The YAML launch file reader: pure parsing, no processes."""

import textwrap
from pathlib import Path

import pytest

from hand_bringup.cli import UsageError
from hand_bringup.launch_file import NodeSpec, parse_launch_file, parse_launch_text

HERE = Path(__file__).resolve().parent
PREFIX = HERE / "fixtures" / "prefix"
BRINGUP = HERE.parent


def parse(text, arguments=None, path="/ws/demo.launch.yaml"):
    return parse_launch_text(textwrap.dedent(text), arguments, path)


def only_node(text, arguments=None) -> NodeSpec:
    (node,) = parse(text, arguments).nodes
    return node


def test_node_with_everything():
    node = only_node("""
        launch:
          - node:
              pkg: hand_sim
              exec: sim_node
              name: sim
              namespace: hand
              exec_name: simulator
              output: screen
              args: "--rate 100 --title 'two words'"
              ros_args: "--log-level debug"
              param:
                - {name: s, value: text}
                - {name: i, value: 2}
                - {name: f, value: 2.5}
                - {name: b, value: true}
                - {name: l, value: [2, 5, 8]}
                - {name: ls, value: ['2', '5']}
                - {name: quoted, value: "'2'"}
                - name: gains
                  param:
                    - {name: kp, value: 1.0}
                    - name: inner
                      param: [{name: kd, value: 0.1}]
                - from: /cfg/sim.yaml
              remap:
                - {from: joint_states, to: /hand/joint_states}
              env:
                - {name: HAND_RMW, value: dds}
        """)
    assert node.package == "hand_sim" and node.executable == "sim_node"
    assert node.namespace == "/hand"  # launch_ros makes namespaces absolute
    assert node.label == "simulator"
    assert node.env == (("HAND_RMW", "dds"),)
    assert node.argv() == [
        "--rate", "100", "--title", "two words",
        "--ros-args",
        "-r", "__node:=sim", "-r", "__ns:=/hand",
        "-p", "s:=text", "-p", "i:=2", "-p", "f:=2.5", "-p", "b:=true",
        "-p", "l:=[2, 5, 8]", "-p", "ls:=['2', '5']", "-p", "quoted:='2'",
        "-p", "gains.kp:=1.0", "-p", "gains.inner.kd:=0.1",
        "--params-file", "/cfg/sim.yaml",
        "-r", "joint_states:=/hand/joint_states",
        "--log-level", "debug",
    ]


def test_minimal_node_has_no_ros_args_and_is_labelled_by_executable():
    node = only_node("launch: [{node: {pkg: p, exec: e}}]")
    assert node.argv() == [] and node.label == "e" and node.name is None
    assert node.source == "/ws/demo.launch.yaml"


def test_args_as_list_are_one_argument_each():
    node = only_node("launch: [{let: {name: x, value: 1}},"
                     " {node: {pkg: p, exec: e, args: ['a b', '$(var x)']}}]")
    assert node.args == ("a b", "1")


def test_arg_defaults_and_command_line_values():
    text = """
        launch:
          - arg: {name: preset, default: pupin, description: which hand}
          - node: {pkg: p, exec: e, name: $(var preset)_sim}
        """
    description = parse(text)
    assert description.nodes[0].name == "pupin_sim"
    assert description.arguments[0].description == "which hand"
    assert parse(text, {"preset": "other"}).nodes[0].name == "other_sim"


def test_substituted_value_stays_one_argument():
    node = only_node("""
        launch:
          - arg: {name: title}
          - node: {pkg: p, exec: e, args: "--title $(var title) --x=a$(var title)b"}
        """, {"title": "two words"})
    assert node.args == ("--title", "two words", "--x=atwo wordsb")


def test_let_and_nested_substitutions(monkeypatch):
    monkeypatch.setenv("HAND_TEST_VAR", "from-env")
    monkeypatch.delenv("HAND_TEST_UNSET", raising=False)
    node = only_node("""
        launch:
          - let: {name: var_name, value: HAND_TEST_VAR}
          - let: {name: ns, value: "/$(env $(var var_name))"}
          - node:
              pkg: p
              exec: e
              namespace: $(var ns)
              args: "$(env HAND_TEST_UNSET 'fall back') $(optenv HAND_TEST_UNSET)x $(dirname)"
        """)
    assert node.namespace == "/from-env"
    assert node.args == ("fall back", "x", "/ws")


def test_find_pkg_share(monkeypatch):
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(PREFIX))
    node = only_node("""
        launch:
          - node:
              pkg: p
              exec: e
              param:
                - from: $(find-pkg-share fakepkg)/params.yaml
                - from: $(find-pkg-share hand_bringup)/config/x.yaml
        """)
    assert node.params_files == (f"{PREFIX}/share/fakepkg/params.yaml",
                                 f"{BRINGUP}/config/x.yaml")


def test_include_passes_arguments_and_sets_dirname(tmp_path):
    sub = tmp_path / "sub"
    sub.mkdir()
    (sub / "inner.launch.yaml").write_text(textwrap.dedent("""
        launch:
          - arg: {name: who}
          - arg: {name: where, default: inner-default}
          - let: {name: leaked, value: from-inner}
          - node: {pkg: p, exec: e, name: $(var who), args: "$(var where) $(dirname)"}
        """))
    top = tmp_path / "top.launch.yaml"
    top.write_text(textwrap.dedent("""
        launch:
          - arg: {name: name, default: outer}
          - include:
              file: $(dirname)/sub/inner.launch.yaml
              arg: [{name: who, value: $(var name)_1}]
          - include: $(dirname)/sub/inner.launch.yaml
          - node: {pkg: p, exec: e, name: top, args: "$(var leaked) $(dirname)"}
        """))
    description = parse_launch_file(top, {"name": "x"})
    first, second, last = description.nodes
    assert first.name == "x_1" and first.args == ("inner-default", str(sub))
    # As in ros2 launch, an include is not scoped: `who` stays set for the second one,
    # and the inner `let` is visible after it; $(dirname) is back to the includer's.
    assert second.name == "x_1"
    assert last.args == ("from-inner", str(tmp_path))
    assert {a.name for a in description.arguments} == {"name", "who", "where"}
    # A launch argument declared only in an included file can be given on the command line.
    assert parse_launch_file(top, {"where": "cli"}).nodes[0].args[0] == "cli"


def test_conditions():
    nodes = parse("""
        launch:
          - arg: {name: sim, default: "true"}
          - node: {pkg: p, exec: a, if: $(var sim)}
          - node: {pkg: p, exec: b, unless: $(var sim)}
          - node: {pkg: p, exec: c, if: "0"}
        """).nodes
    assert [n.executable for n in nodes] == ["a"]


def test_choices_is_refused_as_ros2_launch_on_jazzy_refuses_it():
    # Seen with Jazzy's ros2 launch: "Unexpected attribute in `arg`: {'choices'}"; a file
    # hand launch accepts must run under ros2 launch too.
    text = "launch: [{arg: {name: m, default: a, choices: [a, b]}}]"
    with pytest.raises(UsageError, match="'choices' is not supported"):
        parse(text, {"m": "b"})


def test_example_launch_file_parses():
    path = BRINGUP / "launch" / "example.launch.yaml"
    (node,) = parse_launch_file(path).nodes
    assert (node.package, node.executable, node.name) == ("hand_sim", "sim_node", "hand_sim")
    assert node.params == (("preset", "pupin"),)
    assert parse_launch_file(path, {"preset": "other"}).nodes[0].params == (("preset", "other"),)


@pytest.mark.parametrize("text, arguments, message", [
    ("launch: [{node: {pkg: p, exec: e}", None, r"invalid YAML: .* \(line 1\)"),
    ("nodes: []", None, "single key 'launch'"),
    ("launch: {node: {}}", None, "'launch' must hold a list"),
    ("launch: [node]", None, "each action is a mapping with one key"),
    ("launch: [{nod: {pkg: p, exec: e}}]", None, "unknown action 'nod'"),
    ("launch: [{group: {}}]", None, "action 'group' is not supported"),
    ("launch: [{node: {pkg: p}}]", None, "node: missing required key 'exec'"),
    ("launch: [{node: {pkg: p, exec: e, nmae: x}}]", None, "node: unknown key 'nmae'"),
    ("launch: [{node: {pkg: p, exec: e, param: [{name: a, value: 1, param: []}]}}]", None,
     "either 'value' or nested 'param'"),
    ("launch: [{node: {pkg: p, exec: e, remap: [{from: a, too: b}]}}]", None,
     "node.remap: unknown key 'too'"),
    ("launch: [{node: {pkg: p, exec: $(var nope)}}]", None, "'nope' is not set"),
    ("launch: [{node: {pkg: p, exec: $(bogus x)}}]", None, r"unknown substitution '\$\(bogus\)'"),
    ("launch: [{node: {pkg: p, exec: $(var x}}]", None, "unterminated substitution"),
    ("launch: [{node: {pkg: p, exec: $(env HAND_SURELY_UNSET_VAR)}}]", None,
     "environment variable 'HAND_SURELY_UNSET_VAR' is not set"),
    ("launch: [{arg: {name: need, description: the thing}}]", None,
     r"launch argument 'need' is required \(the thing\): pass need:=<value>"),
    ("launch: [{arg: {name: a, default: x}}]", {"b": "1"},
     r"unknown launch argument 'b' \(declared: a\)"),
    ("launch: [{include: {file: /nonexistent/x.launch.yaml}}]", None,
     "launch file not found: /nonexistent/x.launch.yaml"),
    ("launch: [{include: {file: /x/y.launch.py}}]", None, "not a YAML launch file"),
    ("launch: [{node: {pkg: p, exec: e, if: maybe}}]", None, "expected true, false, 1 or 0"),
])
def test_bad_input_names_the_problem(text, arguments, message):
    with pytest.raises(UsageError, match=message) as caught:
        parse(text, arguments)
    assert "\n" not in str(caught.value)


def test_errors_name_the_file_and_include_cycles_are_caught(tmp_path):
    loop = tmp_path / "loop.launch.yaml"
    loop.write_text("launch: [{include: {file: $(filename)}}]")
    with pytest.raises(UsageError, match=f"^{loop}: include cycle"):
        parse_launch_file(loop)
    with pytest.raises(UsageError, match="launch file not found"):
        parse_launch_file(tmp_path / "missing.launch.yaml")


def test_params_files_and_values_keep_the_files_order():
    # rcl applies --params-file and -p in command-line order (later wins), and launch_ros
    # passes them in the order the file lists them: a value after a file overrides it.
    node = only_node("""
        launch:
          - node:
              pkg: hand_sim
              exec: sim_node
              param:
                - {name: scene, value: box}
                - {from: /cfg/sim.yaml}
                - {name: scene, value: sphere}
        """)
    assert node.argv() == ["--ros-args", "-p", "scene:=box", "--params-file", "/cfg/sim.yaml",
                           "-p", "scene:=sphere"]

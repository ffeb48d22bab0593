"""The YAML launch file reader: pure parsing, no processes."""

import textwrap
from pathlib import Path

import pytest

from hand_bringup.launch_file import NodeSpec, parse_launch_file, parse_launch_text
from hand_runtime.cli_errors import UsageError

HERE = Path(__file__).resolve().parent
PREFIX = HERE / "fixtures" / "prefix"
BRINGUP = HERE.parent


def parse(text, arguments=None, path="/ws/demo.launch.yaml"):
    return parse_launch_text(textwrap.dedent(text), arguments, path)


def only_node(text, arguments=None) -> NodeSpec:
    (node,) = parse(text, arguments).nodes
    return node


def test_node_with_everything():
    """Every node key reaches the command line in the order launch_ros writes it."""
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
                - {name: MUJOCO_GL, value: egl}
        """)
    assert node.package == "hand_sim" and node.executable == "sim_node"
    assert node.namespace == "/hand"  # launch_ros makes namespaces absolute
    assert node.label == "simulator"
    assert node.env == (("MUJOCO_GL", "egl"),)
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
    """let, $(env) inside $(var) and defaults of env/optenv resolve as launch's do."""
    monkeypatch.setenv("HAND_TEST_VAR", "from_env")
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
    assert node.namespace == "/from_env"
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
    """The shipped example: one sim node in /hand, its preset from the argument."""
    path = BRINGUP / "launch" / "example.launch.yaml"
    (node,) = parse_launch_file(path).nodes
    assert (node.package, node.executable, node.name) == ("hand_sim", "sim_node", "hand_sim")
    assert node.namespace == "/hand"
    assert node.params == (("preset", "pupin"),)
    assert parse_launch_file(path, {"preset": "other"}).nodes[0].params == (("preset", "other"),)


@pytest.mark.parametrize("file, arguments", [
    ("sim.launch.yaml", {}), ("capture.launch.yaml", {}), ("hardware.launch.yaml", {}),
    ("hardware.launch.yaml", {"emulated": "true"}), ("replay.launch.yaml", {"bag": "/b"}),
    ("demo.launch.yaml", {}), ("example.launch.yaml", {}),
])
def test_namespace_argument_moves_every_node_of_a_launch_file(file, arguments):
    """namespace:=/left_hand puts every node a shipped launch file starts (its includes'
    too) in /left_hand; by default they are in /hand; a relative one goes under a pushed
    namespace."""
    path = BRINGUP / "launch" / file
    default = parse_launch_file(path, arguments).nodes
    assert default and {n.namespace for n in default} == {"/hand"}
    moved = parse_launch_file(path, {**arguments, "namespace": "/left_hand"}).nodes
    assert [n.label for n in moved] == [n.label for n in default]
    assert {n.namespace for n in moved} == {"/left_hand"}
    assert all("__ns:=/left_hand" in n.argv() for n in moved)
    pushed = parse(f"""
        launch:
          - push-ros-namespace: {{namespace: robots}}
          - include: {{file: {path}}}
        """, {**arguments, "namespace": "left_hand"}).nodes
    assert {n.namespace for n in pushed} == {"/robots/left_hand"}


def namespaces(text, arguments=None):
    return {n.label: n.namespace for n in parse(text, arguments).nodes}


def test_group_and_push_ros_namespace_as_launch_ros_resolves_them():
    """push-ros-namespace prefixes relative node namespaces, an absolute one wins, nested
    pushes stack, and a scoped group's push ends with the group."""
    assert namespaces("""
        launch:
          - node: {pkg: p, exec: before}
          - group:
              scoped: true
              children:
                - push-ros-namespace: {namespace: left_hand}
                - node: {pkg: p, exec: plain}
                - node: {pkg: p, exec: relative, namespace: arm}
                - node: {pkg: p, exec: absolute, namespace: /fixed}
                - node: {pkg: p, exec: empty, namespace: ""}
                - group:
                    - push_ros_namespace: {namespace: inner}
                    - node: {pkg: p, exec: nested}
                - node: {pkg: p, exec: after_inner}
          - node: {pkg: p, exec: after}
          - node: {pkg: p, exec: own, namespace: solo}
        """) == {"before": None, "plain": "/left_hand", "relative": "/left_hand/arm",
                 "absolute": "/fixed", "empty": "/left_hand", "nested": "/left_hand/inner",
                 "after_inner": "/left_hand", "after": None, "own": "/solo"}


def test_unscoped_group_and_top_level_push_leak_as_in_launch():
    """An unscoped group leaves its push and launch configurations behind, as launch does;
    a push at the top level of an included file is the includer's too (includes do not
    scope)."""
    assert namespaces("""
        launch:
          - group:
              scoped: false
              children:
                - let: {name: tag, value: set_inside}
                - push-ros-namespace: {namespace: /out}
          - node: {pkg: p, exec: $(var tag)}
        """) == {"set_inside": "/out"}


def test_group_keep_forwarding_and_conditions():
    """keep sets configurations for the group; forwarding: false hides the others; a
    group's if/unless skips all of it."""
    text = """
        launch:
          - arg: {name: hide, default: "false"}
          - let: {name: outer, value: o}
          - group:
              forwarding: false
              keep: [{name: kept, value: $(var outer)-k}]
              children:
                - node: {pkg: p, exec: $(var kept)}
          - group:
              if: $(var hide)
              children:
                - node: {pkg: p, exec: hidden}
          - node: {pkg: p, exec: $(var outer)}
        """
    assert list(namespaces(text)) == ["o-k", "o"]
    assert list(namespaces(text, {"hide": "true"})) == ["o-k", "hidden", "o"]
    with pytest.raises(UsageError, match="'outer' is not set"):
        parse("""
            launch:
              - let: {name: outer, value: o}
              - group: {forwarding: false, children: [{node: {pkg: p, exec: $(var outer)}}]}
            """)


@pytest.mark.parametrize("text, arguments, message", [
    ("launch: [{node: {pkg: p, exec: e}", None, r"invalid YAML: .* \(line 1\)"),
    ("nodes: []", None, "single key 'launch'"),
    ("launch: {node: {}}", None, "'launch' must hold a list"),
    ("launch: [node]", None, "each action is a mapping with one key"),
    ("launch: [{nod: {pkg: p, exec: e}}]", None, "unknown action 'nod'"),
    ("launch: [{timer: {}}]", None, "action 'timer' is not supported"),
    ("launch: [{group: {}}]", None, "group: missing required key 'children'"),
    ("launch: [{group: {scoped: maybe, children: []}}]", None, "group.scoped must be true"),
    ("launch: [{push-ros-namespace: {namespace: 'bad ns'}}]", None,
     "invalid namespace '/bad ns'"),
    ("launch: [{node: {pkg: p, exec: e, namespace: 1st}}]", None, "invalid namespace '/1st'"),
    ("launch: [{push_ros_namespace: {}}]", None, "missing required key 'namespace'"),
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
    """Each mistake is one UsageError line that says what is wrong."""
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

"""--params-file and -p apply in command-line order, later wins: what rclpy on Jazzy does
(`--ros-args -p a:=1 --params-file f` with a: 2 in f gives 2; the other order gives 1)."""

from hand_runtime.ros_args import parse_ros_args


def test_params_file_and_param_apply_in_command_line_order(tmp_path):
    path = tmp_path / "p.yaml"
    path.write_text("/**:\n  ros__parameters:\n    a: 2\n    b: 3\n")
    first = parse_ros_args(["--ros-args", "-p", "a:=1", "--params-file", str(path)])
    assert first.parameter_overrides("n", "/hand/n") == {"a": 2, "b": 3}
    last = parse_ros_args(["--ros-args", "--params-file", str(path), "-p", "a:=1"])
    assert last.parameter_overrides("n", "/hand/n") == {"a": 1, "b": 3}

"""hand_runtime: the little node plumbing rclpy does not give.

The runtime itself is rclpy (from PyPI's ROS 2 Jazzy wheels, or a sourced Jazzy); nodes
import it and the generated message classes directly. What is here:

- `node_main`: `ParameterSpec`, `declare_parameters`, `run_node` (one `--help`, exit 2 on bad
  arguments, exit 0 on SIGINT/SIGTERM through rclpy's signal handling), `build_or_destroy`
  (a node whose __init__ fails stops what it started);
- `loopback`: the Fast DDS profile that keeps DDS on 127.0.0.1 by default;
- `command_validation`: named commands checked against limits, stamp order;
- `estop`: subscribing to a latched safety topic from publishers of either durability;
- `fixed_layout_encoders`: pre-serialized CDR for the hot fixed-name messages;
- `type_names`, `message_yaml`: type names and YAML for the `hand` tools;
- `package_share`: a package's share directory, colcon-installed or pip-installed;
- `cli_errors`: `UsageError`, the one error type of the command-line tools;
- `testing`: helpers for tests with real processes and a real ROS 2 peer;
- `parameter_docs`: the package READMEs' parameter tables, generated from `PARAMETERS`.
"""

from hand_runtime.node_main import ParameterSpec, build_or_destroy, declare_parameters, run_node

__all__ = ["ParameterSpec", "build_or_destroy", "declare_parameters", "run_node"]

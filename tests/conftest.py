"""System-test fixtures: tests/launch_system.py on the path; the workspace built by colcon
under a real ROS 2 Jazzy (the system-ROS path), once per session."""

import subprocess
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))  # tests/launch_system.py

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="session")
def ros2_env(tmp_path_factory):
    """The environment of a sourced Jazzy (the peer's own venv, never the wheels) with
    ros2_ws built by its colcon and sourced on top: `ros2 run hand_sim sim_node` runs our
    code on that Jazzy's rclpy and RMW (rmw_cyclonedds_cpp), as on a robot."""
    from hand_runtime.testing import require_ros2

    env = require_ros2()
    work = tmp_path_factory.mktemp("colcon")
    done = subprocess.run(
        ["colcon", "--log-base", str(work / "log"), "build", "--base-paths",
         str(ROOT / "ros2_ws/src"), "--build-base", str(work / "build"), "--install-base",
         str(work / "install")], env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    sourced = subprocess.run(["bash", "-c", f'source "{work}/install/setup.bash" && env -0'],
                             env=env, capture_output=True, timeout=60, check=True)
    return dict(item.split("=", 1) for item in sourced.stdout.decode().split("\0")
                if "=" in item)

"""The params files of config/ against the nodes that read them: every parameter there,
with its type, and the node starts on the file. (The files are hand_bringup's; the
nodes are the packages' below it.)"""

import subprocess
import sys
from pathlib import Path

import yaml

from hand_runtime.testing import NodeProcess, wait_for
from hand_skill_capture.capture_node import CaptureNode
from hand_skill_capture.grasp_player_node import GraspPlayerNode

CONFIG = Path(__file__).resolve().parents[1] / "config"


def _parameters(file: str, node: str) -> dict:
    return yaml.safe_load((CONFIG / file).read_text())[f"/**/{node}"]["ros__parameters"]


def _assert_typed_like(doc: dict, specs) -> None:
    """The file sets every declared parameter, each with the type of its default."""
    assert set(doc) == {p.name for p in specs}
    for p in specs:
        assert type(doc[p.name]) is type(p.default), (p.name, doc[p.name])


def test_capture_yaml_has_every_capture_parameter_and_the_node_starts_on_it():
    config = CONFIG / "capture.yaml"
    _assert_typed_like(_parameters("capture.yaml", "hand_capture"), CaptureNode.PARAMETERS)
    with NodeProcess([sys.executable, "-m", "hand_skill_capture.capture_node", "--ros-args",
                      "--params-file", str(config)]) as node:
        started = wait_for(lambda: "capture ready" in node.output, 60)
        assert node.stop() == 0 and started, node.output[-2000:]
    assert "Traceback" not in node.output, node.output[-2000:]


def test_grasp_player_yaml_has_every_player_parameter_and_rcl_reads_it(tmp_path):
    _assert_typed_like(_parameters("grasp_player.yaml", "grasp_player"),
                       GraspPlayerNode.PARAMETERS)
    # Read by rcl on the node's command line: the node gets as far as looking up the grasp
    # (an empty library here: exit 2 naming it), not a params-file parse error.
    done = subprocess.run([sys.executable, "-m", "hand_skill_capture.grasp_player_node",
                           "--ros-args", "--params-file", str(CONFIG / "grasp_player.yaml"),
                           "-p", f"library:={tmp_path}"],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 2 and "no recorded grasp" in done.stderr, done.stderr

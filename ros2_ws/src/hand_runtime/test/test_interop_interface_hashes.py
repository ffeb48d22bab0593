"""tf2_msgs as `make setup` builds it (ros2_ws/interfaces/build_interfaces.py) against the
real ROS 2 Jazzy build: equal RIHS01 type hashes, so a Jazzy `ros2 topic echo /tf` or
robot_state_publisher matches our /tf publishers.

The oracle is the Jazzy build's own rosidl output, share/tf2_msgs/<kind>/<Name>.json of
its install, never our code: from $HAND_ROS2_JAZZY (the folder with activate.sh and
jazzy.tar.xz; the tree activate.sh unpacks, or else the archive itself, read in place), or
from a sourced Jazzy's AMENT_PREFIX_PATH. Only files are read; no Jazzy process runs.
Skipped with the reason where no Jazzy is available; with HAND_REQUIRE_ROS2=1 (CI) that is
a failure. That Jazzy has no control_msgs: those hashes are checked in
test_built_interfaces.py.
"""

from __future__ import annotations

import hashlib
import json
import os
import tarfile
from dataclasses import dataclass
from pathlib import Path

import pytest

import tf2_msgs.msg

JAZZY_ENV_VAR = "HAND_ROS2_JAZZY"
REQUIRE_ENV_VAR = "HAND_REQUIRE_ROS2"
INTERFACES = ["msg/TFMessage", "msg/TF2Error", "srv/FrameGraph", "action/LookupTransform"]


def unpacked_tree(root: Path) -> Path:
    """Where activate.sh unpacks jazzy.tar.xz: ${ROS2_JAZZY_CACHE:-$XDG_CACHE_HOME/ros2-jazzy}
    (XDG_CACHE_HOME defaulting to ~/.cache), in a folder named by the archive's sha256."""
    cache = os.environ.get("ROS2_JAZZY_CACHE") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "ros2-jazzy")
    digest = hashlib.sha256((root / "jazzy.tar.xz").read_bytes()).hexdigest()[:12]
    return Path(cache) / digest


def from_archive(archive: Path) -> dict[str, dict]:
    """share/tf2_msgs/<kind>/<Name>.json of the archive, read without unpacking it."""
    found = {}
    with tarfile.open(archive, "r:xz") as tar:
        for member in tar:
            parts = Path(member.name).parts
            if member.isfile() and member.name.endswith(".json") and len(parts) >= 4 \
                    and parts[-4:-2] == ("share", "tf2_msgs"):
                found[f"{parts[-2]}/{Path(parts[-1]).stem}"] = json.load(tar.extractfile(member))
    return found


def from_share(share: Path) -> dict[str, dict]:
    return {i: json.loads((share / f"{i}.json").read_text()) for i in INTERFACES
            if (share / f"{i}.json").is_file()}


def find_jazzy() -> tuple[dict[str, dict], str, str]:
    """The Jazzy build's tf2_msgs type descriptions, where they came from, and (when they
    could not be found) why."""
    root = os.environ.get(JAZZY_ENV_VAR, "").strip()
    if root:
        root_path = Path(root)
        if not (root_path / "jazzy.tar.xz").is_file():
            return {}, "", f"{JAZZY_ENV_VAR}={root} has no jazzy.tar.xz"
        tree = unpacked_tree(root_path)
        if (tree / "setup.bash").is_file() and (tree / "share" / "tf2_msgs").is_dir():
            share = tree / "share" / "tf2_msgs"
            return from_share(share), str(share), ""
        return from_archive(root_path / "jazzy.tar.xz"), str(root_path / "jazzy.tar.xz"), ""
    if os.environ.get("ROS_DISTRO") == "jazzy":
        for prefix in filter(None, os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)):
            share = Path(prefix) / "share" / "tf2_msgs"
            if (share / "msg" / "TFMessage.json").is_file():
                return from_share(share), str(share), ""
        return {}, "", "the sourced Jazzy has no share/tf2_msgs/msg/TFMessage.json"
    return {}, "", (f"no ROS 2 Jazzy: set {JAZZY_ENV_VAR} to a folder with activate.sh and "
                    "jazzy.tar.xz (make test does when one is next to the checkout) or "
                    "source Jazzy")


@dataclass
class Jazzy:
    files: dict[str, dict]  # <kind>/<Name> -> the Jazzy build's type description file
    where: str  # the share/tf2_msgs folder or the archive they were read from


@pytest.fixture(scope="module")
def jazzy() -> Jazzy:
    """The real Jazzy build's type descriptions of tf2_msgs (or skip, or fail in CI)."""
    found, where, why = find_jazzy()
    if not why and "msg/TFMessage" not in found:
        why = f"{where} holds no tf2_msgs/msg/TFMessage.json"
    if why:
        if os.environ.get(REQUIRE_ENV_VAR) == "1":
            pytest.fail(f"{REQUIRE_ENV_VAR}=1 but {why}")
        pytest.skip(why)
    return Jazzy(found, where)


def our_share() -> Path:
    """share/tf2_msgs of the prefix our tf2_msgs imports from (the venv after make setup):
    <prefix>/lib/pythonX.Y/site-packages/tf2_msgs/msg/__init__.py."""
    return Path(tf2_msgs.msg.__file__).parents[5] / "share" / "tf2_msgs"


def load(interface: str) -> dict:
    return json.loads((our_share() / f"{interface}.json").read_text())


def test_our_tf2_msgs_is_another_build(jazzy):
    """The comparisons below compare two builds, not one with itself."""
    if Path(jazzy.where).resolve() == our_share().resolve():
        pytest.skip("tf2_msgs is the sourced Jazzy's own here (make setup built none)")
    assert (our_share() / "msg" / "TFMessage.json").is_file()


def test_tf_message_hash_equals_jazzys(jazzy):
    ours = load("msg/TFMessage")["type_hashes"][0]
    theirs = jazzy.files["msg/TFMessage"]["type_hashes"][0]
    assert ours["type_name"] == theirs["type_name"] == "tf2_msgs/msg/TFMessage"
    assert ours["hash_string"].startswith("RIHS01_")
    assert ours["hash_string"] == theirs["hash_string"], jazzy.where


@pytest.mark.parametrize("interface", INTERFACES)
def test_every_tf2_msgs_hash_and_description_equals_jazzys(jazzy, interface):
    """Every type of the package, with every type it references (geometry_msgs from the
    wheels on our side), hashes and describes the same as in Jazzy."""
    ours, theirs = load(interface), jazzy.files[interface]
    assert {h["type_name"]: h["hash_string"] for h in ours["type_hashes"]} == \
        {h["type_name"]: h["hash_string"] for h in theirs["type_hashes"]}
    assert ours["type_description_msg"] == theirs["type_description_msg"]

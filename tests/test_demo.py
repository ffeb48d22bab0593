"""System test: `make demo`'s program end to end, with its real parts (demonstrator, capture,
MuJoCo sim, controller, recorder, each in its own process), checked against what it
recorded, read with a second MCAP reader (mcap + mcap_ros2, not hand_bag's), and against
MuJoCo's own contacts in the recorded state."""

from __future__ import annotations

import re
import subprocess
import sys
import time
from pathlib import Path

import mujoco
import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from PIL import Image

from hand_description import load_hand
from hand_runtime.testing import NodeProcess, wait_for
from hand_sim.grasp_evaluation import in_frame, tf_transforms, world_poses
from hand_sim.scenes import scene_objects
from hand_sim.simulation import HandSimulation
from launch_system import HAND, Probe

DEMO_LIMIT_S = 180.0  # issue 14: the demo ends by itself in under 3 minutes
GRASPS = ("cylindrical", "precision")
SCENES = {"cylindrical": "cylinder", "precision": "sphere"}
ROW = re.compile(r"^(\w+)\s+(\w+)\s+(\S+)\s+(\S+)\s+(\d+)\s+(\S+)\s+(\S+) \((\d+)\)\s+(YES|no|cut|n/a)"
                 r"\s+(\S+)$")
RELEASED = re.compile(r"^  presenter released the (\w+) at sim t = ([0-9.]+) s", re.M)
HOLD_MOTION = 0.005  # m, the "held": moved less than 5 mm relative to the palm


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo")
    start = time.monotonic()
    result = subprocess.run([sys.executable, "-m", "hand_bringup.demo", "--out", str(out)],
                            capture_output=True, text=True, timeout=DEMO_LIMIT_S + 60)
    elapsed = time.monotonic() - start
    assert result.returncode == 0, result.stdout[-4000:] + result.stderr[-4000:]
    rows = {}
    for line in result.stdout.splitlines():
        m = ROW.match(line)
        if m:
            rows[m.group(1)] = m.groups()
    return {"out": out, "stdout": result.stdout, "elapsed": elapsed, "rows": rows}


def _decoded(bag: Path) -> dict[str, list]:
    """Every message of the bag's MCAP file(s), decoded by mcap_ros2, by topic."""
    topics: dict[str, list] = {}
    for path in sorted(bag.glob("*.mcap")):
        with path.open("rb") as f:
            for _s, channel, message, msg in make_reader(
                    f, decoder_factories=[DecoderFactory()]).iter_decoded_messages():
                topics.setdefault(channel.topic, []).append((message.log_time, msg))
    return topics


@pytest.mark.slow
@pytest.mark.timeout(DEMO_LIMIT_S + 120)
def test_demo_runs_both_grasps_in_time_and_its_table_matches_the_bags(demo):
    out, stdout = demo["out"], demo["stdout"]
    assert demo["elapsed"] < DEMO_LIMIT_S, demo["elapsed"]
    for grasp in GRASPS:  # progress lines while it ran
        assert len(re.findall(rf"^  {grasp}: sim ", stdout, re.M)) >= 2, stdout[-3000:]
    assert set(demo["rows"]) == set(GRASPS), stdout[-3000:]
    hand = load_hand("pupin")
    for i, grasp in enumerate(GRASPS, 1):
        row = demo["rows"][grasp]
        assert row[1] == SCENES[grasp]
        bag = out / "bags" / f"{i:02d}_{grasp}"
        assert str(bag) in stdout
        topics = _decoded(bag)
        # peak tendon tension and the number of joint targets, re-read with another reader
        peak = max(max(m.effort) for _, m in topics["/hand/tendon_forces"])
        assert float(row[6]) == pytest.approx(peak, abs=0.051), (grasp, row, peak)
        assert float(row[7]) == pytest.approx(hand.rated_tension)
        assert int(row[4]) == len(topics.get("/hand/joint_targets", []))
        # the capture and the ground truth were both recorded, and the capture's error is a
        # number where the capture produced estimates
        assert len(topics["/hand/demonstrator/joint_states"]) > 30  # ~2 s at >= 15 Hz
        if topics.get("/hand/capture/human_joint_states"):
            assert 0.0 < float(row[2]) < 90.0
        if int(row[4]):
            assert 0.0 < float(row[5]) < 1.0  # rad RMS tracking
        plot = out / f"{bag.name}_plot.png"
        _assert_picture(plot)
    _assert_picture(out / "hold.png")
    assert (out / "summary.txt").read_text().strip() in stdout


def _assert_picture(path: Path) -> None:
    with Image.open(path) as img:
        assert img.format == "PNG"
        pixels = np.asarray(img.convert("L"), dtype=float)
    assert pixels.shape[0] >= 300 and pixels.shape[1] >= 400, pixels.shape
    assert pixels.std() > 10.0, f"{path}: nearly uniform"  # something drawn on it


@pytest.mark.slow
@pytest.mark.timeout(DEMO_LIMIT_S + 120)  # the demo itself runs in whichever test is first
def test_demo_sphere_verdict_agrees_with_mujoco_contacts_after_the_release(demo):
    """Independent of the demo's evaluation (tip wrench topics over a window): from the
    bag read with mcap, the sphere stayed put while the presenter held it, the release
    came after the demonstrator had closed its grasp, and the bag covers the 2 s after
    it; then pose the sim's model at the recorded state at the end of those 2 s and ask
    MuJoCo which fingertips touch the sphere, and how far it moved since the release."""
    row = demo["rows"]["precision"]
    held = row[8] == "YES"
    released = dict(RELEASED.findall(demo["stdout"]))
    assert "sphere" in released, demo["stdout"][-3000:]
    release = float(released["sphere"])
    topics = _decoded(demo["out"] / "bags" / "02_precision")
    # the sim is paused until the demonstrator's first frame (whose stamps are wall time),
    # so the first recorded joint state marks when the demonstration began
    began = min(_t(m.header.stamp) for _, m in topics["/hand/joint_states"])
    assert release - began >= 2.4 - 0.05  # the demonstrated grasp had closed

    def palm_relative(poses):
        return in_frame(poses["sphere"][0], *poses["palm"])

    poses = [(_t(m.transforms[0].header.stamp), world_poses(tf_transforms(m)))
             for _, m in topics["/tf"] if m.transforms]
    poses = [(t, p) for t, p in poses if "sphere" in p and "palm" in p]
    before = [p for t, p in poses if t < release]
    after = [t for t, _ in poses if t >= release]
    assert after, "no /tf after the release"
    # the 2 s from the first sample at or after the release
    window = [(t, p) for t, p in poses if after[0] <= t <= after[0] + 2.0 + 1e-6]
    assert before and window[-1][0] >= release + 2.0 - 0.05, "the bag ends too early"
    # the presenter holds it in the world (the palm itself moves with the wrist joints)
    held_still = max(np.linalg.norm(p["sphere"][0] - before[0]["sphere"][0]) for p in before)
    assert held_still < HOLD_MOTION, f"the presented sphere moved {held_still * 1000:.1f} mm"
    moved = max(np.linalg.norm(palm_relative(p) - palm_relative(window[0][1]))
                for _, p in window)
    assert float(row[9]) == pytest.approx(1000 * moved, abs=0.051), (row, moved)

    end, pose = window[-1]
    hand = load_hand("pupin")
    sim = HandSimulation(hand, scene_objects("sphere", hand))
    js = [m for _, m in topics["/hand/joint_states"] if _t(m.header.stamp) <= end + 1e-6][-1]
    q = dict(zip(js.name, js.position))
    for i, name in enumerate(hand.joint_names):
        sim.data.qpos[sim.joint_qpos[i]] = q[name]
    pos, rot = pose["sphere"]
    x, y, z, w = _quat(rot)
    adr = sim.model.jnt_qposadr[mujoco.mj_name2id(sim.model, mujoco.mjtObj.mjOBJ_JOINT,
                                                  "sphere_free")]
    sim.data.qpos[adr:adr + 7] = [*pos, w, x, y, z]
    mujoco.mj_forward(sim.model, sim.data)
    touching = [f for f, v in zip(hand.finger_names, sim.tip_object_forces("sphere")) if v > 0]
    mujoco_says_held = len(touching) >= 3 and "thumb" in touching and moved < HOLD_MOTION
    assert held == mujoco_says_held, (held, touching, moved)


def _t(stamp) -> float:
    return stamp.sec + 1e-9 * stamp.nanosec


def _quat(rot: np.ndarray) -> tuple[float, float, float, float]:
    from scipy.spatial.transform import Rotation
    return tuple(Rotation.from_matrix(rot).as_quat())


@pytest.mark.slow
@pytest.mark.timeout(DEMO_LIMIT_S + 180)
def test_demo_bag_replays_through_replay_launch_and_reproduces_its_joint_targets(demo):
    """Issue 14: the demo's bag, played by replay.launch.yaml into a fresh sim, puts the
    same joint targets on /hand/joint_targets, in order."""
    bag = demo["out"] / "bags" / "02_precision"
    recorded = [list(m.points[0].positions) for _, m in _decoded(bag)["/hand/joint_targets"]]
    assert len(recorded) > 5, "the demo's capture sent (almost) no joint targets"
    probe = Probe("demo_replay_probe")
    probe.watch("/hand/joint_targets", "trajectory_msgs/msg/JointTrajectory", keep=True)
    probe.start()
    try:
        # Paused until this probe hears the player too (the driven controller is waited
        # for by the launch itself): a loaded machine's discovery loses no command.
        with NodeProcess([HAND, "launch", "hand_bringup", "replay.launch.yaml", f"bag:={bag}",
                          "scene:=sphere", "start_paused:=true"]) as launch:
            assert wait_for(lambda: probe.publishers_matched("/hand/joint_targets") > 0
                            or launch.proc.poll() is not None, 60), launch.output[-3000:]
            assert probe.trigger("/hand/hand_bag_player/resume").success, launch.output[-3000:]
            ok = wait_for(lambda: len(probe.messages("/hand/joint_targets")) >= len(recorded)
                          or launch.proc.poll() is not None, 90)
            time.sleep(1.0)  # anything extra would show up now
            launch.stop(timeout=20)
        assert ok, launch.output[-3000:]
        assert "Traceback" not in launch.output, launch.output[-3000:]
        played = [list(m.points[0].positions) for m in probe.messages("/hand/joint_targets")]
    finally:
        probe.close()
    assert len(played) == len(recorded)
    np.testing.assert_allclose(np.array(played), np.array(recorded), atol=1e-12)


def test_demo_refuses_to_join_a_hand_already_on_the_domain(tmp_path):
    # A sim left running (as the README's examples start one) would be commanded by the
    # demo and its topics mixed with the demo's own: the demo must refuse, not mislead.
    with NodeProcess.module("hand_sim.sim_node") as sim:
        assert wait_for(lambda: "simulating" in sim.output, 60), sim.output[-2000:]
        result = subprocess.run([sys.executable, "-m", "hand_bringup.demo", "--out",
                                 str(tmp_path)], capture_output=True, text=True, timeout=120)
    assert result.returncode == 2, result.stdout + result.stderr
    assert "/hand/hand_sim is already running" in result.stderr
    assert "[launch]" not in result.stdout + result.stderr  # nothing was started


def test_demo_help_teaches_and_bad_arguments_fail_clearly():
    result = subprocess.run([sys.executable, "-m", "hand_bringup.demo", "--help"],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 0
    assert "--grasp" in result.stdout and "make demo ARGS=" in result.stdout
    bad = subprocess.run([sys.executable, "-m", "hand_bringup.demo", "--grasp", "fist"],
                         capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and "invalid choice: 'fist'" in bad.stderr

"""`hand teleop` in a real terminal (tmux) and `hand grasp`, against a real sim_node process
and a subscriber in this process that checks what they published."""

import os
import re
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool
from trajectory_msgs.msg import JointTrajectory

from hand_description import load_hand
from hand_runtime.estop import LATCHED
from hand_runtime.testing import (
    REQUIRE_ENV_VAR, NodeProcess, ros2_environment, spin_until, wait_for,
)
from hand_sim.scripted_grasp import closing_targets, grasp_posture

sys.path.insert(0, str(Path(__file__).parent / "fixtures"))
sys.path.insert(0, str(Path(__file__).parent))
from tmux_terminal import TmuxTerminal  # noqa: E402

HAND = [sys.executable, "-m", "hand_bringup"]
TELEOP = f"{sys.executable} -m hand_bringup teleop"


@pytest.fixture(scope="module")
def hand():
    return load_hand("pupin")


@pytest.fixture(scope="module")
def sim():
    with NodeProcess.module("hand_sim.sim_node") as proc:
        assert wait_for(lambda: "simulating" in proc.output, 60), proc.output
        yield proc


class Probe:
    """What a controller would see: /hand/joint_targets and /hand/estop; plus the sim's state."""

    def __init__(self) -> None:
        rclpy.init(args=[])
        self.node = rclpy.create_node("teleop_probe")
        self.targets, self.estops = [], []
        self.joints = self.tensions = None
        qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        self.node.create_subscription(JointTrajectory, "/hand/joint_targets",
                                      self.targets.append, qos)
        self.node.create_subscription(Bool, "/hand/estop",
                                      lambda m: self.estops.append(m.data), LATCHED)
        self.node.create_subscription(JointState, "/hand/joint_states",
                                      lambda m: setattr(self, "joints", m), 10)
        self.node.create_subscription(JointState, "/hand/tendon_forces",
                                      lambda m: setattr(self, "tensions", m), 10)
        self.commands = self.node.create_publisher(JointState, "/hand/actuator_commands", 10)

    def until(self, predicate, timeout=20.0) -> bool:
        return spin_until(self.node, predicate, timeout)

    def joint(self, name: str) -> float:
        return float(self.joints.position[list(self.joints.name).index(name)])

    def tension(self, name: str) -> float:
        return float(self.tensions.effort[list(self.tensions.name).index(name)])


@pytest.fixture(scope="module")
def probe(sim):
    p = Probe()
    assert p.until(lambda: p.joints is not None and p.tensions is not None, 30)
    yield p
    p.node.destroy_node()
    rclpy.shutdown()


@pytest.fixture
def term():
    t = TmuxTerminal()
    yield t
    t.close()


def _point(msg):
    p = msg.points[0]
    return np.array(p.positions), p.time_from_start.sec + p.time_from_start.nanosec * 1e-9


def _terminal_restored(term: TmuxTerminal) -> None:
    assert not term.alternate_screen_on(), term.screen()
    term.type("stty -a | tr ' ;' '\\n\\n' | grep -x -e -icanon -e icanon -e -echo -e echo "
              "| tr '\\n' ' '; echo :ST''TY")
    screen = term.wait_for(":STTY\n", 10)
    line = [ln for ln in screen.splitlines() if ln.endswith(":STTY")][-1]
    assert line.split() == ["icanon", "echo", ":STTY"], screen  # cooked mode, echo on


def _row(screen: str, finger: str) -> list[str]:
    row = next(ln for ln in screen.splitlines() if re.match(rf"^[* ] {finger}\s", ln))
    return re.findall(r"([+-]\d\.\d\d)/([+-]\d\.\d\d|  -  )(?: +(\d+\.\d))?", row)


def test_teleop_jogs_grasps_estops_shows_live_state_and_quits_cleanly(sim, probe, hand, term):
    """The UI shows the sim's live angles and tensions and who hears its setpoints, jogs
    from the measured posture within the limits, sends grasps, toggles estop, quits clean."""
    names = hand.joint_names
    mcp = names.index("index_mcp")
    # Close the simulated hand through its servos first: the UI must show the sim's live
    # angles and tensions (compared with what this process receives from the sim), and
    # its targets must start from that posture, not from zeros.
    probe.commands.publish(JointState(name=hand.servo_names,
                                      position=[float(x) for x in closing_targets(hand)]))
    assert probe.until(lambda: probe.joint("index_mcp") > 0.5, 30), probe.joint("index_mcp")
    time.sleep(1.0)  # let it settle so the two readings are of the same posture
    probe.until(lambda: False, 0.3)

    term.type(TELEOP)
    term.wait_for("hand teleop  /hand")
    term.wait_for("cells: target / measured rad, tendon tension N\n")  # joint_states live
    # the UI's setpoint writer has matched this probe (discovery lags up to 3 s per peer)
    term.wait_for("joint_targets: 1 subscriber\n")
    probe.until(lambda: False, 1.0)
    screen = term.screen()
    cells = _row(screen, "index")
    assert len(cells) == 4, screen
    shown_angle, shown_tension = float(cells[1][1]), float(cells[1][2])
    assert shown_angle == pytest.approx(probe.joint("index_mcp"), abs=0.05), screen
    assert shown_tension > 1.0, screen
    assert shown_tension == pytest.approx(probe.tension("index_mcp_tendon"), abs=1.5), screen
    seed = np.array(probe.joints.position)
    assert float(cells[1][0]) == pytest.approx(seed[mcp], abs=0.05)  # target = measured

    term.keys("2", "Down")  # index, then its second joint (mcp)
    term.wait_for("selected: index_mcp")
    probe.targets.clear()
    term.keys("Right", "Right", "Right")
    assert probe.until(lambda: len(probe.targets) == 3), len(probe.targets)
    for k, msg in enumerate(probe.targets, start=1):
        assert list(msg.joint_names) == names
        q, t = _point(msg)
        assert t == pytest.approx(0.3)
        assert q[mcp] == pytest.approx(seed[mcp] + 0.05 * k, abs=0.02)
        others = np.delete(np.arange(len(names)), mcp)
        # every other joint holds where the hand was (targets start at the measured angles)
        assert np.abs(q[others] - seed[others]).max() < 0.05

    term.keys(*["Right"] * 40)  # far past the 1.57 rad limit (from > 0.5 rad)
    term.wait_for("(at its limit)")
    assert probe.until(lambda: len(probe.targets) == 43)
    qs = np.array([_point(m)[0] for m in probe.targets])
    lower, upper = hand.joint_limits.T
    assert np.all(qs >= lower) and np.all(qs <= upper)
    assert qs[-1, mcp] == pytest.approx(upper[mcp])

    probe.targets.clear()
    term.keys("P")  # the power grasp, at --duration 2 s
    assert probe.until(lambda: len(probe.targets) == 1)
    q, t = _point(probe.targets[0])
    assert t == pytest.approx(2.0)
    assert q == pytest.approx(grasp_posture(hand))

    probe.estops.clear()
    term.keys("e")
    assert probe.until(lambda: probe.estops == [True])
    term.wait_for("[ESTOP ON]")
    assert wait_for(lambda: "ESTOP: servos limp" in sim.output, 10), sim.output
    probe.targets.clear()
    term.keys("Left")  # refused while estop is on
    term.wait_for("NOT sent: estop is on")
    assert probe.until(lambda: False, 1.0) is False and probe.targets == []
    term.keys("e")
    assert probe.until(lambda: probe.estops == [True, False])
    assert wait_for(lambda: "estop released" in sim.output, 10), sim.output

    term.keys("q")
    term.wait_for("hand teleop: sent 44 setpoint(s); estop off")
    _terminal_restored(term)


@pytest.mark.parametrize("how, code", [("ctrl-c", 130), ("sigterm", 143)])
def test_teleop_restores_the_terminal_on_ctrl_c_and_sigterm(sim, term, how, code):
    """Ctrl-C and SIGTERM end the UI with the terminal back in cooked mode, exit 128 +
    signal."""
    term.type(f"{TELEOP}; echo rc=$?")
    term.wait_for("hand teleop  /hand")
    if how == "ctrl-c":
        term.keys("C-c")
    else:
        shell = term._tmux("display-message", "-p", "#{pane_pid}").strip()
        pids = subprocess.run(["pgrep", "-P", shell], capture_output=True, text=True).stdout
        assert len(pids.split()) == 1, pids
        subprocess.run(["kill", "-TERM", pids.strip()], check=True)
    term.wait_for(f"rc={code}")
    _terminal_restored(term)


def test_teleop_restores_the_terminal_when_it_crashes(term):
    # A fault injected into the key handler: the exception must reach the user with the
    # terminal back in cooked mode.
    script = ("import hand_bringup.teleop_state as s, hand_bringup.cli as c; "
              "s.Teleop.key = lambda self, k: 1 / 0; raise SystemExit(c.main(['teleop']))")
    term.type(f'{sys.executable} -c "{script}"; echo rc=$?')
    term.wait_for("hand teleop  /hand")
    term.keys("x")
    screen = term.wait_for("rc=1")
    assert "ZeroDivisionError" in screen
    _terminal_restored(term)


def test_teleop_refuses_without_a_terminal():
    result = subprocess.run([*HAND, "teleop"], capture_output=True, text=True, timeout=60)
    assert result.returncode == 2
    assert "needs an interactive terminal" in result.stderr and "hand grasp" in result.stderr
    assert result.stdout == ""


def test_grasp_sends_one_setpoint_with_grip_and_exits(sim, probe, hand):
    probe.targets.clear()
    proc = subprocess.Popen([*HAND, "grasp", "precision", "--duration", "1.5", "--grip",
                             "0.1"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert probe.until(lambda: proc.poll() is not None and len(probe.targets) >= 1, 60)
    out, err = proc.communicate()
    assert proc.returncode == 0, err
    assert "sent grasp 'precision' on /hand/joint_targets" in out
    assert len(probe.targets) == 1
    msg = probe.targets[0]
    assert list(msg.joint_names) == hand.joint_names and len(msg.points) == 1
    q, t = _point(msg)
    assert t == pytest.approx(1.5)
    assert np.all(q >= hand.joint_limits[:, 0]) and np.all(q <= hand.joint_limits[:, 1])
    effort = np.array(msg.points[0].effort)
    assert effort.shape == (23,) and effort.max() == pytest.approx(0.1)
    # precision squeezes with the proximal (mcp) tendons and the thumb only
    assert abs(effort[hand.joint_names.index("index_dip")]) < 1e-9


def test_grasp_without_a_subscriber_fails_clearly():
    start = time.monotonic()
    result = subprocess.run([*HAND, "grasp", "open", "--ns", "/nobody", "--timeout", "1"],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 1
    assert "no subscriber on /nobody/joint_targets after 1 s" in result.stderr
    assert time.monotonic() - start < 30


@pytest.mark.parametrize("args,message", [
    (["fist"], "unknown grasp 'fist'; choose one of: open, power"),
    (["power", "--duration", "-1"], "--duration must be"),
    (["power", "--grip", "9"], "above the 89 N tendon limit"),
    (["power", "--ns", "/bad ns"], "invalid namespace"),
    ([], "name a grasp, or --list"),
])
def test_grasp_bad_arguments(args, message, capsys):
    from hand_bringup.cli import main

    assert main(["grasp", *args]) == 2  # refused before joining DDS, so in-process is fine
    assert message in capsys.readouterr().err


def test_grasp_list_names_every_grasp(capsys):
    from hand_bringup.cli import main

    assert main(["grasp", "--list"]) == 0
    listed = [ln.split()[0] for ln in capsys.readouterr().out.splitlines()
              if ln and not ln[0].isspace()]
    assert listed == ["open", "power", "precision", "pinch", "cylindrical", "top", "lateral"]


def test_readme_recipe_line_runs_in_a_shell(sim, probe, hand):
    """The doc's `hand topic pub` recipe, pasted into bash, delivers the power grasp."""
    # docs/teleoperation.md's own lines, run by bash as a user would paste them
    from test_topic_recipes import recipe_block

    block = recipe_block().splitlines()  # our own `hand` CLI: no ROS 2 needed
    setup = [ln for ln in block if re.match(r"^[JTP]=", ln)]  # P: power's posture
    power = [ln for ln in block if ln.startswith("hand topic pub")]
    assert len(setup) == 3 and len(power) == 1
    probe.targets.clear()
    script = "\n".join(setup + [power[0].replace("hand ", f"{sys.executable} -m hand_bringup ",
                                                 1)])
    proc = subprocess.Popen(["bash", "-c", script], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    assert probe.until(lambda: proc.poll() is not None and len(probe.targets) >= 1, 60)
    assert proc.wait() == 0, proc.stderr.read()
    q, t = _point(probe.targets[0])
    assert t == pytest.approx(2.0) and q == pytest.approx(grasp_posture(hand))


ROS2_ENV, NO_ROS2 = ros2_environment()  # a real ROS 2 Jazzy (the Makefile points at it)


def _ros2(script: str, timeout: float = 90) -> subprocess.CompletedProcess:
    return subprocess.run(["bash", "-c", script], env=ROS2_ENV, capture_output=True, text=True,
                          timeout=timeout)


@pytest.mark.skipif(ROS2_ENV is None and not os.environ.get(REQUIRE_ENV_VAR), reason=NO_ROS2)
def test_readme_ros2_recipes_reach_our_subscriber(sim, probe, hand):
    """The doc's `ros2 topic pub` recipes (the real ros2 CLI) reach our nodes: the power
    grasp, and an estop the sim obeys."""
    # docs/teleoperation.md's `ros2 topic pub` lines, run by the real ros2 CLI on
    # rmw_cyclonedds_cpp.
    from test_topic_recipes import doc_blocks, recipe_block

    if _ros2("ros2 topic pub --help").returncode != 0:
        pytest.skip("the ros2 CLI does not run here")
    block = recipe_block().splitlines()
    setup = [ln for ln in block if re.match(r"^[JTP]=", ln)]
    power = [ln for ln in block if ln.startswith("ros2 topic pub")]
    estop = [ln for b in doc_blocks() for ln in b.splitlines()
             if ln.startswith("ros2 topic pub") and "/hand/estop" in ln]
    estop += [estop[0].replace("{data: true}", "{data: false}")]  # the doc: false releases it
    probe.targets.clear()
    probe.estops.clear()
    result = _ros2("\n".join(["set -e", *setup, *power, estop[0]]))  # lines as pasted
    assert result.returncode == 0, result.stderr
    assert probe.until(lambda: probe.targets and probe.estops, 20)
    q, t = _point(probe.targets[0])
    assert t == pytest.approx(2.0) and q == pytest.approx(grasp_posture(hand))
    assert probe.estops == [True]
    assert wait_for(lambda: sim.output.count("ESTOP: servos limp") >= 1, 10)
    _ros2(estop[1])  # release it again for the tests that follow
    assert probe.until(lambda: probe.estops == [True, False], 20)

"""System test: `make demo`'s program end to end (launch, sim node, teleop, summary)."""

import csv
import subprocess
import sys


def test_demo_grasps_the_sphere_and_writes_its_csv(tmp_path):
    result = subprocess.run([sys.executable, "-m", "hand_bringup.demo", "--out", str(tmp_path),
                             "--hold", "3.0"], capture_output=True, text=True, timeout=240)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "demo summary" in result.stdout
    contact = next(line for line in result.stdout.splitlines() if "contact force" in line)
    forces = dict(part.split() for part in contact.split(":")[1].split(","))
    pressing = {f for f, v in forces.items() if float(v) > 0.5}
    assert len(pressing) >= 3 and "thumb" in pressing, contact  # held against the thumb
    # hand_sim's grasp evaluation over /tf and the tip wrenches: < 5 mm relative to the
    # palm for 3 s after the first contact, >= 3 fingertips with the thumb
    assert "grasp HOLDS" in result.stdout, result.stdout[-3000:]
    rows = list(csv.reader((tmp_path / "grasp.csv").open()))
    assert rows[0][1] == "thumb_abd" and len(rows) > 1000  # 250 Hz for > 4 s
    assert "[launch] hand_sim exited with code 0" in result.stdout + result.stderr
    assert (tmp_path / "grasp.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_demo_refuses_to_join_a_hand_already_on_the_domain(tmp_path):
    # A sim left running (as the README's examples start one) would be commanded by the
    # demo and its topics mixed with the demo's own: the demo must refuse, not mislead.
    from hand_runtime.testing import NodeProcess, wait_for

    with NodeProcess.module("hand_sim.sim_node") as sim:
        assert wait_for(lambda: "simulating" in sim.output, 60), sim.output[-2000:]
        result = subprocess.run([sys.executable, "-m", "hand_bringup.demo", "--out",
                                 str(tmp_path)], capture_output=True, text=True, timeout=120)
    assert result.returncode == 2, result.stdout + result.stderr
    assert "/hand/hand_sim is already running" in result.stderr
    assert "[launch]" not in result.stdout + result.stderr  # nothing was started

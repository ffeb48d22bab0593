"""System test: `make demo`'s program end to end (launch, sim node, teleop, summary)."""

import csv
import subprocess
import sys


def test_demo_grasps_the_sphere_and_writes_its_csv(tmp_path):
    result = subprocess.run([sys.executable, "-m", "hand_bringup.demo", "--out", str(tmp_path),
                             "--hold", "1.5"], capture_output=True, text=True, timeout=180)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "demo summary" in result.stdout
    contact = next(line for line in result.stdout.splitlines() if "contact force" in line)
    forces = [float(part.split()[-1]) for part in contact.split(":")[1].split(",")]
    assert sum(f > 0.5 for f in forces) >= 3  # the sphere is held by several fingers
    rows = list(csv.reader((tmp_path / "grasp.csv").open()))
    assert rows[0][1] == "thumb_abd" and len(rows) > 300  # 250 Hz for > 1.2 s
    assert "[launch] hand_sim exited with code 0" in result.stdout + result.stderr
    assert (tmp_path / "grasp.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

"""hand-study finger-torques: runs fast, writes CSV + PNG and its table; at the start
(extended, at rest) the DIP torque is of the size of 5 N over a distal pad's lever."""

import csv
import subprocess
import sys



def test_finger_torques_writes_csv_png_and_table(tmp_path):
    result = subprocess.run([sys.executable, "-m", "hand_control.study_cli", "finger-torques",
                             "--out", str(tmp_path)], capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    assert "seed 001" in result.stdout and "mcp" in result.stdout
    rows = list(csv.reader((tmp_path / "finger_torques.csv").open()))
    assert len(rows) == 202  # header + 0..2 s in 0.01 s steps
    assert (tmp_path / "finger_torques.png").read_bytes()[:4] == b"\x89PNG"
    dip_start = float(rows[1][3])  # N mm
    assert 5.0 * 10 < dip_start < 5.0 * 40  # 5 N over a 1-4 cm pad lever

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


def test_tendon_payload_writes_csv_png_and_checks_the_servo(tmp_path):
    result = subprocess.run([sys.executable, "-m", "hand_control.study_cli", "tendon-payload",
                             "--out", str(tmp_path)], capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    assert "servo check" in result.stdout and "30 N" in result.stdout
    assert "t = 1.00 s" in result.stderr  # progress
    rows = list(csv.reader((tmp_path / "tendon_payload.csv").open()))
    assert len(rows) == 202
    assert (tmp_path / "tendon_payload.png").read_bytes()[:4] == b"\x89PNG"
    head = rows[0]
    col = {name: i for i, name in enumerate(head)}
    last = rows[-1]
    # drag lengths: the mcp tendon winds in as the mcp flexes 1.2 rad over a ~5 mm arm
    # (an independent order of magnitude: arc length r * angle = 6 mm, plus spring stretch)
    assert 6.0 * 0.5 < float(last[col["drag_index_mcp_mm"]]) < 6.0 * 10
    # statics at the end (q' = q'' = 0): the payload's torque about the mcp is about the
    # force times the mcp-to-line-of-action distance, under the finger's length (~10 cm)
    payload, tau_mcp = float(last[col["payload_N"]]), float(last[col["tau_mcp_Nmm"]])
    assert 0.0 < abs(tau_mcp) < payload * 100.0
    # the drum side is never below the joint side while pulling in (capstan, eq. (4))
    for name in ("mcp", "pip", "dip"):
        f, fm = float(last[col[f"f_index_{name}_N"]]), float(last[col[f"f_drum_index_{name}_N"]])
        assert fm >= f - 1e-6


def test_tendon_payload_refuses_a_bad_finger(tmp_path):
    result = subprocess.run([sys.executable, "-m", "hand_control.study_cli", "tendon-payload",
                             "--finger", "sixth", "--out", str(tmp_path)], capture_output=True,
                            text=True, timeout=60)
    assert result.returncode == 2 and "sixth" in result.stderr

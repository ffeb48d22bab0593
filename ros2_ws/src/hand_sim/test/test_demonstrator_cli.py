"""`hand-demonstrator render` writes frames a person (and OpenCV-style readers) can open."""

import json
import subprocess
import sys

import numpy as np
from PIL import Image

from hand_sim.demonstrator_cli import main


def test_render_lateral_writes_colour_depth_and_truth(tmp_path, capsys):
    out = tmp_path / "frames"
    assert main(["render", "--grasp", "lateral", "--out", str(out), "--duration", "0.4",
                 "--fps", "5"]) == 0
    assert "wrote 3 frames" in capsys.readouterr().out
    truth = json.loads((out / "ground_truth.json").read_text())
    assert truth["grasp"] == "lateral" and len(truth["frames"]) == 3
    assert len(truth["marker_names"]) == 22 and len(truth["joint_names"]) == 22
    for k in range(3):
        rgb = Image.open(out / f"rgb_{k:04d}.png")
        depth = Image.open(out / f"depth_{k:04d}.png")
        vis = Image.open(out / f"depth_vis_{k:04d}.png")
        assert rgb.mode == "RGB" and rgb.size == (640, 480)
        assert depth.mode.startswith("I") and depth.size == (640, 480)  # 16-bit grey
        assert vis.mode == "RGB"
        d = np.array(depth)
        assert d.max() < 5000 and 0.5 < np.mean(d > 0) < 1.0
        # the hand is where the ground truth says: the markers' depth is in the image
        points = np.array(truth["frames"][k]["markers"])
        k_mat = np.array(truth["K"])
        uv = points @ k_mat.T
        uv = np.rint(uv[:, :2] / uv[:, 2:]).astype(int)
        close = [abs(d[v, u] / 1000 - z) < 0.03 for (u, v), z in zip(uv, points[:, 2])
                 if d[v, u]]
        assert sum(close) >= 8
        assert np.array(rgb).std() > 20  # not a blank frame


def test_bad_arguments():
    result = subprocess.run([sys.executable, "-m", "hand_sim.demonstrator_cli", "render",
                             "--grasp", "juggle", "--out", "/tmp/x"], capture_output=True,
                            text=True, timeout=60)
    assert result.returncode == 2 and "invalid choice" in result.stderr
    assert main(["render", "--out", "/tmp/unused", "--fps", "0"]) == 2
    assert main(["render", "--out", "/tmp/unused", "--distance", "0.1"]) == 2


def test_help_and_grasps(capsys):
    assert main(["grasps"]) == 0
    listed = capsys.readouterr().out
    for name in ("cylindrical", "top", "lateral", "power", "precision", "pinch",
                 "open", "open_close"):
        assert name in listed
    result = subprocess.run([sys.executable, "-m", "hand_sim.demonstrator_cli", "render",
                             "--help"], capture_output=True, text=True, timeout=60)
    assert result.returncode == 0 and "--grasp" in result.stdout
